//! The replay buffer both agents learn from: a fixed-capacity ring of the records actors send
//! ([`TransitionRecord`]), each carrying both rewards, its flags as they came over the wire, and
//! the version of the policy that chose it.
//!
//! An entry is either an executed transition or an **abort record** ([`flags::ABORT`]): an
//! action the check refused, of the policy its phase flag names. The agent of that phase learns
//! it as a zero-reward terminal ([`lnt_controller::AbortRecord::ZeroTerminal`]; the reset
//! policy's refused actions are recorded only under `lnt.reset_refusal_record`); the other agent
//! and the fall agent never sample one ([`SampleFor`]).
//!
//! Each agent samples uniformly over the entries it may learn from (under its
//! `own_phase_only`, only those of its own phase: [`DrawRules`]), with its own reward and its
//! own bootstrap mask: the forward agent does not bootstrap past `terminated` or an abort; the
//! reset task goes on past a forward terminal (the controller starts a reset from there), so the
//! reset agent bootstraps everywhere, except past an irreversible state when the sampler asks for
//! it (`reset.irreversible_terminal`). Truncations never stop bootstrapping. Entries with a
//! non-finite value (a broken simulation) are refused.
//!
//! Files: a checkpoint holds the replay in segments of ring slots and writes only those that
//! changed since the last checkpoint ([`segments`]); the one-file forms of earlier builds still
//! load ([`file`]).

use crate::ddpg::Minibatch;
use lnt_controller::Phase;
use lnt_seeding::Rng;
use lnt_shared::ipc::messages::{MAX_ACT, MAX_OBS, TransitionRecord, flags};
use rand::Rng as _;
use serde::{Deserialize, Serialize};

mod file;
mod later;
pub mod segments;

pub use segments::SavedReplay;

/// Why a replay operation failed.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ReplayError(pub String);

/// One stored entry, as read back by [`Replay::get`].
#[derive(Clone, Debug, PartialEq)]
pub struct Entry<'a> {
    /// The state.
    pub obs: &'a [f32],
    /// The action (executed, or refused for an abort record).
    pub action: &'a [f32],
    /// The state reached (the state itself for an abort record).
    pub next_obs: &'a [f32],
    /// `r_f` (0 for an abort record).
    pub reward_forward: f32,
    /// `r_r` (0 for an abort record).
    pub reward_reset: f32,
    /// The record's [`flags`].
    pub flags: u32,
    /// The version of the policy that chose the action.
    pub policy_version: u64,
}

impl Entry<'_> {
    /// Whether all the given flag bits are set.
    pub fn has(&self, bits: u32) -> bool {
        self.flags & bits == bits
    }

    /// Which policy acted.
    pub fn phase(&self) -> Phase {
        flags::phase(self.flags)
    }
}

/// The ring's sizes and counters (what a segmented checkpoint's header holds of them).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
struct Ring {
    obs_dim: usize,
    act_dim: usize,
    capacity: usize,
    /// Entries held.
    len: usize,
    /// The slot the next push writes.
    next: usize,
    /// Entries ever pushed.
    added: u64,
}

impl Ring {
    /// Why a stored ring cannot be read as one of observations of `obs_dim` and actions of
    /// `act_dim`: other sizes, or counters that describe no ring (`len` above the capacity,
    /// `next` past the last slot, an unfilled ring not written from slot 0).
    fn check(&self, obs_dim: usize, act_dim: usize) -> Result<(), String> {
        if (self.obs_dim, self.act_dim) != (obs_dim, act_dim) {
            return Err(format!(
                "holds observations of {} and actions of {}, expected {obs_dim} and {act_dim}",
                self.obs_dim, self.act_dim
            ));
        }
        let counters = self.len <= self.capacity
            && self.next < self.capacity
            && (self.len == self.capacity || self.next == self.len);
        if !counters {
            return Err("has inconsistent counters".into());
        }
        Ok(())
    }
}

/// The ring's columns: what a file holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Columns {
    ring: Ring,
    obs: Vec<f32>,
    action: Vec<f32>,
    next_obs: Vec<f32>,
    reward_forward: Vec<f32>,
    reward_reset: Vec<f32>,
    flags: Vec<u32>,
    policy_version: Vec<u64>,
}

/// A fixed-capacity ring of transitions and abort records.
#[derive(Clone, Debug, PartialEq)]
pub struct Replay {
    c: Columns,
    /// Abort records held, of the forward and of the reset policy.
    aborts: [usize; 2],
    /// Entries held (executed steps and abort records) of the forward and of the reset phase.
    phases: [usize; 2],
}

/// Which agent a minibatch is drawn for: each learns from the executed steps and the abort
/// records of its own policy; the fall agent from the executed steps alone.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleFor {
    /// The forward agent: its reward, no bootstrap past `terminated` or its aborted actions.
    Forward,
    /// The reset agent: its reward, no bootstrap past its refused actions (or, when asked, an
    /// irreversible state).
    Reset,
    /// The fall agent: the reset agent's draw without any abort record.
    Fall,
}

/// How an agent's draw treats the entries beyond [`SampleFor`]'s own rules.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DrawRules {
    /// The reset agent does not bootstrap past a `next_obs` flagged [`flags::IRREVERSIBLE`].
    pub stop_at_irreversible: bool,
    /// The forward or reset agent draws only the entries of its own phase (the fall agent
    /// ignores it).
    pub own_phase_only: bool,
}

impl SampleFor {
    /// The phase whose entries this agent draws alone under [`DrawRules::own_phase_only`].
    fn own_phase(self, rules: DrawRules) -> Option<Phase> {
        match self {
            SampleFor::Forward if rules.own_phase_only => Some(Phase::Forward),
            SampleFor::Reset if rules.own_phase_only => Some(Phase::Reset),
            _ => None,
        }
    }

    /// Whether an entry with `flags` is one this agent learns from.
    fn takes(self, rules: DrawRules, flags: u32) -> bool {
        if self.own_phase(rules).is_some_and(|p| p != flags::phase(flags)) {
            return false;
        }
        match (abort_of(flags), self) {
            (None, _) => true,
            (Some(Phase::Forward), SampleFor::Forward) | (Some(Phase::Reset), SampleFor::Reset) => true,
            (Some(_), _) => false,
        }
    }
}

/// The policy whose refused action an entry with `flags` records, if it is an abort record.
fn abort_of(flags: u32) -> Option<Phase> {
    (flags & flags::ABORT != 0).then(|| flags::phase(flags))
}

fn phase_index(phase: Phase) -> usize {
    match phase {
        Phase::Forward => 0,
        Phase::Reset => 1,
    }
}

impl Replay {
    /// An empty buffer for `capacity` entries of observations of `obs_dim` and actions of
    /// `act_dim`.
    pub fn new(obs_dim: usize, act_dim: usize, capacity: usize) -> Result<Self, ReplayError> {
        if obs_dim == 0 || act_dim == 0 || capacity == 0 {
            return Err(ReplayError(format!(
                "a replay buffer needs positive sizes, got obs {obs_dim}, action {act_dim}, capacity {capacity}"
            )));
        }
        if obs_dim > MAX_OBS || act_dim > MAX_ACT {
            return Err(ReplayError(format!(
                "observations of {obs_dim} or actions of {act_dim} are larger than a record carries ({MAX_OBS}, {MAX_ACT})"
            )));
        }
        Ok(Replay {
            c: Columns {
                ring: Ring {
                    obs_dim,
                    act_dim,
                    capacity,
                    len: 0,
                    next: 0,
                    added: 0,
                },
                obs: vec![0.0; obs_dim * capacity],
                action: vec![0.0; act_dim * capacity],
                next_obs: vec![0.0; obs_dim * capacity],
                reward_forward: vec![0.0; capacity],
                reward_reset: vec![0.0; capacity],
                flags: vec![0; capacity],
                policy_version: vec![0; capacity],
            },
            aborts: [0, 0],
            phases: [0, 0],
        })
    }

    /// Entries held.
    pub fn len(&self) -> usize {
        self.c.ring.len
    }

    /// Whether nothing is held.
    pub fn is_empty(&self) -> bool {
        self.c.ring.len == 0
    }

    /// The most entries held.
    pub fn capacity(&self) -> usize {
        self.c.ring.capacity
    }

    /// Entries ever added (the ring overwrites the oldest past its capacity).
    pub fn added(&self) -> u64 {
        self.c.ring.added
    }

    /// Abort records held, of both policies.
    pub fn aborts(&self) -> usize {
        self.aborts.iter().sum()
    }

    /// Entries the agent `agent` learns from under `rules`.
    pub fn eligible(&self, agent: SampleFor, rules: DrawRules) -> usize {
        if let Some(p) = agent.own_phase(rules) {
            // Its own phase's entries, its own abort records among them.
            return self.phases[phase_index(p)];
        }
        let [forward, reset] = self.aborts;
        self.c.ring.len
            - match agent {
                SampleFor::Forward => reset,
                SampleFor::Reset => forward,
                SampleFor::Fall => forward + reset,
            }
    }

    /// Counts the abort records and the phases of the held entries again (after a load).
    fn recount(&mut self) {
        (self.aborts, self.phases) = ([0, 0], [0, 0]);
        for &f in &self.c.flags[..self.c.ring.len] {
            if let Some(p) = abort_of(f) {
                self.aborts[phase_index(p)] += 1;
            }
            self.phases[phase_index(flags::phase(f))] += 1;
        }
    }

    /// Observation and action sizes.
    pub fn dims(&self) -> (usize, usize) {
        (self.c.ring.obs_dim, self.c.ring.act_dim)
    }

    /// Stores a record as an actor sent it (its first `obs_dim` and `act_dim` values). A record
    /// with a non-finite value is refused, the buffer unchanged: a broken simulation must not
    /// reach the networks.
    pub fn push(&mut self, r: &TransitionRecord) -> Result<(), ReplayError> {
        let c = &mut self.c;
        let (o, a) = (c.ring.obs_dim, c.ring.act_dim);
        let (obs, action, next_obs) = (&r.obs[..o], &r.action[..a], &r.next_obs[..o]);
        let rewards = [r.reward_forward, r.reward_reset];
        if obs
            .iter()
            .chain(action)
            .chain(next_obs)
            .chain(&rewards)
            .any(|v| !v.is_finite())
        {
            return Err(ReplayError("refused an entry with a non-finite value".into()));
        }
        let i = c.ring.next;
        if c.ring.len == c.ring.capacity {
            if let Some(p) = abort_of(c.flags[i]) {
                self.aborts[phase_index(p)] -= 1;
            }
            self.phases[phase_index(flags::phase(c.flags[i]))] -= 1;
        }
        c.obs[i * o..(i + 1) * o].copy_from_slice(obs);
        c.action[i * a..(i + 1) * a].copy_from_slice(action);
        c.next_obs[i * o..(i + 1) * o].copy_from_slice(next_obs);
        (c.reward_forward[i], c.reward_reset[i]) = (r.reward_forward, r.reward_reset);
        c.flags[i] = r.flags;
        c.policy_version[i] = r.policy_version;
        if let Some(p) = abort_of(r.flags) {
            self.aborts[phase_index(p)] += 1;
        }
        self.phases[phase_index(flags::phase(r.flags))] += 1;
        c.ring.next = (i + 1) % c.ring.capacity;
        c.ring.len = (c.ring.len + 1).min(c.ring.capacity);
        c.ring.added += 1;
        Ok(())
    }

    /// Entry `i` (0 is the oldest held).
    pub fn get(&self, i: usize) -> Entry<'_> {
        assert!(i < self.c.ring.len, "entry {i} of {}", self.c.ring.len);
        let c = &self.c;
        let j = if c.ring.len == c.ring.capacity {
            (c.ring.next + i) % c.ring.capacity
        } else {
            i
        };
        let (o, a) = (c.ring.obs_dim, c.ring.act_dim);
        Entry {
            obs: &c.obs[j * o..(j + 1) * o],
            action: &c.action[j * a..(j + 1) * a],
            next_obs: &c.next_obs[j * o..(j + 1) * o],
            reward_forward: c.reward_forward[j],
            reward_reset: c.reward_reset[j],
            flags: c.flags[j],
            policy_version: c.policy_version[j],
        }
    }

    /// Fills `batch` with entries drawn uniformly (with replacement) from those `agent` learns
    /// from under `rules`, with `agent`'s reward and bootstrap mask.
    pub fn sample_into(
        &self,
        agent: SampleFor,
        rules: DrawRules,
        batch: &mut Minibatch,
        rng: &mut Rng,
    ) -> Result<(), ReplayError> {
        self.sample_slots_into(agent, rules, batch, rng, None)
    }

    /// [`Replay::sample_into`], writing into `slots` (when given) the ring slot each sample
    /// came from, for [`Replay::later_state`].
    pub fn sample_slots_into(
        &self,
        agent: SampleFor,
        rules: DrawRules,
        batch: &mut Minibatch,
        rng: &mut Rng,
        mut slots: Option<&mut Vec<usize>>,
    ) -> Result<(), ReplayError> {
        if let Some(s) = slots.as_deref_mut() {
            s.clear();
        }
        let c = &self.c;
        if (batch.obs_dim, batch.act_dim) != (c.ring.obs_dim, c.ring.act_dim) {
            return Err(ReplayError(format!(
                "minibatch sizes (obs {}, action {}) differ from the buffer's (obs {}, action {})",
                batch.obs_dim, batch.act_dim, c.ring.obs_dim, c.ring.act_dim
            )));
        }
        if self.eligible(agent, rules) == 0 {
            return Err(ReplayError(format!(
                "no entries for the {agent:?} agent to sample yet"
            )));
        }
        let (o, a) = (c.ring.obs_dim, c.ring.act_dim);
        for i in 0..batch.size {
            // Rejection keeps the draw uniform over the agent's entries.
            let j = loop {
                let j = rng.random_range(0..c.ring.len);
                if agent.takes(rules, c.flags[j]) {
                    break j;
                }
            };
            let f = c.flags[j];
            let (reward, bootstrap) = match agent {
                SampleFor::Forward => (c.reward_forward[j], f & flags::TERMINATED == 0),
                SampleFor::Reset | SampleFor::Fall => (
                    c.reward_reset[j],
                    f & flags::ABORT == 0 && (!rules.stop_at_irreversible || f & flags::IRREVERSIBLE == 0),
                ),
            };
            if let Some(s) = slots.as_deref_mut() {
                s.push(j);
            }
            batch.set(
                i,
                &c.obs[j * o..(j + 1) * o],
                &c.action[j * a..(j + 1) * a],
                reward,
                &c.next_obs[j * o..(j + 1) * o],
                bootstrap,
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod draw_tests;
#[cfg(test)]
mod tests;
