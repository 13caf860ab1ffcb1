//! Exploration noise added to the policy's action (DDPG, Lillicrap et al. 2015).

use lnt_seeding::Rng;
use rand::Rng as _;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Which noise process perturbs the actions.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum NoiseKind {
    /// Ornstein–Uhlenbeck around 0: `x ← x − θ·x·dt + σ·√dt·N(0, 1)`, reset to 0 at the start of
    /// every episode. Its stationary deviation is `σ·√(dt / (1 − (1 − θ·dt)²))`.
    OrnsteinUhlenbeck {
        /// Mean reversion rate θ.
        theta: f32,
        /// Scale σ.
        sigma: f32,
        /// Time step.
        dt: f32,
    },
    /// Independent `N(0, σ²)` in every step and dimension.
    Gaussian {
        /// Standard deviation σ.
        sigma: f32,
    },
    /// No noise (evaluation).
    None,
}

impl NoiseKind {
    /// KIM's Ornstein–Uhlenbeck noise: θ = 0.15, σ = 0.2, dt = 1.
    pub fn kim() -> Self {
        NoiseKind::OrnsteinUhlenbeck {
            theta: 0.15,
            sigma: 0.2,
            dt: 1.0,
        }
    }

    /// Checks the parameters, naming the first one that cannot work.
    pub fn validate(&self) -> Result<(), String> {
        let ok = |v: f32| v.is_finite() && v >= 0.0;
        match *self {
            NoiseKind::OrnsteinUhlenbeck { theta, sigma, dt } => {
                if !(ok(theta) && ok(sigma) && ok(dt) && dt > 0.0 && theta * dt <= 1.0) {
                    return Err(format!(
                        "OU noise needs θ ≥ 0, σ ≥ 0, dt > 0 and θ·dt ≤ 1, got θ {theta}, σ {sigma}, dt {dt}"
                    ));
                }
            }
            NoiseKind::Gaussian { sigma } => {
                if !ok(sigma) {
                    return Err(format!("Gaussian noise needs σ ≥ 0, got {sigma}"));
                }
            }
            NoiseKind::None => {}
        }
        Ok(())
    }
}

/// A noise process over `dim` action dimensions with its own random stream.
#[derive(Clone, Debug)]
pub struct ExplorationNoise {
    kind: NoiseKind,
    state: Vec<f32>,
    rng: Rng,
}

impl ExplorationNoise {
    /// A process of `kind` over `dim` dimensions, drawing from `rng`.
    pub fn new(kind: NoiseKind, dim: usize, rng: Rng) -> Self {
        ExplorationNoise {
            kind,
            state: vec![0.0; dim],
            rng,
        }
    }

    /// Starts a new episode (the OU state returns to 0).
    pub fn reset(&mut self) {
        self.state.fill(0.0);
    }

    /// The next noise vector.
    pub fn sample(&mut self) -> &[f32] {
        match self.kind {
            NoiseKind::OrnsteinUhlenbeck { theta, sigma, dt } => {
                let scale = sigma * dt.sqrt();
                for x in &mut self.state {
                    let n: f32 = StandardNormal.sample(&mut self.rng);
                    *x += -theta * *x * dt + scale * n;
                }
            }
            NoiseKind::Gaussian { sigma } => {
                for x in &mut self.state {
                    let n: f32 = StandardNormal.sample(&mut self.rng);
                    *x = sigma * n;
                }
            }
            NoiseKind::None => self.state.fill(0.0),
        }
        &self.state
    }

    /// Replaces `action` by one drawn uniformly from `[-1, 1]^d` (a random warm-up; the
    /// process's own state is left as it is).
    pub fn uniform(&mut self, action: &mut [f32]) {
        for a in action.iter_mut() {
            *a = self.rng.random_range(-1.0..=1.0);
        }
    }

    /// Adds the next noise vector to `action` and clips it to `[-1, 1]`.
    pub fn perturb(&mut self, action: &mut [f32]) {
        let noise = self.sample();
        for (a, n) in action.iter_mut().zip(noise) {
            *a = (*a + n).clamp(-1.0, 1.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lnt_seeding as seeding;

    fn moments(kind: NoiseKind, n: usize) -> (f64, f64, f64) {
        let mut noise = ExplorationNoise::new(kind, 1, seeding::rng(5, &["noise"], 0));
        let xs: Vec<f64> = (0..n).map(|_| f64::from(noise.sample()[0])).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        let lag1 = xs.windows(2).map(|w| (w[0] - mean) * (w[1] - mean)).sum::<f64>() / (n - 1) as f64 / var;
        (mean, var.sqrt(), lag1)
    }

    #[test]
    fn gaussian_noise_has_the_set_deviation_and_no_memory() {
        let (mean, sd, lag1) = moments(NoiseKind::Gaussian { sigma: 0.3 }, 200_000);
        assert!(
            mean.abs() < 0.005 && (sd - 0.3).abs() < 0.005 && lag1.abs() < 0.01,
            "{mean} {sd} {lag1}"
        );
    }

    #[test]
    fn ou_noise_reaches_its_stationary_deviation_and_correlation() {
        let (theta, sigma, dt) = (0.15f64, 0.2f64, 1.0f64);
        let kind = NoiseKind::OrnsteinUhlenbeck {
            theta: theta as f32,
            sigma: sigma as f32,
            dt: dt as f32,
        };
        let (mean, sd, lag1) = moments(kind, 400_000);
        let want_sd = sigma * (dt / (1.0 - (1.0 - theta * dt).powi(2))).sqrt();
        assert!(mean.abs() < 0.02, "{mean}");
        assert!((sd / want_sd - 1.0).abs() < 0.03, "{sd} vs {want_sd}");
        assert!((lag1 - (1.0 - theta * dt)).abs() < 0.01, "{lag1}");
    }

    #[test]
    fn perturbed_actions_stay_in_bounds_and_reset_clears_the_state() {
        let kind = NoiseKind::Gaussian { sigma: 5.0 };
        let mut noise = ExplorationNoise::new(kind, 3, seeding::rng(1, &["n"], 0));
        for _ in 0..100 {
            let mut a = [0.9f32, -0.9, 0.0];
            noise.perturb(&mut a);
            assert!(a.iter().all(|v| (-1.0..=1.0).contains(v)));
        }
        let mut ou = ExplorationNoise::new(NoiseKind::kim(), 2, seeding::rng(1, &["n"], 1));
        ou.sample();
        ou.reset();
        assert_eq!(ou.state, vec![0.0, 0.0]);
        let mut none = ExplorationNoise::new(NoiseKind::None, 2, seeding::rng(1, &["n"], 2));
        assert_eq!(none.sample(), &[0.0, 0.0]);
        assert!(NoiseKind::kim().validate().is_ok());
        assert!(NoiseKind::Gaussian { sigma: -1.0 }.validate().is_err());
        let bad = NoiseKind::OrnsteinUhlenbeck {
            theta: 2.0,
            sigma: 0.2,
            dt: 1.0,
        };
        assert!(bad.validate().unwrap_err().contains("θ"));
    }
}
