//! Writing a training run's checkpoint (the format and the reading are in
//! `lnt_shared::checkpoint`): the parameter snapshot the evaluator reads, both agents with their
//! targets and optimizer moments, the replay, the learner's sampling streams, and the counters.
//! The replay goes in segments, of which a checkpoint writes only those that changed since the
//! previous one ([`crate::replay::segments`]).

use super::error::TrainError;
use super::learner::Learner;
use super::report::HistoryPoint;
use crate::ddpg::AgentState;
use crate::ddpg::obs_norm::ObsStats;
use crate::replay::segments::{self, SegmentWrites};
use crate::replay::{Replay, SavedReplay};
use iceoryx2::service::Service;
use lnt_controller::Counters;
use lnt_seeding::Rng;
use lnt_shared::checkpoint::{
    Checkpoint, CheckpointError, CheckpointWriter, Manifest, SNAPSHOT_FILE, f32_bytes,
};
use std::path::Path;

/// The agents' files.
const FORWARD_FILE: &str = "forward.bin";
const RESET_FILE: &str = "reset.bin";
/// The fall agent's, in a checkpoint of a run with `lnt.fall_check` only.
const FALL_FILE: &str = "fall.bin";
/// An agent's observation statistics, in a checkpoint of an agent with `normalize_obs` only (so
/// that checkpoints of the other runs keep their files).
const FORWARD_OBS_FILE: &str = "forward_obs_stats.bin";
const RESET_OBS_FILE: &str = "reset_obs_stats.bin";
/// The replay in one file, as the checkpoints of earlier builds hold it.
const REPLAY_FILE: &str = "replay.bin";
const RNG_FILE: &str = "rng.bin";
/// The fall agent's minibatch stream, beside its file.
const FALL_RNG_FILE: &str = "fall_rng.bin";

fn encode<T: serde::Serialize>(value: &T) -> Result<Vec<u8>, TrainError> {
    bincode::serde::encode_to_vec(value, bincode::config::standard())
        .map_err(|e| TrainError::Io(format!("cannot encode the checkpoint: {e}")))
}

/// Writes `run_dir/checkpoint` atomically; `saved` is what the checkpoint it replaces holds of
/// the replay (the default: nothing). Returns what the new one holds and what was written.
pub fn write<S: Service>(
    run_dir: &Path,
    learner: &Learner<S>,
    saved: &SavedReplay,
    eval_history: &[(u64, f64)],
    history: &[HistoryPoint],
    wall_s: f64,
) -> Result<(SavedReplay, SegmentWrites), TrainError> {
    let dir = run_dir.join("checkpoint");
    let err = |e: std::io::Error| {
        TrainError::Io(format!("cannot write the checkpoint in '{}': {e}", dir.display()))
    };
    let layout = *learner.layout();
    let (forward, reset) = learner.agents();
    let snapshot = learner.current_snapshot();
    let mut w = CheckpointWriter::begin(&dir).map_err(err)?;
    w.add_bytes(SNAPSHOT_FILE, &f32_bytes(&snapshot)).map_err(err)?;
    w.add_bytes(FORWARD_FILE, &encode(&forward.state())?)
        .map_err(err)?;
    w.add_bytes(RESET_FILE, &encode(&reset.state())?).map_err(err)?;
    if let Some(fall) = learner.fall_agent() {
        w.add_bytes(FALL_FILE, &encode(&fall.state())?).map_err(err)?;
    }
    if let Some(rng) = learner.fall_rng() {
        w.add_bytes(FALL_RNG_FILE, &encode(rng)?).map_err(err)?;
    }
    for (name, agent) in [(FORWARD_OBS_FILE, forward), (RESET_OBS_FILE, reset)] {
        if let Some(stats) = agent.obs_stats() {
            w.add_bytes(name, &encode(stats)?).map_err(err)?;
        }
    }
    w.add_bytes(RNG_FILE, &encode(learner.rng())?).map_err(err)?;
    let (saved, writes) = learner.replay().write_segments(&mut w, saved)?;
    let (fu, ru) = learner.updates();
    w.commit(Manifest {
        format: 0,
        config: learner.config().clone(),
        env_steps: learner.counters().env_steps(),
        forward_updates: fu,
        reset_updates: ru,
        owed_updates: learner.schedule().owed(),
        snapshot_version: learner.snapshot().1,
        layout_hash: layout.hash(),
        counters: learner.counters(),
        actor_counters: learner.actors().iter().map(|a| a.total()).collect(),
        history: history
            .iter()
            .map(|h| {
                (
                    h.env_steps,
                    h.hard_resets,
                    h.status_quo_hard_resets,
                    h.early_aborts,
                )
            })
            .collect(),
        eval_history: eval_history.to_vec(),
        wall_s,
        files: Vec::new(),
    })
    .map_err(err)?;
    Ok((saved, writes))
}

/// Restores both agents, the replay and the counts of `checkpoint` into `learner` (whose
/// configuration must describe the same networks).
pub fn restore<S: Service>(checkpoint: &Checkpoint, learner: &mut Learner<S>) -> Result<(), TrainError> {
    if checkpoint.manifest.layout_hash != learner.layout().hash() {
        return Err(CheckpointError(format!(
            "checkpoint '{}' holds networks of another layout than this run's configuration",
            checkpoint.dir.display()
        ))
        .into());
    }
    fn decode<T: serde::de::DeserializeOwned>(
        checkpoint: &Checkpoint,
        name: &str,
    ) -> Result<T, CheckpointError> {
        let bytes = checkpoint.read(name)?;
        bincode::serde::decode_from_slice(&bytes, bincode::config::standard())
            .map(|(s, _)| s)
            .map_err(|e| {
                CheckpointError(format!(
                    "checkpoint '{}': {name} does not decode: {e}",
                    checkpoint.dir.display()
                ))
            })
    }
    let (obs, act) = learner.replay().dims();
    let m = &checkpoint.manifest;
    let lists = |name: &str| checkpoint.manifest.files.iter().any(|f| f.name == name);
    let stats = |name: &str| -> Result<Option<ObsStats>, CheckpointError> {
        if lists(name) {
            decode(checkpoint, name).map(Some)
        } else {
            Ok(None)
        }
    };
    learner.resume(Resumed {
        forward: decode::<AgentState>(checkpoint, FORWARD_FILE)?,
        reset: decode::<AgentState>(checkpoint, RESET_FILE)?,
        fall: lists(FALL_FILE)
            .then(|| decode(checkpoint, FALL_FILE))
            .transpose()?,
        obs_stats: (stats(FORWARD_OBS_FILE)?, stats(RESET_OBS_FILE)?),
        replay: read_replay(checkpoint, obs, act)?,
        rng: decode(checkpoint, RNG_FILE)?,
        fall_rng: lists(FALL_RNG_FILE)
            .then(|| decode(checkpoint, FALL_RNG_FILE))
            .transpose()?,
        owed: m.owed_updates,
        per_rank: m.actor_counters.clone(),
        snapshot_version: m.snapshot_version,
    })
}

/// The replay of `checkpoint`: in segments, or in the one file of earlier builds.
fn read_replay(checkpoint: &Checkpoint, obs: usize, act: usize) -> Result<Replay, CheckpointError> {
    let lists = |name: &str| checkpoint.manifest.files.iter().any(|f| f.name == name);
    let replay = if lists(segments::HEADER_FILE) || !lists(REPLAY_FILE) {
        Replay::read_segments(checkpoint, obs, act)
    } else {
        Replay::load(&checkpoint.verified_path(REPLAY_FILE)?, obs, act)
    };
    replay.map_err(|e| CheckpointError(e.0))
}

/// What a checkpoint gives back to a learner.
pub struct Resumed {
    /// The forward agent.
    pub forward: AgentState,
    /// The reset agent.
    pub reset: AgentState,
    /// The fall agent, in a checkpoint of a run with `lnt.fall_check`.
    pub fall: Option<AgentState>,
    /// The forward and reset agents' observation statistics, for agents with `normalize_obs`.
    pub obs_stats: (Option<ObsStats>, Option<ObsStats>),
    /// The replay.
    pub replay: Replay,
    /// The minibatch sampling stream.
    pub rng: Rng,
    /// The fall agent's, with the fall agent.
    pub fall_rng: Option<Rng>,
    /// The updates the forward and reset agents still owed.
    pub owed: (f64, f64),
    /// What each rank's processes took before.
    pub per_rank: Vec<Counters>,
    /// The version of the last snapshot published.
    pub snapshot_version: u64,
}
