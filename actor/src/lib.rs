//! `lnt-actor`: the actor role. An actor steps its environment under the Leave No Trace
//! controller (`lnt_shared::lnt`), asks a snapshot of the reset ensemble to approve every forward
//! action, and sends its transitions to the learner.
//!
//! - [`adder`]: ticks of the controller → batches of transitions for the learner.
//! - [`snapshot_client`]: the latest parameter snapshot of the learner.
//! - [`operator_client`]: hard resets through the operator.
//! - [`bench_envs`]: random-action env steps per second of each continuous task.

pub mod adder;
pub mod bench_envs;
pub mod operator_client;
pub mod snapshot_client;

#[cfg(test)]
mod tests;
