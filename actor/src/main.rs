//! `lnt-actor`: steps environments under the Leave No Trace controller.

use clap::{CommandFactory, FromArgMatches, Parser};
use lnt_shared::cli::program_name;

/// The lnt actor.
#[derive(Parser, Debug)]
#[command(
    version,
    about = "lnt actor: steps environments under the Leave No Trace controller"
)]
struct Cli {}

fn main() {
    let matches = Cli::command().bin_name(program_name("lnt-actor")).get_matches();
    if let Err(e) = Cli::from_arg_matches(&matches) {
        e.exit();
    }
    eprintln!("lnt-actor has no jobs yet: the actor process arrives with the IPC work (issue 5)");
    std::process::exit(2);
}
