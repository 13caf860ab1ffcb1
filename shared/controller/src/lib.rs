//! `lnt-controller`: Leave No Trace's Algorithm 1 for one env: a forward policy that does the
//! task, a reset policy that undoes it, and early aborts decided by the reset policy's Q-ensemble.
//!
//! - [`config`]: the knobs of Algorithm 1 (modes, time limits, abort rule and `Q_min`, the hard
//!   reset rule, how the forward agent learns from an abort).
//! - [`controller`]: Algorithm 1 as a state machine that an actor drives one decision at a time.
//! - [`counters`]: what the controller counts (steps, hard resets, aborts, resets, the status-quo
//!   counterfactual).

pub mod config;
pub mod controller;
pub mod counters;

pub use config::{AbortRecord, AbortRule, ConfigError, HardResetRule, LntConfig, Mode};
pub use controller::{
    AbortEvent, Controller, Event, ForwardEnd, ForwardEndCause, HardResetCause, Phase, Policies, Tick,
    Transition,
};
pub use counters::{AbortLog, AttemptOrigin, Counters};
