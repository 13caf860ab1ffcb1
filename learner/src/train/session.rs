//! What a training run does around the learner, the same in its process and in-process:
//! evaluations at fixed env-step points, `metrics.csv` and TensorBoard rows, periodic
//! checkpoints, the progress display, and at the end `summary.json` and the figures.

use super::checkpointing;
use super::diagnostics;
use super::error::TrainError;
use super::eval_worker::EvalWorker;
use super::learner::Learner;
use super::progress::ProgressDisplay;
use super::report::{HistoryPoint, TrainSummary};
use crate::metrics::recent::Recent;
use crate::metrics::{MetricsRow, MetricsSink};
use crate::replay::SavedReplay;
use iceoryx2::service::Service;
use lnt_evaluator::protocol::{Evaluation, Evaluator};
use lnt_seeding as seeding;
use lnt_shared::checkpoint::Checkpoint;
use lnt_shared::profile;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Seconds between heartbeats to the actors.
const HEARTBEAT: Duration = Duration::from_secs(1);

/// The run's bookkeeping.
pub struct Session {
    run_dir: PathBuf,
    started: Instant,
    metrics: MetricsSink,
    evals: Option<EvalWorker>,
    eval_history: Vec<(u64, f64)>,
    history: Vec<HistoryPoint>,
    next_eval: u64,
    last_report: (Instant, u64, u64),
    last_heartbeat: Instant,
    last_checkpoint: Instant,
    /// What the last checkpoint holds of the replay: the segments the next one keeps.
    saved_replay: SavedReplay,
    progress: ProgressDisplay,
    recent: Recent,
}

impl Session {
    /// Opens the run's files in `run_dir` and starts the evaluator thread; a resumed run goes on
    /// from its checkpoint's history and clock (and its replay is the checkpoint's); both write
    /// a checkpoint at once.
    pub fn start<S: Service>(
        run_dir: &Path,
        learner: &Learner<S>,
        resumed: Option<&Checkpoint>,
    ) -> Result<Self, TrainError> {
        let saved_replay = resumed.map(SavedReplay::of).transpose()?.unwrap_or_default();
        let resumed = resumed.map(|c| &c.manifest);
        let c = learner.config();
        let metrics = MetricsSink::open(run_dir, resumed.map(|m| m.env_steps)).map_err(|e| {
            TrainError::Io(format!("cannot open the metrics in '{}': {e}", run_dir.display()))
        })?;
        let eval_seed = seeding::derive(c.run.seed, &["evaluator"], 0);
        let evaluator = Evaluator::of_run(c, learner.layout(), c.learner.eval_steps, eval_seed)
            .map_err(TrainError::Io)?;
        let evals = EvalWorker::start(evaluator, *learner.layout()).map_err(TrainError::Io)?;
        let progress = ProgressDisplay::new(c.run.steps);
        let now = Instant::now();
        let every = c.learner.eval_every;
        let (eval_history, history, offset) = match resumed {
            Some(m) => (
                m.eval_history.clone(),
                m.history
                    .iter()
                    .map(
                        |&(env_steps, hard_resets, status_quo_hard_resets, early_aborts)| HistoryPoint {
                            env_steps,
                            hard_resets,
                            status_quo_hard_resets,
                            early_aborts,
                        },
                    )
                    .collect(),
                Duration::from_secs_f64(m.wall_s),
            ),
            None => (Vec::new(), Vec::new(), Duration::ZERO),
        };
        let steps = learner.counters().env_steps();
        let mut session = Session {
            run_dir: run_dir.to_path_buf(),
            started: now.checked_sub(offset).unwrap_or(now),
            metrics,
            evals: Some(evals),
            eval_history,
            history,
            next_eval: (steps / every + 1) * every,
            last_report: (now, 0, 0),
            last_heartbeat: now,
            last_checkpoint: now,
            saved_replay,
            progress,
            recent: Recent::new(learner.counters()),
        };
        // A checkpoint at once (of a new run: the fresh networks and an empty replay; of a
        // resumed one: what it loaded, its replay segments kept, its budget as now given) makes
        // a learner that dies at any moment resume to the run as it was started.
        session.checkpoint(learner)?;
        Ok(session)
    }

    /// Seconds since the run started.
    pub fn wall_s(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    fn request_eval<S: Service>(&mut self, learner: &Learner<S>) {
        let n = learner.counters();
        self.history.push(HistoryPoint {
            env_steps: n.env_steps(),
            hard_resets: n.hard_resets,
            status_quo_hard_resets: n.status_quo_hard_resets,
            early_aborts: n.early_aborts,
        });
        let snapshot = learner.current_snapshot();
        if let Some(w) = &mut self.evals {
            w.request(n.env_steps(), snapshot);
        }
    }

    /// The evaluations finished since the last call, into the history; the newest of them.
    fn collect(&mut self) -> Result<Option<Evaluation>, TrainError> {
        let done = match self.evals.as_mut() {
            Some(w) => w.finished().map_err(eval_failed)?,
            None => Vec::new(),
        };
        self.eval_history
            .extend(done.iter().map(|(at, e)| (*at, e.reward_per_step)));
        Ok(done.last().map(|(_, e)| *e))
    }

    /// Everything due after one poll of the learner: evaluations, reports, heartbeats, checkpoints.
    pub fn tick<S: Service>(&mut self, learner: &mut Learner<S>) -> Result<(), TrainError> {
        let steps = learner.counters().env_steps();
        // The evaluation at the budget waits for the end, after the updates the last steps
        // paid for, so that the final evaluation scores the policy the run saves.
        if steps >= self.next_eval && steps < learner.config().run.steps {
            profile::timed("learner", "request evaluation", || self.request_eval(learner));
            let every = learner.config().learner.eval_every;
            self.next_eval = (steps / every + 1) * every;
        }
        let fresh = self.collect()?;
        let now = Instant::now();
        if now.duration_since(self.last_heartbeat) >= HEARTBEAT {
            self.last_heartbeat = now;
            learner.heartbeat()?;
        }
        let every = Duration::from_secs_f64(learner.config().learner.report_every_s);
        if fresh.is_some() || now.duration_since(self.last_report.0) >= every {
            profile::timed("learner", "metrics", || self.report(learner, fresh.as_ref()))?;
        }
        if now.duration_since(self.last_checkpoint).as_secs() >= learner.config().learner.checkpoint_every_s {
            self.last_checkpoint = now;
            let _s = profile::scope("learner", "checkpoint");
            self.checkpoint(learner)?;
        }
        Ok(())
    }

    /// Writes the checkpoint.
    fn checkpoint<S: Service>(&mut self, learner: &Learner<S>) -> Result<(), TrainError> {
        let (saved, _) = checkpointing::write(
            &self.run_dir,
            learner,
            &self.saved_replay,
            &self.eval_history,
            &self.history,
            self.wall_s(),
        )?;
        self.saved_replay = saved;
        Ok(())
    }

    /// A row of `metrics.csv` and TensorBoard, with the evaluation `eval` (and its reset
    /// evaluation) if one finished since the last row.
    fn report<S: Service>(
        &mut self,
        learner: &mut Learner<S>,
        eval: Option<&Evaluation>,
    ) -> Result<(), TrainError> {
        let now = Instant::now();
        let n = learner.counters();
        let (fu, ru) = learner.updates();
        let (t0, s0, u0) = self.last_report;
        let dt = now.duration_since(t0).as_secs_f64().max(1e-9);
        let row = MetricsRow {
            wall_s: self.wall_s(),
            env_steps: n.env_steps(),
            forward_steps: n.forward_steps,
            reset_steps: n.reset_steps,
            learner_updates: fu + ru,
            hard_resets: n.hard_resets,
            early_aborts: n.early_aborts,
            status_quo_hard_resets: n.status_quo_hard_resets,
            irreversible_entries: n.irreversible_entries,
            irreversible_entries_reset: n.irreversible_entries_reset,
            reset_success_rate: n.reset_success_rate(),
            forward_episode_length: n.mean_forward_episode_length(),
            reset_q_spread: diagnostics::reset_q_spread(learner, 32),
            env_steps_per_s: (n.env_steps().saturating_sub(s0)) as f64 / dt,
            updates_per_s: (fu + ru).saturating_sub(u0) as f64 / dt,
            policy_lag: learner.take_policy_lag(),
            ..MetricsRow::default()
        }
        .with_recent(self.recent.report(n))
        .with_reset_origins(&n)
        .with_evaluation(eval)
        .with_reset_evaluation(eval.and_then(|e| e.resets.as_ref()));
        self.metrics
            .write(&row)
            .map_err(|e| TrainError::Io(format!("cannot write metrics: {e}")))?;
        self.last_report = (now, n.env_steps(), fu + ru);
        let last_eval = self.eval_history.last().map(|e| e.1);
        let msg = format!(
            "| eval {} | hard resets {} (status quo for the forward steps {}) | aborts {} | {:.0} steps/s {:.0} upd/s",
            last_eval.map_or_else(|| "-".into(), |r| format!("{r:.3}")),
            n.hard_resets,
            n.status_quo_hard_resets,
            n.early_aborts,
            row.env_steps_per_s,
            row.updates_per_s
        );
        let wall_s = self.wall_s();
        self.progress.show(n.env_steps(), learner.work(), wall_s, &msg);
        Ok(())
    }

    /// The end: a last evaluation, a checkpoint, `summary.json`, the figures.
    pub fn finish<S: Service>(
        mut self,
        learner: &mut Learner<S>,
        interrupted: bool,
    ) -> Result<TrainSummary, TrainError> {
        let steps = learner.counters().env_steps();
        if self.history.last().is_none_or(|h| h.env_steps != steps) {
            self.request_eval(learner);
        }
        let done = match self.evals.take() {
            Some(w) => w.drain().map_err(eval_failed)?,
            None => Vec::new(),
        };
        self.eval_history
            .extend(done.iter().map(|(at, e)| (*at, e.reward_per_step)));
        self.checkpoint(learner)?;
        let wall_s = self.wall_s();
        let last = done.last().map(|(_, e)| *e);
        self.report(learner, last.as_ref())?;
        self.progress.finish();
        let summary = TrainSummary::of(
            learner,
            (&self.eval_history, last.as_ref()),
            &self.history,
            wall_s,
            interrupted,
        );
        summary.write(&self.run_dir)?;
        Ok(summary)
    }
}

/// An evaluation that failed in the env's Python: the user's env or hooks are wrong.
fn eval_failed(e: String) -> TrainError {
    TrainError::Task(lnt_envs::task::TaskError::Unavailable(e))
}
