//! `lnt-actor`: steps environments. Each subcommand is one job; `deploy/lnt` dispatches to them.

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use lnt_actor::{bench_envs, process};
use lnt_shared::cli::{command_line, finish};
use std::process::ExitCode;

/// The process's allocator. Rapier allocates and frees small buffers (nalgebra vectors, LU
/// factors) on every rapier step; mimalloc serves them faster than the system allocator.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// The lnt actor.
#[derive(Parser, Debug)]
#[command(version, about = "lnt actor: steps the environments")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// One actor process of a training run (started by `deploy/lnt train`).
    Run(process::Args),
    /// Random-action env steps per second on one core for each continuous task: one JSON line.
    BenchEnvs(bench_envs::Args),
}

fn main() -> ExitCode {
    let matches = command_line(Cli::command(), "lnt-actor").get_matches();
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    finish(match cli.command {
        Command::Run(args) => process::run(&args),
        Command::BenchEnvs(args) => bench_envs::run(&args),
    })
}
