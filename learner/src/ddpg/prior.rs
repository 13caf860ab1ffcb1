//! Randomized prior functions (Osband, Aslanides & Cassirer 2018) inside each critic.
//!
//! With `prior_units` P > 0 the first P units of both hidden layers of every critic form a
//! fixed random network of their own: their weights are drawn once and never trained, they read
//! only the input (and the action) and each other, and their output weights are frozen at
//! `prior_scale`-sized values. So each critic computes `Q_k(s, a) = f_k(s, a) + p_k(s, a)` with
//! a trainable `f_k` (the other units, which may also read the prior's first-layer units as
//! fixed random features) and an untrained prior `p_k` of its own. Where the replay holds data
//! the trained part fits the TD targets minus the prior, so the members agree; where it holds
//! little their priors make them disagree, and a pessimistic fold (the abort check's `min`)
//! reads that disagreement as danger.
//!
//! The prior lives in the ordinary layout, so the snapshot, the actors' abort check and the
//! actor's gradient through the critics see it unchanged. Training skips it through a mask on
//! the gradient ([`frozen_mask`]): Adam's moments stay 0 there, so the frozen weights and their
//! target copies never move.

use lnt_nn::layout::{ActionAt, MemberLayout};
use lnt_seeding as seeding;
use rand::Rng as _;

/// The critic's columns of layer 2 that feed the prior's second-layer units: the prior's own
/// first-layer units, and the action where it joins at layer 2.
fn prior_reads(layout: &MemberLayout, units: usize, column: usize) -> bool {
    let h1 = layout.layers[0].outputs;
    column < units || (layout.action_at == ActionAt::Layer2 && column >= h1)
}

/// 1 for every trained parameter of a critic, 0 for the prior's frozen ones (padding included,
/// as 1: its gradient is 0).
pub fn frozen_mask(layout: &MemberLayout, units: usize) -> Vec<f32> {
    let mut mask = vec![1.0f32; layout.len];
    let [l1, l2, l3] = &layout.layers;
    for l in [l1, l2] {
        for j in 0..l.inputs {
            let col = l.weight + j * l.outputs;
            mask[col..col + units].fill(0.0);
        }
        mask[l.bias..l.bias + units].fill(0.0);
    }
    // The output layer: the prior's units' weights (a 1 × h2 matrix).
    mask[l3.weight..l3.weight + units].fill(0.0);
    mask
}

/// Draws critic `member`'s prior into `p` (already initialised as an ordinary critic, whose
/// first-layer prior units keep their draws): its second-layer units read only the prior's
/// first-layer units and the action, `U(±1/√fan_in)` over those; its output weights
/// `U(±scale·√(3/P))`, a standard deviation of `scale/√P` each, so the prior's value has a
/// standard deviation of `scale` times the RMS of its second-layer units.
pub fn init_prior(layout: &MemberLayout, units: usize, scale: f32, p: &mut [f32], seed: u64, member: u64) {
    let mut rng = seeding::rng(seed, &["ddpg", "prior"], member);
    let [_, l2, l3] = &layout.layers;
    let fan_in = (0..l2.inputs).filter(|&j| prior_reads(layout, units, j)).count();
    let bound = 1.0 / (fan_in as f32).sqrt();
    for j in 0..l2.inputs {
        let col = l2.weight + j * l2.outputs;
        for w in &mut p[col..col + units] {
            *w = if prior_reads(layout, units, j) {
                rng.random_range(-bound..bound)
            } else {
                0.0
            };
        }
    }
    for b in &mut p[l2.bias..l2.bias + units] {
        *b = rng.random_range(-bound..bound);
    }
    // At scale 0 the prior is silent and only takes units from training: its output weights are
    // zero (an empty range has no draw; these are the stream's last draws).
    let out = scale * (3.0 / units as f32).sqrt();
    for w in &mut p[l3.weight..l3.weight + units] {
        *w = if out > 0.0 {
            rng.random_range(-out..out)
        } else {
            0.0
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lnt_nn::layout::{Activation, AgentLayout, NetDims};

    fn critic(action_at: ActionAt) -> MemberLayout {
        let dims = NetDims {
            obs: 3,
            act: 2,
            hidden1: 6,
            hidden2: 5,
        };
        AgentLayout::with_networks(dims, 1, Activation::Tanh, action_at).critic
    }

    /// The prior's value, from its frozen parameters alone, in f64.
    fn prior_value(layout: &MemberLayout, units: usize, p: &[f32], obs: &[f64], act: &[f64]) -> f64 {
        let [l1, l2, l3] = &layout.layers;
        let x1: Vec<f64> = match layout.action_at {
            ActionAt::Layer1 => obs.iter().chain(act).copied().collect(),
            ActionAt::Layer2 => obs.to_vec(),
        };
        let w = |l: &lnt_nn::Dense, i: usize, j: usize| f64::from(p[l.weight + j * l.outputs + i]);
        let h1: Vec<f64> = (0..units)
            .map(|i| {
                let z: f64 = (0..l1.inputs).map(|j| w(l1, i, j) * x1[j]).sum();
                (z + f64::from(p[l1.bias + i])).tanh()
            })
            .collect();
        let h2: Vec<f64> = (0..units)
            .map(|i| {
                let mut z: f64 = (0..units).map(|j| w(l2, i, j) * h1[j]).sum();
                if layout.action_at == ActionAt::Layer2 {
                    z += (0..act.len())
                        .map(|a| w(l2, i, l1.outputs + a) * act[a])
                        .sum::<f64>();
                }
                (z + f64::from(p[l2.bias + i])).tanh()
            })
            .collect();
        (0..units).map(|j| w(l3, 0, j) * h2[j]).sum()
    }

    #[test]
    fn the_mask_freezes_exactly_the_priors_parameters() {
        for at in [ActionAt::Layer1, ActionAt::Layer2] {
            let l = critic(at);
            let mask = frozen_mask(&l, 2);
            let [l1, l2, l3] = &l.layers;
            // Layer 1: 2 of 6 rows over every input, and 2 biases.
            let frozen1 = 2 * l1.inputs + 2;
            // Layer 2: 2 of 5 rows over every input, and 2 biases; the output: 2 weights.
            let frozen2 = 2 * l2.inputs + 2;
            let zeros = mask.iter().filter(|&&m| m == 0.0).count();
            assert_eq!(zeros, frozen1 + frozen2 + 2, "{at:?}");
            assert_eq!(mask[l3.bias], 1.0, "the output bias trains");
            assert_eq!(mask[l1.weight + 2], 1.0, "row 2 of layer 1 trains");
            assert_eq!(mask[l2.weight + l2.outputs + 1], 0.0, "W2[1, 1] is the prior's");
        }
    }

    #[test]
    fn the_prior_reads_only_itself_and_the_action() {
        for at in [ActionAt::Layer1, ActionAt::Layer2] {
            let l = critic(at);
            let mut p = vec![0.5f32; l.len];
            init_prior(&l, 2, 10.0, &mut p, 7, 1);
            let l2 = &l.layers[1];
            for j in 2..l.layers[0].outputs {
                for i in 0..2 {
                    assert_eq!(p[l2.weight + j * l2.outputs + i], 0.0, "W2[{i}, {j}] must be 0");
                }
            }
            // Its value does not change when every trained parameter does.
            let (obs, act) = ([0.3, -1.2, 0.7], [0.4, -0.9]);
            let before = prior_value(&l, 2, &p, &obs, &act);
            let mask = frozen_mask(&l, 2);
            let mut q = p.clone();
            for (x, m) in q.iter_mut().zip(&mask) {
                if *m == 1.0 {
                    *x = -3.0;
                }
            }
            assert_eq!(prior_value(&l, 2, &q, &obs, &act), before);
            assert!(before.abs() > 1e-3, "a prior of scale 10 is not flat: {before}");
        }
    }

    #[test]
    fn members_draw_different_priors() {
        let l = critic(ActionAt::Layer2);
        let (mut a, mut b) = (vec![0.0f32; l.len], vec![0.0f32; l.len]);
        init_prior(&l, 2, 10.0, &mut a, 7, 1);
        init_prior(&l, 2, 10.0, &mut b, 7, 2);
        assert_ne!(a, b);
    }

    #[test]
    fn a_prior_of_scale_zero_is_silent_and_draws_its_hidden_units_as_before() {
        let l = critic(ActionAt::Layer2);
        let (mut silent, mut loud) = (vec![0.5f32; l.len], vec![0.5f32; l.len]);
        init_prior(&l, 2, 0.0, &mut silent, 7, 1);
        init_prior(&l, 2, 10.0, &mut loud, 7, 1);
        let l3 = &l.layers[2];
        assert_eq!(&silent[l3.weight..l3.weight + 2], &[0.0, 0.0]);
        assert_eq!(prior_value(&l, 2, &silent, &[0.3, -1.2, 0.7], &[0.4, -0.9]), 0.0);
        assert_eq!(
            &silent[..l3.weight],
            &loud[..l3.weight],
            "the hidden units' draws"
        );
    }
}
