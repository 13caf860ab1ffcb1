//! Inter-process communication over iceoryx2 shared memory: the messages ([`messages`]) and one
//! builder per service ([`services`]), so every process agrees on both.
//!
//! Every service of a run is named `lnt/<run>/...`, so runs on one machine never meet. The
//! generic `S: Service` is `ipc::Service` between processes and `local::Service` when the learner
//! hosts the actors in-process (`--inline`).

pub mod messages;
pub mod services;

use iceoryx2::node::{Node, NodeBuilder, NodeState, NodeView};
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
/// it is alive.
pub fn node<S: Service>(run: &RunName, role: &str) -> Result<Node<S>, IpcError> {
    let name = format!("lnt/{}/{role}", run.as_str());
    let node_name = NodeName::new(&name).map_err(|e| IpcError(format!("node name '{name}': {e:?}")))?;
    NodeBuilder::new()
        .name(&node_name)
        .create::<S>()
        .map_err(|e| IpcError(format!("cannot create the iceoryx2 node '{name}': {e:?}")))
}

/// A termination request (SIGINT or SIGTERM, and SIGHUP or SIGQUIT after [`stop_on_hangup`])
/// seen by any wait of this process.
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
    // A wait fails on a termination request and when a signal cuts its sleep short; both stop
    // the process, as its loops have always done.
    if node.wait(pause).is_err() {
        TERMINATION.store(true, Ordering::SeqCst);
        return Err(Stopped);
    }
    Ok(())
}

/// Whether a wait of this process has seen a termination request.
pub fn termination_requested() -> bool {
    TERMINATION.load(Ordering::SeqCst)
}

extern "C" fn on_hangup(_: libc::c_int) {
    TERMINATION.store(true, Ordering::SeqCst);
}

/// Makes SIGHUP (the terminal or the SSH connection closed) and SIGQUIT request termination, as
/// iceoryx2 makes SIGINT and SIGTERM do: the process's loops stop at their next [`wait`] and the
/// run saves itself, where by default both signals would end the process at once. For
/// processes whose loops wait with [`wait`] only.
pub fn stop_on_hangup() {
    for sig in [libc::SIGHUP, libc::SIGQUIT] {
        // SAFETY: the handler only stores to an atomic, which is async-signal-safe; the
        // sigaction struct is fully initialised before the call.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_hangup as *const () as usize;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(sig, &action, std::ptr::null_mut());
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

#[cfg(test)]
mod tests;
