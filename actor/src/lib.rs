//! `lnt-actor`: the actor role. An actor steps its environment under the Leave No Trace
//! controller (`lnt_shared::lnt`), asks a snapshot of the reset ensemble to approve every forward
//! action, and sends its transitions to the learner.
//!
//! - [`process`]: `lnt-actor run`, one actor process of a training run.
//! - [`runner`]: one actor: its task under the controller, driven by the latest snapshot.
//! - [`policies`]: the forward and reset policies and the reset Q-ensemble of a snapshot.
//! - [`adder`]: ticks of the controller → batches of transitions for the learner.
//! - [`snapshot_client`]: the latest parameter snapshot of the learner.
//! - [`operator_client`]: hard resets through the operator.
//! - [`bench_envs`]: random-action env steps per second of each continuous task.

pub mod adder;
pub mod bench_envs;
pub mod operator_client;
pub mod policies;
pub mod process;
pub mod runner;
pub mod snapshot_client;

#[cfg(test)]
mod tests;
