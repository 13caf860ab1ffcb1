//! How far a critic's `Q(s, a)` from int8 weights can be from the f32 one: the margin that
//! [`super::ensemble`] keeps around `Q_min`.
//!
//! Row `i` of a weight matrix is stored as `s_i·q_ij` with `s_i = max_j |W_ij| / 127` and `q_ij`
//! an int8, so each weight moves by `E_ij` with `|E_ij| ≤ s_i/2`; the input of layer 2 is
//! rounded the same way, to `x̂2 = c·q` with `c = max |x2| / 127`, moving by `δ_j`, `|δ_j| ≤ c/2`. A worst-case bound (all
//! rounding errors aligned) is thousands of times the errors seen, too loose to decide anything.
//! We use the probabilistic model of rounding-error analysis instead (Higham & Mary 2019): the
//! `E_ij` are independent with mean zero. To first order
//!
//! ```text
//! ΔQ = Σ_ij v_i·E2_ij·x2_j + Σ_j δ_j·(W2ᵀ·v)_j + Σ_jl g_j·E1_jl·s_l,
//! v = w3 ⊙ (1 − h2²),   g = (1 − h1²) ⊙ W2[:, ..h1]ᵀ·v,
//! ```
//!
//! and Hoeffding's inequality bounds it, with probability at least `1 − 2·exp(−λ²/2)` (λ =
//! [`LAMBDA`] = 8: 2.5e-14 a call), by
//! `(λ/2)·√(Σ_ij (v_i·s2_i·x2_j)² + c²·|W2ᵀ·v|² + Σ_jl (g_j·s1_j·s_l)²)`. With `|W2ᵀ·v|₂ ≤ σ2·|v|₂`
//! and `|g|₂ ≤ σ1·|v|₂`, `σ2` and `σ1` the largest singular values of `W2` and of its h1 block:
//!
//! ```text
//! margin = 1.1·1.01·(λ/2)·√(|x2|²·Σ_i v_i²·s2_i² + (c²·σ2² + |s|²·max_j s1_j²·σ1²)·|v|²)
//!          + 2T·(Σ_j G_j + Σ_i |w3_i|) + 2λ·√(h2+1)·2⁻²⁴·(Σ_i |w3_i| + |b3|)
//! ```
//!
//! `v`, `x2` and `c` come from the int8 pass itself; `σ2` from 40 power iterations, taken ×1.2
//! (power iteration approaches it from below), and `σ1 ≤ σ2` (the h1 block is a set of `W2`'s
//! columns) is bounded by it. `T` is the rational tanh's [`MAX_ABS_ERROR`] and
//! `G_j = Σ_i |w3_i|·|W2_ij|` (the exact tanh is 1-Lipschitz), the factor 1.01 covers the f32
//! rounding inside the layers, 1.1 the second-order terms, the last term the f32 rounding of the
//! output dot product. The tests check `|Q_int8 − Q_f32| ≤ margin` on fresh and large-weight
//! networks and print how close the largest error comes.

use super::kernels::{dot, gemv_acc};
use super::layout::MemberLayout;
use super::tanh::MAX_ABS_ERROR;

/// How many "standard deviations" the margin spans.
pub const LAMBDA: f64 = 8.0;
/// The unit roundoff of f32.
pub const F32_UNIT: f64 = 1.0 / 16_777_216.0;

/// One critic's constants of the margin.
#[derive(Clone, Debug)]
pub struct CriticMargin {
    /// `s2_i²` for every row `i` of layer 2.
    scale2_sq: Vec<f32>,
    /// `max_j s1_j² · (1.2·σ2)²` (which bounds `max_j s1_j² · σ1²`).
    layer1: f64,
    /// `(1.2·σ2)²`.
    input2: f64,
    /// The input-independent terms.
    fixed: f64,
}

/// `(1.2·σ_max(a))²` of the column-major `m × n` matrix `a`, by power iteration on `aᵀa`.
fn spectral_norm2(a: &[f32], m: usize, n: usize) -> f64 {
    let mut x: Vec<f32> = (0..n).map(|j| 1.0 + 0.1 * ((j * 7) % 13) as f32).collect();
    let mut y = vec![0.0f32; m];
    let mut sigma2 = 0.0f64;
    for _ in 0..40 {
        let norm = x.iter().map(|v| f64::from(*v).powi(2)).sum::<f64>().sqrt();
        if norm == 0.0 {
            return 0.0;
        }
        x.iter_mut().for_each(|v| *v = (f64::from(*v) / norm) as f32);
        y.fill(0.0);
        gemv_acc(&mut y, a, &x);
        sigma2 = y.iter().map(|v| f64::from(*v).powi(2)).sum();
        // x ← aᵀ·y
        for (xj, col) in x.iter_mut().zip(a.chunks_exact(m)) {
            *xj = dot(col, &y);
        }
    }
    1.44 * sigma2
}

impl CriticMargin {
    /// The constants of the critic `params` laid out by `layout`, whose rows are quantised with
    /// scales `scale1` (layer 1) and `scale2` (layer 2).
    pub fn new(layout: &MemberLayout, params: &[f32], scale1: &[f32], scale2: &[f32]) -> Self {
        let [l1, l2, l3] = &layout.layers;
        let (h1, h2) = (l1.outputs, l2.outputs);
        let w2 = &params[l2.weight_range()];
        let w3 = &params[l3.weight_range()];
        let g_sum: f64 = w2
            .chunks_exact(h2)
            .take(h1)
            .flat_map(|col| col.iter().zip(w3).map(|(w, v)| f64::from((v * w).abs())))
            .sum();
        let s1_max2 = scale1.iter().map(|s| f64::from(*s).powi(2)).fold(0.0, f64::max);
        let w3_abs: f64 = w3.iter().map(|w| f64::from(w.abs())).sum();
        let out_rounding = 2.0 * LAMBDA * ((h2 + 1) as f64).sqrt() * F32_UNIT;
        let sigma2_sq = spectral_norm2(w2, h2, l2.inputs);
        CriticMargin {
            scale2_sq: scale2.iter().map(|s| s * s).collect(),
            // σ1 ≤ σ2 (the h1 block is a set of W2's columns): one power iteration serves both.
            layer1: s1_max2 * sigma2_sq,
            input2: sigma2_sq,
            fixed: 2.0 * f64::from(MAX_ABS_ERROR) * (g_sum + w3_abs)
                + out_rounding * (w3_abs + f64::from(params[l3.bias].abs())),
        }
    }

    /// The margin at an input with `|s|² = obs_norm2`, given the int8 pass's layer-2 input `x2`
    /// (`|x2|² = x2_norm2`, rounded with step `x2_scale`), the output weights `w3` and the second
    /// hidden layer `h2`.
    pub fn margin(&self, w3: &[f32], h2: &[f32], obs_norm2: f64, x2_norm2: f64, x2_scale: f32) -> f64 {
        let (mut rows, mut v2) = (0.0f32, 0.0f32);
        for ((w, h), s2) in w3.iter().zip(h2).zip(&self.scale2_sq) {
            let v = w * (1.0 - h * h);
            rows += v * v * s2;
            v2 += v * v;
        }
        let c2 = f64::from(x2_scale).powi(2);
        let spread =
            x2_norm2 * f64::from(rows) + (c2 * self.input2 + obs_norm2 * self.layer1) * f64::from(v2);
        1.1 * 1.01 * 0.5 * LAMBDA * spread.sqrt() + self.fixed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spectral_norm_of_a_known_matrix() {
        // diag(3, 1) padded into a 3 × 2 matrix: σ = 3.
        let a = [3.0f32, 0.0, 0.0, 0.0, 1.0, 0.0];
        let s2 = spectral_norm2(&a, 3, 2);
        assert!((s2 / 1.44 - 9.0).abs() < 1e-3, "{s2}");
        assert_eq!(spectral_norm2(&[0.0; 4], 2, 2), 0.0);
    }
}
