//! A minibatch of transitions, feature-major (one contiguous column per sample), as the networks
//! read it.

use lnt_seeding::Rng;
use rand::Rng as _;

/// `size` transitions for one agent: its own reward and its own discount mask.
#[derive(Clone, Debug, PartialEq)]
pub struct Minibatch {
    /// Samples in the batch.
    pub size: usize,
    /// Observation size.
    pub obs_dim: usize,
    /// Action size.
    pub act_dim: usize,
    /// `obs_dim × size`: the states.
    pub obs: Vec<f32>,
    /// `act_dim × size`: the executed actions.
    pub action: Vec<f32>,
    /// The agent's reward of each transition.
    pub reward: Vec<f32>,
    /// `obs_dim × size`: the states reached.
    pub next_obs: Vec<f32>,
    /// 0 where the agent does not bootstrap past the transition (a terminal), else 1.
    pub bootstrap: Vec<f32>,
}

impl Minibatch {
    /// A zeroed batch of `size` samples.
    pub fn new(size: usize, obs_dim: usize, act_dim: usize) -> Self {
        Minibatch {
            size,
            obs_dim,
            act_dim,
            obs: vec![0.0; obs_dim * size],
            action: vec![0.0; act_dim * size],
            reward: vec![0.0; size],
            next_obs: vec![0.0; obs_dim * size],
            bootstrap: vec![1.0; size],
        }
    }

    /// Writes sample `i`.
    pub fn set(
        &mut self,
        i: usize,
        obs: &[f32],
        action: &[f32],
        reward: f32,
        next_obs: &[f32],
        bootstrap: bool,
    ) {
        let (o, a) = (self.obs_dim, self.act_dim);
        self.obs[i * o..(i + 1) * o].copy_from_slice(obs);
        self.action[i * a..(i + 1) * a].copy_from_slice(action);
        self.next_obs[i * o..(i + 1) * o].copy_from_slice(next_obs);
        self.reward[i] = reward;
        self.bootstrap[i] = if bootstrap { 1.0 } else { 0.0 };
    }

    /// Replaces every reward `r` by `map(r)` (the agent's learning reward).
    pub fn map_rewards(&mut self, map: impl Fn(f32) -> f32) {
        for r in &mut self.reward[..self.size] {
            *r = map(*r);
        }
    }

    /// The fall agent's rewards: `−1` where the sample is a terminal (drawn with the bootstrap
    /// stopping at irreversible states, it enters one), 0 elsewhere.
    pub fn fall_rewards(&mut self) {
        for (r, b) in self.reward[..self.size].iter_mut().zip(&self.bootstrap) {
            *r = if *b == 0.0 { -1.0 } else { 0.0 };
        }
    }

    /// Adds potential-based shaping to every reward: `r + w·(γ·Φ(s') − Φ(s))`.
    pub fn shape_rewards(&mut self, phi: impl Fn(&[f32]) -> f32, weight: f32, gamma: f32) {
        let o = self.obs_dim;
        for i in 0..self.size {
            let (s, s2) = (&self.obs[i * o..(i + 1) * o], &self.next_obs[i * o..(i + 1) * o]);
            self.reward[i] += weight * (gamma * phi(s2) - phi(s));
        }
    }

    /// `size` random transitions (for tests and benchmarks): states in `[-2, 2]`, actions in
    /// `[-1, 1]`, rewards in `[0, 1]`, every fifth one a terminal.
    pub fn random(size: usize, obs_dim: usize, act_dim: usize, rng: &mut Rng) -> Self {
        let mut mb = Minibatch::new(size, obs_dim, act_dim);
        let mut draw = |n: usize, r: f32| -> Vec<f32> { (0..n).map(|_| rng.random_range(-r..r)).collect() };
        for i in 0..size {
            let (o, a, n) = (draw(obs_dim, 2.0), draw(act_dim, 1.0), draw(obs_dim, 2.0));
            let reward = 0.5 + 0.5 * draw(1, 1.0)[0];
            mb.set(i, &o, &a, reward, &n, i % 5 != 0);
        }
        mb
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mapped_rewards_are_the_learning_rewards() {
        let mut mb = Minibatch::new(3, 1, 1);
        for (i, r) in [0.2, 0.7, 0.9].into_iter().enumerate() {
            mb.set(i, &[0.0], &[0.0], r, &[0.0], true);
        }
        let cfg = lnt_shared::ddpg_config::DdpgConfig {
            success_reward: true,
            ..Default::default()
        };
        mb.map_rewards(|r| cfg.learning_reward(r, 0.7));
        assert_eq!(mb.reward, [0.0, 0.0, 1.0], "1 only above r_min");
    }

    #[test]
    fn a_fall_is_worth_minus_one_and_every_other_step_nothing() {
        let mut mb = Minibatch::new(3, 1, 1);
        for (i, (r, bootstrap)) in [(0.9, true), (0.4, false), (0.0, true)].into_iter().enumerate() {
            mb.set(i, &[0.0], &[0.0], r, &[0.0], bootstrap);
        }
        mb.fall_rewards();
        assert_eq!(mb.reward, [0.0, -1.0, 0.0]);
    }

    #[test]
    fn shaping_adds_the_discounted_change_of_the_potential() {
        let mut mb = Minibatch::new(2, 1, 1);
        mb.set(0, &[0.2], &[0.0], 0.5, &[0.6], true);
        mb.set(1, &[1.0], &[0.0], 0.0, &[1.0], true);
        mb.shape_rewards(|s| s[0], 10.0, 0.9);
        assert!((mb.reward[0] - (0.5 + 10.0 * (0.9 * 0.6 - 0.2))).abs() < 1e-6);
        assert!((mb.reward[1] - 10.0 * (0.9 - 1.0)).abs() < 1e-6);
    }
}
