//! The resolved configuration of a training run, in one place: the learner writes it to
//! `RUN_DIR/config.toml`, every actor and the evaluator read it from there, so all processes of a
//! run agree on the task, the controller, the networks and the seeds.

use crate::ddpg_config::{DdpgConfig, TdTarget};
use crate::footprint;
use crate::tasks;
use lnt_controller::{AbortRecord, AbortRule, LntConfig, Mode};
use lnt_envs::spec::RESET_THRESHOLD;
use lnt_envs::task::{Start, Task, TaskConfig, TaskError};
use lnt_nn::noise::NoiseKind;
use lnt_nn::snapshot::SnapshotLayout;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A named set of defaults.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// Minutes on two cores: 5 reset critics, 2 forward critics, half an update per env step,
    /// τ = 0.005.
    Quick,
    /// The paper's settings (App. F.3): 20 critics per agent, one update per env step.
    Paper,
}

impl std::str::FromStr for Preset {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "quick" => Ok(Preset::Quick),
            "paper" => Ok(Preset::Paper),
            _ => Err(format!("unknown preset '{s}' (expected quick or paper)")),
        }
    }
}

impl std::fmt::Display for Preset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Preset::Quick => "quick",
            Preset::Paper => "paper",
        })
    }
}

/// What the run is: the task, the protocol, the budget, the processes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSection {
    /// The run's name: it names its shared-memory services (`lnt/<name>/...`).
    pub name: String,
    /// The task (`lnt_envs::task::TASKS`, or `gym:ID` / `gym:module:callable`).
    pub env: String,
    /// The defaults this run started from.
    pub preset: Preset,
    /// The root of every random stream.
    pub seed: u64,
    /// Actor processes (or in-process actors with `inline`).
    pub actors: usize,
    /// Env steps of all actors together (forward and reset) after which the run ends.
    pub steps: u64,
    /// The actors run inside the learner process, deterministically.
    pub inline: bool,
    /// A person performs hard resets and confirms each on the learner's terminal.
    pub manual_resets: bool,
}

/// The whole resolved configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// The run.
    pub run: RunSection,
    /// The task's options.
    pub task: TaskConfig,
    /// The Leave No Trace controller.
    pub lnt: LntConfig,
    /// The forward agent.
    pub forward: DdpgConfig,
    /// The reset agent (its critics are the ensemble that approves forward actions).
    pub reset: DdpgConfig,
    /// The learner.
    pub learner: LearnerSection,
}

/// A configuration that cannot be used, with the setting and the value named (bad input).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ConfigError(pub String);

/// What a user may set on top of a preset (`None` keeps the preset's value).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// The task.
    pub env: Option<String>,
    /// The protocol.
    pub mode: Option<Mode>,
    /// Actor processes.
    pub actors: Option<usize>,
    /// The env-step budget.
    pub steps: Option<u64>,
    /// The root seed.
    pub seed: Option<u64>,
    /// `Q_min`.
    pub q_min: Option<f32>,
    /// Critics of the reset ensemble.
    pub ensemble: Option<usize>,
    /// The abort rule.
    pub abort_rule: Option<AbortRule>,
    /// N, the reset attempts before a hard reset.
    pub reset_attempts: Option<u32>,
    /// In-process actors.
    pub inline: bool,
    /// Hard resets by a person.
    pub manual_resets: bool,
    /// A Gymnasium env's hooks module (made absolute here when it is a `.py` path).
    pub gym_hooks: Option<String>,
}

impl Overrides {
    /// These overrides, each one left unset taken from `fallback` (the switches set in either).
    pub fn or(self, fallback: &Overrides) -> Overrides {
        let f = fallback.clone();
        Overrides {
            env: self.env.or(f.env),
            mode: self.mode.or(f.mode),
            actors: self.actors.or(f.actors),
            steps: self.steps.or(f.steps),
            seed: self.seed.or(f.seed),
            q_min: self.q_min.or(f.q_min),
            ensemble: self.ensemble.or(f.ensemble),
            abort_rule: self.abort_rule.or(f.abort_rule),
            reset_attempts: self.reset_attempts.or(f.reset_attempts),
            inline: self.inline || f.inline,
            manual_resets: self.manual_resets || f.manual_resets,
            gym_hooks: self.gym_hooks.or(f.gym_hooks),
        }
    }

    /// The config keys of the settings these overrides give (`q_min` is `lnt.q_min`, …): where a
    /// config file holds them too, the overrides win ([`TrainConfig::resolve`] applies them).
    pub fn setting_keys(&self) -> Vec<&'static str> {
        [
            (self.q_min.is_some(), "lnt.q_min"),
            (self.ensemble.is_some(), "reset.critics"),
            (self.abort_rule.is_some(), "lnt.abort_rule"),
            (self.reset_attempts.is_some(), "lnt.reset_attempts"),
        ]
        .into_iter()
        .filter_map(|(given, key)| given.then_some(key))
        .collect()
    }
}

/// A hooks module as the actors will load it: a `.py` path made absolute (they may start in
/// another directory), checked to exist; a module name as it is.
fn absolute_module(hooks: &str) -> Result<String, String> {
    if !hooks.ends_with(".py") {
        return Ok(hooks.to_string());
    }
    std::fs::canonicalize(hooks)
        .map(|p| p.to_string_lossy().into_owned())
        .map_err(|e| format!("--gym-hooks '{hooks}': {e}"))
}

/// The default task of `deploy/lnt train`.
pub const DEFAULT_ENV: &str = "pusher";

impl TrainConfig {
    /// The run's env, as every process of the run makes it.
    pub fn make_env(&self) -> Result<Box<dyn Task>, TaskError> {
        tasks::make(&self.run.env, &self.task, self.lnt.mode.trains_reset())
    }

    /// The task configuration of the evaluation env: the run's, starting away from `S_reset`
    /// when the evaluations run the reset policy.
    pub fn eval_task(&self) -> TaskConfig {
        match self.learner.eval_policy {
            EvalPolicy::Forward => self.task.clone(),
            EvalPolicy::Reset => TaskConfig {
                start: Some(Start::Away),
                ..self.task.clone()
            },
        }
    }

    /// The layout of the snapshots the learner publishes, for a task of `obs` × `act` dimensions.
    pub fn snapshot_layout(&self, obs: usize, act: usize) -> SnapshotLayout {
        SnapshotLayout::new(self.forward.layout(obs, act), self.reset.layout(obs, act))
            .with_fall(self.fall_agent().map(|c| c.layout(obs, act)))
    }

    /// The fall agent (the fall check's ensemble), with `lnt.fall_check` in Leave No Trace: the
    /// reset agent's [`DdpgConfig::fall_agent`] with the `lnt.fall_*` critics, γ and draws.
    pub fn fall_agent(&self) -> Option<DdpgConfig> {
        (self.lnt.fall_check && self.lnt.mode == Mode::Lnt).then(|| DdpgConfig {
            gamma: self.lnt.fall_gamma.unwrap_or(self.reset.gamma),
            backup_draws: self.lnt.fall_backup_draws.unwrap_or(self.reset.backup_draws),
            ..self.reset.fall_agent(self.lnt.fall_critics)
        })
    }

    /// The configuration of `preset` with `overrides`, for a run named `name`; checked.
    pub fn resolve(preset: Preset, overrides: &Overrides, name: &str) -> Result<Self, ConfigError> {
        Self::resolve_text(preset, overrides, name).map_err(ConfigError)
    }

    fn resolve_text(preset: Preset, overrides: &Overrides, name: &str) -> Result<Self, String> {
        let env = overrides.env.clone().unwrap_or_else(|| DEFAULT_ENV.to_string());
        let mode = overrides.mode.unwrap_or(Mode::Lnt);
        // The insert-only baseline (§6.6) starts every reset episode away from S_reset.
        let task = TaskConfig {
            gym_hooks: overrides.gym_hooks.as_deref().map(absolute_module).transpose()?,
            start: (mode == Mode::ResetOnly).then_some(Start::Away),
            ..TaskConfig::default()
        };
        let probe = tasks::probe(&env, &task, mode.trains_reset()).map_err(|e| e.to_string())?;
        let episode = probe.episode_steps() as u32;
        let (quick, noise) = (preset == Preset::Quick, NoiseKind::kim());
        // Ball in cup's catch needs a swing: around a still policy, KIM's noise (σ 0.2, a
        // stationary deviation of 0.38) puts the ball in the cup in 2% of the episodes and the
        // status quo never learned to catch; σ 0.5 in 29%, and the status quo learns
        // (`docs/results.md`, "Ball in cup").
        let forward_noise = if env == lnt_envs::ball_in_cup::NAME {
            NoiseKind::OrnsteinUhlenbeck {
                theta: 0.15,
                sigma: 0.5,
                dt: 1.0,
            }
        } else {
            noise
        };
        // Quick runs move the targets 5× faster (τ = 0.005, the common DDPG/TD3 value): with
        // KIM's 0.001 the reset critics need tens of thousands of updates to value the start
        // state above Q_min, longer than a quick run lasts.
        let tau = if quick { 0.005 } else { 0.001 };
        // Quick runs train the forward agent as TD3 does (its two critics regress on the lower
        // target value, smoothed target actions, the actor every second update): with DDPG's
        // targets the pusher's forward eval swung widely between evaluations late in a run
        // (`docs/results.md`).
        // The paper preset keeps DDPG; the reset agent keeps independent critics, the ensemble.
        let forward = DdpgConfig {
            critics: if quick { 2 } else { 20 },
            noise: forward_noise,
            tau,
            td_target: if quick { TdTarget::Min } else { TdTarget::Own },
            target_noise: if quick { 0.2 } else { 0.0 },
            policy_delay: if quick { 2 } else { 1 },
            ..DdpgConfig::default()
        };
        // In the modes with no reset agent the rate is unread, and stays 1 (their runs' keys).
        let update_scale = default_reset_update_scale(&env, quick && mode.trains_reset());
        let reset = DdpgConfig {
            critics: overrides.ensemble.unwrap_or(if quick { 5 } else { 20 }),
            noise,
            tau,
            update_scale,
            ..DdpgConfig::default()
        };
        // Quick: 60k steps, a budget at which pusher's LNT run mostly comes within 20% of the
        // status quo's eval with at most half its hard resets (`docs/results.md`).
        let steps = overrides.steps.unwrap_or(if quick { 60_000 } else { 1_000_000 });
        let q_min = overrides.q_min.unwrap_or(default_q_min(&env));
        let checks = default_checks(quick && mode == Mode::Lnt && default_fall_check(&env));
        let config = TrainConfig {
            run: RunSection {
                name: name.to_string(),
                env,
                preset,
                seed: overrides.seed.unwrap_or(0),
                actors: overrides.actors.unwrap_or(1),
                steps,
                inline: overrides.inline,
                manual_resets: overrides.manual_resets,
            },
            task,
            lnt: LntConfig {
                mode,
                forward_steps: episode,
                reset_steps: episode,
                abort_rule: overrides.abort_rule.unwrap_or(AbortRule::Min),
                q_min,
                reset_reward_min: RESET_THRESHOLD,
                reset_attempts: overrides.reset_attempts.unwrap_or(1),
                // The continuous tasks' first refusals come in storms at the start states, as
                // soon as the reset ensemble values the start above Q_min: taught to the forward
                // agent as zero-reward terminals they pinned its policy near its first eval
                // (`docs/results.md`).
                abort_record: AbortRecord::Nothing,
                abort_log_capacity: 0,
                abort_grace_steps: 0,
                // Algorithm 1: every reset attempt takes a step, so a refusal in S_reset costs
                // budget instead of repeating without one (`docs/results.md`).
                reset_min_steps: 1,
                ..checks
            },
            forward,
            reset,
            learner: LearnerSection {
                cadence: Cadence::Both,
                updates_per_step: if quick { 0.5 } else { 1.0 },
                step_slack: 1_000,
                snapshot_every: if quick { 50 } else { 100 },
                eval_every: (steps / 20).max(1_000),
                eval_steps: 1_000.max(u64::from(episode)),
                eval_policy: if mode == Mode::ResetOnly {
                    EvalPolicy::Reset
                } else {
                    EvalPolicy::Forward
                },
                reset_eval_attempts: default_reset_eval_attempts(),
                checkpoint_every_s: 50,
                report_every_s: 2.0,
            },
        };
        config.validate_text()?;
        Ok(config)
    }

    /// Checks everything, naming the first field that cannot work.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.validate_text().map_err(ConfigError)
    }

    fn validate_text(&self) -> Result<(), String> {
        let r = &self.run;
        crate::ipc::RunName::new(&r.name).map_err(|e| e.to_string())?;
        let env = self.make_env().map_err(|e| e.to_string())?;
        if r.actors == 0 || r.actors > crate::ipc::messages::MAX_ACTORS {
            let most = crate::ipc::messages::MAX_ACTORS;
            return Err(format!("actors must be between 1 and {most}, got {}", r.actors));
        }
        if r.steps == 0 {
            return Err("steps (the env-step budget) must be at least 1".into());
        }
        if r.seed > i64::MAX as u64 {
            let (most, seed) = (i64::MAX, r.seed);
            return Err(format!(
                "seed must be at most {most} (a TOML integer in config.toml), got {seed}"
            ));
        }
        if r.inline && r.manual_resets {
            return Err("manual resets need actor processes: drop --inline or --manual-resets".into());
        }
        self.lnt.validate().map_err(|e| e.to_string())?;
        if self.lnt.mode != Mode::Lnt && (self.lnt.reset_check || self.lnt.fall_check) {
            return Err(format!(
                "reset_check and fall_check are options of the abort check, which mode {} does not run (mode lnt does)",
                self.lnt.mode
            ));
        }
        if self.lnt.reset_refusal_record != AbortRecord::Nothing && self.reset.recomputes_rewards() {
            return Err("reset_refusal_record's zero-reward terminals would be rewritten by reset.success_reward, reset.potential_shaping or reset.goal_relabel, which recompute the reset rewards from the next state: drop one or the other".into());
        }
        if self.lnt.reset_actor_fall_weight.is_some() && self.reset.goal_relabel != 0.0 {
            return Err("lnt.reset_actor_fall_weight gives the reset actor the fall critics' gradient at its minibatch's observations, which a goal-conditioned reset agent's hold with the goal and the fall critics read without: drop reset.goal_relabel or the weight".into());
        }
        if self.lnt.mode == Mode::ResetOnly && self.task.start != Some(Start::Away) {
            return Err("mode reset-only trains the reset policy from the task's start away from S_reset: task.start must be \"away\"".into());
        }
        if self.learner.eval_policy == EvalPolicy::Reset {
            if !self.lnt.mode.trains_reset() {
                return Err(format!(
                    "eval_policy reset evaluates the reset policy, which mode {} does not train",
                    self.lnt.mode
                ));
            }
            tasks::make(&self.run.env, &self.eval_task(), true)
                .map_err(|e| format!("eval_policy reset evaluates from the task's away start: {e}"))?;
        }
        if self.lnt.mode.trains_reset() && self.lnt.reset_steps as usize > env.episode_steps() * 10 {
            return Err(format!(
                "reset_steps {} is far above the task's episode length",
                self.lnt.reset_steps
            ));
        }
        self.forward
            .validate()
            .map_err(|e| format!("forward agent: {e}"))?;
        self.reset.validate().map_err(|e| format!("reset agent: {e}"))?;
        if self.forward.success_reward {
            return Err("forward agent: success_reward must be false (it makes the reset agent learn on reaching S_reset; the forward agent learns the task's own reward)".into());
        }
        if self.forward.irreversible_terminal {
            return Err("forward agent: irreversible_terminal must be false (it makes the reset agent learn irreversible states as absorbing; the forward agent bootstraps as its task does)".into());
        }
        if self.forward.potential_shaping != 0.0 {
            return Err("forward agent: potential_shaping must be 0 (it shapes the reset agent's reward toward the start; the forward agent learns the task's own reward)".into());
        }
        self.reset_shaping_potential(env.as_ref())
            .map_err(|e| e.to_string())?;
        self.reset_goal(env.as_ref()).map_err(|e| e.to_string())?;
        if self.reset.reward_shift != 0.0 {
            return Err(
                "reset agent: reward_shift must be 0 (Q_min is a value of the reset reward itself)".into(),
            );
        }
        if self.reset.activation != lnt_nn::Activation::Tanh
            || self.reset.critic_action_at != lnt_nn::ActionAt::Layer2
        {
            return Err(
                "reset agent: activation must be tanh and critic_action_at layer2 (the abort check's int8 critics and their margin are derived for the paper's critics); the other networks apply to the forward agent".into(),
            );
        }
        let (obs, act) = (env.observation_space().size(), env.action_space().size());
        let capacity = self.forward.replay_capacity.max(self.reset.replay_capacity);
        footprint::check(
            &[
                ("replay", footprint::replay_bytes(obs, act, capacity)),
                ("forward agent", footprint::agent_bytes(&self.forward, obs, act)),
                ("reset agent", footprint::agent_bytes(&self.reset, obs, act)),
                (
                    "fall agent",
                    self.fall_agent()
                        .map_or(0, |c| footprint::agent_bytes(&c, obs, act)),
                ),
            ],
            footprint::physical_memory(),
            "replay_capacity, critics (--ensemble), hidden1 and hidden2, or batch_size",
        )?;
        let q_top = self.reset.td_range().1;
        if self.lnt.mode == Mode::Lnt && self.lnt.q_min >= q_top {
            return Err(format!(
                "q_min {} can never be met: the reset critics' values lie below {q_top:.1} (rewards in [{}, {}], γ {}), so the abort check would never arm and nothing would be aborted",
                self.lnt.q_min, self.reset.reward_range.0, self.reset.reward_range.1, self.reset.gamma
            ));
        }
        self.learner.check(r.actors)
    }

    /// Reads and checks `RUN_DIR/config.toml`.
    pub fn load(run_dir: &Path) -> Result<Self, ConfigError> {
        Self::load_text(run_dir).map_err(ConfigError)
    }

    fn load_text(run_dir: &Path) -> Result<Self, String> {
        let path = run_dir.join("config.toml");
        let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let config: TrainConfig = toml::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        config
            .validate()
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(config)
    }

    /// The configuration as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a train config serializes")
    }

    /// The limits every process of the run builds its services with.
    pub fn limits(&self) -> crate::ipc::services::Limits {
        crate::ipc::services::Limits {
            max_actors: self.run.actors + 2,
        }
    }
}

mod config_file;
mod learner_section;
mod reset_signals;
mod settings;
mod task_defaults;
pub use config_file::ConfigFile;
use learner_section::default_reset_eval_attempts;
pub use learner_section::{Cadence, EvalPolicy, LearnerSection};
use task_defaults::default_checks;
pub use task_defaults::{
    FALL_Q_MIN, FALL_RESET_CHECK_GRACE_STEPS, default_fall_check, default_q_min, default_reset_update_scale,
};

#[cfg(test)]
mod check_tests;
#[cfg(test)]
mod tests;
