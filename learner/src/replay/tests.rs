use super::*;
use lnt_controller::{AbortEvent, Transition};
use lnt_envs::env::GroundTruth;

/// The record of an executed step whose values all derive from `marker`.
pub(super) fn record(phase: Phase, marker: f32, terminated: bool, version: u64) -> TransitionRecord {
    TransitionRecord::executed(&transition(phase, marker, terminated), version)
}

/// The record of the forward action `action` refused in `obs`.
pub(super) fn abort(obs: [f32; 2], action: f32, version: u64) -> TransitionRecord {
    refused(Phase::Forward, obs, action, version)
}

/// The record of the action `action` of `phase`'s policy refused in `obs`.
pub(super) fn refused(phase: Phase, obs: [f32; 2], action: f32, version: u64) -> TransitionRecord {
    let a = AbortEvent {
        obs: obs.to_vec(),
        action: vec![action],
        q: 0.0,
        teach: true,
    };
    TransitionRecord::aborted(&a, phase, version)
}

pub(super) fn transition(phase: Phase, marker: f32, terminated: bool) -> Transition<Vec<f32>, Vec<f32>> {
    Transition {
        phase,
        obs: vec![marker, 0.0],
        action: vec![marker],
        next_obs: vec![marker + 0.5, 1.0],
        reward_forward: marker / 100.0,
        reward_reset: 1.0 - marker / 100.0,
        terminated,
        truncated: marker == 3.0,
        in_reset_region: phase == Phase::Reset,
        truth: GroundTruth::default(),
    }
}

fn temp(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("lnt-replay-{}-{name}", std::process::id()))
}

#[test]
fn the_ring_keeps_the_newest_entries_with_their_flags() {
    let mut r = Replay::new(2, 1, 3).unwrap();
    r.push(&abort([9.0, 9.0], 9.0, 7)).unwrap();
    assert_eq!(r.aborts(), 1);
    for m in 1..=4 {
        let phase = if m % 2 == 0 { Phase::Reset } else { Phase::Forward };
        r.push(&record(phase, m as f32, m == 4, m)).unwrap();
    }
    assert_eq!((r.len(), r.added(), r.aborts()), (3, 5, 0));
    let oldest = r.get(0);
    assert_eq!(oldest.obs, &[2.0, 0.0]);
    assert_eq!(oldest.phase(), Phase::Reset);
    assert!(
        oldest.has(flags::IN_RESET_REGION) && !oldest.has(flags::ABORT) && !oldest.has(flags::TERMINATED)
    );
    assert!(r.get(1).has(flags::TRUNCATED));
    let newest = r.get(2);
    assert_eq!(
        (
            newest.next_obs,
            newest.policy_version,
            newest.has(flags::TERMINATED)
        ),
        (&[4.5f32, 1.0][..], 4, true)
    );
}

#[test]
fn save_and_load_round_trip_wrapped_and_unwrapped() {
    for pushes in [3, 11] {
        let mut r = Replay::new(2, 1, 5).unwrap();
        for m in 0..pushes {
            if m % 4 == 3 {
                r.push(&abort([m as f32, 1.0], 0.1, m)).unwrap();
            } else {
                r.push(&record(Phase::Reset, m as f32, m % 3 == 0, m)).unwrap();
            }
        }
        let path = temp(&format!("roundtrip-{pushes}"));
        r.save(&path).unwrap();
        let back = Replay::load(&path, 2, 1).unwrap();
        std::fs::remove_file(&path).unwrap();
        assert_eq!(back, r);
    }
}

#[test]
fn bad_files_are_refused_with_a_clear_error() {
    let mut r = Replay::new(2, 1, 4).unwrap();
    r.push(&record(Phase::Forward, 1.0, false, 0)).unwrap();
    let path = temp("bad");
    r.save(&path).unwrap();
    let good = std::fs::read(&path).unwrap();
    let load_err = |bytes: &[u8]| {
        std::fs::write(&path, bytes).unwrap();
        Replay::load(&path, 2, 1).unwrap_err().0
    };
    assert!(load_err(&good[..good.len() - 5]).contains("cannot decode"));
    assert!(load_err(&[good.as_slice(), &[0]].concat()).contains("trailing bytes"));
    assert!(load_err(b"hello world, not a replay file").contains("replay file"));
    std::fs::write(&path, &good).unwrap();
    let e = Replay::load(&path, 3, 1).unwrap_err().0;
    assert!(e.contains("expected 3 and 1"), "{e}");
    std::fs::remove_file(&path).unwrap();
    let e = Replay::load(&temp("missing"), 2, 1).unwrap_err().0;
    assert!(e.contains("cannot read"), "{e}");
}

/// A file as earlier builds wrote it: a header, and flags of one byte with bits of their own.
fn legacy_file(flags: Vec<u8>, format: u32) -> Vec<u8> {
    let n = flags.len();
    let old = file::legacy::Old {
        ring: Ring {
            obs_dim: 2,
            act_dim: 1,
            capacity: 4,
            len: n,
            next: n,
            added: n as u64,
        },
        obs: (0..2 * n).map(|i| i as f32).collect(),
        action: vec![0.5; n],
        next_obs: vec![1.0; 2 * n],
        reward_forward: vec![0.25; n],
        reward_reset: vec![0.75; n],
        flags,
        policy_version: (0..n as u64).collect(),
    };
    let payload = bincode::serde::encode_to_vec(&old, bincode::config::standard()).unwrap();
    let sum = file::legacy::fnv1a(&payload);
    let mut bytes = b"LNTRPLY\0".to_vec();
    bytes.extend_from_slice(&format.to_le_bytes());
    bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&sum.to_le_bytes());
    bytes.extend_from_slice(&payload);
    bytes
}

#[test]
fn the_files_of_earlier_builds_load_with_the_wire_flags() {
    let path = temp("legacy");
    // terminated; truncated + in S_reset + reset acted; abort + terminated.
    std::fs::write(&path, legacy_file(vec![1, 2 | 4 | 8, 16 | 1], 1)).unwrap();
    let r = Replay::load(&path, 2, 1).unwrap();
    assert_eq!((r.len(), r.aborts()), (3, 1));
    assert_eq!(r.get(0).flags, flags::TERMINATED);
    assert_eq!(
        r.get(1).flags,
        flags::TRUNCATED | flags::IN_RESET_REGION | flags::RESET_PHASE
    );
    assert_eq!(r.get(1).phase(), Phase::Reset);
    assert_eq!(r.get(2).flags, flags::ABORT | flags::TERMINATED);
    assert_eq!((r.get(1).obs, r.get(2).policy_version), (&[2.0f32, 3.0][..], 2));
    let mut corrupt = legacy_file(vec![1, 2], 1);
    let last = corrupt.len() - 3;
    corrupt[last] ^= 0x40;
    std::fs::write(&path, corrupt).unwrap();
    assert!(Replay::load(&path, 2, 1).unwrap_err().0.contains("corrupt"));
    std::fs::write(&path, legacy_file(vec![1], 9)).unwrap();
    assert!(
        Replay::load(&path, 2, 1)
            .unwrap_err()
            .0
            .contains("format version 9")
    );
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn non_finite_entries_and_oversized_buffers_are_refused() {
    let mut r = Replay::new(2, 1, 4).unwrap();
    let mut bad = record(Phase::Forward, 1.0, false, 0);
    bad.next_obs[1] = f32::NAN;
    assert!(r.push(&bad).unwrap_err().0.contains("non-finite"));
    assert!(r.push(&abort([f32::INFINITY, 0.0], 0.0, 0)).is_err());
    assert_eq!((r.len(), r.added(), r.aborts()), (0, 0, 0));
    // Values past the buffer's dimensions are not part of the entry.
    let mut padded = record(Phase::Forward, 1.0, false, 0);
    padded.obs[5] = f32::NAN;
    assert!(r.push(&padded).is_ok());
    let e = Replay::new(MAX_OBS + 1, 1, 4).unwrap_err().0;
    assert!(e.contains("larger than a record carries"), "{e}");
}

#[test]
fn a_segment_changed_when_a_push_since_the_last_save_wrote_one_of_its_slots() {
    // Ring of 10 slots, segments of 4: slots 0..4, 4..8, 8..10.
    let changed = |from, to| {
        (0..3)
            .map(|k| segments::segment_changed(k, 4, 10, from, to))
            .collect::<Vec<_>>()
    };
    assert_eq!(changed(0, 0), [false, false, false]);
    assert_eq!(changed(5, 5), [false, false, false]);
    assert_eq!(changed(0, 1), [true, false, false]);
    assert_eq!(changed(3, 5), [true, true, false]);
    assert_eq!(changed(4, 8), [false, true, false]);
    // Pushes 8..12 write slots 8, 9, 0, 1: they wrap.
    assert_eq!(changed(8, 12), [true, false, true]);
    assert_eq!(changed(19, 20), [false, false, true]);
    assert_eq!(changed(25, 26), [false, true, false]);
    // A whole ring of pushes or more rewrites everything.
    assert_eq!(changed(5, 15), [true, true, true]);
    assert_eq!(changed(5, 100), [true, true, true]);
}

/// A checkpoint directory of `run` holding `replay` written over `saved`, as a training run
/// writes it.
fn checkpoint_of(
    run: &std::path::Path,
    replay: &Replay,
    saved: &SavedReplay,
) -> (SavedReplay, segments::SegmentWrites) {
    use lnt_shared::checkpoint::{CheckpointWriter, Manifest};
    use lnt_shared::train_config::{Overrides, Preset, TrainConfig};
    let mut w = CheckpointWriter::begin(&run.join("checkpoint")).unwrap();
    let out = replay.write_segments(&mut w, saved).unwrap();
    let config = TrainConfig::resolve(Preset::Quick, &Overrides::default(), "replay-test").unwrap();
    w.commit(Manifest {
        format: 0,
        config,
        env_steps: 0,
        forward_updates: 0,
        reset_updates: 0,
        owed_updates: (0.0, 0.0),
        snapshot_version: 0,
        layout_hash: 0,
        counters: Default::default(),
        actor_counters: Vec::new(),
        history: Vec::new(),
        eval_history: Vec::new(),
        wall_s: 0.0,
        files: Vec::new(),
    })
    .unwrap();
    out
}

fn push_records(r: &mut Replay, from: u64, n: u64) {
    for m in from..from + n {
        if m % 7 == 3 {
            r.push(&abort([m as f32, 1.0], 0.1, m)).unwrap();
        } else if m % 11 == 6 {
            r.push(&refused(Phase::Reset, [m as f32, 1.0], 0.1, m)).unwrap();
        } else {
            r.push(&record(Phase::Reset, m as f32, m % 5 == 0, m)).unwrap();
        }
    }
}

#[test]
fn a_checkpoint_writes_only_the_segments_that_changed_and_reads_back_whole() {
    use lnt_shared::checkpoint::Checkpoint;
    let per = segments::SEGMENT_ENTRIES as u64;
    let run = temp("segments");
    let _ = std::fs::remove_dir_all(&run);
    std::fs::create_dir_all(&run).unwrap();
    // A ring of 3.5 segments, filled, then written again after a few pushes that wrap.
    let capacity = (per * 7 / 2) as usize;
    let mut r = Replay::new(2, 1, capacity).unwrap();
    push_records(&mut r, 0, per + 5);
    let (saved, w) = checkpoint_of(&run, &r, &SavedReplay::default());
    assert_eq!((w.written, w.kept), (2, 0));
    let read = |run: &std::path::Path| Replay::read_segments(&Checkpoint::open(run).unwrap(), 2, 1).unwrap();
    assert_eq!(read(&run), r);
    push_records(&mut r, per + 5, 2 * per);
    let (saved, w) = checkpoint_of(&run, &r, &saved);
    // The partial second segment grew, the third and fourth are new; the first is kept.
    assert_eq!((w.written, w.kept), (3, 1));
    assert_eq!(read(&run), r);
    // Pushes past the end of the ring change its last segment and its first.
    let added = r.added();
    push_records(&mut r, added, capacity as u64 - added + 10);
    assert_eq!(r.len(), capacity);
    let (saved, w) = checkpoint_of(&run, &r, &saved);
    assert_eq!((w.written, w.kept), (2, 2));
    let back = read(&run);
    assert_eq!(back, r);
    assert_eq!(
        (back.get(0).policy_version, back.aborts()),
        (r.get(0).policy_version, r.aborts())
    );
    // Nothing pushed: everything kept; and what was kept is what a full write gives.
    let (_, w) = checkpoint_of(&run, &r, &saved);
    assert_eq!((w.written, w.kept, w.bytes), (0, 4, 0));
    assert_eq!(read(&run), r);
    // The kept files are links: the checkpoint's directory holds no stale copies.
    let names: Vec<_> = std::fs::read_dir(run.join("checkpoint"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.starts_with("replay-0"))
        .collect();
    assert_eq!(names.len(), 4, "{names:?}");
    std::fs::remove_dir_all(&run).unwrap();
}

#[test]
fn a_damaged_or_foreign_replay_in_a_checkpoint_is_named() {
    use lnt_shared::checkpoint::Checkpoint;
    let run = temp("segments-bad");
    let _ = std::fs::remove_dir_all(&run);
    std::fs::create_dir_all(&run).unwrap();
    let mut r = Replay::new(2, 1, 100).unwrap();
    push_records(&mut r, 0, 30);
    let (saved, _) = checkpoint_of(&run, &r, &SavedReplay::default());
    let c = Checkpoint::open(&run).unwrap();
    assert_eq!(SavedReplay::of(&c).unwrap(), saved);
    let e = Replay::read_segments(&c, 3, 1).unwrap_err().0;
    assert!(e.contains("expected 3 and 1"), "{e}");
    let seg = run.join("checkpoint").join("replay-00000.bin");
    let mut bytes = std::fs::read(&seg).unwrap();
    bytes[10] ^= 1;
    std::fs::write(&seg, &bytes).unwrap();
    let e = Replay::read_segments(&c, 2, 1).unwrap_err().0;
    assert!(e.contains("corrupt") && e.contains("replay-00000.bin"), "{e}");
    // A checkpoint whose segment was changed keeps nothing of it: the next one writes it anew.
    std::fs::write(&seg, &bytes[..bytes.len() - 1]).unwrap();
    let (_, w) = checkpoint_of(&run, &r, &saved);
    assert_eq!((w.written, w.kept), (1, 0));
    assert_eq!(
        Replay::read_segments(&Checkpoint::open(&run).unwrap(), 2, 1).unwrap(),
        r
    );
    std::fs::remove_dir_all(&run).unwrap();
}
