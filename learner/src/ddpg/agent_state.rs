//! What a checkpoint keeps of an agent, and taking it back.

use super::Ddpg;
use lnt_nn::layout::AgentLayout;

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
