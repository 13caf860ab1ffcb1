//! `lnt-actor run`: one actor process of a training run. It reads the run's resolved
//! configuration, steps its actor until the learner says stop (or a signal arrives), and exits
//! cleanly, releasing its shared memory.

use crate::runner::{Actor, Progress};
use iceoryx2::prelude::ipc;
use lnt_shared::cli::Failure;
use lnt_shared::ipc::{RunName, is_alive, node, quiet_logs};
use lnt_shared::train_config::TrainConfig;
use std::path::PathBuf;
use std::rc::Rc;
use std::time::Duration;

/// Flags of `lnt-actor run` (the deploy script passes them).
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The run directory whose `config.toml` describes the run.
    #[arg(long)]
    pub run_dir: PathBuf,
    /// This actor's rank, from 0 to the run's actors − 1 (it seeds the actor's random streams).
    #[arg(long)]
    pub rank: u32,
}

/// Decisions between two checks for a termination signal.
const SIGNAL_CHECK_EVERY: u32 = 64;

/// Runs one actor process to the end.
pub fn run(args: &Args) -> Result<(), Failure> {
    quiet_logs();
    let config = TrainConfig::load(&args.run_dir).map_err(Failure::Input)?;
    if args.rank as usize >= config.run.actors {
        return Err(Failure::Input(format!(
            "--rank {} is out of range: the run has {} actors (ranks 0 to {})",
            args.rank,
            config.run.actors,
            config.run.actors - 1
        )));
    }
    let run = RunName::new(&config.run.name).map_err(|e| Failure::Input(e.0))?;
    let node = Rc::new(
        node::<ipc::Service>(&run, &format!("actor-{}", args.rank)).map_err(|e| Failure::Runtime(e.0))?,
    );
    let mut actor = Actor::new(&node, &config, args.rank, std::process::id(), None)?;
    let mut since_check = 0;
    let outcome = loop {
        since_check += 1;
        if since_check >= SIGNAL_CHECK_EVERY {
            since_check = 0;
            if node.wait(Duration::ZERO).is_err() {
                break Ok(());
            }
        }
        match actor.step() {
            Ok(Progress::Stepped) => {}
            Ok(Progress::Waiting) => {
                if node.wait(Duration::from_millis(1)).is_err() {
                    break Ok(());
                }
            }
            Ok(Progress::Stopped) => break Ok(()),
            Err(Failure::Input(e)) => break Err(Failure::Input(format!("actor {}: {e}", args.rank))),
            Err(Failure::Runtime(e)) => {
                // Whatever IPC call noticed it first, a dead learner is named as the cause.
                let e = if !e.contains("the learner is gone") && !is_alive::<ipc::Service>(&run, "learner") {
                    format!("the learner is gone ({e})")
                } else {
                    e
                };
                break Err(Failure::Runtime(format!("actor {}: {e}", args.rank)));
            }
            Err(stopped @ Failure::Stopped(_)) => break Err(stopped),
        }
    };
    let flushed = actor.finish();
    outcome.and(flushed)
}
