//! The crate's one sparse matrix–vector product, on faer's compressed-column matrices with both
//! triangles stored (the Hessian's pattern, MODEL.md §5): Newton's and the trust region's
//! curvature checks and the eigensolvers' residuals all go through it.

use faer::sparse::SparseColMatRef;

/// y = A x for a CSC matrix `a` that stores both triangles of a symmetric matrix (or any
/// square or rectangular matrix: it is the plain product); `y` is overwritten.
pub(crate) fn mul_vec(a: SparseColMatRef<'_, usize, f64>, x: &[f64], y: &mut [f64]) {
    debug_assert!(x.len() >= a.ncols() && y.len() >= a.nrows());
    y.iter_mut().for_each(|v| *v = 0.0);
    for (j, &xj) in x.iter().enumerate().take(a.ncols()) {
        for (&i, &v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j)) {
            y[i] += v * xj;
        }
    }
}
