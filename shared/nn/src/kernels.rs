//! Batch-1 building blocks: `y += W·x` for a column-major `W` stored as f32 or int8, and a dot
//! product. Written so that the compiler vectorises them: AVX2 + FMA under the workspace's
//! `x86-64-v3` target, and [`gemv`] also compiles them for AVX-512 and picks that at run time
//! where the CPU has it. Every element goes through the same fused multiply-adds either way, so
//! both give the same bits; the weight type is a parameter, so the f32 and int8 paths are the
//! same code.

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

impl Weight for i8 {
    #[inline(always)]
    fn value(self) -> f32 {
        f32::from(self)
    }
}

/// `y += W·x` like [`gemv_acc`], with AVX-512 where the CPU has it.
#[inline]
pub fn gemv<W: Weight>(y: &mut [f32], w: &[W], x: &[f32]) {
    #[cfg(target_arch = "x86_64")]
    if has_avx512() {
        // SAFETY: the CPU supports the features the wrapper is compiled for.
        return unsafe { gemv_avx512(y, w, x) };
    }
    gemv_acc(y, w, x)
}

/// Whether [`gemv`] takes its AVX-512 path on this CPU.
pub fn has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512bw")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vl,avx512dq")]
unsafe fn gemv_avx512<W: Weight>(y: &mut [f32], w: &[W], x: &[f32]) {
    gemv_acc(y, w, x)
}

/// Runs `f`, inlined into a function compiled for AVX-512 where the CPU has it, so that its
/// loops vectorise 16 wide. For element-wise loops only: each element sees the same operations
/// either way, so the results are the same bits.
#[inline(always)]
pub fn wide<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if has_avx512() {
        // SAFETY: the CPU supports the features the wrapper is compiled for.
        return unsafe { wide_avx512(f) };
    }
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512bw,avx512vl,avx512dq")]
unsafe fn wide_avx512<R>(f: impl FnOnce() -> R) -> R {
    f()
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
            let acc = a.value().mul_add(x0, *yi);
            let acc = b.value().mul_add(x1, acc);
            *yi = d.value().mul_add(x3, c.value().mul_add(x2, acc));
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
    fn the_dispatched_gemv_gives_the_same_bits_for_f32_and_int8() {
        let (m, n) = (304, 406);
        let wf: Vec<f32> = (0..m * n)
            .map(|i| ((i * 7919) % 255) as f32 / 127.0 - 1.0)
            .collect();
        let wi: Vec<i8> = (0..m * n).map(|i| ((i * 7919) % 255) as i8).collect();
        let x: Vec<f32> = (0..n).map(|j| (j as f32 * 0.37).sin()).collect();
        let (mut y1, mut y2) = (vec![0.5f32; m], vec![0.5f32; m]);
        gemv(&mut y1, &wf, &x);
        gemv_acc(&mut y2, &wf, &x);
        assert_eq!(y1, y2);
        let (mut y1, mut y2) = (vec![0.0f32; m], vec![0.0f32; m]);
        gemv(&mut y1, &wi, &x);
        gemv_acc(&mut y2, &wi, &x);
        assert_eq!(y1, y2);
        let want: f64 = (0..n).map(|j| f64::from(wi[j * m]) * f64::from(x[j])).sum();
        assert!((f64::from(y1[0]) - want).abs() < 1e-3);
    }

    #[test]
    fn wide_loops_give_the_same_bits() {
        let xs: Vec<f32> = (0..1001).map(|i| (i as f32 * 0.0137 - 6.0) * 1.3).collect();
        let (mut a, mut b) = (xs.clone(), xs);
        wide(|| crate::tanh::tanh_in_place(&mut a));
        crate::tanh::tanh_in_place(&mut b);
        assert_eq!(a, b);
    }

    #[test]
    fn dot_matches_a_plain_sum() {
        let a: Vec<f32> = (0..301).map(|i| (i as f32).cos()).collect();
        let b: Vec<f32> = (0..301).map(|i| (i as f32 * 0.5).sin()).collect();
        let want: f32 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
        assert!((dot(&a, &b) - want).abs() < 1e-4);
    }
}
