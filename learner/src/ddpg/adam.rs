//! Adam (Kingma & Ba 2015, in PyTorch's form) fused with the Polyak update of the target copy:
//! one pass over a member's parameters, gradients, moments and target (16 wide where the CPU has
//! AVX-512).

use lnt_nn::kernels::wide;

/// Adam's hyperparameters for one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Adam {
    /// Learning rate.
    pub lr: f32,
    /// Decay of the first moment.
    pub beta1: f32,
    /// Decay of the second moment.
    pub beta2: f32,
    /// Added to the root of the second moment.
    pub eps: f32,
}

/// The slices of one member that an update touches, all of the same length.
pub struct MemberState<'a> {
    /// Parameters.
    pub params: &'a mut [f32],
    /// Gradients of the loss.
    pub grads: &'a [f32],
    /// Adam's first moments.
    pub m: &'a mut [f32],
    /// Adam's second moments.
    pub v: &'a mut [f32],
    /// The target network's copy.
    pub target: &'a mut [f32],
    /// Multiplies the gradient before the step: 0 freezes a parameter (its moments stay 0, so
    /// neither it nor its target copy moves), 1 trains it. `None` trains every one.
    pub mask: Option<&'a [f32]>,
}

impl Adam {
    /// Step `t` (from 1) of Adam on `s.params`, then `target ← target + τ·(params − target)`.
    ///
    /// `m ← β1·m + (1−β1)·g`, `v ← β2·v + (1−β2)·g²`,
    /// `θ ← θ − lr/(1−β1ᵗ) · m / (√v/√(1−β2ᵗ) + ε)`.
    pub fn step(&self, t: u64, tau: f32, s: MemberState<'_>) {
        let _s = lnt_shared::profile::scope("network layers", "adam and target update");
        let n = s.params.len();
        assert!(s.grads.len() == n && s.m.len() == n && s.v.len() == n && s.target.len() == n);
        let t = t.min(i32::MAX as u64) as i32;
        let step = self.lr / (1.0 - self.beta1.powi(t));
        let inv_bias2 = 1.0 / (1.0 - self.beta2.powi(t)).sqrt();
        let (b1, b2, eps) = (self.beta1, self.beta2, self.eps);
        let step_one = |p: &mut f32, g: f32, m: &mut f32, v: &mut f32, tp: &mut f32| {
            *m = b1 * *m + (1.0 - b1) * g;
            *v = b2 * *v + (1.0 - b2) * g * g;
            *p -= step * *m / (v.sqrt() * inv_bias2 + eps);
            *tp += tau * (*p - *tp);
        };
        wide(|| {
            let it = s
                .params
                .iter_mut()
                .zip(s.grads)
                .zip(s.m.iter_mut())
                .zip(s.v.iter_mut())
                .zip(s.target.iter_mut());
            match s.mask {
                None => {
                    for ((((p, g), m), v), tp) in it {
                        step_one(p, *g, m, v, tp);
                    }
                }
                Some(mask) => {
                    assert_eq!(mask.len(), n);
                    for (((((p, g), m), v), tp), k) in it.zip(mask) {
                        step_one(p, g * k, m, v, tp);
                    }
                }
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_steps_match_a_hand_computation() {
        let adam = Adam {
            lr: 0.1,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        };
        let (mut p, mut m, mut v, mut tgt) = (
            vec![1.0f32, -2.0],
            vec![0.0f32; 2],
            vec![0.0f32; 2],
            vec![0.0f32; 2],
        );
        let g1 = [0.5f32, -4.0];
        adam.step(
            1,
            0.5,
            MemberState {
                params: &mut p,
                grads: &g1,
                m: &mut m,
                v: &mut v,
                target: &mut tgt,
                mask: None,
            },
        );
        // Step 1: m̂ = g, v̂ = g², so θ moves by lr·sign(g) (up to ε).
        assert!((p[0] - 0.9).abs() < 1e-6 && (p[1] + 1.9).abs() < 1e-6, "{p:?}");
        assert!((m[0] - 0.05).abs() < 1e-6 && (v[1] - 0.016).abs() < 1e-6);
        assert!((tgt[0] - 0.45).abs() < 1e-6 && (tgt[1] + 0.95).abs() < 1e-6);
        // Step 2 with g = 1.5 on the first parameter, by hand in f64:
        // m = 0.9·0.05 + 0.1·1.5 = 0.195; v = 0.999·0.00025 + 0.001·2.25 = 0.00249975
        // m̂ = 0.195/0.19 = 1.026315…; v̂ = 0.00249975/0.001999 = 1.250500…
        // θ = 0.9 − 0.1·1.026315/ (1.118257 + 1e-8) = 0.808223…
        let g2 = [1.5f32, 0.0];
        adam.step(
            2,
            0.5,
            MemberState {
                params: &mut p,
                grads: &g2,
                m: &mut m,
                v: &mut v,
                target: &mut tgt,
                mask: None,
            },
        );
        let m_hat = 0.195f64 / (1.0 - 0.81);
        let v_hat = (0.999f64 * 0.00025 + 0.001 * 2.25) / (1.0 - 0.999f64.powi(2));
        let want = 0.9 - 0.1 * m_hat / (v_hat.sqrt() + 1e-8);
        assert!((f64::from(p[0]) - want).abs() < 1e-6, "{} vs {want}", p[0]);
        assert!((f64::from(tgt[0]) - (0.45 + 0.5 * (want - 0.45))).abs() < 1e-6);
    }

    #[test]
    fn a_masked_parameter_and_its_target_stay_put() {
        let adam = Adam {
            lr: 0.1,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        };
        let (mut p, mut m, mut v, mut tgt) = (
            vec![1.0f32, -2.0],
            vec![0.0f32; 2],
            vec![0.0f32; 2],
            vec![1.0f32, -2.0],
        );
        for t in 1..=3 {
            adam.step(
                t,
                0.5,
                MemberState {
                    params: &mut p,
                    grads: &[0.5, -4.0],
                    m: &mut m,
                    v: &mut v,
                    target: &mut tgt,
                    mask: Some(&[1.0, 0.0]),
                },
            );
        }
        assert_eq!((p[1], tgt[1], m[1], v[1]), (-2.0, -2.0, 0.0, 0.0));
        assert!(
            p[0] < 0.8 && tgt[0] < 1.0,
            "the unmasked one trains: {p:?} {tgt:?}"
        );
    }
}
