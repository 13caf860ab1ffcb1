//! What can stop a training run, typed, and the exit code each means (`lnt_shared::cli`).

use crate::replay::ReplayError;
use lnt_envs::task::TaskError;
use lnt_shared::checkpoint::CheckpointError;
use lnt_shared::cli::Failure;
use lnt_shared::ipc::{BadRunName, IpcError};
use lnt_shared::train_config::ConfigError;

/// Why a part of a training run failed.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// Shared-memory communication failed, or a peer broke the protocol.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The replay refused an operation.
    #[error(transparent)]
    Replay(#[from] ReplayError),
    /// The checkpoint to go on from cannot be read back (bad input).
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    /// The run's configuration cannot be used (bad input).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The run's name cannot be used (bad input).
    #[error(transparent)]
    RunName(#[from] BadRunName),
    /// The task cannot be made (bad input).
    #[error(transparent)]
    Task(#[from] TaskError),
    /// An agent cannot be built from its configuration.
    #[error("{0}")]
    Agent(String),
    /// The run's files (metrics, checkpoint, summary) or its threads failed.
    #[error("{0}")]
    Io(String),
}

impl From<TrainError> for Failure {
    fn from(e: TrainError) -> Self {
        match e {
            TrainError::Checkpoint(_)
            | TrainError::Config(_)
            | TrainError::RunName(_)
            | TrainError::Task(_) => Failure::Input(e.to_string()),
            TrainError::Ipc(_) | TrainError::Replay(_) | TrainError::Agent(_) | TrainError::Io(_) => {
                Failure::Runtime(e.to_string())
            }
        }
    }
}
