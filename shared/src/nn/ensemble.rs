//! The reset ensemble's `Q(s, a)` at batch 1, for the abort check before every forward action.
//!
//! The check is bound by memory bandwidth (20 paper-size critics are 9.7 MB of f32 weights), so
//! [`QEnsemble`] keeps a bfloat16 copy of the weight matrices (biases and the output layer stay
//! f32) and halves the bytes read. Each member's value comes with a margin on `|Q_bf16 − Q_f32|`
//! ([`super::margin`]).
//!
//! [`QEnsemble::q_values_for_abort`] uses it to give **the f32 network's abort decision**: when
//! the fast folded value is farther from `Q_min` than the largest member margin (plus the fold's
//! own rounding), the decision is the f32 one; otherwise (and for any non-finite value) it
//! recomputes every member in f32.

use super::infer::{Scratch, critic_value};
use super::kernels::{Bf16, dot, gemv_acc};
use super::layout::{ALIGN, AgentLayout, MemberLayout, NetDims};
use super::margin::{CriticMargin, F32_UNIT};
use super::tanh::tanh_in_place;
use crate::lnt::AbortRule;

fn pad(n: usize) -> usize {
    n.div_ceil(ALIGN) * ALIGN
}

/// What [`QEnsemble::q_values_for_abort`] decided.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AbortCheck {
    /// The folded value of the values written out.
    pub folded: f32,
    /// `!(folded >= Q_min)`: the action is refused. Always the f32 network's decision.
    pub abort: bool,
    /// The bf16 values were too close to `Q_min` (or not finite), so the f32 values were computed
    /// and written out instead.
    pub recomputed: bool,
}

/// `K` critics for batch-1 `Q(s, a)`: the f32 parameters and a bf16 copy of their weights.
#[derive(Clone, Debug)]
pub struct QEnsemble {
    dims: NetDims,
    critics: usize,
    layout: MemberLayout,
    exact: Vec<f32>,
    h1p: usize,
    h2p: usize,
    weights: Vec<Bf16>,
    weights_len: usize,
    small: Vec<f32>,
    small_len: usize,
    margins: Vec<CriticMargin>,
    x2: Vec<f32>,
    h2: Vec<f32>,
    scratch: Scratch,
}

impl QEnsemble {
    /// The critics of the agent arena `arena` (laid out by `layout`), with their bf16 copy.
    pub fn new(layout: &AgentLayout, arena: &[f32]) -> Self {
        let d = layout.dims;
        let (h1p, h2p) = (pad(d.hidden1), pad(d.hidden2));
        let weights_len = h1p * d.obs + h2p * (h1p + d.act);
        let small_len = h1p + 2 * h2p + ALIGN;
        let mut weights = vec![Bf16::default(); weights_len * layout.critics];
        let mut small = vec![0.0f32; small_len * layout.critics];
        let mut margins = Vec::with_capacity(layout.critics);
        for k in 0..layout.critics {
            let p = layout.critic_params(arena, k);
            let [l1, l2, l3] = &layout.critic.layers;
            let (w1, w2) = weights[k * weights_len..(k + 1) * weights_len].split_at_mut(h1p * d.obs);
            let s = &mut small[k * small_len..(k + 1) * small_len];
            for j in 0..d.obs {
                for i in 0..d.hidden1 {
                    w1[i + j * h1p] = Bf16::from_f32(p[l1.weight + i + j * d.hidden1]);
                }
            }
            for j in 0..d.hidden1 + d.act {
                // Layer-2 inputs in the bf16 copy: the padded h1, then the action.
                let col = if j < d.hidden1 { j } else { h1p + j - d.hidden1 };
                for i in 0..d.hidden2 {
                    w2[i + col * h2p] = Bf16::from_f32(p[l2.weight + i + j * d.hidden2]);
                }
            }
            s[..d.hidden1].copy_from_slice(&p[l1.bias_range()]);
            s[h1p..h1p + d.hidden2].copy_from_slice(&p[l2.bias_range()]);
            s[h1p + h2p..h1p + h2p + d.hidden2].copy_from_slice(&p[l3.weight_range()]);
            s[h1p + 2 * h2p] = p[l3.bias];
            margins.push(CriticMargin::new(&layout.critic, p));
        }
        let start = layout.critic_offset(0);
        QEnsemble {
            dims: d,
            critics: layout.critics,
            layout: layout.critic,
            exact: arena[start..start + layout.critics * layout.critic.len].to_vec(),
            h1p,
            h2p,
            weights,
            weights_len,
            small,
            small_len,
            margins,
            x2: vec![0.0; h1p + d.act],
            h2: vec![0.0; h2p],
            scratch: Scratch::new(d),
        }
    }

    /// `K`, the number of critics.
    pub fn len(&self) -> usize {
        self.critics
    }

    /// Whether there are no critics.
    pub fn is_empty(&self) -> bool {
        self.critics == 0
    }

    /// Every critic's f32 `Q(obs, action)`, written into `out` (cleared first).
    pub fn q_values_exact(&mut self, obs: &[f32], action: &[f32], out: &mut Vec<f32>) {
        out.clear();
        for k in 0..self.critics {
            let p = &self.exact[k * self.layout.len..(k + 1) * self.layout.len];
            out.push(critic_value(&self.layout, p, obs, action, &mut self.scratch));
        }
    }

    /// Every critic's `Q(obs, action)` from the bf16 weights, written into `out` (cleared first).
    /// Returns the largest member's margin on `|Q_bf16 − Q_f32|`.
    pub fn q_values_fast(&mut self, obs: &[f32], action: &[f32], out: &mut Vec<f32>) -> f32 {
        out.clear();
        let inf_norm2 = |x: &[f32]| x.iter().fold(1.0f64, |m, v| m.max(f64::from(v.abs()))).powi(2);
        let (s2, x2) = (inf_norm2(obs), inf_norm2(action));
        let (h1p, h2p, obs_n) = (self.h1p, self.h2p, self.dims.obs);
        let mut margin = 0.0f64;
        for k in 0..self.critics {
            let w = &self.weights[k * self.weights_len..(k + 1) * self.weights_len];
            let (w1, w2) = w.split_at(h1p * obs_n);
            let s = &self.small[k * self.small_len..(k + 1) * self.small_len];
            let (x_h1, x_act) = self.x2.split_at_mut(h1p);
            x_h1.copy_from_slice(&s[..h1p]);
            gemv_acc(x_h1, w1, obs);
            tanh_in_place(x_h1);
            x_act.copy_from_slice(action);
            self.h2.copy_from_slice(&s[h1p..h1p + h2p]);
            gemv_acc(&mut self.h2, w2, &self.x2);
            tanh_in_place(&mut self.h2);
            let w3 = &s[h1p + h2p..h1p + 2 * h2p];
            out.push(dot(w3, &self.h2) + s[h1p + 2 * h2p]);
            margin = margin.max(self.margins[k].margin(w3, &self.h2, s2, x2));
        }
        margin as f32
    }

    /// The reset ensemble's values for the controller's abort check: `rule.fold(out) < q_min`
    /// (NaN counting as below) is exactly the decision of the f32 network. `out` holds the bf16
    /// values when they decide it, the f32 values otherwise.
    pub fn q_values_for_abort(
        &mut self,
        obs: &[f32],
        action: &[f32],
        rule: AbortRule,
        q_min: f32,
        out: &mut Vec<f32>,
    ) -> AbortCheck {
        let bound = f64::from(self.q_values_fast(obs, action, out));
        let folded = rule.fold(out);
        if rule == AbortRule::None {
            return AbortCheck {
                folded,
                abort: false,
                recomputed: false,
            };
        }
        if folded.is_finite() && bound.is_finite() {
            let q_abs = out.iter().fold(0.0f64, |m, v| m.max(f64::from(v.abs())));
            // The fold's own rounding differs between the two paths too.
            let margin = bound * 1.001 + 2.2 * self.critics as f64 * F32_UNIT * (q_abs + bound);
            let gap = f64::from(folded) - f64::from(q_min);
            if gap.abs() > margin {
                return AbortCheck {
                    folded,
                    abort: gap < 0.0,
                    recomputed: false,
                };
            }
        }
        self.q_values_exact(obs, action, out);
        let folded = rule.fold(out);
        AbortCheck {
            folded,
            abort: !(folded >= q_min),
            recomputed: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::seeding;
    use rand::Rng as _;

    /// An arena with weights uniform in `±scale/√fan_in`, biases in `±0.5`.
    fn random_arena(layout: &AgentLayout, scale: f32, seed: u64) -> Vec<f32> {
        let mut rng = seeding::rng(seed, &["test", "arena"], 0);
        let mut p = vec![0.0f32; layout.len()];
        for k in 0..layout.critics {
            let at = layout.critic_offset(k);
            for l in &layout.critic.layers {
                let w = scale / (l.inputs as f32).sqrt();
                for i in l.weight_range() {
                    p[at + i] = rng.random_range(-w..w);
                }
                for i in l.bias_range() {
                    p[at + i] = rng.random_range(-0.5..0.5);
                }
            }
        }
        p
    }

    #[test]
    fn bf16_values_stay_within_the_bound_and_decisions_equal_f32() {
        let dims = NetDims::paper(20, 6);
        let layout = AgentLayout::new(dims, 5);
        let mut rng = seeding::rng(3, &["test", "inputs"], 0);
        let (mut fast, mut exact) = (Vec::new(), Vec::new());
        let mut worst_ratio = 0.0f64;
        // Scale 1 is like a fresh network; 4 and 12 are like trained ones with large weights.
        for (seed, scale) in [(1, 1.0), (2, 4.0), (3, 12.0)] {
            let p = random_arena(&layout, scale, seed);
            let mut ens = QEnsemble::new(&layout, &p);
            let mut per_scale = 0.0f64;
            for _ in 0..200 {
                let obs: Vec<f32> = (0..dims.obs).map(|_| rng.random_range(-3.0..3.0)).collect();
                let act: Vec<f32> = (0..dims.act).map(|_| rng.random_range(-1.0..1.0)).collect();
                let bound = ens.q_values_fast(&obs, &act, &mut fast);
                ens.q_values_exact(&obs, &act, &mut exact);
                for (f, e) in fast.iter().zip(&exact) {
                    let err = f64::from((f - e).abs());
                    assert!(err <= f64::from(bound), "|{f} - {e}| > {bound}");
                    worst_ratio = worst_ratio.max(err / f64::from(bound));
                    per_scale = per_scale.max(err / f64::from(bound));
                }
                for rule in [AbortRule::Min, AbortRule::Mean, AbortRule::Max] {
                    let truth = rule.fold(&exact);
                    for off in [-2.0, -1.0, -0.5, -1e-3, 0.0, 1e-3, 0.5, 1.0, 2.0] {
                        let q_min = truth + off * bound;
                        let check = ens.q_values_for_abort(&obs, &act, rule, q_min, &mut fast);
                        assert_eq!(check.abort, !(truth >= q_min), "{rule} at {q_min}: {check:?}");
                        assert_eq!(check.abort, !(rule.fold(&fast) >= q_min));
                        if off.abs() >= 2.0 {
                            assert!(!check.recomputed, "a clear case was recomputed: {check:?}");
                        }
                    }
                }
            }
            println!("scale {scale}: largest |Q_bf16 - Q_f32| / margin {per_scale}");
        }
        // The margin must not be vacuous either.
        assert!(
            worst_ratio > 0.02,
            "the largest error is only {worst_ratio} of the margin"
        );
        println!("largest |Q_bf16 - Q_f32| / margin: {worst_ratio}");
    }

    #[test]
    fn non_finite_values_are_decided_in_f32_and_none_never_aborts() {
        let layout = AgentLayout::new(NetDims::paper(4, 2), 3);
        let p = random_arena(&layout, 1.0, 9);
        let mut ens = QEnsemble::new(&layout, &p);
        let mut out = Vec::new();
        let check = ens.q_values_for_abort(
            &[f32::NAN, 0.0, 0.0, 0.0],
            &[0.0, 0.0],
            AbortRule::Min,
            0.0,
            &mut out,
        );
        assert!(check.abort && check.recomputed);
        let check = ens.q_values_for_abort(&[0.0; 4], &[0.0, 0.0], AbortRule::None, 1e9, &mut out);
        assert!(!check.abort && !check.recomputed && out.len() == 3);
        assert_eq!(ens.len(), 3);
    }
}
