//! The agent settings' unit tests.

use super::*;

#[test]
fn a_linear_decay_falls_from_one_to_zero_over_the_budget() {
    let linear = LrDecay::Linear;
    assert_eq!(linear.factor(0, 60_000), 1.0);
    assert_eq!(linear.factor(15_000, 60_000), 0.75);
    assert_eq!(linear.factor(60_000, 60_000), 0.0);
    assert_eq!(linear.factor(61_000, 60_000), 0.0, "records past the budget");
    let mut last = 1.0;
    for steps in (0..=60_000).step_by(1000) {
        let f = linear.factor(steps, 60_000);
        assert!(f <= last, "falls at every step: {f} after {last}");
        last = f;
    }
    assert_eq!(LrDecay::Constant.factor(59_000, 60_000), 1.0);
}

#[test]
fn defaults_are_kim_and_valid() {
    let c = DdpgConfig::default();
    assert!(c.validate().is_ok());
    assert_eq!(
        (c.critics, c.hidden1, c.hidden2, c.batch_size),
        (20, 400, 300, 64)
    );
    assert_eq!(DdpgConfig::kim_reset().batch_size, 256);
    let (lo, hi) = c.td_range();
    assert!(lo == 0.0 && (hi - 100.0).abs() < 1e-3);
    assert_eq!(c.minibatches(), 1);
}

#[test]
fn bad_values_are_named() {
    let bad = |f: fn(&mut DdpgConfig)| {
        let mut c = DdpgConfig::default();
        f(&mut c);
        c.validate().unwrap_err()
    };
    assert!(bad(|c| c.gamma = 1.0).contains("gamma"));
    assert!(bad(|c| c.critics = 0).contains("critics"));
    assert!(bad(|c| c.actor_lr = -1.0).contains("actor_lr"));
    assert!(bad(|c| c.tau = 0.0).contains("tau"));
    assert!(bad(|c| c.actor_objective = ActorObjective::Single(20)).contains("single(20)"));
    assert!(bad(|c| c.reward_range = (1.0, 0.0)).contains("reward_range"));
    assert!(
        bad(|c| {
            c.td_target = TdTarget::Min;
            c.per_critic_batches = true;
        })
        .contains("td_target")
    );
    assert!(bad(|c| c.target_noise = -0.1).contains("target_noise"));
    assert!(bad(|c| c.target_noise_clip = 0.0).contains("target_noise_clip"));
    assert!(bad(|c| c.update_scale = 0.0).contains("update_scale"));
    assert!(bad(|c| c.update_scale = f64::NAN).contains("update_scale"));
    assert!(bad(|c| c.policy_delay = 0).contains("policy_delay"));
    assert!(bad(|c| c.prior_units = 300).contains("prior_units"));
    assert!(bad(|c| c.prior_scale = -1.0).contains("prior_scale"));
    assert!(bad(|c| c.goal_relabel = 1.5).contains("goal_relabel"));
    assert!(bad(|c| c.goal_relabel = f32::NAN).contains("goal_relabel"));
}

#[test]
fn it_reads_from_toml_with_defaults_for_missing_fields() {
    let c: DdpgConfig = toml::from_str("critics = 5\nactor_objective = \"min\"\n").unwrap();
    assert_eq!(c.critics, 5);
    assert_eq!(c.actor_objective, ActorObjective::Min);
    assert_eq!(c.batch_size, 64);
    let e = toml::from_str::<DdpgConfig>("critcs = 5\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("critcs"), "{e}");
}
