//! `lnt-learner train`: a Leave No Trace training run on a continuous task.
//!
//! In its own process ([`run`] with a launch file, as `deploy/lnt train` starts it) the learner
//! creates the run's services, says it is ready, and serves the actor processes until the budget
//! is spent or a signal arrives. With `--inline` the same [`core::Learner`] and the same actors
//! (`lnt_actor::runner::Actor`) run in this one process over iceoryx2's process-local transport,
//! stepped in a fixed order, so a seed gives the same run bit for bit.
//!
//! - [`core`]: the learner (replay, agents, ports, update schedule).
//! - [`session`]: evaluations, metrics, checkpoints, progress, summary.
//! - [`eval_worker`]: the evaluator thread.
//! - [`checkpointing`]: writing and restoring a checkpoint.
//! - [`report`]: `summary.json` and the figures.

pub mod checkpointing;
pub mod core;
pub mod eval_worker;
pub mod report;
pub mod session;

use crate::operator::OperatorMode;
use core::Learner;
use iceoryx2::prelude::{ipc, local};
use lnt_actor::runner::{Actor, Progress};
use lnt_controller::{AbortRule, Mode};
use lnt_seeding as seeding;
use lnt_shared::checkpoint::Checkpoint;
use lnt_shared::cli::{Failure, program_name, say, utc_stamp};
use lnt_shared::ipc::{RunName, is_alive, node, quiet_logs};
use lnt_shared::train_config::{Overrides, Preset, TrainConfig};
use report::TrainSummary;
use session::Session;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::time::{Duration, Instant};

/// Flags of `deploy/lnt train`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The task: cliff_cheetah, cliff_walker, pusher, ball_in_cup or peg_insertion [default: pusher].
    #[arg(long)]
    pub env: Option<String>,
    /// The protocol: lnt, status-quo (a hard reset after every forward episode, the episodic
    /// baseline) or forward-only (never a reset) [default: lnt].
    #[arg(long)]
    pub mode: Option<Mode>,
    /// Actor processes (each steps one env) [default: 1].
    #[arg(long)]
    pub actors: Option<usize>,
    /// Env steps of all actors (forward and reset) after which the run ends [default: the
    /// preset's, 60000 quick, 1000000 paper].
    #[arg(long, allow_negative_numbers = true)]
    pub steps: Option<i64>,
    /// Defaults: quick (minutes on 2 cores: 5 reset critics, half an update per step) or paper
    /// (App. F.3: 20 critics per agent, an update per step).
    #[arg(long, default_value = "quick")]
    pub preset: Preset,
    /// The root seed of every random stream [default: 0].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Q_min: a forward action whose folded reset Q-value is below this is aborted (Q lies in
    /// [0, 100) with rewards in [0, 1] and γ = 0.99) [default: 10].
    #[arg(long, allow_hyphen_values = true, value_parser = finite_f32)]
    pub q_min: Option<f32>,
    /// Critics of the reset agent's ensemble [default: 5 quick, 20 paper].
    #[arg(long)]
    pub ensemble: Option<usize>,
    /// How the ensemble's values fold before the comparison with Q_min: min (pessimistic), mean
    /// (realistic), max (optimistic) or none [default: min].
    #[arg(long)]
    pub abort_rule: Option<AbortRule>,
    /// N: failed reset attempts before a hard reset [default: 1].
    #[arg(long)]
    pub reset_attempts: Option<u32>,
    /// Where to write the run [default: runs/train-<env>-<mode>-<UTC time>].
    #[arg(long)]
    pub run_dir: Option<PathBuf>,
    /// Replace an earlier run's results in --run-dir.
    #[arg(long, conflicts_with = "resume")]
    pub overwrite: bool,
    /// Go on with the run in --run-dir from its checkpoint: its configuration, both agents, the
    /// replay, the counters and the history. Only --steps (a larger budget) may change;
    /// --inline may be repeated for a run made with it.
    #[arg(long, requires = "run_dir", conflicts_with_all = ["env", "mode", "actors", "seed", "q_min", "ensemble", "abort_rule", "reset_attempts", "settings", "manual_resets"])]
    pub resume: bool,
    /// Run the actors inside this process, deterministically (the same seed gives the same
    /// summary, timings aside).
    #[arg(long)]
    pub inline: bool,
    /// A person performs each hard reset and confirms it on this terminal (for a real robot).
    #[arg(long)]
    pub manual_resets: bool,
    /// Any other setting of the resolved configuration, as SECTION.KEY=VALUE (repeatable), e.g.
    /// `--set reset.tau=0.005 --set learner.cadence=active`; see the run's config.toml for all.
    #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
    pub settings: Vec<String>,
    /// Where to say that the learner is ready (used by deploy/lnt, which then starts the actors).
    #[arg(long, hide = true)]
    pub launch_file: Option<PathBuf>,
}

fn input(m: String) -> Failure {
    Failure::Input(m)
}

fn runtime(m: String) -> Failure {
    Failure::Runtime(m)
}

/// A run name from the run directory and this process: unique among the runs on the machine.
fn run_name(dir: &Path) -> String {
    let abs = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
    let h = abs
        .to_string_lossy()
        .bytes()
        .fold(0u64, |h, b| seeding::derive(h, &[], u64::from(b)));
    format!(
        "lnt-{:012x}",
        seeding::derive(h, &["run"], u64::from(std::process::id())) >> 16
    )
}

/// Reads the checkpoint of the run to resume and its configuration (with a new run name and,
/// given `--steps`, a larger budget).
fn prepare_resume(args: &Args) -> Result<(TrainConfig, PathBuf, Option<Checkpoint>), Failure> {
    let dir = args
        .run_dir
        .clone()
        .expect("clap requires --run-dir with --resume");
    let checkpoint = Checkpoint::open(&dir).map_err(input)?;
    let mut config = checkpoint.manifest.config.clone();
    if args.inline && !config.run.inline {
        return Err(input(format!(
            "the run in '{}' was made with actor processes; resume it without --inline",
            dir.display()
        )));
    }
    config.run.name = run_name(&dir);
    if let Some(steps) = args.steps {
        if steps <= checkpoint.manifest.env_steps as i64 {
            return Err(input(format!(
                "--steps {steps} is no more than the {} env steps the checkpoint has already taken",
                checkpoint.manifest.env_steps
            )));
        }
        config.run.steps = steps as u64;
    } else {
        let (f, r) = checkpoint.manifest.owed_updates;
        if checkpoint.manifest.env_steps >= config.run.steps && f < 1.0 && r < 1.0 {
            return Err(input(format!(
                "the run in '{}' has finished its {} env steps and every update they paid for; pass a larger --steps to go on",
                dir.display(),
                config.run.steps
            )));
        }
    }
    config.validate().map_err(input)?;
    let path = dir.join("config.toml");
    std::fs::write(&path, config.to_toml())
        .map_err(|e| runtime(format!("cannot write '{}': {e}", path.display())))?;
    Ok((config, dir, Some(checkpoint)))
}

/// Checks the flags and resolves the configuration; prepares the run directory.
pub fn prepare(args: &Args) -> Result<(TrainConfig, PathBuf, Option<Checkpoint>), Failure> {
    if args.resume {
        return prepare_resume(args);
    }
    let steps = match args.steps {
        Some(s) if s <= 0 => {
            return Err(input(format!(
                "--steps must be a positive number of env steps, got {s}"
            )));
        }
        s => s.map(|s| s as u64),
    };
    let overrides = Overrides {
        env: args.env.clone(),
        mode: args.mode,
        actors: args.actors,
        steps,
        seed: args.seed,
        q_min: args.q_min,
        ensemble: args.ensemble,
        abort_rule: args.abort_rule,
        reset_attempts: args.reset_attempts,
        inline: args.inline,
        manual_resets: args.manual_resets,
    };
    // Check everything before touching the disk.
    let resolve = |name: &str| {
        TrainConfig::resolve(args.preset, &overrides, name).and_then(|c| c.with_settings(&args.settings))
    };
    resolve("check").map_err(input)?;
    let dir = args.run_dir.clone().unwrap_or_else(|| {
        let env = args
            .env
            .clone()
            .unwrap_or_else(|| lnt_shared::train_config::DEFAULT_ENV.into());
        let mode = args.mode.unwrap_or(Mode::Lnt);
        PathBuf::from(format!("runs/train-{env}-{mode}-{}", utc_stamp()))
    });
    if dir.exists() && !dir.is_dir() {
        return Err(input(format!(
            "--run-dir '{}' is a file, not a directory",
            dir.display()
        )));
    }
    let held = RUN_FILES.iter().find(|f| dir.join(f).exists());
    match held {
        Some(f) if !args.overwrite => {
            return Err(input(format!(
                "run directory '{}' already holds a run (its {f}); pass --resume to go on with it, --overwrite to replace it, or choose another --run-dir",
                dir.display()
            )));
        }
        Some(_) => clear_run(&dir).map_err(runtime)?,
        None => {}
    }
    std::fs::create_dir_all(&dir).map_err(|e| runtime(format!("cannot create '{}': {e}", dir.display())))?;
    let config = resolve(&run_name(&dir)).map_err(input)?;
    let path = dir.join("config.toml");
    std::fs::write(&path, config.to_toml())
        .map_err(|e| runtime(format!("cannot write '{}': {e}", path.display())))?;
    Ok((config, dir, None))
}

/// A number of f32's range: clap would read `1e308` as infinity.
fn finite_f32(text: &str) -> Result<f32, String> {
    let v: f64 = text.parse().map_err(|e| format!("{e}"))?;
    if v.is_nan() || v.abs() > f64::from(f32::MAX) {
        return Err(format!("{text} is not a finite number of f32's range"));
    }
    Ok(v as f32)
}

/// What a run leaves in its directory (besides `config.toml` and TensorBoard event files),
/// the checkpoint's sides of an interrupted atomic swap included.
const RUN_FILES: [&str; 7] = [
    "summary.json",
    "checkpoint",
    "checkpoint.old",
    "checkpoint.tmp",
    "metrics.csv",
    report::EVAL_PLOT,
    report::HARD_RESET_PLOT,
];

/// Removes an earlier run's results from `dir` (`--overwrite`), so none mixes with the new run's.
fn clear_run(dir: &Path) -> Result<(), String> {
    let fail = |p: &Path, e: std::io::Error| format!("cannot remove '{}': {e}", p.display());
    for f in RUN_FILES {
        let p = dir.join(f);
        let removed = if p.is_dir() {
            std::fs::remove_dir_all(&p)
        } else {
            std::fs::remove_file(&p)
        };
        match removed {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(fail(&p, e)),
            _ => {}
        }
    }
    let entries = std::fs::read_dir(dir).map_err(|e| format!("cannot read '{}': {e}", dir.display()))?;
    for entry in entries.flatten() {
        if entry
            .file_name()
            .to_string_lossy()
            .starts_with("events.out.tfevents.")
        {
            std::fs::remove_file(entry.path()).map_err(|e| fail(&entry.path(), e))?;
        }
    }
    Ok(())
}

/// `lnt-learner train`.
pub fn run(args: &Args) -> Result<(), Failure> {
    quiet_logs();
    let (config, dir, resumed) = prepare(args)?;
    let (summary, signalled) = if config.run.inline {
        run_inline(&config, &dir, resumed.as_ref())?
    } else {
        run_process(&config, &dir, args.launch_file.as_deref(), resumed.as_ref())?
    };
    say(&format!(
        "{} {}: {} env steps, final eval {}, hard resets {} (status quo {}), early aborts {}, {:.0} s\nresults in {}\n",
        summary.env,
        summary.mode,
        summary.total_env_steps,
        summary
            .final_eval_reward
            .map_or_else(|| "-".into(), |r| format!("{r:.4}")),
        summary.hard_resets,
        summary.status_quo_hard_resets,
        summary.early_aborts,
        summary.wall_s,
        dir.display()
    ));
    if !signalled {
        return Ok(());
    }
    Err(Failure::Stopped(format!(
        "SIGINT or SIGTERM ended the run at {} of {} env steps; the checkpoint is saved: go on with `{} train --resume --run-dir {}`",
        summary.total_env_steps,
        config.run.steps,
        program_name("lnt-learner"),
        dir.display()
    )))
}

/// The learner process: actors are other processes (the deploy script starts them once the
/// launch file says ready).
fn run_process(
    config: &TrainConfig,
    dir: &Path,
    launch: Option<&Path>,
    resumed: Option<&Checkpoint>,
) -> Result<(TrainSummary, bool), Failure> {
    let run = RunName::new(&config.run.name).map_err(|e| input(e.0))?;
    let node = node::<ipc::Service>(&run, "learner").map_err(|e| runtime(e.0))?;
    let operator = if config.run.manual_resets {
        OperatorMode::Manual
    } else {
        OperatorMode::Simulator
    };
    let mut learner = Learner::new(&node, config, Some(operator)).map_err(runtime)?;
    if let Some(c) = resumed {
        checkpointing::restore(c, &mut learner).map_err(input)?;
    }
    let mut session = Session::start(dir, &learner, resumed.map(|c| &c.manifest)).map_err(runtime)?;
    if let Some(path) = launch {
        let text = format!(
            "run_dir={}\nrun_name={}\nactors={}\nready=1\n",
            dir.display(),
            config.run.name,
            config.run.actors
        );
        std::fs::write(path, text).map_err(|e| runtime(format!("cannot write '{}': {e}", path.display())))?;
    } else {
        eprintln!(
            "learner ready: start {} actor(s) with `lnt-actor run --run-dir {} --rank R`",
            config.run.actors,
            dir.display()
        );
    }
    // A failure to take data or to serve the operator (say, the person's terminal closed)
    // ends the run early, but what it has is saved first, as after a signal.
    let (mut signalled, mut failed) = (false, None);
    while !learner.done() {
        if node.wait(Duration::ZERO).is_err() {
            signalled = true;
            break;
        }
        let busy = match learner.poll() {
            Ok(busy) => busy,
            Err(e) => {
                failed = Some(e);
                break;
            }
        };
        session.tick(&mut learner).map_err(runtime)?;
        if !busy && node.wait(Duration::from_micros(200)).is_err() {
            signalled = true;
            break;
        }
    }
    learner.stop().map_err(runtime)?;
    // The actors flush their last transitions when told to stop; take them before the end.
    let deadline = Instant::now() + Duration::from_secs(5);
    while failed.is_none() && Instant::now() < deadline {
        if let Err(e) = learner.poll() {
            failed = Some(e);
            break;
        }
        let alive = (0..config.run.actors).any(|r| is_alive::<ipc::Service>(&run, &format!("actor-{r}")));
        if !alive {
            if let Err(e) = learner.poll() {
                failed = Some(e);
            }
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let summary = session
        .finish(&mut learner, signalled || failed.is_some())
        .map_err(runtime)?;
    match failed {
        None => Ok((summary, signalled)),
        Some(e) => Err(runtime(format!(
            "{e}; the run stopped at {} env steps and its checkpoint is saved: go on with `{} train --resume --run-dir {}`",
            summary.total_env_steps,
            program_name("lnt-learner"),
            dir.display()
        ))),
    }
}

/// Decisions an in-process actor takes before the next one gets its turn.
const INLINE_TURN: usize = 64;

/// The in-process run: the same learner and actors, stepped in a fixed order.
fn run_inline(
    config: &TrainConfig,
    dir: &Path,
    resumed: Option<&Checkpoint>,
) -> Result<(TrainSummary, bool), Failure> {
    let run = RunName::new(&config.run.name).map_err(|e| input(e.0))?;
    let node = Rc::new(node::<local::Service>(&run, "learner").map_err(|e| runtime(e.0))?);
    let mut learner = Learner::new(&*node, config, None).map_err(runtime)?;
    let mut actors = (0..config.run.actors as u32)
        .map(|rank| Actor::new(&node, config, rank, 0, false))
        .collect::<Result<Vec<_>, _>>()?;
    if let Some(c) = resumed {
        checkpointing::restore(c, &mut learner).map_err(input)?;
    }
    let mut session = Session::start(dir, &learner, resumed.map(|c| &c.manifest)).map_err(runtime)?;
    let (mut signalled, mut idle) = (false, 0);
    while !learner.done() {
        if node.wait(Duration::ZERO).is_err() {
            signalled = true;
            break;
        }
        let mut stepped = 0;
        for actor in &mut actors {
            for _ in 0..INLINE_TURN {
                match actor.step()? {
                    Progress::Stepped => stepped += 1,
                    Progress::Waiting | Progress::Stopped => break,
                }
            }
        }
        let busy = learner.poll().map_err(runtime)?;
        session.tick(&mut learner).map_err(runtime)?;
        // The first rounds connect the actors; after that a round with no step and nothing for
        // the learner would repeat forever.
        idle = if stepped == 0 && !busy { idle + 1 } else { 0 };
        if idle > 3 {
            let stalled = "the in-process run stalled: no actor may step and the learner has nothing to do";
            return Err(runtime(stalled.into()));
        }
    }
    learner.stop().map_err(runtime)?;
    for actor in &mut actors {
        while actor.step()? != Progress::Stopped {}
        actor.finish()?;
    }
    learner.poll().map_err(runtime)?;
    let summary = session.finish(&mut learner, signalled).map_err(runtime)?;
    Ok((summary, signalled))
}

/// Flags of `lnt-learner cleanup`.
#[derive(clap::Args, Debug, Clone)]
pub struct CleanupArgs {
    /// The run whose stale shared memory to remove.
    #[arg(long)]
    pub run_name: String,
}

/// `lnt-learner cleanup`: removes what dead processes of a run left in shared memory (creating
/// a node cleans up every dead node's resources).
pub fn cleanup(args: &CleanupArgs) -> Result<(), Failure> {
    quiet_logs();
    let run = RunName::new(&args.run_name).map_err(|e| input(e.0))?;
    let node = node::<ipc::Service>(&run, "cleanup").map_err(|e| runtime(e.0))?;
    let _ = node.try_cleanup_dead_nodes();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overwriting_clears_every_result_and_keeps_the_rest() {
        let dir = std::env::temp_dir().join(format!("lnt-clear-run-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        for d in ["checkpoint", "checkpoint.old"] {
            std::fs::create_dir_all(dir.join(d)).unwrap();
            std::fs::write(dir.join(d).join("manifest.toml"), "x").unwrap();
        }
        for f in [
            "metrics.csv",
            report::EVAL_PLOT,
            "events.out.tfevents.1.h.2.0",
            "notes.txt",
        ] {
            std::fs::write(dir.join(f), "x").unwrap();
        }
        assert!(RUN_FILES.iter().any(|f| dir.join(f).exists()));
        clear_run(&dir).unwrap();
        assert!(
            RUN_FILES.iter().all(|f| !dir.join(f).exists()),
            "every result is gone"
        );
        assert!(!dir.join("events.out.tfevents.1.h.2.0").exists());
        assert!(dir.join("notes.txt").exists(), "what is not a run's result stays");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
