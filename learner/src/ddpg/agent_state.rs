//! What a checkpoint keeps of an agent, and taking it back; the agent's parts read from outside.

use super::Ddpg;
use lnt_nn::layout::AgentLayout;
use lnt_shared::ddpg_config::DdpgConfig;

/// Everything that makes an agent what it is (for checkpoints): its parameters, targets, Adam
/// moments and update count. The work buffers are rebuilt.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AgentState {
    /// The layout the vectors follow.
    pub layout: AgentLayout,
    /// Online parameters.
    pub params: Vec<f32>,
    /// Target parameters.
    pub target: Vec<f32>,
    /// Adam's first moments.
    pub m: Vec<f32>,
    /// Adam's second moments.
    pub v: Vec<f32>,
    /// Updates done.
    pub updates: u64,
}

impl Ddpg {
    /// The agent's state, for a checkpoint.
    pub fn state(&self) -> AgentState {
        AgentState {
            layout: self.layout,
            params: self.params.clone(),
            target: self.target.clone(),
            m: self.m.clone(),
            v: self.v.clone(),
            updates: self.updates,
        }
    }

    /// Takes over a saved state; refuses one of another layout.
    pub fn restore(&mut self, state: AgentState) -> Result<(), String> {
        let n = self.layout.len();
        if state.layout != self.layout
            || [&state.params, &state.target, &state.m, &state.v]
                .iter()
                .any(|v| v.len() != n)
        {
            return Err(format!(
                "the saved agent has layout {:016x}, this one {:016x} (other network sizes or critics?)",
                state.layout.hash(),
                self.layout.hash()
            ));
        }
        self.params = state.params;
        self.target = state.target;
        self.m = state.m;
        self.v = state.v;
        self.updates = state.updates;
        Ok(())
    }
}

impl Ddpg {
    /// The configuration.
    pub fn config(&self) -> &DdpgConfig {
        &self.config
    }

    /// The arena layout (with a goal, of the inputs `[obs; goal]`).
    pub fn layout(&self) -> &AgentLayout {
        &self.layout
    }

    /// The layout of [`Ddpg::acting_params`]: the networks on the observation alone.
    pub fn acting_layout(&self) -> &AgentLayout {
        &self.acting_layout
    }

    /// A goal-conditioned agent's goal for acting.
    pub fn goal(&self) -> Option<&[f32]> {
        self.goal.as_deref()
    }

    /// The parameter arena `[actor | critic 0 | …]`.
    pub fn params(&self) -> &[f32] {
        &self.params
    }

    /// The target networks' arena.
    pub fn target_params(&self) -> &[f32] {
        &self.target
    }

    /// The gradients of the last update: the actor's objective at its parameters before the
    /// update, and (after [`Ddpg::keep_critic_grads`]) each critic's TD loss at its parameters
    /// before the update.
    pub fn grads(&self) -> &[f32] {
        &self.grads
    }

    /// From the next update on, keeps each critic's gradient in [`Ddpg::grads`] instead of a
    /// per-thread buffer ([`super::grad_scratch::GradScratch`]): the same arithmetic, for gradient checks.
    pub fn keep_critic_grads(&mut self) {
        self.keep_critic_grads = true;
    }

    /// Scales both learning rates from the next update on (a schedule: 1 keeps the configured
    /// rates).
    pub fn set_lr_scale(&mut self, scale: f32) {
        self.lr_scale = scale.clamp(0.0, 1.0);
    }

    /// Names the agent in a profile (`forward agent`, `reset agent`).
    pub fn set_profile_group(&mut self, group: &'static str) {
        self.profile_group = group;
    }

    /// Updates done so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }
}
