//! The environments. Each implements [`crate::env::Env`].
//!
//! - [`gridworld`]: the didactic gridworld of the paper's §5, with absorbing cells, built from an
//!   ASCII [`grid_layout`].
//! - [`point_mass`]: a 2-D point mass that must reach a goal (the DDPG learner's test task).

pub mod grid_layout;
pub mod gridworld;
pub mod point_mass;
