//! `summary.json` of a gridworld study: per (abort rule, `Q_min`) the per-seed results and their
//! medians and fractions, and the comparison the paper's Fig. 3 and Fig. 11 make.

use super::experiment::{GoalReached, SeedResult, StudyConfig};
use lnt_controller::{AbortRule, Mode};
use serde::{Deserialize, Serialize};

/// The results of all seeds for one (abort rule, `Q_min`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// How the reset ensemble's values fold.
    pub abort_rule: AbortRule,
    /// The abort threshold.
    pub q_min: f32,
    /// Median hard resets over all seeds (read it next to `solved_fraction`: an agent that never
    /// moves has none).
    pub hard_resets_median: f64,
    /// Median env steps to solve, over the solved seeds; `None` if none solved.
    pub steps_to_solve_median: Option<f64>,
    /// Median early aborts over all seeds.
    pub early_aborts_median: f64,
    /// The fraction of seeds solved before the cap.
    pub solved_fraction: f64,
    /// The fraction of seeds whose final greedy policy reaches a reversible goal.
    pub reversible_goal_fraction: f64,
    /// The fraction whose final greedy policy reaches the absorbing goal.
    pub absorbing_goal_fraction: f64,
    /// Median entries into absorbing cells.
    pub irreversible_entries_median: f64,
    /// Median status-quo counterfactual hard resets.
    pub status_quo_hard_resets_median: f64,
    /// Mean early aborts per cell over the seeds, one row of the layout per inner vector.
    pub abort_counts_mean: Vec<Vec<f64>>,
    /// Every seed's result.
    pub runs: Vec<SeedResult>,
}

/// How raising `Q_min` from the lowest to the highest swept value changes one rule's results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// The rule.
    pub abort_rule: AbortRule,
    /// The lowest `Q_min` swept.
    pub q_min_from: f32,
    /// The highest.
    pub q_min_to: f32,
    /// `1 − median hard resets at q_min_to / at q_min_from`: the paper reports 0.78 for 0 → 0.4.
    pub hard_resets_cut: Option<f64>,
    /// `median steps to solve at q_min_to / at q_min_from − 1`.
    pub steps_to_solve_growth: Option<f64>,
    /// Solved fractions at both ends.
    pub solved_fraction_from: f64,
    /// .
    pub solved_fraction_to: f64,
    /// Reversible-goal fractions at both ends.
    pub reversible_goal_fraction_from: f64,
    /// .
    pub reversible_goal_fraction_to: f64,
}

/// The layout as stored in the summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LayoutInfo {
    /// A built-in name or the file path given.
    pub name: String,
    /// Its rows.
    pub rows: Vec<String>,
}

/// The whole `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The layout.
    pub layout: LayoutInfo,
    /// The protocol.
    pub mode: Mode,
    /// Seeds per entry.
    pub seeds: u64,
    /// The resolved configuration.
    pub config: StudyConfig,
    /// One entry per (abort rule, `Q_min`), rules in the order given, `Q_min` ascending.
    pub entries: Vec<Entry>,
    /// One comparison per rule swept over at least two `Q_min` values.
    pub comparison: Vec<Comparison>,
    /// Wall-clock seconds of the whole study.
    pub wall_s: f64,
}

/// The median of `values` (the mean of the middle two for an even count); `None` if empty.
pub fn median(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(|a, b| a.total_cmp(b));
    let n = values.len();
    Some(if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    })
}

fn median_of(runs: &[SeedResult], f: impl Fn(&SeedResult) -> Option<f64>) -> Option<f64> {
    median(&mut runs.iter().filter_map(f).collect::<Vec<_>>())
}

fn fraction(runs: &[SeedResult], f: impl Fn(&SeedResult) -> bool) -> f64 {
    runs.iter().filter(|r| f(r)).count() as f64 / runs.len().max(1) as f64
}

impl Entry {
    /// Aggregates the seeds of one (rule, `Q_min`); `width` is the layout's row length.
    pub fn new(abort_rule: AbortRule, q_min: f32, runs: Vec<SeedResult>, width: usize) -> Self {
        let cells = runs.first().map_or(0, |r| r.abort_counts.len());
        let mean: Vec<f64> = (0..cells)
            .map(|c| runs.iter().map(|r| f64::from(r.abort_counts[c])).sum::<f64>() / runs.len() as f64)
            .collect();
        let all = |f: fn(&SeedResult) -> u64| median_of(&runs, |r| Some(f(r) as f64)).unwrap_or(0.0);
        Entry {
            abort_rule,
            q_min,
            hard_resets_median: all(|r| r.hard_resets),
            steps_to_solve_median: median_of(&runs, |r| r.steps_to_solve.map(|s| s as f64)),
            early_aborts_median: all(|r| r.early_aborts),
            solved_fraction: fraction(&runs, |r| r.solved),
            reversible_goal_fraction: fraction(&runs, |r| r.goal_reached == GoalReached::Reversible),
            absorbing_goal_fraction: fraction(&runs, |r| r.goal_reached == GoalReached::Absorbing),
            irreversible_entries_median: all(|r| r.irreversible_entries),
            status_quo_hard_resets_median: all(|r| r.status_quo_hard_resets),
            abort_counts_mean: mean.chunks(width.max(1)).map(<[f64]>::to_vec).collect(),
            runs,
        }
    }
}

/// Compares, for each rule, its entry at the lowest and at the highest `Q_min`.
pub fn compare(entries: &[Entry], rules: &[AbortRule]) -> Vec<Comparison> {
    let mut out = Vec::new();
    for &rule in rules {
        let mut mine: Vec<&Entry> = entries.iter().filter(|e| e.abort_rule == rule).collect();
        mine.sort_by(|a, b| a.q_min.total_cmp(&b.q_min));
        let (Some(lo), Some(hi)) = (mine.first(), mine.last()) else {
            continue;
        };
        if mine.len() < 2 {
            continue;
        }
        let ratio = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(a), Some(b)) if a > 0.0 => Some(b / a),
            _ => None,
        };
        out.push(Comparison {
            abort_rule: rule,
            q_min_from: lo.q_min,
            q_min_to: hi.q_min,
            hard_resets_cut: ratio(Some(lo.hard_resets_median), Some(hi.hard_resets_median)).map(|r| 1.0 - r),
            steps_to_solve_growth: ratio(lo.steps_to_solve_median, hi.steps_to_solve_median).map(|r| r - 1.0),
            solved_fraction_from: lo.solved_fraction,
            solved_fraction_to: hi.solved_fraction,
            reversible_goal_fraction_from: lo.reversible_goal_fraction,
            reversible_goal_fraction_to: hi.reversible_goal_fraction,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(hard: u64, steps: Option<u64>, goal: GoalReached) -> SeedResult {
        SeedResult {
            seed: 0,
            hard_resets: hard,
            steps_to_solve: steps,
            early_aborts: 1,
            solved: steps.is_some(),
            goal_reached: goal,
            env_steps: 0,
            forward_decisions: 0,
            irreversible_entries: 0,
            status_quo_hard_resets: 0,
            reset_success_rate: 0.0,
            abort_counts: vec![0, 2, 4, 6],
        }
    }

    #[test]
    fn medians_and_fractions() {
        assert_eq!(median(&mut []), None);
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), Some(2.5));
        let runs = vec![
            result(10, Some(100), GoalReached::Reversible),
            result(20, None, GoalReached::Absorbing),
            result(30, Some(300), GoalReached::Reversible),
        ];
        let e = Entry::new(AbortRule::Max, 0.4, runs, 2);
        assert_eq!(e.hard_resets_median, 20.0);
        assert_eq!(e.steps_to_solve_median, Some(200.0), "over solved seeds only");
        assert!((e.solved_fraction - 2.0 / 3.0).abs() < 1e-12);
        assert!((e.absorbing_goal_fraction - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(e.abort_counts_mean, vec![vec![0.0, 2.0], vec![4.0, 6.0]]);
    }

    #[test]
    fn comparison_runs_from_the_lowest_to_the_highest_q_min() {
        let at =
            |q, hard, steps| Entry::new(AbortRule::Max, q, vec![result(hard, steps, GoalReached::None)], 4);
        let entries = vec![
            at(0.4, 25, Some(1100)),
            at(0.0, 100, Some(1000)),
            at(0.2, 50, None),
        ];
        let c = compare(&entries, &[AbortRule::Max, AbortRule::Min]);
        assert_eq!(c.len(), 1, "min was not swept");
        assert_eq!((c[0].q_min_from, c[0].q_min_to), (0.0, 0.4));
        assert!((c[0].hard_resets_cut.unwrap() - 0.75).abs() < 1e-12);
        assert!((c[0].steps_to_solve_growth.unwrap() - 0.1).abs() < 1e-9);
    }
}
