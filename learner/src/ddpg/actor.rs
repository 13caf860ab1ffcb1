//! The actor, batched: `π(s) = tanh(W3·f(W2·f(W1·s + b1) + b2) + b3)` with the hidden
//! activation `f` (tanh or ReLU), its forward pass and its backward pass to the weights.

use super::dense::{activation_backward, bias_activate, gemm, input_grad, layer_grads, view, view_mut};
use lnt_nn::layout::{Activation, MemberLayout};
use lnt_shared::profile;

/// The profile group of the layers' scopes.
const G: &str = "network layers";

/// Preallocated activations and gradients of the actor for batches of up to `capacity`.
#[derive(Clone, Debug)]
pub struct ActorWork {
    capacity: usize,
    h1: Vec<f32>,
    h2: Vec<f32>,
    /// `act × B`: the actions of the last forward pass.
    pub action: Vec<f32>,
    dz3: Vec<f32>,
    dz2: Vec<f32>,
    dz1: Vec<f32>,
}

impl ActorWork {
    /// Buffers for an actor of `layout` and batches of up to `capacity`.
    pub fn new(layout: &MemberLayout, capacity: usize) -> Self {
        let [l1, l2, l3] = &layout.layers;
        ActorWork {
            capacity,
            h1: vec![0.0; l1.outputs * capacity],
            h2: vec![0.0; l2.outputs * capacity],
            action: vec![0.0; l3.outputs * capacity],
            dz3: vec![0.0; l3.outputs * capacity],
            dz2: vec![0.0; l2.outputs * capacity],
            dz1: vec![0.0; l1.outputs * capacity],
        }
    }
}

/// Forward pass of the actor `p` on `b` observations (`obs × b`); the actions land in
/// `w.action[..act·b]`.
pub fn forward(layout: &MemberLayout, p: &[f32], obs: &[f32], b: usize, w: &mut ActorWork) {
    assert!(
        b <= w.capacity,
        "batch of {b} exceeds the actor's buffers ({})",
        w.capacity
    );
    let [l1, l2, l3] = &layout.layers;
    let layer = |l: &lnt_nn::Dense, x: &[f32], y: &mut [f32], f: Activation| {
        let wv = view(&p[l.weight_range()], l.outputs, l.inputs, l.outputs);
        gemm(
            view_mut(y, l.outputs, b, l.outputs),
            wv,
            view(x, l.inputs, b, l.inputs),
            false,
        );
        bias_activate(y, l.outputs, b, &p[l.bias_range()], f);
    };
    profile::timed(G, "actor layer 1 forward", || {
        layer(l1, obs, &mut w.h1, layout.hidden)
    });
    profile::timed(G, "actor layer 2 forward", || {
        layer(l2, &w.h1, &mut w.h2, layout.hidden)
    });
    profile::timed(G, "actor output forward", || {
        layer(l3, &w.h2, &mut w.action, Activation::Tanh)
    });
}

/// Backward pass to the weights, after [`forward`] on the same `obs`: writes `∂L/∂θ` into `g`
/// given `da = ∂L/∂a` (`act × b`).
pub fn backward(
    layout: &MemberLayout,
    p: &[f32],
    obs: &[f32],
    da: &[f32],
    b: usize,
    w: &mut ActorWork,
    g: &mut [f32],
) {
    let _s = profile::scope(G, "actor backward");
    let [l1, l2, l3] = &layout.layers;
    let (h1, h2, act) = (l1.outputs, l2.outputs, l3.outputs);
    w.dz3[..act * b].copy_from_slice(&da[..act * b]);
    activation_backward(&mut w.dz3, act, &w.action, act, act, b, Activation::Tanh);
    layer_grads(l3, g, &w.dz3, view(&w.h2, h2, b, h2));
    input_grad(&mut w.dz2, &p[l3.weight_range()], act, h2, &w.dz3, b);
    activation_backward(&mut w.dz2, h2, &w.h2, h2, h2, b, layout.hidden);
    // The two largest products of the pass are independent: run them side by side.
    rayon::join(
        || layer_grads(l2, g, &w.dz2, view(&w.h1, h1, b, h1)),
        || input_grad(&mut w.dz1, &p[l2.weight_range()], h2, h1, &w.dz2, b),
    );
    activation_backward(&mut w.dz1, h1, &w.h1, h1, h1, b, layout.hidden);
    layer_grads(l1, g, &w.dz1, view(obs, l1.inputs, b, l1.inputs));
}
