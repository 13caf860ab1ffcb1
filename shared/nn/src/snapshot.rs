//! The parameter snapshot the learner publishes: the forward agent's actor (the policy actors
//! and the evaluator run), then the whole reset agent (its actor and its `K` critics, the ensemble
//! that approves forward actions), and with `lnt.fall_check` the whole fall agent (its critics are
//! the fall check's ensemble). One flat `[f32]`, fingerprinted by [`SnapshotLayout::hash`].

use super::layout::AgentLayout;
use lnt_seeding as seeding;

/// Where each part of a snapshot lives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SnapshotLayout {
    /// The forward agent (only its actor is in the snapshot).
    pub forward: AgentLayout,
    /// The reset agent (all of it is).
    pub reset: AgentLayout,
    /// The fall agent, with `lnt.fall_check` (all of it, after the reset agent; the actors ask
    /// its critics only).
    pub fall: Option<AgentLayout>,
}

impl SnapshotLayout {
    /// The layout of a snapshot of these two agents.
    pub fn new(forward: AgentLayout, reset: AgentLayout) -> Self {
        SnapshotLayout {
            forward,
            reset,
            fall: None,
        }
    }

    /// The same layout with a fall agent after the reset agent.
    pub fn with_fall(self, fall: Option<AgentLayout>) -> Self {
        SnapshotLayout { fall, ..self }
    }

    /// Floats in a snapshot.
    pub fn floats(&self) -> usize {
        self.reset_end() + self.fall.map_or(0, |f| f.len())
    }

    fn reset_end(&self) -> usize {
        self.forward.actor.len + self.reset.len()
    }

    /// A fingerprint of the whole snapshot layout; readers refuse a snapshot with another.
    pub fn hash(&self) -> u64 {
        let two = seeding::derive(self.forward.hash(), &["lnt-snapshot-v1"], self.reset.hash());
        match self.fall {
            None => two,
            Some(f) => seeding::derive(two, &["lnt-snapshot-fall"], f.hash()),
        }
    }

    /// The forward agent's actor parameters in a snapshot.
    pub fn forward_actor<'a>(&self, snapshot: &'a [f32]) -> &'a [f32] {
        &snapshot[..self.forward.actor.len]
    }

    /// The reset agent's actor parameters in a snapshot.
    pub fn reset_actor<'a>(&self, snapshot: &'a [f32]) -> &'a [f32] {
        self.reset.actor_params(self.reset_arena(snapshot))
    }

    /// The reset agent's arena in a snapshot.
    pub fn reset_arena<'a>(&self, snapshot: &'a [f32]) -> &'a [f32] {
        &snapshot[self.forward.actor.len..self.reset_end()]
    }

    /// The fall agent's arena in a snapshot, if the layout has one.
    pub fn fall_arena<'a>(&self, snapshot: &'a [f32]) -> Option<&'a [f32]> {
        self.fall.map(|_| &snapshot[self.reset_end()..self.floats()])
    }

    /// Writes a snapshot of the agents' arenas into `out` (of [`SnapshotLayout::floats`]); the
    /// fall agent's is written when the layout has one.
    ///
    /// # Panics
    /// If the layout has a fall agent and `fall_arena` is `None`.
    pub fn write(
        &self,
        forward_arena: &[f32],
        reset_arena: &[f32],
        fall_arena: Option<&[f32]>,
        out: &mut [f32],
    ) {
        let (f, rest) = out.split_at_mut(self.forward.actor.len);
        let (r, fall) = rest.split_at_mut(self.reset.len());
        f.copy_from_slice(self.forward.actor_params(forward_arena));
        r.copy_from_slice(&reset_arena[..self.reset.len()]);
        if let Some(l) = self.fall {
            let arena = fall_arena.expect("a snapshot layout with a fall agent is written with its arena");
            fall.copy_from_slice(&arena[..l.len()]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::NetDims;

    #[test]
    fn parts_are_where_the_layout_says_and_the_hash_sees_every_size() {
        let agent = |obs, act, hidden2, critics| {
            let dims = NetDims {
                obs,
                act,
                hidden1: 8,
                hidden2,
            };
            AgentLayout::new(dims, critics)
        };
        let other = |obs, act, (h2f, kf), (h2r, kr)| {
            SnapshotLayout::new(agent(obs, act, h2f, kf), agent(obs, act, h2r, kr)).hash()
        };
        let (fwd, rst) = ((6, 2), (6, 3));
        let l = SnapshotLayout::new(agent(5, 2, 6, 2), agent(5, 2, 6, 3));
        let fa: Vec<f32> = (0..l.forward.len()).map(|i| i as f32).collect();
        let ra: Vec<f32> = (0..l.reset.len()).map(|i| -(i as f32)).collect();
        let mut snap = vec![0.0; l.floats()];
        l.write(&fa, &ra, None, &mut snap);
        assert_eq!(l.forward_actor(&snap), &fa[..l.forward.actor.len]);
        assert_eq!(l.reset_arena(&snap), &ra[..]);
        assert_eq!(l.fall_arena(&snap), None);
        let with_fall = l.with_fall(Some(agent(5, 2, 6, 2)));
        let fall: Vec<f32> = (0..with_fall.fall.unwrap().len())
            .map(|i| 0.5 + i as f32)
            .collect();
        let mut snap = vec![0.0; with_fall.floats()];
        with_fall.write(&fa, &ra, Some(&fall), &mut snap);
        assert_eq!(with_fall.reset_arena(&snap), &ra[..]);
        assert_eq!(with_fall.fall_arena(&snap), Some(&fall[..]));
        assert_ne!(with_fall.hash(), l.hash(), "the fall agent counts");
        let h = l.hash();
        assert_ne!(h, other(6, 2, fwd, rst));
        assert_ne!(h, other(5, 3, fwd, rst));
        assert_ne!(h, other(5, 2, rst, fwd), "the critics of each agent count");
        assert_ne!(h, other(5, 2, fwd, (7, 3)));
        assert_eq!(h, other(5, 2, fwd, rst));
    }
}
