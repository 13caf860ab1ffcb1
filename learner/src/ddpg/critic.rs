//! One critic, batched: `Q(s, a) = w3·f(W2·[f(W1·s + b1); a] + b2) + b3` with the hidden
//! activation `f` (tanh or ReLU), its forward
//! pass, its backward pass to the weights, and its backward pass to the action (for the actor).
//!
//! The first layer writes straight into rows `0..h1` of the `(h1 + act) × B` input buffer of the
//! second layer and the actions are copied under it, so there is no concatenation. Only the
//! `h1` rows of the second layer's input gradient are formed for the weights, only the `act`
//! rows for the actor. A critic that takes the action at layer 1 (`ActionAt::Layer1`) copies
//! observations and actions into one `(obs + act) × B` input instead, and its gradient at the
//! action comes from the first layer.

use super::dense::{activation_backward, bias_activate, gemm, input_grad, layer_grads, view, view_mut};
use lnt_nn::kernels::{dot, wide};
use lnt_shared::profile;
use std::ops::Range;

/// The profile group of the layers' scopes.
const G: &str = "network layers";
use lnt_nn::layout::{ActionAt, MemberLayout};

/// Preallocated activations and gradients of one critic for batches of up to `capacity`.
#[derive(Clone, Debug)]
pub struct CriticWork {
    capacity: usize,
    /// The action size.
    act: usize,
    /// `(obs + act) × B`: the first layer's input, for a critic with the action at layer 1.
    x1: Vec<f32>,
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
    /// Buffers for a critic of `layout` taking `act` actions, for batches of up to `capacity`.
    pub fn new(layout: &MemberLayout, act: usize, capacity: usize) -> Self {
        let [l1, l2, _] = &layout.layers;
        let x1 = match layout.action_at {
            ActionAt::Layer1 => l1.inputs * capacity,
            ActionAt::Layer2 => 0,
        };
        CriticWork {
            capacity,
            act,
            x1: vec![0.0; x1],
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
    let (h1, ld, h2, act) = (l1.outputs, l2.inputs, l2.outputs, w.act);
    let s = profile::scope(G, "critic layer 1 forward");
    let w1 = view(&p[l1.weight_range()], h1, l1.inputs, h1);
    let input = match layout.action_at {
        ActionAt::Layer2 => obs,
        ActionAt::Layer1 => {
            let (n, o) = (l1.inputs, l1.inputs - act);
            for c in 0..b {
                w.x1[c * n..c * n + o].copy_from_slice(&obs[c * o..(c + 1) * o]);
                w.x1[c * n + o..(c + 1) * n].copy_from_slice(&action[c * act..(c + 1) * act]);
            }
            &w.x1[..n * b]
        }
    };
    gemm(
        view_mut(&mut w.x2, h1, b, ld),
        w1,
        view(input, l1.inputs, b, l1.inputs),
        false,
    );
    bias_activate(&mut w.x2, ld, b, &p[l1.bias_range()], layout.hidden);
    if layout.action_at == ActionAt::Layer2 {
        for c in 0..b {
            w.x2[c * ld + h1..(c + 1) * ld].copy_from_slice(&action[c * act..(c + 1) * act]);
        }
    }
    drop(s);
    let s = profile::scope(G, "critic layer 2 forward");
    let w2 = view(&p[l2.weight_range()], h2, ld, h2);
    gemm(view_mut(&mut w.h2, h2, b, h2), w2, view(&w.x2, ld, b, ld), false);
    bias_activate(&mut w.h2, h2, b, &p[l2.bias_range()], layout.hidden);
    drop(s);
    let _s = profile::scope(G, "critic output forward");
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
    let _s = profile::scope(G, "critic output backward");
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
///
/// `step(span, p, g)` is called once per layer, output layer first, as soon as that layer's
/// gradient is complete and its weights are no longer read: `span` is the layer's range in the
/// member (padding included), `p` and `g` its slices. An element-wise optimizer step there sees
/// the same values as one after the whole pass, while the layer's gradient is still in cache.
pub fn backward(
    layout: &MemberLayout,
    p: &mut [f32],
    obs: &[f32],
    dq: &[f32],
    w: &mut CriticWork,
    g: &mut [f32],
    mut step: impl FnMut(Range<usize>, &mut [f32], &[f32]),
) {
    let [l1, l2, _] = &layout.layers;
    let (h1, ld, h2) = (l1.outputs, l2.inputs, l2.outputs);
    let b = dq.len();
    head_backward(layout, p, dq, w, Some(&mut *g));
    let span = layout.layer_span(2);
    step(span.clone(), &mut p[span.clone()], &g[span]);
    // dH1 = W2[:, ..h1]ᵀ · dZ2 (before layer 2 steps), then through tanh.
    let s = profile::scope(G, "critic layer 2 backward: input");
    input_grad(&mut w.dz1, &p[l2.weight_range()], h2, h1, &w.dz2, b);
    activation_backward(&mut w.dz1, h1, &w.x2, ld, h1, b, layout.hidden);
    drop(s);
    let s = profile::scope(G, "critic layer 2 backward: weights");
    layer_grads(l2, g, &w.dz2, view(&w.x2, ld, b, ld));
    drop(s);
    let span = layout.layer_span(1);
    step(span.clone(), &mut p[span.clone()], &g[span]);
    let s = profile::scope(G, "critic layer 1 backward");
    let input = match layout.action_at {
        ActionAt::Layer2 => obs,
        ActionAt::Layer1 => &w.x1[..l1.inputs * b],
    };
    layer_grads(l1, g, &w.dz1, view(input, l1.inputs, b, l1.inputs));
    drop(s);
    let span = layout.layer_span(0);
    step(span.clone(), &mut p[span.clone()], &g[span]);
}

/// Backward pass to the action, after [`forward`]: writes `∂L/∂a` (`act × b`) into `w.da`
/// given `dq = ∂L/∂q` for each sample.
pub fn backward_to_action(layout: &MemberLayout, p: &[f32], dq: &[f32], w: &mut CriticWork) {
    let [l1, l2, _] = &layout.layers;
    let (h1, h2, act) = (l1.outputs, l2.outputs, w.act);
    let b = dq.len();
    head_backward(layout, p, dq, w, None);
    let _s = profile::scope(G, "critic backward to the action");
    match layout.action_at {
        ActionAt::Layer2 => input_grad(&mut w.da, &p[l2.weight_range()][h1 * h2..], h2, act, &w.dz2, b),
        ActionAt::Layer1 => {
            // Back through layer 2 and the first activation, then the action's columns of W1.
            input_grad(&mut w.dz1, &p[l2.weight_range()], h2, h1, &w.dz2, b);
            activation_backward(&mut w.dz1, h1, &w.x2, h1, h1, b, layout.hidden);
            let obs = l1.inputs - act;
            input_grad(&mut w.da, &p[l1.weight_range()][obs * h1..], h1, act, &w.dz1, b);
        }
    }
}
