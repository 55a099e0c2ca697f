//! Small dense linear algebra for the eigensolvers (crate-private): products of tall blocks,
//! dense symmetric eigendecompositions, Gram–Schmidt, Rayleigh–Ritz, residuals and the
//! inertia at σ = 0 (docs/model.md §8).

use super::ModeError;
use crate::solve::ldlt::{LdltError, SparseLdlt};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::matmul::matmul;
use faer::sparse::SparseColMatRef;
use faer::{Accum, Col, Mat, MatMut, MatRef, Par};

/// Largest absolute row sum (≥ ‖A‖₂ for a symmetric matrix).
pub(super) fn gershgorin(a: SparseColMatRef<'_, usize, f64>) -> f64 {
    // Symmetric: column sums equal row sums.
    (0..a.ncols()).map(|j| a.val_of_col(j).iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max)
}

pub(super) fn diagonal(a: SparseColMatRef<'_, usize, f64>) -> Vec<f64> {
    (0..a.ncols())
        .map(|j| {
            let rows = a.row_idx_of_col_raw(j);
            rows.iter().position(|&i| i == j).map_or(0.0, |p| a.val_of_col(j)[p])
        })
        .collect()
}

pub(super) fn col_slice(m: &Mat<f64>, j: usize) -> &[f64] {
    m.col(j).try_as_col_major().expect("contiguous column").as_slice()
}

/// Rows per thread below which [`tmul`] stays on one thread.
const TMUL_ROWS_PER_THREAD: usize = 16_384;

/// C = Aᵀ B.
///
/// The operands are tall (n ≈ 10⁵–10⁶ rows) and narrow (a few to a few hundred columns), so the
/// product is a sum over rows. faer splits a product by its output, which here is tiny: for Vᵀw
/// with V 3×10⁵ × 96 its two threads gained nothing on a quiet machine (0.032 vs 0.026 s) and
/// were 7–16× slower than one thread when another job shared the cores (BENCHMARKS.md). So the
/// rows are split into one contiguous chunk per thread, each chunk's
/// product is taken on its own thread and the partial sums are added in chunk order
/// (deterministic for a given thread count).
pub(super) fn tmul(a: MatRef<'_, f64>, b: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    use rayon::prelude::*;
    let (n, p, q) = (a.nrows(), a.ncols(), b.ncols());
    let chunks = par.degree().min(n / TMUL_ROWS_PER_THREAD).max(1);
    let mut c = Mat::zeros(p, q);
    if chunks == 1 {
        matmul(c.as_mut(), Accum::Replace, a.transpose(), b, 1.0, Par::Seq);
        return c;
    }
    let rows = n.div_ceil(chunks);
    let partial: Vec<Mat<f64>> = (0..chunks)
        .into_par_iter()
        .map(|k| {
            let (r0, r1) = (k * rows, ((k + 1) * rows).min(n));
            let mut ck = Mat::zeros(p, q);
            matmul(ck.as_mut(), Accum::Replace, a.subrows(r0, r1 - r0).transpose(), b.subrows(r0, r1 - r0), 1.0, Par::Seq);
            ck
        })
        .collect();
    for ck in &partial {
        c += ck;
    }
    c
}

/// C = A B.
pub(super) fn mul(a: MatRef<'_, f64>, b: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let mut c = Mat::zeros(a.nrows(), b.ncols());
    matmul(c.as_mut(), Accum::Replace, a, b, 1.0, par);
    c
}

/// A −= B C.
pub(super) fn sub_mul(a: MatMut<'_, f64>, b: MatRef<'_, f64>, c: MatRef<'_, f64>, par: Par) {
    matmul(a, Accum::Add, b, c, -1.0, par);
}

/// Dense symmetric eigendecomposition, ascending, with explicit parallelism.
pub(super) fn dense_eigen(a: MatRef<'_, f64>, par: Par) -> Result<(Vec<f64>, Mat<f64>), ModeError> {
    use faer::linalg::evd::{ComputeEigenvectors, self_adjoint_evd, self_adjoint_evd_scratch};
    let n = a.nrows();
    let mut s = Col::<f64>::zeros(n);
    let mut u = Mat::<f64>::zeros(n, n);
    let mut mem = MemBuffer::new(self_adjoint_evd_scratch::<f64>(n, ComputeEigenvectors::Yes, par, Default::default()));
    self_adjoint_evd(a, s.as_diagonal_mut(), Some(u.as_mut()), par, MemStack::new(&mut mem), Default::default())
        .map_err(ModeError::DenseEigen)?;
    // faer sorts ascending; make sure.
    let mut idx: Vec<usize> = (0..n).collect();
    idx.sort_by(|&i, &j| s[i].total_cmp(&s[j]));
    let vals = idx.iter().map(|&i| s[i]).collect();
    let vecs = Mat::from_fn(n, n, |r, c| u[(r, idx[c])]);
    Ok((vals, vecs))
}

pub(super) fn inertia_at_zero(ldlt: &mut SparseLdlt, a: SparseColMatRef<'_, usize, f64>, par: Par) -> Result<Option<usize>, ModeError> {
    match ldlt.factorize(a, 0.0, par) {
        Ok(i) => Ok(Some(i.negative)),
        Err(LdltError::Breakdown(_)) => Ok(None),
        Err(e) => Err(e.into()),
    }
}

/// ‖A v − λ v‖ / ‖v‖ for each pair, with A V taken as one sparse × block product.
pub(super) fn residuals(a: SparseColMatRef<'_, usize, f64>, vals: &[f64], vecs: &[Vec<f64>], par: Par) -> Vec<f64> {
    let v = Mat::from_fn(a.nrows(), vecs.len(), |i, j| vecs[j][i]);
    let av = sparse_mul(a, v.as_ref(), par);
    vals.iter()
        .enumerate()
        .map(|(j, &l)| {
            let (avj, vj) = (col_slice(&av, j), col_slice(&v, j));
            let nv = vj.iter().map(|x| x * x).sum::<f64>().sqrt();
            avj.iter().zip(vj).map(|(x, y)| (x - l * y).powi(2)).sum::<f64>().sqrt() / nv
        })
        .collect()
}

/// A X for a sparse A and a block X (faer's product, threaded over the block's columns).
pub(super) fn sparse_mul(a: SparseColMatRef<'_, usize, f64>, x: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let mut y = Mat::<f64>::zeros(a.nrows(), x.ncols());
    faer::sparse::linalg::matmul::sparse_dense_matmul(y.as_mut(), Accum::Replace, a, x, 1.0, par);
    y
}

/// Rayleigh–Ritz of A on the span of the columns of `y` (orthonormalised first):
/// ascending Ritz values and vectors.
pub(super) fn rayleigh_ritz(a: SparseColMatRef<'_, usize, f64>, y: MatRef<'_, f64>, par: Par) -> Result<(Vec<f64>, Mat<f64>), ModeError> {
    let q = orthonormalize(y.to_owned());
    let aq = sparse_mul(a, q.as_ref(), par);
    let t = tmul(q.as_ref(), aq.as_ref(), par);
    let t = Mat::from_fn(t.nrows(), t.ncols(), |i, j| 0.5 * (t[(i, j)] + t[(j, i)]));
    let (vals, z) = dense_eigen(t.as_ref(), par)?;
    Ok((vals, mul(q.as_ref(), z.as_ref(), par)))
}

/// Orthonormal basis of the columns (Gram–Schmidt, twice; dependent columns dropped).
pub(super) fn orthonormalize(y: Mat<f64>) -> Mat<f64> {
    orthonormal_columns(y, 1e-10)
}

/// [`orthonormalize`] with the threshold explicit: a column whose norm falls below `drop_below`
/// of its original norm is dropped as dependent.
pub(super) fn orthonormal_columns(mut y: Mat<f64>, drop_below: f64) -> Mat<f64> {
    let n = y.nrows();
    // Columns 0..kept hold the orthonormal ones found so far; a dependent column is overwritten.
    let mut kept = 0;
    for j in 0..y.ncols() {
        if kept < j {
            let (head, tail) = y.as_mut().split_at_col_mut(j);
            head.col_mut(kept).copy_from(tail.col(0));
        }
        let n0 = y.col(kept).squared_norm_l2().sqrt();
        // Classical Gram–Schmidt against the kept columns, twice ("twice is enough"), as two
        // products each: the kept columns are read once per pass, not once per column. (Plain
        // sums of squares for the norms: faer's overflow-safe norm_l2 costs 17× more on these
        // O(1) columns.)
        for _ in 0..2 {
            if kept > 0 {
                let (q, rest) = y.as_mut().split_at_col_mut(kept);
                let mut x = rest.subcols_mut(0, 1);
                let r = tmul(q.as_ref(), x.as_ref(), Par::Seq);
                sub_mul(x.as_mut(), q.as_ref(), r.as_ref(), Par::Seq);
            }
        }
        let nj = y.col(kept).squared_norm_l2().sqrt();
        if nj > drop_below * n0 && nj > 0.0 {
            y.col_mut(kept).iter_mut().for_each(|x| *x /= nj);
            kept += 1;
        }
    }
    y.truncate(n, kept);
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tall(n: usize, p: usize, seed: usize) -> Mat<f64> {
        Mat::from_fn(n, p, |i, j| (((i * 7919 + j * 104_729 + seed) % 1009) as f64 / 1009.0) - 0.5)
    }

    #[test]
    fn row_split_product_matches_the_plain_one() {
        // Tall enough for four row chunks on four threads, with a ragged last chunk.
        let n = 4 * TMUL_ROWS_PER_THREAD + 17;
        let (a, b) = (tall(n, 5, 1), tall(n, 3, 2));
        let mut plain = Mat::<f64>::zeros(5, 3);
        matmul(plain.as_mut(), Accum::Replace, a.transpose(), b.as_ref(), 1.0, Par::Seq);
        for threads in [1, 2, 3, 4] {
            let par = if threads == 1 { Par::Seq } else { Par::rayon(threads) };
            let split = tmul(a.as_ref(), b.as_ref(), par);
            let diff = (&split - &plain).norm_max();
            assert!(diff <= 1e-10 * plain.norm_max(), "{threads} threads: {diff:e}");
        }
    }

    #[test]
    fn gram_schmidt_is_orthonormal_spans_the_columns_and_drops_dependent_ones() {
        let n = 500;
        let mut y = tall(n, 5, 3);
        let other = tall(n, 1, 11);
        // Column 2 = column 0 − 3·column 1 (dependent); column 4 = 2·column 3 plus a new
        // direction at 1e-13 (dependent at a threshold of 1e-10, independent at 1e-15).
        for i in 0..n {
            y[(i, 2)] = y[(i, 0)] - 3.0 * y[(i, 1)];
            y[(i, 4)] = 2.0 * y[(i, 3)] + 1e-13 * other[(i, 0)];
        }
        let q = orthonormal_columns(y.clone(), 1e-10);
        assert_eq!(q.ncols(), 3, "the two dependent columns are dropped");
        let g = tmul(q.as_ref(), q.as_ref(), Par::Seq);
        assert!((&g - Mat::<f64>::identity(3, 3)).norm_max() < 1e-14);
        // Every column of y lies in the span of q.
        let rest = &y - &q * tmul(q.as_ref(), y.as_ref(), Par::Seq);
        assert!(rest.norm_max() < 1e-12 * y.norm_max(), "{:e}", rest.norm_max());
        // With a threshold below the round-off part the nearly dependent column is kept.
        assert_eq!(orthonormal_columns(y, 1e-15).ncols(), 4);
    }
}
