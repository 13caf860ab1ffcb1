//! The end of a training run: `summary.json` and the paper-style figures (evaluation reward and
//! cumulative hard resets against env steps).

use super::error::TrainError;
use super::learner::Learner;
use crate::plot::{self, Axes, Chart, PAGE, PALETTE, err};
use iceoryx2::service::Service;
use lnt_controller::{Counters, Mode};
use lnt_evaluator::font::ensure_font;
use lnt_evaluator::protocol::Evaluation;
use lnt_evaluator::reset_eval::ResetEvaluation;
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One point of the run's history, taken at every evaluation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HistoryPoint {
    /// Env steps of all actors.
    pub env_steps: u64,
    /// Hard resets so far.
    pub hard_resets: u64,
    /// The status-quo counterfactual so far.
    pub status_quo_hard_resets: u64,
    /// Early aborts so far.
    pub early_aborts: u64,
}

/// `summary.json` of a training run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainSummary {
    /// The task.
    pub env: String,
    /// The protocol.
    pub mode: Mode,
    /// The root seed.
    pub seed: u64,
    /// Actors.
    pub actors: usize,
    /// Whether the actors ran in the learner's process.
    pub inline: bool,
    /// Env steps of all actors, forward and reset.
    pub total_env_steps: u64,
    /// By forward policies.
    pub forward_steps: u64,
    /// By reset policies.
    pub reset_steps: u64,
    /// Hard resets.
    pub hard_resets: u64,
    /// Early aborts.
    pub early_aborts: u64,
    /// Hard resets the episodic learner would have needed for the same forward experience.
    pub status_quo_hard_resets: u64,
    /// Entries into irreversible states (ground truth).
    pub irreversible_entries: u64,
    /// The part of them made while the reset policy acted.
    #[serde(default)]
    pub irreversible_entries_reset: u64,
    /// Reset actions refused by the check (`lnt.reset_check`), each a hard reset or, by
    /// `lnt.reset_refusal`, the fall agent's action instead.
    #[serde(default)]
    pub reset_refusals: u64,
    /// Actions the fall critics alone refused (`lnt.fall_check`).
    #[serde(default)]
    pub fall_refusals: u64,
    /// Reset attempts that reached `S_reset`.
    pub reset_success_rate: f64,
    /// The last evaluation's average reward per step.
    pub final_eval_reward: Option<f64>,
    /// The best evaluation's.
    pub best_eval_reward: Option<f64>,
    /// The last evaluation's reward per step with the steps in irreversible states scored 0
    /// (`Evaluation::safe_reward_per_step`; `None` in summaries written before it was).
    #[serde(default)]
    pub final_eval_safe_reward: Option<f64>,
    /// The fraction of the last evaluation's steps spent in irreversible states.
    #[serde(default)]
    pub final_eval_irreversible_fraction: Option<f64>,
    /// Every evaluation: `[env steps, average reward per step]`.
    pub eval_history: Vec<(u64, f64)>,
    /// Hard resets, the counterfactual and aborts at every evaluation.
    pub hard_reset_history: Vec<HistoryPoint>,
    /// Updates of both agents.
    pub learner_updates: u64,
    /// Transitions refused for a non-finite value.
    pub refused_transitions: u64,
    /// Transition batches lost between actors and learner.
    pub dropped_batches: u64,
    /// Actor processes that sent transitions (more than `actors` when some were restarted; 0 in
    /// an in-process run, whose actors are no processes).
    pub actor_processes: u64,
    /// Wall-clock seconds.
    pub wall_s: f64,
    /// Env steps per second.
    pub env_steps_per_s: f64,
    /// Updates per second.
    pub updates_per_s: f64,
    /// Share of the actors' time spent in IPC.
    pub actor_ipc_fraction: f64,
    /// Whether the run was interrupted before its budget.
    pub interrupted: bool,
    /// The reset attempts' success rates by where they began: near `S_reset`, far from it,
    /// in an irreversible state, and after an early abort (`None` for a kind with no attempt;
    /// `lnt_controller::AttemptOrigin`).
    #[serde(default)]
    pub reset_success_by_origin: ResetOrigins,
    /// The last reset evaluation (`None` in runs without one).
    #[serde(default)]
    pub final_reset_evaluation: Option<ResetEvaluation>,
}

/// Reset attempts and their success rate by where they began.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ResetOrigins {
    pub near: (u64, Option<f64>),
    pub far: (u64, Option<f64>),
    pub irreversible: (u64, Option<f64>),
    pub after_abort: (u64, Option<f64>),
}

impl ResetOrigins {
    /// The attempts of each kind in `n`, with their success rates.
    pub fn of(n: &Counters) -> Self {
        let [near, far, irreversible, after_abort] = n.reset_success_by_origin();
        ResetOrigins {
            near: (n.reset_attempts_near, near),
            far: (n.reset_attempts_far, far),
            irreversible: (n.reset_attempts_irreversible, irreversible),
            after_abort: (n.reset_attempts_after_abort, after_abort),
        }
    }
}

impl TrainSummary {
    /// The summary of a run that took `learner` this far, with its evaluations, the last of
    /// them in full if it finished at the end, and the history.
    pub fn of<S: Service>(
        learner: &Learner<S>,
        (eval_history, last): (&[(u64, f64)], Option<&Evaluation>),
        history: &[HistoryPoint],
        wall_s: f64,
        interrupted: bool,
    ) -> Self {
        let n = learner.counters();
        let (fu, ru) = learner.updates();
        let c = learner.config();
        let (ipc, busy) = learner
            .actors()
            .iter()
            .fold((0.0, 0.0), |(i, b), a| (i + a.ipc_s, b + a.busy_s));
        TrainSummary {
            env: c.run.env.clone(),
            mode: c.lnt.mode,
            seed: c.run.seed,
            actors: c.run.actors,
            inline: c.run.inline,
            total_env_steps: n.env_steps(),
            forward_steps: n.forward_steps,
            reset_steps: n.reset_steps,
            hard_resets: n.hard_resets,
            early_aborts: n.early_aborts,
            status_quo_hard_resets: n.status_quo_hard_resets,
            irreversible_entries: n.irreversible_entries,
            irreversible_entries_reset: n.irreversible_entries_reset,
            reset_refusals: n.reset_refusals,
            fall_refusals: n.fall_refusals,
            reset_success_rate: n.reset_success_rate(),
            final_eval_reward: eval_history.last().map(|e| e.1),
            best_eval_reward: eval_history.iter().map(|e| e.1).reduce(f64::max),
            final_eval_safe_reward: last.map(|e| e.safe_reward_per_step),
            final_eval_irreversible_fraction: last.map(Evaluation::irreversible_fraction),
            eval_history: eval_history.to_vec(),
            hard_reset_history: history.to_vec(),
            learner_updates: fu + ru,
            refused_transitions: learner.records().1,
            dropped_batches: learner.actors().iter().map(|a| a.dropped).sum(),
            actor_processes: if c.run.inline {
                0
            } else {
                learner.actors().iter().map(|a| u64::from(a.processes)).sum()
            },
            wall_s,
            env_steps_per_s: n.env_steps() as f64 / wall_s.max(1e-9),
            updates_per_s: (fu + ru) as f64 / wall_s.max(1e-9),
            actor_ipc_fraction: if busy > 0.0 { ipc / busy } else { 0.0 },
            interrupted,
            reset_success_by_origin: ResetOrigins::of(&n),
            final_reset_evaluation: last.and_then(|e| e.resets),
        }
    }

    /// Writes `summary.json` into `dir`, and draws the figures (a figure that cannot be drawn,
    /// for want of a font, is a warning).
    pub fn write(&self, dir: &Path) -> Result<(), TrainError> {
        let json = serde_json::to_string_pretty(self).expect("a summary serializes");
        let path = dir.join("summary.json");
        std::fs::write(&path, json)
            .map_err(|e| TrainError::Io(format!("cannot write '{}': {e}", path.display())))?;
        if let Err(e) = plots(dir, self) {
            lnt_shared::tell!("warning: the figures were not drawn: {e}");
        }
        Ok(())
    }
}

impl TrainSummary {
    /// The summary without its timings, for comparing runs that should be identical.
    pub fn without_timings(&self) -> TrainSummary {
        TrainSummary {
            wall_s: 0.0,
            env_steps_per_s: 0.0,
            updates_per_s: 0.0,
            actor_ipc_fraction: 0.0,
            ..self.clone()
        }
    }
}

/// The plot of the evaluations against env steps.
pub const EVAL_PLOT: &str = "eval_reward.png";
/// The plot of the cumulative hard resets against env steps.
pub const HARD_RESET_PLOT: &str = "hard_resets.png";

/// A chart on a white `root`: env steps (0 to `xmax`) against `y_desc` (0 to `ymax`).
fn chart<'a, 'b>(
    root: &'a DrawingArea<BitMapBackend<'b>, Shift>,
    caption: &str,
    (xmax, ymax): (f64, f64),
    y_desc: &str,
) -> Result<Chart<'a, BitMapBackend<'b>>, String> {
    root.fill(&WHITE).map_err(err)?;
    let axes = Axes {
        caption,
        x: 0.0..xmax,
        y: 0.0..ymax,
        x_desc: "env steps",
        y_desc,
        x_in_thousands: false,
    };
    plot::chart(root, axes, PAGE)
}

/// Draws [`EVAL_PLOT`] and [`HARD_RESET_PLOT`] into `dir`.
pub fn plots(dir: &Path, s: &TrainSummary) -> Result<(), String> {
    ensure_font()?;
    let title = format!("{} · {} · seed {}", s.env, s.mode, s.seed);
    let xmax = (s.total_env_steps.max(1)) as f64;
    {
        let path = dir.join(EVAL_PLOT);
        let root = BitMapBackend::new(&path, (800, 480)).into_drawing_area();
        let ymax = s.eval_history.iter().map(|p| p.1).fold(0.0, f64::max).max(0.05) * 1.15;
        let caption = format!("Evaluation: average reward per step ({title})");
        let mut chart = chart(&root, &caption, (xmax, ymax), "reward per step")?;
        let pts: Vec<(f64, f64)> = s.eval_history.iter().map(|&(x, y)| (x as f64, y)).collect();
        let blue = PALETTE[0];
        chart
            .draw_series(LineSeries::new(pts.clone(), blue.stroke_width(2)))
            .map_err(err)?;
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, blue.filled())))
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    let path = dir.join(HARD_RESET_PLOT);
    let root = BitMapBackend::new(&path, (800, 480)).into_drawing_area();
    let h = &s.hard_reset_history;
    let ymax = h
        .iter()
        .map(|p| p.hard_resets.max(p.status_quo_hard_resets))
        .max()
        .unwrap_or(1)
        .max(1) as f64
        * 1.1;
    let caption = format!("Cumulative hard resets ({title})");
    let mut chart = chart(&root, &caption, (xmax, ymax), "hard resets")?;
    let series = [
        (
            "hard resets",
            PALETTE[1],
            h.iter()
                .map(|p| (p.env_steps as f64, p.hard_resets as f64))
                .collect::<Vec<_>>(),
        ),
        (
            "status quo would need",
            RGBColor(90, 90, 90),
            h.iter()
                .map(|p| (p.env_steps as f64, p.status_quo_hard_resets as f64))
                .collect(),
        ),
    ];
    for (label, color, pts) in series {
        chart
            .draw_series(LineSeries::new(pts, color.stroke_width(2)))
            .map_err(err)?
            .label(label)
            .legend(plot::key(color, 20));
    }
    plot::legend(&mut chart, Some(SeriesLabelPosition::UpperLeft), 14)?;
    root.present().map_err(err)
}
