//! Properties every continuous task must have: determinism, rewards in [0, 1], stability over
//! 100k random steps, the start distribution inside `S_reset`, clear config errors, no panic when
//! the physics breaks.

use super::spec::RESET_THRESHOLD;
use super::task::{TASKS, Task, TaskConfig, TaskError, make};
use lnt_seeding as seeding;
use rand::Rng as _;

fn env(name: &str) -> Box<dyn Task> {
    make(name, &TaskConfig::default()).unwrap()
}

fn random_actions(name: &str, dim: usize, n: usize, seed: u64) -> Vec<Vec<f32>> {
    let mut rng = seeding::rng(seed, &["test", name], 0);
    (0..n)
        .map(|_| (0..dim).map(|_| rng.random_range(-1.0..=1.0)).collect())
        .collect()
}

/// The largest |observation| a task may reach under random actions: far above what they reach
/// (the cheetah's links at about 10 m/s, spinning at about 35 rad/s: `docs/results.md`), far below
/// an explosion.
fn obs_bound(name: &str) -> f32 {
    match name {
        "cliff_cheetah" => 100.0,
        "ball_in_cup" => 20.0,
        _ => 60.0,
    }
}

#[test]
fn same_seed_and_actions_give_identical_observations() {
    for name in TASKS {
        let (mut a, mut b) = (env(name), env(name));
        let actions = random_actions(name, a.action_space().size(), 200, 3);
        assert_eq!(a.reset(Some(11)).obs, b.reset(Some(11)).obs, "{name}");
        let mut first = Vec::new();
        for act in &actions {
            let (sa, sb) = (a.step(act), b.step(act));
            assert_eq!(sa, sb, "{name}: two envs diverged");
            first.push(sa.obs);
        }
        // A hard reset restores a snapshot: the same env replays bit for bit.
        a.reset(Some(11));
        for (act, want) in actions.iter().zip(&first) {
            assert_eq!(
                &a.step(act).obs,
                want,
                "{name}: replay after a hard reset diverged"
            );
        }
        // Another seed gives another start.
        assert_ne!(a.reset(Some(12)).obs, b.reset(Some(11)).obs, "{name}");
    }
}

#[test]
fn the_start_distribution_lies_in_s_reset() {
    for name in TASKS {
        let mut e = env(name);
        for seed in 0..40 {
            let r = e.reset(Some(seed));
            assert!(
                r.reward_reset > RESET_THRESHOLD,
                "{name} seed {seed}: r_r {} at the start",
                r.reward_reset
            );
            assert!(!r.truth.irreversible && !r.truth.needs_hard_reset, "{name}");
            assert_eq!(r.obs.len(), e.observation_space().size(), "{name}");
            // Doing nothing for a moment keeps it there.
            let s = e.step(&vec![0.0; e.action_space().size()]);
            assert!(
                s.reward_reset > RESET_THRESHOLD,
                "{name} seed {seed}: {}",
                s.reward_reset
            );
        }
    }
}

/// Runs `steps` random steps with a hard reset every episode and checks every step.
fn rollout(name: &str, steps: usize, seed: u64) {
    let mut e = env(name);
    let dim = e.action_space().size();
    let t = e.episode_steps();
    let mut rng = seeding::rng(seed, &["rollout", name], 0);
    e.reset(Some(seed));
    let (mut max_abs, mut sum_f, mut sum_r) = (0.0f32, 0.0f64, 0.0f64);
    for i in 0..steps {
        let a: Vec<f32> = (0..dim).map(|_| rng.random_range(-1.0..=1.0)).collect();
        let s = e.step(&a);
        assert!(!s.truth.needs_hard_reset, "{name}: the physics broke at step {i}");
        assert!(
            !s.terminated && !s.truncated,
            "{name}: the env ended an episode itself"
        );
        for r in [s.reward_forward, s.reward_reset] {
            assert!((0.0..=1.0).contains(&r), "{name}: reward {r} at step {i}");
        }
        for v in &s.obs {
            assert!(v.is_finite(), "{name}: non-finite observation at step {i}");
            max_abs = max_abs.max(v.abs());
        }
        assert!(
            max_abs < obs_bound(name),
            "{name}: |obs| reached {max_abs} at step {i}: {:?}",
            s.obs
        );
        sum_f += f64::from(s.reward_forward);
        sum_r += f64::from(s.reward_reset);
        if (i + 1) % t == 0 {
            e.reset(None);
        }
    }
    let (mf, mr) = (sum_f / steps as f64, sum_r / steps as f64);
    assert!(mf > 0.0 && mr > 0.0, "{name}: mean rewards {mf} {mr}");
}

#[test]
fn rewards_stay_in_zero_one_over_random_rollouts() {
    for name in TASKS {
        rollout(name, 2_000, 5);
    }
}

#[test]
#[cfg_attr(debug_assertions, ignore = "100k steps per task: run with --release")]
fn no_nan_or_explosion_over_100k_random_steps() {
    for name in TASKS {
        rollout(name, 100_000, 7);
    }
}

#[test]
fn bad_configs_are_refused_with_the_reason() {
    let err = |name: &str, c: TaskConfig| match make(name, &c) {
        Err(e) => e,
        Ok(_) => panic!("{name} accepted {c:?}"),
    };
    let e = err("cheetah", TaskConfig::default());
    assert_eq!(e, TaskError::Unknown("cheetah".into()));
    assert!(
        e.to_string().contains("cliff_cheetah, cliff_walker, pusher"),
        "{e}"
    );
    for n in [0, -5] {
        let e = err(
            "pusher",
            TaskConfig {
                episode_steps: Some(n),
                ..Default::default()
            },
        );
        assert!(
            matches!(&e, TaskError::BadConfig(m) if m.contains("episode_steps") && m.contains(&n.to_string())),
            "{e}"
        );
    }
    let e = err(
        "ball_in_cup",
        TaskConfig {
            init_noise_scale: Some(f64::NAN),
            ..Default::default()
        },
    );
    assert!(e.to_string().contains("init_noise_scale"), "{e}");
    let e = err(
        "pusher",
        TaskConfig {
            start_x: Some(3.0),
            ..Default::default()
        },
    );
    assert!(e.to_string().contains("only to the cliff tasks"), "{e}");
    let e = err(
        "cliff_walker",
        TaskConfig {
            start_x: Some(f64::INFINITY),
            ..Default::default()
        },
    );
    assert!(e.to_string().contains("start_x"), "{e}");
    // Good configs: defaults as the spec says, overrides taken.
    let steps = |n: &str| env(n).episode_steps();
    assert_eq!(
        TASKS.map(steps),
        [500, 500, 100, 1000, 50],
        "T of cheetah, walker, pusher, ball in cup, peg"
    );
    let c = TaskConfig {
        episode_steps: Some(7),
        ..Default::default()
    };
    assert_eq!(make("peg_insertion", &c).unwrap().episode_steps(), 7);
    let parsed: TaskConfig = serde_json::from_str(r#"{"episode_steps": 20}"#).unwrap();
    assert_eq!(parsed.episode_steps, Some(20));
    assert!(serde_json::from_str::<TaskConfig>(r#"{"episode_step": 20}"#).is_err());
}

#[test]
fn bad_actions_are_clamped_not_fatal() {
    for name in TASKS {
        let mut e = env(name);
        let dim = e.action_space().size();
        e.reset(Some(1));
        for a in [vec![f32::NAN; dim], vec![1e9; dim], vec![0.5; dim + 3], vec![]] {
            let s = e.step(&a);
            assert!(
                !s.truth.needs_hard_reset && s.obs.iter().all(|v| v.is_finite()),
                "{name}"
            );
        }
    }
}
