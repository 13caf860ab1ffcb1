//! `lnt-actor run`: one actor process of a training run. It reads the run's resolved
//! configuration, steps its actor until the learner says stop (or a signal arrives), and exits
//! cleanly, releasing its shared memory.

use crate::error::ActorError;
use crate::runner::{Actor, Progress};
use iceoryx2::prelude::ipc;
use lnt_shared::cli::Failure;
use lnt_shared::ipc::{RunName, is_alive, node, quiet_logs};
use lnt_shared::profile;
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
    /// Time where the actor's time goes; its table is printed at the end and written to
    /// RUN_DIR/profile/actor-<rank>.json.
    #[arg(long)]
    pub profile: bool,
}

/// Decisions between two checks for a termination signal.
const SIGNAL_CHECK_EVERY: u32 = 64;

/// Runs one actor process to the end.
pub fn run(args: &Args) -> Result<(), Failure> {
    quiet_logs();
    let config = TrainConfig::load(&args.run_dir)?;
    if args.rank as usize >= config.run.actors {
        return Err(Failure::Input(format!(
            "--rank {} is out of range: the run has {} actors (ranks 0 to {})",
            args.rank,
            config.run.actors,
            config.run.actors - 1
        )));
    }
    let run = RunName::new(&config.run.name)?;
    let node = Rc::new(node::<ipc::Service>(&run, &format!("actor-{}", args.rank))?);
    let named = |e: ActorError| -> Failure {
        // Whatever IPC call noticed it first, a dead learner is named as the cause.
        let e = match e {
            ActorError::Ipc(e) if !is_alive::<ipc::Service>(&run, "learner") => {
                ActorError::LearnerGone(Some(e.0))
            }
            e => e,
        };
        match Failure::from(e) {
            Failure::Input(m) => Failure::Input(format!("actor {}: {m}", args.rank)),
            Failure::Runtime(m) => Failure::Runtime(format!("actor {}: {m}", args.rank)),
            stopped => stopped,
        }
    };
    let mut actor = Actor::new(&node, &config, args.rank, std::process::id(), None).map_err(named)?;
    let span = args.profile.then(profile::enable);
    let mut since_check = 0;
    let outcome = loop {
        since_check += 1;
        if since_check >= SIGNAL_CHECK_EVERY {
            since_check = 0;
            if lnt_shared::ipc::wait(&node, Duration::ZERO).is_err() {
                break Ok(());
            }
        }
        match actor.step() {
            Ok(Progress::Stepped) => {}
            Ok(Progress::Waiting) => {
                if lnt_shared::ipc::wait(&node, Duration::from_millis(1)).is_err() {
                    break Ok(());
                }
            }
            Ok(Progress::Stopped) => break Ok(()),
            Err(e) => break Err(named(e)),
        }
    };
    let flushed = actor.finish().map_err(named);
    if let Some(span) = span {
        let report = profile::Report::take(&span);
        profile::save(&report, &args.run_dir, &format!("actor-{}", args.rank)).map_err(Failure::Runtime)?;
    }
    outcome.and(flushed)
}
