//! The replay buffer both agents learn from: a fixed-capacity ring of transitions, each carrying
//! both rewards, which policy acted, its flags and the version of the policy that chose it.
//!
//! An entry is either an executed transition or an **abort record**: a forward action the reset
//! ensemble refused. The forward agent learns an abort record as a zero-reward terminal
//! ([`lnt_controller::AbortRecord::ZeroTerminal`]); the reset agent never samples one.
//!
//! Each agent samples uniformly over the entries it may learn from, with its own reward and its
//! own bootstrap mask: the forward agent does not bootstrap past `terminated` or an abort; the
//! reset task goes on past a forward terminal (the controller starts a reset from there), so the
//! reset agent always bootstraps. Truncations never stop bootstrapping. Entries with a
//! non-finite value (a broken simulation) are refused.
//!
//! Files: `save`/`load` write a header (magic, format version, payload length, FNV-1a checksum)
//! and a bincode 2 payload, so a truncated, corrupt or foreign file is refused with a clear error.

use crate::ddpg::Minibatch;
use lnt_controller::{Phase, Transition};
use lnt_seeding::Rng;
use lnt_shared::ipc::messages::{TransitionRecord, flags};
use rand::Rng as _;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;

const MAGIC: &[u8; 8] = b"LNTRPLY\0";
const FORMAT: u32 = 1;
const HEADER: usize = 8 + 4 + 8 + 8;

const TERMINATED: u8 = 1;
const TRUNCATED: u8 = 2;
const IN_RESET_REGION: u8 = 4;
const RESET_ACTED: u8 = 8;
const ABORT: u8 = 16;

/// Why a replay operation failed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReplayError(pub String);

impl fmt::Display for ReplayError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ReplayError {}

/// One stored entry, as read back by [`Replay::get`].
#[derive(Clone, Debug, PartialEq)]
pub struct Entry<'a> {
    /// The state.
    pub obs: &'a [f32],
    /// The action (executed, or refused for an abort record).
    pub action: &'a [f32],
    /// The state reached (zeros for an abort record).
    pub next_obs: &'a [f32],
    /// `r_f` (0 for an abort record).
    pub reward_forward: f32,
    /// `r_r` (0 for an abort record).
    pub reward_reset: f32,
    /// Which policy acted.
    pub phase: Phase,
    /// The forward task terminated.
    pub terminated: bool,
    /// A limit cut the episode here.
    pub truncated: bool,
    /// `next_obs` lies in `S_reset`.
    pub in_reset_region: bool,
    /// An abort record, not an executed transition.
    pub abort: bool,
    /// The version of the policy that chose the action.
    pub policy_version: u64,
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
    flags: Vec<u8>,
    policy_version: Vec<u64>,
}

/// A fixed-capacity ring of transitions and abort records.
#[derive(Clone, Debug, PartialEq)]
pub struct Replay {
    c: Columns,
    aborts: usize,
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(*b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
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

    /// Stores one entry, refusing wrong sizes and non-finite values (a broken simulation must
    /// not reach the networks) with the buffer unchanged.
    fn push(
        &mut self,
        obs: &[f32],
        action: &[f32],
        next_obs: Option<&[f32]>,
        rewards: (f32, f32),
        flags: u8,
        version: u64,
    ) -> Result<(), ReplayError> {
        let c = &mut self.c;
        let (o, a) = (c.obs_dim, c.act_dim);
        let next_len = next_obs.map_or(o, <[f32]>::len);
        if obs.len() != o || action.len() != a || next_len != o {
            return Err(ReplayError(format!(
                "entry sizes (obs {}, action {}, next obs {next_len}) differ from the buffer's (obs {o}, action {a})",
                obs.len(),
                action.len()
            )));
        }
        let values = obs
            .iter()
            .chain(action)
            .chain(next_obs.unwrap_or(&[]))
            .chain([&rewards.0, &rewards.1]);
        if values.clone().any(|v| !v.is_finite()) {
            return Err(ReplayError("refused an entry with a non-finite value".into()));
        }
        let i = c.next;
        if c.len == c.capacity && c.flags[i] & ABORT != 0 {
            self.aborts -= 1;
        }
        c.obs[i * o..(i + 1) * o].copy_from_slice(obs);
        c.action[i * a..(i + 1) * a].copy_from_slice(action);
        match next_obs {
            Some(n) => c.next_obs[i * o..(i + 1) * o].copy_from_slice(n),
            None => c.next_obs[i * o..(i + 1) * o].fill(0.0),
        }
        (c.reward_forward[i], c.reward_reset[i]) = rewards;
        c.flags[i] = flags;
        c.policy_version[i] = version;
        if flags & ABORT != 0 {
            self.aborts += 1;
        }
        c.next = (i + 1) % c.capacity;
        c.len = (c.len + 1).min(c.capacity);
        c.added += 1;
        Ok(())
    }

    /// Stores an executed transition, chosen by policy version `version`.
    pub fn push_transition(
        &mut self,
        t: &Transition<Vec<f32>, Vec<f32>>,
        version: u64,
    ) -> Result<(), ReplayError> {
        let flags = (if t.terminated { TERMINATED } else { 0 })
            | (if t.truncated { TRUNCATED } else { 0 })
            | (if t.in_reset_region { IN_RESET_REGION } else { 0 })
            | (if t.phase == Phase::Reset { RESET_ACTED } else { 0 });
        let rewards = (t.reward_forward, t.reward_reset);
        self.push(&t.obs, &t.action, Some(&t.next_obs), rewards, flags, version)
    }

    /// Stores an abort record: the forward action `action` refused in `obs`.
    pub fn push_abort(&mut self, obs: &[f32], action: &[f32], version: u64) -> Result<(), ReplayError> {
        self.push(obs, action, None, (0.0, 0.0), ABORT | TERMINATED, version)
    }

    /// Stores a record as an actor sent it: an executed transition, or an abort record. A record
    /// with a non-finite value is refused, the buffer unchanged.
    pub fn push_record(&mut self, r: &TransitionRecord) -> Result<(), ReplayError> {
        let (o, a) = (self.c.obs_dim, self.c.act_dim);
        if r.has(flags::ABORT) {
            return self.push_abort(&r.obs[..o], &r.action[..a], r.policy_version);
        }
        let bit = |wire: u32, ours: u8| if r.has(wire) { ours } else { 0 };
        let f = bit(flags::TERMINATED, TERMINATED)
            | bit(flags::TRUNCATED, TRUNCATED)
            | bit(flags::IN_RESET_REGION, IN_RESET_REGION)
            | bit(flags::RESET_PHASE, RESET_ACTED);
        let rewards = (r.reward_forward, r.reward_reset);
        self.push(
            &r.obs[..o],
            &r.action[..a],
            Some(&r.next_obs[..o]),
            rewards,
            f,
            r.policy_version,
        )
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
        let (o, a, f) = (c.obs_dim, c.act_dim, c.flags[j]);
        Entry {
            obs: &c.obs[j * o..(j + 1) * o],
            action: &c.action[j * a..(j + 1) * a],
            next_obs: &c.next_obs[j * o..(j + 1) * o],
            reward_forward: c.reward_forward[j],
            reward_reset: c.reward_reset[j],
            phase: if f & RESET_ACTED != 0 {
                Phase::Reset
            } else {
                Phase::Forward
            },
            terminated: f & TERMINATED != 0,
            truncated: f & TRUNCATED != 0,
            in_reset_region: f & IN_RESET_REGION != 0,
            abort: f & ABORT != 0,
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
                if agent == Phase::Forward || c.flags[j] & ABORT == 0 {
                    break j;
                }
            };
            let f = c.flags[j];
            let (reward, bootstrap) = match agent {
                Phase::Forward => (c.reward_forward[j], f & TERMINATED == 0),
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

    /// Writes the buffer to `path`.
    pub fn save(&self, path: &Path) -> Result<(), ReplayError> {
        let c = &self.c;
        // Only the held entries; an unwrapped ring holds them at the front.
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
        let payload = bincode::serde::encode_to_vec(&held, bincode::config::standard())
            .map_err(|e| ReplayError(format!("cannot encode the replay buffer: {e}")))?;
        let mut bytes = Vec::with_capacity(HEADER + payload.len());
        bytes.extend_from_slice(MAGIC);
        bytes.extend_from_slice(&FORMAT.to_le_bytes());
        bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        bytes.extend_from_slice(&fnv1a(&payload).to_le_bytes());
        bytes.extend_from_slice(&payload);
        std::fs::write(path, bytes).map_err(|e| ReplayError(format!("cannot write {}: {e}", path.display())))
    }

    /// Reads a buffer written by [`Replay::save`], checking that it holds observations of
    /// `obs_dim` and actions of `act_dim`.
    pub fn load(path: &Path, obs_dim: usize, act_dim: usize) -> Result<Self, ReplayError> {
        let shown = path.display();
        let err = |m: String| Err(ReplayError(format!("replay file {shown}: {m}")));
        let bytes = std::fs::read(path).map_err(|e| ReplayError(format!("cannot read {shown}: {e}")))?;
        if bytes.len() < HEADER || &bytes[..8] != MAGIC {
            return err("not an lnt replay file".into());
        }
        let format = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        if format != FORMAT {
            return err(format!("format version {format}, this build reads {FORMAT}"));
        }
        let len = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
        let sum = u64::from_le_bytes(bytes[20..28].try_into().expect("8 bytes"));
        let payload = &bytes[HEADER..];
        if payload.len() as u64 != len {
            return err(format!(
                "truncated or padded: {} payload bytes, the header says {len}",
                payload.len()
            ));
        }
        if fnv1a(payload) != sum {
            return err("corrupt: the checksum does not match".into());
        }
        let (held, used): (Columns, usize) =
            bincode::serde::decode_from_slice(payload, bincode::config::standard())
                .map_err(|e| ReplayError(format!("replay file {shown}: cannot decode: {e}")))?;
        if used != payload.len() {
            return err("trailing bytes after the buffer".into());
        }
        if (held.obs_dim, held.act_dim) != (obs_dim, act_dim) {
            return err(format!(
                "holds observations of {} and actions of {}, expected {obs_dim} and {act_dim}",
                held.obs_dim, held.act_dim
            ));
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
            return err("inconsistent sizes inside the file".into());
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
        r.aborts = held.flags.iter().filter(|f| *f & ABORT != 0).count();
        Ok(r)
    }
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

#[cfg(test)]
#[path = "replay_tests.rs"]
mod tests;
