//! `lnt-learner`: the learner role. It trains the forward and reset agents from experience and
//! hands out their parameters.
//!
//! - [`tabular`]: ensembles of Q-tables, the agents of the gridworld study.
//! - [`gridworld_study`]: the paper's §5 experiments, run in-process over seeds and `Q_min`.
//! - [`metrics`]: `metrics.csv` and TensorBoard event files of a training run.
//! - [`operator`]: answers the actors' hard-reset requests (the simulator, or a person).

pub mod gridworld_study;
pub mod metrics;
pub mod operator;
pub mod tabular;
