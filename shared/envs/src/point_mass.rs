//! A 2-D point mass that must reach a goal: the tiny continuous task the DDPG learner is tested on.
//!
//! - State and observation: the position `p ∈ [-1, 1]²`.
//! - Action `a ∈ [-1, 1]²` (clipped): the velocity, `p ← clip(p + SPEED·a)`.
//! - Forward reward `r_f = 1 − |p − goal| / DIAGONAL` and reset reward `r_r = 1 − |p − start| /
//!   DIAGONAL`, both in [0, 1] (`DIAGONAL` is the box's diagonal), for the state reached.
//! - The initial state distribution: uniform in a disc of radius [`START_RADIUS`] around `start`.
//! - Nothing terminates; the env truncates after `max_steps` steps. Nothing is irreversible.

use crate::env::{Env, GroundTruth, Reset, Space, Step};
use lnt_seeding::{self as seeding, Rng};
use rand::Rng as _;

/// The largest move per step and axis.
pub const SPEED: f32 = 0.1;
/// The diagonal of `[-1, 1]²`, which scales both rewards into [0, 1].
pub const DIAGONAL: f32 = 2.0 * std::f32::consts::SQRT_2;
/// Initial positions lie within this distance of the start.
pub const START_RADIUS: f32 = 0.1;

/// The point-mass task.
#[derive(Clone, Debug)]
pub struct PointMass {
    start: [f32; 2],
    goal: [f32; 2],
    max_steps: u32,
    pos: [f32; 2],
    steps: u32,
    rng: Rng,
    observation_space: Space,
    action_space: Space,
}

fn distance(a: [f32; 2], b: [f32; 2]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

impl PointMass {
    /// Start near (−0.5, −0.5), goal at (0.5, 0.5), 50-step episodes; `seed` seeds the initial
    /// states.
    pub fn new(seed: u64) -> Self {
        Self::with(seed, [-0.5, -0.5], [0.5, 0.5], 50)
    }

    /// A point mass with its own start, goal and episode limit.
    pub fn with(seed: u64, start: [f32; 2], goal: [f32; 2], max_steps: u32) -> Self {
        PointMass {
            start,
            goal,
            max_steps,
            pos: start,
            steps: 0,
            rng: seeding::rng(seed, &["point-mass"], 0),
            observation_space: Space::uniform_box(2, -1.0, 1.0),
            action_space: Space::uniform_box(2, -1.0, 1.0),
        }
    }

    /// The goal.
    pub fn goal(&self) -> [f32; 2] {
        self.goal
    }

    /// The current position.
    pub fn position(&self) -> [f32; 2] {
        self.pos
    }

    /// The episode limit.
    pub fn max_steps(&self) -> u32 {
        self.max_steps
    }

    fn reward_reset(&self) -> f32 {
        1.0 - distance(self.pos, self.start) / DIAGONAL
    }
}

impl Env for PointMass {
    type Obs = Vec<f32>;
    type Action = Vec<f32>;

    fn observation_space(&self) -> &Space {
        &self.observation_space
    }

    fn action_space(&self) -> &Space {
        &self.action_space
    }

    fn reset(&mut self, seed: Option<u64>) -> Reset<Vec<f32>> {
        if let Some(s) = seed {
            self.rng = seeding::rng(s, &["point-mass"], 0);
        }
        let r = START_RADIUS * self.rng.random::<f32>().sqrt();
        let phi = std::f32::consts::TAU * self.rng.random::<f32>();
        self.pos = [self.start[0] + r * phi.cos(), self.start[1] + r * phi.sin()];
        self.steps = 0;
        Reset {
            obs: self.pos.to_vec(),
            reward_reset: self.reward_reset(),
            truth: GroundTruth::default(),
        }
    }

    fn step(&mut self, action: &Vec<f32>) -> Step<Vec<f32>> {
        assert_eq!(
            action.len(),
            2,
            "the point mass takes 2-D actions, got {}",
            action.len()
        );
        for (p, a) in self.pos.iter_mut().zip(action) {
            let a = if a.is_finite() { a.clamp(-1.0, 1.0) } else { 0.0 };
            *p = (*p + SPEED * a).clamp(-1.0, 1.0);
        }
        self.steps += 1;
        Step {
            obs: self.pos.to_vec(),
            reward_forward: 1.0 - distance(self.pos, self.goal) / DIAGONAL,
            reward_reset: self.reward_reset(),
            terminated: false,
            truncated: self.steps >= self.max_steps,
            truth: GroundTruth::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moves_are_clipped_and_rewards_lie_in_the_unit_interval() {
        let mut env = PointMass::new(1);
        let r = env.reset(None);
        assert!(distance([r.obs[0], r.obs[1]], [-0.5, -0.5]) <= START_RADIUS + 1e-6);
        assert!(r.reward_reset > 0.95);
        let before = env.position();
        let s = env.step(&vec![5.0, -5.0]);
        assert!((s.obs[0] - (before[0] + SPEED)).abs() < 1e-6);
        assert!((s.obs[1] - (before[1] - SPEED)).abs() < 1e-6);
        for _ in 0..48 {
            let s = env.step(&vec![1.0, f32::NAN]);
            assert!((0.0..=1.0).contains(&s.reward_forward) && (0.0..=1.0).contains(&s.reward_reset));
            assert!(!s.truncated && !s.terminated);
            assert!(s.obs.iter().all(|v| (-1.0..=1.0).contains(v)));
        }
        assert!(env.step(&vec![0.0, 0.0]).truncated);
        assert_eq!(env.position()[0], 1.0);
    }

    #[test]
    fn heading_for_the_goal_earns_more_than_standing_still() {
        let mut env = PointMass::new(2);
        let (mut go, mut stay) = (0.0, 0.0);
        env.reset(Some(7));
        for _ in 0..50 {
            let p = env.position();
            let a: Vec<f32> = (0..2)
                .map(|i| ((env.goal()[i] - p[i]) / SPEED).clamp(-1.0, 1.0))
                .collect();
            go += env.step(&a).reward_forward;
        }
        env.reset(Some(7));
        for _ in 0..50 {
            stay += env.step(&vec![0.0, 0.0]).reward_forward;
        }
        assert!(go > 40.0 && stay < 30.0, "{go} {stay}");
        // The same seed gives the same initial state.
        let a = env.reset(Some(3)).obs;
        assert_eq!(a, env.reset(Some(3)).obs);
    }
}
