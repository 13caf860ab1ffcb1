//! The reset evaluation, beside the paper's forward protocol: does the reset policy undo what the
//! forward policy does, and does the reset ensemble know how well it will?
//!
//! The states it resets from are the ends of forward episodes run as Leave No Trace runs them,
//! deterministically: from the evaluation's seeded start states, the forward policy (no noise)
//! acts for `T_f` steps, each action first approved by the reset ensemble against `Q_min` (the
//! run's abort rule, armed when the ensemble deems the episode's start safe), so an episode ends
//! where an early abort or the time limit ends it. From each end the deterministic reset policy
//! acts for `T_r` steps. Counted: the attempts that reach `S_reset` (after `reset_min_steps`), the
//! steps they took, and, at each attempt's start `s`, the ensemble's mean and spread of
//! `Q(s, π_r(s))` against the discounted reset return the attempt obtained (in the critics'
//! units, with the ensemble's mean value of the last state as the tail beyond `T_r`).
//!
//! The set of states is fixed for a given forward policy (the same seeds every evaluation), so
//! evaluations of different reset policies after the same forward policy compare.

use crate::protocol::TracedStep;
use lnt_controller::{AbortRule, AttemptOrigin, Phase};
use lnt_envs::env::Step;
use lnt_envs::task::Task;
use lnt_nn::snapshot::SnapshotLayout;
use lnt_nn::{PolicyNet, QEnsemble, ValueOffset};
use lnt_seeding as seeding;
use lnt_shared::ddpg_config::DdpgConfig;
use lnt_shared::train_config::TrainConfig;
use serde::{Deserialize, Serialize};

/// What one reset evaluation measured.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResetEvaluation {
    /// Reset attempts run (one per forward episode).
    pub attempts: u64,
    /// Attempts that reached `S_reset`.
    pub successes: u64,
    /// Attempts that began in an irreversible state.
    pub irreversible_starts: u64,
    /// Attempts whose forward episode an early abort ended.
    pub aborted_starts: u64,
    /// Mean steps to reach `S_reset`, over the attempts that did (`None` if none did).
    pub steps_to_reset: Option<f64>,
    /// Mean over attempts of the ensemble's mean `Q(s, π_r(s))` at the attempt's start.
    pub q_start: f64,
    /// Mean over attempts of the ensemble's standard deviation there.
    pub q_spread: f64,
    /// Mean over attempts of the discounted reset return obtained, in the critics' units.
    pub return_obtained: f64,
}

impl ResetEvaluation {
    /// The fraction of attempts that reached `S_reset`.
    pub fn success_rate(&self) -> f64 {
        self.successes as f64 / self.attempts.max(1) as f64
    }
}

/// The reset evaluation of one run: its own env of the run's task, and its settings.
pub struct ResetEvaluator {
    env: Box<dyn Task>,
    layout: SnapshotLayout,
    attempts: u64,
    forward_steps: usize,
    reset_steps: usize,
    reset_min_steps: usize,
    reset_reward_min: f32,
    abort: (AbortRule, f32),
    reset_agent: DdpgConfig,
    value_offset: Option<ValueOffset>,
    seed: u64,
}

impl ResetEvaluator {
    /// The reset evaluation of the run `config` (of snapshot layout `layout`), `attempts`
    /// attempts from the start states `seed` draws; `Ok(None)` where it means nothing: a run
    /// that does not train both agents, or `attempts` 0. An error if the env cannot be made.
    pub fn of_run(
        config: &TrainConfig,
        layout: SnapshotLayout,
        attempts: u64,
        seed: u64,
    ) -> Result<Option<Self>, String> {
        let mode = config.lnt.mode;
        if !(mode.trains_forward() && mode.trains_reset()) || attempts == 0 {
            return Ok(None);
        }
        let env = lnt_shared::tasks::make(&config.run.env, &config.task, true).map_err(|e| e.to_string())?;
        Ok(Some(ResetEvaluator {
            env,
            layout,
            attempts,
            forward_steps: config.lnt.forward_steps as usize,
            reset_steps: config.lnt.reset_steps as usize,
            reset_min_steps: config.lnt.reset_min_steps as usize,
            reset_reward_min: config.lnt.reset_reward_min,
            abort: (config.lnt.abort_rule, config.lnt.q_min),
            reset_agent: config.reset.clone(),
            value_offset: config.reset_value_offset().map_err(|e| e.to_string())?,
            seed: seeding::derive(seed, &["reset-check"], 0),
        }))
    }

    /// Runs the evaluation of `snapshot`; an error if the env failed outside lnt (a Gymnasium
    /// env's Python raised).
    pub fn run(&mut self, snapshot: &[f32]) -> Result<ResetEvaluation, String> {
        self.run_observed(snapshot, |_, _| {})
    }

    /// [`ResetEvaluator::run`], with `observe` seeing every step of both phases (the episode is
    /// the attempt, the reward the reset reward).
    pub fn run_observed(
        &mut self,
        snapshot: &[f32],
        mut observe: impl FnMut(Phase, &TracedStep<'_>),
    ) -> Result<ResetEvaluation, String> {
        let e = self.attempts_of(snapshot, &mut observe);
        match self.env.take_failure() {
            Some(failure) => Err(format!("the reset evaluation failed: {failure}")),
            None => Ok(e),
        }
    }

    fn attempts_of(
        &mut self,
        snapshot: &[f32],
        observe: &mut dyn FnMut(Phase, &TracedStep<'_>),
    ) -> ResetEvaluation {
        let env = self.env.as_mut();
        let l = &self.layout;
        let mut forward = PolicyNet::new(&l.forward, l.forward_actor(snapshot));
        let mut reset = PolicyNet::new(&l.reset, l.reset_actor(snapshot));
        let mut ensemble =
            QEnsemble::new(&l.reset, l.reset_arena(snapshot)).with_offset(self.value_offset.clone());
        let mut action = vec![0.0; l.forward.dims.act];
        let mut reset_action = vec![0.0; l.reset.dims.act];
        let mut q = Vec::new();
        let gamma = f64::from(self.reset_agent.gamma);
        let mut out = Tally::default();
        for i in 0..self.attempts {
            // The forward episode, under the abort check.
            let start = env.reset(Some(seeding::derive(self.seed, &["episode"], i)));
            let mut obs = start.obs;
            let (rule, q_min) = self.abort;
            reset.act(&obs, &mut reset_action);
            ensemble.q_values_exact(&obs, &reset_action, &mut q);
            let armed = rule != AbortRule::None && rule.approves(&q, q_min).0;
            let (mut reset_reward, mut irreversible) = (start.reward_reset, start.truth.irreversible);
            let mut aborted = false;
            for t in 0..self.forward_steps {
                forward.act(&obs, &mut action);
                if armed {
                    ensemble.q_values_exact(&obs, &action, &mut q);
                    if !rule.approves(&q, q_min).0 {
                        aborted = true;
                        break;
                    }
                }
                let step = env.step(&action);
                let traced = traced(i, t, (&obs, &action), &step);
                observe(Phase::Forward, &traced);
                (obs, reset_reward, irreversible) = (step.obs, step.reward_reset, step.truth.irreversible);
                if step.terminated || step.truth.needs_hard_reset {
                    break;
                }
            }
            // The reset attempt from where it ended.
            let inside = reset_reward > self.reset_reward_min;
            let origin = AttemptOrigin::of(reset_reward, inside, irreversible, self.reset_reward_min);
            reset.act(&obs, &mut reset_action);
            ensemble.q_values_exact(&obs, &reset_action, &mut q);
            let (q_mean, q_std) = mean_std(&q);
            let mut reached = (inside && self.reset_min_steps == 0).then_some(0);
            let (mut ret, mut discount) = (0.0f64, 1.0f64);
            for t in 0..self.reset_steps {
                reset.act(&obs, &mut reset_action);
                let step = env.step(&reset_action);
                let traced = traced(i, t, (&obs, &reset_action), &step);
                observe(Phase::Reset, &traced);
                let r = self
                    .reset_agent
                    .learning_reward(step.reward_reset, self.reset_reward_min);
                ret += discount * f64::from(self.reset_agent.learned_reward(r));
                discount *= gamma;
                obs = step.obs;
                if reached.is_none()
                    && t + 1 >= self.reset_min_steps
                    && step.reward_reset > self.reset_reward_min
                {
                    reached = Some(t + 1);
                }
                if step.truth.needs_hard_reset {
                    break;
                }
            }
            reset.act(&obs, &mut reset_action);
            ensemble.q_values_exact(&obs, &reset_action, &mut q);
            ret += discount * mean_std(&q).0;
            out.add(
                reached,
                origin == AttemptOrigin::Irreversible,
                aborted,
                (q_mean, q_std, ret),
            );
        }
        out.finish()
    }
}

/// The step `t` of attempt `attempt`, taken in `obs` with `action`, as an observer sees it (the
/// reward is the reset reward in both phases).
fn traced<'a>(
    attempt: u64,
    t: usize,
    (obs, action): (&'a [f32], &'a [f32]),
    step: &Step<Vec<f32>>,
) -> TracedStep<'a> {
    TracedStep {
        episode: attempt,
        t,
        obs,
        action,
        reward: step.reward_reset,
        irreversible: step.truth.irreversible,
    }
}

/// Sums over attempts.
#[derive(Default)]
struct Tally {
    attempts: u64,
    successes: u64,
    irreversible: u64,
    aborted: u64,
    steps: u64,
    q: f64,
    spread: f64,
    ret: f64,
}

impl Tally {
    fn add(
        &mut self,
        reached: Option<usize>,
        irreversible: bool,
        aborted: bool,
        (q, spread, ret): (f64, f64, f64),
    ) {
        self.attempts += 1;
        self.irreversible += u64::from(irreversible);
        self.aborted += u64::from(aborted);
        if let Some(t) = reached {
            self.successes += 1;
            self.steps += t as u64;
        }
        self.q += q;
        self.spread += spread;
        self.ret += ret;
    }

    fn finish(self) -> ResetEvaluation {
        let n = self.attempts.max(1) as f64;
        ResetEvaluation {
            attempts: self.attempts,
            successes: self.successes,
            irreversible_starts: self.irreversible,
            aborted_starts: self.aborted,
            steps_to_reset: (self.successes > 0).then(|| self.steps as f64 / self.successes as f64),
            q_start: self.q / n,
            q_spread: self.spread / n,
            return_obtained: self.ret / n,
        }
    }
}

/// The mean and the (population) standard deviation of `x`; (0, 0) if empty.
fn mean_std(x: &[f32]) -> (f64, f64) {
    if x.is_empty() {
        return (0.0, 0.0);
    }
    let n = x.len() as f64;
    let mean = x.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    let var = x.iter().map(|&v| (f64::from(v) - mean).powi(2)).sum::<f64>() / n;
    (mean, var.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    use lnt_controller::Mode;
    use lnt_shared::train_config::{Overrides, Preset};

    fn config(mode: Mode) -> TrainConfig {
        let o = Overrides {
            env: Some("pusher".into()),
            mode: Some(mode),
            ..Overrides::default()
        };
        TrainConfig::resolve(Preset::Quick, &o, "reset-check").unwrap()
    }

    #[test]
    fn runs_only_where_both_agents_learn_and_repeats_itself() {
        let c = config(Mode::Lnt);
        let layout = c.snapshot_layout(12, 3);
        assert!(
            ResetEvaluator::of_run(&config(Mode::StatusQuo), layout, 4, 1)
                .unwrap()
                .is_none()
        );
        assert!(ResetEvaluator::of_run(&c, layout, 0, 1).unwrap().is_none());
        let snapshot: Vec<f32> = (0..layout.floats())
            .map(|i| ((i * 7919) % 200) as f32 / 2000.0 - 0.05)
            .collect();
        let mut check = ResetEvaluator::of_run(&c, layout, 4, 1).unwrap().unwrap();
        let (mut forward, mut reset) = (0, 0);
        let e = check
            .run_observed(&snapshot, |phase, _| match phase {
                Phase::Forward => forward += 1,
                Phase::Reset => reset += 1,
            })
            .unwrap();
        assert_eq!(e.attempts, 4);
        assert!(e.successes <= 4 && e.aborted_starts <= 4);
        assert_eq!(reset, 4 * 100, "T_r = 100 steps from every forward episode's end");
        assert!(forward <= 4 * 100);
        assert!(e.q_start.is_finite() && e.return_obtained.is_finite() && e.q_spread >= 0.0);
        assert_eq!(check.run(&snapshot).unwrap(), e, "the same states every time");
    }

    #[test]
    fn mean_and_spread() {
        assert_eq!(mean_std(&[]), (0.0, 0.0));
        assert_eq!(mean_std(&[2.0, 4.0]), (3.0, 1.0));
    }

    #[test]
    fn tally_averages_steps_over_successes_only() {
        let mut t = Tally::default();
        t.add(Some(10), false, true, (5.0, 1.0, 4.0));
        t.add(None, true, false, (3.0, 3.0, 0.0));
        t.add(Some(30), false, false, (1.0, 2.0, 2.0));
        let e = t.finish();
        assert_eq!(
            (e.attempts, e.successes, e.irreversible_starts, e.aborted_starts),
            (3, 2, 1, 1)
        );
        assert_eq!(e.steps_to_reset, Some(20.0));
        assert_eq!((e.q_start, e.q_spread, e.return_obtained), (3.0, 2.0, 2.0));
        assert!((e.success_rate() - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(Tally::default().finish().steps_to_reset, None);
    }
}
