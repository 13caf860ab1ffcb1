use super::*;
use crate::ddpg::obs_norm::ObsStats;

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

#[test]
fn a_normalizing_agent_learns_on_normalized_states_and_acts_on_raw_ones() {
    let plain_cfg = small(1);
    let cfg = DdpgConfig {
        normalize_obs: true,
        ..plain_cfg.clone()
    };
    let mut rng = seeding::rng(7, &["agent", "norm"], 0);
    let mut agent = Ddpg::new(&cfg, 4, 2, 11).unwrap();
    let mut plain = Ddpg::new(&plain_cfg, 4, 2, 11).unwrap();
    assert_eq!(agent.params(), plain.params(), "the same start");
    // States of very different scales, as a legged robot's position and angles.
    let scales = [0.1f32, 1.0, 15.0, 40.0];
    let raw_batch = |rng: &mut seeding::Rng| {
        let mut mb = Minibatch::random(cfg.batch_size, 4, 2, rng);
        for x in mb.obs.iter_mut().chain(mb.next_obs.iter_mut()).enumerate() {
            *x.1 = *x.1 * scales[x.0 % 4] + 3.0;
        }
        mb
    };
    for _ in 0..5 {
        let mb = raw_batch(&mut rng);
        for s in mb.obs.chunks_exact(4) {
            agent.observe(s);
        }
        // The plain agent on the batch normalized by the statistics before the update takes
        // the same step, bit for bit.
        let (shift, scale) = agent.obs_stats().unwrap().shift_scale();
        let mut normed = mb.clone();
        ObsStats::normalize_batch(&shift, &scale, &mb, &mut normed);
        assert_eq!(agent.update(std::slice::from_ref(&mb)), plain.update(&[normed]));
        assert_eq!(agent.params(), plain.params());
    }
    // Acting: the folded policy and the agent's own act on a raw state agree.
    let raw = [0.05, -0.5, 20.0, -30.0];
    let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
    agent.act(&raw, &mut a);
    agent.policy().act(&raw, &mut b);
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() < 1e-4, "{a:?} vs {b:?}");
    }
    assert_ne!(agent.acting_params(), agent.params(), "the map is folded in");
    assert_eq!(
        plain.acting_params(),
        plain.params(),
        "without it the networks are the trained ones"
    );
    // Saved statistics come back only where they belong.
    let stats = agent.obs_stats().cloned();
    let mut other = Ddpg::new(&cfg, 4, 2, 12).unwrap();
    other.restore_obs_stats(stats.clone()).unwrap();
    assert_eq!(other.obs_stats(), stats.as_ref());
    assert!(
        other
            .restore_obs_stats(None)
            .unwrap_err()
            .contains("none were saved")
    );
    assert!(
        plain
            .restore_obs_stats(stats)
            .unwrap_err()
            .contains("does not normalize")
    );
}

#[test]
fn per_thread_gradient_buffers_train_as_the_kept_gradients_do() {
    // The critics' gradients in per-thread buffers (the update's path) and in the arena (the
    // gradient checks' path), over several updates on a 2-thread pool and with ReLU critics
    // that take the action at layer 1 (another layout): the same parameters, bit for bit.
    for cfg in [
        small(2),
        DdpgConfig {
            activation: lnt_nn::Activation::Relu,
            critic_action_at: lnt_nn::ActionAt::Layer1,
            ..small(1)
        },
    ] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let mut rng = seeding::rng(7, &["agent", "scratch"], 0);
        let batches: Vec<Minibatch> = (0..5)
            .map(|_| Minibatch::random(cfg.batch_size, 4, 2, &mut rng))
            .collect();
        let mut scratch = Ddpg::new(&cfg, 4, 2, 11).unwrap();
        let mut kept = scratch.clone();
        kept.keep_critic_grads();
        pool.install(|| {
            for b in &batches {
                scratch.update(std::slice::from_ref(b));
                kept.update(std::slice::from_ref(b));
            }
        });
        assert!(kept.grads()[kept.layout().actor.len..].iter().any(|&g| g != 0.0));
        assert_eq!(scratch.params(), kept.params());
        assert_eq!(scratch.target_params(), kept.target_params());
    }
}

#[test]
fn a_critics_prior_never_trains_and_differs_between_members() {
    let cfg = DdpgConfig {
        prior_units: 4,
        prior_scale: 20.0,
        ..small(1)
    };
    let mut rng = seeding::rng(7, &["agent", "prior"], 0);
    let mut agent = Ddpg::new(&cfg, 4, 2, 11).unwrap();
    let layout = *agent.layout();
    let mask = crate::ddpg::prior::frozen_mask(&layout.critic, 4);
    let (start, start_target) = (agent.params().to_vec(), agent.target_params().to_vec());
    for _ in 0..5 {
        agent.update(&[Minibatch::random(cfg.batch_size, 4, 2, &mut rng)]);
    }
    let mut heads = Vec::new();
    for k in 0..cfg.critics {
        let at = layout.critic_offset(k);
        let (mut frozen_moved, mut trained_moved) = (false, false);
        for (i, m) in mask.iter().enumerate() {
            let (now, was, target) = (
                agent.params()[at + i],
                start[at + i],
                agent.target_params()[at + i],
            );
            if *m == 0.0 {
                frozen_moved |= now != was || target != start_target[at + i];
            } else {
                trained_moved |= now != was;
            }
        }
        assert!(!frozen_moved, "critic {k}: a frozen weight or its target moved");
        assert!(trained_moved, "critic {k}: its trained part learns");
        let w3 = layout.critic.layers[2].weight;
        heads.push(start[at + w3..at + w3 + 4].to_vec());
    }
    assert!(
        heads[0] != heads[1] && heads[1] != heads[2],
        "every member draws its own prior"
    );
    // Without a prior nothing is frozen, and the same seed draws the same trained start.
    let plain = Ddpg::new(&small(1), 4, 2, 11).unwrap();
    let at = layout.critic_offset(0);
    let l1 = layout.critic.layers[0];
    assert_eq!(
        plain.params()[at + l1.weight..at + l1.weight + 4],
        start[at + l1.weight..at + l1.weight + 4]
    );
}

#[test]
fn a_goal_conditioned_agent_learns_on_goals_and_acts_toward_its_own() {
    let cfg = small(2);
    let goal = vec![0.5, -0.25];
    let mut agent = Ddpg::new_conditioned(&cfg, 4, 2, Some(goal.clone()), 3).unwrap();
    assert_eq!(
        agent.layout().dims.obs,
        6,
        "the networks read the goal after the state"
    );
    assert_eq!(
        *agent.acting_layout(),
        Ddpg::new(&cfg, 4, 2, 3).unwrap().layout().clone()
    );
    assert_eq!(agent.goal(), Some(&goal[..]));
    let mut rng = seeding::rng(4, &["agent", "goal"], 0);
    for _ in 0..3 {
        let batches = vec![Minibatch::random(cfg.batch_size, 6, 2, &mut rng); cfg.minibatches()];
        agent.update(&batches);
    }
    let params = agent.acting_params();
    assert_eq!(params.len(), agent.acting_layout().len());
    // Acting on the state alone: the agent's own act (the goal appended) and the folded policy.
    let s = [0.3, -1.0, 0.7, 0.1];
    let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
    agent.act(&s, &mut a);
    agent.policy().act(&s, &mut b);
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() < 1e-5, "{a:?} vs {b:?}");
    }
    let e = Ddpg::new_conditioned(
        &DdpgConfig {
            normalize_obs: true,
            ..cfg
        },
        4,
        2,
        Some(goal),
        3,
    )
    .unwrap_err();
    assert!(e.contains("normalize"), "{e}");
}

#[test]
fn drawn_backup_actions_change_the_bootstrapped_targets_alone() {
    let mut rng = seeding::rng(7, &["agent", "backup-draws"], 0);
    let batch = Minibatch::random(8, 4, 2, &mut rng);
    let mut ended = batch.clone();
    ended.bootstrap.iter_mut().for_each(|b| *b = 0.0);
    for td_target in [TdTarget::Own, TdTarget::Min] {
        let cfg = |backup_draws| DdpgConfig {
            td_target,
            backup_draws,
            ..small(1)
        };
        let step = |draws: usize, mb: &Minibatch| {
            let mut agent = Ddpg::new(&cfg(draws), 4, 2, 11).unwrap();
            agent.update(std::slice::from_ref(mb));
            agent.params().to_vec()
        };
        let cases = [
            (1, 1, &batch, true, "one action, one update"),
            (1, 8, &batch, false, "the draws change the targets"),
            (8, 8, &batch, true, "the draws follow from the seed"),
            (1, 8, &ended, true, "nothing to bootstrap"),
        ];
        for (a, b, mb, same, what) in cases {
            assert_eq!(step(a, mb) == step(b, mb), same, "{td_target:?}: {what}");
        }
    }
}

#[test]
fn given_next_actions_replace_the_target_actors_in_the_td_targets_alone() {
    let mut rng = seeding::rng(7, &["agent", "next-actions"], 0);
    let batch = Minibatch::random(8, 4, 2, &mut rng);
    let mut ended = batch.clone();
    ended.bootstrap.iter_mut().for_each(|b| *b = 0.0);
    let other: Vec<f32> = (0..16).map(|i| ((i * 7) % 5) as f32 / 2.5 - 0.8).collect();
    let step = |mb: &Minibatch, next: Option<Vec<f32>>| {
        let mut agent = Ddpg::new(&small(1), 4, 2, 11).unwrap();
        match next {
            None => agent.update(std::slice::from_ref(mb)),
            Some(n) => agent.update_with_next_actions(std::slice::from_ref(mb), &[n]),
        };
        agent.params().to_vec()
    };
    // An agent's own target actions, computed from outside, give its own update bit for bit.
    let mut own = Vec::new();
    Ddpg::new(&small(1), 4, 2, 11)
        .unwrap()
        .target_actions(&batch.next_obs, 8, &mut own);
    assert_eq!(own.len(), 16);
    assert_eq!(step(&batch, Some(own)), step(&batch, None), "its own actions");
    assert_ne!(
        step(&batch, Some(other.clone())),
        step(&batch, None),
        "another policy's"
    );
    assert_eq!(
        step(&ended, Some(other)),
        step(&ended, None),
        "nothing to bootstrap"
    );
    // A fresh agent's target actor is its actor: its target actions are its acting ones, on raw
    // observations, a goal-conditioned agent's toward its goal.
    let plain = Ddpg::new(&small(1), 4, 2, 11).unwrap();
    let toward = Ddpg::new_conditioned(&small(1), 4, 2, Some(vec![0.3, -0.2]), 11).unwrap();
    for mut agent in [plain, toward] {
        let mut targets = Vec::new();
        agent.target_actions(&batch.obs, 8, &mut targets);
        for (i, o) in batch.obs.chunks_exact(4).enumerate() {
            let mut a = [0.0; 2];
            agent.act(o, &mut a);
            for (x, y) in a.iter().zip(&targets[2 * i..2 * i + 2]) {
                assert!((x - y).abs() < 1e-6, "sample {i}: {a:?} against {targets:?}");
            }
        }
    }
}

#[test]
fn an_actor_term_moves_the_actor_alone_and_nothing_adds_nothing() {
    let mut rng = seeding::rng(7, &["agent", "actor-term"], 0);
    let batch = Minibatch::random(8, 4, 2, &mut rng);
    let fresh = || Ddpg::new(&small(1), 4, 2, 11).unwrap();
    let mut plain = fresh();
    plain.update(std::slice::from_ref(&batch));
    // A term whose gradient is 0 is the plain update, bit for bit.
    let mut none = fresh();
    let mut seen = (Vec::new(), Vec::new());
    none.update_with_actor_term(std::slice::from_ref(&batch), &mut |obs, actions, _da| {
        seen = (obs.to_vec(), actions.to_vec());
    });
    assert_eq!(none.params(), plain.params());
    assert_eq!(seen.0, batch.obs, "the term sees the actor's raw observations");
    let mut acting = fresh();
    let own: Vec<f32> = batch
        .obs
        .chunks_exact(4)
        .flat_map(|o| {
            let mut a = [0.0; 2];
            acting.act(o, &mut a);
            a
        })
        .collect();
    for (x, y) in seen.1.iter().zip(&own) {
        assert!(
            (x - y).abs() < 1e-6,
            "and the actor's actions there: {:?} against {own:?}",
            seen.1
        );
    }
    // A term pulling every action up changes the actor and leaves the critics' update as it was.
    let mut pulled = fresh();
    pulled.update_with_actor_term(std::slice::from_ref(&batch), &mut |_, _, da| {
        da.iter_mut().for_each(|g| *g -= 0.5);
    });
    let layout = *pulled.layout();
    let al = layout.actor.len;
    assert_ne!(pulled.params()[..al], plain.params()[..al]);
    assert_eq!(pulled.params()[al..], plain.params()[al..]);
    let mut up = [0.0; 2];
    let (mut before, mut after) = ([0.0; 2], [0.0; 2]);
    fresh().act(&batch.obs[..4], &mut before);
    pulled.act(&batch.obs[..4], &mut after);
    plain.act(&batch.obs[..4], &mut up);
    assert!(
        after.iter().zip(&up).all(|(a, p)| a > p),
        "pulled up: {after:?} against {up:?} (fresh {before:?})"
    );
}
