//! The replay in a checkpoint, in pieces that a checkpoint rewrites only when they changed: a
//! header ([`HEADER_FILE`]) and one file per [`SEGMENT_ENTRIES`] ring slots
//! (`replay-NNNNN.bin`). A push writes one slot, so the segments that changed since the last
//! checkpoint are those the pushes since then wrote; the others are kept from the previous
//! checkpoint (hard links, see [`CheckpointWriter::keep`]), which is why a checkpoint costs what
//! a minute of data costs, not what the whole replay does. A segment file is never written again
//! once listed, and each is listed with its size and CRC in the checkpoint's manifest, so a crash
//! cannot leave a checkpoint that reads back half old and half new.
//!
//! A segment holds its slots' columns one after another, little-endian: observations, actions,
//! next observations (`f32`), forward and reset rewards (`f32`), flags (`u32`), policy versions
//! (`u64`). The header (bincode 2) holds the sizes and the ring's counters.

use super::{Replay, ReplayError, Ring};
use lnt_shared::checkpoint::{Checkpoint, CheckpointWriter, FileEntry};
use serde::{Deserialize, Serialize};

/// The file with the replay's sizes and counters.
pub const HEADER_FILE: &str = "replay-header.bin";
/// Ring slots per segment file: with an observation of 18 values a segment is about 3 MB.
pub const SEGMENT_ENTRIES: usize = 16_384;
/// The header's format version; a reader refuses any other.
const FORMAT: u32 = 1;

/// The name of segment `k`.
fn segment_name(k: usize) -> String {
    format!("replay-{k:05}.bin")
}

/// The replay's sizes and counters, as the header file holds them.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
struct Header {
    format: u32,
    ring: Ring,
    segment_entries: usize,
}

/// What the last checkpoint holds of the replay: the pushes it covers and its segment files.
/// Plain data the caller keeps from one checkpoint to the next; the default holds nothing (a new
/// run, or one resumed from a checkpoint of an earlier build), so that everything is written.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SavedReplay {
    added: u64,
    capacity: usize,
    segment_entries: usize,
    segments: Vec<FileEntry>,
}

impl SavedReplay {
    /// What `checkpoint` holds of its replay (nothing if it holds the one-file form of earlier
    /// builds).
    pub fn of(checkpoint: &Checkpoint) -> Result<Self, ReplayError> {
        if !checkpoint.manifest.files.iter().any(|f| f.name == HEADER_FILE) {
            return Ok(SavedReplay::default());
        }
        let h = header(checkpoint)?;
        let segments = (0..h.ring.len.div_ceil(h.segment_entries))
            .map(|k| {
                let name = segment_name(k);
                checkpoint
                    .manifest
                    .files
                    .iter()
                    .find(|f| f.name == name)
                    .cloned()
                    .ok_or_else(|| ReplayError(format!("the checkpoint lists no {name}")))
            })
            .collect::<Result<_, _>>()?;
        Ok(SavedReplay {
            added: h.ring.added,
            capacity: h.ring.capacity,
            segment_entries: h.segment_entries,
            segments,
        })
    }
}

/// What one checkpoint did with the replay's segments.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SegmentWrites {
    /// Segments written (changed since the last checkpoint).
    pub written: usize,
    /// Segments kept from the last checkpoint.
    pub kept: usize,
    /// Bytes written.
    pub bytes: u64,
}

/// Whether segment `k` (slots `k·per .. (k+1)·per`) holds a slot that one of the pushes numbered
/// `from..to` wrote, in a ring of `capacity` slots (push `p` writes slot `p mod capacity`).
pub fn segment_changed(k: usize, per: usize, capacity: usize, from: u64, to: u64) -> bool {
    let pushes = to.saturating_sub(from);
    if pushes == 0 {
        return false;
    }
    if pushes >= capacity as u64 {
        return true;
    }
    let (lo, hi) = (k * per, ((k + 1) * per).min(capacity));
    let start = (from % capacity as u64) as usize;
    let end = start + pushes as usize;
    // The written slots: start..end, wrapping past the ring's end into 0..end - capacity.
    let overlaps = |a: usize, b: usize| a < hi && lo < b;
    overlaps(start, end.min(capacity)) || (end > capacity && overlaps(0, end - capacity))
}

impl Replay {
    /// Adds the replay to the checkpoint `w` is writing: the header, the segments changed since
    /// `saved` was written, and the others kept from it. Returns what the new checkpoint holds
    /// and what was written.
    pub fn write_segments(
        &self,
        w: &mut CheckpointWriter,
        saved: &SavedReplay,
    ) -> Result<(SavedReplay, SegmentWrites), ReplayError> {
        let c = &self.c;
        let io = |e: std::io::Error| ReplayError(format!("cannot write the replay into the checkpoint: {e}"));
        let per = SEGMENT_ENTRIES;
        let same_ring =
            saved.capacity == c.ring.capacity && saved.segment_entries == per && saved.added <= c.ring.added;
        let mut stats = SegmentWrites::default();
        let mut segments = Vec::new();
        for k in 0..c.ring.len.div_ceil(per) {
            let kept = same_ring
                && k < saved.segments.len()
                && !segment_changed(k, per, c.ring.capacity, saved.added, c.ring.added)
                && w.keep(&saved.segments[k]).is_ok();
            if kept {
                stats.kept += 1;
                segments.push(saved.segments[k].clone());
                continue;
            }
            let bytes = self.segment_bytes(k * per..((k + 1) * per).min(c.ring.len));
            let entry = w.add_bytes(&segment_name(k), &bytes).map_err(io)?;
            stats.written += 1;
            stats.bytes += bytes.len() as u64;
            segments.push(entry);
        }
        let header = Header {
            format: FORMAT,
            ring: c.ring,
            segment_entries: per,
        };
        let bytes = bincode::serde::encode_to_vec(&header, bincode::config::standard())
            .map_err(|e| ReplayError(format!("cannot encode the replay's header: {e}")))?;
        w.add_bytes(HEADER_FILE, &bytes).map_err(io)?;
        let saved = SavedReplay {
            added: c.ring.added,
            capacity: c.ring.capacity,
            segment_entries: per,
            segments,
        };
        Ok((saved, stats))
    }

    /// The bytes of the segment of `slots`.
    fn segment_bytes(&self, slots: std::ops::Range<usize>) -> Vec<u8> {
        let c = &self.c;
        let (o, a) = (c.ring.obs_dim, c.ring.act_dim);
        let n = slots.len();
        let mut out = Vec::with_capacity(n * entry_bytes(o, a));
        let floats = |out: &mut Vec<u8>, v: &[f32]| out.extend(v.iter().flat_map(|x| x.to_le_bytes()));
        floats(&mut out, &c.obs[slots.start * o..slots.end * o]);
        floats(&mut out, &c.action[slots.start * a..slots.end * a]);
        floats(&mut out, &c.next_obs[slots.start * o..slots.end * o]);
        floats(&mut out, &c.reward_forward[slots.clone()]);
        floats(&mut out, &c.reward_reset[slots.clone()]);
        out.extend(c.flags[slots.clone()].iter().flat_map(|x| x.to_le_bytes()));
        out.extend(c.policy_version[slots].iter().flat_map(|x| x.to_le_bytes()));
        out
    }

    /// Reads the replay of `checkpoint` (checking every file's size and CRC), which must hold
    /// observations of `obs_dim` and actions of `act_dim`.
    pub fn read_segments(
        checkpoint: &Checkpoint,
        obs_dim: usize,
        act_dim: usize,
    ) -> Result<Self, ReplayError> {
        let shown = checkpoint.dir.display();
        let err = |m: String| ReplayError(format!("checkpoint '{shown}': the replay {m}"));
        let h = header(checkpoint)?;
        h.ring.check(obs_dim, act_dim).map_err(err)?;
        if h.segment_entries == 0 || h.ring.added < h.ring.len as u64 {
            return Err(err("header is inconsistent".into()));
        }
        let mut r = Replay::new(obs_dim, act_dim, h.ring.capacity)?;
        let (o, a, per) = (obs_dim, act_dim, h.segment_entries);
        for k in 0..h.ring.len.div_ceil(per) {
            let name = segment_name(k);
            let bytes = checkpoint.read(&name).map_err(|e| ReplayError(e.0))?;
            let slots = k * per..((k + 1) * per).min(h.ring.len);
            let n = slots.len();
            if bytes.len() != n * entry_bytes(o, a) {
                return Err(err(format!(
                    "segment {name} has {} bytes, {n} entries need {}",
                    bytes.len(),
                    n * entry_bytes(o, a)
                )));
            }
            let mut at = 0;
            let mut take = |len: usize| {
                let piece = &bytes[at..at + len];
                at += len;
                piece
            };
            let c = &mut r.c;
            read_f32(take(n * o * 4), &mut c.obs[slots.start * o..slots.end * o]);
            read_f32(take(n * a * 4), &mut c.action[slots.start * a..slots.end * a]);
            read_f32(take(n * o * 4), &mut c.next_obs[slots.start * o..slots.end * o]);
            read_f32(take(n * 4), &mut c.reward_forward[slots.clone()]);
            read_f32(take(n * 4), &mut c.reward_reset[slots.clone()]);
            for (f, b) in c.flags[slots.clone()].iter_mut().zip(take(n * 4).chunks_exact(4)) {
                *f = u32::from_le_bytes(b.try_into().expect("4 bytes"));
            }
            for (v, b) in c.policy_version[slots]
                .iter_mut()
                .zip(take(n * 8).chunks_exact(8))
            {
                *v = u64::from_le_bytes(b.try_into().expect("8 bytes"));
            }
        }
        r.c.ring = h.ring;
        r.recount();
        Ok(r)
    }
}

/// Bytes of one entry in a segment.
fn entry_bytes(obs_dim: usize, act_dim: usize) -> usize {
    (2 * obs_dim + act_dim + 2) * 4 + 4 + 8
}

fn read_f32(bytes: &[u8], out: &mut [f32]) {
    for (x, b) in out.iter_mut().zip(bytes.chunks_exact(4)) {
        *x = f32::from_le_bytes(b.try_into().expect("4 bytes"));
    }
}

/// The header of `checkpoint`'s replay, checked.
fn header(checkpoint: &Checkpoint) -> Result<Header, ReplayError> {
    let shown = checkpoint.dir.display();
    let bytes = checkpoint.read(HEADER_FILE).map_err(|e| ReplayError(e.0))?;
    let (h, used): (Header, usize) = bincode::serde::decode_from_slice(&bytes, bincode::config::standard())
        .map_err(|e| {
        ReplayError(format!(
            "checkpoint '{shown}': {HEADER_FILE} does not decode: {e}"
        ))
    })?;
    if used != bytes.len() {
        return Err(ReplayError(format!(
            "checkpoint '{shown}': {HEADER_FILE} has trailing bytes"
        )));
    }
    if h.format != FORMAT {
        return Err(ReplayError(format!(
            "checkpoint '{shown}': the replay has format {}, this build reads {FORMAT}",
            h.format
        )));
    }
    Ok(h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_header_encodes_as_its_flat_fields_did() {
        let ring = Ring {
            obs_dim: 18,
            act_dim: 6,
            capacity: 500_000,
            len: 70_000,
            next: 70_000,
            added: 70_000,
        };
        let header = Header {
            format: FORMAT,
            ring,
            segment_entries: SEGMENT_ENTRIES,
        };
        // The header of the checkpoints written before `Ring` existed: the same fields, flat.
        let flat = (
            FORMAT,
            18usize,
            6usize,
            500_000usize,
            70_000usize,
            70_000usize,
            70_000u64,
            SEGMENT_ENTRIES,
        );
        let config = bincode::config::standard();
        assert_eq!(
            bincode::serde::encode_to_vec(&header, config).unwrap(),
            bincode::serde::encode_to_vec(flat, config).unwrap()
        );
    }
}
