//! Small dense linear algebra for the eigensolvers (crate-private): products of tall blocks,
//! dense symmetric eigendecompositions, Gram–Schmidt, Rayleigh–Ritz, residuals and the
//! inertia at σ = 0 (docs/model.md §8).

use super::ModeError;
use crate::solve::ldlt::{LdltError, SparseLdlt};
use crate::solve::sparse::mul_vec;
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

/// C = Aᵀ B.
pub(super) fn tmul(a: MatRef<'_, f64>, b: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let mut c = Mat::zeros(a.ncols(), b.ncols());
    matmul(c.as_mut(), Accum::Replace, a.transpose(), b, 1.0, par);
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

pub(super) fn residuals(a: SparseColMatRef<'_, usize, f64>, vals: &[f64], vecs: &[Vec<f64>]) -> Vec<f64> {
    let mut av = vec![0.0; a.nrows()];
    vals.iter()
        .zip(vecs)
        .map(|(&l, v)| {
            mul_vec(a, v, &mut av);
            let nv = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            av.iter().zip(v).map(|(x, y)| (x - l * y).powi(2)).sum::<f64>().sqrt() / nv
        })
        .collect()
}

/// Rayleigh–Ritz of A on the span of the columns of `y` (orthonormalised first):
/// ascending Ritz values and vectors.
pub(super) fn rayleigh_ritz(a: SparseColMatRef<'_, usize, f64>, y: MatRef<'_, f64>, par: Par) -> Result<(Vec<f64>, Mat<f64>), ModeError> {
    let n = y.nrows();
    let q = orthonormalize(y.to_owned());
    let mut aq = Mat::<f64>::zeros(n, q.ncols());
    for j in 0..q.ncols() {
        let mut col = vec![0.0; n];
        mul_vec(a, col_slice(&q, j), &mut col);
        for (i, c) in col.iter().enumerate() {
            aq[(i, j)] = *c;
        }
    }
    let t = tmul(q.as_ref(), aq.as_ref(), par);
    let t = Mat::from_fn(t.nrows(), t.ncols(), |i, j| 0.5 * (t[(i, j)] + t[(j, i)]));
    let (vals, z) = dense_eigen(t.as_ref(), par)?;
    Ok((vals, mul(q.as_ref(), z.as_ref(), par)))
}

/// Orthonormal basis of the columns (modified Gram–Schmidt, twice; dependent columns dropped).
pub(super) fn orthonormalize(y: Mat<f64>) -> Mat<f64> {
    orthonormal_columns(y, 1e-10)
}

/// [`orthonormalize`] with the threshold explicit: a column whose norm falls below `drop_below`
/// of its original norm is dropped as dependent.
pub(super) fn orthonormal_columns(mut y: Mat<f64>, drop_below: f64) -> Mat<f64> {
    let n = y.nrows();
    let mut kept: Vec<usize> = Vec::new();
    for j in 0..y.ncols() {
        let n0 = y.col(j).norm_l2();
        for _ in 0..2 {
            for &i in &kept {
                let r = (0..n).map(|t| y[(t, i)] * y[(t, j)]).sum::<f64>();
                for t in 0..n {
                    let v = y[(t, i)];
                    y[(t, j)] -= r * v;
                }
            }
        }
        let nj = y.col(j).norm_l2();
        if nj > drop_below * n0 && nj > 0.0 {
            for t in 0..n {
                y[(t, j)] /= nj;
            }
            kept.push(j);
        }
    }
    Mat::from_fn(n, kept.len(), |i, c| y[(i, kept[c])])
}
