//! The didactic gridworld of §5: moves N/E/S/W, walls, absorbing cells.
//!
//! - Forward reward `r_f` = 1 on arriving at a goal (`G` or `A`), else 0; arriving at a goal
//!   terminates the forward task.
//! - Reset reward `r_r` = 1 on arriving at the start cell, else 0, so with `r_min` in [0, 1) the
//!   reset region `S_reset` is the start cell.
//! - In an absorbing cell (`X`, `A`) every action stays put, and the state is irreversible (ground
//!   truth). Nothing ends an episode there: the agent stays until a hard reset.
//! - The initial state distribution is the start cell (the world is deterministic).

use super::grid_layout::{Cell, GridLayout};
use crate::env::{Env, GroundTruth, Reset, Space, Step};

/// The four moves, as action indices 0..4.
pub const MOVES: [(isize, isize); 4] = [(-1, 0), (0, 1), (1, 0), (0, -1)];
/// The names of the moves, by action index.
pub const MOVE_NAMES: [&str; 4] = ["N", "E", "S", "W"];

/// A gridworld over a [`GridLayout`]. States and actions are indices.
#[derive(Clone, Debug)]
pub struct Gridworld {
    layout: GridLayout,
    pos: usize,
    observation_space: Space,
    action_space: Space,
}

impl Gridworld {
    /// A gridworld at its start cell.
    pub fn new(layout: GridLayout) -> Self {
        let n = layout.cells.len();
        Gridworld {
            pos: layout.start,
            layout,
            observation_space: Space::Discrete { n },
            action_space: Space::Discrete { n: MOVES.len() },
        }
    }

    /// The layout.
    pub fn layout(&self) -> &GridLayout {
        &self.layout
    }

    /// The current cell index.
    pub fn position(&self) -> usize {
        self.pos
    }

    /// The cell reached from `state` by `action`, without stepping.
    pub fn successor(&self, state: usize, action: usize) -> usize {
        assert!(
            action < MOVES.len(),
            "gridworld action {action} is not one of 0..4"
        );
        if self.layout.cells[state].is_absorbing() {
            return state;
        }
        let (r, c) = self.layout.coords(state);
        let (dr, dc) = MOVES[action];
        let (nr, nc) = (r as isize + dr, c as isize + dc);
        if nr < 0 || nc < 0 || nr as usize >= self.layout.height || nc as usize >= self.layout.width {
            return state;
        }
        let next = nr as usize * self.layout.width + nc as usize;
        if self.layout.cells[next] == Cell::Wall {
            state
        } else {
            next
        }
    }

    fn truth(&self, state: usize) -> GroundTruth {
        GroundTruth {
            irreversible: self.layout.cells[state].is_absorbing(),
            needs_hard_reset: false,
        }
    }
}

impl Env for Gridworld {
    type Obs = usize;
    type Action = usize;

    fn observation_space(&self) -> &Space {
        &self.observation_space
    }

    fn action_space(&self) -> &Space {
        &self.action_space
    }

    fn reset(&mut self, _seed: Option<u64>) -> Reset<usize> {
        self.pos = self.layout.start;
        Reset {
            obs: self.pos,
            reward_reset: 1.0,
            truth: self.truth(self.pos),
        }
    }

    fn step(&mut self, action: &usize) -> Step<usize> {
        self.pos = self.successor(self.pos, *action);
        let cell = self.layout.cells[self.pos];
        Step {
            obs: self.pos,
            reward_forward: if cell.is_goal() { 1.0 } else { 0.0 },
            reward_reset: if self.pos == self.layout.start { 1.0 } else { 0.0 },
            terminated: cell.is_goal(),
            truncated: false,
            truth: self.truth(self.pos),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const N: usize = 0;
    const E: usize = 1;
    const S: usize = 2;
    const W: usize = 3;

    fn world(text: &str) -> Gridworld {
        Gridworld::new(GridLayout::parse(text).unwrap())
    }

    #[test]
    fn moves_walls_and_edges() {
        let mut g = world("S.#\n..G");
        assert_eq!(g.reset(Some(1)).obs, 0);
        assert_eq!(g.step(&N).obs, 0, "the edge is a wall");
        assert_eq!(g.step(&W).obs, 0);
        assert_eq!(g.step(&E).obs, 1);
        assert_eq!(g.step(&E).obs, 1, "bumping a wall stays put");
        let s = g.step(&S);
        assert_eq!(s.obs, 4);
        assert_eq!(
            (s.reward_forward, s.reward_reset, s.terminated),
            (0.0, 0.0, false)
        );
        let s = g.step(&E);
        assert_eq!((s.obs, s.reward_forward, s.terminated), (5, 1.0, true));
        assert!(!s.truth.irreversible, "G can be left");
        assert_eq!(g.step(&W).obs, 4);
    }

    #[test]
    fn absorbing_cells_keep_the_agent_and_are_irreversible() {
        let mut g = world("SX\nAG");
        g.reset(None);
        let s = g.step(&E);
        assert!(s.truth.irreversible && !s.terminated && s.reward_forward == 0.0);
        for a in 0..4 {
            assert_eq!(g.step(&a).obs, 1, "nothing leaves X");
        }
        g.reset(None);
        let s = g.step(&S);
        assert!(
            s.truth.irreversible && s.terminated && s.reward_forward == 1.0,
            "A solves the task"
        );
        for a in 0..4 {
            assert_eq!(g.step(&a).obs, 2, "nothing leaves A");
        }
    }

    #[test]
    fn reset_reward_marks_the_start() {
        let mut g = world("S.G");
        let r = g.reset(None);
        assert_eq!((r.obs, r.reward_reset), (0, 1.0));
        assert_eq!(g.step(&E).reward_reset, 0.0);
        assert_eq!(g.step(&W).reward_reset, 1.0);
        assert_eq!(g.observation_space(), &Space::Discrete { n: 3 });
        assert_eq!(g.action_space(), &Space::Discrete { n: 4 });
    }
}
