//! `lnt-actor`: steps environments under the Leave No Trace controller.
//!
//! - [`bench_envs`]: random-action env steps per second of each continuous task.

pub mod bench_envs;
