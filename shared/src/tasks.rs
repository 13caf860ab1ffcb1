//! Every env a run can name, made by name: lnt's own tasks (`lnt_envs::task::TASKS`) and
//! Gymnasium envs (`gym:ID` or `gym:module:callable`, stepped from embedded Python by
//! `lnt-gym`).

use lnt_envs::task::{self, Task, TaskConfig, TaskError};
use lnt_gym::{GymSpec, GymTask};

/// Whether `name` names a Gymnasium env.
pub fn is_gym(name: &str) -> bool {
    name.starts_with("gym:")
}

/// Builds the env `name` with `config`. A Gymnasium env loads its hooks from
/// `config.gym_hooks`; `needs_reset_reward` (Leave No Trace) makes `reset_reward` required.
pub fn make(name: &str, config: &TaskConfig, needs_reset_reward: bool) -> Result<Box<dyn Task>, TaskError> {
    let Some(spec) = GymSpec::parse(name, config.gym_hooks.as_deref(), needs_reset_reward) else {
        return task::make(name, config);
    };
    if config.init_noise_scale.is_some()
        || config.start_x.is_some()
        || config.start.is_some()
        || config.reset_location.is_some()
        || config.irreversible_reset_reward.is_some()
    {
        return Err(TaskError::BadConfig(format!(
            "{name}: init_noise_scale, start_x, start, reset_location and irreversible_reset_reward apply only to lnt's own tasks; a Gymnasium env samples its own starts and scores its own reset reward"
        )));
    }
    if spec.target.is_empty() {
        return Err(TaskError::BadConfig(
            "gym: needs an env id (gym:Pusher-v5) or a constructor (gym:my_envs.py:make)".into(),
        ));
    }
    let mut env = GymTask::new(&spec).map_err(|e| TaskError::Unavailable(e.0))?;
    match config.episode_steps {
        Some(n) if (1..=1_000_000_000).contains(&n) => env.set_episode_steps(n as usize),
        Some(n) => {
            return Err(TaskError::BadConfig(format!(
                "{name}: episode_steps must be a positive number of steps, got {n}"
            )));
        }
        None if env.own_episode_steps() == 0 => {
            return Err(TaskError::BadConfig(format!(
                "{name} has no episode length of its own (no max_episode_steps): set one with --set task.episode_steps=N"
            )));
        }
        None => {}
    }
    Ok(Box::new(env))
}

/// Makes `name` and takes one step from a reset, so that hooks which fail on the first state or
/// step are refused before a run starts.
pub fn probe(name: &str, config: &TaskConfig, needs_reset_reward: bool) -> Result<Box<dyn Task>, TaskError> {
    let mut env = make(name, config, needs_reset_reward)?;
    if is_gym(name) {
        env.reset(Some(0));
        let act = env.action_space().size();
        env.step(&vec![0.0; act]);
        if let Some(e) = env.take_failure() {
            return Err(TaskError::Unavailable(format!("{name}: {e}")));
        }
        env.reset(Some(0));
    }
    Ok(env)
}

#[cfg(test)]
mod tests {
    //! These make real Gymnasium envs: the Python side must be installed (`deploy/gym-venv`),
    //! in the repository's `.venv-gym` (found above the test binary) or named by `LNT_GYM_VENV`.
    use super::*;

    /// A hooks file, removed when dropped.
    struct Hooks(std::path::PathBuf);

    impl Hooks {
        fn path(&self) -> String {
            self.0.to_string_lossy().into_owned()
        }
    }

    impl Drop for Hooks {
        fn drop(&mut self) {
            let _ = std::fs::remove_file(&self.0);
        }
    }

    fn hooks(text: &str, tag: &str) -> Hooks {
        let path = std::env::temp_dir().join(format!("lnt-tasks-{}-{tag}.py", std::process::id()));
        std::fs::write(&path, text).unwrap();
        Hooks(path)
    }

    #[test]
    fn names_route_to_lnt_tasks_or_gymnasium_and_options_are_checked() {
        assert_eq!(
            make("pusher", &TaskConfig::default(), true).unwrap().name(),
            "pusher"
        );
        let range = hooks("REWARD_RANGE = (-4.0, 0.0)\n", "range");
        let config = TaskConfig {
            gym_hooks: Some(range.path()),
            episode_steps: Some(40),
            ..TaskConfig::default()
        };
        let env = make("gym:Pusher-v5", &config, false).unwrap();
        assert_eq!((env.name(), env.episode_steps()), ("gym:Pusher-v5", 40));
        assert!(env.scene().is_none(), "lnt cannot draw a Gymnasium env");
        let refused = |config: TaskConfig, name: &str, needle: &str| {
            let e = make(name, &config, false).err().expect("refused").to_string();
            assert!(e.contains(needle), "{e}");
        };
        let gym = |c: TaskConfig| TaskConfig {
            gym_hooks: Some(range.path()),
            ..c
        };
        refused(
            gym(TaskConfig {
                start_x: Some(1.0),
                ..TaskConfig::default()
            }),
            "gym:Pusher-v5",
            "start_x",
        );
        refused(
            gym(TaskConfig {
                irreversible_reset_reward: Some(0.0),
                ..TaskConfig::default()
            }),
            "gym:Pusher-v5",
            "irreversible_reset_reward",
        );
        refused(
            gym(TaskConfig {
                episode_steps: Some(0),
                ..TaskConfig::default()
            }),
            "gym:Pusher-v5",
            "episode_steps",
        );
        refused(gym(TaskConfig::default()), "gym:", "needs an env id");
        refused(gym(TaskConfig::default()), "pusher", "gym_hooks");
    }

    #[test]
    fn the_probe_refuses_hooks_that_fail_on_the_first_step() {
        let text = "REWARD_RANGE = (-4.0, 0.0)\ncalls = [0]\ndef reset_reward(obs):\n    calls[0] += 1\n    return 0.5 if calls[0] == 1 else float('nan')\n";
        let nan = hooks(text, "nan");
        let config = TaskConfig {
            gym_hooks: Some(nan.path()),
            ..TaskConfig::default()
        };
        assert!(
            make("gym:Pusher-v5", &config, true).is_ok(),
            "making the env does not step it"
        );
        let e = probe("gym:Pusher-v5", &config, true)
            .err()
            .expect("refused")
            .to_string();
        assert!(e.contains("reset_reward returned nan"), "{e}");
    }
}
