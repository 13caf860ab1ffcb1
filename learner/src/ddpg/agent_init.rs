//! A fresh agent: its arenas, initialised from the seed, and its work buffers.

use super::*;
use crate::ddpg::prior;

/// Fills a member's parameters: hidden layers `U(±1/√fan_in)` (weights and biases, as PyTorch's
/// `Linear`), the output layer `U(±3·10⁻³)` (Lillicrap et al.). Padding stays 0.
fn init_member(layout: &MemberLayout, p: &mut [f32], rng: &mut seeding::Rng) {
    for (i, l) in layout.layers.iter().enumerate() {
        let bound = if i == 2 {
            3e-3
        } else {
            1.0 / (l.inputs as f32).sqrt()
        };
        for r in [l.weight_range(), l.bias_range()] {
            for x in &mut p[r] {
                *x = rng.random_range(-bound..bound);
            }
        }
    }
}

impl Ddpg {
    /// A fresh agent for observations of `obs_dim` and actions of `act_dim`. Member `i` (0 is the
    /// actor, `1 + k` critic `k`) is initialised from the stream `["ddpg", "init"], i` of `seed`.
    pub fn new(config: &DdpgConfig, obs_dim: usize, act_dim: usize, seed: u64) -> Result<Self, String> {
        Self::new_conditioned(config, obs_dim, act_dim, None, seed)
    }

    /// [`Ddpg::new`], with `goal` a goal-conditioned agent: its networks read `[obs; goal]`,
    /// and act outside the learner with `goal` folded in ([`super::super::goal_input`]).
    pub fn new_conditioned(
        config: &DdpgConfig,
        obs_dim: usize,
        act_dim: usize,
        goal: Option<Vec<f32>>,
        seed: u64,
    ) -> Result<Self, String> {
        config.validate()?;
        if obs_dim == 0 || act_dim == 0 {
            return Err(format!(
                "observation and action sizes must be at least 1, got {obs_dim} and {act_dim}"
            ));
        }
        let goal_dim = goal.as_ref().map_or(0, Vec::len);
        if goal_dim > 0 && config.normalize_obs {
            return Err("a goal-conditioned agent cannot normalize observations".into());
        }
        let acting_layout = config.layout(obs_dim, act_dim);
        let obs_dim = obs_dim + goal_dim;
        let layout = config.layout(obs_dim, act_dim);
        let mut params = vec![0.0f32; layout.len()];
        let (actor_p, critics_p) = params.split_at_mut(layout.actor.len);
        init_member(
            &layout.actor,
            actor_p,
            &mut seeding::rng(seed, &["ddpg", "init"], 0),
        );
        for (k, c) in critics_p.chunks_exact_mut(layout.critic.len).enumerate() {
            init_member(
                &layout.critic,
                c,
                &mut seeding::rng(seed, &["ddpg", "init"], 1 + k as u64),
            );
            if config.prior_units > 0 {
                prior::init_prior(
                    &layout.critic,
                    config.prior_units,
                    config.prior_scale,
                    c,
                    seed,
                    k as u64,
                );
            }
        }
        let b = config.batch_size;
        let slot = CriticSlot {
            work: CriticWork::new(&layout.critic, layout.dims.act, b),
            y: vec![0.0; b],
            dq: vec![0.0; b],
            loss: 0.0,
            target_actor: config
                .per_critic_batches
                .then(|| ActorWork::new(&layout.actor, b)),
            drawn: Vec::new(),
        };
        Ok(Ddpg {
            config: config.clone(),
            grads: vec![0.0; layout.len()],
            m: vec![0.0; layout.len()],
            v: vec![0.0; layout.len()],
            target: params.clone(),
            params,
            updates: 0,
            seed,
            lr_scale: 1.0,
            last_objective: 0.0,
            actor_work: ActorWork::new(&layout.actor, b),
            target_actor_work: ActorWork::new(&layout.actor, b),
            slots: vec![slot; config.critics],
            q_all: vec![0.0; config.critics * b],
            da: vec![0.0; act_dim * b],
            scratch: Scratch::new(layout.dims),
            obs_stats: config.normalize_obs.then(|| ObsStats::new(obs_dim)),
            normed: Vec::new(),
            critic_grads: GradScratch::new(layout.critic.len),
            keep_critic_grads: false,
            prior_mask: (config.prior_units > 0)
                .then(|| prior::frozen_mask(&layout.critic, config.prior_units)),
            layout,
            acting_layout,
            goal: goal.filter(|g| !g.is_empty()),
            profile_group: "agent",
        })
    }
}
