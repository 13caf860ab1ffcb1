//! The environment contract, shaped like Gymnasium's `Env`.
//!
//! Two things differ from Gymnasium, both because Leave No Trace needs them:
//! every step reports **both** rewards (the forward task's `r_f` and the reset task's `r_r`, each
//! in [0, 1]), and a [`GroundTruth`] that an experimenter has but the agent never sees.
//! [`Env::reset`] samples the initial state distribution: it *is* the hard reset, and the
//! controller counts every call after the first.

use serde::{Deserialize, Serialize};

/// A bounded space of observations or actions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Space {
    /// The integers `0..n`.
    Discrete {
        /// How many values there are.
        n: usize,
    },
    /// Real vectors with per-dimension bounds `low[i] <= x[i] <= high[i]`.
    Box {
        /// Lower bounds, one per dimension.
        low: Vec<f32>,
        /// Upper bounds, one per dimension.
        high: Vec<f32>,
    },
}

impl Space {
    /// A box with the same bounds `[low, high]` in each of `dim` dimensions.
    pub fn uniform_box(dim: usize, low: f32, high: f32) -> Self {
        Space::Box {
            low: vec![low; dim],
            high: vec![high; dim],
        }
    }

    /// The number of values of a discrete space, or the dimension of a box.
    pub fn size(&self) -> usize {
        match self {
            Space::Discrete { n } => *n,
            Space::Box { low, .. } => low.len(),
        }
    }

    /// Whether `x` is a value of this discrete space (false for a box).
    pub fn contains_index(&self, x: usize) -> bool {
        matches!(self, Space::Discrete { n } if x < *n)
    }

    /// Whether `x` lies inside this box (false for a discrete space or a wrong dimension).
    pub fn contains_vector(&self, x: &[f32]) -> bool {
        match self {
            Space::Box { low, high } => {
                x.len() == low.len()
                    && x.iter()
                        .zip(low)
                        .zip(high)
                        .all(|((v, lo), hi)| *lo <= *v && *v <= *hi)
            }
            Space::Discrete { .. } => false,
        }
    }
}

/// Facts about the state that the experimenter knows and the agent never observes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GroundTruth {
    /// No policy can leave this state: only a hard reset gets out (the pit, the puck off the
    /// table, an absorbing cell).
    pub irreversible: bool,
    /// The simulation broke (a non-finite state, a quarantined body): the env must be hard reset
    /// before it can be stepped again.
    pub needs_hard_reset: bool,
}

/// What one [`Env::step`] returns.
#[derive(Clone, Debug, PartialEq)]
pub struct Step<O> {
    /// The observation of the state reached.
    pub obs: O,
    /// The forward (task) reward `r_f`, in [0, 1].
    pub reward_forward: f32,
    /// The reset reward `r_r` of the state reached, in [0, 1].
    pub reward_reset: f32,
    /// The forward task ended in a terminal state (no bootstrapping past it).
    pub terminated: bool,
    /// The env's own limit cut the episode here (the controller also enforces its own limits).
    pub truncated: bool,
    /// Ground truth of the state reached.
    pub truth: GroundTruth,
}

/// What one [`Env::reset`] returns: a state drawn from the initial state distribution.
#[derive(Clone, Debug, PartialEq)]
pub struct Reset<O> {
    /// The observation of the initial state.
    pub obs: O,
    /// The reset reward `r_r` of the initial state, in [0, 1].
    pub reward_reset: f32,
    /// Ground truth of the initial state.
    pub truth: GroundTruth,
}

/// An environment with a forward task and a reset task over the same states and actions.
pub trait Env {
    /// What the agent observes.
    type Obs: Clone;
    /// What the agent does.
    type Action: Clone;

    /// The space of observations.
    fn observation_space(&self) -> &Space;
    /// The space of actions.
    fn action_space(&self) -> &Space;
    /// Samples the initial state distribution (a hard reset). `Some(seed)` reseeds the env's
    /// random stream first; `None` continues it.
    fn reset(&mut self, seed: Option<u64>) -> Reset<Self::Obs>;
    /// Executes `action` for one control step.
    fn step(&mut self, action: &Self::Action) -> Step<Self::Obs>;
}

/// A boxed env is an env (so the controller can drive a task chosen by name at run time).
impl<E: Env + ?Sized> Env for Box<E> {
    type Obs = E::Obs;
    type Action = E::Action;

    fn observation_space(&self) -> &Space {
        (**self).observation_space()
    }
    fn action_space(&self) -> &Space {
        (**self).action_space()
    }
    fn reset(&mut self, seed: Option<u64>) -> Reset<Self::Obs> {
        (**self).reset(seed)
    }
    fn step(&mut self, action: &Self::Action) -> Step<Self::Obs> {
        (**self).step(action)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spaces_check_membership() {
        let d = Space::Discrete { n: 4 };
        assert!(d.contains_index(3) && !d.contains_index(4));
        assert!(!d.contains_vector(&[0.0]));
        let b = Space::uniform_box(2, -1.0, 1.0);
        assert_eq!(b.size(), 2);
        assert!(b.contains_vector(&[0.5, -1.0]));
        assert!(!b.contains_vector(&[1.5, 0.0]));
        assert!(!b.contains_vector(&[0.0]));
        assert!(!b.contains_index(0));
    }
}
