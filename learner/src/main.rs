//! `lnt-learner`: trains the agents. Each subcommand is one job; `deploy/lnt` dispatches to them.

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use lnt_learner::{bench_checkpoint, bench_nn, cleanup, experiment, gridworld_study, train};
use lnt_shared::cli::{command_line, finish};
use std::process::ExitCode;

/// The lnt learner.
#[derive(Parser, Debug)]
#[command(version, about = "lnt learner: trains the forward and reset agents")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Train forward and reset agents with Leave No Trace on a continuous task.
    Train(train::Args),
    /// Remove what dead processes left in shared memory, and say what.
    Cleanup(cleanup::Args),
    /// The paper's gridworld study (§5, Fig. 1-3, App. C): tabular LNT over seeds and Q_min values.
    Gridworld(gridworld_study::Args),
    /// The paper's figures as grids of training runs over seeds, resumable; results stored.
    Experiment(experiment::Args),
    /// Network benchmark: DDPG updates/s against the GEMM peak, the abort check, the actor (JSON).
    BenchNn(bench_nn::Args),
    /// Checkpoint benchmark: the learner time of a checkpoint with a full replay (JSON).
    BenchCheckpoint(bench_checkpoint::Args),
}

fn main() -> ExitCode {
    let matches = command_line(Cli::command(), "lnt-learner").get_matches();
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    finish(match cli.command {
        Command::Train(args) => train::run(&args),
        Command::Cleanup(args) => cleanup::run(&args),
        Command::Gridworld(args) => gridworld_study::run(&args),
        Command::BenchNn(args) => bench_nn::run(&args),
        Command::BenchCheckpoint(args) => bench_checkpoint::run(&args),
        Command::Experiment(args) => experiment::run(&args),
    })
}
