//! The knobs of one DDPG agent with `K` critics, defaulting to the paper's network sizes (App. F.3)
//! and the hyperparameters of KIM: Kim et al.'s LNT-style DDPG reimplementation on the same tasks
//! (`jigangkim/autoreset_rl`, "Automating RL with Example-based Resets", RA-L 2022), whose
//! experiment configs the fields below quote.

use lnt_nn::noise::NoiseKind;
use lnt_nn::{ActionAt, Activation, AgentLayout, NetDims};
use serde::{Deserialize, Serialize};

/// How the actor's objective combines the `K` critics.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ActorObjective {
    /// Maximise the ensemble mean of `Q_k(s, π(s))`.
    Mean,
    /// Maximise the ensemble minimum (the gradient flows through the lowest critic per sample).
    Min,
    /// Maximise one critic's value, this one.
    Single(usize),
}

/// What each critic's TD target bootstraps from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TdTarget {
    /// Its own target network: `y_k = r + γ·Q'_k(s', π'(s'))`, so the critics stay independent
    /// (the paper's ensemble, whose spread measures uncertainty).
    Own,
    /// The minimum over all target critics, the same `y` for every critic: TD3's clipped
    /// double Q-learning, which curbs the overestimation that makes DDPG's policy swing.
    Min,
}

/// How an agent's learning rates change over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LrDecay {
    /// The configured rates throughout.
    #[default]
    Constant,
    /// The configured rates times `1 − env steps / budget`. On pusher it flattened the last
    /// evaluations but slowed learning (`docs/results.md`), so neither preset uses it.
    Linear,
}

impl LrDecay {
    /// The factor on the configured rates after `env_steps` of a `budget`-step run: the linear
    /// decay reaches 0 at the budget and stays there for records that arrive past it.
    pub fn factor(self, env_steps: u64, budget: u64) -> f32 {
        match self {
            LrDecay::Constant => 1.0,
            LrDecay::Linear => (1.0 - env_steps as f64 / budget.max(1) as f64).clamp(0.0, 1.0) as f32,
        }
    }
}

/// One agent's configuration. Every field has a KIM (or paper) default, see [`Default`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DdpgConfig {
    /// `K`, critics in the ensemble (paper: 20).
    pub critics: usize,
    /// First hidden layer width of actor and critics (paper: 400).
    pub hidden1: usize,
    /// Second hidden layer width (paper: 300).
    pub hidden2: usize,
    /// Discount γ (paper and KIM: 0.99).
    pub gamma: f32,
    /// Actor learning rate, Adam (KIM: 1e-4).
    pub actor_lr: f32,
    /// Critic learning rate, Adam (KIM: 1e-3).
    pub critic_lr: f32,
    /// Adam β1 (0.9).
    pub adam_beta1: f32,
    /// Adam β2 (0.999).
    pub adam_beta2: f32,
    /// Adam ε (1e-8).
    pub adam_eps: f32,
    /// Minibatch size (KIM: 64 for the forward agent, 256 for the reset agent).
    pub batch_size: usize,
    /// Polyak rate τ of the target networks, per update (KIM: 0.001).
    pub tau: f32,
    /// Env steps taken with random actions before the first update (KIM: 1000).
    pub warmup_steps: usize,
    /// Replay capacity in transitions (KIM: 500k).
    pub replay_capacity: usize,
    /// How the actor's objective combines the critics (default: the mean).
    pub actor_objective: ActorObjective,
    /// Each critic draws its own minibatch (an implicit bootstrap, as in KIM); the actor then
    /// learns on the first critic's minibatch. Off by default: one minibatch is shared.
    pub per_critic_batches: bool,
    /// The range `[r_min, r_max]` of the agent's reward; TD targets are clipped to
    /// `[r_min/(1−γ), r_max/(1−γ)]` (both rewards of every env lie in [0, 1]).
    pub reward_range: (f32, f32),
    /// Whether TD targets are clipped to that range (KIM: yes).
    pub clip_td_targets: bool,
    /// The exploration noise (KIM: Ornstein–Uhlenbeck, θ 0.15, σ 0.2).
    pub noise: NoiseKind,
    /// What the TD targets bootstrap from (default: each critic its own target, as the paper).
    pub td_target: TdTarget,
    /// Standard deviation of the Gaussian noise added to the target actor's actions (TD3's target
    /// policy smoothing); 0 turns it off (the default).
    pub target_noise: f32,
    /// That noise is clipped to `±target_noise_clip` (TD3: 0.5).
    pub target_noise_clip: f32,
    /// The TD targets bootstrap from the best of this many actions at `s'`: the target actor's
    /// and `backup_draws − 1` drawn uniformly in [−1, 1] (a stream of the agent's seed, the
    /// update and the critic), each critic from its own best. The value is then about that of
    /// the best action there rather than of the target actor's, which for the fall agent means
    /// the chance of a fall even when avoiding one, before its actor has learned to avoid it.
    /// 1 (the default) bootstraps from the target actor's alone; at most 64.
    pub backup_draws: usize,
    /// The actor (and its target) learns every this many critic updates (TD3: 2; default 1).
    pub policy_delay: u32,
    /// How the learning rates change over the run's env-step budget (default: constant).
    pub lr_decay: LrDecay,
    /// Until the learner's first update, this agent's actions are uniform in [-1, 1] instead of
    /// its fresh policy's with noise (TD3's and Stable-Baselines3's start; default off).
    pub random_warmup: bool,
    /// The nonlinearity after the hidden layers of the actor and the critics: `tanh` (the
    /// paper's, the default) or `relu`. The reset agent must keep tanh: the abort check's int8
    /// copy of its critics and the margin around `Q_min` are derived for tanh.
    pub activation: Activation,
    /// Where the critics take the action: `layer2` (beside the first layer's output: DDPG's and
    /// the paper's, the default) or `layer1` (with the observation: TD3's and
    /// Stable-Baselines3's). The reset agent must keep `layer2`, as for `activation`.
    pub critic_action_at: ActionAt,
    /// The agent learns on `(r − reward_shift)·reward_scale` (its TD targets and their clip
    /// range follow; defaults 0 and 1). A reward rescaled into [0, 1] from an env's range
    /// `(low, high)` is the env's own again with shift `−low/(high − low)` and scale
    /// `high − low`. The scale matters: Adam's steps are the same size in parameter space
    /// whatever the targets' scale, so targets 20× smaller make the critic's learning rate 20×
    /// larger relative to them.
    pub reward_shift: f32,
    /// See [`DdpgConfig::reward_shift`].
    pub reward_scale: f32,
    /// The agent learns on observations normalized by the running mean and standard deviation
    /// of every state the learner stored; the networks it publishes take raw observations (the
    /// map is folded into their first layers). Default off (the paper's).
    pub normalize_obs: bool,
    /// The reset agent learns on `r_r + w·(γ·Φ(s') − Φ(s))`, `Φ` the task's reset potential in
    /// [0, 1] (`lnt_envs::rewards::ResetPotential`): potential-based shaping, which keeps the
    /// optimal policies (Ng et al. 1999) and pays each step toward the start at once. Its
    /// critics then learn `Q − w·Φ(s)`; the abort check, the reset evaluation and the
    /// diagnostics add `w·Φ(s)` back, so `Q_min` keeps its meaning. Reset agent only; 0 (the
    /// default, the paper's) turns it off.
    pub potential_shaping: f32,
    /// This agent's updates per env step as a multiple of `learner.updates_per_step` (default
    /// 1; cliff cheetah's reset agent 2 in the quick preset, see
    /// `train_config::default_reset_update_scale`). At 2 the quick preset's reset agent updates
    /// once per env step, the paper's rate, while its forward agent keeps half an update.
    pub update_scale: f64,
    /// The reset agent learns on 1 where the reset reward exceeds `r_min` (the state is in
    /// `S_reset`) and 0 elsewhere, instead of on the reset reward: its critics then value the
    /// discounted time spent in `S_reset`, and `Q_min` reads as a horizon — an action passes
    /// the abort check where the critics expect to reach `S_reset` within `t` steps and stay,
    /// `γ^t/(1−γ) ≥ Q_min` (at γ 0.99, `Q_min` 10 is about 230 steps). With the dense reset
    /// rewards (the default, the paper's) a state far from the start is worth the reward of
    /// standing still there, whether or not the reset policy can come back from it. Reset agent
    /// only; `potential_shaping` applies on top.
    pub success_reward: bool,
    /// The reset agent does not bootstrap past a state the task flags irreversible: it learns
    /// such a state as absorbing, worth nothing to the reset task beyond the step's own reward
    /// (`S_reset` cannot be reached from it). Without it (the default, the paper's) the critics
    /// bootstrap through fallen states and value them, from the few falls a run makes, like the
    /// reachable states around them, and the abort check approves the actions that lead there.
    /// The agent then observes the task's failure signal (the `irreversible` ground truth), as
    /// safe-RL methods with a constraint signal do; the paper's agent does not. Reset agent only.
    pub irreversible_terminal: bool,
    /// Randomized prior functions (Osband et al. 2018): the first `prior_units` units of both
    /// hidden layers of every critic form a fixed random network of the critic's own, never
    /// trained, whose value adds to the trained part's. The members then agree where the replay
    /// holds data and disagree where it holds little, which the abort check's `min` reads as
    /// danger. 0 (the default, the paper's) has no prior; at most `min(hidden1, hidden2) − 1`.
    pub prior_units: usize,
    /// The size of the critics' priors: each prior output weight has a standard deviation of
    /// `prior_scale/√prior_units`, so a prior's value has a standard deviation of `prior_scale`
    /// times the RMS of its second-layer units (under 1). Read only with `prior_units` > 0.
    pub prior_scale: f32,
    /// Hindsight relabeling (Andrychowicz et al. 2017) for the reset agent: its networks also
    /// take a reset target (the task's [`lnt_envs::rewards::ResetGoal`]: pusher's puck
    /// position), and this fraction of every minibatch learns toward the target a later state of
    /// the same stretch of steps achieved, with the reset reward measured against it; the rest
    /// toward the start, as without. A reset from far then learns from every push the run made,
    /// not only from the few that ended near the start. The actors and the evaluator get the
    /// networks with the start folded in, so the abort check reads `Q(s, a; start)`. 0 (the
    /// default, the paper's) conditions on nothing; reset agent only, at most 1.
    pub goal_relabel: f32,
    /// The agent learns only from the entries of its own phase: the forward agent from the
    /// forward episodes' steps, the reset agent from the reset attempts' (each with its own
    /// abort records). Off (the default), both learn from every step of the shared replay,
    /// each with its own reward. The fall agent always learns from every step.
    pub own_phase_only: bool,
}

impl Default for DdpgConfig {
    fn default() -> Self {
        DdpgConfig {
            critics: 20,
            hidden1: 400,
            hidden2: 300,
            gamma: 0.99,
            actor_lr: 1e-4,
            critic_lr: 1e-3,
            adam_beta1: 0.9,
            adam_beta2: 0.999,
            adam_eps: 1e-8,
            batch_size: 64,
            tau: 0.001,
            warmup_steps: 1000,
            replay_capacity: 500_000,
            actor_objective: ActorObjective::Mean,
            per_critic_batches: false,
            reward_range: (0.0, 1.0),
            clip_td_targets: true,
            noise: NoiseKind::kim(),
            td_target: TdTarget::Own,
            target_noise: 0.0,
            target_noise_clip: 0.5,
            backup_draws: 1,
            policy_delay: 1,
            lr_decay: LrDecay::Constant,
            random_warmup: false,
            activation: Activation::Tanh,
            critic_action_at: ActionAt::Layer2,
            reward_shift: 0.0,
            reward_scale: 1.0,
            normalize_obs: false,
            potential_shaping: 0.0,
            update_scale: 1.0,
            success_reward: false,
            irreversible_terminal: false,
            prior_units: 0,
            prior_scale: 0.0,
            goal_relabel: 0.0,
            own_phase_only: false,
        }
    }
}

impl DdpgConfig {
    /// The parameter arena of this agent's networks on a task of `obs` × `act` dimensions.
    pub fn layout(&self, obs: usize, act: usize) -> AgentLayout {
        let dims = NetDims {
            obs,
            act,
            hidden1: self.hidden1,
            hidden2: self.hidden2,
        };
        AgentLayout::with_networks(dims, self.critics, self.activation, self.critic_action_at)
    }

    /// Whether the learner recomputes this agent's minibatch rewards from their next states
    /// (the success reward, potential shaping, goal relabeling) rather than reading them.
    pub fn recomputes_rewards(&self) -> bool {
        self.success_reward || self.potential_shaping != 0.0 || self.goal_relabel > 0.0
    }

    /// The reward the agent learns on for an env reward `r`, before [`DdpgConfig::learned_reward`]:
    /// with `success_reward`, 1 where `r > r_min` and 0 elsewhere; otherwise `r`.
    pub fn learning_reward(&self, r: f32, r_min: f32) -> f32 {
        if self.success_reward {
            if r > r_min { 1.0 } else { 0.0 }
        } else {
            r
        }
    }

    /// KIM's reset agent: the defaults with minibatches of 256.
    pub fn kim_reset() -> Self {
        DdpgConfig {
            batch_size: 256,
            ..DdpgConfig::default()
        }
    }

    /// The TD-target range `[(r_min − shift)·scale/(1−γ), (r_max − shift)·scale/(1−γ)]`, its
    /// lower end `w·scale` further down with `potential_shaping` w (the shaped values are
    /// `Q − w·Φ(s)`, `Φ` in [0, 1]).
    pub fn td_range(&self) -> (f32, f32) {
        let scale = self.reward_scale / (1.0 - self.gamma);
        let (lo, hi) = self.reward_range;
        let shaped = self.potential_shaping * self.reward_scale;
        (
            (lo - self.reward_shift) * scale - shaped,
            (hi - self.reward_shift) * scale,
        )
    }

    /// What the critics leave out of `Q` in a state of potential `phi`: `w·scale·Φ(s)`.
    pub fn value_offset(&self, phi: f32) -> f32 {
        self.potential_shaping * self.reward_scale * phi
    }

    /// The reward the agent learns on, for a reward `r` from the replay.
    pub fn learned_reward(&self, r: f32) -> f32 {
        (r - self.reward_shift) * self.reward_scale
    }

    /// How many minibatches one update takes: `K` with per-critic batches, else 1.
    pub fn minibatches(&self) -> usize {
        if self.per_critic_batches { self.critics } else { 1 }
    }

    /// The fall agent of a reset agent of these settings: its networks and learning settings
    /// with `critics` critics, learning `−1` on entering an irreversible state, as its end, and
    /// 0 on every other step (rewards in `[−1, 0]`), without any of the reset agent's changes to
    /// its reward or inputs.
    pub fn fall_agent(&self, critics: usize) -> Self {
        DdpgConfig {
            critics,
            reward_range: (-1.0, 0.0),
            reward_shift: 0.0,
            reward_scale: 1.0,
            irreversible_terminal: true,
            success_reward: false,
            potential_shaping: 0.0,
            normalize_obs: false,
            prior_units: 0,
            prior_scale: 0.0,
            goal_relabel: 0.0,
            per_critic_batches: false,
            own_phase_only: false,
            ..self.clone()
        }
    }

    /// Checks every field, naming the first one that cannot work.
    pub fn validate(&self) -> Result<(), String> {
        let positive = |name: &str, v: f32| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{name} must be a positive number, got {v}"))
            }
        };
        if self.critics == 0 {
            return Err("critics (K) must be at least 1".into());
        }
        if self.hidden1 == 0 || self.hidden2 == 0 {
            return Err(format!(
                "hidden layer widths must be at least 1, got {} and {}",
                self.hidden1, self.hidden2
            ));
        }
        if !(self.gamma >= 0.0 && self.gamma < 1.0) {
            return Err(format!("gamma must lie in [0, 1), got {}", self.gamma));
        }
        positive("actor_lr", self.actor_lr)?;
        positive("critic_lr", self.critic_lr)?;
        positive("adam_eps", self.adam_eps)?;
        for (name, b) in [("adam_beta1", self.adam_beta1), ("adam_beta2", self.adam_beta2)] {
            if !(0.0..1.0).contains(&b) {
                return Err(format!("{name} must lie in [0, 1), got {b}"));
            }
        }
        if self.batch_size == 0 {
            return Err("batch_size must be at least 1".into());
        }
        if !(self.tau > 0.0 && self.tau <= 1.0) {
            return Err(format!("tau must lie in (0, 1], got {}", self.tau));
        }
        if self.replay_capacity == 0 {
            return Err("replay_capacity must be at least 1".into());
        }
        if let ActorObjective::Single(i) = self.actor_objective
            && i >= self.critics
        {
            return Err(format!(
                "actor_objective single({i}) names a critic beyond the {} there are",
                self.critics
            ));
        }
        if self.td_target == TdTarget::Min && self.per_critic_batches {
            return Err("td_target = \"min\" needs one shared minibatch (per_critic_batches = false)".into());
        }
        if !(self.target_noise.is_finite() && self.target_noise >= 0.0) {
            return Err(format!(
                "target_noise must be a number >= 0, got {}",
                self.target_noise
            ));
        }
        positive("target_noise_clip", self.target_noise_clip)?;
        if self.policy_delay == 0 {
            return Err("policy_delay must be at least 1".into());
        }
        if !self.reward_shift.is_finite() {
            return Err(format!("reward_shift must be finite, got {}", self.reward_shift));
        }
        if !(self.reward_scale.is_finite() && self.reward_scale > 0.0) {
            return Err(format!(
                "reward_scale must be a positive number, got {}",
                self.reward_scale
            ));
        }
        if !(self.potential_shaping.is_finite() && self.potential_shaping >= 0.0) {
            return Err(format!(
                "potential_shaping must be a number >= 0, got {}",
                self.potential_shaping
            ));
        }
        if !(self.update_scale.is_finite() && self.update_scale > 0.0 && self.update_scale <= 16.0) {
            return Err(format!(
                "update_scale must lie in (0, 16], got {}",
                self.update_scale
            ));
        }
        if !(1..=64).contains(&self.backup_draws) {
            return Err(format!(
                "backup_draws must lie in [1, 64] (1: the target actor's action alone), got {}",
                self.backup_draws
            ));
        }
        if self.prior_units > 0 && self.prior_units >= self.hidden1.min(self.hidden2) {
            return Err(format!(
                "prior_units must leave trained units in both hidden layers: {} of widths {} and {}",
                self.prior_units, self.hidden1, self.hidden2
            ));
        }
        if !(self.prior_scale.is_finite() && self.prior_scale >= 0.0) {
            return Err(format!(
                "prior_scale must be a number >= 0, got {}",
                self.prior_scale
            ));
        }
        if !(self.goal_relabel.is_finite() && (0.0..=1.0).contains(&self.goal_relabel)) {
            return Err(format!(
                "goal_relabel must be a fraction in [0, 1], got {}",
                self.goal_relabel
            ));
        }
        let (lo, hi) = self.reward_range;
        if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
            return Err(format!(
                "reward_range must be finite with min <= max, got ({lo}, {hi})"
            ));
        }
        self.noise.validate()
    }
}

#[cfg(test)]
#[path = "ddpg_config_tests.rs"]
mod tests;
