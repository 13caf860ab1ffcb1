//! Batched fully connected layers on faer, feature-major: a batch of `B` vectors of size `n` is an
//! `n × B` column-major matrix, one contiguous column per sample (possibly with a larger column
//! stride, for the rows of a bigger buffer). Weights are `out × in` column-major slices of an
//! arena. Every matmul runs sequentially (`Par::Seq`): parallelism is over ensemble members.
//! Element-wise loops run 16 wide where the CPU has AVX-512 ([`wide`]).

use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use lnt_nn::kernels::wide;
use lnt_nn::tanh::tanh;
use lnt_nn::{Activation, Dense};

/// An `m × n` column-major view of `data` with column stride `stride`.
pub fn view(data: &[f32], m: usize, n: usize, stride: usize) -> MatRef<'_, f32> {
    let len = if n == 0 { 0 } else { (n - 1) * stride + m };
    MatRef::from_column_major_slice_with_stride(&data[..len], m, n, stride)
}

/// The mutable form of [`view`].
pub fn view_mut(data: &mut [f32], m: usize, n: usize, stride: usize) -> MatMut<'_, f32> {
    let len = if n == 0 { 0 } else { (n - 1) * stride + m };
    MatMut::from_column_major_slice_with_stride_mut(&mut data[..len], m, n, stride)
}

/// `dst = lhs · rhs` (or `dst += …` with `accumulate`), sequentially.
pub fn gemm(dst: MatMut<'_, f32>, lhs: MatRef<'_, f32>, rhs: MatRef<'_, f32>, accumulate: bool) {
    let accum = if accumulate { Accum::Add } else { Accum::Replace };
    matmul(dst, accum, lhs, rhs, 1.0, Par::Seq);
}

/// Adds `bias` to the first `bias.len()` rows of every column and applies `f`, in place.
pub fn bias_activate(data: &mut [f32], stride: usize, cols: usize, bias: &[f32], f: Activation) {
    wide(|| {
        for c in 0..cols {
            let col = &mut data[c * stride..c * stride + bias.len()];
            match f {
                Activation::Tanh => {
                    for (x, b) in col.iter_mut().zip(bias) {
                        *x = tanh(*x + *b);
                    }
                }
                Activation::Relu => {
                    for (x, b) in col.iter_mut().zip(bias) {
                        *x = (*x + *b).max(0.0);
                    }
                }
            }
        }
    })
}

/// Multiplies the first `rows` rows of every column of `grad` by `f`'s slope at `y`, the saved
/// output of `f` (with its own column stride): the backward pass through the activation
/// (`1 − y²` for tanh, `[y > 0]` for ReLU).
pub fn activation_backward(
    grad: &mut [f32],
    grad_stride: usize,
    y: &[f32],
    y_stride: usize,
    rows: usize,
    cols: usize,
    f: Activation,
) {
    wide(|| {
        for c in 0..cols {
            let g = &mut grad[c * grad_stride..c * grad_stride + rows];
            let y = &y[c * y_stride..c * y_stride + rows];
            match f {
                Activation::Tanh => {
                    for (g, y) in g.iter_mut().zip(y) {
                        *g *= 1.0 - y * y;
                    }
                }
                Activation::Relu => {
                    for (g, y) in g.iter_mut().zip(y) {
                        if *y <= 0.0 {
                            *g = 0.0;
                        }
                    }
                }
            }
        }
    })
}

/// `db = Σ_columns dz` over the first `db.len()` rows.
pub fn bias_grad(db: &mut [f32], dz: &[f32], stride: usize, cols: usize) {
    db.fill(0.0);
    let n = db.len();
    wide(|| {
        for c in 0..cols {
            for (d, z) in db.iter_mut().zip(&dz[c * stride..c * stride + n]) {
                *d += z;
            }
        }
    })
}

/// One layer's weight and bias gradients: `dW = dZ · Xᵀ`, `db = Σ_columns dZ`. `dz` is
/// `out × B` (stride `out`), `x` is `in × B`.
pub fn weight_grads(dw: &mut [f32], db: &mut [f32], dz: &[f32], x: MatRef<'_, f32>) {
    let (inputs, cols) = (x.nrows(), x.ncols());
    let out = db.len();
    gemm(
        view_mut(dw, out, inputs, out),
        view(dz, out, cols, out),
        x.transpose(),
        false,
    );
    bias_grad(db, dz, out, cols);
}

/// Layer `l`'s weight and bias gradients into the member gradient `g`, from `dz` (`out × B`)
/// and the layer's input `x` (`in × B`).
pub fn layer_grads(l: &Dense, g: &mut [f32], dz: &[f32], x: MatRef<'_, f32>) {
    let (lo, hi) = g.split_at_mut(l.bias);
    weight_grads(
        &mut lo[l.weight_range()],
        &mut hi[..l.outputs],
        &dz[..l.outputs * x.ncols()],
        x,
    );
}

/// `dst = W[:, ..rows]ᵀ · dz`: the gradient at the first `rows` inputs of a layer whose weight
/// `w` is `out × _` column-major; `dz` is `out × b`, `dst` is `rows × b`.
pub fn input_grad(dst: &mut [f32], w: &[f32], out: usize, rows: usize, dz: &[f32], b: usize) {
    gemm(
        view_mut(dst, rows, b, rows),
        view(w, out, rows, out).transpose(),
        view(dz, out, b, out),
        false,
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strided_views_and_gemm_compute_a_product() {
        // W (2×3) · X (3×2), X stored with column stride 4.
        let w = [1.0f32, 4.0, 2.0, 5.0, 3.0, 6.0];
        let x = [1.0f32, 0.0, 2.0, 9.0, 0.0, 1.0, 1.0, 9.0];
        let mut y = [0.0f32; 4];
        gemm(
            view_mut(&mut y, 2, 2, 2),
            view(&w, 2, 3, 2),
            view(&x, 3, 2, 4),
            false,
        );
        assert_eq!(y, [7.0, 16.0, 5.0, 11.0]);
        gemm(
            view_mut(&mut y, 2, 2, 2),
            view(&w, 2, 3, 2),
            view(&x, 3, 2, 4),
            true,
        );
        assert_eq!(y, [14.0, 32.0, 10.0, 22.0]);
    }

    #[test]
    fn bias_and_tanh_helpers_touch_only_their_rows() {
        let mut d = [0.0f32, 0.0, 7.0, 1.0, -1.0, 7.0];
        bias_activate(&mut d, 3, 2, &[0.5, 0.0], Activation::Tanh);
        assert_eq!(d[2], 7.0);
        assert_eq!(d[5], 7.0);
        assert!((d[0] - 0.5f32.tanh()).abs() < 1e-6);
        let mut g = [1.0f32, 1.0, 1.0, 1.0];
        activation_backward(&mut g, 2, &d, 3, 2, 2, Activation::Tanh);
        assert!((g[2] - (1.0 - d[3] * d[3])).abs() < 1e-7);
        let mut db = [9.0f32; 2];
        bias_grad(&mut db, &[1.0, 2.0, 3.0, 4.0], 2, 2);
        assert_eq!(db, [4.0, 6.0]);
    }
}
