//! TD targets from the best of several actions at `s'` (`DdpgConfig::backup_draws`): the
//! target actor's and uniform draws in [−1, 1], from a stream that follows from the agent's seed,
//! the update count and the critic. Each critic bootstraps from its own best; with one action
//! (the default) this is DDPG's `Q'(s', π'(s'))`.

use super::critic::{self, CriticWork};
use lnt_nn::layout::MemberLayout;
use lnt_seeding as seeding;
use rand::{Rng as _, SeedableRng as _};

/// The stream of an update's drawn actions for `critic`, of the agent seeded `seed`.
pub fn draws_stream(seed: u64, update: u64, critic: usize) -> u64 {
    let update_stream = seeding::derive(seed, &["ddpg", "backup-draws"], update);
    seeding::derive(update_stream, &["critic"], critic as u64)
}

/// The target critic `p`'s values at `next_obs` (`b` samples), each the highest over
/// `actor_action` and `draws − 1` actions drawn uniformly from `stream`, into `best[..b]`.
/// `drawn` holds the drawn actions (resized as needed); `work` holds the last pass's activations.
#[allow(clippy::too_many_arguments)]
pub fn best_target_q(
    layout: &MemberLayout,
    p: &[f32],
    next_obs: &[f32],
    actor_action: &[f32],
    b: usize,
    (draws, stream): (usize, u64),
    work: &mut CriticWork,
    drawn: &mut Vec<f32>,
    best: &mut [f32],
) {
    critic::forward(layout, p, next_obs, actor_action, b, work);
    best[..b].copy_from_slice(&work.q[..b]);
    if draws <= 1 {
        return;
    }
    let mut rng = seeding::Rng::seed_from_u64(stream);
    drawn.resize(actor_action.len(), 0.0);
    for _ in 1..draws {
        for a in drawn.iter_mut() {
            *a = rng.random_range(-1.0..=1.0);
        }
        critic::forward(layout, p, next_obs, drawn, b, work);
        for (q_best, &q) in best[..b].iter_mut().zip(&work.q[..b]) {
            *q_best = q_best.max(q);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lnt_nn::{AgentLayout, NetDims};

    fn critic_layout() -> MemberLayout {
        let dims = NetDims {
            obs: 4,
            act: 2,
            hidden1: 8,
            hidden2: 6,
        };
        AgentLayout::new(dims, 1).critic
    }

    fn params(layout: &MemberLayout, seed: u64) -> Vec<f32> {
        let mut rng = seeding::Rng::seed_from_u64(seed);
        (0..layout.len).map(|_| rng.random_range(-0.5..0.5)).collect()
    }

    #[test]
    fn one_action_is_the_target_actors_value_and_more_draws_never_lower_it() {
        let layout = critic_layout();
        let p = params(&layout, 1);
        let b = 5;
        let obs: Vec<f32> = (0..4 * b).map(|i| (i as f32 * 0.37).sin()).collect();
        let action: Vec<f32> = (0..2 * b).map(|i| (i as f32 * 0.71).cos() * 0.8).collect();
        let mut work = CriticWork::new(&layout, 2, b);
        critic::forward(&layout, &p, &obs, &action, b, &mut work);
        let plain = work.q[..b].to_vec();
        let mut drawn = Vec::new();
        let mut best = |draws: (usize, u64)| {
            let mut out = vec![0.0; b];
            best_target_q(
                &layout, &p, &obs, &action, b, draws, &mut work, &mut drawn, &mut out,
            );
            out
        };
        assert_eq!(best((1, 7)), plain);
        let stream = draws_stream(3, 10, 0);
        let eight = best((8, stream));
        assert!(
            eight.iter().zip(&plain).all(|(e, p)| e >= p),
            "{eight:?} against {plain:?}"
        );
        assert!(
            eight.iter().zip(&plain).any(|(e, p)| e > p),
            "some draw beats the actor's action"
        );
        assert_eq!(best((8, stream)), eight, "the draws follow from the stream");
    }
}
