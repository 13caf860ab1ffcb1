//! The parameter snapshot the learner publishes: the forward agent's actor (the policy actors
//! and the evaluator run), then the whole reset agent (its actor and its `K` critics, the ensemble
//! that approves forward actions). One flat `[f32]`, fingerprinted by [`SnapshotLayout::hash`].

use super::ddpg_config::DdpgConfig;
use super::layout::{AgentLayout, NetDims};
use crate::seeding;

/// Where each part of a snapshot lives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SnapshotLayout {
    /// The forward agent (only its actor is in the snapshot).
    pub forward: AgentLayout,
    /// The reset agent (all of it is).
    pub reset: AgentLayout,
}

impl SnapshotLayout {
    /// The layout for a task of `obs` × `act` dimensions and the two agents' configurations.
    pub fn new(obs: usize, act: usize, forward: &DdpgConfig, reset: &DdpgConfig) -> Self {
        let dims = |c: &DdpgConfig| NetDims {
            obs,
            act,
            hidden1: c.hidden1,
            hidden2: c.hidden2,
        };
        SnapshotLayout {
            forward: AgentLayout::new(dims(forward), forward.critics),
            reset: AgentLayout::new(dims(reset), reset.critics),
        }
    }

    /// Floats in a snapshot.
    pub fn floats(&self) -> usize {
        self.forward.actor.len + self.reset.len()
    }

    /// A fingerprint of the whole snapshot layout; readers refuse a snapshot with another.
    pub fn hash(&self) -> u64 {
        seeding::derive(self.forward.hash(), &["lnt-snapshot-v1"], self.reset.hash())
    }

    /// The forward agent's actor parameters in a snapshot.
    pub fn forward_actor<'a>(&self, snapshot: &'a [f32]) -> &'a [f32] {
        &snapshot[..self.forward.actor.len]
    }

    /// The reset agent's arena in a snapshot.
    pub fn reset_arena<'a>(&self, snapshot: &'a [f32]) -> &'a [f32] {
        &snapshot[self.forward.actor.len..self.floats()]
    }

    /// Writes a snapshot of the two agents' arenas into `out` (of [`SnapshotLayout::floats`]).
    pub fn write(&self, forward_arena: &[f32], reset_arena: &[f32], out: &mut [f32]) {
        let (f, r) = out.split_at_mut(self.forward.actor.len);
        f.copy_from_slice(self.forward.actor_params(forward_arena));
        r.copy_from_slice(&reset_arena[..self.reset.len()]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_are_where_the_layout_says_and_the_hash_sees_every_size() {
        let fwd = DdpgConfig {
            critics: 2,
            hidden1: 8,
            hidden2: 6,
            ..DdpgConfig::default()
        };
        let rst = DdpgConfig {
            critics: 3,
            ..fwd.clone()
        };
        let l = SnapshotLayout::new(5, 2, &fwd, &rst);
        let fa: Vec<f32> = (0..l.forward.len()).map(|i| i as f32).collect();
        let ra: Vec<f32> = (0..l.reset.len()).map(|i| -(i as f32)).collect();
        let mut snap = vec![0.0; l.floats()];
        l.write(&fa, &ra, &mut snap);
        assert_eq!(l.forward_actor(&snap), &fa[..l.forward.actor.len]);
        assert_eq!(l.reset_arena(&snap), &ra[..]);
        let other = |obs, act, f: &DdpgConfig, r: &DdpgConfig| SnapshotLayout::new(obs, act, f, r).hash();
        let h = l.hash();
        assert_ne!(h, other(6, 2, &fwd, &rst));
        assert_ne!(h, other(5, 3, &fwd, &rst));
        assert_ne!(h, other(5, 2, &rst, &fwd), "the critics of each agent count");
        assert_ne!(
            h,
            other(
                5,
                2,
                &fwd,
                &DdpgConfig {
                    hidden2: 7,
                    ..rst.clone()
                }
            )
        );
        assert_eq!(h, other(5, 2, &fwd, &rst));
    }
}
