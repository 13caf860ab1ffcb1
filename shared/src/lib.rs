//! `lnt-shared`: the contracts every lnt process agrees on.
//!
//! - [`checkpoint`]: checkpoints written atomically, and the policy read back from one.
//! - [`cli`]: how every binary reports a failure and exits.
//! - [`env`]: the Gymnasium-shaped environment trait, with both rewards and ground truth.
//! - [`lnt`]: the Leave No Trace controller (Algorithm 1 of the paper) as a step-at-a-time state
//!   machine, its configuration, abort rules and counters.
//! - [`envs`]: the environments themselves.
//! - [`nn`]: network inference (the parameter arena, batch-1 policy and Q-ensemble, noise).
//! - [`ipc`]: the messages and iceoryx2 services that connect the processes.
//! - [`plotting`]: the font every picture uses.
//! - [`seeding`]: every random stream derived from one root seed.
//! - [`train_config`]: the resolved configuration of a training run, which all its processes read.

pub mod checkpoint;
pub mod cli;
pub mod env;
pub mod envs;
pub mod footprint;
pub mod ipc;
pub mod lnt;
pub mod nn;
pub mod plotting;
pub mod seeding;
pub mod train_config;
