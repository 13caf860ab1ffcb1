//! What one decision of the controller reports: the executed step or the refused action, and the
//! ends of episodes and hard resets it brought.

use super::controller::Phase;
use lnt_envs::env::GroundTruth;

/// One executed env step, with everything either agent learns from.
#[derive(Clone, Debug, PartialEq)]
pub struct Transition<O, A> {
    /// Which policy acted.
    pub phase: Phase,
    /// The state the action was taken in.
    pub obs: O,
    /// The executed action.
    pub action: A,
    /// The state reached.
    pub next_obs: O,
    /// `r_f` of the step.
    pub reward_forward: f32,
    /// `r_r` of the state reached.
    pub reward_reset: f32,
    /// The forward task terminated here (the forward agent does not bootstrap past it).
    pub terminated: bool,
    /// The acting phase's episode was cut here by a limit (`T_f`, `T_r`, the env's own limit or a
    /// broken simulation). An episode cut by an abort ends on the abort, not on a transition.
    pub truncated: bool,
    /// `next_obs` lies in `S_reset` (`r_r > r_min`).
    pub in_reset_region: bool,
    /// Ground truth of the state reached.
    pub truth: GroundTruth,
}

/// An action refused by the reset ensemble: a forward action, or with
/// [`LntConfig::reset_check`](crate::LntConfig::reset_check) a reset action (the tick's phase tells which). It was never
/// executed.
#[derive(Clone, Debug, PartialEq)]
pub struct AbortEvent<O, A> {
    /// The state in which the action was proposed.
    pub obs: O,
    /// The refused action.
    pub action: A,
    /// The folded reset Q-value that fell below `Q_min` (NaN counts as below).
    pub q: f32,
    /// Whether the agent of the tick's phase should learn `(obs, action)` as a zero-reward
    /// terminal ([`AbortRecord::ZeroTerminal`](crate::AbortRecord::ZeroTerminal)): a forward
    /// action's by `abort_record`, a reset action's by `reset_refusal_record`. The other agent
    /// never learns from it.
    pub teach: bool,
}

/// What the decision of one tick did.
#[derive(Clone, Debug, PartialEq)]
pub enum Event<O, A> {
    /// The action was executed.
    Executed(Transition<O, A>),
    /// The action was refused (an early abort of a forward action, or a refused reset action).
    Aborted(AbortEvent<O, A>),
}

/// Why a forward episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ForwardEndCause {
    /// The forward task terminated.
    Terminated,
    /// `T_f` steps, or the env's own limit.
    TimeLimit,
    /// An early abort (a truncation, for the reset agent and for every count).
    Aborted,
    /// The simulation broke.
    EnvBroken,
}

/// The end of one forward episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ForwardEnd {
    /// Why it ended.
    pub cause: ForwardEndCause,
    /// Executed steps in it (0 if its first action was aborted).
    pub length: u32,
}

/// Why the env was hard reset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HardResetCause {
    /// N reset attempts failed ([`Mode::Lnt`](crate::Mode::Lnt)).
    FailedResets,
    /// After every forward episode ([`Mode::StatusQuo`](crate::Mode::StatusQuo)), or every reset episode
    /// ([`Mode::ResetOnly`](crate::Mode::ResetOnly)).
    Episodic,
    /// The simulation broke.
    EnvBroken,
    /// The check refused a reset action ([`LntConfig::reset_check`](crate::LntConfig::reset_check)).
    ResetRefused,
}

/// What one call of [`Controller::step`](crate::Controller::step) did. The bookkeeping after the decision (ends of
/// episodes, hard resets) is reported here too, in the order: forward end, reset end, hard reset.
#[derive(Clone, Debug, PartialEq)]
pub struct Tick<O, A> {
    /// The phase whose policy decided.
    pub phase: Phase,
    /// The decision's effect.
    pub event: Event<O, A>,
    /// A forward episode ended with this tick.
    pub forward_end: Option<ForwardEnd>,
    /// A reset attempt ended with this tick: `Some(true)` if it reached `S_reset` (possibly in 0
    /// steps, when the forward episode ended inside `S_reset`).
    pub reset_end: Option<bool>,
    /// The env was hard reset at the end of this tick.
    pub hard_reset: Option<HardResetCause>,
}
