//! The controller's modes (the status quo, forward-only, reset-only), its counterfactual count,
//! broken simulations, refused configurations, who made an irreversible entry, the check of
//! reset actions (`reset_check`) and the fall critics' check (`fall_check`).

use super::tests::*;
use super::*;
use lnt_envs::env::{Reset, Space, Step};
use lnt_envs::grid_layout::GridLayout;
use lnt_envs::gridworld::Gridworld;

#[test]
fn status_quo_hard_resets_after_every_forward_episode() {
    let mut c = controller(
        "S..G",
        LntConfig {
            mode: Mode::StatusQuo,
            ..config(2, 5)
        },
    );
    let mut p = Script::new(&[E, E, E, E], &[], high);
    c.step(&mut p);
    let t = c.step(&mut p);
    assert_eq!(t.hard_reset, Some(HardResetCause::Episodic));
    assert_eq!(*c.obs(), 0);
    c.step(&mut p);
    c.step(&mut p);
    let n = c.counters();
    assert_eq!(
        (
            n.hard_resets,
            n.status_quo_hard_resets,
            n.reset_attempts,
            n.reset_steps
        ),
        (2, 2, 0, 0)
    );
    assert_eq!(p.q_queries, 0, "the episodic learner has no aborts");
}

#[test]
fn forward_only_never_resets() {
    let mut c = controller(
        "SX.G",
        LntConfig {
            mode: Mode::ForwardOnly,
            ..config(2, 5)
        },
    );
    let mut p = Script::new(&[E; 6], &[], high);
    for _ in 0..6 {
        let t = c.step(&mut p);
        assert!(t.hard_reset.is_none() && t.reset_end.is_none());
    }
    let n = c.counters();
    assert_eq!(
        (
            n.forward_episodes,
            n.hard_resets,
            n.reset_steps,
            n.irreversible_entries
        ),
        (3, 0, 0, 1)
    );
    assert_eq!(n.status_quo_hard_resets, 3);
    assert_eq!(p.q_queries, 0);
}

#[test]
fn reset_only_runs_reset_episodes_each_ended_by_a_hard_reset() {
    let mut c = controller(
        "S..G",
        LntConfig {
            mode: Mode::ResetOnly,
            ..config(2, 3)
        },
    );
    assert_eq!(c.phase(), Phase::Reset);
    let mut p = Script::new(&[], &[E, W, E, E, E], high);
    c.step(&mut p);
    let t = c.step(&mut p);
    assert_eq!(
        (t.reset_end, t.hard_reset),
        (Some(true), Some(HardResetCause::Episodic)),
        "back in S_reset"
    );
    assert_eq!((c.phase(), *c.obs()), (Phase::Reset, 0));
    for _ in 0..2 {
        assert!(c.step(&mut p).hard_reset.is_none());
    }
    let t = c.step(&mut p);
    assert_eq!(
        (t.reset_end, t.hard_reset),
        (Some(false), Some(HardResetCause::Episodic)),
        "T_r steps"
    );
    let n = c.counters();
    assert_eq!(
        (
            n.reset_attempts,
            n.reset_successes,
            n.hard_resets,
            n.reset_steps,
            n.forward_steps
        ),
        (3, 1, 2, 5, 0)
    );
    assert_eq!(p.q_queries, 0, "nothing to abort");
}

#[test]
fn status_quo_counterfactual_counts_forward_experience_not_aborted_episodes() {
    // Each forward episode is one step and then an abort; T_f = 3 steps make one episodic reset.
    fn q(s: usize, _: usize) -> Vec<f32> {
        if s == 1 { vec![0.0] } else { vec![1.0] }
    }
    let mut c = controller("S...G", config(3, 5));
    let mut p = Script::new(&[E, E, E, E, E, E], &[W, W, W], q);
    for _ in 0..9 {
        c.step(&mut p); // E, abort, W: three times
    }
    let n = c.counters();
    assert_eq!((n.forward_steps, n.early_aborts, n.forward_episodes), (3, 3, 3));
    assert_eq!(n.status_quo_hard_resets, 1);
}

/// A gridworld whose simulation "breaks" on one given step, as a physics env may.
struct Breaking {
    inner: Gridworld,
    steps: usize,
    break_at: usize,
}

impl Env for Breaking {
    type Obs = usize;
    type Action = usize;
    fn observation_space(&self) -> &Space {
        self.inner.observation_space()
    }
    fn action_space(&self) -> &Space {
        self.inner.action_space()
    }
    fn reset(&mut self, seed: Option<u64>) -> Reset<usize> {
        self.inner.reset(seed)
    }
    fn step(&mut self, action: &usize) -> Step<usize> {
        self.steps += 1;
        let mut s = self.inner.step(action);
        s.truth.needs_hard_reset = self.steps == self.break_at;
        s
    }
}

#[test]
fn a_broken_simulation_forces_a_hard_reset_in_either_phase() {
    for (break_at, phase) in [(2, Phase::Forward), (4, Phase::Reset)] {
        let env = Breaking {
            inner: Gridworld::new(GridLayout::parse("S....G").unwrap()),
            steps: 0,
            break_at,
        };
        let mut c = Controller::new(config(3, 5), env, 0).unwrap();
        let mut p = Script::new(&[E, E, E], &[S, S], high);
        let mut forced = None;
        for _ in 0..break_at {
            let t = c.step(&mut p);
            if let Some(cause) = t.hard_reset {
                forced = Some((t.phase, cause, executed(&t).truncated));
            }
        }
        assert_eq!(forced, Some((phase, HardResetCause::EnvBroken, true)));
        assert_eq!(
            (c.counters().hard_resets, c.counters().forced_hard_resets),
            (1, 1)
        );
        assert_eq!((*c.obs(), c.phase()), (0, Phase::Forward));
    }
}

#[test]
fn bad_config_is_refused_by_name() {
    let env = Gridworld::new(GridLayout::parse("S.G").unwrap());
    let e = Controller::new(config(0, 5), env, 0).err().unwrap();
    assert!(e.0.contains("forward_steps"), "{e}");
}

#[test]
fn irreversible_entries_are_told_apart_by_the_policy_that_made_them() {
    let mut c = controller("S.X.G", config(1, 2));
    let mut p = Script::new(&[E], &[E, W], high);
    c.step(&mut p);
    assert_eq!(
        c.phase(),
        Phase::Reset,
        "T_f = 1 ends the forward episode in cell 1"
    );
    let t = c.step(&mut p);
    assert!(executed(&t).truth.irreversible, "the reset policy walked into X");
    let n = c.counters();
    assert_eq!((n.irreversible_entries, n.irreversible_entries_reset), (1, 1));
}

/// Moving east from cell 1 would enter X; the ensemble says so for either policy's action.
fn east_of_1_is_unsafe(s: usize, a: usize) -> Vec<f32> {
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
                    assert!(
                        !a.teach_forward,
                        "a refused reset action teaches the forward agent nothing"
                    );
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
    let mut c = controller("S.X.G", config);
    let mut p = Script::new(&[E, E], &[reset], east_of_1_is_unsafe);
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
    let mut c = controller("S.X.G", fall);
    // Forward east to 1, east again (refused by the fall critics alone), then the reset policy's
    // east (refused too: a hard reset at once).
    let mut p = Script::new(&[E, E], &[E], high);
    p.fall = Some(fall_east_of_1);
    for _ in 0..3 {
        c.step(&mut p);
    }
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
        let mut c = controller("S.X.G", checks);
        // Forward east to 1, east again (refused by the reset critics: forward actions are
        // judged by both ensembles either way), then the reset policy's east from 1, which the
        // reset critics value below Q_min and the fall critics as safe.
        let mut p = Script::new(&[E, E], &[E], east_of_1_is_unsafe);
        p.fall = Some(no_falls);
        for _ in 0..3 {
            c.step(&mut p);
        }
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
