//! The line search shared by the baselines (nonlinear CG and L-BFGS): a step satisfying the
//! strong Wolfe conditions, found by bracketing and zoom with safeguarded cubic interpolation
//! (Nocedal & Wright, Algorithms 3.5–3.6), with three additions for this problem:
//!
//! * a non-finite energy or slope at a trial step shrinks the step (it becomes the far end of
//!   the bracket, with no data to interpolate from);
//! * near convergence energy differences drown in round-off (the in-plane stiffness is λ⁻²
//!   times the bending one), so where the energy change is below `roundoff · |E|` the sufficient
//!   decrease is judged from the slopes instead (the approximate Wolfe condition of Hager &
//!   Zhang, exact for a quadratic: φ'(α) ≤ (2c₁ − 1) φ'(0)), and the interpolation uses the
//!   slopes only (a secant on φ');
//! * when the interval stops shrinking fast enough the next trial is the midpoint.
//!
//! If no strong Wolfe step is found within the evaluation budget but some trial gave
//! sufficient decrease, the best such step is returned with `wolfe: false`.

use super::{IterationRecord, Minimized, StopReason, dot};
use crate::energy::Energies;
use std::time::Instant;

/// Line-search constants.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct WolfeSettings {
    /// Sufficient decrease: φ(α) ≤ φ(0) + c₁ α φ'(0).
    pub c1: f64,
    /// Curvature: |φ'(α)| ≤ c₂ |φ'(0)|.
    pub c2: f64,
    /// Energy-gradient evaluations per search.
    pub max_evaluations: usize,
    /// Relative energy resolution: changes below `roundoff · |φ(0)|` are treated as round-off.
    pub roundoff: f64,
}

impl WolfeSettings {
    /// The constants for nonlinear CG (c₂ = 0.1: CG needs a fairly exact line minimum).
    pub fn cg() -> Self {
        WolfeSettings { c1: 1e-4, c2: 0.1, max_evaluations: 40, roundoff: 10.0 * super::ENERGY_ROUNDOFF }
    }
    /// The constants for L-BFGS (c₂ = 0.9: the unit step is usually accepted at once).
    pub fn lbfgs() -> Self {
        WolfeSettings { c2: 0.9, ..Self::cg() }
    }
}

/// Buffers of one search, allocated once per minimisation. After a successful search `q` and
/// `g` hold the accepted point and its gradient (swap them into the iterate).
pub struct Workspace {
    /// Trial coordinates.
    pub q: Vec<f64>,
    /// Gradient at the trial coordinates.
    pub g: Vec<f64>,
    q_lo: Vec<f64>,
    g_lo: Vec<f64>,
}

impl Workspace {
    /// Buffers for `n` coordinates.
    pub fn new(n: usize) -> Workspace {
        Workspace { q: vec![0.0; n], g: vec![0.0; n], q_lo: vec![0.0; n], g_lo: vec![0.0; n] }
    }
}

/// An accepted step.
#[derive(Clone, Copy, Debug)]
pub struct Accepted {
    /// Step length α.
    pub alpha: f64,
    /// Energies at q + αd.
    pub energies: Energies,
    /// φ'(α) = g(q + αd)ᵀd.
    pub slope: f64,
    /// Energy-gradient evaluations used.
    pub evaluations: usize,
    /// Both strong Wolfe conditions hold (false: only sufficient decrease, budget exhausted).
    pub wolfe: bool,
}

/// No step with sufficient decrease was found.
#[derive(Clone, Copy, Debug)]
pub struct Failed {
    /// Energy-gradient evaluations used.
    pub evaluations: usize,
}

#[derive(Clone, Copy, Debug)]
struct Point {
    alpha: f64,
    f: f64,
    df: f64,
    /// False for a trial whose energy or slope was not finite (no data to interpolate from).
    finite: bool,
}

/// Search along `d` from `q` (energy `f0`, slope `slope0 = g(q)ᵀd < 0`), first trial `alpha0`.
/// `eval(x, grad)` writes the gradient at x into `grad` and returns the energies there.
#[allow(clippy::too_many_arguments)]
pub fn search<F>(
    mut eval: F,
    q: &[f64],
    f0: f64,
    d: &[f64],
    slope0: f64,
    alpha0: f64,
    s: &WolfeSettings,
    ws: &mut Workspace,
) -> Result<Accepted, Failed>
where
    F: FnMut(&[f64], &mut [f64]) -> Energies,
{
    debug_assert!(slope0 < 0.0 && alpha0 > 0.0);
    let eps_f = s.roundoff * f0.abs();
    let curvature = s.c2 * slope0.abs();
    let mut lo = Point { alpha: 0.0, f: f0, df: slope0, finite: true };
    let mut lo_energies: Option<Energies> = None;
    let mut prev_lo = lo;
    let mut hi: Option<Point> = None;
    // Bracket widths of the last two trials (forces a bisection when they shrink too slowly).
    let mut widths = [f64::INFINITY; 2];
    let mut alpha = alpha0;
    let mut evaluations = 0;
    while evaluations < s.max_evaluations && alpha.is_finite() && alpha > 0.0 {
        for ((x, &q), &d) in ws.q.iter_mut().zip(q).zip(d) {
            *x = q + alpha * d;
        }
        let e = eval(&ws.q, &mut ws.g);
        evaluations += 1;
        let (f, df) = (e.total, dot(&ws.g, d));
        if !(f.is_finite() && df.is_finite()) {
            hi = Some(Point { alpha, f: f64::NAN, df: f64::NAN, finite: false });
        } else {
            let armijo = f <= f0 + s.c1 * alpha * slope0;
            let approximate = f <= f0 + eps_f && df <= (2.0 * s.c1 - 1.0) * slope0;
            let p = Point { alpha, f, df, finite: true };
            if !(armijo || approximate) || f > lo.f + eps_f {
                hi = Some(p);
            } else if df.abs() <= curvature {
                return Ok(Accepted { alpha, energies: e, slope: df, evaluations, wolfe: true });
            } else {
                match hi {
                    Some(h) if df * (h.alpha - alpha) >= 0.0 => hi = Some(lo),
                    None if df > 0.0 => hi = Some(lo),
                    _ => {}
                }
                prev_lo = lo;
                lo = p;
                lo_energies = Some(e);
                std::mem::swap(&mut ws.q, &mut ws.q_lo);
                std::mem::swap(&mut ws.g, &mut ws.g_lo);
            }
        }
        alpha = match hi {
            Some(h) => {
                let (a, b) = (lo.alpha.min(h.alpha), lo.alpha.max(h.alpha));
                let w = b - a;
                if w <= 4.0 * f64::EPSILON * b {
                    break;
                }
                let t = if !h.finite {
                    lo.alpha + 0.25 * (h.alpha - lo.alpha)
                } else if w > 0.66 * widths[0] {
                    0.5 * (a + b)
                } else {
                    interpolate(lo, h, eps_f).clamp(a + 0.1 * w, b - 0.1 * w)
                };
                widths = [widths[1], w];
                t
            }
            // Still descending steeply at lo: extrapolate (secant on φ', at least doubling).
            None => {
                let a = lo.alpha;
                let t = if lo.df > prev_lo.df { a - lo.df * (a - prev_lo.alpha) / (lo.df - prev_lo.df) } else { f64::INFINITY };
                if t.is_nan() { 4.0 * a } else { t.clamp(2.0 * a, 10.0 * a) }
            }
        };
    }
    match lo_energies {
        Some(energies) => {
            std::mem::swap(&mut ws.q, &mut ws.q_lo);
            std::mem::swap(&mut ws.g, &mut ws.g_lo);
            Ok(Accepted { alpha: lo.alpha, energies, slope: lo.df, evaluations, wolfe: false })
        }
        None => Err(Failed { evaluations }),
    }
}

/// The minimiser of the cubic through (a, φ_a, φ'_a), (b, φ_b, φ'_b); a secant on φ' where the
/// energy difference is at round-off level; the midpoint where neither is defined.
fn interpolate(a: Point, b: Point, eps_f: f64) -> f64 {
    let h = b.alpha - a.alpha;
    if (b.f - a.f).abs() > 100.0 * eps_f {
        let d1 = a.df + b.df - 3.0 * (a.f - b.f) / (a.alpha - b.alpha);
        let disc = d1 * d1 - a.df * b.df;
        if disc >= 0.0 {
            let d2 = h.signum() * disc.sqrt();
            let t = b.alpha - h * (b.df + d2 - d1) / (b.df - a.df + 2.0 * d2);
            if t.is_finite() {
                return t;
            }
        }
        // Quadratic through φ_a, φ'_a, φ_b.
        let curv = b.f - a.f - a.df * h;
        if curv > 0.0 {
            let t = a.alpha - a.df * h * h / (2.0 * curv);
            if t.is_finite() {
                return t;
            }
        }
    }
    if a.df * b.df < 0.0 {
        let t = a.alpha - a.df * h / (b.df - a.df);
        if t.is_finite() {
            return t;
        }
    }
    a.alpha + 0.5 * h
}

// ---------------------------------------------------------------------------------------------
// Bookkeeping shared by the baselines.

/// The outcome record of a baseline (never certified: `stable` is false).
#[allow(clippy::too_many_arguments)]
pub(crate) fn outcome(
    q: Vec<f64>,
    energies: Energies,
    gradient_norm: f64,
    iterations: usize,
    last_energy_change: f64,
    reason: StopReason,
    start: Instant,
    history: Vec<IterationRecord>,
) -> Minimized {
    Minimized {
        q,
        energies,
        gradient_norm,
        iterations,
        last_energy_change,
        stable: false,
        negative_eigenvalues: 0,
        reason,
        seconds: start.elapsed().as_secs_f64(),
        history,
    }
}

/// Whether the wall-clock limit (seconds, 0 = none) has passed.
pub(crate) fn out_of_time(start: Instant, limit: f64) -> bool {
    limit > 0.0 && start.elapsed().as_secs_f64() > limit
}
