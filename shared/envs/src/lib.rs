//! `lnt-envs`: the environments of lnt. Each implements [`env::Env`].
//!
//! - [`env`](mod@env): the Gymnasium-shaped environment trait, with both rewards and ground truth.
//! - [`gridworld`]: the didactic gridworld of the paper's §5, with absorbing cells, built from an
//!   ASCII [`grid_layout`].
//! - The paper's five continuous tasks on rapier, made by name with [`task::make`]:
//!   [`cliff_cheetah`], [`cliff_walker`], [`pusher`], [`ball_in_cup`], [`peg_insertion`]. Their
//!   rewards, reset regions, episode lengths and start distributions are in [`spec`]; what they
//!   share is in [`physics`], [`articulation`], [`legged`], [`rewards`] and [`scene`].
//! - [`point_mass`]: a 2-D point mass that must reach a goal (the DDPG learner's test task).

pub mod env;
pub mod grid_layout;
pub mod gridworld;

pub mod articulation;
pub mod ball_in_cup;
pub mod cliff_cheetah;
pub mod cliff_walker;
pub mod legged;
pub mod peg_insertion;
pub mod physics;
pub mod point_mass;
pub mod pusher;
pub mod rewards;
pub mod scene;
pub mod spec;
pub mod task;
#[cfg(test)]
mod task_tests;
