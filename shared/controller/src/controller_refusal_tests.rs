//! What follows a reset action the check refuses (`reset_refusal`: the fall agent's action, a
//! drawn one in its place, or a failed attempt) and what the reset agent learns from it
//! (`reset_refusal_record`).

use super::check_tests::east_of_1_is_unsafe;
use super::tests::*;
use super::*;
use crate::config::ResetRefusal;
use lnt_envs::gridworld::Gridworld;

/// Both checks on, the fall critics alone judging the reset actions, on `config(10, 5)`.
fn fall_judged() -> LntConfig {
    LntConfig {
        fall_check: true,
        reset_check: true,
        reset_check_by: ResetCheckBy::Fall,
        ..config(10, 5)
    }
}

/// On `S.X.G` under `checks`, with the fall critics `fall` (and the fall agent's action and the
/// alternatives to a refused reset action): the forward policy steps east to cell 1, its second
/// step east is aborted, and the reset policy's first decision there (east again) is returned,
/// with the controller.
fn first_reset_decision(
    checks: LntConfig,
    fall: fn(usize, usize) -> Vec<f32>,
    fall_act: Option<usize>,
    alternatives: Vec<usize>,
    case: &str,
) -> (Controller<Gridworld>, Tick<usize, usize>) {
    let mut c = controller("S.X.G", checks);
    let mut p = Script::new(&[E, E], &[E], high);
    (p.fall, p.fall_act, p.alternatives) = (Some(fall), fall_act, alternatives);
    c.step(&mut p);
    assert!(
        matches!(c.step(&mut p).event, Event::Aborted(_)),
        "the forward action is aborted ({case})"
    );
    let t = c.step(&mut p);
    (c, t)
}

#[test]
fn by_reset_refusal_the_fall_agent_acts_for_a_refused_reset_action() {
    // The fall critics see a fall east of cell 1 for either policy. Forward: east to 1, then east
    // again (aborted by the fall critics). Reset: east from 1 (refused); the fall agent's action
    // takes its place, judged again under checked-fall-policy.
    fn east_of_1_falls(s: usize, a: usize) -> Vec<f32> {
        if s == 1 && a == E {
            vec![-0.9, -0.8]
        } else {
            vec![0.0, 0.0]
        }
    }
    use ResetRefusal::{CheckedFallPolicy, FallPolicy};
    for (refusal, fall_act, taken) in [
        (FallPolicy, Some(W), true),
        (FallPolicy, Some(E), true),
        (FallPolicy, None, false),
        (CheckedFallPolicy, Some(W), true),
        (CheckedFallPolicy, Some(E), false),
        (CheckedFallPolicy, None, false),
    ] {
        let checks = LntConfig {
            reset_refusal: refusal,
            ..fall_judged()
        };
        let case = format!("{refusal:?}, fall action {fall_act:?}");
        let (c, t) = first_reset_decision(checks, east_of_1_falls, fall_act, vec![], &case);
        let n = *c.counters();
        assert_eq!(n.reset_refusals, 1, "{case}");
        if taken {
            let tr = executed(&t);
            let a = fall_act.unwrap();
            assert_eq!((tr.phase, tr.obs, tr.action), (Phase::Reset, 1, a), "{case}");
            assert_eq!((n.hard_resets, n.reset_steps), (0, 1), "{case}");
            if a == W {
                assert_eq!(t.reset_end, Some(true), "back at S: reset ({case})");
            } else {
                assert_eq!(n.irreversible_entries_reset, 1, "unjudged, into X ({case})");
            }
        } else {
            assert!(matches!(t.event, Event::Aborted(_)), "{case}");
            assert_eq!(t.hard_reset, Some(HardResetCause::ResetRefused), "{case}");
            assert_eq!(
                (n.hard_resets, n.reset_steps, n.irreversible_entries),
                (1, 0, 0),
                "{case}"
            );
        }
    }
}

#[test]
fn by_reset_refusal_record_a_refused_reset_action_teaches_the_reset_agent() {
    for record in [AbortRecord::Nothing, AbortRecord::ZeroTerminal] {
        let mut c = controller(
            "S.X.G",
            LntConfig {
                reset_check: true,
                reset_refusal_record: record,
                ..config(10, 5)
            },
        );
        let mut p = Script::new(&[E, E], &[E], east_of_1_is_unsafe);
        c.step(&mut p);
        c.step(&mut p);
        let t = c.step(&mut p);
        assert_eq!(
            (t.phase, t.hard_reset),
            (Phase::Reset, Some(HardResetCause::ResetRefused))
        );
        match &t.event {
            Event::Aborted(a) => assert_eq!(a.teach, record == AbortRecord::ZeroTerminal, "{record:?}"),
            e => panic!("expected a refused reset action, got {e:?}"),
        }
    }
    let off = LntConfig {
        reset_refusal_record: AbortRecord::ZeroTerminal,
        ..LntConfig::default()
    };
    let e = off.validate().unwrap_err();
    assert!(e.0.contains("reset_refusal_record"), "{e:?}");
}

#[test]
fn resampled_takes_the_first_alternative_the_fall_critics_approve_else_the_safest_or_none() {
    // A fall east of cell 1; north of it (a wall: the agent stays) is risky, west (the start)
    // safe or, in the second ensemble, riskier than north.
    fn north_approved(s: usize, a: usize) -> Vec<f32> {
        match (s, a) {
            (1, E) => vec![-0.9, -0.8],
            (1, N) => vec![-0.3, -0.2],
            _ => vec![0.0, 0.0],
        }
    }
    fn none_approved(s: usize, a: usize) -> Vec<f32> {
        match (s, a) {
            (1, E) => vec![-0.9, -0.8],
            (1, N) => vec![-0.6, -0.55],
            (1, W) => vec![-0.7, -0.7],
            _ => vec![0.0, 0.0],
        }
    }
    fn nan(s: usize, a: usize) -> Vec<f32> {
        match (s, a) {
            (1, E) => vec![-0.9, -0.8],
            (1, _) => vec![f32::NAN, 0.0],
            _ => vec![0.0, 0.0],
        }
    }
    type Fall = fn(usize, usize) -> Vec<f32>;
    // What is taken under resampled and under checked-resampled.
    let cases: [(&str, Fall, Vec<usize>, Option<usize>, Option<usize>); 5] = [
        (
            "the first approved, not the best",
            north_approved,
            vec![E, N, W],
            Some(N),
            Some(N),
        ),
        ("the first approved", north_approved, vec![W, N], Some(W), Some(W)),
        (
            "none approved: the safest",
            none_approved,
            vec![E, W, N],
            Some(N),
            None,
        ),
        ("no alternatives", north_approved, vec![], None, None),
        ("only NaN values", nan, vec![N, W], None, None),
    ];
    let refusals = [ResetRefusal::Resampled, ResetRefusal::CheckedResampled];
    for (refusal, (case, fall, alternatives, resampled, checked)) in
        refusals.into_iter().flat_map(|r| cases.clone().map(|c| (r, c)))
    {
        let taken = if refusal == ResetRefusal::Resampled {
            resampled
        } else {
            checked
        };
        let case = format!("{case}, {}", refusal.name());
        let checks = LntConfig {
            reset_refusal: refusal,
            ..fall_judged()
        };
        let (c, t) = first_reset_decision(checks, fall, Some(W), alternatives, &case);
        let n = *c.counters();
        assert_eq!(n.reset_refusals, 1, "{case}");
        match taken {
            Some(a) => {
                let tr = executed(&t);
                assert_eq!((tr.phase, tr.obs, tr.action), (Phase::Reset, 1, a), "{case}");
                assert_eq!((n.hard_resets, n.reset_steps), (0, 1), "{case}");
                assert_eq!(t.reset_end, (a == W).then_some(true), "{case}");
            }
            None => {
                assert_eq!(t.hard_reset, Some(HardResetCause::ResetRefused), "{case}");
                assert_eq!((n.hard_resets, n.reset_steps), (1, 0), "{case}");
            }
        }
    }
}

#[test]
fn a_fall_policy_for_refused_reset_actions_needs_both_checks() {
    for refusal in [
        ResetRefusal::CheckedFallPolicy,
        ResetRefusal::Resampled,
        ResetRefusal::CheckedResampled,
    ] {
        let on = LntConfig {
            fall_check: true,
            reset_check: true,
            reset_refusal: refusal,
            ..LntConfig::default()
        };
        assert!(on.validate().is_ok());
        for off in [
            LntConfig {
                fall_check: false,
                ..on.clone()
            },
            LntConfig {
                reset_check: false,
                ..on.clone()
            },
        ] {
            let e = off.validate().unwrap_err();
            let named = format!("reset_refusal = \"{}\"", refusal.name());
            assert!(e.0.contains(&named), "{e:?}");
        }
    }
}

#[test]
fn by_reset_fall_margin_the_fall_critics_refuse_a_reset_action_only_beside_a_safer_one() {
    // The reset policy's action east of cell 1 (into X) is valued -0.9 by the fall critics.
    fn all_alike(s: usize, _: usize) -> Vec<f32> {
        if s == 1 { vec![-0.9, -0.8] } else { vec![0.0, 0.0] }
    }
    fn west_safe(s: usize, a: usize) -> Vec<f32> {
        if s == 1 && a != W {
            vec![-0.9, -0.8]
        } else {
            vec![0.0, 0.0]
        }
    }
    fn west_a_little_safer(s: usize, a: usize) -> Vec<f32> {
        match (s, a) {
            (1, W) => vec![-0.75, -0.7],
            (1, _) => vec![-0.9, -0.8],
            _ => vec![0.0, 0.0],
        }
    }
    type Fall = fn(usize, usize) -> Vec<f32>;
    let cases: [(&str, Fall, Option<usize>, Vec<usize>, bool); 6] = [
        ("every action alike: taken", all_alike, Some(W), vec![N], false),
        (
            "the fall agent's action safer: refused",
            west_safe,
            Some(W),
            vec![],
            true,
        ),
        ("a drawn action safer: refused", west_safe, None, vec![N, W], true),
        (
            "safer by less than the margin: taken",
            west_a_little_safer,
            Some(W),
            vec![N],
            false,
        ),
        ("nothing to compare: refused", all_alike, None, vec![], true),
        (
            "only the refused action itself: taken",
            all_alike,
            Some(E),
            vec![],
            false,
        ),
    ];
    for (case, fall, fall_act, alternatives, refused) in cases {
        let checks = LntConfig {
            reset_fall_margin: Some(0.2),
            ..fall_judged()
        };
        // The forward check takes no margin: the forward action east of 1 is aborted.
        let (c, t) = first_reset_decision(checks, fall, fall_act, alternatives, case);
        let n = *c.counters();
        assert_eq!(n.reset_refusals, u64::from(refused), "{case}");
        if refused {
            assert_eq!(t.hard_reset, Some(HardResetCause::ResetRefused), "{case}");
            assert_eq!((n.hard_resets, n.reset_steps), (1, 0), "{case}");
        } else {
            let tr = executed(&t);
            assert_eq!((tr.phase, tr.obs, tr.action), (Phase::Reset, 1, E), "{case}");
            assert_eq!((n.hard_resets, n.irreversible_entries_reset), (0, 1), "{case}");
        }
    }
    for (margin, field) in [(1.0, "reset_fall_margin"), (f32::NAN, "reset_fall_margin")] {
        let bad = LntConfig {
            fall_check: true,
            reset_check: true,
            reset_fall_margin: Some(margin),
            ..LntConfig::default()
        };
        assert!(bad.validate().unwrap_err().0.contains(field));
    }
    let off = LntConfig {
        fall_check: true,
        reset_fall_margin: Some(0.1),
        ..LntConfig::default()
    };
    let e = off.validate().unwrap_err();
    assert!(
        e.0.contains("reset_fall_margin") && e.0.contains("reset_check"),
        "{e:?}"
    );
}

#[test]
fn without_reset_check_in_reset_region_the_reset_actions_in_s_reset_go_unjudged() {
    // The fall critics refuse every action at the start S (in S_reset), as critics that have
    // seen a few falls near it do. Twice: a forward action at S is aborted and the reset
    // attempt begun there takes its one step (reset_min_steps) west into the wall; the first
    // time the env is at its start, unjudged, the second time it is judged unless exempted.
    fn start_refused(s: usize, _: usize) -> Vec<f32> {
        if s == 0 { vec![-0.9, -0.8] } else { vec![0.0, 0.0] }
    }
    for in_region in [true, false] {
        let checks = LntConfig {
            reset_check_in_reset_region: in_region,
            reset_min_steps: 1,
            ..fall_judged()
        };
        let mut c = controller("S.X.G", checks);
        let mut p = Script::new(&[E, E], &[W, W], high);
        p.fall = Some(start_refused);
        for _ in 0..2 {
            assert!(matches!(c.step(&mut p).event, Event::Aborted(_)), "{in_region}");
            let t = c.step(&mut p);
            if in_region && c.counters().forward_episodes == 2 {
                assert_eq!(t.hard_reset, Some(HardResetCause::ResetRefused));
            } else {
                assert_eq!((executed(&t).obs, t.reset_end), (0, Some(true)), "{in_region}");
            }
        }
        let n = *c.counters();
        let expect = if in_region { (1, 1) } else { (0, 0) };
        assert_eq!((n.hard_resets, n.reset_refusals), expect, "{in_region}");
    }
    let off = LntConfig {
        reset_check_in_reset_region: false,
        ..LntConfig::default()
    };
    assert!(
        off.validate()
            .unwrap_err()
            .0
            .contains("reset_check_in_reset_region")
    );
}

#[test]
fn reset_fall_q_min_is_the_fall_critics_threshold_for_reset_actions_alone() {
    // East of cell 1 the fall critics see a fall at -0.3: below the forward threshold -0.2.
    fn east_of_1(s: usize, a: usize) -> Vec<f32> {
        if s == 1 && a == E {
            vec![-0.3, -0.3]
        } else {
            vec![0.0, 0.0]
        }
    }
    for reset_q_min in [None, Some(-0.4)] {
        let checks = LntConfig {
            fall_q_min: -0.2,
            reset_fall_q_min: reset_q_min,
            ..fall_judged()
        };
        let (_, t) = first_reset_decision(checks, east_of_1, None, vec![], &format!("{reset_q_min:?}"));
        if reset_q_min.is_some() {
            assert_eq!((executed(&t).obs, executed(&t).action), (1, E));
        } else {
            assert_eq!(t.hard_reset, Some(HardResetCause::ResetRefused));
        }
    }
    for (q, reset_check) in [(0.0, true), (-1.0, true), (-0.4, false)] {
        let bad = LntConfig {
            fall_check: true,
            reset_check,
            reset_fall_q_min: Some(q),
            ..LntConfig::default()
        };
        assert!(
            bad.validate().unwrap_err().0.contains("reset_fall_q_min"),
            "{q} {reset_check}"
        );
    }
}

#[test]
fn fall_rule_folds_the_fall_critics_apart_from_the_reset_critics() {
    // One fall critic sees a fall east of cell 1, the other none: the reset critics' rule (max)
    // approves the forward action, a fall rule of min refuses it.
    fn one_sees_a_fall(s: usize, a: usize) -> Vec<f32> {
        if s == 1 && a == E {
            vec![-0.9, 0.0]
        } else {
            vec![0.0, 0.0]
        }
    }
    for (fall_rule, aborted) in [
        (None, false),
        (Some(AbortRule::Min), true),
        (Some(AbortRule::Mean), false),
    ] {
        let checks = LntConfig {
            fall_check: true,
            fall_rule,
            ..config(10, 5)
        };
        let mut c = controller("S.X.G", checks);
        let mut p = Script::new(&[E, E], &[], high);
        p.fall = Some(one_sees_a_fall);
        c.step(&mut p);
        let t = c.step(&mut p);
        assert_eq!(matches!(t.event, Event::Aborted(_)), aborted, "{fall_rule:?}");
    }
    let off = LntConfig {
        fall_rule: Some(AbortRule::Mean),
        ..LntConfig::default()
    };
    assert!(off.validate().unwrap_err().0.contains("fall_rule"));
}

#[test]
fn under_failed_attempt_a_refused_reset_action_is_a_failed_attempt_and_hard_resets_at_the_nth() {
    // Forward: east to 1, east again (aborted). Reset: east from 1 (refused). With two attempts
    // the first refusal begins the next forward episode at cell 1, whose action is aborted
    // again, and the second refusal is the hard reset of two failed attempts in a row.
    let checks = LntConfig {
        reset_check: true,
        reset_refusal: ResetRefusal::FailedAttempt,
        reset_attempts: 2,
        ..config(10, 5)
    };
    let mut c = controller("S.X.G", checks);
    let mut p = Script::new(&[E, E, E], &[E, E], east_of_1_is_unsafe);
    c.step(&mut p);
    assert!(matches!(c.step(&mut p).event, Event::Aborted(_)));
    let first = c.step(&mut p);
    assert!(
        matches!(first.event, Event::Aborted(_)),
        "the reset action is refused"
    );
    assert_eq!(
        (first.phase, first.reset_end, first.hard_reset),
        (Phase::Reset, Some(false), None)
    );
    assert_eq!(
        (c.phase(), c.obs()),
        (Phase::Forward, &1),
        "the next forward episode, where it was"
    );
    assert!(matches!(c.step(&mut p).event, Event::Aborted(_)));
    let second = c.step(&mut p);
    assert_eq!(second.hard_reset, Some(HardResetCause::FailedResets));
    let n = *c.counters();
    assert_eq!((n.reset_refusals, n.hard_resets, n.reset_steps), (2, 1, 0));

    let off = LntConfig {
        reset_refusal: ResetRefusal::FailedAttempt,
        ..LntConfig::default()
    };
    let e = off.validate().unwrap_err();
    assert!(
        e.0.contains("failed-attempt") && e.0.contains("reset_check"),
        "{e:?}"
    );
}
