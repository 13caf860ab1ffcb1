//! `lnt-controller`: Leave No Trace's Algorithm 1 for one env: a forward policy that does the
//! task, a reset policy that undoes it, and early aborts decided by the reset policy's Q-ensemble.
//!
//! - [`config`]: the knobs of Algorithm 1 (modes, time limits, abort rule and `Q_min`, the hard
//!   reset rule, how the forward agent learns from an abort); [`check_options`]: the options of
//!   the checks beyond the paper's (of reset actions, by the fall critics).
//! - [`controller`]: Algorithm 1 as a state machine that an actor drives one decision at a time.
//! - [`tick`]: what one decision reports (the executed step or the refused action, episode ends,
//!   hard resets).
//! - [`counters`]: what the controller counts (steps, hard resets, aborts, resets, the status-quo
//!   counterfactual).

pub mod check_options;
pub mod config;
pub mod controller;
pub mod counters;
pub mod tick;

pub use config::{
    AbortRecord, AbortRule, ConfigError, FallArming, FallBackup, HardResetRule, LntConfig, Mode,
    ResetCheckBy, ResetRefusal,
};
pub use controller::{Controller, Phase, Policies};
pub use counters::{AbortLog, AttemptOrigin, Counters};
pub use tick::{AbortEvent, Event, ForwardEnd, ForwardEndCause, HardResetCause, Tick, Transition};
