//! The checks beyond the paper's: the check of reset actions (`reset_check`, its grace steps and
//! `reset_check_by`) and the fall critics' check (`fall_check`), and their refused settings.

use super::tests::*;
use super::*;
use lnt_envs::gridworld::Gridworld;

/// Moving east from cell 1 would enter X; the ensemble says so for either policy's action.
pub(super) fn east_of_1_is_unsafe(s: usize, a: usize) -> Vec<f32> {
    if s == 1 && a == E {
        vec![0.1, 0.3]
    } else {
        vec![0.9, 0.8]
    }
}

#[test]
fn with_the_reset_check_a_refused_reset_action_ends_the_attempt_in_a_hard_reset() {
    for reset_check in [true, false] {
        let mut c = controller(
            "S.X.G",
            LntConfig {
                reset_check,
                ..config(10, 5)
            },
        );
        // Forward: east to cell 1, then east again (aborted). Reset: east, into X.
        let mut p = Script::new(&[E, E], &[E], east_of_1_is_unsafe);
        c.step(&mut p);
        let t = c.step(&mut p);
        assert!(matches!(t.event, Event::Aborted(_)));
        assert_eq!(c.phase(), Phase::Reset);
        let t = c.step(&mut p);
        let n = *c.counters();
        if reset_check {
            assert_eq!(t.phase, Phase::Reset);
            match &t.event {
                Event::Aborted(a) => {
                    assert_eq!((a.obs, a.action), (1, E));
                    assert!((a.q - 0.3).abs() < 1e-6, "max rule folds to 0.3");
                    assert!(!a.teach, "by default a refused reset action teaches no agent");
                }
                e => panic!("expected a refused reset action, got {e:?}"),
            }
            assert_eq!(
                (t.reset_end, t.hard_reset),
                (Some(false), Some(HardResetCause::ResetRefused))
            );
            assert_eq!(
                c.env().position(),
                0,
                "the refused action was never executed; the env was hard reset"
            );
            assert_eq!(c.phase(), Phase::Forward);
            assert_eq!((n.reset_refusals, n.hard_resets, n.reset_steps), (1, 1, 0));
            assert_eq!(
                (n.reset_attempts, n.reset_attempts_ended, n.reset_successes),
                (1, 1, 0)
            );
            assert_eq!(n.irreversible_entries, 0);
        } else {
            let tr = executed(&t);
            assert_eq!(
                (tr.phase, tr.next_obs, tr.truth.irreversible),
                (Phase::Reset, 2, true)
            );
            assert_eq!((n.reset_refusals, n.hard_resets, n.reset_steps), (0, 0, 1));
            assert_eq!((n.irreversible_entries, n.irreversible_entries_reset), (1, 1));
        }
    }
}

/// Runs three decisions of the scripted policies (forward east, forward east, reset `reset`)
/// under `config` on `S.X.G`, returning the controller and the policies.
fn three_steps(config: LntConfig, reset: usize) -> (Controller<Gridworld>, Script) {
    three_steps_judged(config, reset, east_of_1_is_unsafe, None)
}

/// [`three_steps`] with the reset critics' values `q` and the fall critics' `fall`.
fn three_steps_judged(
    config: LntConfig,
    reset: usize,
    q: fn(usize, usize) -> Vec<f32>,
    fall: Option<fn(usize, usize) -> Vec<f32>>,
) -> (Controller<Gridworld>, Script) {
    let mut c = controller("S.X.G", config);
    let mut p = Script::new(&[E, E], &[reset], q);
    p.fall = fall;
    for _ in 0..3 {
        c.step(&mut p);
    }
    (c, p)
}

#[test]
fn the_reset_check_waits_for_the_grace_steps_and_approves_good_reset_actions() {
    // Within the grace steps nothing is checked: the forward policy's east from 1 is taken too,
    // and the reset policy's east from X is not refused.
    let grace = LntConfig {
        reset_check: true,
        abort_grace_steps: 100,
        ..config(2, 1)
    };
    let (c, p) = three_steps(grace, E);
    assert_eq!(p.q_queries, 0);
    assert_eq!(c.counters().reset_refusals, 0);
    // Past the forward check's grace but within the reset check's own, only forward actions are
    // judged: the forward policy's east from 1 is refused, the reset policy's east is taken.
    let later = LntConfig {
        reset_check: true,
        reset_check_grace_steps: 100,
        ..config(10, 5)
    };
    let (c, p) = three_steps(later, E);
    let n = *c.counters();
    assert_eq!(
        (n.early_aborts, n.reset_refusals, n.irreversible_entries_reset),
        (1, 0, 1)
    );
    assert_eq!(
        p.q_queries, 2,
        "the two forward actions were judged, the reset action not"
    );
    // Armed, an approved reset action is executed: west from 1 reaches the start.
    let armed = LntConfig {
        reset_check: true,
        ..config(10, 5)
    };
    let (c, p) = three_steps(armed, W);
    let n = *c.counters();
    assert_eq!(
        (n.reset_refusals, n.reset_successes, n.hard_resets, n.reset_steps),
        (0, 1, 0, 1)
    );
    assert_eq!(
        p.q_queries, 3,
        "two forward actions and one reset action were judged"
    );
}

/// The fall critics' view of `S.X.G`: east from cell 1 falls into X at once.
fn fall_east_of_1(s: usize, a: usize) -> Vec<f32> {
    if s == 1 && a == E {
        vec![-0.95, -0.9]
    } else {
        vec![-0.1, 0.0]
    }
}

#[test]
fn the_fall_check_refuses_what_the_reset_critics_approve_and_needs_no_arming() {
    for fall_check in [true, false] {
        let mut c = controller(
            "S.X.G",
            LntConfig {
                fall_check,
                fall_q_min: -0.5,
                ..config(10, 5)
            },
        );
        // The reset critics approve everything and are not even armed.
        let mut p = Script::new(&[E, E], &[], high);
        (p.fall, p.armed) = (Some(fall_east_of_1 as fn(usize, usize) -> Vec<f32>), false);
        c.step(&mut p);
        let t = c.step(&mut p);
        let n = *c.counters();
        if fall_check {
            assert!(matches!(t.event, Event::Aborted(_)), "east from 1 is refused");
            assert_eq!(
                (n.early_aborts, n.fall_refusals, n.irreversible_entries),
                (1, 1, 0)
            );
            assert_eq!(c.phase(), Phase::Reset);
            assert_eq!(p.fall_queries, 2, "both forward actions were judged");
        } else {
            assert!(executed(&t).truth.irreversible, "unchecked, east from 1 enters X");
            assert_eq!(
                (n.early_aborts, n.fall_refusals, p.q_queries, p.fall_queries),
                (0, 0, 0, 0)
            );
        }
    }
}

#[test]
fn with_the_reset_check_the_fall_critics_judge_reset_actions_too() {
    let fall = LntConfig {
        fall_check: true,
        reset_check: true,
        ..config(10, 5)
    };
    // Forward east to 1, east again (refused by the fall critics alone), then the reset policy's
    // east (refused too: a hard reset at once).
    let (c, _) = three_steps_judged(fall, E, high, Some(fall_east_of_1));
    let n = *c.counters();
    assert_eq!(
        (n.early_aborts, n.reset_refusals, n.fall_refusals, n.hard_resets),
        (1, 1, 2, 1)
    );
    assert_eq!((n.irreversible_entries, c.env().position()), (0, 0));
    // The reset critics refuse first: the fall critics are not asked.
    let mut c = controller(
        "S.X.G",
        LntConfig {
            fall_check: true,
            ..config(10, 5)
        },
    );
    let mut p = Script::new(&[E, E], &[], east_of_1_is_unsafe);
    p.fall = Some(fall_east_of_1);
    c.step(&mut p);
    c.step(&mut p);
    assert_eq!((c.counters().early_aborts, c.counters().fall_refusals), (1, 0));
    assert_eq!(
        p.fall_queries, 1,
        "only the approved first action went on to the fall critics"
    );
}

#[test]
fn with_reset_check_by_fall_the_fall_critics_alone_judge_reset_actions() {
    fn no_falls(_: usize, _: usize) -> Vec<f32> {
        vec![0.0, 0.0]
    }
    for by in [ResetCheckBy::Both, ResetCheckBy::Fall] {
        let checks = LntConfig {
            fall_check: true,
            reset_check: true,
            reset_check_by: by,
            ..config(10, 5)
        };
        // Forward east to 1, east again (refused by the reset critics: forward actions are
        // judged by both ensembles either way), then the reset policy's east from 1, which the
        // reset critics value below Q_min and the fall critics as safe.
        let (c, _) = three_steps_judged(checks, E, east_of_1_is_unsafe, Some(no_falls));
        let n = *c.counters();
        let reset_judged = (n.reset_refusals, n.hard_resets, n.irreversible_entries_reset);
        match by {
            ResetCheckBy::Both => assert_eq!(reset_judged, (1, 1, 0), "the reset critics refuse it"),
            ResetCheckBy::Fall => assert_eq!(reset_judged, (0, 0, 1), "taken, it enters X"),
        }
        assert_eq!((n.early_aborts, n.fall_refusals), (1, 0));
    }
    let without_falls = LntConfig {
        reset_check: true,
        reset_check_by: ResetCheckBy::Fall,
        ..LntConfig::default()
    };
    let e = without_falls.validate().unwrap_err();
    assert!(
        e.0.contains("reset_check_by") && e.0.contains("fall_check = true"),
        "{e:?}"
    );
}

#[test]
fn a_fall_threshold_outside_the_fall_values_is_refused() {
    for fall_q_min in [0.0, -1.0, 0.5, f32::NAN] {
        let c = LntConfig {
            fall_check: true,
            fall_q_min,
            ..LntConfig::default()
        };
        let e = c.validate().unwrap_err();
        assert!(e.0.contains("fall_q_min must lie"), "{e:?}");
    }
}

#[test]
fn settings_of_a_check_that_is_off_are_refused() {
    let grace = LntConfig {
        reset_check_grace_steps: 20_000,
        ..LntConfig::default()
    };
    let e = grace.validate().unwrap_err();
    assert!(
        e.0.contains("reset_check_grace_steps 20000") && e.0.contains("off"),
        "{e:?}"
    );
    assert!(
        LntConfig {
            reset_check: true,
            ..grace
        }
        .validate()
        .is_ok()
    );
    for fall in [
        LntConfig {
            fall_q_min: -0.3,
            ..LntConfig::default()
        },
        LntConfig {
            fall_critics: 5,
            ..LntConfig::default()
        },
    ] {
        let e = fall.validate().unwrap_err();
        assert!(e.0.contains("fall check, which is off"), "{e:?}");
        assert!(
            LntConfig {
                fall_check: true,
                ..fall
            }
            .validate()
            .is_ok()
        );
    }
}

#[test]
fn no_reset_action_is_judged_before_the_first_step_after_a_hard_reset() {
    // Every action from the start falls, say the fall critics. The forward action there is
    // refused; the reset attempt then takes one step from the start (reset_min_steps 1), which
    // the reset check leaves alone: refused, it would hard reset the env to the same start.
    fn all_fall_at_0(s: usize, _: usize) -> Vec<f32> {
        if s == 0 { vec![-0.9, -0.9] } else { vec![0.0, 0.0] }
    }
    let c = LntConfig {
        fall_check: true,
        reset_check: true,
        reset_min_steps: 1,
        ..config(10, 5)
    };
    let mut c = controller("S.X.G", c);
    let mut p = Script::new(&[E], &[E], high);
    p.fall = Some(all_fall_at_0 as fn(usize, usize) -> Vec<f32>);
    let t = c.step(&mut p);
    assert!(matches!(t.event, Event::Aborted(_)));
    let t = c.step(&mut p);
    assert_eq!(
        executed(&t).next_obs,
        1,
        "the reset action from the start was taken"
    );
    let n = *c.counters();
    assert_eq!((n.fall_refusals, n.reset_refusals, n.hard_resets), (1, 0, 0));
}
