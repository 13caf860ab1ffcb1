//! The controller's modes (the status quo, forward-only, reset-only), its counterfactual count,
//! broken simulations, refused configurations and who made an irreversible entry; the checks of
//! reset actions and the fall critics' check are in `controller_check_tests.rs`, what follows a
//! refused reset action in `controller_refusal_tests.rs`.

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
