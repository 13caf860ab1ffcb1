//! Inter-process communication over iceoryx2 shared memory: the messages ([`messages`]) and one
//! builder per service ([`services`]), so every process agrees on both.
//!
//! Every service of a run is named `lnt/<run>/...`, so runs on one machine never meet. The
//! generic `S: Service` is `ipc::Service` between processes and `local::Service` when the learner
//! hosts the actors in-process (`--inline`).

pub mod messages;
pub mod services;

use iceoryx2::node::{Node, NodeBuilder, NodeState, NodeView, NodeWaitFailure};
use iceoryx2::prelude::{CallbackProgression, Config, NodeName};
use iceoryx2::service::Service;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Makes iceoryx2 log only errors (it warns, harmlessly, that no config file was loaded), unless
/// `IOX2_LOG_LEVEL` says otherwise. Call once at the start of a process.
pub fn quiet_logs() {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
}

/// A failure of shared-memory communication, named.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct IpcError(pub String);

/// A run name that breaks the naming rule (bad input).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("run name '{0}' must be 1 to 40 characters of a-z, 0-9, '-' and '_'")]
pub struct BadRunName(pub String);

/// The name of a run: lower-case letters, digits, `-` and `_`, 1 to 40 characters.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct RunName(String);

impl RunName {
    /// Checks `name`.
    pub fn new(name: &str) -> Result<Self, BadRunName> {
        let ok = !name.is_empty()
            && name.len() <= 40
            && name
                .bytes()
                .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-' || b == b'_');
        if ok {
            Ok(RunName(name.to_string()))
        } else {
            Err(BadRunName(name.to_string()))
        }
    }

    /// The name.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

/// The node of one process of a run, named `lnt/<run>/<role>` so that others can tell whether
/// it is alive. The first one a process makes also makes termination signals stop its loops
/// (see `catch_termination`).
pub fn node<S: Service>(run: &RunName, role: &str) -> Result<Node<S>, IpcError> {
    let name = format!("lnt/{}/{role}", run.as_str());
    let node_name = NodeName::new(&name).map_err(|e| IpcError(format!("node name '{name}': {e:?}")))?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .create::<S>()
        .map_err(|e| IpcError(format!("cannot create the iceoryx2 node '{name}': {e:?}")))?;
    static CAUGHT: std::sync::Once = std::sync::Once::new();
    CAUGHT.call_once(|| catch_termination(&node));
    Ok(node)
}

/// A termination request (SIGINT, SIGTERM, SIGHUP or SIGQUIT) seen by any wait of this process.
static TERMINATION: AtomicBool = AtomicBool::new(false);

/// A termination signal asked this process to stop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("a termination request (SIGINT, SIGTERM, SIGHUP or SIGQUIT) was received")]
pub struct Stopped;

/// Waits `pause` on `node`, or fails once a termination request has reached any wait of this
/// process. iceoryx2 reports a request only to the first `Node::wait` that looks and then
/// forgets it, so a process with several nodes and loops (an in-process run: the learner, its
/// actors, their operator clients) must keep it here, or a request that one loop took would
/// never stop the others.
pub fn wait<S: Service>(node: &Node<S>, pause: Duration) -> Result<(), Stopped> {
    if termination_requested() {
        return Err(Stopped);
    }
    match node.wait(pause) {
        // A request iceoryx2's own handlers took (before `catch_termination`, or in a process
        // whose nodes were made elsewhere).
        Err(NodeWaitFailure::TerminationRequest) => TERMINATION.store(true, Ordering::SeqCst),
        // A signal cut the sleep short: a termination signal has set the request by now; any
        // other (SIGCONT after SIGSTOP, say) does not stop the process.
        Err(NodeWaitFailure::Interrupt) | Ok(()) => {}
    }
    if termination_requested() {
        Err(Stopped)
    } else {
        Ok(())
    }
}

/// Whether a wait of this process has seen a termination request.
pub fn termination_requested() -> bool {
    TERMINATION.load(Ordering::SeqCst)
}

extern "C" fn on_termination(_: libc::c_int) {
    TERMINATION.store(true, Ordering::SeqCst);
}

/// Makes SIGINT, SIGTERM, SIGHUP (the terminal or the SSH connection closed) and SIGQUIT set
/// this process's termination request, which every [`wait`] then sees. Done once, by [`node`]
/// when it makes the process's first node.
///
/// iceoryx2 installs handlers of its own on its first wait, for these signals and eight more
/// (SIGCONT, SIGTSTP, SIGUSR1, …), and keeps only the last signal that came: a SIGQUIT or a
/// SIGCONT after a SIGTERM erased the request, and the run trained on. So its handlers are
/// installed first (one wait) and then replaced here for the four that stop a run; the job-control
/// signals get their default action back (Ctrl-Z stops the process again). SIGHUP and SIGQUIT
/// stay ignored in a process that started with them ignored (`nohup`, a background job): it was
/// asked to outlive its terminal.
fn catch_termination<S: Service>(node: &Node<S>) {
    let ignored = |sig: libc::c_int| {
        // SAFETY: reads the current action into a zeroed struct; changes nothing.
        unsafe {
            let mut old: libc::sigaction = std::mem::zeroed();
            libc::sigaction(sig, std::ptr::null(), &mut old) == 0 && old.sa_sigaction == libc::SIG_IGN
        }
    };
    let handler = on_termination as *const () as usize;
    let unless_ignored = |sig| if ignored(sig) { libc::SIG_IGN } else { handler };
    let (hangup, quit) = (unless_ignored(libc::SIGHUP), unless_ignored(libc::SIGQUIT));
    if node.wait(Duration::ZERO).is_err() {
        TERMINATION.store(true, Ordering::SeqCst);
    }
    for (sig, action) in [
        (libc::SIGINT, handler),
        (libc::SIGTERM, handler),
        (libc::SIGHUP, hangup),
        (libc::SIGQUIT, quit),
        (libc::SIGTSTP, libc::SIG_DFL),
        (libc::SIGTTIN, libc::SIG_DFL),
        (libc::SIGTTOU, libc::SIG_DFL),
    ] {
        // SAFETY: the handler only stores to an atomic, which is async-signal-safe; the
        // sigaction struct is fully initialised before the call. No SA_RESTART: a signal cuts
        // a wait's sleep short.
        unsafe {
            let mut a: libc::sigaction = std::mem::zeroed();
            a.sa_sigaction = action;
            libc::sigemptyset(&mut a.sa_mask);
            libc::sigaction(sig, &a, std::ptr::null_mut());
        }
    }
}

/// Whether a live process holds the node `lnt/<run>/<role>`, or may: a listing that fails part
/// way (other processes create and remove nodes meanwhile) or a live node whose details cannot
/// be read counts as alive, so that a peer is never given up on because of a race; the callers
/// ask again later. Nodes another user holds, or caught half made, cannot be ours. Nodes of
/// processes that died are cleaned up on the way (their shared memory is released).
pub fn is_alive<S: Service>(run: &RunName, role: &str) -> bool {
    let wanted = format!("lnt/{}/{role}", run.as_str());
    let mut alive = false;
    let listed = Node::<S>::list(Config::global_config(), |state| {
        match state {
            NodeState::Alive(view) => match view.details() {
                Some(d) if d.name().as_str() != wanted => {}
                _ => alive = true,
            },
            NodeState::Dead(view) => {
                let _ = view.try_remove_stale_resources();
            }
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => {}
        }
        CallbackProgression::Continue
    });
    alive || listed.is_err()
}

/// What [`remove_dead`] removed.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Removed {
    /// The runs (`lnt/<run>/...`) whose dead processes left something, sorted, each once.
    pub runs: Vec<String>,
    /// Dead nodes whose resources were removed.
    pub nodes: u64,
    /// Dead nodes whose resources could not be removed, with iceoryx2's reason for each.
    pub failed: Vec<String>,
}

/// Removes what dead nodes of lnt's runs (`lnt/<run>/<role>`) left behind (their shared memory
/// and node files), and says whose it was. A node whose process lives is never touched, nor one
/// without readable details (caught while it is being made, or another program's).
pub fn remove_dead<S: Service>() -> Result<Removed, IpcError> {
    let mut removed = Removed::default();
    Node::<S>::list(Config::global_config(), |state| {
        if let NodeState::Dead(view) = state {
            let run = view.details().as_ref().and_then(|d| {
                let name = d.name().as_str();
                name.strip_prefix("lnt/")
                    .and_then(|rest| rest.split('/').next())
                    .map(String::from)
            });
            if let Some(run) = run {
                match view.try_remove_stale_resources() {
                    Ok(_) => {
                        removed.nodes += 1;
                        removed.runs.push(run);
                    }
                    Err(e) => removed.failed.push(format!("{e:?}")),
                }
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|e| IpcError(format!("cannot list the iceoryx2 nodes: {e:?}")))?;
    removed.runs.sort();
    removed.runs.dedup();
    Ok(removed)
}

#[cfg(test)]
mod tests;
