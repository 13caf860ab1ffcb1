//! The learner's updates: drawing each agent's minibatches with its learning reward, one agent's
//! update or both at once, and the fall agent's beside the reset agent's (whose actor may weigh
//! the fall critics' value in).

use super::{Learner, actors};
use crate::ddpg::UpdateStats;
use crate::replay::SampleFor;
use crate::train::error::TrainError;
use crate::train::trainee::Trainee;
use iceoryx2::service::Service;
use lnt_controller::{FallBackup, LntConfig, Phase};
use lnt_shared::ddpg_config::LrDecay;
use lnt_shared::profile;

impl<S: Service> Learner<S> {
    /// Sets the agent's learning rate for the step and samples its minibatches.
    fn prepare(&mut self, phase: Phase) -> Result<(), TrainError> {
        let trainee = match phase {
            Phase::Forward => &self.forward,
            Phase::Reset => &self.reset,
        };
        // The actors' counters are summed only for a decaying rate (the quick preset's is
        // constant), off the update's path otherwise.
        let decay = trainee.agent.config().lr_decay;
        let lr_scale = (decay != LrDecay::Constant)
            .then(|| decay.factor(self.counters().env_steps(), self.config.run.steps));
        let trainee = match phase {
            Phase::Forward => &mut self.forward,
            Phase::Reset => &mut self.reset,
        };
        if let Some(scale) = lr_scale {
            trainee.agent.set_lr_scale(scale);
        }
        let sample = match phase {
            Phase::Forward => "sample forward minibatch",
            Phase::Reset => "sample reset minibatch",
        };
        let _s = profile::scope("learner", sample);
        let agent = match phase {
            Phase::Forward => SampleFor::Forward,
            Phase::Reset => SampleFor::Reset,
        };
        trainee.sample(&self.replay, agent, &mut self.rng)?;
        if phase == Phase::Reset && trainee.agent.config().success_reward {
            let (c, r_min) = (trainee.agent.config(), self.config.lnt.reset_reward_min);
            for b in &mut trainee.batches {
                b.map_rewards(|r| c.learning_reward(r, r_min));
            }
        }
        if let (Phase::Reset, Some(phi)) = (phase, &self.reset_potential) {
            let c = trainee.agent.config();
            let (w, gamma) = (c.potential_shaping, c.gamma);
            for b in &mut trainee.batches {
                b.shape_rewards(|s| phi.value(s), w, gamma);
            }
        }
        Ok(())
    }

    /// Counts the update of `phase` and publishes a snapshot when one is due.
    fn updated(&mut self, phase: Phase) -> Result<(), TrainError> {
        self.schedule.paid(phase);
        if phase == self.schedule.pacing() && self.snapshots.count_update() {
            self.publish_snapshot()?;
        }
        Ok(())
    }

    pub(super) fn update(&mut self, phase: Phase) -> Result<(), TrainError> {
        self.prepare(phase)?;
        let (trainee, update) = match phase {
            Phase::Forward => (&mut self.forward, "update forward agent"),
            Phase::Reset => (&mut self.reset, "update reset agent"),
        };
        let _s = profile::scope("learner", update);
        trainee.last = Some(match phase {
            Phase::Forward => trainee.agent.update(&trainee.batches),
            Phase::Reset => reset_update(trainee, self.fall.as_mut(), &self.config.lnt),
        });
        drop(_s);
        if phase == Phase::Reset {
            self.update_fall()?;
        }
        self.updated(phase)
    }

    /// The fall agent's updates, if there is one, after the reset agent's (`lnt.fall_updates`,
    /// default one): minibatches of every executed step, each worth `−1` where it enters an
    /// irreversible state (its end) and 0 elsewhere; bootstrapped from the reset policy's actions
    /// as `lnt.fall_backup` says.
    fn update_fall(&mut self) -> Result<(), TrainError> {
        let Some(fall) = &mut self.fall else {
            return Ok(());
        };
        for _ in 0..self.config.lnt.fall_updates.unwrap_or(1) {
            profile::timed("learner", "sample fall minibatch", || {
                fall.sample(&self.replay, SampleFor::Fall, &mut self.fall_rng)
            })?;
            for b in &mut fall.batches {
                b.fall_rewards();
            }
            let lnt = &self.config.lnt;
            let by_reset = lnt.fall_backup != FallBackup::FallAgent
                && lnt.fall_backup.by_reset_policy(
                    actors::total(&self.actors).env_steps(),
                    lnt.reset_check_grace_steps,
                );
            if by_reset {
                // The fall critics value the reset policy's falls: they bootstrap from the reset
                // agent's target actor at s'.
                fall.next_actions.resize_with(fall.batches.len(), Vec::new);
                for (b, next) in fall.batches.iter().zip(&mut fall.next_actions) {
                    self.reset.agent.target_actions(&b.next_obs, b.size, next);
                }
            }
            let _s = profile::scope("learner", "update fall agent");
            fall.last = Some(match by_reset {
                true => fall
                    .agent
                    .update_with_next_actions(&fall.batches, &fall.next_actions),
                false => fall.agent.update(&fall.batches),
            });
        }
        Ok(())
    }

    /// Both agents' updates at once, sharing the pool's threads, so that neither agent's
    /// critics leave a core idle (5 critics on 2 cores, say). The minibatches are drawn in the
    /// order of two single updates, and each agent's arithmetic does not depend on the threads:
    /// the run is the one [`Learner::update`] after [`Learner::update`] would give.
    pub(super) fn update_both(&mut self) -> Result<(), TrainError> {
        self.prepare(Phase::Forward)?;
        self.prepare(Phase::Reset)?;
        let (f, r) = (&mut self.forward, &mut self.reset);
        let _s = profile::scope("learner", "update both agents at once");
        let (fall, lnt) = (self.fall.as_mut(), &self.config.lnt);
        let (fs, rs) = rayon::join(|| f.agent.update(&f.batches), || reset_update(r, fall, lnt));
        drop(_s);
        (f.last, r.last) = (Some(fs), Some(rs));
        self.update_fall()?;
        self.updated(Phase::Forward)?;
        self.updated(Phase::Reset)
    }
}

/// The reset agent's update: with `lnt.reset_actor_fall_weight` λ, its actor maximizes
/// `Q_reset + λ·min_k Q_fall,k` (with `lnt.reset_actor_fall_hinge`, `Q_reset − λ·max(0,
/// threshold − min_k Q_fall,k)` at the reset check's threshold), the fall agent's critics as they
/// stand before their own update.
fn reset_update(reset: &mut Trainee, fall: Option<&mut Trainee>, lnt: &LntConfig) -> UpdateStats {
    match (lnt.reset_actor_fall_weight, fall) {
        (Some(weight), Some(fall)) => {
            let b = reset.agent.config().batch_size;
            let below = match lnt.reset_actor_fall_hinge {
                true => lnt.reset_fall_threshold(),
                false => f32::INFINITY,
            };
            let mut term = |obs: &[f32], actions: &[f32], da: &mut [f32]| {
                fall.agent
                    .add_min_value_gradient(obs, actions, b, weight, below, da)
            };
            reset.agent.update_with_actor_term(&reset.batches, &mut term)
        }
        _ => reset.agent.update(&reset.batches),
    }
}
