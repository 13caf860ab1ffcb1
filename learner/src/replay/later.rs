//! The states a stretch of steps reached after a stored transition, for hindsight relabeling.
//!
//! The replay keeps no episode boundaries: a transition's successor is the next slot when that
//! slot's state is, bit for bit, the state the transition reached. The actors' batches of one
//! rank arrive in order, so the check follows a stretch of steps (through a reset phase's start
//! and an abort record, which leave the state where it was) and stops at a hard reset, at
//! another rank's batch and at the ring's newest entry.

use super::Replay;
use lnt_seeding::Rng;
use lnt_shared::ipc::messages::flags;
use rand::Rng as _;

impl Replay {
    /// Whether the transition in ring slot `slot` reached an irreversible state.
    pub fn slot_irreversible(&self, slot: usize) -> bool {
        self.c.flags[slot] & flags::IRREVERSIBLE != 0
    }

    /// The state reached `d` transitions after the one in ring slot `slot`, `d` drawn uniformly
    /// from `0..horizon`: the transition's own `next_obs` at 0, and the last one reached where
    /// the stretch of steps ends, or an irreversible state would come, before `d`.
    pub fn later_state(&self, slot: usize, horizon: usize, rng: &mut Rng) -> &[f32] {
        let c = &self.c;
        let (o, cap) = (c.ring.obs_dim, c.ring.capacity);
        assert!(slot < c.ring.len, "slot {slot} of {}", c.ring.len);
        let steps = rng.random_range(0..horizon.max(1));
        let mut k = slot;
        for _ in 0..steps {
            let n = (k + 1) % cap;
            let continues = n != c.ring.next
                && n < c.ring.len
                && c.flags[n] & flags::IRREVERSIBLE == 0
                && c.obs[n * o..(n + 1) * o]
                    .iter()
                    .zip(&c.next_obs[k * o..(k + 1) * o])
                    .all(|(a, b)| a.to_bits() == b.to_bits());
            if !continues {
                break;
            }
            k = n;
        }
        &c.next_obs[k * o..(k + 1) * o]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lnt_shared::ipc::messages::TransitionRecord;

    fn record(from: f32, to: f32, flags: u32) -> TransitionRecord {
        let mut r = TransitionRecord::default();
        r.obs[0] = from;
        r.next_obs[0] = to;
        r.flags = flags;
        r
    }

    fn reached(replay: &Replay, slot: usize, horizon: usize) -> Vec<f32> {
        let mut rng = lnt_seeding::rng(5, &["test"], 0);
        let mut seen: Vec<f32> = (0..400)
            .map(|_| replay.later_state(slot, horizon, &mut rng)[0])
            .collect();
        seen.sort_by(f32::total_cmp);
        seen.dedup();
        seen
    }

    #[test]
    fn later_states_follow_the_stretch_of_steps_and_stop_where_it_breaks() {
        let mut replay = Replay::new(1, 1, 8).unwrap();
        // 0→1→2→3, a hard reset to 10, 10→11, then 11→12 irreversible, 12→13.
        for (a, b, f) in [(0.0, 1.0, 0), (1.0, 2.0, 0), (2.0, 3.0, 0), (10.0, 11.0, 0)] {
            replay.push(&record(a, b, f)).unwrap();
        }
        replay.push(&record(11.0, 12.0, flags::IRREVERSIBLE)).unwrap();
        replay.push(&record(12.0, 13.0, 0)).unwrap();
        assert_eq!(reached(&replay, 0, 10), [1.0, 2.0, 3.0], "up to the hard reset");
        assert_eq!(reached(&replay, 0, 2), [1.0, 2.0], "within the horizon");
        assert_eq!(reached(&replay, 3, 10), [11.0], "not into the irreversible state");
        assert!(replay.slot_irreversible(4) && !replay.slot_irreversible(3));
        assert_eq!(
            reached(&replay, 5, 10),
            [13.0],
            "the newest entry has no successor"
        );
        // Past its capacity the ring goes on across its end and stops at the newest entry.
        for (a, b) in [(13.0, 14.0), (14.0, 15.0), (15.0, 16.0)] {
            replay.push(&record(a, b, 0)).unwrap();
        }
        assert_eq!(replay.len(), 8);
        assert_eq!(reached(&replay, 5, 10), [13.0, 14.0, 15.0, 16.0]);
        assert_eq!(reached(&replay, 0, 10), [16.0], "slot 0 holds the newest");
    }
}
