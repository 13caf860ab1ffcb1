//! The update schedule: how data pays for updates, and how far the actors may run ahead of them.
//! Plain arithmetic, records in and owed updates and the run control out (see
//! `docs/design/update-schedule.md`).
//!
//! Every record taken into the replay credits `updates_per_step` updates, times the agent's
//! `update_scale`, to each agent that learns from it: both agents with `cadence = both`, only the acting phase's agent with
//! `active`; none while the replay holds fewer than `max(warmup_steps, batch_size)` entries that
//! agent may sample. An agent owes an update while its credit is at least 1.
//!
//! The actors are held to the updates by an allowance: each rank may take `step_slack`
//! decisions (shared among the ranks still running) beyond the work whose updates are paid, so
//! the update-to-data ratio holds however fast the envs are. The pacing agent is the reset agent
//! when it learns, otherwise the forward agent. An actor obeys the allowance with
//! [`RunControl::allows`], and reports its counts when it reaches it, since the allowance grows
//! only from the counts the learner has heard.

use super::actors::ActorView;
use lnt_controller::Phase;
use lnt_shared::ddpg_config::DdpgConfig;
use lnt_shared::ipc::messages::RunControl;
use lnt_shared::train_config::{Cadence, TrainConfig};

/// One agent's side of the schedule.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Credit {
    learns: bool,
    min_entries: usize,
    /// Updates credited per record: `updates_per_step · update_scale`.
    per_record: f64,
    owed: f64,
}

/// Entries of the replay each agent may sample: all for the forward agent, all but the abort
/// records for the reset agent.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Eligible {
    /// The forward agent's.
    pub forward: usize,
    /// The reset agent's.
    pub reset: usize,
}

impl Eligible {
    fn of(&self, agent: Phase) -> usize {
        match agent {
            Phase::Forward => self.forward,
            Phase::Reset => self.reset,
        }
    }
}

/// The update schedule of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct UpdateSchedule {
    cadence: Cadence,
    step_slack: u64,
    budget: u64,
    forward: Credit,
    reset: Credit,
}

impl UpdateSchedule {
    /// The schedule `config` describes: the reset agent learns only in the modes that train it
    /// ([`lnt_controller::Mode::trains_reset`]), the forward agent in all but reset-only.
    pub fn new(config: &TrainConfig) -> Self {
        let l = &config.learner;
        let credit = |c: &DdpgConfig, learns| Credit {
            learns,
            min_entries: c.warmup_steps.max(c.batch_size),
            per_record: l.updates_per_step * c.update_scale,
            owed: 0.0,
        };
        UpdateSchedule {
            cadence: l.cadence,
            step_slack: l.step_slack,
            budget: config.run.steps,
            forward: credit(&config.forward, config.lnt.mode.trains_forward()),
            reset: credit(&config.reset, config.lnt.mode.trains_reset()),
        }
    }

    fn credit(&self, agent: Phase) -> &Credit {
        match agent {
            Phase::Forward => &self.forward,
            Phase::Reset => &self.reset,
        }
    }

    fn credit_mut(&mut self, agent: Phase) -> &mut Credit {
        match agent {
            Phase::Forward => &mut self.forward,
            Phase::Reset => &mut self.reset,
        }
    }

    /// Whether `agent` learns at all in this run.
    pub fn learns(&self, agent: Phase) -> bool {
        self.credit(agent).learns
    }

    /// Whether `agent` may learn from a replay with these entries.
    pub fn ready(&self, agent: Phase, eligible: Eligible) -> bool {
        let c = self.credit(agent);
        c.learns && eligible.of(agent) >= c.min_entries
    }

    /// One record of `phase` was taken into the replay, which now holds `eligible` entries.
    pub fn record(&mut self, phase: Phase, eligible: Eligible) {
        let both = self.cadence == Cadence::Both;
        for agent in [Phase::Forward, Phase::Reset] {
            if (both || phase == agent) && self.ready(agent, eligible) {
                let c = self.credit_mut(agent);
                c.owed += c.per_record;
            }
        }
    }

    /// Whether `agent` owes an update now.
    pub fn owes(&self, agent: Phase, eligible: Eligible) -> bool {
        self.credit(agent).owed >= 1.0 && self.ready(agent, eligible)
    }

    /// `agent` did one update.
    pub fn paid(&mut self, agent: Phase) {
        self.credit_mut(agent).owed -= 1.0;
    }

    /// Whether every update the data paid for is done.
    pub fn caught_up(&self, eligible: Eligible) -> bool {
        !self.owes(Phase::Forward, eligible) && !self.owes(Phase::Reset, eligible)
    }

    /// The updates the forward and the reset agent still owe.
    pub fn owed(&self) -> (f64, f64) {
        (self.forward.owed, self.reset.owed)
    }

    /// Continues with what a checkpoint says was owed.
    pub fn set_owed(&mut self, (forward, reset): (f64, f64)) {
        (self.forward.owed, self.reset.owed) = (forward, reset);
    }

    /// The agent whose updates pace the actors and the snapshots: the reset agent when it
    /// learns, otherwise the forward agent.
    pub fn pacing(&self) -> Phase {
        if self.reset.learns {
            Phase::Reset
        } else {
            Phase::Forward
        }
    }

    /// Rank `rank`'s share of the env-step budget among `ranks` actors: the budget split as
    /// evenly as it goes, the first `budget % ranks` ranks taking one step more, so that the
    /// shares add up to the budget exactly.
    pub fn share(&self, rank: usize, ranks: usize) -> u64 {
        let ranks = ranks.max(1) as u64;
        self.budget / ranks + u64::from((rank as u64) < self.budget % ranks)
    }

    /// Whether every actor has used up its share of the budget.
    pub fn budget_spent(&self, actors: &[ActorView]) -> bool {
        let n = actors.len();
        actors
            .iter()
            .enumerate()
            .all(|(rank, a)| a.finished(self.share(rank, n)))
    }

    /// The control for every rank: run (or stop), the decisions its current process may have
    /// taken, and the env steps it may take (its share less what earlier processes took).
    pub fn control(&self, actors: &[ActorView], stopping: bool) -> RunControl {
        let pacing = self.credit(self.pacing());
        let owed_work = (pacing.owed.max(0.0) / pacing.per_record) as u64;
        let n = actors.len();
        let running = (actors.iter().enumerate())
            .filter(|(rank, a)| !a.finished(self.share(*rank, n)))
            .count()
            .max(1) as u64;
        let headroom = self.step_slack.saturating_sub(owed_work) / running;
        let mut c = RunControl {
            state: if stopping {
                RunControl::STOP
            } else {
                RunControl::RUN
            },
            ..RunControl::default()
        };
        for (rank, a) in actors.iter().enumerate() {
            c.allowance[rank] = a.work() + headroom;
            c.env_step_cap[rank] = self.share(rank, n).saturating_sub(a.retired.env_steps());
            c.counted_incarnation[rank] = a.incarnation.map_or(RunControl::NONE_HEARD, u64::from);
        }
        c
    }
}

#[cfg(test)]
#[path = "schedule_tests.rs"]
mod tests;
