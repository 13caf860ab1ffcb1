//! One critic, batched: `Q(s, a) = w3·f(W2·[f(W1·s + b1); a] + b2) + b3` with the hidden
//! activation `f` (tanh or ReLU), its forward
//! pass, its backward pass to the weights, and its backward pass to the action (for the actor).
//!
//! The first layer writes straight into rows `0..h1` of the `(h1 + act) × B` input buffer of the
//! second layer and the actions are copied under it, so there is no concatenation. Only the
//! `h1` rows of the second layer's input gradient are formed for the weights, only the `act`
//! rows for the actor.

use super::dense::{activation_backward, bias_activate, gemm, input_grad, layer_grads, view, view_mut};
use lnt_nn::kernels::{dot, wide};
use lnt_nn::layout::MemberLayout;

/// Preallocated activations and gradients of one critic for batches of up to `capacity`.
#[derive(Clone, Debug)]
pub struct CriticWork {
    capacity: usize,
    /// `(h1 + act) × B`: tanh of layer 1, then the action.
    pub x2: Vec<f32>,
    /// `h2 × B`: tanh of layer 2.
    pub h2: Vec<f32>,
    /// `B`: the outputs.
    pub q: Vec<f32>,
    /// `h2 × B`: gradient at layer 2's pre-activation.
    dz2: Vec<f32>,
    /// `h1 × B`: gradient at layer 1's output, then pre-activation.
    dz1: Vec<f32>,
    /// `act × B`: gradient at the action.
    pub da: Vec<f32>,
}

impl CriticWork {
    /// Buffers for a critic of `layout` and batches of up to `capacity`.
    pub fn new(layout: &MemberLayout, capacity: usize) -> Self {
        let [l1, l2, _] = &layout.layers;
        let act = l2.inputs - l1.outputs;
        CriticWork {
            capacity,
            x2: vec![0.0; l2.inputs * capacity],
            h2: vec![0.0; l2.outputs * capacity],
            q: vec![0.0; capacity],
            dz2: vec![0.0; l2.outputs * capacity],
            dz1: vec![0.0; l1.outputs * capacity],
            da: vec![0.0; act * capacity],
        }
    }
}

/// Forward pass of the critic `p` on `b` samples: `obs` is `obs × b`, `action` is `act × b`.
/// Leaves the activations in `w` and the values in `w.q[..b]`.
pub fn forward(layout: &MemberLayout, p: &[f32], obs: &[f32], action: &[f32], b: usize, w: &mut CriticWork) {
    assert!(
        b <= w.capacity,
        "batch of {b} exceeds the critic's buffers ({})",
        w.capacity
    );
    let [l1, l2, l3] = &layout.layers;
    let (h1, ld, h2) = (l1.outputs, l2.inputs, l2.outputs);
    let act = ld - h1;
    let w1 = view(&p[l1.weight_range()], h1, l1.inputs, h1);
    gemm(
        view_mut(&mut w.x2, h1, b, ld),
        w1,
        view(obs, l1.inputs, b, l1.inputs),
        false,
    );
    bias_activate(&mut w.x2, ld, b, &p[l1.bias_range()], layout.hidden);
    for c in 0..b {
        w.x2[c * ld + h1..(c + 1) * ld].copy_from_slice(&action[c * act..(c + 1) * act]);
    }
    let w2 = view(&p[l2.weight_range()], h2, ld, h2);
    gemm(view_mut(&mut w.h2, h2, b, h2), w2, view(&w.x2, ld, b, ld), false);
    bias_activate(&mut w.h2, h2, b, &p[l2.bias_range()], layout.hidden);
    let w3 = &p[l3.weight_range()];
    for c in 0..b {
        w.q[c] = dot(w3, &w.h2[c * h2..(c + 1) * h2]) + p[l3.bias];
    }
}

/// `dz2 = (w3 ⊗ dq) ⊙ f'(h2)`, and the output layer's gradients into `g` when given.
fn head_backward(layout: &MemberLayout, p: &[f32], dq: &[f32], w: &mut CriticWork, g: Option<&mut [f32]>) {
    let [_, l2, l3] = &layout.layers;
    let h2 = l2.outputs;
    let b = dq.len();
    wide(|| {
        let w3 = &p[l3.weight_range()];
        for (dz, dq) in w.dz2.chunks_exact_mut(h2).zip(dq) {
            for (d, v) in dz.iter_mut().zip(w3) {
                *d = v * dq;
            }
        }
    });
    activation_backward(&mut w.dz2, h2, &w.h2, h2, h2, b, layout.hidden);
    wide(|| {
        if let Some(g) = g {
            let gw3 = &mut g[l3.weight_range()];
            gw3.fill(0.0);
            for (y, dq) in w.h2.chunks_exact(h2).zip(dq) {
                for (gw, y) in gw3.iter_mut().zip(y) {
                    *gw = dq.mul_add(*y, *gw);
                }
            }
            g[l3.bias] = dq.iter().sum();
        }
    })
}

/// Backward pass to the weights, after [`forward`] on the same `obs`: writes `∂L/∂θ` into `g`
/// (the critic's slice of the gradient arena) given `dq = ∂L/∂q` for each sample.
pub fn backward(
    layout: &MemberLayout,
    p: &[f32],
    obs: &[f32],
    dq: &[f32],
    w: &mut CriticWork,
    g: &mut [f32],
) {
    let [l1, l2, _] = &layout.layers;
    let (h1, ld, h2) = (l1.outputs, l2.inputs, l2.outputs);
    let b = dq.len();
    head_backward(layout, p, dq, w, Some(&mut *g));
    layer_grads(l2, g, &w.dz2, view(&w.x2, ld, b, ld));
    // dH1 = W2[:, ..h1]ᵀ · dZ2, then through tanh.
    input_grad(&mut w.dz1, &p[l2.weight_range()], h2, h1, &w.dz2, b);
    activation_backward(&mut w.dz1, h1, &w.x2, ld, h1, b, layout.hidden);
    layer_grads(l1, g, &w.dz1, view(obs, l1.inputs, b, l1.inputs));
}

/// Backward pass to the action, after [`forward`]: writes `∂L/∂a` (`act × b`) into `w.da`
/// given `dq = ∂L/∂q` for each sample.
pub fn backward_to_action(layout: &MemberLayout, p: &[f32], dq: &[f32], w: &mut CriticWork) {
    let [l1, l2, _] = &layout.layers;
    let (h1, h2) = (l1.outputs, l2.outputs);
    let act = l2.inputs - h1;
    let b = dq.len();
    head_backward(layout, p, dq, w, None);
    input_grad(&mut w.da, &p[l2.weight_range()][h1 * h2..], h2, act, &w.dz2, b);
}
