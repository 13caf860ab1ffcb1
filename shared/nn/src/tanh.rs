//! A fast rational `tanh` for the networks' activations.
//!
//! `tanh(x) ≈ x·P(x²)/Q(x²)` with quartic `P` and `Q` (`Q(0) = 1`), on `x` clamped to
//! `[-CLAMP, CLAMP]`, the result clamped to `[-1, 1]`. We fitted the coefficients ourselves by
//! Lawson-weighted linearised least squares on `[0, 9]` (the f64 fit error is 1.9e-8); in f32 the
//! rounding of the evaluation dominates. The stated bound, [`MAX_ABS_ERROR`], is checked by the
//! tests over a dense sweep of f32 inputs. The function is odd, monotone to within that error, and
//! exact at 0; NaN stays NaN. In a loop that the compiler vectorises it is far cheaper than std's
//! `f32::tanh` (figures in `docs/results.md`).
//!
//! Backward passes use the derivative `1 − y²` of the saved output `y`.

/// Inputs beyond `±CLAMP` give `±1` (f32's `tanh` is 1 to within half an ulp there).
pub const CLAMP: f32 = 9.0;

/// The largest absolute error against the exact `tanh`, over every f32 input.
pub const MAX_ABS_ERROR: f32 = 4.0e-7;

const P: [f32; 5] = [
    0.999_999_9,
    0.133_731_83,
    0.003_486_562_5,
    2.047_147_6e-5,
    1.318_368_3e-8,
];
const Q: [f32; 5] = [1.0, 0.467_064_8, 0.025_841_909, 0.000_327_135_2, 7.702_451_5e-7];

/// The rational `tanh` of one value.
#[inline(always)]
pub fn tanh(x: f32) -> f32 {
    let x = x.clamp(-CLAMP, CLAMP);
    let s = x * x;
    let p = P[0] + s * (P[1] + s * (P[2] + s * (P[3] + s * P[4])));
    let q = Q[0] + s * (Q[1] + s * (Q[2] + s * (Q[3] + s * Q[4])));
    (x * p / q).clamp(-1.0, 1.0)
}

/// Replaces every value by its rational `tanh`.
#[inline]
pub fn tanh_in_place(xs: &mut [f32]) {
    for x in xs {
        *x = tanh(*x);
    }
}

/// Adds `bias` to `xs` element by element and applies the rational `tanh`.
#[inline]
pub fn bias_tanh_in_place(xs: &mut [f32], bias: &[f32]) {
    for (x, b) in xs.iter_mut().zip(bias) {
        *x = tanh(*x + *b);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(x: f32) -> f64 {
        (f64::from(tanh(x)) - f64::from(x).tanh()).abs()
    }

    #[test]
    fn error_is_within_the_stated_bound_over_a_dense_sweep() {
        // Every 61st f32 bit pattern from 0 up to past the clamp (about 18 M inputs), both signs.
        let mut worst = (0.0f64, 0.0f32);
        let end = 10.0f32.to_bits();
        let mut bits = 0u32;
        while bits < end {
            for x in [f32::from_bits(bits), -f32::from_bits(bits)] {
                let e = err(x);
                if e > worst.0 {
                    worst = (e, x);
                }
            }
            bits += 61;
        }
        assert!(
            worst.0 <= f64::from(MAX_ABS_ERROR),
            "error {} at x = {}",
            worst.0,
            worst.1
        );
        // Large and special inputs.
        for x in [9.0, 9.5, 20.0, 1e30, f32::MAX, f32::INFINITY] {
            assert_eq!(tanh(x), 1.0);
            assert_eq!(tanh(-x), -1.0);
        }
        assert_eq!(tanh(0.0), 0.0);
        assert!(tanh(f32::NAN).is_nan());
    }

    #[test]
    fn near_zero_it_is_accurate_relative_to_x() {
        for i in 1..2000 {
            let x = i as f32 * 1e-4;
            let rel = err(x) / f64::from(x);
            assert!(rel < 4e-7, "relative error {rel} at {x}");
        }
    }

    #[test]
    fn it_is_odd_and_monotone() {
        let mut prev = -1.0f32;
        for i in -20_000..=20_000 {
            let x = i as f32 * 5e-4;
            let y = tanh(x);
            assert_eq!(y, -tanh(-x));
            assert!(y >= prev - 2.0 * MAX_ABS_ERROR, "not monotone at {x}");
            prev = prev.max(y);
        }
    }

    #[test]
    fn slices_match_the_scalar_function() {
        let mut xs: Vec<f32> = (0..37).map(|i| i as f32 * 0.3 - 5.0).collect();
        let bias: Vec<f32> = (0..37).map(|i| i as f32 * 0.01).collect();
        let want: Vec<f32> = xs.iter().zip(&bias).map(|(x, b)| tanh(x + b)).collect();
        bias_tanh_in_place(&mut xs, &bias);
        assert_eq!(xs, want);
        let mut ys = vec![0.5f32, -2.0];
        tanh_in_place(&mut ys);
        assert_eq!(ys, vec![tanh(0.5), tanh(-2.0)]);
    }
}
