//! One agent of the learner with the minibatches it reads, and how it draws them.

use super::relabel::Relabel;
use crate::ddpg::{Ddpg, Minibatch, UpdateStats};
use crate::replay::{DrawRules, Replay, ReplayError, SampleFor};
use lnt_seeding::Rng;

/// One agent with the minibatches it reads.
pub(super) struct Trainee {
    pub agent: Ddpg,
    pub batches: Vec<Minibatch>,
    pub last: Option<UpdateStats>,
    /// Another agent's actions at each minibatch's `s'`, where this one's critics bootstrap from
    /// them (the fall agent's under `lnt.fall_backup = "reset-policy"`).
    pub next_actions: Vec<Vec<f32>>,
    /// A goal-conditioned agent's relabeling.
    relabel: Option<Relabel>,
}

impl Trainee {
    /// `agent`, goal-conditioned with `relabel` (its minibatches then hold the goal after the
    /// state).
    pub fn new(agent: Ddpg, relabel: Option<Relabel>) -> Self {
        let c = agent.config();
        let d = agent.layout().dims;
        let batches = (0..c.minibatches())
            .map(|_| Minibatch::new(c.batch_size, d.obs, d.act))
            .collect();
        Trainee {
            agent,
            batches,
            last: None,
            next_actions: Vec::new(),
            relabel,
        }
    }

    /// How this agent's configuration has it draw from the replay.
    pub fn rules(&self) -> DrawRules {
        let c = self.agent.config();
        DrawRules {
            stop_at_irreversible: c.irreversible_terminal,
            own_phase_only: c.own_phase_only,
        }
    }

    /// Draws the agent's minibatches (as `agent` learns) from `replay`, with their goals when
    /// the agent is goal-conditioned.
    pub fn sample(&mut self, replay: &Replay, agent: SampleFor, rng: &mut Rng) -> Result<(), ReplayError> {
        let rules = self.rules();
        for b in &mut self.batches {
            match &mut self.relabel {
                None => replay.sample_into(agent, rules, b, rng)?,
                Some(r) => r.sample_into(replay, rules, b, rng)?,
            }
        }
        Ok(())
    }
}
