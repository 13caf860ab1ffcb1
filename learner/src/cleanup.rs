//! `lnt-learner cleanup` (`deploy/lnt cleanup`): removes what dead processes left in shared
//! memory, and says what. A run that ends, however it ends, cleans up after itself; this is for
//! what a power cut or SIGKILL of every process of a run leaves (the next run would also remove
//! it when it starts).

use iceoryx2::prelude::ipc::Service as Ipc;
use lnt_shared::cli::{Failure, say};
use lnt_shared::ipc::{self, quiet_logs};
use std::collections::BTreeSet;
use std::path::Path;

/// Flags of `lnt-learner cleanup`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Say nothing when there was nothing to remove (the supervisor's call at the end of a run).
    #[arg(long)]
    pub quiet: bool,
}

/// The files under `dir`, recursively (none if it does not exist).
fn files(dir: &Path, out: &mut BTreeSet<String>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            files(&p, out);
        } else {
            out.insert(p.display().to_string());
        }
    }
}

/// The files iceoryx2 keeps: its shared memory in `/dev/shm` and its node and service files.
fn iceoryx2_files() -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    files(Path::new("/dev/shm"), &mut out);
    out.retain(|f| f.contains("iox2_"));
    let root = iceoryx2::prelude::Config::global_config()
        .global
        .root_path()
        .to_string();
    files(Path::new(&root), &mut out);
    out
}

/// Removes what dead iceoryx2 nodes left and reports it.
pub fn run(args: &Args) -> Result<(), Failure> {
    quiet_logs();
    let before = iceoryx2_files();
    let removed = ipc::remove_dead::<Ipc>().map_err(|e| Failure::Runtime(e.to_string()))?;
    let gone = before.difference(&iceoryx2_files()).count();
    if removed.nodes == 0 {
        if !args.quiet {
            say("nothing to clean up: no dead process left anything in shared memory\n");
        }
    } else {
        let runs = if removed.runs.is_empty() {
            String::new()
        } else {
            format!(" (runs: {})", removed.runs.join(", "))
        };
        say(&format!(
            "removed what {} dead process(es) left{runs}: {gone} file(s)\n",
            removed.nodes
        ));
    }
    // Remnants iceoryx2 itself cannot remove (a node half removed when its cleaner was killed)
    // hold no shared memory, only empty marker files; they are named, not fatal.
    if !removed.failed.is_empty() && !args.quiet {
        say(&format!(
            "{} dead node(s) iceoryx2 could not remove ({}): their marker files stay under {}\n",
            removed.failed.len(),
            removed.failed.join(", "),
            iceoryx2::prelude::Config::global_config().global.root_path()
        ));
    }
    Ok(())
}
