//! The experiments: the paper's figures of §5–6 as grids of runs (task × arm × seed), in one
//! readable place. A training cell is the flags of an ordinary `deploy/lnt train` run (the quick
//! preset unless it says otherwise); the runner adds `--env`, `--steps`, `--seed`, `--inline`
//! and `--run-dir`. A gridworld cell is the flags of `deploy/lnt gridworld`.

use lnt_shared::train_config::default_fall_check;

/// The env steps of a training run on each task, unless `--steps` overrides them: sized so that
/// each experiment's default seeds finish in about three hours on 2 cores.
pub fn budget(task: &str) -> u64 {
    match task {
        "pusher" => 60_000,
        "cliff_cheetah" => 150_000,
        "cliff_walker" => 100_000,
        "ball_in_cup" => 200_000,
        "peg_insertion" => 100_000,
        _ => 60_000,
    }
}

/// "Unlimited" reset attempts: N so large that no run reaches it (Fig. 5: no hard resets).
pub const UNLIMITED_ATTEMPTS: &str = "1000000000";

/// What a run is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A training run on a continuous task (`lnt-learner train --inline`).
    Train,
    /// The gridworld study (`lnt-learner gridworld`), every seed in one run.
    Gridworld,
}

/// The figure an experiment draws from its runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Figure {
    /// Per task, eval reward and cumulative hard resets against env steps, a line per arm.
    Curves,
    /// [`Figure::Curves`], then per task the final eval reward and total hard resets against the
    /// varied setting.
    Sweep { varied: &'static str },
    /// Per task, the forward episode length (steps before an abort or the time limit) against env
    /// steps, a line per arm.
    EpisodeLength,
    /// The gridworld study's hard resets and steps to solve against `Q_min`, per abort rule.
    Gridworld,
}

/// One cell of the grid: a task under one arm, run on every seed.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    /// The env (training) or the layout (gridworld).
    pub task: &'static str,
    /// The arm's name in legends and tables.
    pub arm: String,
    /// The varied setting's value, in sweeps.
    pub value: Option<f64>,
    /// The command's flags besides those the runner adds.
    pub flags: Vec<String>,
}

impl Cell {
    /// The `--mode` the cell's runs take, where its flags name one.
    fn mode(&self) -> Option<&str> {
        let i = self.flags.iter().position(|f| f == "--mode")?;
        self.flags.get(i + 1).map(String::as_str)
    }

    /// Whether the cell's runs train a reset policy (LNT, the default mode, or reset-only).
    pub fn arm_trains_reset(&self) -> bool {
        !matches!(self.mode(), Some("status-quo" | "forward-only"))
    }

    /// Whether the cell's runs are the status quo's, the episodic baseline.
    pub fn is_status_quo(&self) -> bool {
        self.mode() == Some("status-quo")
    }
}

/// Which list an experiment is on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Group {
    /// A figure of the paper's §5–6: part of `all`.
    Paper,
    /// A study of an option of this implementation against the paper's arm (what makes the
    /// reset policy learn), sharing the figures' runs where the settings are the same: not part
    /// of `all`; every redraw draws it once it has stored runs.
    Study,
    /// A check of the runner itself: drawn only when named.
    Check,
}

/// A named experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct Experiment {
    pub name: &'static str,
    /// What it measures, with the paper's section and figure.
    pub title: &'static str,
    /// The paper's claim it tests.
    pub claim: &'static str,
    pub kind: Kind,
    pub figure: Figure,
    /// Seeds unless `--seeds` says otherwise (gridworld: the study's seeds).
    pub seeds: u64,
    pub group: Group,
    /// Env steps of every run, in place of the tasks' [`budget`]s.
    pub steps: Option<u64>,
    pub cells: Vec<Cell>,
}

impl Experiment {
    /// What its `claim` is: the paper's claim, or the question a study asks.
    pub fn claim_heading(&self) -> &'static str {
        match self.group {
            Group::Paper => "Paper",
            Group::Study | Group::Check => "Question",
        }
    }
}

pub(super) fn cell(task: &'static str, arm: &str, value: Option<f64>, flags: &[&str]) -> Cell {
    Cell {
        task,
        arm: arm.to_string(),
        value,
        flags: flags.iter().map(|f| f.to_string()).collect(),
    }
}

/// The LNT arm of the paper's defaults (App. F.3 as the quick preset has them: Q_min 10, one
/// reset attempt, the min of the reset ensemble).
fn lnt(task: &'static str, arm: &str, value: Option<f64>, extra: &[&str]) -> Cell {
    let mut flags = vec!["--mode", "lnt"];
    flags.extend_from_slice(extra);
    cell(task, arm, value, &flags)
}

pub(super) fn status_quo(task: &'static str) -> Cell {
    cell(task, "status quo", None, &["--mode", "status-quo"])
}

/// `flags` with the paper's abort check on a task whose default is the fall check
/// ([`default_fall_check`]), unless they name the fall check themselves.
pub(super) fn papers_check<'a>(task: &str, mut flags: Vec<&'a str>) -> Vec<&'a str> {
    if default_fall_check(task) && !flags.iter().any(|f| f.starts_with("lnt.fall_check=")) {
        flags.extend(["--set", "lnt.fall_check=false"]);
    }
    flags
}

/// The paper's ablations of its check (`Q_min`, the reset attempts, the reset critics): LNT
/// arms with the paper's check on every task, pusher's default fall check left out.
fn sweep(tasks: &[&'static str], flag: &str, values: &[&str], label: &str) -> Vec<Cell> {
    tasks
        .iter()
        .flat_map(|&task| {
            values.iter().map(move |v| {
                let value = v.parse().expect("a sweep's values are numbers");
                lnt(
                    task,
                    &format!("{label} {v}"),
                    Some(value),
                    &papers_check(task, vec![flag, v]),
                )
            })
        })
        .collect()
}

/// Every experiment, in the paper's order.
pub fn catalog() -> Vec<Experiment> {
    let curves = ["pusher", "cliff_cheetah"];
    // Fig. 13 draws the runs of Fig. 7.
    let q_mins = sweep(&curves, "--q-min", &["10", "20", "80"], "Q_min");
    let mut all = vec![
        Experiment {
            name: "fig3",
            title: "Gridworld: the early abort threshold (§5, Fig. 3)",
            claim: "Increasing Q_min from 0 to 0.4 reduces hard resets by 78% without increasing the steps to solve the task.",
            kind: Kind::Gridworld,
            figure: Figure::Gridworld,
            seeds: 10,
            group: Group::Paper,
            steps: None,
            cells: vec![cell("absorbing", "LNT", None, &[])],
        },
        Experiment {
            name: "fig5",
            title: "Ball in cup: why learn a reset controller (§6.1, Fig. 5)",
            claim: "Without hard resets, LNT learns to catch the ball while the forward-only learner fails; the status quo (a hard reset every episode) is the upper bound.",
            kind: Kind::Train,
            figure: Figure::Curves,
            seeds: 3,
            group: Group::Paper,
            steps: None,
            cells: vec![
                lnt(
                    "ball_in_cup",
                    "LNT, no hard resets",
                    None,
                    &["--reset-attempts", UNLIMITED_ATTEMPTS],
                ),
                cell("ball_in_cup", "forward-only", None, &["--mode", "forward-only"]),
                status_quo("ball_in_cup"),
            ],
        },
        Experiment {
            name: "fig6",
            title: "Fewer hard resets than the status quo (§6.2, Fig. 6)",
            claim: "Pusher: LNT reaches the status quo's reward with half the hard resets. Cliff cheetah: an order of magnitude fewer hard resets and a substantially higher reward. (LNT with 2 reset attempts, as §6.2 used.)",
            kind: Kind::Train,
            figure: Figure::Curves,
            seeds: 3,
            group: Group::Paper,
            steps: None,
            cells: ["pusher", "cliff_cheetah", "cliff_walker"]
                .iter()
                .flat_map(|&t| [lnt(t, "LNT", None, &["--reset-attempts", "2"]), status_quo(t)])
                .collect(),
        },
        Experiment {
            name: "fig7",
            title: "Early aborts avoid hard resets: Q_min (§6.3, Fig. 7)",
            claim: "Lowering Q_min increases hard resets on pusher and cliff cheetah; on pusher Q_min 80 reaches nearly the same reward with 33% fewer hard resets.",
            kind: Kind::Train,
            figure: Figure::Sweep { varied: "Q_min" },
            seeds: 3,
            group: Group::Paper,
            steps: None,
            cells: q_mins.clone(),
        },
        Experiment {
            name: "fig8",
            title: "Multiple reset attempts (§6.4, Fig. 8)",
            claim: "Pusher: 1 attempt uses 64% fewer hard resets than the status quo; 4 attempts another 2.5x fewer, reward down by less than 25%. Cliff cheetah: more attempts bring hard resets to nearly zero at the same reward.",
            kind: Kind::Train,
            figure: Figure::Sweep {
                varied: "reset attempts",
            },
            seeds: 3,
            group: Group::Paper,
            steps: None,
            cells: sweep(&curves, "--reset-attempts", &["1", "2", "4"], "N"),
        },
        Experiment {
            name: "fig9",
            title: "Ensembles are safer (§6.5, Fig. 9)",
            claim: "On pusher one critic fails to learn and still needs many hard resets; a larger ensemble slightly decreases hard resets without hurting the reward.",
            kind: Kind::Train,
            figure: Figure::Sweep {
                varied: "reset critics",
            },
            seeds: 3,
            group: Group::Paper,
            steps: None,
            cells: sweep(&["pusher"], "--ensemble", &["1", "5", "20"], "K"),
        },
        Experiment {
            name: "fig10",
            title: "Peg insertion: the automatic curriculum (§6.6, Fig. 10)",
            claim: "Only LNT solves peg insertion (the reset policy inserts, with a sparse reward); the insert-only baseline, which learns insertion episodically from outside the hole, never improves. Both are evaluated from outside the hole.",
            kind: Kind::Train,
            figure: Figure::Curves,
            seeds: 3,
            group: Group::Paper,
            steps: None,
            cells: vec![
                lnt(
                    "peg_insertion",
                    "LNT",
                    None,
                    &["--set", "learner.eval_policy=reset"],
                ),
                cell("peg_insertion", "insert-only", None, &["--mode", "reset-only"]),
            ],
        },
        Experiment {
            name: "fig11",
            title: "Gridworld: combining the ensemble's values (App. C, Fig. 11)",
            claim: "Only the optimistic (max) rule explores efficiently; the realistic (mean) and pessimistic (min) rules fail to solve the task when Q_min is large.",
            kind: Kind::Gridworld,
            figure: Figure::Gridworld,
            seeds: 10,
            group: Group::Paper,
            steps: None,
            cells: vec![cell("absorbing", "LNT", None, &[])],
        },
        Experiment {
            name: "fig13",
            title: "Training dynamics: forward episode length for each Q_min (App. E, Fig. 13)",
            claim: "A higher Q_min makes early aborts come earlier: the forward episodes are shorter and exploration more cautious.",
            kind: Kind::Train,
            figure: Figure::EpisodeLength,
            seeds: 3,
            group: Group::Paper,
            steps: None,
            cells: q_mins,
        },
        Experiment {
            name: "smoke",
            title: "Two short pusher runs (3000 env steps) that check the runner (not part of all)",
            claim: "Whether the runner runs, stores and draws (a check of the instrument).",
            kind: Kind::Train,
            figure: Figure::Curves,
            seeds: 1,
            group: Group::Check,
            steps: Some(3_000),
            cells: vec![lnt("pusher", "LNT", None, &[]), status_quo("pusher")],
        },
    ];
    all.extend(super::studies::studies());
    all
}

/// The experiments that `names` select, in the order named (`all`: every experiment of the
/// paper, in the catalog's order), each once; or the first unknown name.
pub fn select(names: &[String]) -> Result<Vec<Experiment>, String> {
    let all = catalog();
    if let Some(bad) = names
        .iter()
        .find(|n| *n != "all" && !all.iter().any(|e| e.name == n.as_str()))
    {
        let known: Vec<&str> = all.iter().map(|e| e.name).collect();
        return Err(format!(
            "unknown experiment '{bad}' (known: {}, or all)",
            known.join(", ")
        ));
    }
    let mut picked: Vec<Experiment> = Vec::new();
    for n in names {
        for e in &all {
            let wanted = if n == "all" {
                e.group == Group::Paper
            } else {
                e.name == n.as_str()
            };
            if wanted && !picked.iter().any(|p| p.name == e.name) {
                picked.push(e.clone());
            }
        }
    }
    Ok(picked)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_all_leaves_out_the_smoke_check() {
        let all = catalog();
        let mut names: Vec<_> = all.iter().map(|e| e.name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), all.len());
        let picked = select(&["all".into()]).unwrap();
        assert!(picked.iter().all(|e| e.group == Group::Paper));
        let studies = all.iter().filter(|e| e.group == Group::Study).count();
        assert!(studies >= 1 && picked.len() == all.len() - 1 - studies);
        assert!(
            !picked
                .iter()
                .any(|e| e.name == "smoke" || e.name.starts_with("study-"))
        );
        let some = select(&["smoke".into(), "fig7".into(), "smoke".into()]).unwrap();
        assert_eq!(
            some.iter().map(|e| e.name).collect::<Vec<_>>(),
            ["smoke", "fig7"],
            "in the order named, once"
        );
        let err = select(&["fig99".into()]).unwrap_err();
        assert!(err.contains("fig99") && err.contains("fig6"), "{err}");
    }

    #[test]
    fn sweeps_carry_their_values_and_flags() {
        let fig7 = select(&["fig7".into()]).unwrap().remove(0);
        assert_eq!(fig7.cells.len(), 6);
        let c = &fig7.cells[2];
        assert_eq!((c.task, c.value), ("pusher", Some(80.0)));
        // The paper's check on pusher, whose default is the fall check; as it is elsewhere.
        let papers = ["--mode", "lnt", "--q-min", "80", "--set", "lnt.fall_check=false"];
        assert_eq!(c.flags, papers);
        assert_eq!(fig7.cells[3].task, "cliff_cheetah");
        assert_eq!(fig7.cells[5].flags, papers[..4]);
        assert!(c.arm_trains_reset());
    }

    #[test]
    fn only_lnt_and_reset_only_arms_train_a_reset_policy() {
        let fig5 = select(&["fig5".into()]).unwrap().remove(0);
        let trains: Vec<bool> = fig5.cells.iter().map(Cell::arm_trains_reset).collect();
        assert_eq!(trains, [true, false, false], "LNT, forward-only, status quo");
        let fig10 = select(&["fig10".into()]).unwrap().remove(0);
        assert!(
            fig10.cells.iter().all(Cell::arm_trains_reset),
            "LNT and insert-only"
        );
    }
}
