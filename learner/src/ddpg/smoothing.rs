//! TD3's target policy smoothing (Fujimoto et al. 2018): clipped Gaussian noise on the target
//! actions, drawn from a stream that follows from the agent's seed and the update count.

use lnt_seeding as seeding;
use rand::SeedableRng as _;
use rand_distr::{Distribution, StandardNormal};

/// TD3's target policy smoothing: adds `clip(N(0, σ²), ±clip)` to every target action (drawn
/// from `stream`, so an update's noise follows from the seed and the update count) and keeps the
/// action in the actor's range [−1, 1].
pub fn smooth(actions: &mut [f32], sigma: f32, clip: f32, stream: u64) {
    let mut noise = smoothing_noise(sigma, clip, stream);
    for a in actions {
        *a = (*a + noise()).clamp(-1.0, 1.0);
    }
}

/// The clipped Gaussian draws of [`smooth`], in order.
pub fn smoothing_noise(sigma: f32, clip: f32, stream: u64) -> impl FnMut() -> f32 {
    let mut rng = seeding::Rng::seed_from_u64(stream);
    move || {
        let n: f32 = StandardNormal.sample(&mut rng);
        (sigma * n).clamp(-clip, clip)
    }
}

/// The stream of an update's target noise: `update` of the agent seeded `seed`, and with
/// per-critic minibatches, `critic`'s own.
pub fn smoothing_stream(seed: u64, update: u64, critic: Option<usize>) -> u64 {
    let shared = seeding::derive(seed, &["ddpg", "target-noise"], update);
    match critic {
        Some(k) => seeding::derive(shared, &["critic"], k as u64),
        None => shared,
    }
}
