//! The experiments' tables (`RESULTS/tables.md`), made from the stored runs: per cell, the seeds
//! and the final values as mean ± sd and median.

use super::aggregate::Stat;
use super::aggregate::rate_per_10k;
use super::catalog::{Experiment, Figure};
use super::figures::{CellRuns, finals, hard_reset_curve};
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
    let _ = writeln!(t, "{}: {}\n", e.claim_heading(), e.claim);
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
    if cells.iter().any(|c| c.cell.arm_trains_reset()) {
        reset_table(&mut t, cells);
    }
    let safety = |c: &CellRuns| train_stat(c, |s| s.final_eval_safe_reward);
    if cells.iter().any(|c| safety(c).is_some()) {
        let _ = writeln!(
            t,
            "\nThe final evaluation without the irreversible states: its reward per step with the steps spent in them scored 0, and the fraction of its steps spent there (`-` where the runs predate the columns).\n\n| task | arm | final eval | of it before an irreversible state | its steps in irreversible states |"
        );
        let _ = writeln!(t, "|---|---|---:|---:|---:|");
        for c in cells {
            let _ = writeln!(
                t,
                "| {} | {} | {} | {} | {} |",
                c.cell.task,
                c.cell.arm,
                cell_text(train_stat(c, |s| s.final_eval_reward), 3),
                cell_text(safety(c), 3),
                cell_text(train_stat(c, |s| s.final_eval_irreversible_fraction), 2),
            );
        }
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

/// How the reset policy did, per cell that trains one: the success of its last attempts and of
/// its attempts by where they began, the irreversible entries it made, and its last reset
/// evaluation (`-` where the runs predate a column).
fn reset_table(t: &mut String, cells: &[CellRuns]) {
    let _ = writeln!(
        t,
        "\nThe reset policy, at the end of each run: the success rate of its last 100 attempts, of all its attempts that began far from `S_reset` and of those an early abort began; the irreversible entries it made; and the last reset evaluation (the deterministic reset policy from where 10 deterministic forward episodes ended): its success rate, and the reset ensemble's value there against the return obtained. Then the hard resets per 10k env steps in the first and the last fifth of each run (they fall where the reset policy improves).\n\n| task | arm | last 100 attempts | began far | after an abort | irreversible entries by the reset policy | eval: success | eval: Q | eval: return | hard resets per 10k: first fifth | last fifth |"
    );
    let _ = writeln!(t, "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for c in cells.iter().filter(|c| c.cell.arm_trains_reset()) {
        let recent = finals(c, |r: &RunResult| {
            r.train()
                .and_then(|(_, curve)| curve.recent_reset_success_rate.last().copied().flatten())
        });
        let origins = |f: fn(&crate::train::report::ResetOrigins) -> Option<f64>| {
            train_stat(c, move |s| f(&s.reset_success_by_origin))
        };
        let with_origins = |s: &crate::train::report::TrainSummary| s.final_reset_evaluation.is_some();
        let eval = |f: fn(&lnt_evaluator::reset_eval::ResetEvaluation) -> f64| {
            train_stat(c, move |s| s.final_reset_evaluation.as_ref().map(f))
        };
        let fifth = |last: bool| {
            finals(c, move |r: &RunResult| {
                let rates = rate_per_10k(&hard_reset_curve(r), 5);
                if last { rates.last() } else { rates.first() }.map(|p| p.1)
            })
        };
        let _ = writeln!(
            t,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            c.cell.task,
            c.cell.arm,
            cell_text(recent, 2),
            cell_text(origins(|o| o.far.1), 2),
            cell_text(origins(|o| o.after_abort.1), 2),
            cell_text(
                train_stat(c, |s| with_origins(s)
                    .then_some(s.irreversible_entries_reset as f64)),
                0
            ),
            cell_text(eval(|e| e.success_rate()), 2),
            cell_text(eval(|e| e.q_start), 1),
            cell_text(eval(|e| e.return_obtained), 1),
            cell_text(fifth(false), 1),
            cell_text(fifth(true), 1),
        );
    }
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

    #[test]
    fn the_safe_reward_gets_its_table_only_where_runs_recorded_it() {
        use super::super::catalog::catalog;
        use super::super::store::Store;
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/experiments");
        let store = Store::new(&root);
        // fig6's cliff cheetah status quo, seed 0, stored before the column existed.
        let old = store.get("73490e133b909e2d").unwrap().expect("a stored run");
        let mut new = old.clone();
        if let Outcome::Train { summary, .. } = &mut new.outcome {
            summary.final_eval_safe_reward = Some(0.0604);
            summary.final_eval_irreversible_fraction = Some(0.506);
        }
        let fig6 = catalog().into_iter().find(|e| e.name == "fig6").unwrap();
        let cell = &fig6.cells[0];
        let text = |run| {
            section(
                &fig6,
                &[CellRuns {
                    cell,
                    runs: vec![run],
                }],
                "fig6.png",
            )
        };
        let heading = "of it before an irreversible state";
        assert!(!text(&old).contains(heading));
        let with = text(&new);
        assert!(with.contains(heading), "{with}");
        assert!(with.contains("| 0.060 | 0.51 |"), "{with}");
    }
}
