//! The reset ensemble's `Q(s, a)` at batch 1, for the abort check before every forward action.
//!
//! The check is bound by memory traffic: 20 paper-size critics hold 9.7 MB of f32 weights in
//! their second layers alone, far more than a core's L2 cache. [`QEnsemble`] keeps an int8 copy
//! of the weight matrices, one scale per row (biases and the output layer stay f32): 2.6 MB, a
//! quarter of the bytes, and with the critics split over two threads each core reads half of
//! it. The second layer, 94% of the work, also rounds its input to int8 and runs in exact integer
//! arithmetic ([`super::int8`], AVX-512 VNNI where the CPU has it). Each member's value comes with
//! a margin on `|Q_int8 − Q_f32|` ([`super::margin`]).
//!
//! [`QEnsemble::q_values_for_abort`] uses it to give **the f32 network's abort decision**: when
//! the fast folded value is farther from `Q_min` than the largest member margin (plus the fold's
//! own rounding), the decision is the f32 one; otherwise (and for any non-finite value) it
//! recomputes every member in f32. The whole design: `docs/design/inference.md`.

use super::infer::{Scratch, critic_value};
use super::int8::{QuadMatrix, quantize_vector};
use super::kernels::{dot, gemv, wide};
use super::layout::{ALIGN, ActionAt, Activation, AgentLayout, MemberLayout, NetDims};
use super::margin::{CriticMargin, F32_UNIT};
use super::tanh::tanh_in_place;
use super::value_offset::ValueOffset;
use lnt_controller::AbortRule;
use rayon::prelude::*;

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
    /// The int8 values were too close to `Q_min` (or not finite), so the f32 values were
    /// computed and written out instead.
    pub recomputed: bool,
}

/// Where each small f32 vector of a critic lives in its block of `small`.
#[derive(Clone, Copy, Debug)]
struct Offsets {
    scale1: usize,
    bias1: usize,
    scale2: usize,
    bias2: usize,
    w3: usize,
    b3: usize,
    len: usize,
}

impl Offsets {
    fn new(h1p: usize, h2p: usize) -> Self {
        let (scale1, bias1, scale2) = (0, h1p, 2 * h1p);
        let (bias2, w3, b3) = (scale2 + h2p, scale2 + 2 * h2p, scale2 + 3 * h2p);
        Offsets {
            scale1,
            bias1,
            scale2,
            bias2,
            w3,
            b3,
            len: b3 + ALIGN,
        }
    }
}

/// Quantises the column-major `m × n` matrix `w` row by row into `q` (column stride `m_pad`,
/// input `j` at column `col(j)`), writing each row's scale `max_j |W_ij| / 127` into `scale`.
fn quantize(
    w: &[f32],
    m: usize,
    n: usize,
    m_pad: usize,
    col: impl Fn(usize) -> usize,
    q: &mut [i8],
    scale: &mut [f32],
) {
    for i in 0..m {
        let max = (0..n).map(|j| w[i + j * m].abs()).fold(0.0f32, f32::max);
        let s = max / 127.0;
        scale[i] = s;
        for j in 0..n {
            let v = if s > 0.0 { (w[i + j * m] / s).round() } else { 0.0 };
            q[i + col(j) * m_pad] = v.clamp(-127.0, 127.0) as i8;
        }
    }
}

/// The int8 copy of every critic, read-only once built.
#[derive(Clone, Debug)]
struct Quantized {
    dims: NetDims,
    h1p: usize,
    h2p: usize,
    /// Every critic's layer-1 weights, `h1p × obs` column-major.
    layer1: Vec<i8>,
    layer2: Vec<QuadMatrix>,
    small: Vec<f32>,
    at: Offsets,
    margins: Vec<CriticMargin>,
}

/// One critic's buffers and results.
#[derive(Clone, Debug)]
struct Slot {
    x2: Vec<f32>,
    x2q: Vec<i8>,
    acc: Vec<i32>,
    h2: Vec<f32>,
    scratch: Scratch,
    q: f32,
    margin: f64,
}

impl Quantized {
    fn new(layout: &AgentLayout, arena: &[f32]) -> Self {
        let d = layout.dims;
        let (h1p, h2p) = (pad(d.hidden1), pad(d.hidden2));
        let at = Offsets::new(h1p, h2p);
        let mut layer1 = vec![0i8; h1p * d.obs * layout.critics];
        let mut layer2 = Vec::with_capacity(layout.critics);
        let mut small = vec![0.0f32; at.len * layout.critics];
        let mut margins = Vec::with_capacity(layout.critics);
        for k in 0..layout.critics {
            let p = layout.critic_params(arena, k);
            let [l1, l2, l3] = &layout.critic.layers;
            let q1 = &mut layer1[k * h1p * d.obs..(k + 1) * h1p * d.obs];
            let s = &mut small[k * at.len..(k + 1) * at.len];
            quantize(
                &p[l1.weight_range()],
                d.hidden1,
                d.obs,
                h1p,
                |j| j,
                q1,
                &mut s[at.scale1..at.bias1],
            );
            // Layer-2 inputs in the int8 copy: the padded h1, then the action.
            let col = |j: usize| if j < d.hidden1 { j } else { h1p + j - d.hidden1 };
            let (q2, scale2) =
                QuadMatrix::quantize(&p[l2.weight_range()], d.hidden2, l2.inputs, h1p + d.act, col);
            s[at.scale2..at.scale2 + h2p].copy_from_slice(&scale2);
            s[at.bias1..at.bias1 + d.hidden1].copy_from_slice(&p[l1.bias_range()]);
            s[at.bias2..at.bias2 + d.hidden2].copy_from_slice(&p[l2.bias_range()]);
            s[at.w3..at.w3 + d.hidden2].copy_from_slice(&p[l3.weight_range()]);
            s[at.b3] = p[l3.bias];
            let scale1 = &s[at.scale1..at.scale1 + d.hidden1];
            margins.push(CriticMargin::new(&layout.critic, p, scale1, &scale2[..d.hidden2]));
            layer2.push(q2);
        }
        Quantized {
            dims: d,
            h1p,
            h2p,
            layer1,
            layer2,
            small,
            at,
            margins,
        }
    }

    fn slot(&self) -> Slot {
        Slot {
            x2: vec![0.0; self.h1p + self.dims.act],
            x2q: vec![0; self.layer2[0].inputs()],
            acc: vec![0; self.h2p],
            h2: vec![0.0; self.h2p],
            scratch: Scratch::new(self.dims),
            q: 0.0,
            margin: 0.0,
        }
    }

    /// Critic `k`'s int8 value and margin at `(obs, action)`, into `slot`.
    fn evaluate(&self, k: usize, obs: &[f32], action: &[f32], obs_norm2: f64, slot: &mut Slot) {
        let (h1p, h2p, at) = (self.h1p, self.h2p, self.at);
        let q1 = &self.layer1[k * h1p * self.dims.obs..(k + 1) * h1p * self.dims.obs];
        let s = &self.small[k * at.len..(k + 1) * at.len];
        // y = tanh(scale ⊙ y + bias).
        let finish = |y: &mut [f32], scale: &[f32], bias: &[f32]| {
            wide(|| {
                for ((y, sc), b) in y.iter_mut().zip(scale).zip(bias) {
                    *y = y.mul_add(*sc, *b);
                }
                tanh_in_place(y);
            })
        };
        let (x_h1, x_act) = slot.x2.split_at_mut(h1p);
        x_h1.fill(0.0);
        gemv(x_h1, q1, obs);
        finish(x_h1, &s[at.scale1..], &s[at.bias1..]);
        x_act.copy_from_slice(action);
        let x2_scale = quantize_vector(&slot.x2, &mut slot.x2q);
        self.layer2[k].mul(&slot.x2q, &mut slot.acc);
        for (h, a) in slot.h2.iter_mut().zip(&slot.acc) {
            *h = *a as f32 * x2_scale;
        }
        finish(&mut slot.h2, &s[at.scale2..], &s[at.bias2..]);
        let w3 = &s[at.w3..at.w3 + h2p];
        slot.q = dot(w3, &slot.h2) + s[at.b3];
        let x2_norm2 = f64::from(dot(&slot.x2, &slot.x2));
        slot.margin = self.margins[k].margin(w3, &slot.h2, obs_norm2, x2_norm2, x2_scale);
    }
}

/// Runs `f` on every critic's slot, spread over the current rayon pool when `parallel`.
fn for_each_slot(slots: &mut [Slot], parallel: bool, f: impl Fn(usize, &mut Slot) + Sync + Send) {
    if parallel {
        slots.par_iter_mut().enumerate().for_each(|(k, s)| f(k, s));
    } else {
        slots.iter_mut().enumerate().for_each(|(k, s)| f(k, s));
    }
}

/// `K` critics for batch-1 `Q(s, a)`: the f32 parameters and an int8 copy of their weights.
#[derive(Clone, Debug)]
pub struct QEnsemble {
    layout: MemberLayout,
    exact: Vec<f32>,
    quantized: Quantized,
    slots: Vec<Slot>,
    parallel: bool,
    offset: Option<ValueOffset>,
}

impl QEnsemble {
    /// The critics of the agent arena `arena` (laid out by `layout`), with their int8 copy.
    /// Evaluates the critics one after the other; see [`QEnsemble::set_parallel`].
    pub fn new(layout: &AgentLayout, arena: &[f32]) -> Self {
        assert!(
            layout.hidden() == Activation::Tanh && layout.critic.action_at == ActionAt::Layer2,
            "the int8 ensemble and its margin are for the paper's critics (the reset agent's configuration is checked for it)"
        );
        let quantized = Quantized::new(layout, arena);
        let slot = quantized.slot();
        let start = layout.critic_offset(0);
        QEnsemble {
            layout: layout.critic,
            exact: arena[start..start + layout.critics * layout.critic.len].to_vec(),
            quantized,
            slots: vec![slot; layout.critics],
            parallel: false,
            offset: None,
        }
    }

    /// Every value this ensemble reports gets `offset(obs)` added (each member's in f32, on
    /// both paths, so the abort decision stays the f32 network's).
    pub fn with_offset(mut self, offset: Option<ValueOffset>) -> Self {
        self.offset = offset;
        self
    }

    /// The offset added to every value in the state `obs` (0 without one).
    fn offset_at(&self, obs: &[f32]) -> Option<f32> {
        self.offset.as_ref().map(|f| f.at(obs))
    }

    /// The slots' values, each plus the offset `c`, into `out` (cleared first).
    fn write_values(&self, c: Option<f32>, out: &mut Vec<f32>) {
        out.clear();
        match c {
            None => out.extend(self.slots.iter().map(|s| s.q)),
            Some(c) => out.extend(self.slots.iter().map(|s| s.q + c)),
        }
    }

    /// Whether to spread the critics over the current rayon pool (each core then reads only its
    /// share of the weights). The values are the same either way.
    pub fn set_parallel(&mut self, parallel: bool) {
        self.parallel = parallel;
    }

    /// `K`, the number of critics.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Whether there are no critics.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Every critic's f32 `Q(obs, action)`, written into `out` (cleared first).
    pub fn q_values_exact(&mut self, obs: &[f32], action: &[f32], out: &mut Vec<f32>) {
        self.evaluate_exact(obs, action);
        self.write_values(self.offset_at(obs), out);
    }

    /// Every critic's f32 value (without the offset) into its slot.
    fn evaluate_exact(&mut self, obs: &[f32], action: &[f32]) {
        let (layout, exact) = (self.layout, &self.exact);
        let run = |k: usize, s: &mut Slot| {
            s.q = critic_value(
                &layout,
                &exact[k * layout.len..(k + 1) * layout.len],
                obs,
                action,
                &mut s.scratch,
            );
        };
        for_each_slot(&mut self.slots, self.parallel, run);
    }

    /// Every critic's `Q(obs, action)` from the int8 weights, written into `out` (cleared
    /// first). Returns the largest member's margin on `|Q_int8 − Q_f32|`.
    pub fn q_values_fast(&mut self, obs: &[f32], action: &[f32], out: &mut Vec<f32>) -> f32 {
        let margin = self.evaluate_fast(obs, action);
        self.write_values(self.offset_at(obs), out);
        margin
    }

    /// Every critic's int8 value (without the offset) into its slot; returns the largest margin.
    fn evaluate_fast(&mut self, obs: &[f32], action: &[f32]) -> f32 {
        let obs_norm2 = f64::from(dot(obs, obs));
        let quantized = &self.quantized;
        let run = |k: usize, s: &mut Slot| quantized.evaluate(k, obs, action, obs_norm2, s);
        for_each_slot(&mut self.slots, self.parallel, run);
        // A NaN margin (a non-finite input) must survive the fold: it sends the check to f32.
        let nan_max = |m: f64, x: f64| {
            if m.is_nan() || x.is_nan() {
                f64::NAN
            } else {
                m.max(x)
            }
        };
        self.slots.iter().map(|s| s.margin).fold(0.0, nan_max) as f32
    }

    /// The reset ensemble's values for the controller's abort check: `rule.fold(out) < q_min`
    /// (NaN counting as below) is exactly the decision of the f32 network. `out` holds the int8
    /// values when they decide it, the f32 values otherwise.
    pub fn q_values_for_abort(
        &mut self,
        obs: &[f32],
        action: &[f32],
        rule: AbortRule,
        q_min: f32,
        out: &mut Vec<f32>,
    ) -> AbortCheck {
        let offset = self.offset_at(obs);
        let bound = f64::from(self.evaluate_fast(obs, action));
        self.write_values(offset, out);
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
            let margin = bound * 1.001 + 2.2 * self.slots.len() as f64 * F32_UNIT * (q_abs + bound);
            let gap = f64::from(folded) - f64::from(q_min);
            if gap.abs() > margin {
                return AbortCheck {
                    folded,
                    abort: gap < 0.0,
                    recomputed: false,
                };
            }
        }
        self.evaluate_exact(obs, action);
        self.write_values(offset, out);
        let (approved, folded) = rule.approves(out, q_min);
        AbortCheck {
            folded,
            abort: !approved,
            recomputed: true,
        }
    }
}

#[cfg(test)]
#[path = "ensemble_tests.rs"]
mod tests;
