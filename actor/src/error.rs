//! What can stop an actor, typed, and the exit code each means (`lnt_shared::cli`).

use lnt_shared::cli::Failure;
use lnt_shared::ipc::IpcError;

/// Why an actor stopped before the learner told it to.
#[derive(Debug, thiserror::Error)]
pub enum ActorError {
    /// The run's configuration, task or snapshots do not fit this actor (bad input).
    #[error("{0}")]
    Input(String),
    /// The learner is gone, and with it the operator and the run control: no one to send to,
    /// no one to hard reset the world. The detail is the call that noticed it, if any.
    #[error("the learner is gone{}", .0.as_ref().map_or(String::new(), |d| format!(" ({d})")))]
    LearnerGone(Option<String>),
    /// Shared-memory communication failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
}

impl From<ActorError> for Failure {
    fn from(e: ActorError) -> Self {
        match e {
            ActorError::Input(_) => Failure::Input(e.to_string()),
            ActorError::LearnerGone(_) | ActorError::Ipc(_) => Failure::Runtime(e.to_string()),
        }
    }
}
