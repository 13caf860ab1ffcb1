//! One DDPG agent: an actor and `K` critics in flat arenas (parameters, gradients, Adam moments,
//! targets; [`lnt_nn::layout`]), and its update step.
//!
//! One update, with `B` samples per minibatch:
//! 1. In parallel: the actor's forward pass on the actor's minibatch (for step 2), and, per
//!    critic, the TD targets `y = clip(r + γ·bootstrap·Q'_k(s', π'(s')))` from the target actor
//!    and the critic's own target, the loss `mean_b (Q_k(s, a) − y)²`, its backward pass with
//!    Adam and the Polyak update layer by layer inside it, all on that critic's slices of the
//!    arenas, by one thread (a 400×300 critic's parameters are 0.5 MB; with its moments and
//!    target 2.1 MB, more than an L2, so each update reads them from L3 or memory:
//!    `docs/results.md`, network probes). Its gradient goes to a per-thread buffer
//!    (`grad_scratch`), not the arena.
//!    TD3's options: `td_target = min` bootstraps every critic from the lowest `Q'_j`,
//!    `target_noise` smooths the target actions `π'(s')`; `backup_draws` bootstraps from the
//!    best of the target actor's action and uniform draws ([`super::backup_draws`]).
//! 2. Every `policy_delay` updates, the actor's objective `mean_b combine_k Q_k(s, π(s))` over
//!    the updated critics (mean, min or one critic), its gradient back to the action per critic
//!    in parallel, summed in critic order, then the actor's backward pass, Adam and Polyak update.
//!
//! Every matmul is sequential; the parallelism is over critics (rayon, in the current pool), plus
//! the two largest products of the actor's backward pass side by side. The arithmetic does not
//! depend on the number of threads, so on one machine a seed fixes every parameter bit (faer picks
//! its GEMM kernels by CPU, so another CPU may round differently).

use super::actor::{self, ActorWork};
use super::adam::{Adam, MemberState};
use super::backup_draws::{best_target_q, draws_stream};
use super::batch::Minibatch;
use super::critic::{self, CriticWork};
use super::grad_scratch::GradScratch;
use super::obs_norm::ObsStats;
use super::smoothing::{smooth, smoothing_stream};
use lnt_nn::infer::Scratch;
use lnt_nn::layout::{AgentLayout, MemberLayout};
use lnt_seeding as seeding;
use lnt_shared::ddpg_config::{ActorObjective, DdpgConfig, TdTarget};
use lnt_shared::profile;
use rand::Rng as _;
use rayon::prelude::*;

/// What one update measured.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UpdateStats {
    /// The critics' TD loss, averaged over critics.
    pub critic_loss: f32,
    /// The actor's objective (the combined `Q(s, π(s))`, averaged over the batch).
    pub actor_objective: f32,
}

/// A term of an actor's objective beside its critics' value ([`Ddpg::update_with_actor_term`]):
/// called with the actor's minibatch of raw observations (`obs × B`), its actions there
/// (`act × B`) and the gradient `da` to add to.
pub type ActorTerm<'a> = dyn FnMut(&[f32], &[f32], &mut [f32]) + 'a;

/// Per-critic buffers: activations, TD targets, and (with per-critic minibatches) its own
/// target-actor pass.
#[derive(Clone, Debug)]
struct CriticSlot {
    work: CriticWork,
    y: Vec<f32>,
    dq: Vec<f32>,
    loss: f32,
    target_actor: Option<ActorWork>,
    /// With `backup_draws` > 1: the actions drawn at `s'`.
    drawn: Vec<f32>,
}

/// One DDPG agent with `K` critics.
#[derive(Clone, Debug)]
pub struct Ddpg {
    config: DdpgConfig,
    layout: AgentLayout,
    params: Vec<f32>,
    grads: Vec<f32>,
    m: Vec<f32>,
    v: Vec<f32>,
    target: Vec<f32>,
    updates: u64,
    seed: u64,
    lr_scale: f32,
    last_objective: f32,
    actor_work: ActorWork,
    target_actor_work: ActorWork,
    slots: Vec<CriticSlot>,
    q_all: Vec<f32>,
    da: Vec<f32>,
    scratch: Scratch,
    /// The group of this agent's scopes in a profile.
    profile_group: &'static str,
    /// With `normalize_obs`: the statistics of the observations seen.
    obs_stats: Option<ObsStats>,
    /// With `normalize_obs`: the minibatches of an update, normalized.
    normed: Vec<Minibatch>,
    /// The critics' gradients during an update, one buffer per thread.
    critic_grads: GradScratch,
    /// Write the critics' gradients into `grads` instead (for gradient checks).
    keep_critic_grads: bool,
    /// With `prior_units`: a critic's gradient mask, 0 on its prior's frozen parameters.
    prior_mask: Option<Vec<f32>>,
    /// A goal-conditioned agent's goal outside the learner (the reset agent's start, with
    /// `goal_relabel`): its networks read `[obs; goal]` ([`super::goal_input`]).
    goal: Option<Vec<f32>>,
    /// The networks as they act, on the observation alone: `layout` without a goal.
    acting_layout: AgentLayout,
}

impl Ddpg {
    /// One update from `batches` of raw observations: one minibatch, or `K` with per-critic
    /// minibatches (critic `k` learns from `batches[k]`, the actor from `batches[0]`). With
    /// `normalize_obs` the agent learns on them normalized by the statistics seen so far. Runs
    /// in the current rayon pool.
    pub fn update(&mut self, batches: &[Minibatch]) -> UpdateStats {
        self.update_bootstrapping(batches, None)
    }

    /// [`Ddpg::update`] with the TD targets bootstrapped from `next_actions[k]` at minibatch
    /// `k`'s `s'` (`act × B` each, one per minibatch) instead of this agent's target actor's:
    /// its critics then value the policy that chose them (another agent's, say). Target
    /// smoothing does not apply to them.
    pub fn update_with_next_actions(
        &mut self,
        batches: &[Minibatch],
        next_actions: &[Vec<f32>],
    ) -> UpdateStats {
        assert_eq!(
            next_actions.len(),
            batches.len(),
            "one set of next actions per minibatch"
        );
        self.update_bootstrapping(batches, Some(next_actions))
    }

    /// [`Ddpg::update`] with `term` added to the actor's objective: at the actor's minibatch of
    /// raw observations and its actions there, `term(obs, actions, da)` adds to `da` the
    /// gradient of minus its value, averaged over the batch, with respect to the actions (the
    /// fall agent's critics weighed into the reset actor's objective:
    /// [`Ddpg::add_min_value_gradient`]). The reported objective is the critics' alone.
    pub fn update_with_actor_term(&mut self, batches: &[Minibatch], term: &mut ActorTerm) -> UpdateStats {
        self.update_bootstrapping_with(batches, None, Some(term))
    }

    fn update_bootstrapping(&mut self, batches: &[Minibatch], next: Option<&[Vec<f32>]>) -> UpdateStats {
        self.update_bootstrapping_with(batches, next, None)
    }

    fn update_bootstrapping_with(
        &mut self,
        batches: &[Minibatch],
        next: Option<&[Vec<f32>]>,
        term: Option<&mut ActorTerm>,
    ) -> UpdateStats {
        let term = term.map(|t| (t, batches[0].obs.as_slice()));
        let Some(stats) = &self.obs_stats else {
            return self.update_on(batches, next, term);
        };
        let (shift, scale) = stats.shift_scale();
        let mut normed = std::mem::take(&mut self.normed);
        normed.resize_with(batches.len(), || batches[0].clone());
        for (src, dst) in batches.iter().zip(&mut normed) {
            ObsStats::normalize_batch(&shift, &scale, src, dst);
        }
        let stats = self.update_on(&normed[..batches.len()], next, term);
        self.normed = normed;
        stats
    }

    /// [`Ddpg::update`] on `batches` as the networks read them; `term` with the actor's raw
    /// observations.
    fn update_on(
        &mut self,
        batches: &[Minibatch],
        next: Option<&[Vec<f32>]>,
        term: Option<(&mut ActorTerm, &[f32])>,
    ) -> UpdateStats {
        let cfg = &self.config;
        let want = cfg.minibatches();
        assert_eq!(batches.len(), want, "an update takes {want} minibatches");
        let d = self.layout.dims;
        for mb in batches {
            assert!(mb.size == cfg.batch_size && mb.obs_dim == d.obs && mb.act_dim == d.act);
        }
        self.updates += 1;
        let t = self.updates;
        let b = cfg.batch_size;
        let (td_lo, td_hi) = if cfg.clip_td_targets {
            cfg.td_range()
        } else {
            (f32::NEG_INFINITY, f32::INFINITY)
        };
        let gamma = cfg.gamma;
        let critic_adam = Adam {
            lr: cfg.critic_lr * self.lr_scale,
            beta1: cfg.adam_beta1,
            beta2: cfg.adam_beta2,
            eps: cfg.adam_eps,
        };
        let actor_adam = Adam {
            lr: cfg.actor_lr * self.lr_scale,
            ..critic_adam
        };
        let tau = cfg.tau;
        let layout = self.layout;
        let (al, cl) = (layout.actor.len, layout.critic.len);
        let (actor_p, critics_p) = self.params.split_at_mut(al);
        let (actor_g, critics_g) = self.grads.split_at_mut(al);
        let (actor_m, critics_m) = self.m.split_at_mut(al);
        let (actor_v, critics_v) = self.v.split_at_mut(al);
        let (actor_t, critics_t) = self.target.split_at_mut(al);
        let actor_batch = &batches[0];
        self.critic_grads.ensure_threads();
        let (grad_scratch, keep_grads) = (&self.critic_grads, self.keep_critic_grads);
        let prior_mask = self.prior_mask.as_deref();

        // Step 1: the actor's forward pass, alongside the critics' TD updates.
        let actor_work = &mut self.actor_work;
        let target_actor_work = &mut self.target_actor_work;
        let slots = &mut self.slots;
        let actor_p_ro: &[f32] = actor_p;
        let actor_t_ro: &[f32] = actor_t;
        let smoothing =
            (cfg.target_noise > 0.0).then_some((cfg.target_noise, cfg.target_noise_clip, self.seed));
        let min_target = cfg.td_target == TdTarget::Min;
        let (backup_draws, seed) = (cfg.backup_draws, self.seed);
        let draws_of = |k: usize| (backup_draws, draws_stream(seed, t, k));
        let group = self.profile_group;
        let step1 = profile::scope(group, "critic updates (with the actor's forward pass beside)");
        rayon::join(
            || {
                profile::timed(group, "actor forward", || {
                    actor::forward(&layout.actor, actor_p_ro, &actor_batch.obs, b, actor_work)
                })
            },
            || {
                let targets = profile::scope(group, "targets: target actor, target critics");
                if batches.len() == 1 && next.is_none() {
                    actor::forward(
                        &layout.actor,
                        actor_t_ro,
                        &actor_batch.next_obs,
                        b,
                        target_actor_work,
                    );
                    if let Some((sigma, clip, seed)) = smoothing {
                        smooth(
                            &mut target_actor_work.action,
                            sigma,
                            clip,
                            smoothing_stream(seed, t, None),
                        );
                    }
                }
                let shared_next_action: &[f32] = match next {
                    Some(given) => &given[0],
                    None => &target_actor_work.action,
                };
                if min_target {
                    // Clipped double Q: every critic regresses on the lowest target value.
                    let mb = &batches[0];
                    critics_t
                        .par_chunks(cl)
                        .zip(slots.par_iter_mut())
                        .enumerate()
                        .for_each(|(k, (tgt, slot))| {
                            best_target_q(
                                &layout.critic,
                                tgt,
                                &mb.next_obs,
                                shared_next_action,
                                b,
                                draws_of(k),
                                &mut slot.work,
                                &mut slot.drawn,
                                &mut slot.y,
                            );
                        });
                    for i in 0..b {
                        let q = slots.iter().map(|s| s.y[i]).fold(f32::INFINITY, f32::min);
                        let r = cfg.learned_reward(mb.reward[i]);
                        let y = (r + gamma * mb.bootstrap[i] * q).clamp(td_lo, td_hi);
                        for slot in slots.iter_mut() {
                            slot.y[i] = y;
                        }
                    }
                }
                drop(targets);
                critics_p
                    .par_chunks_mut(cl)
                    .zip(critics_g.par_chunks_mut(cl))
                    .zip(critics_m.par_chunks_mut(cl))
                    .zip(critics_v.par_chunks_mut(cl))
                    .zip(critics_t.par_chunks_mut(cl))
                    .zip(slots.par_iter_mut())
                    .enumerate()
                    .for_each(|(k, (((((p, g_kept), m), v), tgt), slot))| {
                        let mb = &batches[k.min(batches.len() - 1)];
                        if !min_target {
                            let next_action: &[f32] = match (next, slot.target_actor.as_mut()) {
                                (Some(given), _) => &given[k.min(given.len() - 1)],
                                (None, Some(w)) => {
                                    actor::forward(&layout.actor, actor_t_ro, &mb.next_obs, b, w);
                                    if let Some((sigma, clip, seed)) = smoothing {
                                        smooth(
                                            &mut w.action,
                                            sigma,
                                            clip,
                                            smoothing_stream(seed, t, Some(k)),
                                        );
                                    }
                                    &w.action
                                }
                                (None, None) => shared_next_action,
                            };
                            best_target_q(
                                &layout.critic,
                                tgt,
                                &mb.next_obs,
                                next_action,
                                b,
                                draws_of(k),
                                &mut slot.work,
                                &mut slot.drawn,
                                &mut slot.y,
                            );
                            for i in 0..b {
                                let r = cfg.learned_reward(mb.reward[i]);
                                let y = r + gamma * mb.bootstrap[i] * slot.y[i];
                                slot.y[i] = y.clamp(td_lo, td_hi);
                            }
                        }
                        let _s = profile::scope(group, "critic: forward, backward, adam");
                        let mut own = (!keep_grads).then(|| grad_scratch.for_this_thread());
                        let g: &mut [f32] = match own.as_mut() {
                            Some(buffer) => buffer,
                            None => g_kept,
                        };
                        critic::forward(&layout.critic, p, &mb.obs, &mb.action, b, &mut slot.work);
                        let mut loss = 0.0f32;
                        for i in 0..b {
                            let e = slot.work.q[i] - slot.y[i];
                            loss += e * e;
                            slot.dq[i] = 2.0 * e / b as f32;
                        }
                        // Adam and the Polyak update layer by layer, inside the backward pass.
                        let adam_layer = |r: std::ops::Range<usize>, p: &mut [f32], g: &[f32]| {
                            let state = MemberState {
                                params: p,
                                grads: g,
                                m: &mut m[r.clone()],
                                v: &mut v[r.clone()],
                                target: &mut tgt[r.clone()],
                                mask: prior_mask.map(|mask| &mask[r]),
                            };
                            critic_adam.step(t, tau, state);
                        };
                        critic::backward(
                            &layout.critic,
                            p,
                            &mb.obs,
                            &slot.dq,
                            &mut slot.work,
                            g,
                            adam_layer,
                        );
                        slot.loss = loss / b as f32;
                    });
            },
        );
        drop(step1);
        let critic_loss: f32 = self.slots.iter().map(|s| s.loss).sum();
        let k_n = cfg.critics;
        if !t.is_multiple_of(u64::from(cfg.policy_delay)) {
            return UpdateStats {
                critic_loss: critic_loss / k_n as f32,
                actor_objective: self.last_objective,
            };
        }

        // Step 2: the actor against the updated critics.
        let _step2 = profile::scope(group, "actor update");
        let objective = cfg.actor_objective;
        let active = |k: usize| !matches!(objective, ActorObjective::Single(i) if i != k);
        let action: &[f32] = &self.actor_work.action;
        let critics_ro: &[f32] = critics_p;
        // dq_k[i] = ∂(−objective)/∂Q_k(s_i, π(s_i)). With the mean or one critic it is the same
        // constant for every sample, so each critic's backward pass to the action follows its
        // forward pass at once, its weights still in cache; the min needs every value first.
        let fused_weight = match objective {
            ActorObjective::Mean => Some(-1.0 / (b * k_n) as f32),
            ActorObjective::Single(_) => Some(-1.0 / b as f32),
            ActorObjective::Min => None,
        };
        self.slots
            .par_iter_mut()
            .zip(self.q_all.par_chunks_mut(b))
            .enumerate()
            .filter(|(k, _)| active(*k))
            .for_each(|(k, (slot, q))| {
                let p = &critics_ro[k * cl..(k + 1) * cl];
                critic::forward(&layout.critic, p, &actor_batch.obs, action, b, &mut slot.work);
                q.copy_from_slice(&slot.work.q[..b]);
                if let Some(w) = fused_weight {
                    slot.dq.fill(w);
                    critic::backward_to_action(&layout.critic, p, &slot.dq, &mut slot.work);
                }
            });
        let mut objective_sum = 0.0f32;
        for i in 0..b {
            let q_i = |k: usize| self.q_all[k * b + i];
            objective_sum += match objective {
                ActorObjective::Mean => (0..k_n).map(q_i).sum::<f32>() / k_n as f32,
                ActorObjective::Single(j) => q_i(j),
                ActorObjective::Min => {
                    let lo = (0..k_n).fold(0, |best, k| if q_i(k) < q_i(best) { k } else { best });
                    for (k, slot) in self.slots.iter_mut().enumerate() {
                        slot.dq[i] = if k == lo { -1.0 / b as f32 } else { 0.0 };
                    }
                    q_i(lo)
                }
            };
        }
        if fused_weight.is_none() {
            self.slots.par_iter_mut().enumerate().for_each(|(k, slot)| {
                let p = &critics_ro[k * cl..(k + 1) * cl];
                critic::backward_to_action(&layout.critic, p, &slot.dq, &mut slot.work);
            });
        }
        let da = &mut self.da[..d.act * b];
        da.fill(0.0);
        for (k, slot) in self.slots.iter().enumerate() {
            if active(k) {
                for (s, x) in da.iter_mut().zip(&slot.work.da) {
                    *s += x;
                }
            }
        }
        if let Some((term, raw_obs)) = term {
            term(raw_obs, action, da);
        }
        actor::backward(
            &layout.actor,
            actor_p,
            &actor_batch.obs,
            da,
            b,
            &mut self.actor_work,
            actor_g,
        );
        actor_adam.step(
            t,
            tau,
            MemberState {
                params: actor_p,
                grads: actor_g,
                m: actor_m,
                v: actor_v,
                target: actor_t,
                mask: None,
            },
        );
        self.last_objective = objective_sum / b as f32;
        UpdateStats {
            critic_loss: critic_loss / k_n as f32,
            actor_objective: self.last_objective,
        }
    }
}

#[path = "agent_state.rs"]
mod state;
pub use state::AgentState;

#[path = "agent_init.rs"]
mod init;

#[path = "agent_acting.rs"]
mod acting;

#[cfg(test)]
#[path = "agent_tests.rs"]
mod tests;
