//! One builder per service, used by every side, so that creator and openers always agree on the
//! quality of service (iceoryx2 refuses to open a service whose settings differ).
//!
//! | service | pattern | from → to |
//! |---|---|---|
//! | `lnt/<run>/transitions` | publish-subscribe of [`TransitionBatch`] | actors → learner |
//! | `lnt/<run>/snapshot` | publish-subscribe of `[f32]` with a [`SnapshotHeader`], latest value | learner → actors, evaluator |
//! | `lnt/<run>/control` | publish-subscribe of [`RunControl`], latest value | learner → actors |
//! | `lnt/<run>/hard_reset` | request-response [`HardResetRequest`] → [`HardResetResponse`] | actors → operator |
//!
//! No publisher ever blocks: every publish-subscribe service overflows safely (the oldest sample
//! is dropped when a reader lags), so an actor cannot hang on a dead learner.

use super::messages::{HardResetRequest, HardResetResponse, RunControl, SnapshotHeader, TransitionBatch};
use super::{IpcError, RunName};
use iceoryx2::node::Node;
use iceoryx2::prelude::ServiceName;
use iceoryx2::service::Service;
use iceoryx2::service::port_factory::{publish_subscribe, request_response};

/// How many processes of each kind a run may have; the same on every side.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// The most actor processes at once (restarts included, as a dead actor's ports are
    /// reclaimed only when it is cleaned up).
    pub max_actors: usize,
}

impl Limits {
    fn max_nodes(&self) -> usize {
        // Actors, learner, evaluator, a restarted actor not yet cleaned up, and tools.
        self.max_actors * 2 + 6
    }
}

/// Transitions waiting per actor before the oldest is dropped.
const TRANSITION_BUFFER: usize = 256;

fn name(run: &RunName, what: &str) -> Result<ServiceName, IpcError> {
    let n = format!("lnt/{}/{what}", run.as_str());
    n.as_str()
        .try_into()
        .map_err(|e| IpcError(format!("service name '{n}': {e:?}")))
}

fn failed(run: &RunName, what: &str, e: impl std::fmt::Debug) -> IpcError {
    let e = format!("{e:?}");
    let hint = if e.contains("IncompatibleTypes") {
        ": its message layout differs from this program's (built from other sources?)"
    } else if e.contains("DoesNotSupport") {
        ": it was created with smaller limits (another --max-actors?)"
    } else {
        ""
    };
    IpcError(format!(
        "cannot open service lnt/{}/{what} ({e}){hint}",
        run.as_str()
    ))
}

/// Transitions from the actors to the learner.
pub fn transitions<S: Service>(
    node: &Node<S>,
    run: &RunName,
    limits: Limits,
) -> Result<publish_subscribe::PortFactory<S, TransitionBatch, ()>, IpcError> {
    node.service_builder(&name(run, "transitions")?)
        .publish_subscribe::<TransitionBatch>()
        .enable_safe_overflow(true)
        .max_publishers(limits.max_actors + 1)
        .max_subscribers(2)
        .max_nodes(limits.max_nodes())
        .subscriber_max_buffer_size(TRANSITION_BUFFER)
        .subscriber_max_borrowed_samples(2)
        .history_size(0)
        .open_or_create()
        .map_err(|e| failed(run, "transitions", e))
}

/// Parameter snapshots from the learner: one latest value that a late or restarted reader gets at
/// once.
pub fn snapshot<S: Service>(
    node: &Node<S>,
    run: &RunName,
    limits: Limits,
) -> Result<publish_subscribe::PortFactory<S, [f32], SnapshotHeader>, IpcError> {
    node.service_builder(&name(run, "snapshot")?)
        .publish_subscribe::<[f32]>()
        .user_header::<SnapshotHeader>()
        .enable_safe_overflow(true)
        .max_publishers(1)
        .max_subscribers(limits.max_actors + 3)
        .max_nodes(limits.max_nodes())
        .subscriber_max_buffer_size(1)
        .subscriber_max_borrowed_samples(1)
        .history_size(1)
        .open_or_create()
        .map_err(|e| failed(run, "snapshot", e))
}

/// Run control from the learner: one latest value.
pub fn control<S: Service>(
    node: &Node<S>,
    run: &RunName,
    limits: Limits,
) -> Result<publish_subscribe::PortFactory<S, RunControl, ()>, IpcError> {
    node.service_builder(&name(run, "control")?)
        .publish_subscribe::<RunControl>()
        .enable_safe_overflow(true)
        .max_publishers(1)
        .max_subscribers(limits.max_actors + 3)
        .max_nodes(limits.max_nodes())
        .subscriber_max_buffer_size(1)
        .subscriber_max_borrowed_samples(1)
        .history_size(1)
        .open_or_create()
        .map_err(|e| failed(run, "control", e))
}

/// Hard-reset requests from the actors to the operator.
pub fn hard_reset<S: Service>(
    node: &Node<S>,
    run: &RunName,
    limits: Limits,
) -> Result<request_response::PortFactory<S, HardResetRequest, (), HardResetResponse, ()>, IpcError> {
    node.service_builder(&name(run, "hard_reset")?)
        .request_response::<HardResetRequest, HardResetResponse>()
        .enable_safe_overflow_for_requests(true)
        .enable_safe_overflow_for_responses(true)
        .max_servers(1)
        .max_clients(limits.max_actors + 1)
        .max_nodes(limits.max_nodes())
        .max_active_requests_per_client(1)
        .max_response_buffer_size(1)
        .open_or_create()
        .map_err(|e| failed(run, "hard_reset", e))
}
