//! The baseline without shift-invert (docs/model.md §8): block LOBPCG (Knyazev 2001) on A with a
//! Jacobi preconditioner, as a code without a factorisation would do it.

use super::dense::dense_modes;
use super::linalg::{col_slice, dense_eigen, diagonal, gershgorin, inertia_at_zero, mul, orthonormalize, residuals, sub_mul, tmul};
use super::{EigenMethod, ModeError, ModeSettings, Modes};
use crate::rng::SplitMix64;
use crate::solve::ldlt::SparseLdlt;
use faer::sparse::SparseColMatRef;
use faer::{Accum, Mat, MatRef};
use std::time::Instant;

/// The baseline without shift-invert: block LOBPCG (Knyazev 2001) on A with the Jacobi
/// preconditioner |diag A|⁻¹, soft-locked, until every pair has ‖Ay − θy‖ ≤ tol·|θ| (θ ≠ 0) or
/// the time / iteration limit.
pub(super) fn lobpcg(a: SparseColMatRef<'_, usize, f64>, order: Option<&[usize]>, settings: &ModeSettings) -> Result<Modes, ModeError> {
    let n = a.nrows();
    let k = settings.count;
    if 3 * k >= n {
        return dense_modes(a, settings).map(|mut m| {
            m.method = EigenMethod::Lobpcg;
            m
        });
    }
    let par = settings.par();
    let start = Instant::now();
    let anorm = gershgorin(a);
    let precond: Vec<f64> = diagonal(a).iter().map(|d| 1.0 / d.abs().max(1e-300)).collect();
    let block_apply = |x: MatRef<'_, f64>| -> Mat<f64> {
        let mut y = Mat::<f64>::zeros(n, x.ncols());
        faer::sparse::linalg::matmul::sparse_dense_matmul(y.as_mut(), Accum::Replace, a, x, 1.0, par);
        y
    };
    let mut applications = 0;
    let seeds: Vec<Vec<f64>> = (0..k).map(|j| SplitMix64::vector(n, 0xB0B + j as u64)).collect();
    let x0 = Mat::from_fn(n, k, |i, j| seeds[j][i]);
    let x0 = orthonormalize(x0);
    let mut ax = block_apply(x0.as_ref());
    applications += k;
    // Rayleigh–Ritz on X.
    let t = tmul(x0.as_ref(), ax.as_ref(), par);
    let t = Mat::from_fn(k, k, |i, j| 0.5 * (t[(i, j)] + t[(j, i)]));
    let (mut theta, c) = dense_eigen(t.as_ref(), par)?;
    let mut x = mul(x0.as_ref(), c.as_ref(), par);
    ax = mul(ax.as_ref(), c.as_ref(), par);
    let mut p: Option<(Mat<f64>, Mat<f64>)> = None;
    let mut iterations = 0;
    let mut converged;
    let mut res = vec![f64::INFINITY; k];
    let mut history = vec![(start.elapsed().as_secs_f64(), theta.clone())];
    loop {
        // Residuals.
        let mut r = ax.clone();
        for j in 0..k {
            for i in 0..n {
                r[(i, j)] -= theta[j] * x[(i, j)];
            }
        }
        for (j, rj) in res.iter_mut().enumerate() {
            *rj = r.col(j).norm_l2();
        }
        let ok: Vec<bool> = (0..k).map(|j| res[j] <= settings.tolerance * theta[j].abs().max(1e-12 * anorm)).collect();
        converged = ok.iter().take_while(|&&b| b).count();
        let out_of_time = settings.time_limit > 0.0 && start.elapsed().as_secs_f64() > settings.time_limit;
        if converged == k || iterations >= settings.max_iterations || out_of_time {
            break;
        }
        iterations += 1;
        // Preconditioned residuals of the unconverged pairs.
        let active: Vec<usize> = (0..k).filter(|&j| !ok[j]).collect();
        let w = Mat::from_fn(n, active.len(), |i, c| precond[i] * r[(i, active[c])]);
        let aw = block_apply(w.as_ref());
        applications += active.len();
        // Y = [W, P], AY alongside; orthogonalise against X (twice), then orthonormalise by the
        // eigen-decomposition of the Gram matrix, dropping dependent directions.
        let (mut y, mut ay) = match &p {
            Some((pm, apm)) => {
                let cols = w.ncols() + pm.ncols();
                let y = Mat::from_fn(n, cols, |i, c| if c < w.ncols() { w[(i, c)] } else { pm[(i, c - w.ncols())] });
                let ay = Mat::from_fn(n, cols, |i, c| if c < w.ncols() { aw[(i, c)] } else { apm[(i, c - w.ncols())] });
                (y, ay)
            }
            None => (w, aw),
        };
        for _ in 0..2 {
            let cxy = tmul(x.as_ref(), y.as_ref(), par);
            sub_mul(y.as_mut(), x.as_ref(), cxy.as_ref(), par);
            sub_mul(ay.as_mut(), ax.as_ref(), cxy.as_ref(), par);
        }
        for j in 0..y.ncols() {
            let nj = y.col(j).norm_l2();
            if nj > 0.0 {
                for i in 0..n {
                    y[(i, j)] /= nj;
                    ay[(i, j)] /= nj;
                }
            }
        }
        let g = tmul(y.as_ref(), y.as_ref(), par);
        let g = Mat::from_fn(g.nrows(), g.ncols(), |i, j| 0.5 * (g[(i, j)] + g[(j, i)]));
        let (mu, u) = dense_eigen(g.as_ref(), par)?;
        let mu_max = mu.iter().fold(0.0f64, |m, v| m.max(*v));
        let keep: Vec<usize> = (0..mu.len()).filter(|&i| mu[i] > 1e-10 * mu_max).collect();
        let uk = Mat::from_fn(u.nrows(), keep.len(), |i, c| u[(i, keep[c])] / mu[keep[c]].sqrt());
        let qy = mul(y.as_ref(), uk.as_ref(), par);
        let aqy = mul(ay.as_ref(), uk.as_ref(), par);
        // Rayleigh–Ritz on [X, QY].
        let m = k + qy.ncols();
        let q = Mat::from_fn(n, m, |i, c| if c < k { x[(i, c)] } else { qy[(i, c - k)] });
        let aq = Mat::from_fn(n, m, |i, c| if c < k { ax[(i, c)] } else { aqy[(i, c - k)] });
        let t = tmul(q.as_ref(), aq.as_ref(), par);
        let t = Mat::from_fn(m, m, |i, j| 0.5 * (t[(i, j)] + t[(j, i)]));
        let (vals, z) = dense_eigen(t.as_ref(), par)?;
        let zk = Mat::from_fn(m, k, |i, j| z[(i, j)]);
        let x_new = mul(q.as_ref(), zk.as_ref(), par);
        let mut ax_new = mul(aq.as_ref(), zk.as_ref(), par);
        // P = X_new − X (Xᵀ X_new): the new direction, with A P alongside.
        let c = tmul(x.as_ref(), x_new.as_ref(), par);
        let mut pm = x_new.clone();
        sub_mul(pm.as_mut(), x.as_ref(), c.as_ref(), par);
        let mut apm = ax_new.clone();
        sub_mul(apm.as_mut(), ax.as_ref(), c.as_ref(), par);
        if iterations % 20 == 0 {
            // Refresh A X against the drift of the implicit updates.
            ax_new = block_apply(x_new.as_ref());
            applications += k;
        }
        p = Some((pm, apm));
        x = x_new;
        ax = ax_new;
        theta = vals[..k].to_vec();
        history.push((start.elapsed().as_secs_f64(), theta.clone()));
    }
    let vectors: Vec<Vec<f64>> = (0..k).map(|j| col_slice(&x, j).to_vec()).collect();
    let mut ldlt = SparseLdlt::analyse_ordered(a.symbolic(), order)?;
    let negative = inertia_at_zero(&mut ldlt, a, par)?;
    let residuals = residuals(a, &theta, &vectors, par);
    Ok(Modes {
        metric: settings.metric,
        method: EigenMethod::Lobpcg,
        eigenvalues: theta,
        vectors,
        residuals,
        operator_norm: anorm,
        negative_eigenvalues: negative,
        shift: 0.0,
        certificate: None,
        converged,
        applications,
        factorizations: 1,
        iterations,
        seconds: 0.0,
        factor_seconds: 0.0,
        history,
    })
}
