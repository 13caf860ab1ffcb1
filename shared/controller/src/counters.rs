//! What the controller counts.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Running totals of one controller (one actor's env). Plain numbers, so they can be summed over
/// actors and sent between processes as they are (inside `TransitionBatch`; bump the type name's
/// `_vN` on any change of the fields).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, ZeroCopySend)]
#[type_name("lnt::Counters_v1")]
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
