//! `lnt-evaluator`: evaluates and shows policies. Each subcommand is one job; `deploy/lnt`
//! dispatches to them.

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use lnt_evaluator::{render, standalone};
use lnt_shared::cli::{command_line, finish};
use std::process::ExitCode;

/// The lnt evaluator.
#[derive(Parser, Debug)]
#[command(version, about = "lnt evaluator: runs and shows policies")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Evaluate a forward policy by the paper's protocol: from a checkpoint, or following a live
    /// run's snapshots (one JSON line per evaluation).
    Eval(standalone::Args),
    /// Draw frames of a continuous task under a policy: a PNG strip, or an animated GIF for a
    /// `.gif` output.
    Render(render::Args),
}

fn main() -> ExitCode {
    let matches = command_line(Cli::command(), "lnt-evaluator").get_matches();
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(cli) => cli,
        Err(e) => e.exit(),
    };
    finish(match cli.command {
        Command::Eval(args) => standalone::run(&args),
        Command::Render(args) => render::run(&args),
    })
}
