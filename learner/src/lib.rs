//! `lnt-learner`: the learner role. It trains the forward and reset agents from experience and
//! hands out their parameters.
//!
//! - [`train`]: a Leave No Trace training run on a continuous task (`lnt train`).
//! - [`tabular`]: ensembles of Q-tables, the agents of the gridworld study.
//! - [`ddpg`]: DDPG with an ensemble of critics on faer: the agents of the continuous tasks.
//! - [`replay`]: the replay buffer both agents learn from.
//! - [`bench_nn`]: the network benchmark (`lnt bench nn`).
//! - [`experiment`]: the paper's figures as grids of runs over seeds (`lnt experiment`).
//! - [`gridworld_study`]: the paper's §5 experiments, run in-process over seeds and `Q_min`.
//! - [`metrics`]: `metrics.csv` and TensorBoard event files of a training run.
//! - [`plot`]: what the learner's charts share (palette, axes, legend).
//! - [`operator`]: answers the actors' hard-reset requests (the simulator, or a person).
//! - [`cleanup`]: removes what dead processes left in shared memory (`lnt cleanup`).

pub mod bench_checkpoint;
pub mod bench_nn;
pub mod cleanup;
pub mod ddpg;
pub mod experiment;
pub mod gridworld_study;
pub mod metrics;
pub mod operator;
pub mod plot;
pub mod replay;
pub mod tabular;
pub mod train;
