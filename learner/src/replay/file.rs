//! A replay as one file, as the checkpoints of earlier builds hold it: [`Replay::save`] writes
//! the held entries as bincode 2 (the checkpoint that holds the file checks its length and CRC);
//! [`Replay::load`] also reads the files of still earlier builds, which carried a header of
//! their own and other flag bits. New checkpoints hold the replay in segments
//! ([`super::segments`]).

use super::{Columns, Replay, ReplayError};
use lnt_shared::ipc::messages::flags;
use std::path::Path;

impl Replay {
    /// Writes the held entries to `path` (an unwrapped ring holds them at the front).
    pub fn save(&self, path: &Path) -> Result<(), ReplayError> {
        let c = &self.c;
        let n = c.ring.len;
        let held = Columns {
            obs: c.obs[..n * c.ring.obs_dim].to_vec(),
            action: c.action[..n * c.ring.act_dim].to_vec(),
            next_obs: c.next_obs[..n * c.ring.obs_dim].to_vec(),
            reward_forward: c.reward_forward[..n].to_vec(),
            reward_reset: c.reward_reset[..n].to_vec(),
            flags: c.flags[..n].to_vec(),
            policy_version: c.policy_version[..n].to_vec(),
            ring: c.ring,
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
        held.ring.check(obs_dim, act_dim).map_err(err)?;
        let n = held.ring.len;
        let consistent = held.obs.len() == n * obs_dim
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
        let mut r = Replay::new(obs_dim, act_dim, held.ring.capacity)?;
        let c = &mut r.c;
        c.obs[..n * obs_dim].copy_from_slice(&held.obs);
        c.action[..n * act_dim].copy_from_slice(&held.action);
        c.next_obs[..n * obs_dim].copy_from_slice(&held.next_obs);
        c.reward_forward[..n].copy_from_slice(&held.reward_forward);
        c.reward_reset[..n].copy_from_slice(&held.reward_reset);
        c.flags[..n].copy_from_slice(&held.flags);
        c.policy_version[..n].copy_from_slice(&held.policy_version);
        c.ring = held.ring;
        r.recount();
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

/// The replay files of earlier builds: a header (magic, format 1, payload length, FNV-1a
/// checksum) before the columns, and flags of one byte with bits of their own.
pub(super) mod legacy {
    use super::{Columns, flags};
    use crate::replay::Ring;
    use serde::{Deserialize, Serialize};

    const MAGIC: &[u8; 8] = b"LNTRPLY\0";
    const HEADER: usize = 8 + 4 + 8 + 8;

    /// The old columns.
    #[derive(Serialize, Deserialize)]
    pub struct Old {
        pub(in crate::replay) ring: Ring,
        pub(in crate::replay) obs: Vec<f32>,
        pub(in crate::replay) action: Vec<f32>,
        pub(in crate::replay) next_obs: Vec<f32>,
        pub(in crate::replay) reward_forward: Vec<f32>,
        pub(in crate::replay) reward_reset: Vec<f32>,
        pub(in crate::replay) flags: Vec<u8>,
        pub(in crate::replay) policy_version: Vec<u64>,
    }

    pub(in crate::replay) fn fnv1a(bytes: &[u8]) -> u64 {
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
            ring: o.ring,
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
