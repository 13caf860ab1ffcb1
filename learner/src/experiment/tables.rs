//! The experiments' tables (`RESULTS/tables.md`), made from the stored runs: per cell, the seeds
//! and the final values as mean ± sd and median, and each arm's medians against the status quo's.

use super::aggregate::rate_per_10k;
use super::aggregate::{MedianRatio, RATIO_RESAMPLES, Stat, median_ratio};
use super::catalog::{Experiment, Figure};
use super::figures::{CellRuns, finals, hard_reset_curve, seed_values};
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
        let steps = budget(c);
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
    status_quo_table(&mut t, cells);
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

/// The env steps of a cell's longest run (0 for none).
fn budget(c: &CellRuns) -> u64 {
    c.runs
        .iter()
        .filter_map(|r| r.train().map(|(s, _)| s.total_env_steps))
        .max()
        .unwrap_or(0)
}

/// A ratio and its interval; `seeds` the seeds behind it where fewer than the cells' (runs that
/// predate a column).
fn ratio_text(r: Option<MedianRatio>, seeds: Option<(usize, usize)>) -> String {
    // Three decimals: a ratio of 0.895 must not read as a target of 0.9 met.
    let x = |v: f64| {
        if v.is_finite() {
            format!("{v:.3}")
        } else {
            "∞".into()
        }
    };
    let seeds = seeds.map_or(String::new(), |(a, b)| format!("; {a} against {b} seeds"));
    r.map_or("-".into(), |r| {
        format!("{}× ({}–{}{seeds})", x(r.ratio), x(r.low), x(r.high))
    })
}

/// The status-quo cell an arm is set against: its task's only one, or of several the one whose
/// flags besides `--mode` are most of the arm's own (a status quo at `--set
/// learner.updates_per_step=1` for the arms at that setting); none where that is not one cell.
fn status_quo_of<'a, 'c>(arm: &CellRuns<'c>, cells: &'a [CellRuns<'c>]) -> Option<&'a CellRuns<'c>> {
    // A cell's flags as (flag, value) pairs, the mode aside.
    fn settings(flags: &[String]) -> Vec<(&str, &str)> {
        let mut out = Vec::new();
        let mut it = flags.iter().map(String::as_str).peekable();
        while let Some(f) = it.next() {
            let value = it.next_if(|v| !v.starts_with("--")).unwrap_or("");
            if f != "--mode" {
                out.push((f, value));
            }
        }
        out
    }
    let own = settings(&arm.cell.flags);
    let quos: Vec<&CellRuns> = cells
        .iter()
        .filter(|q| q.cell.is_status_quo() && q.cell.task == arm.cell.task)
        .collect();
    if let [only] = quos[..] {
        return Some(only);
    }
    let shared: Vec<(usize, &CellRuns)> = quos
        .into_iter()
        .filter_map(|q| {
            let theirs = settings(&q.cell.flags);
            theirs
                .iter()
                .all(|s| own.contains(s))
                .then_some((theirs.len(), q))
        })
        .collect();
    let most = shared.iter().map(|(n, _)| *n).max()?;
    let mut best = shared.into_iter().filter(|(n, _)| *n == most);
    match (best.next(), best.next()) {
        (Some((_, q)), None) => Some(q),
        _ => None,
    }
}

/// Each arm against the status quo of its task (`status_quo_of`), where it ran the arm's env
/// steps: the ratio of the medians of the final eval, the hard resets, the irreversible entries
/// and the eval before an irreversible state, with their bootstrap intervals.
fn status_quo_table(t: &mut String, cells: &[CellRuns]) {
    let values = |c: &CellRuns, f: fn(&crate::train::report::TrainSummary) -> Option<f64>| {
        seed_values(c, |r: &RunResult| r.train().and_then(|(s, _)| f(s)))
    };
    let metrics: [fn(&crate::train::report::TrainSummary) -> Option<f64>; 4] = [
        |s| s.final_eval_reward,
        |s| Some(s.hard_resets as f64),
        |s| Some(s.irreversible_entries as f64),
        |s| s.final_eval_safe_reward,
    ];
    let mut rows = String::new();
    for c in cells.iter().filter(|c| !c.cell.is_status_quo()) {
        let Some(q) = status_quo_of(c, cells) else {
            continue;
        };
        // Only at the same budget: a status quo of other env steps says nothing of the arm.
        if values(c, metrics[0]).is_empty() || values(q, metrics[0]).is_empty() || budget(c) != budget(q) {
            continue;
        }
        let ratios: Vec<String> = metrics
            .iter()
            .map(|&f| {
                let (a, b) = (values(c, f), values(q, f));
                let fewer = (a.len() < c.runs.len() || b.len() < q.runs.len()).then_some((a.len(), b.len()));
                ratio_text(median_ratio(&a, &b), fewer)
            })
            .collect();
        let _ = writeln!(
            rows,
            "| {} | {} | {} against {} | {} |",
            c.cell.task,
            c.cell.arm,
            c.runs.len(),
            q.runs.len(),
            ratios.join(" | ")
        );
    }
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(
        t,
        "\nAgainst the status quo of the same task and budget: the arm's median over its seeds divided by the status quo's, and in parentheses the 95% bootstrap interval of that ratio (each cell's seeds resampled with replacement, {RATIO_RESAMPLES} times; `-` where the status quo's median is 0 or the runs predate the column, and the seeds behind a ratio where some do). An interval that holds 1 does not tell the two apart at these seeds.\n\n| task | arm | seeds | final eval | hard resets | irreversible entries | eval before an irreversible state |"
    );
    let _ = writeln!(t, "|---|---|---:|---:|---:|---:|---:|");
    t.push_str(&rows);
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

    #[test]
    fn each_arm_is_set_against_its_tasks_status_quo() {
        use super::super::catalog::catalog;
        use super::super::store::Store;
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/experiments");
        let store = Store::new(&root);
        let fig6 = catalog().into_iter().find(|e| e.name == "fig6").unwrap();
        // fig6's cliff cheetah cells, seeds 0-2 of each as stored.
        let keys = [
            ["d6b240368e1ab477", "78059407e57ddb1e", "279ec7c929a74835"],
            ["73490e133b909e2d", "b7f13e6c95e39144", "04cc12105176a74f"],
        ];
        let runs: Vec<Vec<RunResult>> = keys
            .iter()
            .map(|ks| {
                ks.iter()
                    .map(|k| store.get(k).unwrap().expect("a stored run"))
                    .collect()
            })
            .collect();
        let (lnt, quo) = (&fig6.cells[2], &fig6.cells[3]);
        assert_eq!(
            (lnt.task, lnt.is_status_quo(), quo.is_status_quo()),
            ("cliff_cheetah", false, true)
        );
        fn cell<'a>(cell: &'a super::super::catalog::Cell, runs: &'a [RunResult]) -> CellRuns<'a> {
            CellRuns {
                cell,
                runs: runs.iter().collect(),
            }
        }
        let both = section(&fig6, &[cell(lnt, &runs[0]), cell(quo, &runs[1])], "f.png");
        let heading = "Against the status quo of the same task";
        assert!(both.contains(heading), "{both}");
        let medians = |ks: &[&str; 3], f: fn(&crate::train::report::TrainSummary) -> Option<f64>| {
            let v: Vec<f64> = ks
                .iter()
                .map(|k| f(store.get(k).unwrap().unwrap().train().unwrap().0).unwrap())
                .collect();
            super::super::aggregate::stat(&v).unwrap().median
        };
        let eval = medians(&keys[0], |s| s.final_eval_reward) / medians(&keys[1], |s| s.final_eval_reward);
        let row = both
            .lines()
            .find(|l| l.starts_with("| cliff_cheetah | LNT | 3 against 3 |"))
            .expect(&both);
        assert!(row.contains(&format!("| {eval:.3}× (")), "{row}");
        assert_eq!(row.matches('×').count(), 3, "{row}");
        assert!(
            row.ends_with("| - |"),
            "the safe reward predates these runs: {row}"
        );
        // Nor against a status quo of another budget.
        let mut longer = runs[1].clone();
        for r in &mut longer {
            if let Outcome::Train { summary, .. } = &mut r.outcome {
                summary.total_env_steps *= 2;
            }
        }
        assert!(!section(&fig6, &[cell(lnt, &runs[0]), cell(quo, &longer)], "f.png").contains(heading));
        // Of two status quos, each arm is set against the one of its own settings.
        let twice = |c: &super::super::catalog::Cell| {
            let mut c = c.clone();
            c.arm = format!("{} twice", c.arm);
            c.flags
                .extend(["--set".into(), "learner.updates_per_step=1".into()]);
            c
        };
        let (lnt2, quo2) = (twice(lnt), twice(quo));
        let four = section(
            &fig6,
            &[
                cell(lnt, &runs[0]),
                cell(quo, &runs[1]),
                cell(&lnt2, &runs[0]),
                cell(&quo2, &runs[0]),
            ],
            "f.png",
        );
        let row = |arm: &str| {
            four.lines()
                .find(|l| l.starts_with(&format!("| cliff_cheetah | {arm} | 3 against 3 |")))
                .unwrap_or_else(|| panic!("{arm}: {four}"))
                .to_string()
        };
        assert!(row("LNT").contains(&format!("| {eval:.3}× (")), "{four}");
        assert!(
            row("LNT twice").contains("| 1.000× ("),
            "against its own runs: {four}"
        );
        // Without the task's status quo there is nothing to set an arm against.
        assert!(!section(&fig6, &[cell(lnt, &runs[0])], "f.png").contains(heading));
    }
}
