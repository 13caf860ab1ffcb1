//! An agent seen from outside the learner: its networks on raw observations. With
//! `normalize_obs` they are the trained ones with the observation map folded in
//! ([`super::super::obs_norm`]); without, the trained ones as they are.

use super::super::goal_input;
use super::super::obs_norm::{self, ObsStats};
use super::Ddpg;
use super::actor;
use super::critic;
use lnt_nn::infer::{PolicyNet, actor_action};
use lnt_nn::layout::AgentLayout;
use std::borrow::Cow;

impl Ddpg {
    /// Counts `obs` into the observation statistics (with `normalize_obs`; else nothing).
    pub fn observe(&mut self, obs: &[f32]) {
        if let Some(stats) = &mut self.obs_stats {
            stats.observe(obs);
        }
    }

    /// The observation statistics, with `normalize_obs`.
    pub fn obs_stats(&self) -> Option<&ObsStats> {
        self.obs_stats.as_ref()
    }

    /// Takes over saved observation statistics; refuses them without `normalize_obs`, or of
    /// another size, and refuses their absence with it.
    pub fn restore_obs_stats(&mut self, saved: Option<ObsStats>) -> Result<(), String> {
        match (&self.obs_stats, saved) {
            (None, None) => Ok(()),
            (Some(mine), Some(s)) if s.mean.len() == mine.mean.len() && s.m2.len() == mine.m2.len() => {
                self.obs_stats = Some(s);
                Ok(())
            }
            (Some(_), Some(s)) => Err(format!(
                "the saved observation statistics have {} features, the agent's observations {}",
                s.mean.len(),
                self.layout.dims.obs
            )),
            (Some(_), None) => Err("the agent normalizes observations but none were saved".into()),
            (None, Some(_)) => {
                Err("observation statistics were saved for an agent that does not normalize".into())
            }
        }
    }

    /// The parameter arena `[actor | critic 0 | …]` as it acts on raw observations, in
    /// [`Ddpg::acting_layout`] (a goal-conditioned agent's with its goal folded in).
    pub fn acting_params(&self) -> Cow<'_, [f32]> {
        if let Some(goal) = &self.goal {
            return Cow::Owned(goal_input::fold(
                &self.layout,
                &self.acting_layout,
                &self.params,
                goal,
            ));
        }
        match &self.obs_stats {
            None => Cow::Borrowed(&self.params),
            Some(stats) => {
                let (shift, scale) = stats.shift_scale();
                Cow::Owned(obs_norm::fold(&self.layout, &self.params, &shift, &scale))
            }
        }
    }

    /// Raw observations (one or several, each after the other) as the networks read them: each
    /// followed by the goal of a goal-conditioned agent, or normalized with `normalize_obs`.
    fn network_inputs<'a>(
        layout: &AgentLayout,
        goal: Option<&[f32]>,
        obs_stats: Option<&ObsStats>,
        obs: &'a [f32],
    ) -> Cow<'a, [f32]> {
        let d = layout.dims;
        if let Some(goal) = goal {
            let raw = d.obs - goal.len();
            return Cow::Owned(
                obs.chunks_exact(raw)
                    .flat_map(|o| o.iter().chain(goal))
                    .copied()
                    .collect(),
            );
        }
        match obs_stats {
            None => Cow::Borrowed(obs),
            Some(stats) => {
                let (shift, scale) = stats.shift_scale();
                let mut x = obs.to_vec();
                for o in x.chunks_exact_mut(d.obs) {
                    ObsStats::normalize(&shift, &scale, o);
                }
                Cow::Owned(x)
            }
        }
    }

    /// The target actor's deterministic actions for `b` raw observations (`obs × b`, as a
    /// minibatch holds them; a goal-conditioned agent's toward its goal), into `out` (`act × b`):
    /// what another agent's critics bootstrap from to value this agent's policy
    /// ([`Ddpg::update_with_next_actions`]).
    pub fn target_actions(&mut self, obs: &[f32], b: usize, out: &mut Vec<f32>) {
        let d = self.layout.dims;
        let x = Self::network_inputs(&self.layout, self.goal.as_deref(), self.obs_stats.as_ref(), obs);
        assert_eq!(x.len(), d.obs * b, "{b} observations of the agent's size");
        let p = self.layout.actor_params(&self.target);
        actor::forward(&self.layout.actor, p, &x, b, &mut self.target_actor_work);
        out.clear();
        out.extend_from_slice(&self.target_actor_work.action[..d.act * b]);
    }

    /// Adds to `da` (`act × b`) the gradient with respect to `actions` (`act × b`) of
    /// `−weight · min_k Q_k(s, a)`, averaged over the `b` raw observations `obs` (`obs × b`): what
    /// another agent's actor acting at `actions` takes from this agent's critics when its
    /// objective weighs their folded value by `weight` ([`Ddpg::update_with_actor_term`]). At
    /// each sample the lowest critic's gradient, the first where two tie, and only at the
    /// samples whose folded value is below `below` (`f32::INFINITY`: at every one): the
    /// gradient of a penalty `weight·max(0, below − min_k Q_k)`.
    pub fn add_min_value_gradient(
        &mut self,
        obs: &[f32],
        actions: &[f32],
        b: usize,
        weight: f32,
        below: f32,
        da: &mut [f32],
    ) {
        let d = self.layout.dims;
        let x = Self::network_inputs(&self.layout, self.goal.as_deref(), self.obs_stats.as_ref(), obs);
        assert_eq!(x.len(), d.obs * b, "{b} observations of the agent's size");
        assert!(
            actions.len() == d.act * b && da.len() == d.act * b,
            "{b} actions of the agent's size"
        );
        let (agent, layout) = (self.layout, &self.layout.critic);
        for (k, slot) in self.slots.iter_mut().enumerate() {
            assert_eq!(slot.dq.len(), b, "a batch of the agent's size");
            critic::forward(
                layout,
                agent.critic_params(&self.params, k),
                &x,
                actions,
                b,
                &mut slot.work,
            );
        }
        for i in 0..b {
            let q = |k: usize| self.slots[k].work.q[i];
            let lo = (0..self.slots.len()).fold(0, |best, k| if q(k) < q(best) { k } else { best });
            let w = if q(lo) < below { -weight / b as f32 } else { 0.0 };
            for (k, slot) in self.slots.iter_mut().enumerate() {
                slot.dq[i] = if k == lo { w } else { 0.0 };
            }
        }
        for (k, slot) in self.slots.iter_mut().enumerate() {
            critic::backward_to_action(
                layout,
                agent.critic_params(&self.params, k),
                &slot.dq,
                &mut slot.work,
            );
            for (s, g) in da.iter_mut().zip(&slot.work.da) {
                *s += g;
            }
        }
    }

    /// A copy of the policy, for acting on raw observations.
    pub fn policy(&self) -> PolicyNet {
        PolicyNet::new(&self.acting_layout, &self.acting_params())
    }

    /// The deterministic action for the raw observation `obs`, written into `out` (a
    /// goal-conditioned agent's toward its goal).
    pub fn act(&mut self, obs: &[f32], out: &mut [f32]) {
        let x = Self::network_inputs(&self.layout, self.goal.as_deref(), self.obs_stats.as_ref(), obs);
        let p = self.layout.actor_params(&self.params);
        actor_action(&self.layout.actor, p, &x, out, &mut self.scratch);
    }
}
