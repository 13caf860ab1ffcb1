//! Observation normalization: the running mean and variance of every observation the learner
//! stored, the agent learning on `(s − μ)/σ`, and the same affine map folded into the first layer
//! of each member for acting.
//!
//! An agent with `normalize_obs` trains in normalized space: its minibatches' states and next
//! states are normalized with the statistics of the moment before each update. Everything
//! outside the learner (actors, the int8 abort check, the evaluator, checkpoints' snapshots)
//! gets plain raw-space networks: `W·(s − μ)/σ + b = (W·diag(1/σ))·s + (b − W·(μ/σ))`, exact up
//! to rounding. Raw observations can be far apart in scale (cliff cheetah's x position reaches
//! 15 m and its joint velocities 20 rad/s against angles under 1), which saturates the first
//! tanh layer away from the start; normalized, every feature has unit spread.

use super::batch::Minibatch;
use lnt_nn::layout::{AgentLayout, MemberLayout};

/// The smallest σ used: a feature that barely varies is divided by this, not by its spread, so
/// that the folded weights stay of a size f32 keeps exactly.
pub const STD_FLOOR: f64 = 1e-2;

/// Welford's running statistics of observations, in f64.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ObsStats {
    /// Observations seen.
    pub count: u64,
    /// Their mean, per feature.
    pub mean: Vec<f64>,
    /// The sum of squared deviations from the mean, per feature.
    pub m2: Vec<f64>,
}

impl ObsStats {
    /// No observation yet (the map is the identity until the first).
    pub fn new(obs_dim: usize) -> Self {
        ObsStats {
            count: 0,
            mean: vec![0.0; obs_dim],
            m2: vec![0.0; obs_dim],
        }
    }

    /// Adds one observation.
    pub fn observe(&mut self, obs: &[f32]) {
        assert_eq!(obs.len(), self.mean.len(), "an observation of the wrong size");
        self.count += 1;
        let n = self.count as f64;
        for ((m, m2), &x) in self.mean.iter_mut().zip(&mut self.m2).zip(obs) {
            let x = f64::from(x);
            let d = x - *m;
            *m += d / n;
            *m2 += d * (x - *m);
        }
    }

    /// The map's shift `μ` and scale `1/σ` per feature, `σ = max(std, STD_FLOOR)` with the
    /// population variance; the identity before any observation.
    pub fn shift_scale(&self) -> (Vec<f32>, Vec<f32>) {
        if self.count == 0 {
            return (vec![0.0; self.mean.len()], vec![1.0; self.mean.len()]);
        }
        let n = self.count as f64;
        let shift = self.mean.iter().map(|&m| m as f32).collect();
        let scale = self
            .m2
            .iter()
            .map(|&m2| (1.0 / (m2 / n).sqrt().max(STD_FLOOR)) as f32)
            .collect();
        (shift, scale)
    }

    /// Normalizes the feature-major observations `x` (`obs_dim × b`) in place.
    pub fn normalize(shift: &[f32], scale: &[f32], x: &mut [f32]) {
        for col in x.chunks_exact_mut(shift.len()) {
            for ((v, &m), &s) in col.iter_mut().zip(shift).zip(scale) {
                *v = (*v - m) * s;
            }
        }
    }

    /// `src` with its states and next states normalized, into `dst` (same sizes).
    pub fn normalize_batch(shift: &[f32], scale: &[f32], src: &Minibatch, dst: &mut Minibatch) {
        dst.clone_from(src);
        Self::normalize(shift, scale, &mut dst.obs);
        Self::normalize(shift, scale, &mut dst.next_obs);
    }
}

/// Folds `x ↦ (x − shift)·scale` on the first `shift.len()` inputs into the first layer of the
/// member `p`: `W[:, j] ← W[:, j]·scale_j` and `b ← b − Σ_j W[:, j]·scale_j·shift_j` (in f64).
fn fold_member(layout: &MemberLayout, p: &mut [f32], shift: &[f32], scale: &[f32]) {
    let l1 = &layout.layers[0];
    let rows = l1.outputs;
    let mut bias: Vec<f64> = p[l1.bias_range()].iter().map(|&b| f64::from(b)).collect();
    for (j, (&m, &s)) in shift.iter().zip(scale).enumerate() {
        let col = &mut p[l1.weight + j * rows..l1.weight + (j + 1) * rows];
        for (w, b) in col.iter_mut().zip(&mut bias) {
            let folded = f64::from(*w) * f64::from(s);
            *b -= folded * f64::from(m);
            *w = folded as f32;
        }
    }
    for (dst, b) in p[l1.bias_range()].iter_mut().zip(bias) {
        *dst = b as f32;
    }
}

/// The arena `params` of `layout` with the map folded into every member's first layer: the
/// same networks, taking raw observations.
pub fn fold(layout: &AgentLayout, params: &[f32], shift: &[f32], scale: &[f32]) -> Vec<f32> {
    let mut out = params.to_vec();
    let (actor, critics) = out.split_at_mut(layout.actor.len);
    fold_member(&layout.actor, actor, shift, scale);
    for c in critics.chunks_exact_mut(layout.critic.len) {
        fold_member(&layout.critic, c, shift, scale);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use lnt_nn::infer::{Scratch, actor_action, critic_value};
    use lnt_nn::layout::{ActionAt, Activation, NetDims};
    use rand::Rng as _;

    #[test]
    fn running_statistics_equal_the_two_pass_ones() {
        let mut rng = lnt_seeding::rng(3, &["test"], 0);
        let data: Vec<Vec<f32>> = (0..500)
            .map(|_| {
                vec![
                    rng.random_range(-1.0..1.0),
                    12.0 + 5.0 * rng.random_range(-1.0f32..1.0),
                    0.25,
                ]
            })
            .collect();
        let mut s = ObsStats::new(3);
        for x in &data {
            s.observe(x);
        }
        let n = data.len() as f64;
        let (shift, scale) = s.shift_scale();
        for j in 0..3 {
            let mean = data.iter().map(|x| f64::from(x[j])).sum::<f64>() / n;
            let var = data.iter().map(|x| (f64::from(x[j]) - mean).powi(2)).sum::<f64>() / n;
            assert!(
                (f64::from(shift[j]) - mean).abs() < 1e-5 * mean.abs().max(1.0),
                "{j}"
            );
            let want = 1.0 / var.sqrt().max(STD_FLOOR);
            assert!(
                (f64::from(scale[j]) - want).abs() < 1e-5 * want,
                "{j}: {} vs {want}",
                scale[j]
            );
        }
        // The constant feature is divided by the floor, not by zero.
        assert_eq!(scale[2], (1.0 / STD_FLOOR) as f32);
        assert_eq!(ObsStats::new(2).shift_scale(), (vec![0.0; 2], vec![1.0; 2]));
    }

    #[test]
    fn folded_networks_on_raw_observations_equal_the_trained_ones_on_normalized() {
        let dims = NetDims {
            obs: 5,
            act: 2,
            hidden1: 16,
            hidden2: 8,
        };
        for action_at in [ActionAt::Layer2, ActionAt::Layer1] {
            let layout = AgentLayout::with_networks(dims, 3, Activation::Tanh, action_at);
            let mut rng = lnt_seeding::rng(7, &["test"], 1);
            let params: Vec<f32> = (0..layout.len()).map(|_| rng.random_range(-0.5..0.5)).collect();
            let shift = vec![0.3, -12.0, 0.0, 4.0, 1.0];
            let scale = vec![2.0, 0.2, 1.0, 0.05, 100.0];
            let folded = fold(&layout, &params, &shift, &scale);
            let mut scratch = Scratch::new(dims);
            for _ in 0..20 {
                let raw: Vec<f32> = shift
                    .iter()
                    .zip(&scale)
                    .map(|(&m, &s)| m + rng.random_range(-2.0..2.0) / s)
                    .collect();
                let mut normed = raw.clone();
                ObsStats::normalize(&shift, &scale, &mut normed);
                let action = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
                let (mut a_raw, mut a_norm) = ([0.0; 2], [0.0; 2]);
                actor_action(
                    &layout.actor,
                    layout.actor_params(&folded),
                    &raw,
                    &mut a_raw,
                    &mut scratch,
                );
                actor_action(
                    &layout.actor,
                    layout.actor_params(&params),
                    &normed,
                    &mut a_norm,
                    &mut scratch,
                );
                for (x, y) in a_raw.iter().zip(&a_norm) {
                    assert!((x - y).abs() < 1e-4, "{action_at:?}: actor {x} vs {y}");
                }
                for k in 0..3 {
                    let q_raw = critic_value(
                        &layout.critic,
                        layout.critic_params(&folded, k),
                        &raw,
                        &action,
                        &mut scratch,
                    );
                    let q_norm = critic_value(
                        &layout.critic,
                        layout.critic_params(&params, k),
                        &normed,
                        &action,
                        &mut scratch,
                    );
                    assert!(
                        (q_raw - q_norm).abs() < 1e-4,
                        "{action_at:?}: critic {k}: {q_raw} vs {q_norm}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_batch_is_normalized_in_its_states_only() {
        let mut rng = lnt_seeding::rng(1, &["test"], 2);
        let src = Minibatch::random(4, 3, 2, &mut rng);
        let mut dst = Minibatch::new(4, 3, 2);
        let (shift, scale) = (vec![1.0, 0.0, -1.0], vec![0.5, 2.0, 1.0]);
        ObsStats::normalize_batch(&shift, &scale, &src, &mut dst);
        assert_eq!(
            (&dst.action, &dst.reward, &dst.bootstrap),
            (&src.action, &src.reward, &src.bootstrap)
        );
        for (i, (d, s)) in dst.obs.iter().zip(&src.obs).enumerate() {
            assert_eq!(*d, (s - shift[i % 3]) * scale[i % 3]);
        }
        for (i, (d, s)) in dst.next_obs.iter().zip(&src.next_obs).enumerate() {
            assert_eq!(*d, (s - shift[i % 3]) * scale[i % 3]);
        }
    }
}
