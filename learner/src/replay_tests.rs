use super::*;
use lnt_envs::env::GroundTruth;
use lnt_seeding as seeding;

fn transition(phase: Phase, marker: f32, terminated: bool) -> Transition<Vec<f32>, Vec<f32>> {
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
    r.push_abort(&[9.0, 9.0], &[9.0], 7).unwrap();
    assert_eq!(r.aborts(), 1);
    for m in 1..=4 {
        r.push_transition(
            &transition(
                if m % 2 == 0 { Phase::Reset } else { Phase::Forward },
                m as f32,
                m == 4,
            ),
            m,
        )
        .unwrap();
    }
    assert_eq!((r.len(), r.added(), r.aborts()), (3, 5, 0));
    let oldest = r.get(0);
    assert_eq!(oldest.obs, &[2.0, 0.0]);
    assert_eq!(oldest.phase, Phase::Reset);
    assert!(oldest.in_reset_region && !oldest.abort && !oldest.terminated);
    assert!(r.get(1).truncated);
    let newest = r.get(2);
    assert_eq!(
        (newest.next_obs, newest.policy_version, newest.terminated),
        (&[4.5f32, 1.0][..], 4, true)
    );
}

#[test]
fn each_agent_samples_its_own_entries_rewards_and_masks() {
    let mut r = Replay::new(2, 1, 100).unwrap();
    for m in 0..10 {
        r.push_transition(&transition(Phase::Forward, m as f32, m == 5), 0)
            .unwrap();
        r.push_abort(&[99.0, 0.0], &[0.5], 0).unwrap();
    }
    let mut rng = seeding::rng(1, &["test"], 0);
    let mut b = Minibatch::new(256, 2, 1);
    r.sample_into(Phase::Reset, &mut b, &mut rng).unwrap();
    for i in 0..256 {
        let m = b.obs[2 * i];
        assert!(m < 10.0, "the reset agent drew an abort record");
        assert_eq!(b.reward[i], 1.0 - m / 100.0);
        assert_eq!(b.bootstrap[i], 1.0);
    }
    r.sample_into(Phase::Forward, &mut b, &mut rng).unwrap();
    let mut saw_abort = false;
    for i in 0..256 {
        let m = b.obs[2 * i];
        if m == 99.0 {
            saw_abort = true;
            assert_eq!((b.reward[i], b.bootstrap[i]), (0.0, 0.0));
        } else {
            assert_eq!(b.reward[i], m / 100.0);
            assert_eq!(b.bootstrap[i], if m == 5.0 { 0.0 } else { 1.0 });
            assert_eq!(b.next_obs[2 * i], m + 0.5);
        }
    }
    assert!(saw_abort);
}

#[test]
fn sampling_is_uniform_and_refuses_an_empty_choice() {
    let mut r = Replay::new(2, 1, 8).unwrap();
    for m in 0..4 {
        r.push_transition(&transition(Phase::Forward, m as f32, false), 0)
            .unwrap();
    }
    r.push_abort(&[99.0, 0.0], &[0.5], 0).unwrap();
    let mut rng = seeding::rng(2, &["test"], 0);
    let mut b = Minibatch::new(1000, 2, 1);
    let mut counts = [0usize; 4];
    for _ in 0..40 {
        r.sample_into(Phase::Reset, &mut b, &mut rng).unwrap();
        for i in 0..1000 {
            counts[b.obs[2 * i] as usize] += 1;
        }
    }
    for c in counts {
        assert!((c as f64 / 10_000.0 - 1.0).abs() < 0.04, "{counts:?}");
    }
    let mut only_aborts = Replay::new(2, 1, 4).unwrap();
    only_aborts.push_abort(&[1.0, 1.0], &[0.0], 0).unwrap();
    let e = only_aborts
        .sample_into(Phase::Reset, &mut b, &mut rng)
        .unwrap_err();
    assert!(e.0.contains("no entries"), "{e}");
    let e = r
        .sample_into(Phase::Forward, &mut Minibatch::new(4, 3, 1), &mut rng)
        .unwrap_err();
    assert!(e.0.contains("differ"), "{e}");
}

#[test]
fn save_and_load_round_trip_wrapped_and_unwrapped() {
    for pushes in [3, 11] {
        let mut r = Replay::new(2, 1, 5).unwrap();
        for m in 0..pushes {
            if m % 4 == 3 {
                r.push_abort(&[m as f32, 1.0], &[0.1], m).unwrap();
            } else {
                r.push_transition(&transition(Phase::Reset, m as f32, m % 3 == 0), m)
                    .unwrap();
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
    r.push_transition(&transition(Phase::Forward, 1.0, false), 0)
        .unwrap();
    let path = temp("bad");
    r.save(&path).unwrap();
    let good = std::fs::read(&path).unwrap();
    let load_err = |bytes: &[u8]| {
        std::fs::write(&path, bytes).unwrap();
        Replay::load(&path, 2, 1).unwrap_err().0
    };
    let mut flipped = good.clone();
    let last = flipped.len() - 3;
    flipped[last] ^= 0x40;
    assert!(load_err(&flipped).contains("corrupt"));
    assert!(load_err(&good[..good.len() - 5]).contains("truncated"));
    assert!(load_err(b"hello world, not a replay file").contains("not an lnt replay file"));
    let mut future = good.clone();
    future[8] = 9;
    assert!(load_err(&future).contains("format version 9"));
    std::fs::write(&path, &good).unwrap();
    let e = Replay::load(&path, 3, 1).unwrap_err().0;
    assert!(e.contains("expected 3 and 1"), "{e}");
    std::fs::remove_file(&path).unwrap();
    let e = Replay::load(&temp("missing"), 2, 1).unwrap_err().0;
    assert!(e.contains("cannot read"), "{e}");
}

#[test]
fn non_finite_or_misshapen_entries_are_refused() {
    let mut r = Replay::new(2, 1, 4).unwrap();
    let mut t = transition(Phase::Forward, 1.0, false);
    t.next_obs[1] = f32::NAN;
    assert!(r.push_transition(&t, 0).unwrap_err().0.contains("non-finite"));
    t.next_obs = vec![0.0];
    assert!(r.push_transition(&t, 0).unwrap_err().0.contains("differ"));
    assert!(r.push_abort(&[f32::INFINITY, 0.0], &[0.0], 0).is_err());
    assert_eq!((r.len(), r.added(), r.aborts()), (0, 0, 0));
}
