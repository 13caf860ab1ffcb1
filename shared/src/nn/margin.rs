//! How far a critic's `Q(s, a)` from bf16 weights can be from the f32 one: the margin that
//! [`super::ensemble`] keeps around `Q_min`.
//!
//! Rounding weight `W_ij` to bf16 moves it by `δ_ij·W_ij` with `|δ_ij| ≤ u = 2⁻⁸`. A worst-case
//! bound (all rounding errors aligned) is about 3000 times the errors seen, too loose to decide
//! anything. We use the probabilistic model of rounding-error analysis instead (Higham & Mary,
//! 2019): the `δ_ij` are independent with mean zero. To first order
//!
//! ```text
//! ΔQ = Σ_ij δ2_ij·v_i·W2_ij·x2_j + Σ_jl δ1_jl·g_j·W1_jl·s_l,
//! v = w3 ⊙ (1 − h2²),   g = (1 − h1²) ⊙ W2[:, ..h1]ᵀ·v,
//! ```
//!
//! and Hoeffding's inequality bounds it, with probability at least `1 − 2·exp(−λ²/2)` (λ =
//! [`LAMBDA`] = 8: 2.5e-14 a call), by `λ·u·√(Σ_ij (v_i·W2_ij·x2_j)² + Σ_jl (g_j·W1_jl·s_l)²)`.
//! With `|x2_j| ≤ x = max(1, |a|∞)`, `|s_l| ≤ s = max(1, |s|∞)` and `|g|₂ ≤ σ(W2[:, ..h1])·|v|₂`:
//!
//! ```text
//! margin = 1.1·1.01·λ·u·√(x²·Σ_i v_i²·|W2_i|² + s²·max_j |W1_j|²·σ²·|v|²)
//!          + 2T·(Σ_j G_j + Σ_i |w3_i|) + 2λ·√(h2+1)·2⁻²⁴·(Σ_i |w3_i| + |b3|)
//! ```
//!
//! `v` comes from the bf16 pass itself (which knows `h2`); `σ`, the largest singular value of
//! the h1 block of `W2`, from 40 power iterations, taken ×1.2 (power iteration approaches it
//! from below). `T` is the rational tanh's [`MAX_ABS_ERROR`] and `G_j = Σ_i |w3_i|·|W2_ij|` (the
//! exact tanh is 1-Lipschitz), the factor 1.01 covers the f32 rounding inside the layers, 1.1 the
//! second-order terms, the last term the f32 rounding of the output dot product. The tests check
//! `|Q_bf16 − Q_f32| ≤ margin` on fresh and large-weight networks and print how close the largest
//! error comes.

use super::kernels::gemv_acc;
use super::layout::MemberLayout;
use super::tanh::MAX_ABS_ERROR;

/// How many "standard deviations" the margin spans.
pub const LAMBDA: f64 = 8.0;
/// The unit roundoff of bf16.
pub const BF16_UNIT: f64 = 1.0 / 256.0;
/// The unit roundoff of f32.
pub const F32_UNIT: f64 = 1.0 / 16_777_216.0;

/// One critic's constants of the margin.
#[derive(Clone, Debug)]
pub struct CriticMargin {
    /// `|W2_i|²` for every row `i` (every input, the action's included).
    row_norms2: Vec<f32>,
    /// `max_j |W1_j|² · (1.2·σ(W2[:, ..h1]))²`.
    layer1: f64,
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
        for (j, xj) in x.iter_mut().enumerate() {
            *xj = a[j * m..(j + 1) * m].iter().zip(&y).map(|(w, v)| w * v).sum();
        }
    }
    1.44 * sigma2
}

impl CriticMargin {
    /// The constants of the critic `params` laid out by `layout`.
    pub fn new(layout: &MemberLayout, params: &[f32]) -> Self {
        let [l1, l2, l3] = &layout.layers;
        let (h1, h2) = (l1.outputs, l2.outputs);
        let w1 = &params[l1.weight_range()];
        let w2 = &params[l2.weight_range()];
        let w3 = &params[l3.weight_range()];
        let mut row_norms2 = vec![0.0f32; h2];
        let mut g_sum = 0.0f64;
        for (j, col) in w2.chunks_exact(h2).enumerate() {
            for ((r, w), v) in row_norms2.iter_mut().zip(col).zip(w3) {
                *r += w * w;
                if j < h1 {
                    g_sum += f64::from((v * w).abs());
                }
            }
        }
        let mut w1_rows2 = vec![0.0f64; h1];
        for col in w1.chunks_exact(h1) {
            for (r, w) in w1_rows2.iter_mut().zip(col) {
                *r += f64::from(*w).powi(2);
            }
        }
        let w1_max2 = w1_rows2.iter().copied().fold(0.0, f64::max);
        let w3_abs: f64 = w3.iter().map(|w| f64::from(w.abs())).sum();
        let out_rounding = 2.0 * LAMBDA * ((h2 + 1) as f64).sqrt() * F32_UNIT;
        CriticMargin {
            row_norms2,
            layer1: w1_max2 * spectral_norm2(&w2[..h1 * h2], h2, h1),
            fixed: 2.0 * f64::from(MAX_ABS_ERROR) * (g_sum + w3_abs)
                + out_rounding * (w3_abs + f64::from(params[l3.bias].abs())),
        }
    }

    /// The margin at an input with `s = max(1, |s|∞)` and `x = max(1, |a|∞)` (both squared here),
    /// given the output weights `w3` and the bf16 pass's second hidden layer `h2`.
    pub fn margin(&self, w3: &[f32], h2: &[f32], s2: f64, x2: f64) -> f64 {
        let (mut rows, mut v2) = (0.0f32, 0.0f32);
        for ((w, h), r) in w3.iter().zip(h2).zip(&self.row_norms2) {
            let v = w * (1.0 - h * h);
            rows += v * v * r;
            v2 += v * v;
        }
        let spread = x2 * f64::from(rows) + s2 * self.layer1 * f64::from(v2);
        1.1 * 1.01 * LAMBDA * BF16_UNIT * spread.sqrt() + self.fixed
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
