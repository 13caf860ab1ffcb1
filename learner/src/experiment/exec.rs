//! Running an experiment's runs: up to J child processes at once (`lnt-learner train --inline` or
//! `lnt-learner gridworld`), the cores split between them, each in its own run directory with
//! its output in a log; a finished run's results go into the store. SIGINT, SIGTERM or SIGHUP
//! stops every child cleanly (each saves its checkpoint) and the same command later goes on.

use super::catalog::Kind;
use super::plan::{Run, Status, config_key, run_dir, status};
use super::progress::Progress;
use super::store::{Outcome, RunResult, Store, curve_of_metrics};
use crate::gridworld_study::summary::Summary as GridSummary;
use crate::train::report::TrainSummary;
use lnt_shared::train_config::TrainConfig;
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

/// Makes SIGINT, SIGTERM and SIGHUP set [`STOP`] instead of ending this process.
fn catch_signals() {
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_signal as *const () as usize;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(sig, &action, std::ptr::null_mut());
        }
    }
}

/// How runs are executed.
#[derive(Clone, Debug)]
pub struct Options {
    /// The run directories and logs (`OUT/runs/<key>`, `OUT/logs/<key>.log`).
    pub out: PathBuf,
    /// Runs at once.
    pub jobs: usize,
    /// Threads of each run.
    pub threads: usize,
}

/// How the runs went.
#[derive(Clone, Debug, Default)]
pub struct Report {
    pub done: Vec<String>,
    /// Runs that failed, with their log.
    pub failed: Vec<(String, PathBuf)>,
    pub stopped: bool,
    /// The runs' own wall time (from their summaries), summed.
    pub runs_wall_s: f64,
}

struct Job {
    run: Run,
    child: Child,
    started: Instant,
}

fn log_path(out: &Path, key: &str) -> PathBuf {
    out.join("logs").join(format!("{key}.log"))
}

/// The child process that makes (or goes on with) `run` in `dir`.
fn command(run: &Run, dir: &Path, st: Status, opts: &Options) -> Result<Command, String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this program: {e}"))?;
    let mut cmd = Command::new(exe);
    let dir_flag = ["--run-dir".to_string(), dir.display().to_string()];
    match (run.kind, st) {
        (Kind::Train, Status::Partial { .. }) => {
            cmd.arg("train").args(["--resume", "--inline"]).args(dir_flag);
        }
        (Kind::Train, _) => {
            cmd.arg("train")
                .args(&run.flags)
                .args(dir_flag)
                .arg("--overwrite");
        }
        (Kind::Gridworld, _) => {
            cmd.arg("gridworld").args(&run.flags).args(dir_flag).args([
                "--overwrite",
                "--threads",
                &opts.threads.to_string(),
            ]);
        }
    }
    let log_file = log_path(&opts.out, &run.key);
    std::fs::create_dir_all(log_file.parent().expect("a log has a folder"))
        .map_err(|e| format!("cannot create '{}': {e}", opts.out.join("logs").display()))?;
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log_file)
        .map_err(|e| format!("cannot open '{}': {e}", log_file.display()))?;
    let log2 = log.try_clone().map_err(|e| e.to_string())?;
    cmd.env("RAYON_NUM_THREADS", opts.threads.to_string())
        .env("LNT_PROG", "deploy/lnt")
        .stdin(Stdio::null())
        .stdout(log)
        .stderr(log2)
        // Its own process group: a Ctrl-C reaches this runner, which stops each child once.
        .process_group(0);
    // SAFETY: prctl is async-signal-safe; the child learns of this runner's death by SIGINT and
    // saves its checkpoint rather than training on unsupervised.
    unsafe {
        cmd.pre_exec(|| {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGINT);
            Ok(())
        });
    }
    Ok(cmd)
}

/// The key of the configuration a training run directory holds (the run name aside), to check
/// that the child ran what the plan keyed.
fn key_of_dir(dir: &Path) -> Result<String, String> {
    let path = dir.join("config.toml");
    let text =
        std::fs::read_to_string(&path).map_err(|e| format!("cannot read '{}': {e}", path.display()))?;
    let config: TrainConfig =
        toml::from_str(&text).map_err(|e| format!("'{}' does not parse: {e}", path.display()))?;
    Ok(config_key(&config))
}

/// Reads a finished run's results from its directory.
pub fn collect(run: &Run, dir: &Path) -> Result<RunResult, String> {
    let read = |name: &str| {
        let p = dir.join(name);
        std::fs::read_to_string(&p).map_err(|e| format!("cannot read '{}': {e}", p.display()))
    };
    let outcome = match run.kind {
        Kind::Train => {
            let key = key_of_dir(dir)?;
            if key != run.key {
                return Err(format!(
                    "'{}' holds a run of another configuration (key {key}, planned {})",
                    dir.display(),
                    run.key
                ));
            }
            let summary: Box<TrainSummary> =
                serde_json::from_str(&read("summary.json")?).map_err(|e| format!("summary.json: {e}"))?;
            let curve = curve_of_metrics(&read("metrics.csv")?)?;
            Outcome::Train { summary, curve }
        }
        Kind::Gridworld => {
            let summary: GridSummary =
                serde_json::from_str(&read("summary.json")?).map_err(|e| format!("summary.json: {e}"))?;
            Outcome::Gridworld { summary }
        }
    };
    Ok(RunResult {
        key: run.key.clone(),
        command: run.command(),
        commit: std::env::var("LNT_COMMIT").ok().filter(|c| !c.is_empty()),
        outcome,
    })
}

fn wall_of(result: &RunResult) -> f64 {
    match &result.outcome {
        Outcome::Train { summary, .. } => summary.wall_s,
        Outcome::Gridworld { summary } => summary.wall_s,
    }
}

/// Runs every run of `runs` not yet stored, `opts.jobs` at a time, storing each as it finishes.
pub fn execute(runs: &[Run], store: &Store, opts: &Options, progress: &mut Progress) -> Report {
    catch_signals();
    let mut report = Report::default();
    let mut queue: Vec<(Run, Status)> = Vec::new();
    for run in runs {
        match status(run, store, &opts.out) {
            Status::Done => {}
            Status::Finished => {
                match collect(run, &run_dir(&opts.out, &run.key)).and_then(|r| store.put(&r).map(|_| r)) {
                    Ok(r) => {
                        report.runs_wall_s += wall_of(&r);
                        progress.finished(run, &r);
                        report.done.push(run.key.clone());
                    }
                    Err(e) => {
                        lnt_shared::tell!("{}: {e}", run.label);
                        report
                            .failed
                            .push((run.label.clone(), log_path(&opts.out, &run.key)));
                    }
                }
            }
            st => queue.push((run.clone(), st)),
        }
    }
    queue.reverse();
    let mut jobs: Vec<Job> = Vec::new();
    let mut signalled = false;
    loop {
        if STOP.load(Ordering::SeqCst) && !signalled {
            signalled = true;
            report.stopped = true;
            for j in &jobs {
                // SAFETY: kill on a child's pid, which this process has not yet reaped.
                unsafe { libc::kill(j.child.id() as libc::pid_t, libc::SIGINT) };
            }
        }
        while !signalled && jobs.len() < opts.jobs.max(1) {
            let Some((run, st)) = queue.pop() else { break };
            let dir = run_dir(&opts.out, &run.key);
            let spawned = command(&run, &dir, st, opts)
                .and_then(|mut c| c.spawn().map_err(|e| format!("cannot start the run: {e}")));
            match spawned {
                Ok(child) => {
                    progress.started(&run, st);
                    jobs.push(Job {
                        run,
                        child,
                        started: Instant::now(),
                    });
                }
                Err(e) => {
                    lnt_shared::tell!("{}: {e}", run.label);
                    report
                        .failed
                        .push((run.label.clone(), log_path(&opts.out, &run.key)));
                }
            }
        }
        if jobs.is_empty() {
            break;
        }
        let mut i = 0;
        while i < jobs.len() {
            match jobs[i].child.try_wait() {
                Ok(None) => i += 1,
                Ok(Some(exit)) => {
                    let job = jobs.swap_remove(i);
                    let dir = run_dir(&opts.out, &job.run.key);
                    let log = log_path(&opts.out, &job.run.key);
                    if exit.success() {
                        match collect(&job.run, &dir).and_then(|r| store.put(&r).map(|_| r)) {
                            Ok(r) => {
                                report.runs_wall_s += wall_of(&r);
                                progress.finished(&job.run, &r);
                                report.done.push(job.run.key.clone());
                            }
                            Err(e) => {
                                lnt_shared::tell!("{}: {e}", job.run.label);
                                report.failed.push((job.run.label.clone(), log));
                            }
                        }
                    } else if signalled && (exit.code() == Some(130) || exit.signal() == Some(libc::SIGINT)) {
                        // A child stopped before it could catch the signal had nothing to save.
                        progress.stopped(&job.run, job.started.elapsed());
                    } else {
                        progress.failed(&job.run, &exit.to_string(), &log);
                        report.failed.push((job.run.label.clone(), log));
                    }
                }
                Err(e) => {
                    let job = jobs.swap_remove(i);
                    lnt_shared::tell!("{}: cannot wait for the run: {e}", job.run.label);
                    report
                        .failed
                        .push((job.run.label.clone(), log_path(&opts.out, &job.run.key)));
                }
            }
        }
        let running: Vec<(&Run, Option<u64>)> = jobs
            .iter()
            .map(|j| {
                (
                    &j.run,
                    super::plan::last_env_steps(&run_dir(&opts.out, &j.run.key)),
                )
            })
            .collect();
        progress.tick(&running, queue.iter().map(|q| &q.0));
        std::thread::sleep(Duration::from_millis(250));
    }
    report
}
