//! `lnt-shared`: the contracts every lnt process agrees on. Two processes of a run read the same
//! configuration, exchange the same messages over the same services, and write or read the same
//! checkpoint format; all of that is defined here, and nothing else.
//!
//! - [`train_config`]: the resolved configuration of a training run (`config.toml`), which all its
//!   processes read; [`ddpg_config`] is its section for each agent.
//! - [`ipc`]: the messages and iceoryx2 services that connect the processes.
//! - [`checkpoint`]: checkpoints written atomically, and the policy read back from one.
//! - [`footprint`]: the memory a configuration needs, checked before anything is allocated.
//! - [`cli`]: how every binary reports a failure and exits.
//! - [`profile`]: where a process's time goes (`--profile`).
//!
//! What the contracts are made of lives in crates of its own beside this one: `lnt-seeding`
//! (every random stream from one root seed), `lnt-envs` (the tasks), `lnt-controller` (Algorithm
//! 1, its configuration and counters) and `lnt-nn` (network inference and the snapshot layout).

pub mod checkpoint;
pub mod cli;
pub mod ddpg_config;
pub mod footprint;
pub mod ipc;
pub mod profile;
pub mod tasks;
pub mod train_config;
