//! Nonlinear conjugate gradients, the paper's method, as a baseline for the Newton solver
//! (docs/model.md §5): Polak–Ribière+ directions, β = max(0, gᵀ(g − g₋)/|g₋|²), restarted along −g
//! when the direction is not a descent direction and optionally every `restart_every`
//! iterations; strong Wolfe line search with c₂ = 0.1 whose first trial is the previous step
//! scaled by the ratio of the slopes, α₀ = α₋ · (g₋ᵀd₋)/(gᵀd).
//!
//! The problem is very ill-conditioned (in-plane stiffness λ⁻² times the bending one), so many
//! thousands of iterations are normal; an iteration allocates nothing of its own and costs
//! usually one or two energy-gradient evaluations. The result is not certified (`stable` is
//! false); the caller may certify it afterwards.

use super::linesearch::{self, WolfeSettings, Workspace, out_of_time, outcome};
use super::{IterationRecord, MinimizeError, Minimized, SolveSettings, StopReason, dot};
use crate::energy::Model;
use std::time::Instant;

/// CG-specific knobs (the common ones live in [`SolveSettings`]).
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct CgSettings {
    /// Restart along −g every this many iterations (0 = only when PR+ or descent asks for it).
    pub restart_every: usize,
    /// The strong-Wolfe line search.
    pub line_search: WolfeSettings,
}

impl Default for CgSettings {
    fn default() -> Self {
        CgSettings { restart_every: 0, line_search: WolfeSettings::cg() }
    }
}

/// Minimise from q0 with the default [`CgSettings`].
pub fn minimize(model: &Model, q0: &[f64], settings: &SolveSettings) -> Result<Minimized, MinimizeError> {
    minimize_with(model, q0, settings, &CgSettings::default())
}

/// Minimise from q0.
pub fn minimize_with(model: &Model, q0: &[f64], settings: &SolveSettings, cg: &CgSettings) -> Result<Minimized, MinimizeError> {
    let start = Instant::now();
    let n = model.n_dofs();
    let mut q = q0.to_vec();
    let mut g = vec![0.0; n];
    let mut e = model.energy_gradient(&q, &mut g);
    if !e.total.is_finite() {
        return Err(MinimizeError::NonFinite { iteration: 0, energies: e });
    }
    let mut d: Vec<f64> = g.iter().map(|x| -x).collect();
    let mut ws = Workspace::new(n);
    let mut history = Vec::new();
    let mut last_change = f64::NAN;
    let mut gg = dot(&g, &g);
    let mut gn = gg.sqrt();
    // First trial: a step of 1e-2 in the largest coordinate; later ones follow the last step.
    let mut alpha_prev = 1e-2 / g.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(1e-300);
    let mut slope_prev = -gg;
    let mut evaluations = 1usize;
    let mut since_restart = 0usize;
    for iteration in 0..settings.max_iterations {
        if gn < settings.tolerance {
            return Ok(outcome(q, e, gn, iteration, last_change, StopReason::Converged, start, history));
        }
        if out_of_time(start, settings.time_limit) {
            return Err(MinimizeError::MaxIterations {
                iterations: iteration,
                gradient_norm: gn,
                state: Box::new(outcome(q, e, gn, iteration, last_change, StopReason::NotConverged, start, history)),
            });
        }
        if settings.progress && iteration % 100 == 0 {
            let alpha = history.last().map_or(0.0, |r: &IterationRecord| r.step);
            eprintln!("  cg {iteration:7}  E = {:.12e}  |g| = {gn:.3e}  α = {alpha:.2e}  evaluations {evaluations}", e.total);
        }
        let mut slope = dot(&g, &d);
        let mut steepest = since_restart == 0;
        if !(slope < 0.0) {
            d.iter_mut().zip(&g).for_each(|(d, g)| *d = -g);
            slope = -gg;
            steepest = true;
        }
        let mut alpha0 = (alpha_prev * slope_prev / slope).min(1e3 * alpha_prev);
        // A failed search along a conjugate direction is retried once along −g.
        let step = loop {
            let r = linesearch::search(|x, grad| model.energy_gradient(x, grad), &q, e.total, &d, slope, alpha0, &cg.line_search, &mut ws);
            match r {
                Ok(s) => {
                    evaluations += s.evaluations;
                    break Some(s);
                }
                Err(f) => {
                    evaluations += f.evaluations;
                    if steepest {
                        break None;
                    }
                    d.iter_mut().zip(&g).for_each(|(d, g)| *d = -g);
                    alpha0 = (alpha_prev * slope_prev / -gg).min(1e3 * alpha_prev);
                    slope = -gg;
                    steepest = true;
                }
            }
        };
        let Some(step) = step else {
            return Err(MinimizeError::LineSearch {
                iteration,
                gradient_norm: gn,
                state: Box::new(outcome(q, e, gn, iteration, last_change, StopReason::NotConverged, start, history)),
            });
        };
        // β (Polak–Ribière+) from the new gradient (in ws.g) and the old one (in g).
        let gg_new = dot(&ws.g, &ws.g);
        let beta = ((gg_new - dot(&ws.g, &g)) / gg).max(0.0);
        std::mem::swap(&mut q, &mut ws.q);
        std::mem::swap(&mut g, &mut ws.g);
        last_change = step.energies.total - e.total;
        e = step.energies;
        gg = gg_new;
        gn = gg.sqrt();
        alpha_prev = step.alpha;
        slope_prev = slope;
        history.push(IterationRecord { iteration, energy: e.total, gradient_norm: gn, step: step.alpha, shift: 0.0, exact: false });
        since_restart += 1;
        let restart = beta == 0.0 || (cg.restart_every > 0 && since_restart >= cg.restart_every);
        if restart {
            since_restart = 0;
            d.iter_mut().zip(&g).for_each(|(d, g)| *d = -g);
        } else {
            d.iter_mut().zip(&g).for_each(|(d, g)| *d = beta * *d - g);
        }
    }
    let iterations = settings.max_iterations;
    if gn < settings.tolerance {
        return Ok(outcome(q, e, gn, iterations, last_change, StopReason::Converged, start, history));
    }
    Err(MinimizeError::MaxIterations {
        iterations,
        gradient_norm: gn,
        state: Box::new(outcome(q, e, gn, iterations, last_change, StopReason::NotConverged, start, history)),
    })
}
