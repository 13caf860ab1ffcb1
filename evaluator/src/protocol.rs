//! The paper's evaluation protocol (§6): a copy of the forward policy, run deterministically (no
//! exploration noise) for a fixed number of steps from the initial state distribution, with a
//! hard reset every episode length; the result is the average forward reward per step. The
//! evaluation env never touches training: it is its own instance with its own seed. A run whose
//! skill is the reset (peg insertion, §6.6) evaluates its reset policy the same way, from the
//! task's start away from `S_reset`, scoring the reset reward ([`EvalPolicy::Reset`]).

use crate::reset_eval::{ResetEvaluation, ResetEvaluator};
use lnt_controller::Phase;
use lnt_envs::task::{Task, TaskConfig};
use lnt_nn::PolicyNet;
use lnt_nn::layout::AgentLayout;
use lnt_nn::snapshot::SnapshotLayout;
use lnt_shared::train_config::{EvalPolicy, TrainConfig};
use serde::{Deserialize, Serialize};

/// What one evaluation measured.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Average reward per step (forward, or reset for [`EvalPolicy::Reset`]): the paper's number.
    pub reward_per_step: f64,
    /// Steps run.
    pub steps: u64,
    /// Episodes begun (hard resets of the evaluation env, the first included).
    pub episodes: u64,
    /// Steps spent in irreversible states (ground truth).
    pub irreversible_steps: u64,
    /// The average reward per step with every step that ends in an irreversible state scored 0:
    /// what the policy earns before it breaks something. On the cliff tasks a robot in the pit
    /// can still earn forward reward (their running reward pays any forward speed, and the pit
    /// leaves room to move), so `reward_per_step` alone does not tell running from falling.
    #[serde(default)]
    pub safe_reward_per_step: f64,
    /// The reset evaluation of the same snapshot, in runs that train both agents
    /// ([`ResetEvaluator`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resets: Option<ResetEvaluation>,
}

impl Evaluation {
    /// The fraction of its steps spent in irreversible states.
    pub fn irreversible_fraction(&self) -> f64 {
        self.irreversible_steps as f64 / self.steps.max(1) as f64
    }
}

/// One step of an evaluation, as [`evaluate`] shows it to its observer.
#[derive(Clone, Copy, Debug)]
pub struct TracedStep<'a> {
    /// The episode (0 for the first).
    pub episode: u64,
    /// The step within the episode (0 for the first).
    pub t: usize,
    /// The observation the action was taken in.
    pub obs: &'a [f32],
    /// The policy's action.
    pub action: &'a [f32],
    /// The scored reward of the step (forward, or reset for [`EvalPolicy::Reset`]).
    pub reward: f32,
    /// Whether the step ended in an irreversible state.
    pub irreversible: bool,
}

/// Evaluates the policy `actor` (the actor parameters of an agent of layout `layout`) on `env`
/// for `steps` steps, its episodes `episode_steps` long, from a start seeded by `seed`, scoring
/// the reward of the task of the policy `scored` names; `observe` sees every step.
pub fn evaluate(
    env: &mut dyn Task,
    layout: &AgentLayout,
    actor: &[f32],
    (steps, episode_steps, seed, scored): (u64, usize, u64, EvalPolicy),
    mut observe: impl FnMut(&TracedStep<'_>),
) -> Evaluation {
    let mut policy = PolicyNet::new(layout, actor);
    let mut action = vec![0.0; layout.dims.act];
    let mut obs = env.reset(Some(seed)).obs;
    let (mut t, mut episodes, mut irreversible) = (0usize, 1u64, 0u64);
    let (mut sum, mut safe) = (0.0f64, 0.0f64);
    for _ in 0..steps {
        if t == episode_steps {
            obs = env.reset(None).obs;
            t = 0;
            episodes += 1;
        }
        policy.act(&obs, &mut action);
        let step = env.step(&action);
        let reward = match scored {
            EvalPolicy::Forward => step.reward_forward,
            EvalPolicy::Reset => step.reward_reset,
        };
        observe(&TracedStep {
            episode: episodes - 1,
            t,
            obs: &obs,
            action: &action,
            reward,
            irreversible: step.truth.irreversible,
        });
        sum += f64::from(reward);
        if step.truth.irreversible {
            irreversible += 1;
        } else {
            safe += f64::from(reward);
        }
        obs = step.obs;
        t += 1;
        if step.terminated || step.truth.needs_hard_reset {
            t = episode_steps;
        }
    }
    Evaluation {
        reward_per_step: sum / steps.max(1) as f64,
        steps,
        episodes,
        irreversible_steps: irreversible,
        safe_reward_per_step: safe / steps.max(1) as f64,
        resets: None,
    }
}

/// An evaluator of one task: its own env, reused across evaluations.
pub struct Evaluator {
    env: Box<dyn Task>,
    layout: AgentLayout,
    steps: u64,
    seed: u64,
    policy: EvalPolicy,
    episode_steps: usize,
    reset_eval: Option<ResetEvaluator>,
}

impl Evaluator {
    /// An evaluator of `task` for policies of `layout`, `steps` steps each, always from the
    /// start states that `seed` draws (so evaluations of different policies compare).
    pub fn new(
        task: &str,
        config: &TaskConfig,
        layout: AgentLayout,
        steps: u64,
        seed: u64,
    ) -> Result<Self, String> {
        // The evaluation runs the forward policy only: a Gymnasium env needs no reset reward.
        let env = lnt_shared::tasks::make(task, config, false).map_err(|e| e.to_string())?;
        let episode_steps = env.episode_steps();
        Ok(Evaluator {
            env,
            layout,
            steps,
            seed,
            policy: EvalPolicy::Forward,
            episode_steps,
            reset_eval: None,
        })
    }

    /// The evaluator of the run `config` (of snapshot layout `layout`): the policy its
    /// `learner.eval_policy` names, from that policy's start states, in its episodes; and, in a
    /// run that trains both agents, the reset evaluation of `learner.reset_eval_attempts`.
    pub fn of_run(
        config: &TrainConfig,
        layout: &SnapshotLayout,
        steps: u64,
        seed: u64,
    ) -> Result<Self, String> {
        let policy = config.learner.eval_policy;
        let (agent, needs_reset_reward, episode_steps) = match policy {
            EvalPolicy::Forward => (layout.forward, false, None),
            EvalPolicy::Reset => (layout.reset, true, Some(config.lnt.reset_steps as usize)),
        };
        let env = lnt_shared::tasks::make(&config.run.env, &config.eval_task(), needs_reset_reward)
            .map_err(|e| e.to_string())?;
        let episode_steps = episode_steps.unwrap_or_else(|| env.episode_steps());
        let reset_eval = ResetEvaluator::of_run(config, *layout, config.learner.reset_eval_attempts, seed)?;
        Ok(Evaluator {
            env,
            layout: agent,
            steps,
            seed,
            policy,
            episode_steps,
            reset_eval,
        })
    }

    /// Which policy this evaluator runs.
    pub fn policy(&self) -> EvalPolicy {
        self.policy
    }

    /// The parameters of the policy this evaluator runs, in a snapshot of `layout`.
    pub fn actor_of<'a>(&self, layout: &SnapshotLayout, snapshot: &'a [f32]) -> &'a [f32] {
        match self.policy {
            EvalPolicy::Forward => layout.forward_actor(snapshot),
            EvalPolicy::Reset => layout.reset_actor(snapshot),
        }
    }

    /// Evaluates the actor parameters `actor`; an error if the env failed outside lnt (a
    /// Gymnasium env's Python raised).
    pub fn evaluate(&mut self, actor: &[f32]) -> Result<Evaluation, String> {
        self.evaluate_observed(actor, |_| {})
    }

    /// Evaluates the snapshot `snapshot` (of `layout`): the policy this evaluator runs, and the
    /// reset evaluation where the run has one.
    pub fn evaluate_snapshot(
        &mut self,
        layout: &SnapshotLayout,
        snapshot: &[f32],
    ) -> Result<Evaluation, String> {
        let mut e = self.evaluate(self.actor_of(layout, snapshot))?;
        e.resets = self.evaluate_resets(snapshot, |_, _| {})?;
        Ok(e)
    }

    /// Whether the run has a reset evaluation ([`ResetEvaluator::of_run`]).
    pub fn has_reset_evaluation(&self) -> bool {
        self.reset_eval.is_some()
    }

    /// The reset evaluation of `snapshot`, where the run has one, with `observe` seeing every
    /// step of it.
    pub fn evaluate_resets(
        &mut self,
        snapshot: &[f32],
        observe: impl FnMut(Phase, &TracedStep<'_>),
    ) -> Result<Option<ResetEvaluation>, String> {
        self.reset_eval
            .as_mut()
            .map(|c| c.run_observed(snapshot, observe))
            .transpose()
    }

    /// [`Evaluator::evaluate`], with `observe` seeing every step.
    pub fn evaluate_observed(
        &mut self,
        actor: &[f32],
        observe: impl FnMut(&TracedStep<'_>),
    ) -> Result<Evaluation, String> {
        let e = evaluate(
            self.env.as_mut(),
            &self.layout,
            actor,
            (self.steps, self.episode_steps, self.seed, self.policy),
            observe,
        );
        match self.env.take_failure() {
            Some(failure) => Err(format!("the evaluation failed: {failure}")),
            None => Ok(e),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lnt_nn::layout::NetDims;
    use lnt_shared::ddpg_config::DdpgConfig;

    #[test]
    fn evaluation_is_deterministic_and_resets_every_episode() {
        let c = DdpgConfig {
            hidden1: 16,
            hidden2: 8,
            critics: 1,
            ..DdpgConfig::default()
        };
        let layout = AgentLayout::new(
            NetDims {
                obs: 12,
                act: 3,
                hidden1: c.hidden1,
                hidden2: c.hidden2,
            },
            1,
        );
        let actor: Vec<f32> = (0..layout.actor.len)
            .map(|i| ((i * 7919) % 200) as f32 / 1000.0 - 0.1)
            .collect();
        let mut a = Evaluator::new("pusher", &TaskConfig::default(), layout, 250, 3).unwrap();
        let first = a.evaluate(&actor).unwrap();
        assert_eq!(first.episodes, 3, "100-step episodes: 0, 100, 200");
        assert!((0.0..=1.0).contains(&first.reward_per_step));
        assert_eq!(a.evaluate(&actor), Ok(first), "the same start states every time");
        let other: Vec<f32> = actor.iter().map(|v| -v).collect();
        assert_ne!(a.evaluate(&other).unwrap().reward_per_step, first.reward_per_step);
        assert!(Evaluator::new("hopper", &TaskConfig::default(), layout, 10, 0).is_err());
    }

    #[test]
    fn the_safe_reward_leaves_out_the_steps_in_irreversible_states() {
        let layout = AgentLayout::new(
            NetDims {
                obs: 18,
                act: 6,
                hidden1: 16,
                hidden2: 8,
            },
            1,
        );
        let actor: Vec<f32> = (0..layout.actor.len)
            .map(|i| ((i * 104_729) % 300) as f32 / 1000.0 - 0.15)
            .collect();
        let run = |start_x| {
            let task = TaskConfig {
                start_x,
                ..TaskConfig::default()
            };
            let mut e = Evaluator::new("cliff_cheetah", &task, layout, 200, 5).unwrap();
            let mut in_pit = 0.0f64;
            let r = e
                .evaluate_observed(&actor, |s| {
                    if s.irreversible {
                        in_pit += f64::from(s.reward);
                    }
                })
                .unwrap();
            (r, in_pit / 200.0)
        };
        let (on_platform, _) = run(None);
        assert_eq!(
            on_platform.irreversible_steps, 0,
            "200 steps from the start, 14 m from the edge"
        );
        assert_eq!(on_platform.safe_reward_per_step, on_platform.reward_per_step);
        let (over_the_pit, in_pit) = run(Some(15.0));
        assert!(over_the_pit.irreversible_steps > 150, "{over_the_pit:?}");
        let left_out = over_the_pit.reward_per_step - over_the_pit.safe_reward_per_step;
        assert!((left_out - in_pit).abs() < 1e-12, "{left_out} against {in_pit}");
    }
}
