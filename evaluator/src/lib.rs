//! `lnt-evaluator`: runs and shows the forward policy.
//!
//! - [`render`]: draws a run of a continuous task as a PNG strip of frames or an animated GIF.

pub mod render;
