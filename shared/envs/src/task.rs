//! The continuous tasks behind one interface: [`Task`] (an [`Env`] over `Vec<f32>` that can
//! also draw itself), the generic [`TaskEnv`] that turns a physics [`Model`] into one, its
//! [`TaskConfig`], and the registry [`make`].

use super::rewards::{ResetGoal, ResetPotential};
use super::scene::Scene;
use super::{ball_in_cup, cliff_cheetah, cliff_walker, peg_insertion, pusher};
use crate::env::{Env, GroundTruth, Reset, Space, Step};
use lnt_seeding::{self as seeding, Rng};
use serde::{Deserialize, Serialize};
use std::fmt;

/// The names [`make`] knows, in the paper's order.
pub const TASKS: [&str; 5] = [
    cliff_cheetah::NAME,
    cliff_walker::NAME,
    pusher::NAME,
    ball_in_cup::NAME,
    peg_insertion::NAME,
];

/// A continuous task: an [`Env`] with observations and actions in `Vec<f32>` (actions in
/// [-1, 1]^d) that also knows its name, its episode length and how to draw its state.
pub trait Task: Env<Obs = Vec<f32>, Action = Vec<f32>> + Send {
    /// The registry name (`cliff_cheetah`, ..., `gym:Pusher-v5`).
    fn name(&self) -> &str;
    /// The episode length T (steps) for forward and reset episodes. The env never truncates by
    /// itself: the caller (the LNT controller) enforces T, since a reset episode can start
    /// mid-way through the env's life.
    fn episode_steps(&self) -> usize;
    /// Simulated seconds per step.
    fn control_dt(&self) -> f32;
    /// The current state as shapes, for a picture; `None` for a task lnt cannot draw (a
    /// Gymnasium env).
    fn scene(&self) -> Option<Scene>;
    /// A failure outside lnt's code since the last look (a Gymnasium env's Python raised), once.
    /// The step that met it reported a broken state; the run cannot go on.
    fn take_failure(&mut self) -> Option<String> {
        None
    }
    /// The reset potential `Φ` that `reset.potential_shaping` shapes the reset agent's reward
    /// with; `None` for a task without one (a Gymnasium env).
    fn reset_potential(&self) -> Option<ResetPotential> {
        None
    }
    /// The reset target that `reset.goal_relabel` conditions the reset agent on; `None` for a
    /// task without one.
    fn reset_goal(&self) -> Option<ResetGoal> {
        None
    }
}

/// Options of every task, as they come from a config file or the command line.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskConfig {
    /// The episode length T; `None` takes the task's default ([`super::spec`]).
    pub episode_steps: Option<i64>,
    /// Scales the start-pose perturbation; `None` is 1 (the spec's distribution), 0 starts
    /// exactly at the start pose.
    pub init_noise_scale: Option<f64>,
    /// Cliff tasks only: moves the start pose to this x (m), e.g. near the edge to watch a fall.
    /// The reset reward still measures the distance from x = 0.
    pub start_x: Option<f64>,
    /// Gymnasium envs only (`gym:...`): the Python module of the user's Leave No Trace hooks (a
    /// `.py` path, absolute once resolved, or an importable module name).
    pub gym_hooks: Option<String>,
    /// Which start distribution a hard reset samples; `None` is [`Start::Initial`].
    pub start: Option<Start>,
    /// Cliff tasks only: how the reset reward scores the distance from the start; `None` is
    /// [`ResetLocation::NearStart`].
    pub reset_location: Option<ResetLocation>,
    /// The reset reward in an irreversible state (the puck off the table, a fall into the pit),
    /// in [0, 1]; `None` keeps the task's own. The tasks' dense reset rewards still pay there
    /// (pusher's for reaching the fallen puck and keeping still, up to about 0.46 a step), so
    /// the reset critics value an irreversible state like a reachable one and the abort check
    /// does not stop the forward policy before it; 0 makes it worth nothing, as it is for the
    /// reset task: no reset policy can reach `S_reset` from it.
    pub irreversible_reset_reward: Option<f64>,
}

/// How a cliff task's reset reward scores the distance `|x|` from the start
/// (`rewards::location`), the cliff `L` m away.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ResetLocation {
    /// High only near the start, as the original code's reset reward: `S_reset` is standing
    /// within about 0.8–0.9 m of it.
    #[default]
    NearStart,
    /// App. F.2's `−|x|` made a score, `1 − |x|/L`, with the same slope all the way to the
    /// cliff: `S_reset` is standing within about 3.1–4.7 m of the start (cheetah; 1.3–2 m for
    /// the walker).
    Linear,
}

/// The start distribution of a task's hard resets.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Start {
    /// The task's initial state distribution (the spec's).
    #[default]
    Initial,
    /// Away from `S_reset`, where the reset task begins: the peg outside the hole (peg insertion
    /// only). The insert-only baseline of the paper's §6.6 trains and is evaluated from here.
    Away,
}

/// Why [`make`] refused.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TaskError {
    /// No task of this name.
    Unknown(String),
    /// The config is invalid; the message names the field and the value.
    BadConfig(String),
    /// The env could not be made (a Gymnasium env: Python's error, with what lnt was doing).
    Unavailable(String),
}

impl fmt::Display for TaskError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TaskError::Unknown(name) => {
                write!(
                    f,
                    "unknown task '{name}' (expected one of: {}, or gym:ID for a Gymnasium env)",
                    TASKS.join(", ")
                )
            }
            TaskError::BadConfig(m) | TaskError::Unavailable(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for TaskError {}

/// The validated options a [`Model`] is built with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// The episode length T.
    pub episode_steps: usize,
    /// The start-pose perturbation scale.
    pub init_noise_scale: f32,
    /// Where the start pose stands along x (m); 0 unless a cliff task's config moves it.
    pub start_x: f32,
    /// Hard resets sample the [`Start::Away`] distribution.
    pub away: bool,
    /// How a cliff task's reset reward scores the distance from the start.
    pub reset_location: ResetLocation,
    /// The reset reward in an irreversible state, when the config sets it.
    pub irreversible_reset_reward: Option<f32>,
}

impl TaskConfig {
    /// Checks the config against a task whose default episode length is `default_steps`.
    pub fn validate(
        &self,
        task: &str,
        default_steps: usize,
        movable_start: bool,
        away_start: bool,
    ) -> Result<Options, TaskError> {
        let episode_steps = match self.episode_steps {
            None => default_steps,
            Some(n) if (1..=1_000_000_000).contains(&n) => n as usize,
            Some(n) => {
                return Err(TaskError::BadConfig(format!(
                    "{task}: episode_steps must be a positive number of steps, got {n}"
                )));
            }
        };
        let scale = self.init_noise_scale.unwrap_or(1.0);
        if !(scale.is_finite() && (0.0..=100.0).contains(&scale)) {
            return Err(TaskError::BadConfig(format!(
                "{task}: init_noise_scale must be a finite number in [0, 100], got {scale}"
            )));
        }
        if self.gym_hooks.is_some() {
            return Err(TaskError::BadConfig(format!(
                "{task}: gym_hooks (--gym-hooks) applies only to Gymnasium envs (gym:ID)"
            )));
        }
        let start_x = match self.start_x {
            None => 0.0,
            Some(_) if !movable_start => {
                return Err(TaskError::BadConfig(format!(
                    "{task}: start_x applies only to the cliff tasks (cliff_cheetah, cliff_walker)"
                )));
            }
            Some(x) if x.is_finite() && (-1.5..=20.0).contains(&x) => x as f32,
            Some(x) => {
                return Err(TaskError::BadConfig(format!(
                    "{task}: start_x must be a finite number in [-1.5, 20] m, got {x}"
                )));
            }
        };
        let away = self.start == Some(Start::Away);
        if away && !away_start {
            return Err(TaskError::BadConfig(format!(
                "{task}: start = \"away\" applies only to peg_insertion (the only task with a start distribution away from S_reset)"
            )));
        }
        if self.reset_location.is_some() && !movable_start {
            return Err(TaskError::BadConfig(format!(
                "{task}: reset_location applies only to the cliff tasks (cliff_cheetah, cliff_walker)"
            )));
        }
        let irreversible_reset_reward = match self.irreversible_reset_reward {
            None => None,
            Some(r) if r.is_finite() && (0.0..=1.0).contains(&r) => Some(r as f32),
            Some(r) => {
                return Err(TaskError::BadConfig(format!(
                    "{task}: irreversible_reset_reward must be a finite number in [0, 1] (the reset rewards' range), got {r}"
                )));
            }
        };
        Ok(Options {
            irreversible_reset_reward,
            episode_steps,
            init_noise_scale: scale as f32,
            start_x,
            away,
            reset_location: self.reset_location.unwrap_or_default(),
        })
    }
}

/// Builds the task `name` with `config`.
pub fn make(name: &str, config: &TaskConfig) -> Result<Box<dyn Task>, TaskError> {
    Ok(match name {
        cliff_cheetah::NAME => Box::new(TaskEnv::<cliff_cheetah::CliffCheetah>::new(config)?),
        cliff_walker::NAME => Box::new(TaskEnv::<cliff_walker::CliffWalker>::new(config)?),
        pusher::NAME => Box::new(TaskEnv::<pusher::Pusher>::new(config)?),
        ball_in_cup::NAME => Box::new(TaskEnv::<ball_in_cup::BallInCup>::new(config)?),
        peg_insertion::NAME => Box::new(TaskEnv::<peg_insertion::PegInsertion>::new(config)?),
        _ => return Err(TaskError::Unknown(name.to_string())),
    })
}

/// What a task's physics provides; [`TaskEnv`] does the rest (seeding, action clamping, break
/// detection, the Env contract).
pub trait Model: Send + Sized {
    /// The registry name.
    const NAME: &'static str;
    /// The default episode length.
    const EPISODE_STEPS: usize;
    /// Observation dimension.
    const OBS_DIM: usize;
    /// Action dimension.
    const ACT_DIM: usize;
    /// Whether [`TaskConfig::start_x`] can move the start pose (and
    /// [`TaskConfig::reset_location`] applies: the cliff tasks).
    const MOVABLE_START: bool = false;
    /// Whether the task has a [`Start::Away`] distribution (which `hard_reset` samples when
    /// `options.away`).
    const AWAY_START: bool = false;

    /// Builds the world at its start pose (and keeps a snapshot of it).
    fn build() -> Self;
    /// Restores the start snapshot and perturbs it: a sample of the initial state distribution
    /// with the perturbation scaled by `options.init_noise_scale` (of the [`Start::Away`] one
    /// when `options.away`).
    fn hard_reset(&mut self, rng: &mut Rng, options: &Options);
    /// Holds `action` (clamped, finite, of `ACT_DIM`) for one step. `false` if the physics
    /// broke (a quarantined body).
    fn step(&mut self, action: &[f32]) -> bool;
    /// Writes the observation.
    fn observe(&self, out: &mut Vec<f32>);
    /// The (forward, reset) rewards of the state observed as `obs`, after `action` (zeros for
    /// the initial state), under `options`.
    fn rewards(&self, obs: &[f32], action: &[f32], options: &Options) -> (f32, f32);
    /// Whether the state is irreversible (sticky until the next hard reset).
    fn irreversible(&self) -> bool;
    /// The shapes of the state.
    fn scene(&self) -> Scene;
    /// Simulated seconds per step.
    fn control_dt(&self) -> f32;
    /// The reset potential ([`Task::reset_potential`]).
    fn reset_potential() -> Option<ResetPotential> {
        None
    }
    /// The reset target ([`Task::reset_goal`]).
    fn reset_goal() -> Option<ResetGoal> {
        None
    }
}

/// A [`Model`] made an [`Env`] and a [`Task`].
pub struct TaskEnv<M: Model> {
    model: M,
    options: Options,
    rng: Rng,
    observation_space: Space,
    action_space: Space,
    action: Vec<f32>,
    last_obs: Vec<f32>,
    broken: bool,
}

impl<M: Model> TaskEnv<M> {
    /// The task with a validated `config`, at a first sample of its start distribution (seed 0).
    pub fn new(config: &TaskConfig) -> Result<Self, TaskError> {
        let options = config.validate(M::NAME, M::EPISODE_STEPS, M::MOVABLE_START, M::AWAY_START)?;
        let mut env = TaskEnv {
            model: M::build(),
            options,
            rng: seeding::rng(0, &["env", M::NAME], 0),
            observation_space: Space::uniform_box(M::OBS_DIM, f32::NEG_INFINITY, f32::INFINITY),
            action_space: Space::uniform_box(M::ACT_DIM, -1.0, 1.0),
            action: vec![0.0; M::ACT_DIM],
            last_obs: Vec::with_capacity(M::OBS_DIM),
            broken: false,
        };
        env.reset(Some(0));
        Ok(env)
    }

    /// The physics model (for tests and tools that look inside).
    pub fn model(&self) -> &M {
        &self.model
    }

    /// The physics model, mutably (tests break it on purpose).
    pub fn model_mut(&mut self) -> &mut M {
        &mut self.model
    }

    fn truth(&self) -> GroundTruth {
        GroundTruth {
            irreversible: self.model.irreversible(),
            needs_hard_reset: self.broken,
        }
    }
}

/// Copies `action` into `out` as ACT_DIM finite values in [-1, 1]: missing or non-finite
/// entries become 0, extra entries are ignored.
fn sanitize(action: &[f32], out: &mut [f32]) {
    for (i, o) in out.iter_mut().enumerate() {
        let a = action.get(i).copied().unwrap_or(0.0);
        *o = if a.is_finite() { a.clamp(-1.0, 1.0) } else { 0.0 };
    }
}

impl<M: Model> Env for TaskEnv<M> {
    type Obs = Vec<f32>;
    type Action = Vec<f32>;

    fn observation_space(&self) -> &Space {
        &self.observation_space
    }

    fn action_space(&self) -> &Space {
        &self.action_space
    }

    fn reset(&mut self, seed: Option<u64>) -> Reset<Vec<f32>> {
        if let Some(s) = seed {
            self.rng = seeding::rng(s, &["env", M::NAME], 0);
        }
        self.model.hard_reset(&mut self.rng, &self.options);
        let mut obs = Vec::with_capacity(M::OBS_DIM);
        self.model.observe(&mut obs);
        self.broken = !obs.iter().all(|v| v.is_finite());
        let zero = vec![0.0; M::ACT_DIM];
        let (_, reward_reset) = if self.broken {
            (0.0, 0.0)
        } else {
            self.model.rewards(&obs, &zero, &self.options)
        };
        self.last_obs.clone_from(&obs);
        Reset {
            obs,
            reward_reset,
            truth: self.truth(),
        }
    }

    fn step(&mut self, action: &Vec<f32>) -> Step<Vec<f32>> {
        let mut obs = Vec::with_capacity(M::OBS_DIM);
        if !self.broken {
            let mut a = std::mem::take(&mut self.action);
            sanitize(action, &mut a);
            let ok = self.model.step(&a);
            self.model.observe(&mut obs);
            self.broken = !ok || !obs.iter().all(|v| v.is_finite());
            let (reward_forward, mut reward_reset) = if self.broken {
                (0.0, 0.0)
            } else {
                self.model.rewards(&obs, &a, &self.options)
            };
            if let Some(r) = self.options.irreversible_reset_reward
                && self.model.irreversible()
            {
                reward_reset = r;
            }
            self.action = a;
            if !self.broken {
                self.last_obs.clone_from(&obs);
                return Step {
                    obs,
                    reward_forward,
                    reward_reset,
                    terminated: false,
                    truncated: false,
                    truth: self.truth(),
                };
            }
        }
        Step {
            obs: self.last_obs.clone(),
            reward_forward: 0.0,
            reward_reset: 0.0,
            terminated: false,
            truncated: false,
            truth: self.truth(),
        }
    }
}

impl<M: Model> Task for TaskEnv<M> {
    fn name(&self) -> &str {
        M::NAME
    }

    fn episode_steps(&self) -> usize {
        self.options.episode_steps
    }

    fn control_dt(&self) -> f32 {
        self.model.control_dt()
    }

    fn scene(&self) -> Option<Scene> {
        Some(self.model.scene())
    }

    fn reset_potential(&self) -> Option<ResetPotential> {
        M::reset_potential()
    }

    fn reset_goal(&self) -> Option<ResetGoal> {
        M::reset_goal()
    }
}
