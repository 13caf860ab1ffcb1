//! `lnt-learner train`: a Leave No Trace training run on a continuous task.
//!
//! In its own process the learner creates the run's services, says it is ready (the deploy
//! script then starts the actor processes), and serves them until the budget is spent or a
//! signal arrives. With `--inline` the same learner and the same actors
//! (`lnt_actor::runner::Actor`) run in this one process over iceoryx2's process-local transport,
//! stepped in a fixed order by the same loop, so a seed gives the same run bit for bit.
//!
//! - [`run_dir`]: the flags checked, the configuration resolved, the run directory prepared.
//! - [`learner`]: the learner (replay, agents, ports) as explicit steps.
//! - [`schedule`]: how data pays for updates and how far actors may run ahead.
//! - [`actors`]: what the learner knows of each actor rank.
//! - [`snapshots`]: the snapshot publisher.
//! - [`driver`]: the one loop of a run.
//! - [`session`]: what is due around the learner: evaluations, metrics, heartbeats,
//!   checkpoints, and at the end the summary.
//! - [`progress`]: the progress display.
//! - [`eval_worker`]: the evaluator thread.
//! - [`checkpointing`]: writing and restoring a checkpoint.
//! - [`report`]: `summary.json` and the figures.

pub mod actors;
pub mod checkpointing;
pub mod diagnostics;
pub mod driver;
pub mod error;
pub mod eval_worker;
pub mod learner;
pub mod progress;
mod relabel;
pub mod report;
pub mod run_dir;
pub mod schedule;
pub mod session;
pub mod snapshots;
mod trainee;

use crate::operator::{Operator, OperatorMode, SharedOperator};
use driver::{Actors, Ending};
use iceoryx2::node::Node;
use iceoryx2::prelude::{ipc, local};
use iceoryx2::service::Service;
use learner::Learner;
use lnt_actor::operator_client::Pump;
use lnt_actor::runner::Actor;
use lnt_controller::{AbortRule, Mode};
use lnt_shared::checkpoint::Checkpoint;
use lnt_shared::cli::{Failure, program_name, say};
use lnt_shared::ipc::{RunName, node, quiet_logs, services};
use lnt_shared::profile;
use lnt_shared::train_config::{Preset, TrainConfig};
use run_dir::runtime;
use session::Session;
use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::rc::Rc;

/// Flags of `deploy/lnt train`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The task: cliff_cheetah, cliff_walker, pusher, ball_in_cup or peg_insertion, or a
    /// Gymnasium env: gym:ID (gym:Pusher-v5) or gym:MODULE:CALLABLE (a constructor in a module
    /// or a .py file) [default: pusher].
    #[arg(long)]
    pub env: Option<String>,
    /// A Gymnasium env's Leave No Trace hooks: a .py file or a module defining reset_reward(obs)
    /// (for --mode lnt), REWARD_RANGE or forward_reward(obs, action, reward), and optionally
    /// irreversible(obs) and ENV_KWARGS (docs/design/gymnasium.md).
    #[arg(long, value_name = "MODULE")]
    pub gym_hooks: Option<String>,
    /// The protocol: lnt, status-quo (a hard reset after every forward episode, the episodic
    /// baseline), forward-only (never a reset) or reset-only (§6.6's insert-only baseline on
    /// peg_insertion: the reset policy alone, each episode from outside the hole, then a hard
    /// reset) [default: lnt].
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
    /// (App. F.3: 20 critics per agent, an update per step) [default: quick].
    #[arg(long)]
    pub preset: Option<Preset>,
    /// Start from a configuration file in the sections of a run's config.toml (all of one, to
    /// repeat a run with another --seed, or any part): its [run] keys (env, preset, seed, steps,
    /// actors), lnt.mode and task.gym_hooks stand for their flags, every other key is a setting
    /// applied before the --set ones; a flag on the command line wins over the file.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// The root seed of every random stream, at most 2⁶³ − 1 (config.toml stores it as a TOML
    /// integer) [default: 0].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Q_min: a forward action whose folded reset Q-value is below this is aborted (Q lies in
    /// [0, 100) with rewards in [0, 1] and γ = 0.99) [default: 80 on cliff_cheetah, whose reset
    /// reward pays for standing still anywhere; 10 elsewhere].
    #[arg(long, allow_hyphen_values = true, value_parser = run_dir::finite_f32)]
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
    #[arg(long, requires = "run_dir", conflicts_with_all = ["env", "gym_hooks", "mode", "actors", "seed", "q_min", "ensemble", "abort_rule", "reset_attempts", "settings", "manual_resets", "config", "preset"])]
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
    /// Time where the run's time goes (the updates by agent and by layer, the minibatch gather,
    /// the actors' steps, snapshots, evaluation) and how busy each core is: every process prints
    /// its table when it ends and writes it to RUN_DIR/profile/<process>.json.
    #[arg(long)]
    pub profile: bool,
    /// Where to say that the learner is ready (used by deploy/lnt, which then starts the actors).
    #[arg(long, hide = true)]
    pub launch_file: Option<PathBuf>,
}

/// `lnt-learner train`.
pub fn run(args: &Args) -> Result<(), Failure> {
    quiet_logs();
    let (config, dir, resumed) = run_dir::prepare(args)?;
    let run = RunName::new(&config.run.name)?;
    let ending = if config.run.inline {
        let node = Rc::new(node::<local::Service>(&run, "learner")?);
        let (mut learner, operator) = start(&node, &config, resumed.as_ref())?;
        let actors = (0..config.run.actors as u32)
            .map(|rank| {
                let op = operator.clone();
                let pump: Pump = Box::new(move || op.borrow_mut().serve());
                Actor::new(&node, &config, rank, 0, Some(pump))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let session = open_session(&dir, &learner, resumed.as_ref())?;
        let span = args.profile.then(profile::enable);
        let ending = driver::drive(&node, &mut learner, &operator, session, Actors::Inline(actors))?;
        save_profile(span, &dir)?;
        ending
    } else {
        let node = node::<ipc::Service>(&run, "learner")?;
        let (mut learner, operator) = start(&node, &config, resumed.as_ref())?;
        let session = open_session(&dir, &learner, resumed.as_ref())?;
        announce(&config, &dir, args.launch_file.as_deref(), args.profile)?;
        let actors = Actors::Processes {
            run,
            ranks: config.run.actors,
        };
        let span = args.profile.then(profile::enable);
        let ending = driver::drive(&node, &mut learner, &operator, session, actors)?;
        save_profile(span, &dir)?;
        ending
    };
    finish(&config, &dir, ending)
}

/// The learner's profile of the span from `span` on, if it was profiled.
fn save_profile(span: Option<profile::Span>, dir: &Path) -> Result<(), Failure> {
    match span {
        Some(span) => profile::save(&profile::Report::take(&span), dir, "learner").map_err(runtime),
        None => Ok(()),
    }
}

/// The learner and the hard-reset operator of a run, the learner restored from the checkpoint
/// of a resumed run.
fn start<S: Service>(
    node: &Node<S>,
    config: &TrainConfig,
    resumed: Option<&Checkpoint>,
) -> Result<(Learner<S>, SharedOperator<S>), Failure> {
    let mode = if config.run.manual_resets {
        OperatorMode::Manual
    } else {
        OperatorMode::Simulator
    };
    let run = RunName::new(&config.run.name)?;
    let factory = services::hard_reset(node, &run, config.limits())?;
    let operator = Operator::new(&factory, mode)?;
    let mut learner = Learner::new(node, config)?;
    if let Some(c) = resumed {
        checkpointing::restore(c, &mut learner)?;
    }
    Ok((learner, Rc::new(RefCell::new(operator))))
}

fn open_session<S: Service>(
    dir: &Path,
    learner: &Learner<S>,
    resumed: Option<&Checkpoint>,
) -> Result<Session, Failure> {
    Ok(Session::start(dir, learner, resumed)?)
}

/// Says that the learner is ready: in the launch file the deploy script waits for, or to the
/// person who starts the actors by hand.
fn announce(config: &TrainConfig, dir: &Path, launch: Option<&Path>, profile: bool) -> Result<(), Failure> {
    let Some(path) = launch else {
        lnt_shared::tell!(
            "learner ready: start {} actor(s) with `lnt-actor run --run-dir {} --rank R{}`",
            config.run.actors,
            dir.display(),
            if profile { " --profile" } else { "" }
        );
        return Ok(());
    };
    let text = format!(
        "run_dir={}\nrun_name={}\nactors={}\nprofile={}\nready=1\n",
        dir.display(),
        config.run.name,
        config.run.actors,
        u8::from(profile)
    );
    std::fs::write(path, text).map_err(|e| runtime(format!("cannot write '{}': {e}", path.display())))
}

/// Reports how the run ended: its summary line, or the failure or signal that stopped it, with
/// how to go on.
fn finish(config: &TrainConfig, dir: &Path, ending: Ending) -> Result<(), Failure> {
    let s = &ending.summary;
    let resume = format!(
        "go on with `{} train --resume --run-dir {}`",
        program_name("lnt-learner"),
        dir.display()
    );
    if let Some(e) = ending.failed {
        return Err(runtime(format!(
            "{e}; the run stopped at {} env steps and its checkpoint is saved: {resume}",
            s.total_env_steps
        )));
    }
    say(&format!(
        "{} {}: {} env steps, final eval {}, hard resets {} (the status quo's for its {} forward steps: {}), early aborts {}, {:.0} s\nresults in {}\n",
        s.env,
        s.mode,
        s.total_env_steps,
        s.final_eval_reward
            .map_or_else(|| "-".into(), |r| format!("{r:.4}")),
        s.hard_resets,
        s.forward_steps,
        s.status_quo_hard_resets,
        s.early_aborts,
        s.wall_s,
        dir.display()
    ));
    if !ending.signalled {
        return Ok(());
    }
    Err(Failure::Stopped(format!(
        "a signal (SIGINT, SIGTERM, SIGHUP or SIGQUIT) ended the run at {} of {} env steps; the checkpoint is saved: {resume}",
        s.total_env_steps, config.run.steps
    )))
}
