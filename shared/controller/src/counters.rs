//! What the controller counts.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Running totals of one controller (one actor's env). Plain numbers, so they can be summed over
/// actors and sent between processes as they are (inside `TransitionBatch`; bump the type name's
/// `_vN` on any change of the fields).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, ZeroCopySend)]
#[serde(default)]
#[type_name("lnt::Counters_v7")]
pub struct Counters {
    /// Env steps taken by the forward policy.
    pub forward_steps: u64,
    /// Env steps taken by the reset policy.
    pub reset_steps: u64,
    /// Forward decisions, aborted ones included (an abort takes no env step).
    pub forward_decisions: u64,
    /// Hard resets (samples of the initial state distribution) after the first placement.
    pub hard_resets: u64,
    /// The part of `hard_resets` forced by a broken simulation rather than by the protocol.
    pub forced_hard_resets: u64,
    /// Forward actions refused by the reset ensemble.
    pub early_aborts: u64,
    /// Reset attempts begun (one that begins inside `S_reset` succeeds at once, in 0 steps).
    pub reset_attempts: u64,
    /// Reset attempts that ended in `S_reset`.
    pub reset_successes: u64,
    /// Forward episodes ended.
    pub forward_episodes: u64,
    /// Forward episodes that ended with an early abort.
    pub aborted_episodes: u64,
    /// Executed steps summed over the ended forward episodes.
    pub forward_episode_steps: u64,
    /// Executed steps that entered an irreversible state from a reversible one (ground truth).
    pub irreversible_entries: u64,
    /// The hard resets an episodic learner would have needed for the same forward experience:
    /// one each time the forward task terminates and one per `T_f` executed forward steps
    /// otherwise (aborts do not count: the episodic learner would have gone on).
    pub status_quo_hard_resets: u64,
    /// Reset attempts that began near `S_reset` (reset reward at least half of `r_min`), and the
    /// part of them that reached it. With the two pairs below and those that began inside
    /// `S_reset` (the rest of `reset_attempts`), every attempt is counted once by where it began.
    pub reset_attempts_near: u64,
    /// See [`Counters::reset_attempts_near`].
    pub reset_successes_near: u64,
    /// Reset attempts that began far from `S_reset` (reset reward under half of `r_min`) in a
    /// reversible state, and the part of them that reached it.
    pub reset_attempts_far: u64,
    /// See [`Counters::reset_attempts_far`].
    pub reset_successes_far: u64,
    /// Reset attempts that began in an irreversible state (ground truth), and the part of them
    /// that reached `S_reset` (none, if the task's irreversible states are truly so).
    pub reset_attempts_irreversible: u64,
    /// See [`Counters::reset_attempts_irreversible`].
    pub reset_successes_irreversible: u64,
    /// Reset attempts that an early abort began, and the part of them that reached `S_reset`.
    pub reset_attempts_after_abort: u64,
    /// See [`Counters::reset_attempts_after_abort`].
    pub reset_successes_after_abort: u64,
    /// The part of `irreversible_entries` made while the reset policy acted.
    pub irreversible_entries_reset: u64,
    /// Reset attempts that have ended, in `S_reset` or not. An attempt is counted in
    /// `reset_attempts` when it begins and here when it ends, so a window's success rate divides
    /// by these (counted from the start of a session: 0 in checkpoints made before it existed).
    pub reset_attempts_ended: u64,
    /// The forward reward summed over the executed forward steps, in millionths: an integer, so
    /// that sums over actors are exact in any order (a run's totals do not depend on which
    /// actor's batch came first). Divided by `forward_steps`, the training reward per step.
    pub forward_reward_micros: i64,
    /// Reset actions refused by the check (`lnt.reset_check`), each ending its attempt in a hard
    /// reset or, by `lnt.reset_refusal`, replaced by the fall agent's action.
    pub reset_refusals: u64,
    /// Actions the fall critics refused (`lnt.fall_check`) that the reset critics approved or
    /// did not judge: early aborts, and with `reset_check` reset refusals, of the fall check's.
    pub fall_refusals: u64,
}

/// Where a reset attempt began, as [`Counters`] tallies it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AttemptOrigin {
    /// Inside `S_reset` (the attempt succeeds at once unless a minimum length is set).
    Inside,
    /// Outside `S_reset`, with a reset reward at least half of `r_min`.
    Near,
    /// A reversible state with a reset reward under half of `r_min`.
    Far,
    /// An irreversible state.
    Irreversible,
}

impl AttemptOrigin {
    /// The origin of an attempt begun in a state of reset reward `reset_reward`, inside
    /// `S_reset` or not, irreversible or not, for the threshold `r_min`.
    pub fn of(reset_reward: f32, in_reset_region: bool, irreversible: bool, r_min: f32) -> Self {
        if irreversible {
            AttemptOrigin::Irreversible
        } else if in_reset_region {
            AttemptOrigin::Inside
        } else if reset_reward >= 0.5 * r_min {
            AttemptOrigin::Near
        } else {
            AttemptOrigin::Far
        }
    }
}

impl Counters {
    /// All env steps, forward and reset.
    pub fn env_steps(&self) -> u64 {
        self.forward_steps + self.reset_steps
    }

    /// Decisions of the controller: env steps and early aborts (an abort takes no env step). The
    /// learner's allowance counts these, so an actor whose every action is refused still ends.
    pub fn decisions(&self) -> u64 {
        self.env_steps() + self.early_aborts
    }

    /// The mean length of the ended forward episodes, in executed steps (0 before the first).
    pub fn mean_forward_episode_length(&self) -> f64 {
        if self.forward_episodes == 0 {
            0.0
        } else {
            self.forward_episode_steps as f64 / self.forward_episodes as f64
        }
    }

    /// The fraction of reset attempts that ended in `S_reset` (0 before the first).
    pub fn reset_success_rate(&self) -> f64 {
        if self.reset_attempts == 0 {
            0.0
        } else {
            self.reset_successes as f64 / self.reset_attempts as f64
        }
    }

    /// Counts a reset attempt begun at `origin`, after an early abort or not.
    pub fn count_attempt(&mut self, origin: AttemptOrigin, after_abort: bool) {
        self.reset_attempts += 1;
        self.reset_attempts_after_abort += u64::from(after_abort);
        match origin {
            AttemptOrigin::Inside => {}
            AttemptOrigin::Near => self.reset_attempts_near += 1,
            AttemptOrigin::Far => self.reset_attempts_far += 1,
            AttemptOrigin::Irreversible => self.reset_attempts_irreversible += 1,
        }
    }

    /// Counts the success of a reset attempt begun at `origin`, after an early abort or not.
    pub fn count_success(&mut self, origin: AttemptOrigin, after_abort: bool) {
        self.reset_attempts_ended += 1;
        self.reset_successes += 1;
        self.reset_successes_after_abort += u64::from(after_abort);
        match origin {
            AttemptOrigin::Inside => {}
            AttemptOrigin::Near => self.reset_successes_near += 1,
            AttemptOrigin::Far => self.reset_successes_far += 1,
            AttemptOrigin::Irreversible => self.reset_successes_irreversible += 1,
        }
    }

    /// Counts a reset attempt that ended outside `S_reset`.
    pub fn count_failure(&mut self) {
        self.reset_attempts_ended += 1;
    }

    /// The success rates of the reset attempts by where they began: (near, far, irreversible,
    /// after an abort), each `None` before the first attempt of its kind.
    pub fn reset_success_by_origin(&self) -> [Option<f64>; 4] {
        let rate = |s: u64, a: u64| (a > 0).then(|| s as f64 / a as f64);
        [
            rate(self.reset_successes_near, self.reset_attempts_near),
            rate(self.reset_successes_far, self.reset_attempts_far),
            rate(
                self.reset_successes_irreversible,
                self.reset_attempts_irreversible,
            ),
            rate(self.reset_successes_after_abort, self.reset_attempts_after_abort),
        ]
    }

    /// Adds another controller's totals to these.
    pub fn add(&mut self, o: &Counters) {
        self.forward_steps += o.forward_steps;
        self.reset_steps += o.reset_steps;
        self.forward_decisions += o.forward_decisions;
        self.hard_resets += o.hard_resets;
        self.forced_hard_resets += o.forced_hard_resets;
        self.early_aborts += o.early_aborts;
        self.reset_attempts += o.reset_attempts;
        self.reset_successes += o.reset_successes;
        self.forward_episodes += o.forward_episodes;
        self.aborted_episodes += o.aborted_episodes;
        self.forward_episode_steps += o.forward_episode_steps;
        self.irreversible_entries += o.irreversible_entries;
        self.status_quo_hard_resets += o.status_quo_hard_resets;
        self.reset_attempts_near += o.reset_attempts_near;
        self.reset_successes_near += o.reset_successes_near;
        self.reset_attempts_far += o.reset_attempts_far;
        self.reset_successes_far += o.reset_successes_far;
        self.reset_attempts_irreversible += o.reset_attempts_irreversible;
        self.reset_successes_irreversible += o.reset_successes_irreversible;
        self.reset_attempts_after_abort += o.reset_attempts_after_abort;
        self.reset_successes_after_abort += o.reset_successes_after_abort;
        self.irreversible_entries_reset += o.irreversible_entries_reset;
        self.reset_attempts_ended += o.reset_attempts_ended;
        self.forward_reward_micros += o.forward_reward_micros;
        self.reset_refusals += o.reset_refusals;
        self.fall_refusals += o.fall_refusals;
    }

    /// Counts the forward reward `r` of one executed forward step.
    pub fn count_forward_reward(&mut self, r: f32) {
        self.forward_reward_micros += (f64::from(r) * 1e6).round() as i64;
    }
}

/// The states in which early aborts happened, up to a capacity (the count in [`Counters`] goes
/// on past it).
#[derive(Clone, Debug, PartialEq)]
pub struct AbortLog<O> {
    capacity: usize,
    /// `(forward decision index, state)` of each logged abort, oldest first.
    pub entries: Vec<(u64, O)>,
    /// Aborts not logged because the log was full.
    pub dropped: u64,
}

impl<O> AbortLog<O> {
    /// An empty log keeping at most `capacity` states.
    pub fn new(capacity: usize) -> Self {
        AbortLog {
            capacity,
            entries: Vec::new(),
            dropped: 0,
        }
    }

    /// Logs one abort.
    pub fn push(&mut self, decision: u64, obs: O) {
        if self.entries.len() < self.capacity {
            self.entries.push((decision, obs));
        } else {
            self.dropped += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attempts_are_told_apart_by_where_they_began() {
        let r_min = 0.7;
        assert_eq!(
            AttemptOrigin::of(0.1, false, true, r_min),
            AttemptOrigin::Irreversible
        );
        assert_eq!(AttemptOrigin::of(0.9, true, false, r_min), AttemptOrigin::Inside);
        assert_eq!(AttemptOrigin::of(0.35, false, false, r_min), AttemptOrigin::Near);
        assert_eq!(AttemptOrigin::of(0.34, false, false, r_min), AttemptOrigin::Far);
        let mut c = Counters::default();
        c.count_attempt(AttemptOrigin::Near, false);
        c.count_attempt(AttemptOrigin::Near, true);
        c.count_success(AttemptOrigin::Near, true);
        c.count_attempt(AttemptOrigin::Inside, false);
        c.count_success(AttemptOrigin::Inside, false);
        assert_eq!((c.reset_attempts, c.reset_successes), (3, 2));
        assert_eq!(c.reset_success_by_origin(), [Some(0.5), None, None, Some(1.0)]);
        let mut sum = Counters::default();
        sum.add(&c);
        sum.add(&c);
        assert_eq!(sum.reset_attempts_near, 4);
        assert_eq!(sum.reset_successes_after_abort, 2);
    }

    #[test]
    fn the_forward_reward_is_counted_in_rounded_millionths() {
        let mut c = Counters::default();
        c.count_forward_reward(0.1234567);
        c.count_forward_reward(-0.5);
        assert_eq!(c.forward_reward_micros, 123_457 - 500_000);
        let mut sum = Counters::default();
        sum.add(&c);
        sum.add(&c);
        assert_eq!(
            sum.forward_reward_micros,
            2 * (123_457 - 500_000),
            "sums over actors"
        );
    }

    #[test]
    fn derived_figures_never_divide_by_zero() {
        let c = Counters::default();
        assert_eq!(c.mean_forward_episode_length(), 0.0);
        assert_eq!(c.reset_success_rate(), 0.0);
        let mut d = Counters {
            forward_episodes: 4,
            forward_episode_steps: 10,
            reset_attempts: 4,
            reset_successes: 1,
            forward_steps: 10,
            reset_steps: 5,
            ..Counters::default()
        };
        assert_eq!(d.mean_forward_episode_length(), 2.5);
        assert_eq!(d.reset_success_rate(), 0.25);
        assert_eq!(d.env_steps(), 15);
        d.add(&d.clone());
        assert_eq!(d.env_steps(), 30);
    }

    #[test]
    fn abort_log_stops_at_capacity() {
        let mut log = AbortLog::new(2);
        for i in 0..5 {
            log.push(i, i as usize);
        }
        assert_eq!(log.entries, vec![(0, 0), (1, 1)]);
        assert_eq!(log.dropped, 3);
    }
}
