//! The experiments' tables (`RESULTS/tables.md`), made from the stored runs: per cell, the seeds
//! and the final values as mean ± sd and median.

use super::aggregate::Stat;
use super::catalog::{Experiment, Figure};
use super::figures::{CellRuns, finals};
use super::store::{Outcome, RunResult};
use std::fmt::Write;

fn cell_text(s: Option<Stat>, digits: usize) -> String {
    match s {
        Some(s) if s.n > 1 => format!("{:.d$} ± {:.d$} ({:.d$})", s.mean, s.sd, s.median, d = digits),
        Some(s) => format!("{:.d$}", s.mean, d = digits),
        None => "-".into(),
    }
}

fn train_stat(c: &CellRuns, f: impl Fn(&crate::train::report::TrainSummary) -> Option<f64>) -> Option<Stat> {
    finals(c, |r: &RunResult| r.train().and_then(|(s, _)| f(s)))
}

/// Experiment `e`'s section of the tables.
pub fn section(e: &Experiment, cells: &[CellRuns], figure: &str) -> String {
    let mut t = String::new();
    let _ = writeln!(t, "## {} — {}\n", e.name, e.title);
    let _ = writeln!(t, "Paper: {}\n", e.claim);
    let _ = writeln!(t, "![{}]({figure})\n", e.name);
    if e.figure == Figure::Gridworld {
        for c in cells {
            for r in &c.runs {
                if let Outcome::Gridworld { summary } = &r.outcome {
                    let _ = writeln!(t, "`{}`\n", r.command);
                    let _ = writeln!(
                        t,
                        "| rule | Q_min | hard resets (median) | steps to solve (median) | solved |"
                    );
                    let _ = writeln!(t, "|---|---:|---:|---:|---:|");
                    for en in &summary.entries {
                        let steps = en.steps_to_solve_median.map_or("-".into(), |v| format!("{v:.0}"));
                        let _ = writeln!(
                            t,
                            "| {} | {} | {} | {steps} | {:.2} |",
                            en.abort_rule.name(),
                            en.q_min,
                            en.hard_resets_median,
                            en.solved_fraction
                        );
                    }
                    let _ = writeln!(t);
                }
            }
        }
        return t;
    }
    let _ = writeln!(
        t,
        "Mean ± sd (median) over seeds, at the end of each run.\n\n| task | arm | seeds | env steps | final eval | hard resets | status quo would need | irreversible entries | early aborts | reset success |"
    );
    let _ = writeln!(t, "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for c in cells {
        let steps = c
            .runs
            .iter()
            .filter_map(|r| r.train().map(|(s, _)| s.total_env_steps))
            .max()
            .unwrap_or(0);
        let _ = writeln!(
            t,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            c.cell.task,
            c.cell.arm,
            c.runs.len(),
            steps,
            cell_text(train_stat(c, |s| s.final_eval_reward), 3),
            cell_text(train_stat(c, |s| Some(s.hard_resets as f64)), 0),
            cell_text(train_stat(c, |s| Some(s.status_quo_hard_resets as f64)), 0),
            cell_text(train_stat(c, |s| Some(s.irreversible_entries as f64)), 0),
            cell_text(train_stat(c, |s| Some(s.early_aborts as f64)), 0),
            cell_text(train_stat(c, |s| Some(s.reset_success_rate)), 2),
        );
    }
    let commands: Vec<&str> = cells
        .iter()
        .flat_map(|c| c.runs.first().map(|r| r.command.as_str()))
        .collect();
    if !commands.is_empty() {
        let _ = writeln!(
            t,
            "\nOne seed of each cell (the others differ in `--seed`):\n\n```sh"
        );
        for c in commands {
            let _ = writeln!(t, "{c}");
        }
        let _ = writeln!(t, "```");
    }
    let _ = writeln!(t);
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_read_mean_sd_and_median() {
        let s = super::super::aggregate::stat(&[1.0, 2.0, 6.0]);
        assert_eq!(cell_text(s, 1), "3.0 ± 2.6 (2.0)");
        assert_eq!(cell_text(super::super::aggregate::stat(&[0.5]), 2), "0.50");
        assert_eq!(cell_text(None, 2), "-");
    }
}
