//! The environments. Each implements [`crate::env::Env`].
//!
//! - [`gridworld`]: the didactic gridworld of the paper's §5, with absorbing cells, built from an
//!   ASCII [`grid_layout`].

pub mod grid_layout;
pub mod gridworld;
