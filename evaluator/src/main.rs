//! `lnt-evaluator`: runs the forward policy by the paper's evaluation protocol.

use clap::{CommandFactory, FromArgMatches, Parser};
use lnt_shared::cli::program_name;

/// The lnt evaluator.
#[derive(Parser, Debug)]
#[command(
    version,
    about = "lnt evaluator: runs the forward policy by the paper's protocol"
)]
struct Cli {}

fn main() {
    let matches = Cli::command()
        .bin_name(program_name("lnt-evaluator"))
        .get_matches();
    if let Err(e) = Cli::from_arg_matches(&matches) {
        e.exit();
    }
    eprintln!(
        "lnt-evaluator has no jobs yet: the evaluator arrives with the networks and the IPC work (issues 3 and 5)"
    );
    std::process::exit(2);
}
