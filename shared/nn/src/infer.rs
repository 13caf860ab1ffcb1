//! Batch-1 inference in f32: the policy's action and one critic's `Q(s, a)`, read straight from a
//! member's slice of an agent arena ([`super::layout`]).

use super::kernels::{dot, gemv, wide};
use super::layout::{ActionAt, Activation, AgentLayout, Dense, MemberLayout, NetDims};
use super::tanh::tanh_in_place;

/// Buffers for one batch-1 forward pass (allocate once, reuse every call).
#[derive(Clone, Debug)]
pub struct Scratch {
    x1: Vec<f32>,
    h1: Vec<f32>,
    x2: Vec<f32>,
    h2: Vec<f32>,
}

impl Scratch {
    /// Buffers for networks of sizes `dims`.
    pub fn new(dims: NetDims) -> Self {
        Scratch {
            x1: vec![0.0; dims.obs + dims.act],
            h1: vec![0.0; dims.hidden1],
            x2: vec![0.0; dims.hidden1 + dims.act],
            h2: vec![0.0; dims.hidden2],
        }
    }
}

/// `y = f(W·x + b)` for one layer of `params`.
fn dense(layer: &Dense, params: &[f32], x: &[f32], y: &mut [f32], f: Activation) {
    y.copy_from_slice(&params[layer.bias_range()]);
    gemv(y, &params[layer.weight_range()], x);
    match f {
        Activation::Tanh => wide(|| tanh_in_place(y)),
        Activation::Relu => y.iter_mut().for_each(|v| *v = v.max(0.0)),
    }
}

/// The actor's action for `obs`, written into `out` (`act` values in `[-1, 1]`). `params` is the
/// actor's slice of the arena.
pub fn actor_action(layout: &MemberLayout, params: &[f32], obs: &[f32], out: &mut [f32], s: &mut Scratch) {
    let [l1, l2, l3] = &layout.layers;
    dense(l1, params, obs, &mut s.h1, layout.hidden);
    dense(l2, params, &s.h1, &mut s.h2, layout.hidden);
    dense(l3, params, &s.h2, out, Activation::Tanh);
}

/// One critic's `Q(obs, action)`. `params` is the critic's slice of the arena.
pub fn critic_value(
    layout: &MemberLayout,
    params: &[f32],
    obs: &[f32],
    action: &[f32],
    s: &mut Scratch,
) -> f32 {
    let [l1, l2, l3] = &layout.layers;
    match layout.action_at {
        ActionAt::Layer2 => {
            let (x_h1, x_act) = s.x2.split_at_mut(l1.outputs);
            dense(l1, params, obs, x_h1, layout.hidden);
            x_act.copy_from_slice(action);
            dense(l2, params, &s.x2, &mut s.h2, layout.hidden);
        }
        ActionAt::Layer1 => {
            let (x_obs, x_act) = s.x1.split_at_mut(obs.len());
            x_obs.copy_from_slice(obs);
            x_act.copy_from_slice(action);
            dense(l1, params, &s.x1, &mut s.h1, layout.hidden);
            dense(l2, params, &s.h1, &mut s.h2, layout.hidden);
        }
    }
    dot(&params[l3.weight_range()], &s.h2) + params[l3.bias]
}

/// A policy that owns a copy of an agent's actor parameters and its scratch space: what an actor
/// process keeps between snapshots.
#[derive(Clone, Debug)]
pub struct PolicyNet {
    layout: MemberLayout,
    params: Vec<f32>,
    scratch: Scratch,
}

impl PolicyNet {
    /// The actor of the agent arena `arena` (laid out by `layout`).
    pub fn new(layout: &AgentLayout, arena: &[f32]) -> Self {
        PolicyNet {
            layout: layout.actor,
            params: layout.actor_params(arena).to_vec(),
            scratch: Scratch::new(layout.dims),
        }
    }

    /// The deterministic action for `obs`, written into `out`.
    pub fn act(&mut self, obs: &[f32], out: &mut [f32]) {
        actor_action(&self.layout, &self.params, obs, out, &mut self.scratch);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arena(layout: &AgentLayout) -> Vec<f32> {
        (0..layout.len())
            .map(|i| ((i * 2654435761) % 1000) as f32 / 5000.0 - 0.1)
            .collect()
    }

    /// A naive f64 forward pass of layer `l` with the exact activation `f` (or none).
    fn layer_f64(l: &Dense, p: &[f32], x: &[f64], f: Option<Activation>) -> Vec<f64> {
        (0..l.outputs)
            .map(|i| {
                let z = f64::from(p[l.bias + i])
                    + (0..l.inputs)
                        .map(|j| f64::from(p[l.weight + i + j * l.outputs]) * x[j])
                        .sum::<f64>();
                match f {
                    Some(Activation::Tanh) => z.tanh(),
                    Some(Activation::Relu) => z.max(0.0),
                    None => z,
                }
            })
            .collect()
    }

    #[test]
    fn actor_and_critic_match_a_naive_f64_forward_pass() {
        for hidden in [Activation::Tanh, Activation::Relu] {
            for action_at in [ActionAt::Layer2, ActionAt::Layer1] {
                forward_passes_match(hidden, action_at);
            }
        }
    }

    fn forward_passes_match(hidden: Activation, action_at: ActionAt) {
        let dims = NetDims {
            obs: 5,
            act: 3,
            hidden1: 33,
            hidden2: 19,
        };
        let layout = AgentLayout::with_networks(dims, 2, hidden, action_at);
        let p = arena(&layout);
        let obs = [0.3f32, -1.2, 0.5, 2.0, -0.1];
        let act = [0.2f32, -0.9, 0.6];
        let mut s = Scratch::new(dims);
        let h = Some(hidden);

        let ap = layout.actor_params(&p);
        let mut out = [0.0f32; 3];
        actor_action(&layout.actor, ap, &obs, &mut out, &mut s);
        let [l1, l2, l3] = &layout.actor.layers;
        let x: Vec<f64> = obs.iter().map(|v| f64::from(*v)).collect();
        let want = layer_f64(
            l3,
            ap,
            &layer_f64(l2, ap, &layer_f64(l1, ap, &x, h), h),
            Some(Activation::Tanh),
        );
        for (a, b) in out.iter().zip(&want) {
            assert!((f64::from(*a) - b).abs() < 2e-6, "{hidden:?}: {a} vs {b}");
        }
        let mut pol = PolicyNet::new(&layout, &p);
        let mut out2 = [0.0f32; 3];
        pol.act(&obs, &mut out2);
        assert_eq!(out, out2);

        let cp = layout.critic_params(&p, 1);
        let q = critic_value(&layout.critic, cp, &obs, &act, &mut s);
        let [l1, l2, l3] = &layout.critic.layers;
        let a64 = act.iter().map(|v| f64::from(*v));
        let h2 = match action_at {
            ActionAt::Layer2 => {
                let mut x2 = layer_f64(l1, cp, &x, h);
                x2.extend(a64);
                layer_f64(l2, cp, &x2, h)
            }
            ActionAt::Layer1 => {
                let x1: Vec<f64> = x.iter().copied().chain(a64).collect();
                layer_f64(l2, cp, &layer_f64(l1, cp, &x1, h), h)
            }
        };
        let want = layer_f64(l3, cp, &h2, None)[0];
        assert!((f64::from(q) - want).abs() < 2e-6, "{q} vs {want}");
    }
}
