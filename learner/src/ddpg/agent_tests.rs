use super::*;

fn small(policy_delay: u32) -> DdpgConfig {
    DdpgConfig {
        critics: 3,
        hidden1: 24,
        hidden2: 16,
        batch_size: 8,
        policy_delay,
        ..DdpgConfig::default()
    }
}

#[test]
fn a_delayed_actor_learns_every_policy_delay_updates() {
    let cfg = small(2);
    let mut rng = seeding::rng(7, &["agent", "delay"], 0);
    let mut agent = Ddpg::new(&cfg, 4, 2, 11).unwrap();
    let actor_len = agent.layout().actor.len;
    for t in 1..=4u64 {
        let before = agent.params()[..actor_len].to_vec();
        let before_target = agent.target_params()[..actor_len].to_vec();
        let critic_before = agent.params()[actor_len..].to_vec();
        agent.update(&[Minibatch::random(cfg.batch_size, 4, 2, &mut rng)]);
        let moved = agent.params()[..actor_len] != before[..];
        let target_moved = agent.target_params()[..actor_len] != before_target[..];
        assert_eq!((moved, target_moved), (t % 2 == 0, t % 2 == 0), "update {t}");
        assert_ne!(
            agent.params()[actor_len..],
            critic_before[..],
            "critics learn at {t}"
        );
    }
}

#[test]
fn the_learning_rate_scale_sizes_every_step() {
    let cfg = small(1);
    let mut rng = seeding::rng(7, &["agent", "lr"], 0);
    let batch = Minibatch::random(cfg.batch_size, 4, 2, &mut rng);
    let fresh = Ddpg::new(&cfg, 4, 2, 11).unwrap();
    let step = |scale: f32| {
        let mut a = fresh.clone();
        a.set_lr_scale(scale);
        a.update(std::slice::from_ref(&batch));
        let moved: Vec<f32> = a
            .params()
            .iter()
            .zip(fresh.params())
            .map(|(x, y)| x - y)
            .collect();
        moved.iter().map(|d| d * d).sum::<f32>().sqrt()
    };
    let (full, half, none) = (step(1.0), step(0.5), step(0.0));
    assert!(full > 0.0 && none == 0.0, "{full} {none}");
    // Adam's first step moves every parameter by about its learning rate.
    assert!(
        (half / full - 0.5).abs() < 0.01,
        "half the rate, half the step: {half} / {full}"
    );
}
