//! How the learner trains and reports: its section of the configuration, and its checks.

use serde::{Deserialize, Serialize};

/// Which agents learn from each env step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Cadence {
    /// Both agents, whichever policy acted.
    Both,
    /// Only the agent of the phase that acted (as the paper's code did).
    Active,
}

/// How the learner trains and reports.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearnerSection {
    /// Which agents learn from each env step.
    pub cadence: Cadence,
    /// Updates of each learning agent per env step (the update-to-data ratio), times the
    /// agent's `update_scale`. Actors are held back when they run more than `step_slack` steps
    /// ahead of the pacing agent's updates.
    pub updates_per_step: f64,
    /// Env steps the actors may run ahead of the updates (and before the first update).
    pub step_slack: u64,
    /// A parameter snapshot is published every this many updates of the reset agent (or the
    /// forward agent, in the modes without one).
    pub snapshot_every: u64,
    /// The forward policy is evaluated every this many env steps (and at the end).
    pub eval_every: u64,
    /// Env steps of one evaluation (the paper's protocol: a fixed number of steps from the
    /// initial state distribution, a hard reset every episode length, average reward per step).
    pub eval_steps: u64,
    /// Which policy the evaluations run: the forward policy from the task's initial states
    /// (the paper's protocol), or the reset policy from the task's start away from `S_reset`
    /// (§6.6's evaluation of peg insertion, and the default of `--mode reset-only`).
    #[serde(default)]
    pub eval_policy: EvalPolicy,
    /// Reset attempts of each reset evaluation (runs that train both agents; 0 turns it off):
    /// the deterministic reset policy from where deterministic forward episodes end
    /// (`evaluator/src/reset_eval.rs`). It does not change training.
    #[serde(default = "default_reset_eval_attempts")]
    pub reset_eval_attempts: u64,
    /// Seconds between checkpoints (one is also written at the end).
    pub checkpoint_every_s: u64,
    /// Seconds between rows of `metrics.csv`.
    pub report_every_s: f64,
}

pub(super) fn default_reset_eval_attempts() -> u64 {
    10
}

/// What the evaluations run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EvalPolicy {
    /// The forward policy from the initial states; the score is the forward reward per step.
    #[default]
    Forward,
    /// The reset policy from the task's away start (`task.start = "away"`), in reset episodes
    /// of `T_r` steps; the score is the reset reward per step.
    Reset,
}

impl LearnerSection {
    /// Checks the section for a run of `actors` actors, naming the first field that cannot work.
    pub(super) fn check(&self, actors: usize) -> Result<(), String> {
        if (self.step_slack as usize) < actors {
            return Err(format!(
                "step_slack must be at least the number of actors ({}), got {}: an actor would never be allowed a step",
                actors, self.step_slack
            ));
        }
        if !(self.updates_per_step.is_finite()
            && self.updates_per_step > 0.0
            && self.updates_per_step <= 64.0)
        {
            return Err(format!(
                "updates_per_step must lie in (0, 64], got {}",
                self.updates_per_step
            ));
        }
        if self.snapshot_every == 0 || self.eval_every == 0 || self.eval_steps == 0 {
            return Err("snapshot_every, eval_every and eval_steps must be at least 1".into());
        }
        if self.checkpoint_every_s == 0 {
            return Err(
                "checkpoint_every_s must be at least 1 (a checkpoint is also written at the end)".into(),
            );
        }
        if !(self.report_every_s.is_finite() && self.report_every_s > 0.0) {
            return Err(format!(
                "report_every_s must be a positive number, got {}",
                self.report_every_s
            ));
        }
        Ok(())
    }
}
