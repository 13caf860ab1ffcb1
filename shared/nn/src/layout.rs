//! Where every parameter of an agent lives in its flat arena.
//!
//! An agent is one actor and `K` critics. Its parameters (and, in the learner, its gradients,
//! Adam moments and target copies) are one `Vec<f32>` each, member-major:
//! `[actor | critic 0 | … | critic K−1]`. Inside a member the layers follow in order, each as its
//! weight (an `outputs × inputs` matrix, column-major) then its bias. Every tensor starts on a
//! multiple of [`ALIGN`] floats (a 64-byte line), the padding between them is zero.
//!
//! - Actor: `obs → h1 → h2 → act`, the hidden [`Activation`] after the first two layers, tanh
//!   after the last (actions in [-1, 1]).
//! - Critic: `obs → h1` (hidden activation), then `[h1; act] → h2` (hidden activation; the action
//!   joins as the last `act` inputs), then `h2 → 1` (linear): the paper's critic (App. F.3) and
//!   DDPG's. With the action at layer 1 ([`ActionAt::Layer1`], TD3's and Stable-Baselines3's):
//!   `[obs; act] → h1 → h2 → 1`.
//!
//! The hidden activation is tanh (the paper's) unless an agent's layout says ReLU.

use serde::{Deserialize, Serialize};

/// Tensors start on multiples of this many floats.
pub const ALIGN: usize = 16;

fn align_up(n: usize) -> usize {
    n.div_ceil(ALIGN) * ALIGN
}

/// The sizes of an agent's networks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct NetDims {
    /// Observation size.
    pub obs: usize,
    /// Action size.
    pub act: usize,
    /// Width of the first hidden layer (400 in the paper).
    pub hidden1: usize,
    /// Width of the second hidden layer (300 in the paper).
    pub hidden2: usize,
}

impl NetDims {
    /// The paper's sizes (App. F.3): hidden layers of 400 and 300.
    pub fn paper(obs: usize, act: usize) -> Self {
        NetDims {
            obs,
            act,
            hidden1: 400,
            hidden2: 300,
        }
    }
}

/// One fully connected layer inside a member: `y = W·x + b`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Dense {
    /// Input size (columns of `W`).
    pub inputs: usize,
    /// Output size (rows of `W`).
    pub outputs: usize,
    /// Offset of `W` (column-major, `outputs × inputs`) from the member's start.
    pub weight: usize,
    /// Offset of `b` (`outputs` values) from the member's start.
    pub bias: usize,
}

impl Dense {
    /// The range of `W` inside the member.
    pub fn weight_range(&self) -> std::ops::Range<usize> {
        self.weight..self.weight + self.inputs * self.outputs
    }

    /// The range of `b` inside the member.
    pub fn bias_range(&self) -> std::ops::Range<usize> {
        self.bias..self.bias + self.outputs
    }
}

/// The nonlinearity after each hidden layer.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Activation {
    /// `tanh(z)` (the paper's).
    #[default]
    Tanh,
    /// `max(z, 0)` (Stable-Baselines3's and most TD3 code's).
    Relu,
}

impl Activation {
    /// The activation of `z`.
    pub fn apply(self, z: f32) -> f32 {
        match self {
            Activation::Tanh => crate::tanh::tanh(z),
            Activation::Relu => z.max(0.0),
        }
    }

    /// Its derivative, from the activation's output `y`.
    pub fn slope(self, y: f32) -> f32 {
        match self {
            Activation::Tanh => 1.0 - y * y,
            Activation::Relu => {
                if y > 0.0 {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }
}

/// Where a critic takes the action.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ActionAt {
    /// With the observation, into the first layer (TD3's, Stable-Baselines3's).
    Layer1,
    /// Beside the first layer's output, into the second (DDPG's, the paper's).
    #[default]
    Layer2,
}

/// The three layers of one member (an actor or a critic) and its padded length.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct MemberLayout {
    /// The layers in forward order.
    pub layers: [Dense; 3],
    /// Floats taken by the member, padding included (a multiple of [`ALIGN`]).
    pub len: usize,
    /// The nonlinearity after the hidden layers (the first two).
    pub hidden: Activation,
    /// A critic's: where the action enters (an actor's is [`ActionAt::Layer2`] and unused).
    pub action_at: ActionAt,
}

impl MemberLayout {
    fn new(sizes: [(usize, usize); 3]) -> Self {
        let mut at = 0;
        let layers = sizes.map(|(inputs, outputs)| {
            let weight = at;
            let bias = align_up(weight + inputs * outputs);
            at = align_up(bias + outputs);
            Dense {
                inputs,
                outputs,
                weight,
                bias,
            }
        });
        MemberLayout {
            layers,
            len: at,
            hidden: Activation::Tanh,
            action_at: ActionAt::Layer2,
        }
    }

    /// The actor: `obs → h1 → h2 → act`.
    pub fn actor(d: NetDims) -> Self {
        Self::new([(d.obs, d.hidden1), (d.hidden1, d.hidden2), (d.hidden2, d.act)])
    }

    /// A critic: `obs → h1`, `[h1; act] → h2`, `h2 → 1`.
    pub fn critic(d: NetDims) -> Self {
        Self::new([(d.obs, d.hidden1), (d.hidden1 + d.act, d.hidden2), (d.hidden2, 1)])
    }

    /// A critic that takes the action at layer 1: `[obs; act] → h1`, `h1 → h2`, `h2 → 1`.
    pub fn critic_action_first(d: NetDims) -> Self {
        MemberLayout {
            action_at: ActionAt::Layer1,
            ..Self::new([(d.obs + d.act, d.hidden1), (d.hidden1, d.hidden2), (d.hidden2, 1)])
        }
    }

    /// Layer `i`'s range in the member, from its weight to the next layer's (or the member's
    /// end): its weight, bias and padding. The three spans tile the member.
    pub fn layer_span(&self, i: usize) -> std::ops::Range<usize> {
        let end = self.layers.get(i + 1).map_or(self.len, |l| l.weight);
        self.layers[i].weight..end
    }

    /// Parameters that are not padding.
    pub fn parameter_count(&self) -> usize {
        self.layers.iter().map(|l| l.inputs * l.outputs + l.outputs).sum()
    }
}

/// The layout of one agent's arena: the actor, then `critics` critics.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct AgentLayout {
    /// The network sizes.
    pub dims: NetDims,
    /// `K`, the number of critics.
    pub critics: usize,
    /// The actor's layout (it starts at offset 0).
    pub actor: MemberLayout,
    /// Every critic's layout (critic `k` starts at [`AgentLayout::critic_offset`]).
    pub critic: MemberLayout,
}

impl AgentLayout {
    /// The layout of an actor and `critics` critics of sizes `dims`: the paper's networks (tanh
    /// after hidden layers, the action at the critics' layer 2).
    pub fn new(dims: NetDims, critics: usize) -> Self {
        Self::with_activation(dims, critics, Activation::Tanh)
    }

    /// The same with `hidden` after every hidden layer of the actor and the critics.
    pub fn with_activation(dims: NetDims, critics: usize, hidden: Activation) -> Self {
        Self::with_networks(dims, critics, hidden, ActionAt::Layer2)
    }

    /// The same with `hidden` after every hidden layer and the critics' action at `action_at`.
    pub fn with_networks(dims: NetDims, critics: usize, hidden: Activation, action_at: ActionAt) -> Self {
        let critic = match action_at {
            ActionAt::Layer1 => MemberLayout::critic_action_first(dims),
            ActionAt::Layer2 => MemberLayout::critic(dims),
        };
        let with = |m: MemberLayout| MemberLayout { hidden, ..m };
        AgentLayout {
            dims,
            critics,
            actor: with(MemberLayout::actor(dims)),
            critic: with(critic),
        }
    }

    /// The hidden layers' activation (actor and critics share it).
    pub fn hidden(&self) -> Activation {
        self.actor.hidden
    }

    /// Floats in the whole arena.
    pub fn len(&self) -> usize {
        self.actor.len + self.critics * self.critic.len
    }

    /// Whether the arena is empty (never, for real sizes).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Where critic `k` starts.
    pub fn critic_offset(&self, k: usize) -> usize {
        self.actor.len + k * self.critic.len
    }

    /// The actor's part of an arena.
    pub fn actor_params<'a>(&self, arena: &'a [f32]) -> &'a [f32] {
        &arena[..self.actor.len]
    }

    /// Critic `k`'s part of an arena.
    pub fn critic_params<'a>(&self, arena: &'a [f32], k: usize) -> &'a [f32] {
        let at = self.critic_offset(k);
        &arena[at..at + self.critic.len]
    }

    /// A 64-bit fingerprint of the layout: two arenas can be exchanged exactly when their hashes
    /// agree. It covers the format version, sizes, `K`, the activations and every offset.
    pub fn hash(&self) -> u64 {
        // FNV-1a over a canonical list of numbers.
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |v: u64| {
            for b in v.to_le_bytes() {
                h ^= u64::from(b);
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        };
        // The tanh layout keeps the fingerprint it had before ReLU existed.
        let shape: &[u8] = match (self.hidden(), self.critic.action_at) {
            (Activation::Tanh, ActionAt::Layer2) => b"lnt-agent-arena-v1 tanh,tanh,tanh|tanh,tanh,linear",
            (Activation::Relu, ActionAt::Layer2) => b"lnt-agent-arena-v1 relu,relu,tanh|relu,relu,linear",
            (Activation::Tanh, ActionAt::Layer1) => b"lnt-agent-arena-v1 tanh,tanh,tanh|a1 tanh,tanh,linear",
            (Activation::Relu, ActionAt::Layer1) => b"lnt-agent-arena-v1 relu,relu,tanh|a1 relu,relu,linear",
        };
        for b in shape {
            eat(u64::from(*b));
        }
        let d = self.dims;
        for v in [d.obs, d.act, d.hidden1, d.hidden2, self.critics, ALIGN] {
            eat(v as u64);
        }
        for m in [self.actor, self.critic] {
            for l in m.layers {
                for v in [l.inputs, l.outputs, l.weight, l.bias] {
                    eat(v as u64);
                }
            }
            eat(m.len as u64);
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_sizes_give_the_expected_parameter_counts() {
        let l = AgentLayout::new(NetDims::paper(20, 6), 20);
        assert_eq!(l.actor.parameter_count(), 130_506);
        assert_eq!(l.critic.parameter_count(), 130_801);
        assert_eq!(l.critic.layers[1].inputs, 406);
        assert!(l.len() >= 130_506 + 20 * 130_801);
        assert_eq!(l.critic_offset(1) - l.critic_offset(0), l.critic.len);
        assert_eq!(l.critic_params(&vec![0.0; l.len()], 19).len(), l.critic.len);
    }

    #[test]
    fn tensors_are_aligned_and_do_not_overlap() {
        let l = AgentLayout::new(NetDims::paper(17, 5), 3);
        for m in [l.actor, l.critic] {
            let mut end = 0;
            for d in m.layers {
                for r in [d.weight_range(), d.bias_range()] {
                    assert_eq!(r.start % ALIGN, 0);
                    assert!(r.start >= end);
                    end = r.end;
                }
            }
            assert!(end <= m.len && m.len % ALIGN == 0);
        }
    }

    #[test]
    fn layer_spans_tile_the_member_and_hold_their_layer() {
        let l = AgentLayout::new(NetDims::paper(17, 5), 3);
        for m in [l.actor, l.critic, MemberLayout::critic_action_first(l.dims)] {
            let spans: Vec<_> = (0..3).map(|i| m.layer_span(i)).collect();
            assert_eq!(spans[0].start, 0);
            assert_eq!(spans[2].end, m.len);
            for (i, s) in spans.iter().enumerate() {
                let d = m.layers[i];
                assert!(s.start == d.weight && d.bias_range().end <= s.end);
                if i > 0 {
                    assert_eq!(spans[i - 1].end, s.start);
                }
            }
        }
    }

    #[test]
    fn the_hash_tells_layouts_apart() {
        let a = AgentLayout::new(NetDims::paper(20, 6), 20);
        assert_eq!(a.hash(), AgentLayout::new(NetDims::paper(20, 6), 20).hash());
        assert_ne!(a.hash(), AgentLayout::new(NetDims::paper(20, 6), 19).hash());
        let relu = AgentLayout::with_activation(NetDims::paper(20, 6), 20, Activation::Relu);
        assert_ne!(a.hash(), relu.hash(), "the activation is part of the fingerprint");
        assert_eq!(relu.len(), a.len());
        let first = AgentLayout::with_networks(NetDims::paper(20, 6), 20, Activation::Relu, ActionAt::Layer1);
        assert_ne!(first.hash(), relu.hash(), "where the action enters is part of it");
        assert_eq!(first.critic.layers[0].inputs, 26);
        assert_ne!(a.hash(), AgentLayout::new(NetDims::paper(20, 5), 20).hash());
        assert_ne!(a.hash(), AgentLayout::new(NetDims::paper(21, 6), 20).hash());
        let narrow = NetDims {
            hidden1: 64,
            hidden2: 64,
            ..NetDims::paper(20, 6)
        };
        assert_ne!(a.hash(), AgentLayout::new(narrow, 20).hash());
    }
}
