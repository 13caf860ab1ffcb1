//! DDPG (Lillicrap et al. 2015) with an ensemble of `K` critics, trained on faer.
//!
//! - [`agent`]: one agent's arenas and its update step (critics in parallel, then the actor).
//! - [`critic`], [`actor`]: batched forward and backward passes of one network.
//! - [`dense`]: feature-major layers on faer.
//! - [`adam`]: Adam fused with the Polyak update of the targets.
//! - `grad_scratch`: the critics' per-thread gradient buffers.
//! - [`batch`]: the minibatch the networks read.
//! - [`obs_norm`]: running observation statistics, normalized minibatches, the map folded
//!   into the networks for acting.
//! - [`goal_input`]: a goal-conditioned agent's goal inputs, folded in for acting.
//! - [`prior`]: randomized prior functions inside the critics (frozen random units).
//! - [`smoothing`]: TD3's target policy smoothing.
//! - [`backup_draws`]: TD targets from the best of several actions.
//! - [`solo`]: a plain single-agent DDPG loop on an env (no Leave No Trace).

pub mod actor;
pub mod adam;
pub mod agent;
pub mod backup_draws;
pub mod batch;
pub mod critic;
pub mod dense;
pub mod goal_input;
mod grad_scratch;
pub mod obs_norm;
pub mod prior;
pub mod smoothing;
pub mod solo;

#[cfg(test)]
mod gradcheck;

pub use agent::{ActorTerm, AgentState, Ddpg, UpdateStats};
pub use batch::Minibatch;
pub use lnt_shared::ddpg_config::{ActorObjective, DdpgConfig};
