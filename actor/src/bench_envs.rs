//! `bench-envs`: how many env steps per second each continuous task runs on one core under
//! uniformly random actions, as one JSON line keyed by task name. Timed as the Gymnasium MuJoCo
//! comparison of `docs/results.md` was: the actions are drawn before the clock starts, an episode
//! ends after the task's T steps with a hard reset (timed too), and the observation is built every
//! step.
//! `--digest` adds a digest of each task's motion, so two builds (or allocators) can be checked
//! to step the physics bit for bit alike.

use clap::Args as ClapArgs;
use lnt_envs::env::Step;
use lnt_envs::task::{self, TASKS, Task, TaskConfig};
use lnt_seeding as seeding;
use lnt_shared::cli::Failure;
use rand::Rng as _;
use std::hash::{DefaultHasher, Hasher as _};
use std::time::Instant;

/// Options of `bench-envs`.
#[derive(ClapArgs, Debug, Clone)]
pub struct Args {
    /// Env steps timed per task.
    #[arg(long, default_value_t = 30_000)]
    pub steps: usize,
    /// Only these tasks (repeat the flag; default: all five).
    #[arg(long = "task")]
    pub tasks: Vec<String>,
    /// Root seed of the start states and actions.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Also print `digest`: per task, a hash of every observation and reward of the same
    /// rollout, run again untimed.
    #[arg(long)]
    pub digest: bool,
}

/// Runs `bench-envs` and prints its JSON line.
pub fn run(args: &Args) -> Result<(), Failure> {
    if args.steps == 0 {
        return Err(Failure::Input("--steps must be at least 1".into()));
    }
    let names: Vec<String> = if args.tasks.is_empty() {
        TASKS.iter().map(|s| s.to_string()).collect()
    } else {
        args.tasks.clone()
    };
    let mut envs = Vec::with_capacity(names.len());
    for name in &names {
        let env = task::make(name, &TaskConfig::default())?;
        envs.push(env);
    }
    let mut out = serde_json::Map::new();
    let mut digests = serde_json::Map::new();
    for env in &mut envs {
        let rate = steps_per_second(env.as_mut(), args.steps, args.seed);
        out.insert(
            env.name().to_string(),
            serde_json::json!((rate * 10.0).round() / 10.0),
        );
        if args.digest {
            let d = motion_digest(env.as_mut(), args.steps, args.seed);
            digests.insert(env.name().to_string(), serde_json::json!(format!("{d:016x}")));
        }
    }
    if args.digest {
        out.insert("digest".into(), serde_json::Value::Object(digests));
    }
    println!("{}", serde_json::Value::Object(out));
    Ok(())
}

/// Times `steps` random-action steps of `env`, with a hard reset every episode.
pub fn steps_per_second(env: &mut dyn Task, steps: usize, seed: u64) -> f64 {
    let actions = random_actions(env, steps, seed);
    let start = Instant::now();
    let mut sink = 0.0f32;
    rollout(env, &actions, seed, |s| sink += s.reward_forward + s.obs[0]);
    let elapsed = start.elapsed().as_secs_f64();
    std::hint::black_box(sink);
    steps as f64 / elapsed
}

/// A hash of the bits of every observation and both rewards of the rollout that
/// [`steps_per_second`] times with the same `steps` and `seed`.
pub fn motion_digest(env: &mut dyn Task, steps: usize, seed: u64) -> u64 {
    let actions = random_actions(env, steps, seed);
    let mut h = DefaultHasher::new();
    rollout(env, &actions, seed, |s| {
        for x in s.obs.iter().chain([&s.reward_forward, &s.reward_reset]) {
            h.write_u32(x.to_bits());
        }
    });
    h.finish()
}

/// `steps` uniformly random actions for `env`, drawn from the bench's stream of `seed`.
fn random_actions(env: &dyn Task, steps: usize, seed: u64) -> Vec<Vec<f32>> {
    let dim = env.action_space().size();
    let mut rng = seeding::rng(seed, &["bench", env.name()], 0);
    (0..steps)
        .map(|_| (0..dim).map(|_| rng.random_range(-1.0..=1.0)).collect())
        .collect()
}

/// Resets `env` with `seed` and takes `actions`, with a hard reset after every episode (and
/// whenever the env needs one), handing each step to `each`.
fn rollout(env: &mut dyn Task, actions: &[Vec<f32>], seed: u64, mut each: impl FnMut(&Step<Vec<f32>>)) {
    let episode = env.episode_steps();
    env.reset(Some(seed));
    for (i, a) in actions.iter().enumerate() {
        let s = env.step(a);
        each(&s);
        if (i + 1) % episode == 0 || s.truth.needs_hard_reset {
            env.reset(None);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measures_every_task_and_rejects_unknown_ones() {
        for name in TASKS {
            let mut env = task::make(name, &TaskConfig::default()).unwrap();
            let rate = steps_per_second(env.as_mut(), 50, 1);
            assert!(rate.is_finite() && rate > 0.0, "{name}: {rate}");
        }
        let bad = Args {
            steps: 10,
            tasks: vec!["cheetah".into()],
            seed: 0,
            digest: false,
        };
        let err = run(&bad).unwrap_err();
        assert_eq!(err.exit_code(), 2);
        assert!(err.to_string().contains("unknown task 'cheetah'"), "{err}");
    }

    #[test]
    fn the_digest_follows_the_motion() {
        let mut env = task::make("cliff_cheetah", &TaskConfig::default()).unwrap();
        let a = motion_digest(env.as_mut(), 300, 1);
        assert_eq!(
            a,
            motion_digest(env.as_mut(), 300, 1),
            "same rollout, other digest"
        );
        assert_ne!(
            a,
            motion_digest(env.as_mut(), 300, 2),
            "another seed, same digest"
        );
        assert_ne!(a, motion_digest(env.as_mut(), 299, 1), "a step less, same digest");
    }
}
