//! The replay buffer both agents learn from: a fixed-capacity ring of the records actors send
//! ([`TransitionRecord`]), each carrying both rewards, its flags as they came over the wire, and
//! the version of the policy that chose it.
//!
//! An entry is either an executed transition or an **abort record** ([`flags::ABORT`]): a forward
//! action the reset ensemble refused. The forward agent learns an abort record as a zero-reward
//! terminal ([`lnt_controller::AbortRecord::ZeroTerminal`]); the reset agent never samples one.
//!
//! Each agent samples uniformly over the entries it may learn from, with its own reward and its
//! own bootstrap mask: the forward agent does not bootstrap past `terminated` or an abort; the
//! reset task goes on past a forward terminal (the controller starts a reset from there), so the
//! reset agent always bootstraps. Truncations never stop bootstrapping. Entries with a
//! non-finite value (a broken simulation) are refused.
//!
//! Files: [`Replay::save`] writes the held entries as bincode 2; the checkpoint that holds the
//! file checks its length and CRC. [`Replay::load`] also reads the files of earlier builds,
//! which carried a header of their own and other flag bits.

use crate::ddpg::Minibatch;
use lnt_controller::Phase;
use lnt_seeding::Rng;
use lnt_shared::ipc::messages::{MAX_ACT, MAX_OBS, TransitionRecord, flags};
use rand::Rng as _;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Why a replay operation failed.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ReplayError(pub String);

/// One stored entry, as read back by [`Replay::get`].
#[derive(Clone, Debug, PartialEq)]
pub struct Entry<'a> {
    /// The state.
    pub obs: &'a [f32],
    /// The action (executed, or refused for an abort record).
    pub action: &'a [f32],
    /// The state reached (the state itself for an abort record).
    pub next_obs: &'a [f32],
    /// `r_f` (0 for an abort record).
    pub reward_forward: f32,
    /// `r_r` (0 for an abort record).
    pub reward_reset: f32,
    /// The record's [`flags`].
    pub flags: u32,
    /// The version of the policy that chose the action.
    pub policy_version: u64,
}

impl Entry<'_> {
    /// Whether all the given flag bits are set.
    pub fn has(&self, bits: u32) -> bool {
        self.flags & bits == bits
    }

    /// Which policy acted.
    pub fn phase(&self) -> Phase {
        flags::phase(self.flags)
    }
}

/// The ring's columns: what a file holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Columns {
    obs_dim: usize,
    act_dim: usize,
    capacity: usize,
    len: usize,
    next: usize,
    added: u64,
    obs: Vec<f32>,
    action: Vec<f32>,
    next_obs: Vec<f32>,
    reward_forward: Vec<f32>,
    reward_reset: Vec<f32>,
    flags: Vec<u32>,
    policy_version: Vec<u64>,
}

/// A fixed-capacity ring of transitions and abort records.
#[derive(Clone, Debug, PartialEq)]
pub struct Replay {
    c: Columns,
    aborts: usize,
}

impl Replay {
    /// An empty buffer for `capacity` entries of observations of `obs_dim` and actions of
    /// `act_dim`.
    pub fn new(obs_dim: usize, act_dim: usize, capacity: usize) -> Result<Self, ReplayError> {
        if obs_dim == 0 || act_dim == 0 || capacity == 0 {
            return Err(ReplayError(format!(
                "a replay buffer needs positive sizes, got obs {obs_dim}, action {act_dim}, capacity {capacity}"
            )));
        }
        if obs_dim > MAX_OBS || act_dim > MAX_ACT {
            return Err(ReplayError(format!(
                "observations of {obs_dim} or actions of {act_dim} are larger than a record carries ({MAX_OBS}, {MAX_ACT})"
            )));
        }
        Ok(Replay {
            c: Columns {
                obs_dim,
                act_dim,
                capacity,
                len: 0,
                next: 0,
                added: 0,
                obs: vec![0.0; obs_dim * capacity],
                action: vec![0.0; act_dim * capacity],
                next_obs: vec![0.0; obs_dim * capacity],
                reward_forward: vec![0.0; capacity],
                reward_reset: vec![0.0; capacity],
                flags: vec![0; capacity],
                policy_version: vec![0; capacity],
            },
            aborts: 0,
        })
    }

    /// Entries held.
    pub fn len(&self) -> usize {
        self.c.len
    }

    /// Whether nothing is held.
    pub fn is_empty(&self) -> bool {
        self.c.len == 0
    }

    /// The most entries held.
    pub fn capacity(&self) -> usize {
        self.c.capacity
    }

    /// Entries ever added (the ring overwrites the oldest past its capacity).
    pub fn added(&self) -> u64 {
        self.c.added
    }

    /// Abort records held.
    pub fn aborts(&self) -> usize {
        self.aborts
    }

    /// Observation and action sizes.
    pub fn dims(&self) -> (usize, usize) {
        (self.c.obs_dim, self.c.act_dim)
    }

    /// Stores a record as an actor sent it (its first `obs_dim` and `act_dim` values). A record
    /// with a non-finite value is refused, the buffer unchanged: a broken simulation must not
    /// reach the networks.
    pub fn push(&mut self, r: &TransitionRecord) -> Result<(), ReplayError> {
        let c = &mut self.c;
        let (o, a) = (c.obs_dim, c.act_dim);
        let (obs, action, next_obs) = (&r.obs[..o], &r.action[..a], &r.next_obs[..o]);
        let rewards = [r.reward_forward, r.reward_reset];
        if obs
            .iter()
            .chain(action)
            .chain(next_obs)
            .chain(&rewards)
            .any(|v| !v.is_finite())
        {
            return Err(ReplayError("refused an entry with a non-finite value".into()));
        }
        let i = c.next;
        if c.len == c.capacity && c.flags[i] & flags::ABORT != 0 {
            self.aborts -= 1;
        }
        c.obs[i * o..(i + 1) * o].copy_from_slice(obs);
        c.action[i * a..(i + 1) * a].copy_from_slice(action);
        c.next_obs[i * o..(i + 1) * o].copy_from_slice(next_obs);
        (c.reward_forward[i], c.reward_reset[i]) = (r.reward_forward, r.reward_reset);
        c.flags[i] = r.flags;
        c.policy_version[i] = r.policy_version;
        if r.flags & flags::ABORT != 0 {
            self.aborts += 1;
        }
        c.next = (i + 1) % c.capacity;
        c.len = (c.len + 1).min(c.capacity);
        c.added += 1;
        Ok(())
    }

    /// Entry `i` (0 is the oldest held).
    pub fn get(&self, i: usize) -> Entry<'_> {
        assert!(i < self.c.len, "entry {i} of {}", self.c.len);
        let c = &self.c;
        let j = if c.len == c.capacity {
            (c.next + i) % c.capacity
        } else {
            i
        };
        let (o, a) = (c.obs_dim, c.act_dim);
        Entry {
            obs: &c.obs[j * o..(j + 1) * o],
            action: &c.action[j * a..(j + 1) * a],
            next_obs: &c.next_obs[j * o..(j + 1) * o],
            reward_forward: c.reward_forward[j],
            reward_reset: c.reward_reset[j],
            flags: c.flags[j],
            policy_version: c.policy_version[j],
        }
    }

    /// Fills `batch` with entries drawn uniformly (with replacement) from those `agent` learns
    /// from, with `agent`'s reward and bootstrap mask.
    pub fn sample_into(&self, agent: Phase, batch: &mut Minibatch, rng: &mut Rng) -> Result<(), ReplayError> {
        let c = &self.c;
        if (batch.obs_dim, batch.act_dim) != (c.obs_dim, c.act_dim) {
            return Err(ReplayError(format!(
                "minibatch sizes (obs {}, action {}) differ from the buffer's (obs {}, action {})",
                batch.obs_dim, batch.act_dim, c.obs_dim, c.act_dim
            )));
        }
        let eligible = match agent {
            Phase::Forward => c.len,
            Phase::Reset => c.len - self.aborts,
        };
        if eligible == 0 {
            return Err(ReplayError(format!(
                "no entries for the {agent:?} agent to sample yet"
            )));
        }
        let (o, a) = (c.obs_dim, c.act_dim);
        for i in 0..batch.size {
            // Rejection keeps the draw uniform over the reset agent's entries.
            let j = loop {
                let j = rng.random_range(0..c.len);
                if agent == Phase::Forward || c.flags[j] & flags::ABORT == 0 {
                    break j;
                }
            };
            let (reward, bootstrap) = match agent {
                Phase::Forward => (c.reward_forward[j], c.flags[j] & flags::TERMINATED == 0),
                Phase::Reset => (c.reward_reset[j], true),
            };
            batch.set(
                i,
                &c.obs[j * o..(j + 1) * o],
                &c.action[j * a..(j + 1) * a],
                reward,
                &c.next_obs[j * o..(j + 1) * o],
                bootstrap,
            );
        }
        Ok(())
    }

    /// Writes the held entries to `path` (an unwrapped ring holds them at the front).
    pub fn save(&self, path: &Path) -> Result<(), ReplayError> {
        let c = &self.c;
        let n = c.len;
        let held = Columns {
            obs: c.obs[..n * c.obs_dim].to_vec(),
            action: c.action[..n * c.act_dim].to_vec(),
            next_obs: c.next_obs[..n * c.obs_dim].to_vec(),
            reward_forward: c.reward_forward[..n].to_vec(),
            reward_reset: c.reward_reset[..n].to_vec(),
            flags: c.flags[..n].to_vec(),
            policy_version: c.policy_version[..n].to_vec(),
            ..c.clone_header()
        };
        let bytes = bincode::serde::encode_to_vec(&held, bincode::config::standard())
            .map_err(|e| ReplayError(format!("cannot encode the replay buffer: {e}")))?;
        std::fs::write(path, bytes).map_err(|e| ReplayError(format!("cannot write {}: {e}", path.display())))
    }

    /// Reads a buffer written by [`Replay::save`] (or by an earlier build), checking that it
    /// holds observations of `obs_dim` and actions of `act_dim`.
    pub fn load(path: &Path, obs_dim: usize, act_dim: usize) -> Result<Self, ReplayError> {
        let shown = path.display();
        let err = |m: String| ReplayError(format!("replay file {shown}: {m}"));
        let bytes = std::fs::read(path).map_err(|e| ReplayError(format!("cannot read {shown}: {e}")))?;
        let held = match legacy::payload(&bytes).map_err(err)? {
            Some(payload) => legacy::columns(decode(payload).map_err(err)?),
            None => decode(&bytes).map_err(err)?,
        };
        if (held.obs_dim, held.act_dim) != (obs_dim, act_dim) {
            return Err(err(format!(
                "holds observations of {} and actions of {}, expected {obs_dim} and {act_dim}",
                held.obs_dim, held.act_dim
            )));
        }
        let n = held.len;
        let consistent = n <= held.capacity
            && held.next < held.capacity
            && (n == held.capacity || held.next == n)
            && held.obs.len() == n * obs_dim
            && held.next_obs.len() == n * obs_dim
            && held.action.len() == n * act_dim
            && [
                held.reward_forward.len(),
                held.reward_reset.len(),
                held.flags.len(),
                held.policy_version.len(),
            ]
            .iter()
            .all(|l| *l == n);
        if !consistent {
            return Err(err("inconsistent sizes inside the file".into()));
        }
        let mut r = Replay::new(obs_dim, act_dim, held.capacity)?;
        let c = &mut r.c;
        c.obs[..n * obs_dim].copy_from_slice(&held.obs);
        c.action[..n * act_dim].copy_from_slice(&held.action);
        c.next_obs[..n * obs_dim].copy_from_slice(&held.next_obs);
        c.reward_forward[..n].copy_from_slice(&held.reward_forward);
        c.reward_reset[..n].copy_from_slice(&held.reward_reset);
        c.flags[..n].copy_from_slice(&held.flags);
        c.policy_version[..n].copy_from_slice(&held.policy_version);
        (c.len, c.next, c.added) = (n, held.next, held.added);
        r.aborts = held.flags.iter().filter(|f| *f & flags::ABORT != 0).count();
        Ok(r)
    }
}

/// Decodes bincode 2 columns that fill `bytes` exactly.
fn decode<T: serde::de::DeserializeOwned>(bytes: &[u8]) -> Result<T, String> {
    let (value, used): (T, usize) = bincode::serde::decode_from_slice(bytes, bincode::config::standard())
        .map_err(|e| format!("cannot decode: {e}"))?;
    if used != bytes.len() {
        return Err("trailing bytes after the buffer".into());
    }
    Ok(value)
}

impl Columns {
    /// The sizes and counters, with empty columns.
    fn clone_header(&self) -> Columns {
        Columns {
            obs_dim: self.obs_dim,
            act_dim: self.act_dim,
            capacity: self.capacity,
            len: self.len,
            next: self.next,
            added: self.added,
            obs: Vec::new(),
            action: Vec::new(),
            next_obs: Vec::new(),
            reward_forward: Vec::new(),
            reward_reset: Vec::new(),
            flags: Vec::new(),
            policy_version: Vec::new(),
        }
    }
}

/// The replay files of earlier builds: a header (magic, format 1, payload length, FNV-1a
/// checksum) before the columns, and flags of one byte with bits of their own.
mod legacy {
    use super::{Columns, flags};
    use serde::{Deserialize, Serialize};

    const MAGIC: &[u8; 8] = b"LNTRPLY\0";
    const HEADER: usize = 8 + 4 + 8 + 8;

    /// The old columns.
    #[derive(Serialize, Deserialize)]
    pub struct Old {
        pub(super) obs_dim: usize,
        pub(super) act_dim: usize,
        pub(super) capacity: usize,
        pub(super) len: usize,
        pub(super) next: usize,
        pub(super) added: u64,
        pub(super) obs: Vec<f32>,
        pub(super) action: Vec<f32>,
        pub(super) next_obs: Vec<f32>,
        pub(super) reward_forward: Vec<f32>,
        pub(super) reward_reset: Vec<f32>,
        pub(super) flags: Vec<u8>,
        pub(super) policy_version: Vec<u64>,
    }

    pub(super) fn fnv1a(bytes: &[u8]) -> u64 {
        bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
            (h ^ u64::from(*b)).wrapping_mul(0x0000_0100_0000_01b3)
        })
    }

    /// The payload of an old file, checked; `None` if `bytes` is not one.
    pub fn payload(bytes: &[u8]) -> Result<Option<&[u8]>, String> {
        if bytes.len() < HEADER || &bytes[..8] != MAGIC {
            return Ok(None);
        }
        let word = |r: std::ops::Range<usize>| u64::from_le_bytes(bytes[r].try_into().expect("8 bytes"));
        let format = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        let (len, sum, payload) = (word(12..20), word(20..28), &bytes[HEADER..]);
        if format != 1 {
            return Err(format!("format version {format}, this build reads 1"));
        }
        if payload.len() as u64 != len || fnv1a(payload) != sum {
            return Err("truncated or corrupt: the length or checksum does not match".into());
        }
        Ok(Some(payload))
    }

    /// The old columns with the wire's flag bits.
    pub fn columns(o: Old) -> Columns {
        let wire = |f: u8| {
            [
                (1, flags::TERMINATED),
                (2, flags::TRUNCATED),
                (4, flags::IN_RESET_REGION),
                (8, flags::RESET_PHASE),
                (16, flags::ABORT),
            ]
            .iter()
            .filter(|(old, _)| f & old != 0)
            .fold(0, |w, (_, bit)| w | bit)
        };
        Columns {
            obs_dim: o.obs_dim,
            act_dim: o.act_dim,
            capacity: o.capacity,
            len: o.len,
            next: o.next,
            added: o.added,
            obs: o.obs,
            action: o.action,
            next_obs: o.next_obs,
            reward_forward: o.reward_forward,
            reward_reset: o.reward_reset,
            flags: o.flags.into_iter().map(wire).collect(),
            policy_version: o.policy_version,
        }
    }
}

#[cfg(test)]
#[path = "replay_tests.rs"]
mod tests;
