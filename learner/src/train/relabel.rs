//! Hindsight relabeling of the reset agent's minibatches (`reset.goal_relabel`): each sample
//! learns toward the start, as the task sets it, or, with the configured probability, toward the
//! target a later state of its stretch of steps achieved (the "future" strategy of Andrychowicz
//! et al. 2017), its reward measured against that target.

use crate::ddpg::Minibatch;
use crate::ddpg::goal_input;
use crate::replay::{DrawRules, Replay, ReplayError, SampleFor};
use lnt_envs::rewards::ResetGoal;
use lnt_seeding::Rng;
use rand::Rng as _;

/// The relabeling of one agent's minibatches, with its buffers.
pub struct Relabel {
    goal: ResetGoal,
    fraction: f32,
    horizon: usize,
    plain: Minibatch,
    slots: Vec<usize>,
    goals: Vec<f32>,
    achieved: Vec<f32>,
}

impl Relabel {
    /// Relabels `fraction` of every sample toward a target reached within `horizon` steps (the
    /// task's episode length), for minibatches of `batch_size` from a replay of observations of
    /// `obs_dim` and actions of `act_dim`.
    pub fn new(
        goal: ResetGoal,
        fraction: f32,
        horizon: usize,
        obs_dim: usize,
        act_dim: usize,
        batch_size: usize,
    ) -> Self {
        Relabel {
            goal,
            fraction,
            horizon,
            plain: Minibatch::new(batch_size, obs_dim, act_dim),
            slots: Vec::with_capacity(batch_size),
            goals: Vec::new(),
            achieved: Vec::new(),
        }
    }

    /// Samples the reset agent's minibatch `out` (of observations with the target after them)
    /// from `replay`.
    pub fn sample_into(
        &mut self,
        replay: &Replay,
        rules: DrawRules,
        out: &mut Minibatch,
        rng: &mut Rng,
    ) -> Result<(), ReplayError> {
        let mb = &mut self.plain;
        replay.sample_slots_into(SampleFor::Reset, rules, mb, rng, Some(&mut self.slots))?;
        self.goals.clear();
        let (o, a) = (mb.obs_dim, mb.act_dim);
        for (i, &slot) in self.slots.iter().enumerate() {
            // A fallen state keeps the task's own reward (and its configured override).
            if replay.slot_irreversible(slot) || rng.random::<f32>() >= self.fraction {
                self.goals.extend_from_slice(&self.goal.start);
                continue;
            }
            let later = replay.later_state(slot, self.horizon, rng);
            self.goal.achieved(later, &mut self.achieved);
            let (next_obs, action) = (&mb.next_obs[i * o..(i + 1) * o], &mb.action[i * a..(i + 1) * a]);
            mb.reward[i] = (self.goal.reward)(next_obs, action, &self.achieved);
            self.goals.extend_from_slice(&self.achieved);
        }
        goal_input::with_goals(mb, &self.goals, out);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lnt_shared::ipc::messages::TransitionRecord;

    /// A 1-D "puck" that a transition moves from `obs[0]` to `next_obs[0]`; the reset reward is
    /// 1 at the target and falls off linearly.
    fn reward(obs: &[f32], _: &[f32], target: &[f32]) -> f32 {
        (1.0 - (obs[0] - target[0]).abs()).max(0.0)
    }

    #[test]
    fn relabeled_samples_learn_toward_a_later_state_with_its_reward() {
        let goal = ResetGoal {
            dims: vec![0],
            start: vec![0.0],
            reward,
        };
        let mut replay = Replay::new(1, 1, 16).unwrap();
        for t in 0..8 {
            let mut r = TransitionRecord::default();
            (r.obs[0], r.next_obs[0]) = (0.5 * t as f32, 0.5 * (t + 1) as f32);
            r.reward_reset = reward(&r.next_obs[..1], &[], &[0.0]);
            replay.push(&r).unwrap();
        }
        let mut rng = lnt_seeding::rng(1, &["test"], 0);
        let mut out = Minibatch::new(256, 2, 1);
        for (fraction, want) in [(0.0, 0.0), (1.0, 1.0), (0.5, 0.5)] {
            let mut relabel = Relabel::new(goal.clone(), fraction, 4, 1, 1, 256);
            relabel
                .sample_into(&replay, DrawRules::default(), &mut out, &mut rng)
                .unwrap();
            let mut relabeled = 0;
            for i in 0..256 {
                let (s, s2, g) = (out.obs[2 * i], out.next_obs[2 * i], out.obs[2 * i + 1]);
                assert_eq!(
                    out.next_obs[2 * i + 1],
                    g,
                    "one target for the state and the next"
                );
                assert_eq!(
                    out.reward[i],
                    reward(&[s2], &[], &[g]),
                    "the reward is against the target"
                );
                if g != 0.0 {
                    relabeled += 1;
                    assert!(
                        g >= s2 && g <= s2 + 1.5 + 1e-6 && g <= 4.0,
                        "a state reached within 4 steps: {s} → {s2}, {g}"
                    );
                }
            }
            let share = f64::from(relabeled) / 256.0;
            assert!((share - want).abs() < 0.1, "fraction {fraction}: {share}");
        }
    }
}
