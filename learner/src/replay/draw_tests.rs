//! How each agent draws from the replay: its own entries, reward and mask, its own phase alone
//! when asked, uniformly.

use super::tests::{abort, record, refused, transition};
use super::*;
use lnt_seeding as seeding;

#[test]
fn an_agent_of_its_own_phase_draws_only_that_phase_through_the_ring() {
    let own = DrawRules {
        own_phase_only: true,
        ..DrawRules::default()
    };
    // Thirteen steps and four aborts through a ring of eight: the oldest are overwritten.
    let mut r = Replay::new(2, 1, 8).unwrap();
    for m in 0..13 {
        let phase = if m % 3 == 0 { Phase::Reset } else { Phase::Forward };
        r.push(&record(phase, m as f32, false, 0)).unwrap();
        if m % 4 == 0 {
            r.push(&abort([99.0, 0.0], 0.5, 0)).unwrap();
        }
    }
    let mut recounted = r.clone();
    recounted.recount();
    assert_eq!(recounted, r, "the counts kept through the ring are a recount's");
    let forward = (0..r.len())
        .filter(|&i| r.get(i).phase() == Phase::Forward)
        .count();
    assert!(0 < forward && forward < r.len());
    assert_eq!(r.eligible(SampleFor::Forward, own), forward);
    assert_eq!(r.eligible(SampleFor::Reset, own), r.len() - forward);
    let all = DrawRules::default();
    assert_eq!(r.eligible(SampleFor::Fall, own), r.eligible(SampleFor::Fall, all));
    let mut rng = seeding::rng(2, &["test"], 0);
    let mut b = Minibatch::new(256, 2, 1);
    r.sample_into(SampleFor::Forward, own, &mut b, &mut rng).unwrap();
    let markers: Vec<f32> = (0..256).map(|i| b.obs[2 * i]).collect();
    assert!(
        markers.iter().all(|&m| m == 99.0 || m % 3.0 != 0.0),
        "{markers:?}"
    );
    assert!(
        markers.contains(&99.0),
        "the forward agent keeps its abort records"
    );
    r.sample_into(SampleFor::Reset, own, &mut b, &mut rng).unwrap();
    assert!((0..256).all(|i| b.obs[2 * i] % 3.0 == 0.0 && b.obs[2 * i] != 99.0));
    r.sample_into(SampleFor::Reset, all, &mut b, &mut rng).unwrap();
    assert!(
        (0..256).any(|i| b.obs[2 * i] % 3.0 != 0.0),
        "without the rule it draws both"
    );

    let mut forward_only = Replay::new(2, 1, 4).unwrap();
    forward_only.push(&record(Phase::Forward, 1.0, false, 0)).unwrap();
    let e = forward_only
        .sample_into(SampleFor::Reset, own, &mut b, &mut rng)
        .unwrap_err();
    assert!(e.0.contains("no entries"), "{e}");
}

#[test]
fn each_agent_samples_its_own_entries_rewards_and_masks() {
    let mut r = Replay::new(2, 1, 100).unwrap();
    for m in 0..10 {
        r.push(&record(Phase::Forward, m as f32, m == 5, 0)).unwrap();
        r.push(&abort([99.0, 0.0], 0.5, 0)).unwrap();
        if m < 4 {
            r.push(&refused(Phase::Reset, [77.0, 0.0], 0.5, 0)).unwrap();
        }
    }
    assert_eq!(r.aborts(), 14);
    let eligible =
        [SampleFor::Forward, SampleFor::Reset, SampleFor::Fall].map(|a| r.eligible(a, DrawRules::default()));
    assert_eq!(eligible, [20, 14, 10]);
    let mut rng = seeding::rng(1, &["test"], 0);
    let mut b = Minibatch::new(256, 2, 1);
    // The fall agent learns from the executed steps alone.
    r.sample_into(
        SampleFor::Fall,
        DrawRules {
            stop_at_irreversible: true,
            ..DrawRules::default()
        },
        &mut b,
        &mut rng,
    )
    .unwrap();
    assert!(
        (0..256).all(|i| b.obs[2 * i] < 10.0),
        "the fall agent drew a refused action"
    );
    r.sample_into(SampleFor::Reset, DrawRules::default(), &mut b, &mut rng)
        .unwrap();
    holds_its_own_refusals(&b, 77.0, 99.0, |i, m| {
        assert_eq!(b.reward[i], 1.0 - m / 100.0);
        assert_eq!(b.bootstrap[i], 1.0);
    });
    r.sample_into(SampleFor::Forward, DrawRules::default(), &mut b, &mut rng)
        .unwrap();
    holds_its_own_refusals(&b, 99.0, 77.0, |i, m| {
        assert_eq!(b.reward[i], m / 100.0);
        assert_eq!(b.bootstrap[i], if m == 5.0 { 0.0 } else { 1.0 });
        assert_eq!(b.next_obs[2 * i], m + 0.5);
    });
}

/// Checks a minibatch of an agent whose refused actions are marked `own` (in the first
/// observation) and the other agent's `other`: none of the other's, some of its own, each a
/// zero-reward terminal; every executed entry is handed to `executed` with its marker.
fn holds_its_own_refusals(b: &Minibatch, own: f32, other: f32, executed: impl Fn(usize, f32)) {
    let mut saw_own = false;
    for i in 0..b.reward.len() {
        let m = b.obs[2 * i];
        assert!(m != other, "drew the other agent's refused action ({other})");
        if m == own {
            saw_own = true;
            assert_eq!(
                (b.reward[i], b.bootstrap[i]),
                (0.0, 0.0),
                "a zero-reward terminal"
            );
        } else {
            executed(i, m);
        }
    }
    assert!(saw_own, "drew none of its own refused actions ({own})");
}

#[test]
fn the_reset_agent_stops_at_irreversible_states_only_when_asked() {
    let mut r = Replay::new(2, 1, 100).unwrap();
    for m in 0..10 {
        let mut t = transition(Phase::Reset, m as f32, false);
        t.truth.irreversible = m >= 7;
        r.push(&TransitionRecord::executed(&t, 0)).unwrap();
    }
    let mut rng = seeding::rng(3, &["test"], 0);
    let mut b = Minibatch::new(256, 2, 1);
    for stop in [false, true] {
        let rules = DrawRules {
            stop_at_irreversible: stop,
            ..DrawRules::default()
        };
        r.sample_into(SampleFor::Reset, rules, &mut b, &mut rng).unwrap();
        for i in 0..256 {
            let fallen = b.obs[2 * i] >= 7.0;
            let expected = if stop && fallen { 0.0 } else { 1.0 };
            assert_eq!(b.bootstrap[i], expected, "stop {stop}, marker {}", b.obs[2 * i]);
        }
        // The forward agent's mask never reads the flag.
        r.sample_into(SampleFor::Forward, rules, &mut b, &mut rng)
            .unwrap();
        assert!(b.bootstrap.iter().all(|&m| m == 1.0));
    }
}

#[test]
fn sampling_is_uniform_and_refuses_an_empty_choice() {
    let mut r = Replay::new(2, 1, 8).unwrap();
    for m in 0..4 {
        r.push(&record(Phase::Forward, m as f32, false, 0)).unwrap();
    }
    r.push(&abort([99.0, 0.0], 0.5, 0)).unwrap();
    let mut rng = seeding::rng(2, &["test"], 0);
    let mut b = Minibatch::new(1000, 2, 1);
    let mut counts = [0usize; 4];
    for _ in 0..40 {
        r.sample_into(SampleFor::Reset, DrawRules::default(), &mut b, &mut rng)
            .unwrap();
        for i in 0..1000 {
            counts[b.obs[2 * i] as usize] += 1;
        }
    }
    for c in counts {
        assert!((c as f64 / 10_000.0 - 1.0).abs() < 0.04, "{counts:?}");
    }
    let mut only_aborts = Replay::new(2, 1, 4).unwrap();
    only_aborts.push(&abort([1.0, 1.0], 0.0, 0)).unwrap();
    let e = only_aborts
        .sample_into(SampleFor::Reset, DrawRules::default(), &mut b, &mut rng)
        .unwrap_err();
    assert!(e.0.contains("no entries"), "{e}");
    let e = r
        .sample_into(
            SampleFor::Forward,
            DrawRules::default(),
            &mut Minibatch::new(4, 3, 1),
            &mut rng,
        )
        .unwrap_err();
    assert!(e.0.contains("differ"), "{e}");
}
