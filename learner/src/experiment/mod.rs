//! `deploy/lnt experiment`: the paper's figures as grids of ordinary runs over seeds, run
//! resumably, their small results stored in the repository, their figures and tables drawn.
//!
//! - [`catalog`]: every experiment, its cells, budget and seeds; [`studies`]: the catalog's
//!   studies of options for the reset policy, [`pusher_studies`] those of pusher's default check.
//! - [`plan`]: the runs they need, keyed by resolved configuration, and where each stands.
//! - [`exec`]: the runs as child processes, J at a time; SIGINT stops and saves them.
//! - [`progress`]: the display.
//! - [`store`]: each finished run's summary and curve, one JSON per key.
//! - [`aggregate`]: seeds folded into means, spreads and statistics.
//! - [`figures`], [`tables`]: what the document shows.

pub mod aggregate;
pub mod catalog;
pub mod exec;
pub mod figures;
pub mod plan;
pub mod progress;
pub mod pusher_studies;
pub mod store;
pub mod studies;
pub mod tables;

use catalog::{Experiment, Group};
use figures::CellRuns;
use lnt_shared::cli::{Failure, say};
use plan::{Run, Status};
use std::path::{Path, PathBuf};
use std::time::Instant;
use store::{RunResult, Store};

/// Flags of `deploy/lnt experiment`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Experiments to run (the paper's fig3, fig5, fig6, fig7, fig8, fig9, fig10, fig11, fig13;
    /// the studies named study-…; smoke), or all (every figure of the
    /// paper). --list shows what each one is.
    #[arg(required_unless_present = "list")]
    pub names: Vec<String>,
    /// Seeds of every selected experiment (seeds 0..N) [default: each experiment's, 3; the
    /// gridworld's 10].
    #[arg(long)]
    pub seeds: Option<u64>,
    /// Env steps of every training run, overriding each task's budget.
    #[arg(long)]
    pub steps: Option<u64>,
    /// Only the runs on these tasks (comma-separated, e.g. pusher,cliff_walker; gridworld
    /// experiments name their layouts) [default: every task of the selected experiments].
    #[arg(long, value_delimiter = ',')]
    pub tasks: Vec<String>,
    /// Only the runs of these arms, as the experiments' tables name them (comma-separated, e.g.
    /// "LNT,status quo") [default: every arm].
    #[arg(long, value_delimiter = ',')]
    pub arms: Vec<String>,
    /// Runs at once, the cores split between them [default: one a core: on 2 cores two one-thread
    /// runs gave 1.29x the throughput of one two-thread run].
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Where the runs (with their checkpoints) and their logs go.
    #[arg(long, default_value = "runs/experiments")]
    pub out: PathBuf,
    /// The results store: runs/<key>.json of each finished run, the figures and tables.md
    /// [default: $LNT_RESULTS_DIR, else docs/experiments].
    #[arg(long)]
    pub results: Option<PathBuf>,
    /// List the runs, what is done and the time left; run nothing.
    #[arg(long, conflicts_with = "plot_only")]
    pub dry_run: bool,
    /// Redraw the figures and tables from the store; run nothing.
    #[arg(long)]
    pub plot_only: bool,
    /// List the experiments and exit.
    #[arg(long)]
    pub list: bool,
}

/// The runs on `tasks` (all of them if `tasks` is empty); a task that none of the runs is on is
/// refused by name, with the tasks they are on.
fn on_tasks(runs: Vec<Run>, tasks: &[String]) -> Result<Vec<Run>, String> {
    only(runs, tasks, "--tasks", "tasks", |r| &r.task)
}

/// The runs of `arms` (all of them if `arms` is empty), refused by name as [`on_tasks`]. The
/// list was split at every comma, and some arms' names hold one ("LNT, no hard resets"): the
/// pieces are joined back wherever they spell a known arm, the longest first.
fn of_arms(runs: Vec<Run>, arms: &[String]) -> Result<Vec<Run>, String> {
    let known: Vec<&str> = runs.iter().map(|r| r.arm.as_str()).collect();
    let mut named = Vec::new();
    let mut i = 0;
    while i < arms.len() {
        let joined = |j: usize| arms[i..j].join(",").trim().to_string();
        let j = (i + 1..=arms.len())
            .rev()
            .find(|&j| known.contains(&joined(j).as_str()))
            .unwrap_or(i + 1);
        named.push(joined(j));
        i = j;
    }
    only(runs, &named, "--arms", "arms", |r| &r.arm)
}

/// The runs whose `field` is one of `wanted` (all of them if it is empty), in the plan's order;
/// a value none of them has is refused, naming `flag` and the values they have.
fn only(
    runs: Vec<Run>,
    wanted: &[String],
    flag: &str,
    what: &str,
    field: fn(&Run) -> &String,
) -> Result<Vec<Run>, String> {
    if wanted.is_empty() {
        return Ok(runs);
    }
    let mut known: Vec<&str> = runs.iter().map(|r| field(r).as_str()).collect();
    known.sort_unstable();
    known.dedup();
    if let Some(t) = wanted.iter().find(|t| !known.contains(&t.as_str())) {
        return Err(format!(
            "{flag}: no run of the selected experiments has '{t}' (their {what}: {})",
            known.join(", ")
        ));
    }
    Ok(runs.into_iter().filter(|r| wanted.contains(field(r))).collect())
}

/// Prints one line to standard output.
fn line(text: &str) {
    say(&format!("{text}\n"));
}

fn input(m: String) -> Failure {
    Failure::Input(m)
}

fn checked_dir(flag: &str, dir: &Path) -> Result<(), Failure> {
    if dir.exists() && !dir.is_dir() {
        return Err(input(format!(
            "{flag} '{}' is a file, not a directory",
            dir.display()
        )));
    }
    Ok(())
}

/// The stored results of each cell of `e` (the seeds found so far).
fn cell_runs<'a>(
    e: &'a Experiment,
    stored: &'a [(String, RunResult)],
    seeds: &[(usize, String)],
) -> Vec<CellRuns<'a>> {
    e.cells
        .iter()
        .enumerate()
        .map(|(i, cell)| CellRuns {
            cell,
            runs: seeds
                .iter()
                .filter(|(c, _)| *c == i)
                .filter_map(|(_, key)| stored.iter().find(|(k, _)| k == key).map(|(_, r)| r))
                .collect(),
        })
        .collect()
}

/// Draws the figure of every experiment of `all` and of `selected` that has stored runs, and
/// writes their sections of `tables.md`: the selected ones at the `seeds` and `steps` given, the
/// others at their own.
fn redraw(
    selected: &[Experiment],
    seeds: Option<u64>,
    steps: Option<u64>,
    store: &Store,
) -> Result<(), Failure> {
    let mut text = String::from(
        "# Experiment tables\n\nMade by `deploy/lnt experiment --plot-only` from the stored runs in `runs/`; the claims and verdicts are in [../experiments.md](../experiments.md).\n\n",
    );
    for e in &catalog::catalog() {
        let chosen = selected.iter().any(|s| s.name == e.name);
        if !chosen && e.group == Group::Check {
            continue;
        }
        let (seeds, steps) = if chosen { (seeds, steps) } else { (None, None) };
        let one = std::slice::from_ref(e);
        let runs = plan::plan(one, seeds, steps)?;
        // Which cell each key belongs to, seed by seed.
        let mut seeds_of: Vec<(usize, String)> = Vec::new();
        for (i, cell) in e.cells.iter().enumerate() {
            let c = Experiment {
                cells: vec![cell.clone()],
                ..e.clone()
            };
            for r in plan::plan(&[c], seeds, steps)? {
                seeds_of.push((i, r.key));
            }
        }
        let stored: Vec<(String, RunResult)> = runs
            .iter()
            .filter_map(|r| {
                store
                    .get(&r.key)
                    .transpose()
                    .map(|g| g.map(|g| (r.key.clone(), g)))
            })
            .collect::<Result<_, String>>()
            .map_err(Failure::Runtime)?;
        if stored.is_empty() {
            if chosen {
                line(&format!("{}: no stored runs yet; nothing to draw", e.name));
            }
            continue;
        }
        let cells = cell_runs(e, &stored, &seeds_of);
        let figure = format!("{}.png", e.name);
        let path = store.root.join(&figure);
        match figures::draw(e, &cells, &path) {
            Ok(()) => line(&format!(
                "{}: {} of {} runs stored; drew {}",
                e.name,
                stored.len(),
                runs.len(),
                path.display()
            )),
            Err(err) => lnt_shared::tell!("warning: {} not drawn: {err}", path.display()),
        }
        text.push_str(&tables::section(e, &cells, &figure));
    }
    let path = store.root.join("tables.md");
    std::fs::write(&path, text)
        .map_err(|e| Failure::Runtime(format!("cannot write '{}': {e}", path.display())))
}

/// The rates of every stored run (task, [`plan::speed_variant`], env steps/s), for the
/// estimates: a run of an experiment not yet begun is estimated from its task's other runs.
fn stored_rates(store: &Store) -> Vec<(String, String, f64)> {
    store
        .all()
        .iter()
        .filter_map(|r| {
            let (s, _) = r.train()?;
            let flags: Vec<String> = r.command.split_whitespace().map(str::to_string).collect();
            Some((s.env.clone(), plan::speed_variant(&flags), s.env_steps_per_s))
        })
        .collect()
}

/// Whether a runner holds the lock of `out` now.
fn locked(out: &Path) -> bool {
    std::fs::File::open(out.join(".lock")).is_ok_and(|f| f.try_lock().is_err())
}

fn dry_run(runs: &[Run], store: &Store, out: &Path, jobs: usize) {
    if locked(out) {
        line(&format!(
            "a runner is at work on '{}' now: the runs it has begun show as started or partial",
            out.display()
        ));
    }
    let rates = stored_rates(store);
    let (mut done, mut left) = (0, 0.0);
    for r in runs {
        let st = plan::status(r, store, out);
        let at = match st {
            Status::Done => {
                done += 1;
                None
            }
            Status::Finished => Some(r.steps),
            Status::Partial { env_steps } => Some(env_steps),
            Status::Started | Status::New => Some(0),
        };
        let what = match st {
            Status::Done => "done".to_string(),
            Status::Finished => "finished, to be stored".into(),
            Status::Partial { env_steps } => format!("partial ({env_steps}/{})", r.steps),
            Status::Started => "started, no checkpoint".into(),
            Status::New => "to run".into(),
        };
        let mut row = format!("{:<24} {:<46} {}", what, r.label, r.key);
        if let Some(at) = at {
            let s = progress::seconds_left(r, at, &rates);
            left += s;
            row.push_str(&format!("  ~{}", progress::duration(s)));
        }
        line(&row);
    }
    line(&format!(
        "{done} of {} runs done; about {} left with {jobs} job(s) at once",
        runs.len(),
        progress::duration(left / jobs.max(1) as f64)
    ));
}

/// `deploy/lnt experiment`.
pub fn run(args: &Args) -> Result<(), Failure> {
    if args.list {
        for e in catalog::catalog() {
            let heading = e.claim_heading().to_lowercase();
            line(&format!(
                "{:<19} {}\n{:<19} {heading}: {}",
                e.name, e.title, "", e.claim
            ));
        }
        return Ok(());
    }
    let experiments = catalog::select(&args.names).map_err(input)?;
    if args.seeds == Some(0) {
        return Err(input("--seeds must be at least 1, got 0".into()));
    }
    if args.steps == Some(0) {
        return Err(input(
            "--steps must be a positive number of env steps, got 0".into(),
        ));
    }
    if args.jobs == Some(0) {
        return Err(input("--jobs must be at least 1, got 0".into()));
    }
    let results = args
        .results
        .clone()
        .or_else(|| std::env::var_os("LNT_RESULTS_DIR").map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from("docs/experiments"));
    checked_dir("--out", &args.out)?;
    checked_dir("--results", &results)?;
    let store = Store::new(&results);
    let planned = plan::plan(&experiments, args.seeds, args.steps)?;
    let runs = on_tasks(planned, &args.tasks)
        .and_then(|r| of_arms(r, &args.arms))
        .map_err(input)?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = args.jobs.unwrap_or(cores).min(runs.len().max(1));
    if args.plot_only {
        return redraw(&experiments, args.seeds, args.steps, &store);
    }
    if args.dry_run {
        dry_run(&runs, &store, &args.out, jobs);
        return Ok(());
    }
    std::fs::create_dir_all(&args.out)
        .map_err(|e| Failure::Runtime(format!("cannot create '{}': {e}", args.out.display())))?;
    let lock_path = args.out.join(".lock");
    let lock = std::fs::File::create(&lock_path)
        .map_err(|e| Failure::Runtime(format!("cannot create '{}': {e}", lock_path.display())))?;
    if lock.try_lock().is_err() {
        return Err(input(format!(
            "another 'deploy/lnt experiment' is running on '{}'; wait for it or choose another --out",
            args.out.display()
        )));
    }
    let opts = exec::Options {
        out: args.out.clone(),
        jobs,
        threads: (cores / jobs).max(1),
    };
    let done = runs.iter().filter(|r| store.has(&r.key)).count();
    line(&format!(
        "{}: {} runs, {done} done; {} at once, {} thread(s) each; runs in {}, results in {}",
        experiments.iter().map(|e| e.name).collect::<Vec<_>>().join(" "),
        runs.len(),
        opts.jobs,
        opts.threads,
        args.out.display(),
        results.display()
    ));
    let mut progress = progress::Progress::new(runs.len(), done, jobs, stored_rates(&store));
    let start = Instant::now();
    let report = exec::execute(&runs, &store, &opts, &mut progress);
    drop(progress);
    let wall = start.elapsed().as_secs_f64();
    if !report.done.is_empty() {
        line(&format!(
            "{} runs finished in {} (their own wall time {}, {} at once)",
            report.done.len(),
            progress::duration(wall),
            progress::duration(report.runs_wall_s),
            opts.jobs
        ));
    }
    let complete = runs.iter().all(|r| store.has(&r.key));
    if complete || !report.done.is_empty() {
        redraw(&experiments, args.seeds, args.steps, &store)?;
    }
    if !report.failed.is_empty() {
        let list: Vec<String> = report
            .failed
            .iter()
            .map(|(l, log)| format!("{l} ({})", log.display()))
            .collect();
        return Err(Failure::Runtime(format!(
            "{} run(s) failed: {}",
            list.len(),
            list.join("; ")
        )));
    }
    if report.stopped {
        return Err(Failure::Stopped(
            "every run saved its checkpoint; the same command goes on from there".into(),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fig6_runs() -> Vec<Run> {
        let e = catalog::select(&["fig6".to_string()]).unwrap();
        plan::plan(&e, Some(1), Some(1000)).unwrap()
    }

    fn runs_on(tasks: &[&str]) -> Vec<Run> {
        on_tasks(
            fig6_runs(),
            &tasks.iter().map(|t| t.to_string()).collect::<Vec<_>>(),
        )
        .unwrap()
    }

    #[test]
    fn the_task_filter_keeps_only_the_runs_on_the_tasks_named() {
        let all = runs_on(&[]);
        let pusher = runs_on(&["pusher"]);
        assert!(!pusher.is_empty() && pusher.len() < all.len());
        assert!(pusher.iter().all(|r| r.task == "pusher"));
        let two = runs_on(&["pusher", "cliff_walker"]);
        let expected = all
            .iter()
            .filter(|r| r.task == "pusher" || r.task == "cliff_walker")
            .count();
        assert_eq!(two.len(), expected);
        let keys: Vec<&str> = all
            .iter()
            .filter(|r| r.task == "pusher")
            .map(|r| r.key.as_str())
            .collect();
        assert_eq!(
            pusher.iter().map(|r| r.key.as_str()).collect::<Vec<_>>(),
            keys,
            "in the plan's order"
        );
    }

    #[test]
    fn a_task_no_run_is_on_is_refused_by_name() {
        let err = on_tasks(fig6_runs(), &["ball_in_cup".to_string()]).unwrap_err();
        assert!(err.contains("'ball_in_cup'") && err.contains("pusher"), "{err}");
    }

    #[test]
    fn the_arm_filter_keeps_only_the_runs_of_the_arms_named_and_refuses_others_by_name() {
        let lnt = of_arms(fig6_runs(), &["LNT".to_string()]).unwrap();
        assert!(!lnt.is_empty() && lnt.len() < fig6_runs().len());
        assert!(
            lnt.iter()
                .all(|r| r.arm == "LNT" && r.label.contains(" LNT seed"))
        );
        // A name with a comma in it, split by the list's commas, and a space after a comma.
        let fig5 = plan::plan(&catalog::select(&["fig5".into()]).unwrap(), Some(1), Some(1000)).unwrap();
        let pieces = |s: &str| s.split(',').map(String::from).collect::<Vec<_>>();
        let picked = of_arms(fig5.clone(), &pieces("LNT, no hard resets, status quo")).unwrap();
        let arms: Vec<&str> = picked.iter().map(|r| r.arm.as_str()).collect();
        assert!(
            arms.contains(&"LNT, no hard resets") && arms.contains(&"status quo"),
            "{arms:?}"
        );
        assert!(!arms.contains(&"forward-only"), "{arms:?}");
        let err = of_arms(fig5, &pieces("LNT, no resets")).unwrap_err();
        assert!(err.contains("'LNT'"), "{err}");
        let err = of_arms(fig6_runs(), &["LTN".to_string()]).unwrap_err();
        assert!(
            err.contains("--arms") && err.contains("'LTN'") && err.contains("status quo"),
            "{err}"
        );
    }
}
