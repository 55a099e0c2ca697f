//! The dense path (docs/model.md §8): small meshes, to validate the sparse one.

use super::linalg::{col_slice, dense_eigen, gershgorin, rayleigh_ritz, residuals};
use super::{EigenMethod, MAX_DENSE_DOFS, ModeError, ModeSettings, Modes};
use faer::Mat;
use faer::sparse::SparseColMatRef;

/// The dense path: a dense symmetric eigendecomposition of A (which brackets the spectrum and
/// counts the negative eigenvalues), then the dense eigendecomposition of (A − σI)⁻¹ by dense
/// Cholesky, σ just below the lowest eigenvalue, and a Rayleigh–Ritz step on A. The second
/// stage matters for graded matrices (the mass metric on a mesh graded 10³×): Householder
/// tridiagonalisation of A has absolute errors ~ ε‖A‖, ~1e-4 relative on the lowest modes there,
/// while the dominant eigenvalues of the inverse come out to relative precision.
pub(super) fn dense_modes(a: SparseColMatRef<'_, usize, f64>, settings: &ModeSettings) -> Result<Modes, ModeError> {
    use faer::linalg::solvers::DenseSolveCore;
    let n = a.nrows();
    if n > MAX_DENSE_DOFS {
        return Err(ModeError::Input(crate::error::InputError::new(
            "method",
            format!("dense needs at most {MAX_DENSE_DOFS} dofs, this mesh has {n}; use --method sparse or a coarser --resolution"),
        )));
    }
    let par = settings.par();
    let k = settings.count;
    let anorm = gershgorin(a);
    let dense = a.to_dense();
    let (vals0, _) = dense_eigen(dense.as_ref(), par)?;
    let negative = vals0.iter().filter(|&&l| l < 0.0).count();
    // σ safely below the lowest eigenvalue (the dense values are good to ~ n ε ‖A‖).
    let slack = 0.5 * vals0[0].abs() + 1e2 * n as f64 * f64::EPSILON * anorm;
    let mut sigma = vals0[0] - slack;
    let mut factorizations = 0;
    let inverse = loop {
        factorizations += 1;
        let shifted = Mat::from_fn(n, n, |i, j| dense[(i, j)] - if i == j { sigma } else { 0.0 });
        match shifted.llt(faer::Side::Lower) {
            Ok(llt) => break llt.inverse(),
            Err(_) if factorizations < 60 => sigma -= slack * 4f64.powi(factorizations as i32),
            Err(e) => return Err(ModeError::DenseCholesky(e)),
        }
    };
    let inverse = Mat::from_fn(n, n, |i, j| 0.5 * (inverse[(i, j)] + inverse[(j, i)]));
    let (theta, u) = dense_eigen(inverse.as_ref(), par)?;
    // Largest θ last (ascending): the k lowest λ.
    let top = Mat::from_fn(n, k, |i, j| u[(i, n - 1 - j)]);
    let _ = theta;
    let (vals, vecs) = rayleigh_ritz(a, top.as_ref(), par)?;
    let vectors: Vec<Vec<f64>> = (0..k).map(|j| col_slice(&vecs, j).to_vec()).collect();
    let residuals = residuals(a, &vals[..k], &vectors, settings.par());
    Ok(Modes {
        metric: settings.metric,
        method: EigenMethod::Dense,
        eigenvalues: vals[..k].to_vec(),
        vectors,
        residuals,
        operator_norm: anorm,
        negative_eigenvalues: Some(negative),
        shift: sigma,
        certificate: None,
        converged: k,
        applications: 0,
        factorizations,
        iterations: 1,
        seconds: 0.0,
        factor_seconds: 0.0,
        history: Vec::new(),
    })
}
