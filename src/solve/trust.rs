//! Trust-region Newton for thin sheets (docs/model.md §5): Steihaug–Toint truncated CG on the exact
//! Hessian H, preconditioned by an LDLᵀ of the projected (element-wise positive semi-definite)
//! Hessian P, with the trust region measured in the P-norm.
//!
//! Why: a thin sheet is λ⁻² stiffer in-plane than in bending. A line-search Newton that shifts
//! an indefinite H by σI needs σ on the scale of the stiff in-plane diagonal, which freezes every
//! soft bending direction, and a projected step overestimates the curvature where the ridge is
//! compressed; both crawl at λ ≲ 1e-5. P carries the stiff part exactly, so P⁻¹H is well
//! conditioned apart from the few soft or negative directions that CG finds, and a P-norm radius
//! is an energy-like length that treats stiff and soft directions alike. One factorisation per
//! iteration; rejected steps reuse it with a smaller radius.

use super::ldlt::SparseLdlt;
use super::newton::{Certificate, certify_or_escape, diagonal_scale, factorize_positive, partial};
use super::{IterationRecord, MinimizeError, Minimized, SolveSettings, StopReason, dot, norm};
use crate::energy::{HessianKind, Model};
use std::time::Instant;

/// Trust-region knobs (the common ones live in [`SolveSettings`]).
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct TrustSettings {
    /// Most CG iterations per subproblem.
    pub max_cg: usize,
    /// Largest relative preconditioned residual at which CG stops (tightened as |g| falls).
    pub forcing: f64,
    /// Accept a step when actual / predicted reduction exceeds this.
    pub accept: f64,
    /// A converged interior step predicting a decrease below this fraction of |E| means the
    /// energy is converged to round-off: the state goes to the certificate.
    pub roundoff: f64,
}

impl Default for TrustSettings {
    fn default() -> Self {
        TrustSettings { max_cg: 200, forcing: 0.1, accept: 1e-4, roundoff: 10.0 * super::ENERGY_ROUNDOFF }
    }
}

/// How a truncated-CG solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum CgEnd {
    /// Residual below the forcing tolerance inside the region.
    Converged,
    /// Stopped on the boundary (the region was left, or negative curvature was met).
    Boundary,
    /// Out of iterations inside the region.
    Exhausted,
}

struct CgStep {
    z: Vec<f64>,
    /// ‖z‖ in the P-norm.
    norm_p: f64,
    end: CgEnd,
    iterations: usize,
}

/// Positive τ with ‖z + τd‖_P = Δ, from zᵀPz, zᵀPd, dᵀPd.
fn to_boundary(zpz: f64, zpd: f64, dpd: f64, radius: f64) -> f64 {
    let disc = (zpd * zpd + dpd * (radius * radius - zpz)).max(0.0);
    (-zpd + disc.sqrt()) / dpd
}

/// Steihaug–Toint: approximately minimise gᵀz + ½zᵀHz subject to ‖z‖_P ≤ Δ, with P⁻¹ applied
/// by `ldlt` (which holds P's factorisation). The P-norms come from the usual recurrences.
fn steihaug(model: &Model, h: &[f64], ldlt: &mut SparseLdlt, g: &[f64], radius: f64, eta: f64, max_cg: usize, par: faer::Par) -> CgStep {
    let n = g.len();
    let mut z = vec![0.0; n];
    let mut r: Vec<f64> = g.iter().map(|x| -x).collect();
    let mut y = r.clone();
    ldlt.solve_in_place(&mut y, par);
    let mut d = y.clone();
    let mut rho = dot(&r, &y);
    let rho0 = rho;
    let (mut zpz, mut zpd, mut dpd) = (0.0, 0.0, rho);
    let mut hd = vec![0.0; n];
    for k in 0..max_cg {
        model.pattern().mul_vec(h, &d, &mut hd);
        let kappa = dot(&d, &hd);
        let alpha = rho / kappa;
        if kappa <= 0.0 || zpz + 2.0 * alpha * zpd + alpha * alpha * dpd >= radius * radius {
            let tau = to_boundary(zpz, zpd, dpd, radius);
            z.iter_mut().zip(&d).for_each(|(a, b)| *a += tau * b);
            return CgStep { z, norm_p: radius, end: CgEnd::Boundary, iterations: k + 1 };
        }
        z.iter_mut().zip(&d).for_each(|(a, b)| *a += alpha * b);
        zpz += 2.0 * alpha * zpd + alpha * alpha * dpd;
        r.iter_mut().zip(&hd).for_each(|(a, b)| *a -= alpha * b);
        y.copy_from_slice(&r);
        ldlt.solve_in_place(&mut y, par);
        let rho_new = dot(&r, &y);
        if rho_new <= eta * eta * rho0 {
            return CgStep { z, norm_p: zpz.max(0.0).sqrt(), end: CgEnd::Converged, iterations: k + 1 };
        }
        let beta = rho_new / rho;
        zpd = beta * (zpd + alpha * dpd);
        dpd = rho_new + beta * beta * dpd;
        d.iter_mut().zip(&y).for_each(|(a, b)| *a = b + beta * *a);
        rho = rho_new;
    }
    CgStep { norm_p: zpz.max(0.0).sqrt(), z, end: CgEnd::Exhausted, iterations: max_cg }
}

/// Minimise from q0; the same certificate as [`super::newton::minimize`] at the end.
pub fn minimize(model: &Model, q0: &[f64], settings: &SolveSettings, tr: &TrustSettings) -> Result<Minimized, MinimizeError> {
    let start = Instant::now();
    let n = model.n_dofs();
    let par = settings.par();
    let mut q = q0.to_vec();
    let mut g = vec![0.0; n];
    let mut h = vec![0.0; model.pattern().nnz()];
    let mut p = vec![0.0; model.pattern().nnz()];
    let mut e = model.energy_gradient(&q, &mut g);
    if !e.total.is_finite() {
        return Err(MinimizeError::NonFinite { iteration: 0, energies: e });
    }
    let mut ldlt = crate::solve::ordering::analyse(model).map_err(|e| MinimizeError::Linear(e.to_string()))?;
    let g0 = norm(&g).max(1e-300);
    let mut radius = f64::NAN;
    let mut history = Vec::new();
    let mut last_change = f64::NAN;
    let mut at_roundoff = false;
    let mut trial = vec![0.0; n];
    let mut g_trial = vec![0.0; n];
    let mut hz = vec![0.0; n];
    let mut cg_total = 0usize;
    let mut iterations_done = 0;
    for iteration in 0..=settings.max_iterations {
        iterations_done = iteration;
        let gn = norm(&g);
        if settings.progress {
            eprintln!(
                "  trust {iteration:4}  E = {:.12e}  |g| = {gn:.3e}  radius {radius:.2e}  CG {cg_total}  {:.2} s",
                e.total,
                start.elapsed().as_secs_f64()
            );
        }
        if gn < settings.tolerance || at_roundoff {
            let outcome = certify_or_escape(model, &q, e.total, &mut g, &mut h, &mut ldlt, par)?;
            let stable = matches!(outcome, Certificate::Minimum);
            let done = |q, negative, reason, history| Minimized {
                q,
                energies: e,
                gradient_norm: gn,
                iterations: iteration,
                last_energy_change: last_change,
                stable,
                negative_eigenvalues: negative,
                reason,
                seconds: start.elapsed().as_secs_f64(),
                history,
            };
            match outcome {
                Certificate::Minimum => return Ok(done(q, 0, StopReason::Converged, history)),
                Certificate::Saddle(negative) => return Ok(done(q, negative, StopReason::Saddle, history)),
                Certificate::Escaped(next) => {
                    q = next;
                    e = model.energy_gradient(&q, &mut g);
                    at_roundoff = false;
                    continue;
                }
            }
        }
        // Out of iterations or time: checked after the convergence test, so a state that meets
        // the tolerance on the last allowed iteration is a result.
        if iteration == settings.max_iterations || super::linesearch::out_of_time(start, settings.time_limit) {
            break;
        }
        model.energy_gradient_hessian(&q, &mut g, &mut h, HessianKind::Exact);
        model.energy_gradient_hessian(&q, &mut g, &mut p, HessianKind::Projected);
        let scale = diagonal_scale(model, &p);
        let (shift, _) = factorize_positive(&mut ldlt, model, &p, f64::INFINITY, scale, par)?
            .ok_or_else(|| MinimizeError::Linear("no diagonal shift made the projected Hessian positive definite".into()))?;
        if radius.is_nan() {
            // First radius: the projected-Newton step's P-norm, √(gᵀP⁻¹g).
            let mut y = g.clone();
            ldlt.solve_in_place(&mut y, par);
            radius = dot(&g, &y).max(0.0).sqrt();
        }
        let eta = tr.forcing.min((gn / g0).sqrt());
        let accepted = loop {
            let step = steihaug(model, &h, &mut ldlt, &g, radius, eta, tr.max_cg, par);
            cg_total += step.iterations;
            model.pattern().mul_vec(&h, &step.z, &mut hz);
            let predicted = -(dot(&g, &step.z) + 0.5 * dot(&step.z, &hz));
            for i in 0..n {
                trial[i] = q[i] + step.z[i];
            }
            let et = model.energy_gradient(&trial, &mut g_trial);
            let actual = e.total - et.total;
            let ratio = if et.total.is_finite() && predicted > 0.0 { actual / predicted } else { f64::NEG_INFINITY };
            // Near convergence energy differences drown in round-off: a step that leaves E
            // unchanged to round-off and lowers the gradient norm is taken too.
            let roundoff_ok = et.total.is_finite() && actual.abs() <= super::ENERGY_ROUNDOFF * e.total.abs() && norm(&g_trial) < gn;
            if ratio < 0.25 {
                radius = 0.25 * step.norm_p;
            } else if ratio > 0.75 && step.end == CgEnd::Boundary {
                radius *= 2.0;
            }
            if ratio > tr.accept || roundoff_ok {
                break Some((et, step, predicted));
            }
            if !(radius > 1e-15 * (1.0 + norm(&q))) {
                break None;
            }
        };
        let Some((et, step, predicted)) = accepted else {
            return Err(MinimizeError::LineSearch {
                iteration,
                gradient_norm: gn,
                state: Box::new(partial(q, e, gn, iteration, start, history)),
            });
        };
        last_change = et.total - e.total;
        std::mem::swap(&mut q, &mut trial);
        std::mem::swap(&mut g, &mut g_trial);
        e = et;
        history.push(IterationRecord { iteration, energy: e.total, gradient_norm: norm(&g), step: step.norm_p, shift, exact: true });
        if step.end == CgEnd::Converged && predicted < tr.roundoff * e.total.abs() {
            at_roundoff = true;
        }
    }
    let gn = norm(&g);
    let state = Box::new(partial(q, e, gn, iterations_done, start, history));
    Err(if iterations_done < settings.max_iterations {
        MinimizeError::TimeLimit { seconds: settings.time_limit, gradient_norm: gn, state }
    } else {
        MinimizeError::MaxIterations { iterations: iterations_done, gradient_norm: gn, state }
    })
}
