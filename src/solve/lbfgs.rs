//! L-BFGS as a baseline for the Newton solver (docs/model.md §5): the two-loop recursion over the
//! last `memory` pairs (s, y), initial inverse Hessian γI with γ = sᵀy/yᵀy of the newest pair,
//! strong Wolfe line search with c₂ = 0.9 starting from the unit step. A pair with too little
//! curvature (sᵀy ≤ ε yᵀy) is not stored; a direction that is not a descent direction, or a
//! failed line search, clears the memory and starts again along −γg.
//!
//! An iteration allocates nothing of its own; the memory is 2·m·n numbers allocated once. The
//! result is not certified (`stable` is false); the caller may certify it afterwards.

use super::linesearch::{self, WolfeSettings, Workspace, out_of_time, outcome};
use super::{IterationRecord, MinimizeError, Minimized, SolveSettings, StopReason, dot};
use crate::energy::Model;
use std::time::Instant;

/// L-BFGS-specific knobs (the common ones live in [`SolveSettings`]).
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct LbfgsSettings {
    /// Number of stored (s, y) pairs.
    pub memory: usize,
    /// The strong-Wolfe line search.
    pub line_search: WolfeSettings,
}

impl Default for LbfgsSettings {
    fn default() -> Self {
        LbfgsSettings { memory: 10, line_search: WolfeSettings::lbfgs() }
    }
}

/// Minimise from q0 keeping `memory` pairs (10 is the usual choice).
pub fn minimize(model: &Model, q0: &[f64], settings: &SolveSettings, memory: usize) -> Result<Minimized, MinimizeError> {
    minimize_with(model, q0, settings, &LbfgsSettings { memory, ..Default::default() })
}

/// The (s, y) pairs in a ring buffer, newest at `(head + count − 1) % m`.
struct Memory {
    n: usize,
    m: usize,
    s: Vec<f64>,
    y: Vec<f64>,
    rho: Vec<f64>,
    alpha: Vec<f64>,
    head: usize,
    count: usize,
    /// Initial inverse-Hessian scale γ.
    gamma: f64,
}

impl Memory {
    fn new(n: usize, m: usize, gamma: f64) -> Memory {
        Memory { n, m, s: vec![0.0; n * m], y: vec![0.0; n * m], rho: vec![0.0; m], alpha: vec![0.0; m], head: 0, count: 0, gamma }
    }

    fn slot(&self, k: usize) -> usize {
        (self.head + k) % self.m
    }

    /// Store s = q₁ − q₀, y = g₁ − g₀ if sᵀy > ε yᵀy; returns whether it was stored.
    fn push(&mut self, q0: &[f64], q1: &[f64], g0: &[f64], g1: &[f64]) -> bool {
        if self.m == 0 {
            return false;
        }
        let slot = if self.count < self.m { self.slot(self.count) } else { self.head };
        let n = self.n;
        let (s, y) = (&mut self.s[slot * n..(slot + 1) * n], &mut self.y[slot * n..(slot + 1) * n]);
        let (mut sy, mut yy) = (0.0, 0.0);
        for i in 0..n {
            s[i] = q1[i] - q0[i];
            y[i] = g1[i] - g0[i];
            sy += s[i] * y[i];
            yy += y[i] * y[i];
        }
        if !(sy > f64::EPSILON * yy) {
            return false;
        }
        self.rho[slot] = 1.0 / sy;
        self.gamma = sy / yy;
        if self.count < self.m {
            self.count += 1;
        } else {
            self.head = (self.head + 1) % self.m;
        }
        true
    }

    /// d = −H g by the two-loop recursion.
    fn direction(&mut self, g: &[f64], d: &mut [f64]) {
        let n = self.n;
        d.iter_mut().zip(g).for_each(|(d, g)| *d = -g);
        for k in (0..self.count).rev() {
            let j = self.slot(k);
            let a = self.rho[j] * dot(&self.s[j * n..(j + 1) * n], d);
            self.alpha[j] = a;
            d.iter_mut().zip(&self.y[j * n..(j + 1) * n]).for_each(|(d, y)| *d -= a * y);
        }
        d.iter_mut().for_each(|d| *d *= self.gamma);
        for k in 0..self.count {
            let j = self.slot(k);
            let b = self.rho[j] * dot(&self.y[j * n..(j + 1) * n], d);
            let c = self.alpha[j] - b;
            d.iter_mut().zip(&self.s[j * n..(j + 1) * n]).for_each(|(d, s)| *d += c * s);
        }
    }

    fn clear(&mut self) {
        self.head = 0;
        self.count = 0;
    }
}

/// Minimise from q0.
pub fn minimize_with(model: &Model, q0: &[f64], settings: &SolveSettings, lbfgs: &LbfgsSettings) -> Result<Minimized, MinimizeError> {
    let start = Instant::now();
    let n = model.n_dofs();
    let mut q = q0.to_vec();
    let mut g = vec![0.0; n];
    let mut e = model.energy_gradient(&q, &mut g);
    if !e.total.is_finite() {
        return Err(MinimizeError::NonFinite { iteration: 0, energies: e });
    }
    let mut gn = dot(&g, &g).sqrt();
    // Before any pair is stored, H = γI with γ a step of 1e-2 in the largest coordinate.
    let gamma0 = 1e-2 / g.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(1e-300);
    let mut memory = Memory::new(n, lbfgs.memory, gamma0);
    let mut d = vec![0.0; n];
    let mut ws = Workspace::new(n);
    let mut history = Vec::new();
    let mut last_change = f64::NAN;
    let mut evaluations = 1usize;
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
            eprintln!(
                "  lbfgs {iteration:7}  E = {:.12e}  |g| = {gn:.3e}  α = {alpha:.2e}  pairs {}  evaluations {evaluations}",
                e.total, memory.count
            );
        }
        let step = loop {
            memory.direction(&g, &mut d);
            let slope = dot(&g, &d);
            if !(slope < 0.0) && memory.count > 0 {
                memory.clear();
                continue;
            }
            let fresh = memory.count == 0;
            let r = if slope < 0.0 {
                linesearch::search(|x, grad| model.energy_gradient(x, grad), &q, e.total, &d, slope, 1.0, &lbfgs.line_search, &mut ws)
            } else {
                Err(linesearch::Failed { evaluations: 0 })
            };
            match r {
                Ok(s) => {
                    evaluations += s.evaluations;
                    break Some(s);
                }
                Err(f) => {
                    evaluations += f.evaluations;
                    if fresh {
                        break None;
                    }
                    memory.clear();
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
        memory.push(&q, &ws.q, &g, &ws.g);
        std::mem::swap(&mut q, &mut ws.q);
        std::mem::swap(&mut g, &mut ws.g);
        last_change = step.energies.total - e.total;
        e = step.energies;
        gn = dot(&g, &g).sqrt();
        history.push(IterationRecord { iteration, energy: e.total, gradient_norm: gn, step: step.alpha, shift: 0.0, exact: false });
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
