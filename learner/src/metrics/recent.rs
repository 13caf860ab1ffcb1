//! Statistics of a run's recent past, from the totals at each report: the reset attempts'
//! success rate and length over the last [`ATTEMPTS`] attempts, the forward episodes' length over
//! the last [`EPISODES`], and hard resets and irreversible entries per 10k env steps and the
//! forward reward per forward step over the last [`STEPS`] env steps. Each window reaches back
//! to the latest report at least that far back (or to the start of the session, when none is).

use lnt_controller::Counters;
use std::collections::VecDeque;

/// Reset attempts in the reset-rate window.
pub const ATTEMPTS: u64 = 100;
/// Forward episodes in the episode-length window.
pub const EPISODES: u64 = 50;
/// Env steps in the per-10k window.
pub const STEPS: u64 = 10_000;

/// What the windows read of the totals.
fn keys(c: &Counters) -> [u64; 3] {
    [c.reset_attempts, c.forward_episodes, c.env_steps()]
}
const WINDOWS: [u64; 3] = [ATTEMPTS, EPISODES, STEPS];

/// The windowed statistics at one report.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Window {
    pub reset_success_rate: Option<f64>,
    /// Mean env steps of a reset attempt.
    pub reset_length: Option<f64>,
    pub forward_episode_length: Option<f64>,
    pub hard_resets_per_10k: Option<f64>,
    pub irreversible_per_10k: Option<f64>,
    /// The mean forward reward of the forward steps executed in the window (training, noise
    /// included; `None` if the window has none).
    pub forward_reward: Option<f64>,
}

/// The totals at past reports, as far back as the windows need.
#[derive(Clone, Debug)]
pub struct Recent {
    past: VecDeque<Counters>,
}

fn ratio(num: u64, den: u64, scale: f64) -> Option<f64> {
    (den > 0).then(|| num as f64 * scale / den as f64)
}

impl Recent {
    /// Windows that begin at `start` (zero totals for a new run, the checkpoint's for a resumed
    /// one).
    pub fn new(start: Counters) -> Self {
        Recent {
            past: VecDeque::from([start]),
        }
    }

    /// The latest past totals at least `w` before `now` in key `k`, else the oldest.
    fn base(&self, now: &Counters, k: usize) -> &Counters {
        let at = keys(now)[k];
        self.past
            .iter()
            .rev()
            .find(|p| at.saturating_sub(keys(p)[k]) >= WINDOWS[k])
            .unwrap_or(&self.past[0])
    }

    /// The windows at the totals `now`, which are then kept for later reports.
    pub fn report(&mut self, now: Counters) -> Window {
        let (a, e, s) = (self.base(&now, 0), self.base(&now, 1), self.base(&now, 2));
        let attempts = now.reset_attempts - a.reset_attempts;
        let steps = now.env_steps() - s.env_steps();
        let w = Window {
            // Over the attempts that ended in the window: one begun before it and ended in it
            // may have succeeded in it.
            reset_success_rate: ratio(
                now.reset_successes - a.reset_successes,
                now.reset_attempts_ended - a.reset_attempts_ended,
                1.0,
            ),
            reset_length: ratio(now.reset_steps - a.reset_steps, attempts, 1.0),
            forward_episode_length: ratio(
                now.forward_episode_steps - e.forward_episode_steps,
                now.forward_episodes - e.forward_episodes,
                1.0,
            ),
            hard_resets_per_10k: ratio(now.hard_resets - s.hard_resets, steps, 1e4),
            irreversible_per_10k: ratio(now.irreversible_entries - s.irreversible_entries, steps, 1e4),
            forward_reward: {
                let n = now.forward_steps - s.forward_steps;
                (n > 0)
                    .then(|| (now.forward_reward_micros - s.forward_reward_micros) as f64 * 1e-6 / n as f64)
            },
        };
        self.past.push_back(now);
        // The oldest totals go once the next ones reach far enough back for every window.
        while self.past.len() > 2
            && (0..3).all(|k| keys(&now)[k].saturating_sub(keys(&self.past[1])[k]) >= WINDOWS[k])
        {
            self.past.pop_front();
        }
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn totals(attempts: u64, successes: u64, steps: u64, hard: u64) -> Counters {
        Counters {
            reset_attempts: attempts,
            reset_successes: successes,
            reset_steps: attempts * 10,
            forward_steps: steps - attempts * 10,
            forward_episodes: attempts,
            forward_episode_steps: steps - attempts * 10,
            hard_resets: hard,
            reset_attempts_ended: attempts,
            ..Counters::default()
        }
    }

    #[test]
    fn windows_reach_back_to_the_latest_report_far_enough() {
        let mut r = Recent::new(Counters::default());
        let w = r.report(Counters::default());
        assert_eq!(w.reset_success_rate, None, "no attempt yet");
        assert_eq!(w.hard_resets_per_10k, None);
        // 60 attempts, all failed, in 6000 steps; then 100 more, all succeeded, in 10000.
        r.report(totals(60, 0, 6_000, 30));
        let w = r.report(totals(160, 100, 16_000, 30));
        // The rate window reaches back to the report at 60 attempts (100 attempts ago).
        assert_eq!(w.reset_success_rate, Some(1.0));
        assert_eq!(w.reset_length, Some(10.0));
        // The 10k-step window reaches back to 6000 steps: no hard reset since.
        assert_eq!(w.hard_resets_per_10k, Some(0.0));
        assert_eq!(w.forward_episode_length, Some(9_000.0 / 100.0));
        // Too little history: the window starts at the session's start.
        let mut fresh = Recent::new(Counters::default());
        let w = fresh.report(totals(10, 5, 2_000, 4));
        assert_eq!(w.reset_success_rate, Some(0.5));
        assert_eq!(w.hard_resets_per_10k, Some(20.0));
    }

    #[test]
    fn the_forward_reward_is_per_forward_step_of_the_window() {
        let mut r = Recent::new(Counters::default());
        let at = |steps: u64, micros: i64| Counters {
            forward_steps: steps,
            forward_reward_micros: micros,
            ..Counters::default()
        };
        assert_eq!(r.report(at(0, 0)).forward_reward, None, "no forward step yet");
        r.report(at(4_000, 4_000_000_000));
        // Reward 1 a step for 4000 steps, then 0.25 a step for the 10k steps of the window.
        let w = r.report(at(14_000, 6_500_000_000));
        assert_eq!(w.forward_reward, Some(0.25));
    }

    #[test]
    fn an_attempt_in_flight_at_the_window_start_counts_where_it_ends() {
        let mut r = Recent::new(Counters::default());
        // At the first report one attempt has begun and not ended; it succeeds later.
        let mut base = totals(60, 59, 6_000, 1);
        base.reset_attempts_ended = 59;
        r.report(base);
        let w = r.report(totals(160, 160, 16_000, 1));
        assert_eq!(
            w.reset_success_rate,
            Some(1.0),
            "101 successes of the 101 attempts that ended"
        );
    }

    #[test]
    fn old_totals_go_once_no_window_needs_them() {
        let mut r = Recent::new(Counters::default());
        for i in 1..=1000u64 {
            r.report(totals(i, i / 2, 200 * i, i / 10));
        }
        assert!(r.past.len() < 120, "{} kept", r.past.len());
        let w = r.report(totals(1001, 500, 200_200, 100));
        assert!((w.reset_success_rate.unwrap() - 0.5).abs() < 0.02);
        assert!((w.hard_resets_per_10k.unwrap() - 5.0).abs() < 0.6, "{w:?}");
    }
}
