//! `lnt-actor`: the actor role. An actor steps its environment under the Leave No Trace
//! controller (`lnt_controller`), asks a snapshot of the reset ensemble to approve every forward
//! action, and sends its transitions to the learner.
//!
//! - [`process`]: `lnt-actor run`, one actor process of a training run.
//! - [`runner`]: one actor: its task under the controller, driven by the latest snapshot.
//! - [`adder`]: ticks of the controller → batches of transitions for the learner.
//! - [`snapshot`]: the learner's latest parameter snapshot, and the policies and reset
//!   Q-ensemble built from it.
//! - [`operator_client`]: hard resets through the operator.
//! - [`error`]: what can stop an actor.
//! - [`bench_envs`]: random-action env steps per second of each continuous task.

pub mod adder;
pub mod bench_envs;
pub mod error;
pub mod operator_client;
pub mod process;
pub mod runner;
pub mod snapshot;

#[cfg(test)]
mod tests;
