//! The payloads that cross process boundaries. Every type is `repr(C)`, self-contained and has a
//! versioned type name: bump the `_vN` suffix on any change of layout, so that a process built
//! from other sources is refused when it opens a service instead of misreading the bytes.

use iceoryx2::prelude::ZeroCopySend;
use lnt_controller::{AbortEvent, Counters, Event, Phase, Tick, Transition};

/// The largest observation a task may have (the largest today, the walker's and the cheetah's,
/// is 18).
pub const MAX_OBS: usize = 32;
/// The largest action a task may have (the largest today, the cheetah's and the walker's, is 6).
pub const MAX_ACT: usize = 8;
/// Transitions per [`TransitionBatch`].
pub const BATCH_LEN: usize = 64;

/// Bits of [`TransitionRecord::flags`]; the replay stores them as they arrive.
pub mod flags {
    use lnt_controller::Phase;

    /// The forward task terminated at `next_obs`.
    pub const TERMINATED: u32 = 1;
    /// The acting phase's episode was cut at this step by a limit.
    pub const TRUNCATED: u32 = 1 << 1;
    /// `next_obs` lies in `S_reset`.
    pub const IN_RESET_REGION: u32 = 1 << 2;
    /// `next_obs` is irreversible (ground truth: for metrics, and for the reset agent's
    /// bootstrap mask only with `reset.irreversible_terminal`).
    pub const IRREVERSIBLE: u32 = 1 << 3;
    /// The reset policy acted (otherwise the forward policy).
    pub const RESET_PHASE: u32 = 1 << 4;
    /// Not an executed step but an action the check refused, recorded for the agent of its
    /// phase ([`RESET_PHASE`]) as a zero-reward terminal; `next_obs` is meaningless and no other
    /// agent learns from it.
    pub const ABORT: u32 = 1 << 5;

    /// Which policy acted in a record with these flags.
    pub fn phase(flags: u32) -> Phase {
        if flags & RESET_PHASE != 0 {
            Phase::Reset
        } else {
            Phase::Forward
        }
    }
}

/// One transition as sent: the observations and action zero-padded to the fixed maxima.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, ZeroCopySend)]
#[type_name("lnt::TransitionRecord_v1")]
pub struct TransitionRecord {
    /// The state acted in (the first `obs_dim` values).
    pub obs: [f32; MAX_OBS],
    /// The state reached (the first `obs_dim` values).
    pub next_obs: [f32; MAX_OBS],
    /// The action (the first `act_dim` values).
    pub action: [f32; MAX_ACT],
    /// `r_f` of the step.
    pub reward_forward: f32,
    /// `r_r` of the state reached.
    pub reward_reset: f32,
    /// [`flags`] bits.
    pub flags: u32,
    /// Padding that keeps the layout explicit.
    pub reserved: u32,
    /// The version of the parameter snapshot whose policy chose the action.
    pub policy_version: u64,
}

impl Default for TransitionRecord {
    fn default() -> Self {
        TransitionRecord {
            obs: [0.0; MAX_OBS],
            next_obs: [0.0; MAX_OBS],
            action: [0.0; MAX_ACT],
            reward_forward: 0.0,
            reward_reset: 0.0,
            flags: 0,
            reserved: 0,
            policy_version: 0,
        }
    }
}

impl TransitionRecord {
    /// Whether the reset policy acted.
    pub fn phase(&self) -> Phase {
        flags::phase(self.flags)
    }

    /// Whether all the given flag bits are set.
    pub fn has(&self, bits: u32) -> bool {
        self.flags & bits == bits
    }
}

fn pad<const N: usize>(v: &[f32]) -> [f32; N] {
    let mut out = [0.0; N];
    out[..v.len()].copy_from_slice(v);
    out
}

impl TransitionRecord {
    /// The record of an executed step. Panics if a vector exceeds [`MAX_OBS`] or [`MAX_ACT`]
    /// (actors check their task's dimensions once at start).
    pub fn executed(t: &Transition<Vec<f32>, Vec<f32>>, policy_version: u64) -> Self {
        let bit = |on: bool, b: u32| if on { b } else { 0 };
        TransitionRecord {
            obs: pad(&t.obs),
            next_obs: pad(&t.next_obs),
            action: pad(&t.action),
            reward_forward: t.reward_forward,
            reward_reset: t.reward_reset,
            flags: bit(t.terminated, flags::TERMINATED)
                | bit(t.truncated, flags::TRUNCATED)
                | bit(t.in_reset_region, flags::IN_RESET_REGION)
                | bit(t.truth.irreversible, flags::IRREVERSIBLE)
                | bit(t.phase == Phase::Reset, flags::RESET_PHASE),
            reserved: 0,
            policy_version,
        }
    }

    /// The record of an action the check refused to the policy of `phase`, for that policy's
    /// agent only.
    pub fn aborted(a: &AbortEvent<Vec<f32>, Vec<f32>>, phase: Phase, policy_version: u64) -> Self {
        let reset = if phase == Phase::Reset {
            flags::RESET_PHASE
        } else {
            0
        };
        TransitionRecord {
            obs: pad(&a.obs),
            next_obs: pad(&a.obs),
            action: pad(&a.action),
            flags: flags::ABORT | flags::TERMINATED | reset,
            policy_version,
            ..TransitionRecord::default()
        }
    }

    /// The record of whatever a tick of the controller produced for the learner: an executed step,
    /// an abort to teach the forward agent, or nothing (an abort recorded as nothing).
    pub fn of_tick(tick: &Tick<Vec<f32>, Vec<f32>>, policy_version: u64) -> Option<Self> {
        match &tick.event {
            Event::Executed(t) => Some(Self::executed(t, policy_version)),
            Event::Aborted(a) if a.teach => Some(Self::aborted(a, tick.phase, policy_version)),
            Event::Aborted(_) => None,
        }
    }
}

/// Up to [`BATCH_LEN`] transitions of one actor, with its running totals at the last of them.
#[repr(C)]
#[derive(Clone, Copy, Debug, ZeroCopySend)]
#[type_name("lnt::TransitionBatch_v7")]
pub struct TransitionBatch {
    /// The sending actor's rank.
    pub actor: u32,
    /// Which process of the rank sent it (a restarted actor is a new incarnation, its counters
    /// start again from zero).
    pub incarnation: u32,
    /// How many of `records` are filled.
    pub len: u32,
    /// Padding.
    pub reserved: u32,
    /// The actor's batch sequence number (gaps reveal dropped batches).
    pub seq: u64,
    /// The observation dimension of the task.
    pub obs_dim: u32,
    /// The action dimension of the task.
    pub act_dim: u32,
    /// The actor's counters after the last record.
    pub counters: Counters,
    /// Seconds the actor spent in IPC calls so far (for the IPC share of its time).
    pub ipc_seconds: f64,
    /// Seconds the actor has run so far.
    pub busy_seconds: f64,
    /// The transitions.
    pub records: [TransitionRecord; BATCH_LEN],
}

/// The header of a parameter snapshot; the payload is the flat `[f32]` parameter arena.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("lnt::SnapshotHeader_v1")]
pub struct SnapshotHeader {
    /// Increases with every published snapshot.
    pub version: u64,
    /// Learner updates done when it was taken.
    pub learner_updates: u64,
    /// Env steps received when it was taken.
    pub env_steps: u64,
    /// A hash of the parameter layout (network sizes, ensemble size, order of the parts); a
    /// reader refuses a snapshot whose hash differs from its own.
    pub layout_hash: u64,
    /// How many `f32` follow.
    pub floats: u64,
}

/// The most actors a run may have (the run control carries one entry per rank).
pub const MAX_ACTORS: usize = 64;

/// What the learner tells every actor: run, pause or stop, and how far each may go.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, ZeroCopySend)]
#[type_name("lnt::RunControl_v4")]
pub struct RunControl {
    /// [`RunControl::RUN`], [`RunControl::PAUSE`] or [`RunControl::STOP`].
    pub state: u32,
    /// Padding.
    pub reserved: u32,
    /// Increases with every message.
    pub generation: u64,
    /// Per rank: the decisions (env steps and early aborts) its current process may have taken, a
    /// rate limit that holds the ratio of updates to data.
    pub allowance: [u64; MAX_ACTORS],
    /// Per rank: the env steps its current process may take (its share of the budget, less what
    /// earlier processes of the rank took).
    pub env_step_cap: [u64; MAX_ACTORS],
    /// Per rank: the incarnation of the process that `allowance` and `env_step_cap` are for, or
    /// [`RunControl::NONE_HEARD`]. A restarted actor waits until the learner has heard from it:
    /// until then the numbers still count its dead predecessor as the current process, and
    /// would let it take the steps that one took again.
    pub counted_incarnation: [u64; MAX_ACTORS],
}

impl Default for RunControl {
    fn default() -> Self {
        RunControl {
            state: RunControl::PAUSE,
            reserved: 0,
            generation: 0,
            allowance: [0; MAX_ACTORS],
            env_step_cap: [0; MAX_ACTORS],
            counted_incarnation: [RunControl::NONE_HEARD; MAX_ACTORS],
        }
    }
}

impl RunControl {
    /// Step the environments.
    pub const RUN: u32 = 0;
    /// Hold, keeping the state.
    pub const PAUSE: u32 = 1;
    /// Finish: flush, say goodbye, exit.
    pub const STOP: u32 = 2;
    /// Decisions per env step of the budget that an actor may take at most: aborts take no env
    /// step, so an actor whose every action is refused still ends.
    pub const MAX_DECISIONS_PER_STEP: u64 = 20;
    /// [`RunControl::counted_incarnation`] of a rank no process of which has been heard from
    /// (since the start or the resume): its numbers hold for any process.
    pub const NONE_HEARD: u64 = u64::MAX;

    /// Whether the numbers of `rank` are for its process `incarnation`.
    pub fn counts(&self, rank: usize, incarnation: u32) -> bool {
        self.counted_incarnation
            .get(rank)
            .is_some_and(|&c| c == Self::NONE_HEARD || c == u64::from(incarnation))
    }

    /// Whether the actor of `rank`, in its process `incarnation`, with these counts may take one
    /// more decision.
    pub fn allows(&self, rank: usize, incarnation: u32, env_steps: u64, decisions: u64) -> bool {
        let (Some(&allowance), Some(&cap)) = (self.allowance.get(rank), self.env_step_cap.get(rank)) else {
            return false;
        };
        self.state == RunControl::RUN
            && self.counts(rank, incarnation)
            && decisions < allowance
            && env_steps < cap
            && decisions < cap.saturating_mul(Self::MAX_DECISIONS_PER_STEP)
    }
}

/// An actor asks the operator for a hard reset of its env.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("lnt::HardResetRequest_v1")]
pub struct HardResetRequest {
    /// The actor's rank.
    pub actor: u32,
    /// Why: [`HardResetRequest::PROTOCOL`] or [`HardResetRequest::START`].
    pub reason: u32,
    /// The actor's hard resets so far.
    pub count: u64,
}

impl HardResetRequest {
    /// A reset the controller decided (failed resets, the episodic protocol, a broken simulation).
    pub const PROTOCOL: u32 = 0;
    /// The first placement of the world.
    pub const START: u32 = 3;
}

/// The operator's answer: the world is reset (or may be reset by the simulator).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("lnt::HardResetResponse_v1")]
pub struct HardResetResponse {
    /// The actor the answer is for.
    pub actor: u32,
    /// 1 when the reset is done (or granted to the simulator).
    pub done: u32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_become_records_and_aborts_never_teleport() {
        use lnt_envs::env::GroundTruth;
        let t = Transition {
            phase: Phase::Reset,
            obs: vec![1.0, 2.0],
            action: vec![0.5],
            next_obs: vec![3.0, 4.0],
            reward_forward: 0.1,
            reward_reset: 0.9,
            terminated: false,
            truncated: true,
            in_reset_region: true,
            truth: GroundTruth {
                irreversible: true,
                needs_hard_reset: false,
            },
        };
        let tick = |event| Tick {
            phase: Phase::Forward,
            event,
            forward_end: None,
            reset_end: None,
            hard_reset: None,
        };
        let r = TransitionRecord::of_tick(&tick(Event::Executed(t)), 7).unwrap();
        assert_eq!(
            (&r.obs[..3], &r.next_obs[..3], r.action[0]),
            (&[1.0, 2.0, 0.0][..], &[3.0, 4.0, 0.0][..], 0.5)
        );
        assert_eq!(
            (r.reward_forward, r.reward_reset, r.policy_version),
            (0.1, 0.9, 7)
        );
        assert!(r.has(flags::TRUNCATED | flags::IN_RESET_REGION | flags::IRREVERSIBLE | flags::RESET_PHASE));
        assert!(!r.has(flags::TERMINATED) && !r.has(flags::ABORT));
        let abort = |teach| AbortEvent {
            obs: vec![5.0, 6.0],
            action: vec![-1.0],
            q: 0.0,
            teach,
        };
        let a = TransitionRecord::of_tick(&tick(Event::Aborted(abort(true))), 8).unwrap();
        assert!(a.has(flags::ABORT | flags::TERMINATED));
        assert_eq!(
            (a.reward_forward, a.next_obs[0]),
            (0.0, 5.0),
            "no jump to a post-reset state"
        );
        assert!(TransitionRecord::of_tick(&tick(Event::Aborted(abort(false))), 8).is_none());
        assert!(
            !a.has(flags::RESET_PHASE),
            "a refused forward action is the forward agent's"
        );
        // A refused reset action, taught, is the reset agent's.
        let reset_tick = Tick {
            phase: Phase::Reset,
            ..tick(Event::Aborted(abort(true)))
        };
        let r = TransitionRecord::of_tick(&reset_tick, 8).unwrap();
        assert!(r.has(flags::ABORT | flags::TERMINATED | flags::RESET_PHASE));
        assert_eq!(
            (r.phase(), r.reward_reset, r.next_obs[0]),
            (Phase::Reset, 0.0, 5.0)
        );
    }

    #[test]
    fn flags_tell_the_phase() {
        let mut r = TransitionRecord::default();
        assert_eq!(r.phase(), Phase::Forward);
        r.flags = flags::RESET_PHASE | flags::TRUNCATED;
        assert_eq!(r.phase(), Phase::Reset);
        assert!(r.has(flags::TRUNCATED) && !r.has(flags::ABORT));
    }
}
