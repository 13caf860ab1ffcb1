//! `lnt-evaluator`: the evaluator role. It runs a copy of the forward policy by the paper's
//! protocol (a fixed number of steps from the initial state distribution, average reward per step),
//! in the learner as a thread or standalone from a checkpoint, and shows it.
//!
//! - [`protocol`]: the paper's evaluation of a forward policy.
//! - [`reset_eval`]: the reset evaluation: the reset policy from where forward episodes end.
//! - [`standalone`]: `lnt eval`, from a checkpoint or following a live run.
//! - [`render`]: draws a run of a continuous task as a PNG strip of frames or an animated GIF.
//! - [`font`]: the font every picture uses (these renders, and the learner's figures).

pub mod font;
pub mod protocol;
pub mod render;
pub mod reset_eval;
pub mod standalone;
