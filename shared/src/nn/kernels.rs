//! Batch-1 building blocks: `y += W·x` for a column-major `W` stored as f32 or bf16, and a dot
//! product. Written so that the compiler vectorises them (AVX2 + FMA under the workspace's
//! `x86-64-v3` target); the weight type is a parameter, so the f32 and bf16 paths are the same
//! code and round the same way.

/// A weight as stored: converted to f32 before it is used.
pub trait Weight: Copy + Send + Sync {
    /// The weight's value.
    fn value(self) -> f32;
}

impl Weight for f32 {
    #[inline(always)]
    fn value(self) -> f32 {
        self
    }
}

/// A bfloat16 number: the upper 16 bits of an f32.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[repr(transparent)]
pub struct Bf16(pub u16);

impl Bf16 {
    /// `x` rounded to the nearest bf16 (ties to even). NaN stays NaN.
    pub fn from_f32(x: f32) -> Self {
        let bits = x.to_bits();
        if x.is_nan() {
            return Bf16(((bits >> 16) as u16) | 0x0040);
        }
        let round = 0x7FFF + ((bits >> 16) & 1);
        Bf16((bits.wrapping_add(round) >> 16) as u16)
    }
}

impl Weight for Bf16 {
    #[inline(always)]
    fn value(self) -> f32 {
        f32::from_bits(u32::from(self.0) << 16)
    }
}

/// `y += W·x`, where `W` is `y.len() × x.len()`, column-major (column stride `y.len()`).
#[inline]
pub fn gemv_acc<W: Weight>(y: &mut [f32], w: &[W], x: &[f32]) {
    let m = y.len();
    debug_assert_eq!(w.len(), m * x.len());
    let mut cols = w.chunks_exact(4 * m);
    let mut xs = x.chunks_exact(4);
    for (c, xj) in (&mut cols).zip(&mut xs) {
        let (c0, rest) = c.split_at(m);
        let (c1, rest) = rest.split_at(m);
        let (c2, c3) = rest.split_at(m);
        let (x0, x1, x2, x3) = (xj[0], xj[1], xj[2], xj[3]);
        for ((((yi, a), b), c), d) in y.iter_mut().zip(c0).zip(c1).zip(c2).zip(c3) {
            let s = a.value().mul_add(x0, b.value() * x1) + c.value().mul_add(x2, d.value() * x3);
            *yi += s;
        }
    }
    for (c, xj) in cols.remainder().chunks_exact(m).zip(xs.remainder()) {
        for (yi, a) in y.iter_mut().zip(c) {
            *yi = a.value().mul_add(*xj, *yi);
        }
    }
}

/// `Σ a_i b_i` with eight partial sums.
#[inline]
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    debug_assert_eq!(a.len(), b.len());
    let mut acc = [0.0f32; 8];
    let (ac, bc) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = ac
        .remainder()
        .iter()
        .zip(bc.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ac.zip(bc) {
        for i in 0..8 {
            acc[i] = x[i].mul_add(y[i], acc[i]);
        }
    }
    acc.iter().sum::<f32>() + tail
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gemv_matches_a_plain_loop_for_every_tail() {
        for (m, n) in [(1, 1), (6, 300), (300, 406), (7, 9), (16, 3)] {
            let w: Vec<f32> = (0..m * n)
                .map(|i| ((i * 7919) % 101) as f32 / 50.0 - 1.0)
                .collect();
            let x: Vec<f32> = (0..n).map(|j| (j as f32 * 0.37).sin()).collect();
            let mut y: Vec<f32> = (0..m).map(|i| i as f32).collect();
            let want: Vec<f64> = (0..m)
                .map(|i| {
                    i as f64
                        + (0..n)
                            .map(|j| f64::from(w[i + j * m]) * f64::from(x[j]))
                            .sum::<f64>()
                })
                .collect();
            gemv_acc(&mut y, &w, &x);
            for (a, b) in y.iter().zip(&want) {
                assert!(
                    (f64::from(*a) - b).abs() < 1e-4 * (1.0 + b.abs()),
                    "{m}x{n}: {a} vs {b}"
                );
            }
        }
    }

    #[test]
    fn bf16_rounds_to_nearest_even() {
        for x in [0.0f32, 1.0, -2.5, 2f32.powi(-100), 2f32.powi(100), f32::INFINITY] {
            assert_eq!(Bf16::from_f32(x).value(), x);
        }
        // Ties: 1 + 3/256 lies halfway between 1 + 1/128 and 1 + 2/128 (even wins); 1 + 1/256
        // halfway between 1 and 1 + 1/128.
        assert_eq!(Bf16::from_f32(1.0 + 3.0 / 256.0).value(), 1.0 + 2.0 / 128.0);
        assert_eq!(Bf16::from_f32(1.0 + 1.0 / 256.0).value(), 1.0);
        for i in 0..10_000 {
            let x = (i as f32 * 0.731).sin() * 10f32.powi(i % 7 - 3);
            let r = Bf16::from_f32(x).value();
            assert!((r - x).abs() <= x.abs() / 256.0, "{x} -> {r}");
        }
        assert!(Bf16::from_f32(f32::NAN).value().is_nan());
    }

    #[test]
    fn dot_matches_a_plain_sum() {
        let a: Vec<f32> = (0..301).map(|i| (i as f32).cos()).collect();
        let b: Vec<f32> = (0..301).map(|i| (i as f32 * 0.5).sin()).collect();
        let want: f32 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
        assert!((dot(&a, &b) - want).abs() < 1e-4);
    }
}
