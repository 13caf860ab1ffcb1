//! Plain DDPG on one env, without Leave No Trace: warm-up with uniform random actions, then one
//! update per env step from the replay buffer, acting with the policy plus exploration noise.
//! The learning test and quick experiments use it.

use super::{Ddpg, DdpgConfig, Minibatch};
use crate::replay::{DrawRules, Replay, SampleFor};
use lnt_controller::{Phase, Transition};
use lnt_envs::env::Env;
use lnt_nn::PolicyNet;
use lnt_nn::noise::ExplorationNoise;
use lnt_seeding as seeding;
use lnt_shared::ipc::messages::TransitionRecord;
use rand::Rng as _;

/// What a run left behind.
#[derive(Debug)]
pub struct SoloRun {
    /// The trained agent.
    pub agent: Ddpg,
    /// The forward return of every finished training episode.
    pub episode_returns: Vec<f32>,
}

/// Trains a fresh agent for `steps` env steps on `env`. Every random stream comes from `seed`.
pub fn train<E>(env: &mut E, config: &DdpgConfig, steps: usize, seed: u64) -> Result<SoloRun, String>
where
    E: Env<Obs = Vec<f32>, Action = Vec<f32>>,
{
    let (obs_dim, act_dim) = (env.observation_space().size(), env.action_space().size());
    let mut agent = Ddpg::new(
        config,
        obs_dim,
        act_dim,
        seeding::derive(seed, &["solo", "agent"], 0),
    )?;
    let mut replay = Replay::new(obs_dim, act_dim, config.replay_capacity).map_err(|e| e.to_string())?;
    let mut noise = ExplorationNoise::new(config.noise, act_dim, seeding::rng(seed, &["solo", "noise"], 0));
    let mut rng = seeding::rng(seed, &["solo", "sample"], 0);
    let mut batches = vec![Minibatch::new(config.batch_size, obs_dim, act_dim); config.minibatches()];
    let mut obs = env.reset(Some(seeding::derive(seed, &["solo", "env"], 0))).obs;
    let mut action = vec![0.0f32; act_dim];
    let (mut episode_return, mut episode_returns) = (0.0f32, Vec::new());
    for t in 0..steps {
        if t < config.warmup_steps {
            action.iter_mut().for_each(|a| *a = rng.random_range(-1.0..=1.0));
        } else {
            agent.act(&obs, &mut action);
            noise.perturb(&mut action);
        }
        let step = env.step(&action);
        episode_return += step.reward_forward;
        let done = step.terminated || step.truncated;
        let transition = Transition {
            phase: Phase::Forward,
            obs,
            action: action.clone(),
            next_obs: step.obs,
            reward_forward: step.reward_forward,
            reward_reset: step.reward_reset,
            terminated: step.terminated,
            truncated: step.truncated,
            in_reset_region: false,
            truth: step.truth,
        };
        replay
            .push(&TransitionRecord::executed(&transition, agent.updates()))
            .map_err(|e| e.to_string())?;
        obs = transition.next_obs;
        if t + 1 >= config.warmup_steps && replay.len() >= config.batch_size {
            for b in &mut batches {
                replay
                    .sample_into(SampleFor::Forward, DrawRules::default(), b, &mut rng)
                    .map_err(|e| e.to_string())?;
            }
            agent.update(&batches);
        }
        if done {
            episode_returns.push(episode_return);
            episode_return = 0.0;
            obs = env.reset(None).obs;
            noise.reset();
        }
    }
    Ok(SoloRun {
        agent,
        episode_returns,
    })
}

/// The mean forward return of `policy` (no noise) over `episodes` episodes from seeded resets.
pub fn evaluate<E>(policy: &mut PolicyNet, env: &mut E, episodes: usize, seed: u64) -> f32
where
    E: Env<Obs = Vec<f32>, Action = Vec<f32>>,
{
    let mut action = vec![0.0f32; env.action_space().size()];
    let mut total = 0.0f32;
    for e in 0..episodes {
        let mut obs = env
            .reset(Some(seeding::derive(seed, &["evaluate"], e as u64)))
            .obs;
        loop {
            policy.act(&obs, &mut action);
            let step = env.step(&action);
            total += step.reward_forward;
            obs = step.obs;
            if step.terminated || step.truncated {
                break;
            }
        }
    }
    total / episodes as f32
}

#[cfg(test)]
mod tests {
    use super::*;
    use lnt_controller::AbortRule;
    use lnt_envs::point_mass::{PointMass, SPEED};
    use lnt_nn::QEnsemble;

    /// The best policy of the point mass: full speed straight at the goal (per axis), then stay.
    fn optimal_return(env: &mut PointMass, episodes: usize, seed: u64) -> f32 {
        let mut total = 0.0;
        for e in 0..episodes {
            env.reset(Some(seeding::derive(seed, &["evaluate"], e as u64)));
            for _ in 0..env.max_steps() {
                let (p, g) = (env.position(), env.goal());
                let a: Vec<f32> = (0..2).map(|i| ((g[i] - p[i]) / SPEED).clamp(-1.0, 1.0)).collect();
                total += env.step(&a).reward_forward;
            }
        }
        total / episodes as f32
    }

    fn config() -> DdpgConfig {
        DdpgConfig {
            critics: 3,
            hidden1: 64,
            hidden2: 64,
            actor_lr: 1e-3,
            critic_lr: 1e-3,
            tau: 0.005,
            warmup_steps: 500,
            ..DdpgConfig::default()
        }
    }

    #[test]
    fn ddpg_learns_to_reach_the_goal_of_the_point_mass() {
        let mut env = PointMass::new(1);
        let run = train(&mut env, &config(), 3000, 42).unwrap();
        let learned = evaluate(&mut run.agent.policy(), &mut env, 10, 5);
        let best = optimal_return(&mut env, 10, 5);
        let first = run.episode_returns[0];
        println!("return: learned {learned}, optimal {best}, first episode {first}");
        assert!(learned >= 0.97 * best, "learned {learned}, optimal {best}");
        int8_margin_holds_on_trained_critics(&run.agent);
    }

    #[test]
    fn ddpg_with_relu_and_the_action_at_layer_1_learns_the_point_mass() {
        let cfg = DdpgConfig {
            activation: lnt_nn::Activation::Relu,
            critic_action_at: lnt_nn::ActionAt::Layer1,
            ..config()
        };
        for (name, cfg) in [
            (
                "relu",
                DdpgConfig {
                    critic_action_at: lnt_nn::ActionAt::Layer2,
                    ..cfg.clone()
                },
            ),
            (
                "layer1",
                DdpgConfig {
                    activation: lnt_nn::Activation::Tanh,
                    ..cfg.clone()
                },
            ),
            ("both", cfg),
        ] {
            let mut env = PointMass::new(1);
            let run = train(&mut env, &cfg, 3000, 42).unwrap();
            let learned = evaluate(&mut run.agent.policy(), &mut env, 10, 5);
            let best = optimal_return(&mut env, 10, 5);
            println!("{name}: learned {learned}, optimal {best}");
            // ReLU at these small sizes and 3000 steps learns less far than tanh (35-38 of
            // 47.7, the first episode about 20): the test asks that it learns.
            let want = if name == "layer1" { 0.97 } else { 0.7 };
            assert!(
                learned >= want * best,
                "{name}: learned {learned}, optimal {best}"
            );
        }
    }

    /// The int8 ensemble of a trained agent stays within its margin of the f32 one, and the
    /// abort decisions agree, around the values the critics actually take.
    fn int8_margin_holds_on_trained_critics(agent: &Ddpg) {
        let mut ens = QEnsemble::new(agent.layout(), &agent.acting_params());
        let mut rng = seeding::rng(1, &["test", "margin"], 0);
        let (mut fast, mut exact, mut worst) = (Vec::new(), Vec::new(), 0.0f32);
        for _ in 0..2000 {
            let obs: Vec<f32> = (0..2).map(|_| rng.random_range(-1.0..1.0)).collect();
            let act: Vec<f32> = (0..2).map(|_| rng.random_range(-1.0..1.0)).collect();
            let margin = ens.q_values_fast(&obs, &act, &mut fast);
            ens.q_values_exact(&obs, &act, &mut exact);
            for (f, e) in fast.iter().zip(&exact) {
                assert!((f - e).abs() <= margin, "|{f} - {e}| > {margin}");
                worst = worst.max((f - e).abs() / margin);
            }
            let truth = AbortRule::Min.fold(&exact);
            for q_min in [truth - margin, truth - 1e-4, truth, truth + 1e-4, truth + margin] {
                let check = ens.q_values_for_abort(&obs, &act, AbortRule::Min, q_min, &mut fast);
                assert_eq!(check.abort, !AbortRule::Min.approves(&exact, q_min).0);
            }
        }
        println!(
            "trained critics: largest |Q_int8 - Q_f32| / margin {worst}, Q about {}",
            exact[0]
        );
    }

    #[test]
    fn the_same_seed_gives_the_same_parameters_bit_for_bit_on_any_thread_count() {
        let cfg = DdpgConfig {
            warmup_steps: 100,
            per_critic_batches: true,
            ..config()
        };
        let run = |threads: usize, seed: u64| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| train(&mut PointMass::new(3), &cfg, 400, seed).unwrap().agent)
        };
        let bits = |a: &Ddpg| {
            a.params()
                .iter()
                .chain(a.target_params())
                .map(|v| v.to_bits())
                .collect::<Vec<u32>>()
        };
        let a = bits(&run(2, 8));
        assert_eq!(a, bits(&run(2, 8)));
        assert_eq!(a, bits(&run(1, 8)));
        assert_ne!(a, bits(&run(2, 9)));
    }
}
