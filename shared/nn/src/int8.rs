//! Exact integer products of an int8 matrix with an int8 vector: the second layer of the int8
//! critic ensemble ([`super::ensemble`]).
//!
//! The matrix keeps its rows padded to 16 and its inputs in groups of four ("quads"), the four
//! weights of a row and quad side by side: the layout of AVX-512 VNNI's `vpdpbusd`, which takes
//! 64 multiply-adds an instruction. [`QuadMatrix::mul`] uses it where the CPU has it, AVX2's
//! `vpmaddwd` on widened bytes where it has that, and a plain loop elsewhere; all sum integers
//! exactly, so they give the same result.

/// Rows are padded to a multiple of this.
pub const ROW_TILE: usize = 16;

/// An int8 matrix in the quad layout, with one f32 scale per row.
#[derive(Clone, Debug, PartialEq)]
pub struct QuadMatrix {
    rows: usize,
    quads: usize,
    q: Vec<i8>,
    row_sums: Vec<i32>,
}

/// Rounds `x` to `scale·q` with int8 `q` and `scale = max |x| / 127` (1 for a zero vector),
/// writing `q` (zero past `x.len()`) and returning `scale`.
pub fn quantize_vector(x: &[f32], q: &mut [i8]) -> f32 {
    let max = x.iter().fold(0.0f32, |m, v| m.max(v.abs()));
    let scale = if max > 0.0 { max / 127.0 } else { 1.0 };
    q.fill(0);
    for (q, v) in q.iter_mut().zip(x) {
        *q = (v / scale).round().clamp(-127.0, 127.0) as i8;
    }
    scale
}

impl QuadMatrix {
    /// Quantises the column-major `m × n` matrix `w` row by row (`scale_i = max_j |W_ij| / 127`)
    /// into a matrix of `pad(m)` rows and `inputs` inputs, input `j` going to `col(j)`.
    /// Returns the matrix and the scales (0 for padding rows).
    pub fn quantize(
        w: &[f32],
        m: usize,
        n: usize,
        inputs: usize,
        col: impl Fn(usize) -> usize,
    ) -> (Self, Vec<f32>) {
        let rows = m.div_ceil(ROW_TILE) * ROW_TILE;
        let quads = inputs.div_ceil(4);
        let mut q = vec![0i8; quads * rows * 4];
        let mut scales = vec![0.0f32; rows];
        let mut row_sums = vec![0i32; rows];
        for i in 0..m {
            let max = (0..n).map(|j| w[i + j * m].abs()).fold(0.0f32, f32::max);
            let s = max / 127.0;
            scales[i] = s;
            for j in 0..n {
                let v = if s > 0.0 {
                    (w[i + j * m] / s).round().clamp(-127.0, 127.0)
                } else {
                    0.0
                };
                let c = col(j);
                q[((c / 4) * rows + i) * 4 + c % 4] = v as i8;
                row_sums[i] += v as i32;
            }
        }
        (
            QuadMatrix {
                rows,
                quads,
                q,
                row_sums,
            },
            scales,
        )
    }

    /// Padded rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Padded inputs (a multiple of 4).
    pub fn inputs(&self) -> usize {
        4 * self.quads
    }

    /// `acc_i = Σ_j q_ij·x_j`, exactly. `x` holds [`QuadMatrix::inputs`] values in `[-127, 127]`,
    /// `acc` [`QuadMatrix::rows`].
    pub fn mul(&self, x: &[i8], acc: &mut [i32]) {
        assert!(x.len() == self.inputs() && acc.len() == self.rows);
        #[cfg(target_arch = "x86_64")]
        if has_vnni() {
            // SAFETY: the CPU supports the features the kernel is compiled for.
            return unsafe { self.mul_vnni(x, acc) };
        }
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports the features the kernel is compiled for.
            return unsafe { self.mul_avx2(x, acc) };
        }
        self.mul_portable(x, acc);
    }

    /// Without VNNI: each quad's bytes of 8 rows are widened to i16 and `vpmaddwd` sums pairs
    /// of products into i32 (16 multiply-adds an instruction, exact: |q·x| ≤ 127²); the two
    /// pair sums of a row are added at the end. Four 8-row tiles stay in registers per pass.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn mul_avx2(&self, x: &[i8], acc: &mut [i32]) {
        use std::arch::x86_64::*;
        const GROUP: usize = 4;
        // Each quad of x as i16, repeated for the four rows a 128-bit half holds.
        let xs: Vec<__m256i> = x
            .chunks_exact(4)
            .map(|c| {
                let (a, b, c2, d) = (i16::from(c[0]), i16::from(c[1]), i16::from(c[2]), i16::from(c[3]));
                _mm256_setr_epi16(a, b, c2, d, a, b, c2, d, a, b, c2, d, a, b, c2, d)
            })
            .collect();
        // hadd leaves rows in the order 0 1 4 5 2 3 6 7; this puts them back.
        let order = _mm256_setr_epi32(0, 1, 4, 5, 2, 3, 6, 7);
        let tiles = self.rows / 8;
        let mut t0 = 0;
        while t0 < tiles {
            let nt = (tiles - t0).min(GROUP);
            let mut lo = [_mm256_setzero_si256(); GROUP];
            let mut hi = [_mm256_setzero_si256(); GROUP];
            for (p, xq) in xs.iter().enumerate() {
                // SAFETY: quad p's block (rows·4 bytes) holds tiles t0..t0 + nt.
                let base = unsafe { self.q.as_ptr().add((p * self.rows + t0 * 8) * 4) };
                for t in 0..nt {
                    // SAFETY: the 32 bytes of tile t0 + t lie inside quad p's block.
                    let (wl, wh) = unsafe {
                        (
                            _mm_loadu_si128(base.add(t * 32) as *const __m128i),
                            _mm_loadu_si128(base.add(t * 32 + 16) as *const __m128i),
                        )
                    };
                    lo[t] = _mm256_add_epi32(lo[t], _mm256_madd_epi16(_mm256_cvtepi8_epi16(wl), *xq));
                    hi[t] = _mm256_add_epi32(hi[t], _mm256_madd_epi16(_mm256_cvtepi8_epi16(wh), *xq));
                }
            }
            for t in 0..nt {
                let rows = _mm256_permutevar8x32_epi32(_mm256_hadd_epi32(lo[t], hi[t]), order);
                let r = (t0 + t) * 8;
                // SAFETY: acc holds `rows` i32 and r + 8 ≤ rows.
                unsafe { _mm256_storeu_si256(acc.as_mut_ptr().add(r) as *mut __m256i, rows) };
            }
            t0 += nt;
        }
    }

    fn mul_portable(&self, x: &[i8], acc: &mut [i32]) {
        acc.fill(0);
        for (p, block) in self.q.chunks_exact(self.rows * 4).enumerate() {
            let xs: [i32; 4] = std::array::from_fn(|c| i32::from(x[4 * p + c]));
            for (a, w) in acc.iter_mut().zip(block.chunks_exact(4)) {
                *a += i32::from(w[0]) * xs[0]
                    + i32::from(w[1]) * xs[1]
                    + i32::from(w[2]) * xs[2]
                    + i32::from(w[3]) * xs[3];
            }
        }
    }

    /// `vpdpbusd` multiplies unsigned by signed bytes: it gets `x + 128` and the result is
    /// corrected by `128·Σ_j q_ij`. Up to eight row tiles stay in registers per pass over `x`.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512bw,avx512vnni")]
    unsafe fn mul_vnni(&self, x: &[i8], acc: &mut [i32]) {
        use std::arch::x86_64::*;
        let tiles = self.rows / ROW_TILE;
        let mut t0 = 0;
        while t0 < tiles {
            let nt = (tiles - t0).min(8);
            let mut a = [_mm512_setzero_si512(); 8];
            for (p, c) in x.chunks_exact(4).enumerate() {
                let quad = [
                    c[0] as u8 ^ 0x80,
                    c[1] as u8 ^ 0x80,
                    c[2] as u8 ^ 0x80,
                    c[3] as u8 ^ 0x80,
                ];
                let xb = _mm512_set1_epi32(i32::from_le_bytes(quad));
                // SAFETY: quad p's block starts inside `q` (p < quads, t0 < tiles).
                let base = unsafe { self.q.as_ptr().add((p * self.rows + t0 * ROW_TILE) * 4) };
                for (t, a) in a.iter_mut().enumerate().take(nt) {
                    // SAFETY: tile t0 + t < tiles lies inside quad p's block of rows·4 bytes.
                    let w = unsafe { _mm512_loadu_si512(base.add(t * 64) as *const __m512i) };
                    *a = _mm512_dpbusd_epi32(*a, xb, w);
                }
            }
            for (t, a) in a.iter().enumerate().take(nt) {
                let r = (t0 + t) * ROW_TILE;
                let mut out = [0i32; ROW_TILE];
                // SAFETY: `out` holds 16 i32.
                unsafe { _mm512_storeu_si512(out.as_mut_ptr() as *mut __m512i, *a) };
                for (i, o) in out.iter().enumerate() {
                    acc[r + i] = o - 128 * self.row_sums[r + i];
                }
            }
            t0 += nt;
        }
    }
}

/// Whether [`QuadMatrix::mul`] takes its AVX-512 VNNI path on this CPU.
pub fn has_vnni() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512bw")
            && std::arch::is_x86_feature_detected!("avx512vnni")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn matrix(m: usize, n: usize) -> Vec<f32> {
        (0..m * n)
            .map(|i| ((i * 7919) % 1001) as f32 / 500.0 - 1.0)
            .collect()
    }

    #[test]
    fn both_kernels_compute_the_exact_integer_product() {
        let (m, n) = (300, 406);
        let w = matrix(m, n);
        let (mat, scales) = QuadMatrix::quantize(&w, m, n, 408, |j| j);
        assert_eq!((mat.rows(), mat.inputs()), (304, 408));
        let x: Vec<i8> = (0..408)
            .map(|j| if j < n { ((j * 37) % 255) as i8 } else { 0 })
            .map(|v| v.max(-127))
            .collect();
        let (mut a, mut b) = (vec![0i32; 304], vec![0i32; 304]);
        mat.mul(&x, &mut a);
        mat.mul_portable(&x, &mut b);
        assert_eq!(a, b);
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // The extremes: every product ±127², and the padding rows.
            let x: Vec<i8> = (0..408).map(|j| if j % 3 == 0 { -127 } else { 127 }).collect();
            let (mut c, mut d) = (vec![1i32; 304], vec![0i32; 304]);
            // SAFETY: the CPU has AVX2.
            unsafe { mat.mul_avx2(&x, &mut c) };
            mat.mul_portable(&x, &mut d);
            assert_eq!(c, d);
        }
        // Row 5 by hand, in f64: the dequantised product.
        let want: f64 = (0..n)
            .map(|j| (f64::from(w[5 + j * m]) / f64::from(scales[5])).round() * f64::from(x[j]))
            .sum();
        assert_eq!(f64::from(a[5]), want);
        assert!(a[300..].iter().all(|v| *v == 0) && scales[300..].iter().all(|s| *s == 0.0));
    }

    #[test]
    fn quantisation_errors_are_within_half_a_step() {
        let (m, n) = (20, 7);
        let w = matrix(m, n);
        let (mat, scales) = QuadMatrix::quantize(&w, m, n, 8, |j| j);
        for i in 0..m {
            for j in 0..n {
                let q = mat.q[((j / 4) * mat.rows + i) * 4 + j % 4];
                assert!((f32::from(q) * scales[i] - w[i + j * m]).abs() <= 0.5 * scales[i] * 1.0001);
            }
        }
        let x = [0.5f32, -1.0, 0.25];
        let mut q = [9i8; 4];
        let s = quantize_vector(&x, &mut q);
        assert_eq!(q, [64, -127, 32, 0]);
        assert!((s - 1.0 / 127.0).abs() < 1e-9);
        assert_eq!(quantize_vector(&[0.0; 3], &mut q), 1.0);
    }
}
