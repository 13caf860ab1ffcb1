//! These tests step real Gymnasium envs: the Python side must be installed, by `deploy/gym-venv`
//! (which `.ci/run` runs) into the repository's `.venv-gym` (found above the test binary), or
//! named by `LNT_GYM_VENV` or an activated `VIRTUAL_ENV`.

use super::*;
use lnt_envs::task::Task;

/// The spec of `name` (its venv: the repository's `.venv-gym` where no venv is named).
fn spec(name: &str, hooks: Option<&str>, needs_reset_reward: bool) -> GymSpec {
    GymSpec::parse(name, hooks, needs_reset_reward).expect("a gym name")
}

/// A hooks file in a fresh directory, removed with it when dropped (the env reads it when made).
struct Hooks(std::path::PathBuf);

impl Hooks {
    fn path(&self) -> &str {
        self.0.to_str().unwrap()
    }
}

impl Drop for Hooks {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(self.0.parent().unwrap());
    }
}

fn hooks(name: &str, text: &str) -> Hooks {
    let dir = std::env::temp_dir().join(format!("lnt-gym-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("hooks.py");
    std::fs::write(&path, text).unwrap();
    Hooks(path)
}

const PUSHER_HOOKS: &str = "
import numpy as np
REWARD_RANGE = (-4.0, 0.0)
def reset_reward(obs):
    # The puck (obs[17:20]) back near its start.
    return float(np.exp(-10.0 * np.linalg.norm(obs[17:19] - np.array([0.0, -0.1]))))
def irreversible(obs):
    return False
";

fn pusher(hooks_text: &str, tag: &str) -> Result<GymTask, GymError> {
    GymTask::new(&spec("gym:Pusher-v5", Some(hooks(tag, hooks_text).path()), true))
}

#[test]
fn pusher_steps_with_both_rewards_and_resets_by_seed() {
    let mut env = pusher(PUSHER_HOOKS, "pusher").unwrap();
    assert_eq!(
        (env.observation_space().size(), env.action_space().size()),
        (23, 7)
    );
    assert_eq!((env.name(), env.episode_steps()), ("gym:Pusher-v5", 100));
    assert!(env.control_dt() > 0.0);
    let a = env.reset(Some(3));
    let b = env.reset(Some(3));
    assert_eq!(a, b, "the same seed gives the same start");
    assert_ne!(env.reset(Some(4)).obs, a.obs);
    for t in 0..120 {
        let action = vec![if t % 2 == 0 { 1.0 } else { -1.0 }; 7];
        let s = env.step(&action);
        assert!((0.0..=1.0).contains(&s.reward_forward) && (0.0..=1.0).contains(&s.reward_reset));
        assert_eq!(s.obs.len(), 23);
        assert!(!s.truth.needs_hard_reset);
        assert!(!s.truncated, "the env's TimeLimit is off: lnt enforces T");
    }
    assert!(env.take_failure().is_none());
}

#[test]
fn a_hard_reset_hook_replaces_env_reset() {
    let text = "REWARD_RANGE = (-4.0, 0.0)\nseeds = []\ndef hard_reset(env, seed):\n    seeds.append(seed)\n    obs, _ = env.reset(seed=seed)\n    obs[17] = 0.5\n    return obs\n";
    let mut env = GymTask::new(&spec(
        "gym:Pusher-v5",
        Some(hooks("hard-reset", text).path()),
        false,
    ))
    .unwrap();
    assert_eq!(env.reset(Some(7)).obs[17], 0.5, "the hook's observation");
    assert_eq!(env.reset(None).obs[17], 0.5);
    assert!(env.take_failure().is_none());
}

#[test]
fn env_kwargs_reach_gym_make() {
    let text =
        "REWARD_RANGE = (-1.0, 10.0)\nENV_KWARGS = {'exclude_current_positions_from_observation': False}\n";
    let env = GymTask::new(&spec(
        "gym:HalfCheetah-v5",
        Some(hooks("kwargs", text).path()),
        false,
    ))
    .unwrap();
    assert_eq!(env.observation_space().size(), 18, "x is in the observation");
    assert_eq!(env.episode_steps(), 1000);
}

#[test]
fn names_that_are_not_gymnasium_ones_are_left_alone() {
    assert!(GymSpec::parse("pusher", None, true).is_none());
    let s = GymSpec::parse("gym:my_envs.py:make", None, false).unwrap();
    assert_eq!(s.target, "my_envs.py:make");
}

#[test]
fn bad_envs_and_hooks_are_refused_by_name() {
    let refused = |target: &str, hooks_text: Option<&str>, tag: &str, needs: bool| {
        let h = hooks_text.map(|t| hooks(tag, t));
        GymTask::new(&spec(
            &format!("gym:{target}"),
            h.as_ref().map(Hooks::path),
            needs,
        ))
        .err()
        .expect("refused")
        .0
    };
    let e = refused("NoSuchEnv-v9", Some("REWARD_RANGE = (0, 1)"), "unknown", false);
    assert!(e.contains("NoSuchEnv-v9"), "{e}");
    let e = refused("CartPole-v1", Some("REWARD_RANGE = (0, 1)"), "discrete", false);
    assert!(e.contains("one-dimensional Box"), "{e}");
    let e = refused("Pusher-v5", Some("REWARD_RANGE = (-4, 0)"), "no-reset", true);
    assert!(e.contains("reset_reward"), "{e}");
    let e = refused(
        "Pusher-v5",
        Some("def reset_reward(obs): return 1.0"),
        "no-range",
        true,
    );
    assert!(e.contains("REWARD_RANGE"), "{e}");
    let e = refused("Pusher-v5", Some("REWARD_RANGE = (1, 1)"), "empty-range", false);
    assert!(e.contains("low < high"), "{e}");
    let e = GymTask::new(&spec("gym:Pusher-v5", Some("/nonexistent/hooks.py"), false))
        .err()
        .unwrap()
        .0;
    assert!(e.contains("/nonexistent/hooks.py"), "{e}");
}

#[test]
fn a_hook_out_of_range_or_raising_is_reported_and_the_step_is_broken() {
    let text =
        "REWARD_RANGE = (-4.0, 0.0)\ndef reset_reward(obs):\n    return 2.0 if obs[0] > -100 else 0.0\n";
    let mut env = pusher(text, "out-of-range").unwrap();
    env.reset(Some(0));
    let e = env.take_failure().expect("the reset reward 2.0 is refused");
    assert!(e.contains("reset_reward returned 2"), "{e}");
    let raising = "REWARD_RANGE = (-4.0, 0.0)\ncalls = [0]\ndef reset_reward(obs):\n    calls[0] += 1\n    if calls[0] > 1:\n        raise ValueError('no puck')\n    return 0.5\n";
    let mut env = pusher(raising, "raising").unwrap();
    assert_eq!(env.reset(Some(0)).reward_reset, 0.5);
    assert!(env.take_failure().is_none());
    let s = env.step(&vec![0.0; 7]);
    assert!(s.truth.needs_hard_reset && s.truncated);
    let e = env.take_failure().unwrap();
    assert!(e.contains("ValueError") && e.contains("no puck"), "{e}");
}
