//! Certified Newton minimiser on the reduced coordinates (docs/model.md §5).
//!
//! Phase 1, projected Newton: every element Hessian made positive semi-definite
//! ([`HessianKind::Projected`]), Armijo backtracking; robust from the sharp fold. Phase 2, once
//! the Newton decrement is small: the exact Hessian with a diagonal shift raised until LDLᵀ has
//! no negative pivot. By default ([`Tangent::Mixed`], docs/model.md §5) both phases build the
//! stretching geometric stiffness from a membrane stress of its own per triangle, advanced by
//! each step's linearised strain, and the exact phase's line search is non-monotone; the true
//! Hessian takes over for the last, quadratically converging steps. The sparse symbolic analysis
//! is done once. At the end the state is certified: gradient norm below tolerance AND the exact
//! Hessian's inertia has no negative eigenvalue. A saddle (e.g. a symmetric one reached from the
//! symmetric start) is left along its negative mode and the iteration goes on.

use super::ldlt::{Inertia, LdltError, SparseLdlt};
use super::{IterationRecord, MinimizeError, Minimized, SolveSettings, StopReason, Tangent, dot, norm};
use crate::energy::{Energies, HessianKind, Model};
use std::time::Instant;

/// Newton-specific knobs (the common ones live in [`SolveSettings`]).
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct NewtonSettings {
    /// Switch to the exact Hessian when the predicted decrease ½ gᵀH⁻¹g falls below this
    /// fraction of |E|.
    pub switch_decrement: f64,
    /// Armijo constant.
    pub armijo: f64,
    /// Largest diagonal shift of the exact Hessian, relative to its mean diagonal, before a
    /// projected step is taken instead.
    pub max_exact_shift: f64,
    /// With [`Tangent::Mixed`]: an exact-phase step passes Armijo's test against the highest
    /// energy of the last this many iterates (the non-monotone test of Grippo, Lampariello &
    /// Lucidi, SIAM J. Numer. Anal. 23 (1986) 707), so a mixed step may climb the membrane wall
    /// for a while; 1 = the plain monotone test.
    pub nonmonotone_window: usize,
    /// With [`Tangent::Mixed`]: Newton switches to the true Hessian once the Newton
    /// decrement is below this fraction of |E| (quadratic convergence and the certificate on
    /// the displacement Hessian).
    pub mixed_until: f64,
    /// With [`Tangent::Mixed`]: Newton also switches to the true Hessian after an unshifted
    /// exact step of full length that left the gradient norm below this fraction of its value
    /// before the step — the quadratic phase has begun, the next step is the last one or none,
    /// and the mixed tangent factorised there would only hand over to the true Hessian at the
    /// same state (one factorisation more per run).
    pub mixed_gradient_drop: f64,
    /// With [`Tangent::Mixed`] (relaxation; load paths keep the displacement Newton unchanged):
    /// the longest step, in units of the shifted Newton step, that a shifted exact step is
    /// extended to while the energy along it still falls (`extend_step`; docs/model.md §5);
    /// 1 = never extended.
    pub max_shifted_extension: f64,
    /// Begin in the exact phase instead of with projected steps until the decrement is small:
    /// for a start next to the minimum (a load path's predicted equilibrium).
    pub start_exact: bool,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        NewtonSettings {
            switch_decrement: 1e-3,
            armijo: 1e-4,
            max_exact_shift: 1e-3,
            nonmonotone_window: 20,
            mixed_until: 1e-10,
            mixed_gradient_drop: 1e-2,
            max_shifted_extension: 16.0,
            start_exact: false,
        }
    }
}

/// Mean absolute diagonal of a stored Hessian (scale for shifts).
pub(crate) fn diagonal_scale(model: &Model, values: &[f64]) -> f64 {
    let p = &model.pattern();
    let mut s = 0.0;
    for j in 0..p.n {
        for k in p.col_ptr[j]..p.col_ptr[j + 1] {
            if p.row_idx[k] == j {
                s += values[k].abs();
            }
        }
    }
    s / p.n.max(1) as f64
}

/// The smallest diagonal shift tried, relative to the mean absolute diagonal.
const SHIFT_FLOOR: f64 = 1e-10;

/// Where the exact phase's shift search starts, step after step (docs/model.md §5). After a
/// shifted step the next starts from a tenth of that shift (an unshifted try would almost surely
/// fail again); σ = 0 is tried again once a tenth is below the smallest shift tried at all
/// ([`SHIFT_FLOOR`] of the mean diagonal, which the in-plane stiffness dominates: the shifts
/// needed at λ = 1e-6 are 1e-10 … 1e-8 of it). Each failed try costs a whole factorisation, and
/// where the Hessian stays indefinite (the shifted crawl of the last thickness stage at λ = 1e-6,
/// twenty steps at one shift) every step tried and failed: so after a failed try the shift is
/// held for 1, 2, 4, … steps before the next try (BENCHMARKS.md, tenth session).
#[derive(Clone, Copy, Debug, Default)]
struct LaggedShift {
    /// Steps left to keep the shift without a try.
    hold: usize,
    /// Length of the last hold (doubled after each failed try, 0 after a successful one).
    backoff: usize,
}

/// One step's plan of [`LaggedShift`].
#[derive(Clone, Copy, Debug, PartialEq)]
struct ShiftPlan {
    /// The first shift to factorise with, raised tenfold until no pivot is negative; None: σ = 0
    /// first, then the floor.
    start: Option<f64>,
    /// The shift below the last one that this step tries (0: the unshifted matrix); None when
    /// nothing lower is tried.
    tried: Option<f64>,
}

impl LaggedShift {
    /// The plan for a step after one that used `shift` (0: unshifted), with the search's
    /// smallest shift `floor`.
    fn plan(&mut self, shift: f64, floor: f64) -> ShiftPlan {
        if shift <= 0.0 {
            *self = LaggedShift::default();
            return ShiftPlan { start: None, tried: None };
        }
        if self.hold > 0 {
            self.hold -= 1;
            return ShiftPlan { start: Some(shift), tried: None };
        }
        let lower = 0.1 * shift;
        if lower >= floor { ShiftPlan { start: Some(lower), tried: Some(lower) } } else { ShiftPlan { start: None, tried: Some(0.0) } }
    }

    /// After the step's factorisation succeeded with shift `used`.
    fn record(&mut self, plan: ShiftPlan, used: f64) {
        // (A tenth of a shift times ten need not round back to it: compare loosely.)
        if let Some(tried) = plan.tried {
            if used > 1.5 * tried {
                self.backoff = (2 * self.backoff).max(1);
                self.hold = self.backoff;
            } else {
                self.backoff = 0;
            }
        }
    }
}

/// Factorize H + σI with the smallest σ ∈ {0, σ₀, 10σ₀, …} (σ₀ = [`SHIFT_FLOOR`]·scale) that
/// gives no negative pivot, up to `max_shift`. None when even that fails. A failed try stops at
/// its first negative pivot ([`SparseLdlt::factorize_if_positive`]).
pub(crate) fn factorize_positive(
    ldlt: &mut SparseLdlt,
    model: &Model,
    values: &[f64],
    max_shift: f64,
    scale: f64,
    par: faer::Par,
) -> Result<Option<(f64, Inertia)>, MinimizeError> {
    match ldlt.factorize_if_positive(model.pattern().matrix_ref(values), 0.0, par) {
        Ok(Some(inertia)) => Ok(Some((0.0, inertia))),
        Ok(None) | Err(LdltError::Breakdown(_)) => factorize_shifted_from(ldlt, model, values, SHIFT_FLOOR * scale, max_shift, par),
        Err(e) => Err(MinimizeError::Linear(e.to_string())),
    }
}

/// Factorize H + σI with the smallest σ ∈ {σ₀, 10σ₀, …} (σ₀ > 0) that gives no negative pivot,
/// up to `max_shift`, without first trying σ = 0: once an exact step has needed a shift, the
/// next one almost always does too, and the unshifted try is a wasted factorisation.
pub(crate) fn factorize_shifted_from(
    ldlt: &mut SparseLdlt,
    model: &Model,
    values: &[f64],
    start_shift: f64,
    max_shift: f64,
    par: faer::Par,
) -> Result<Option<(f64, Inertia)>, MinimizeError> {
    let a = model.pattern().matrix_ref(values);
    let mut shift = start_shift;
    while shift <= max_shift && shift.is_finite() {
        match ldlt.factorize_if_positive(a, shift, par) {
            Ok(Some(inertia)) => return Ok(Some((shift, inertia))),
            Ok(None) | Err(LdltError::Breakdown(_)) => shift *= 10.0,
            Err(e) => return Err(MinimizeError::Linear(e.to_string())),
        }
    }
    Ok(None)
}

/// The most negative eigenvector of H, by inverse iteration on H + σI (σ makes it positive
/// definite, so (H + σI)⁻¹'s dominant eigenvector is H's lowest). Stops when the growth factor
/// ‖(H + σI)⁻¹v‖ has settled to 1e-10 (at most 60 solves).
pub(crate) fn lowest_mode(ldlt: &mut SparseLdlt, n: usize, par: faer::Par) -> Vec<f64> {
    let mut v: Vec<f64> = (0..n).map(|i| ((i as f64 + 1.0) * 0.754877666).sin()).collect();
    let l = norm(&v);
    v.iter_mut().for_each(|x| *x /= l);
    let mut previous = f64::NAN;
    for k in 0..60 {
        ldlt.solve_in_place(&mut v, par);
        let l = norm(&v);
        v.iter_mut().for_each(|x| *x /= l);
        if k >= 4 && (l - previous).abs() <= 1e-10 * l {
            break;
        }
        previous = l;
    }
    v
}

/// The energy along one search line q + αd, for [`extend_step`].
pub(crate) trait LineProbe {
    /// Evaluates the energy and its slope along the line, dE/dα = g(q + αd)ᵀd, at α (into a
    /// scratch state).
    fn probe(&mut self, alpha: f64) -> (f64, f64);
    /// Makes the state last probed the accepted one.
    fn keep(&mut self);
}

/// Extends an accepted step of full length along its line while the energy still falls: from the
/// slopes s₀ at α = 0 and s₁ at α = 1 (energy e₁), the zero of their secant, at most 4 times the
/// last α and `max_alpha` in all, kept if its energy is below the last kept one by more than
/// round-off; at most six probes. Returns the α kept (1: none).
///
/// Why (docs/model.md §5, BENCHMARKS.md): in the shifted crawl of the last thickness stage at
/// λ = 1e-6 (the true Hessian K, after the mixed tangent's hand-over, needs σ = 8.8e3) the step
/// d = −(K + σI)⁻¹g lies almost wholly along near-null directions of K — σ|d|² is 0.97 … 1.0 of
/// −gᵀd — so the shift alone sets the step's length, and the energy along d is still falling at
/// α = 1 at 0.97 … 0.99 of its starting slope; its minimum along the line lies at α ≈ 1.3 … 4.
pub(crate) fn extend_step(probe: &mut impl LineProbe, e1: f64, s0: f64, s1: f64, max_alpha: f64) -> f64 {
    let roundoff = super::ENERGY_ROUNDOFF * e1.abs();
    let (mut a_prev, mut s_prev) = (0.0, s0);
    let (mut a_cur, mut s_cur, mut e_cur) = (1.0, s1, e1);
    for _ in 0..6 {
        // Only while the slope is still negative and rising towards zero, so that the zero of the
        // secant lies ahead (at a line minimum, or past one, there is nothing to extend).
        if !(s_cur < 0.0 && s_prev < s_cur) {
            break;
        }
        let a_next = (a_cur + (a_cur - a_prev) * s_cur / (s_prev - s_cur)).min(4.0 * a_cur).min(max_alpha);
        if !(a_next > 1.05 * a_cur) {
            break;
        }
        let (e, s) = probe.probe(a_next);
        if !(e < e_cur - roundoff) {
            break;
        }
        probe.keep();
        (a_prev, s_prev) = (a_cur, s_cur);
        (a_cur, s_cur, e_cur) = (a_next, s, e);
    }
    a_cur
}

/// [`LineProbe`] of Newton's line search: probes into `scratch`, keeps by swapping it with the
/// accepted trial state.
struct NewtonLine<'a> {
    model: &'a Model,
    q: &'a [f64],
    d: &'a [f64],
    trial: &'a mut Vec<f64>,
    g_trial: &'a mut Vec<f64>,
    energies: &'a mut Energies,
    scratch: &'a mut Vec<f64>,
    g_scratch: &'a mut Vec<f64>,
    probed: Option<Energies>,
}

impl LineProbe for NewtonLine<'_> {
    fn probe(&mut self, alpha: f64) -> (f64, f64) {
        for ((x, &a), &b) in self.scratch.iter_mut().zip(self.q).zip(self.d) {
            *x = a + alpha * b;
        }
        let e = self.model.energy_gradient(self.scratch, self.g_scratch);
        self.probed = Some(e);
        if !e.total.is_finite() {
            return (f64::INFINITY, f64::NAN);
        }
        (e.total, dot(&self.g_scratch, self.d))
    }

    fn keep(&mut self) {
        if let Some(e) = self.probed.take() {
            std::mem::swap(self.trial, self.scratch);
            std::mem::swap(self.g_trial, self.g_scratch);
            *self.energies = e;
        }
    }
}

/// Outcome of the end-of-run check at a stationary point.
pub(crate) enum Certificate {
    /// The exact Hessian has no negative or zero pivot: a certified minimum.
    Minimum,
    /// A saddle, left along its lowest mode to this lower state.
    Escaped(Vec<f64>),
    /// A saddle (or a singular Hessian) with this many negative eigenvalues that no step along
    /// its lowest mode lowers.
    Saddle(usize),
}

/// Certify a stationary point by the inertia of the exact Hessian; at a saddle step off along
/// the lowest mode, to whichever side is lower. Overwrites g and h with the values at q.
pub(crate) fn certify_or_escape(
    model: &Model,
    q: &[f64],
    energy: f64,
    g: &mut [f64],
    h: &mut [f64],
    ldlt: &mut SparseLdlt,
    par: faer::Par,
) -> Result<Certificate, MinimizeError> {
    let n = q.len();
    model.energy_gradient_hessian(q, g, h, HessianKind::Exact);
    let a = model.pattern().matrix_ref(h);
    let inertia = match ldlt.factorize(a, 0.0, par) {
        Ok(i) => i,
        Err(LdltError::Breakdown(_)) => Inertia { negative: 0, zero: 1, positive: n - 1 },
        Err(err) => return Err(MinimizeError::Linear(err.to_string())),
    };
    if inertia.negative == 0 && inertia.zero == 0 {
        return Ok(Certificate::Minimum);
    }
    let scale = diagonal_scale(model, h);
    factorize_positive(ldlt, model, h, f64::INFINITY, scale, par)?
        .ok_or_else(|| MinimizeError::Linear("no diagonal shift made the Hessian positive definite".into()))?;
    let v = lowest_mode(ldlt, n, par);
    let mut step = 1e-2 * (n as f64).sqrt().recip().max(1e-4);
    for _ in 0..30 {
        let mut best: Option<(f64, Vec<f64>)> = None;
        for sign in [1.0, -1.0] {
            let cand: Vec<f64> = q.iter().zip(&v).map(|(a, b)| a + sign * step * b).collect();
            let ec = model.energies(&cand).total;
            if ec < energy - 0.1 * super::ENERGY_ROUNDOFF * energy.abs() && best.as_ref().is_none_or(|b| ec < b.0) {
                best = Some((ec, cand));
            }
        }
        if let Some((_, cand)) = best {
            return Ok(Certificate::Escaped(cand));
        }
        step *= 0.5;
    }
    Ok(Certificate::Saddle(inertia.negative))
}

/// What Newton keeps between solves on one model (the equilibria of a load path): the symbolic
/// analysis of the Hessian's pattern, done once, and — after a certified minimum — the exact
/// Hessian there with its unshifted LDLᵀ factorisation, which is positive definite, so the
/// lowest eigenvalue at that minimum costs only solves ([`Workspace::lowest_eigenvalue`]).
pub struct Workspace {
    ldlt: SparseLdlt,
    hessian: Vec<f64>,
    /// The minimum whose exact Hessian `hessian` and `ldlt` hold (None: they hold anything).
    factored_at: Option<Vec<f64>>,
}

impl Workspace {
    /// The symbolic analysis of `model`'s Hessian pattern.
    pub fn new(model: &Model) -> Result<Workspace, MinimizeError> {
        let ldlt = crate::solve::ordering::analyse(model).map_err(|e| MinimizeError::Linear(e.to_string()))?;
        Ok(Workspace { ldlt, hessian: vec![0.0; model.pattern().nnz()], factored_at: None })
    }

    /// Solve H(q) x = `rhs` in place, H(q) the exact Hessian at q, when it is positive definite
    /// (false, `rhs` spoilt, when it is not): with the factorisation the last solve left when q is
    /// the minimum it certified, otherwise with H(q) assembled and factorised here, and then kept
    /// for q (the model's load must be the one q was certified at). Load paths predict their
    /// next equilibrium with it (`load::LoadRun`).
    pub fn solve_exact_at(&mut self, model: &Model, q: &[f64], rhs: &mut [f64], par: faer::Par) -> Result<bool, MinimizeError> {
        if self.factored_at.as_deref() != Some(q) {
            self.factored_at = None;
            let mut g = vec![0.0; q.len()];
            model.energy_gradient_hessian(q, &mut g, &mut self.hessian, HessianKind::Exact);
            let a = model.pattern().matrix_ref(&self.hessian);
            match self.ldlt.factorize(a, 0.0, par) {
                Ok(i) if i.negative == 0 && i.zero == 0 => self.factored_at = Some(q.to_vec()),
                Ok(_) | Err(LdltError::Breakdown(_)) => return Ok(false),
                Err(err) => return Err(MinimizeError::Linear(err.to_string())),
            }
        }
        self.ldlt.solve_in_place(rhs, par);
        Ok(true)
    }

    /// Lowest eigenvalue of the exact Hessian at q, as [`lowest_eigenvalue_with`]; when q is the
    /// minimum the last solve certified, its factorisation (the same matrix, factorised the same
    /// way) is reused instead of assembling and factorising again.
    pub fn lowest_eigenvalue(&mut self, model: &Model, q: &[f64], par: faer::Par) -> Option<f64> {
        if self.factored_at.as_deref() != Some(q) {
            self.factored_at = None;
            return lowest_eigenvalue_with(&mut self.ldlt, model, q, par);
        }
        let n = model.n_dofs();
        // Lanczos on H⁻¹ (converges in tens of solves where inverse iteration may need 60, and
        // does not stall on a close second eigenvalue); inverse iteration where it cannot run.
        // To a Ritz residual of 1e-8 (the modes' default is 1e-12): the Rayleigh quotient below
        // is good to its square, and a load path computes this at every state (λ = 5.6e-4,
        // n = 8: 15 → 12 solves, the eigenvalue the same to 7e-13).
        let settings = crate::modes::ModeSettings { count: 1, tolerance: 1e-8, ..Default::default() };
        let v = match crate::modes::block_lanczos(&mut self.ldlt, n, 1, &settings, par) {
            Ok((y, _)) => y.col(0).iter().copied().collect(),
            Err(_) => lowest_mode(&mut self.ldlt, n, par),
        };
        let mut hv = vec![0.0; n];
        model.pattern().mul_vec(&self.hessian, &v, &mut hv);
        Some(dot(&v, &hv) / dot(&v, &v))
    }
}

/// Minimise from q0.
pub fn minimize(model: &Model, q0: &[f64], settings: &SolveSettings, newton: &NewtonSettings) -> Result<Minimized, MinimizeError> {
    minimize_in(&mut Workspace::new(model)?, model, q0, settings, newton)
}

/// [`minimize`] reusing `workspace` (its symbolic analysis; it is left holding the factorised
/// exact Hessian at the minimum when one is certified).
pub fn minimize_in(
    workspace: &mut Workspace,
    model: &Model,
    q0: &[f64],
    settings: &SolveSettings,
    newton: &NewtonSettings,
) -> Result<Minimized, MinimizeError> {
    let start = Instant::now();
    let n = model.n_dofs();
    let par = settings.par();
    let mut q = q0.to_vec();
    let mut g = vec![0.0; n];
    workspace.factored_at = None;
    let Workspace { ldlt, hessian: h, factored_at } = workspace;
    let mut e = model.energy_gradient(&q, &mut g);
    if !e.total.is_finite() {
        return Err(MinimizeError::NonFinite { iteration: 0, energies: e });
    }
    let mut exact = newton.start_exact;
    let mut shift = 0.0;
    let mut lagged_shift = LaggedShift::default();
    let mut history = Vec::new();
    let mut last_change = f64::NAN;
    let mut trial = vec![0.0; n];
    let mut g_trial = vec![0.0; n];
    // The step extension's probe state (`extend_step`), allocated at its first use.
    let (mut probe_q, mut probe_g) = (Vec::new(), Vec::new());
    // Thin sheets are λ⁻² stiffer in-plane than in bending, so the round-off floor of the gradient
    // norm grows like λ⁻²: a state whose exact Newton decrement is at round-off level of E is as
    // converged as arithmetic allows and is certified too (the gradient norm is still reported).
    let mut at_roundoff = false;
    // Wall time spent in assembly, factorisation and line search (reported with progress).
    let mut clock = [0.0f64; 3];
    let factorizations_before = ldlt.factorizations();
    let mut iterations_done = 0;
    // The mixed tangent's membrane stresses, one per triangle (None: the displacement Hessian,
    // also in the mixed Newton's last, quadratically converging steps).
    let mixed = settings.tangent == Tangent::Mixed;
    let mut stresses = mixed.then(|| model.stresses(&q));
    // Energies of the last iterates, for the mixed Newton's non-monotone test.
    let window = if mixed { newton.nonmonotone_window.max(1) } else { 1 };
    let mut recent = std::collections::VecDeque::from([e.total]);
    for iteration in 0..=settings.max_iterations {
        iterations_done = iteration;
        let gn = norm(&g);
        if settings.progress {
            let (last, alpha) =
                history.last().map_or(("start", 0.0), |r: &IterationRecord| (if r.exact { "exact" } else { "projected" }, r.step));
            eprintln!(
                "  newton {iteration:4}  E = {:.12e}  |g| = {gn:.3e}  last step {last} α = {alpha:.2e}  shift {shift:.1e}  [assembly {:.2} s, factor {:.2} s ({} ×), line search {:.2} s]",
                e.total,
                clock[0],
                clock[1],
                ldlt.factorizations() - factorizations_before,
                clock[2]
            );
        }
        if gn < settings.tolerance || at_roundoff {
            // At round-off the last factorisation was of the exact Hessian at this very q with
            // no shift and no negative or zero pivot: that is the certificate already (the same
            // matrix, factorised the same way), so it is not factorised a second time.
            // (`at_roundoff` is only set after a factorisation of the true Hessian, never of the
            // mixed tangent.)
            let certificate = if at_roundoff { Certificate::Minimum } else { certify_or_escape(model, &q, e.total, &mut g, h, ldlt, par)? };
            match certificate {
                Certificate::Minimum => {
                    // Both ways here leave h = the exact Hessian at q and ldlt its unshifted,
                    // positive definite factorisation.
                    *factored_at = Some(q.clone());
                    return Ok(Minimized {
                        q,
                        energies: e,
                        gradient_norm: gn,
                        iterations: iteration,
                        last_energy_change: last_change,
                        stable: true,
                        negative_eigenvalues: 0,
                        reason: StopReason::Converged,
                        seconds: start.elapsed().as_secs_f64(),
                        history,
                    });
                }
                Certificate::Escaped(next) => {
                    q = next;
                    e = model.energy_gradient(&q, &mut g);
                    stresses = mixed.then(|| model.stresses(&q));
                    exact = false;
                    at_roundoff = false;
                    continue;
                }
                Certificate::Saddle(negative) => {
                    return Ok(Minimized {
                        q,
                        energies: e,
                        gradient_norm: gn,
                        iterations: iteration,
                        last_energy_change: last_change,
                        stable: false,
                        negative_eigenvalues: negative,
                        reason: StopReason::Saddle,
                        seconds: start.elapsed().as_secs_f64(),
                        history,
                    });
                }
            }
        }
        // Out of iterations or time: checked after the convergence test, so a state that meets
        // the tolerance on the last allowed iteration is a result.
        if iteration == settings.max_iterations || super::linesearch::out_of_time(start, settings.time_limit) {
            break;
        }
        // Exact Newton where the exact Hessian, shifted by at most a small fraction of its
        // diagonal, is positive definite (this follows soft and negative curvature near a
        // threshold); otherwise, far from the basin, a projected-Newton step, always a descent.
        let mut used_shift = 0.0;
        let mut factored = false;
        if exact {
            let t = Instant::now();
            match &stresses {
                Some(s) => model.energy_gradient_hessian_mixed(&q, &mut g, h, HessianKind::Exact, s),
                None => model.energy_gradient_hessian(&q, &mut g, h, HessianKind::Exact),
            };
            let scale = diagonal_scale(model, h);
            let t1 = Instant::now();
            let plan = lagged_shift.plan(shift, SHIFT_FLOOR * scale);
            let found = match plan.start {
                Some(from) => factorize_shifted_from(ldlt, model, h, from, newton.max_exact_shift * scale, par)?,
                None => factorize_positive(ldlt, model, h, newton.max_exact_shift * scale, scale, par)?,
            };
            if let Some((s, _)) = found {
                lagged_shift.record(plan, s);
                used_shift = s;
                factored = true;
            }
            clock[0] += (t1 - t).as_secs_f64();
            clock[1] += t1.elapsed().as_secs_f64();
        }
        if !factored {
            let t = Instant::now();
            match &stresses {
                Some(s) => model.energy_gradient_hessian_mixed(&q, &mut g, h, HessianKind::Projected, s),
                None => model.energy_gradient_hessian(&q, &mut g, h, HessianKind::Projected),
            };
            let scale = diagonal_scale(model, h);
            let t1 = Instant::now();
            used_shift = factorize_positive(ldlt, model, h, f64::INFINITY, scale, par)?
                .ok_or_else(|| MinimizeError::Linear("no diagonal shift made the projected Hessian positive definite".into()))?
                .0;
            clock[0] += (t1 - t).as_secs_f64();
            clock[1] += t1.elapsed().as_secs_f64();
        }
        shift = used_shift;
        let step_exact = exact && factored;
        let t_search = Instant::now();
        let mut d: Vec<f64> = g.iter().map(|x| -x).collect();
        ldlt.solve_in_place(&mut d, par);
        let slope = dot(&g, &d);
        if step_exact && used_shift == 0.0 && -0.5 * slope < 0.1 * super::ENERGY_ROUNDOFF * e.total.abs() {
            if stresses.is_some() {
                // The mixed tangent's decrement is no measure of convergence: go on with the
                // true Hessian at this q (its decrement decides, and it is the certificate).
                stresses = None;
                continue;
            }
            at_roundoff = true;
            continue;
        }
        if !(slope < 0.0) {
            return Err(MinimizeError::Linear(format!("iteration {iteration}: not a descent direction (gᵀd = {slope:e})")));
        }
        // Backtracking Armijo; near convergence energy differences drown in round-off, so a
        // step that lowers the gradient norm is accepted too.
        let mut alpha = 1.0;
        let mut accepted = None;
        for _ in 0..60 {
            for i in 0..n {
                trial[i] = q[i] + alpha * d[i];
            }
            let et = model.energy_gradient(&trial, &mut g_trial);
            if !et.total.is_finite() {
                alpha *= 0.5;
                continue;
            }
            // Exact steps of the mixed Newton: against the highest of the recent energies.
            let reference = if step_exact { recent.iter().copied().fold(e.total, f64::max) } else { e.total };
            let armijo = et.total <= reference + newton.armijo * alpha * slope;
            let roundoff = (et.total - e.total).abs() <= super::ENERGY_ROUNDOFF * e.total.abs() && norm(&g_trial) < gn;
            if armijo || roundoff || noisy_armijo(e.total, et.total, alpha, slope, dot(&g_trial, &d), newton.armijo) {
                accepted = Some(et);
                break;
            }
            alpha *= 0.5;
        }
        let Some(mut et) = accepted else {
            return Err(MinimizeError::LineSearch {
                iteration,
                gradient_norm: gn,
                state: Box::new(partial(q, e, gn, iteration, start, history)),
            });
        };
        if mixed && step_exact && used_shift > 0.0 && alpha == 1.0 && newton.max_shifted_extension > 1.0 {
            // A shift-limited step (of the mixed tangent, or of the true Hessian after the hand-over):
            // extend it while the energy falls.
            let slope_at_one = dot(&g_trial, &d);
            let e_one = et.total;
            probe_q.resize(n, 0.0);
            probe_g.resize(n, 0.0);
            let mut line = NewtonLine {
                model,
                q: &q,
                d: &d,
                trial: &mut trial,
                g_trial: &mut g_trial,
                energies: &mut et,
                scratch: &mut probe_q,
                g_scratch: &mut probe_g,
                probed: None,
            };
            alpha = extend_step(&mut line, e_one, slope, slope_at_one, newton.max_shifted_extension);
        }
        clock[2] += t_search.elapsed().as_secs_f64();
        if let Some(s) = stresses.as_mut() {
            // The mixed Newton's stress step, scaled by the line search like the displacement
            // step: N ← N + α (S(ε(q) + Dε(q)[d]) − N). The stress of the linearised strain
            // carries none of the O(|d|²) strain of the straight step, which the iterate's own
            // stress would feed back into the next tangent (docs/model.md §5).
            let linearized = model.linearized_stresses(&q, &d);
            for (n, l) in s.iter_mut().zip(&linearized) {
                for i in 0..2 {
                    for j in 0..2 {
                        n[i][j] += alpha * (l[i][j] - n[i][j]);
                    }
                }
            }
        }
        last_change = et.total - e.total;
        std::mem::swap(&mut q, &mut trial);
        std::mem::swap(&mut g, &mut g_trial);
        e = et;
        let gn_after = norm(&g);
        history.push(IterationRecord { iteration, energy: e.total, gradient_norm: gn_after, step: alpha, shift, exact: step_exact });
        let decrement = -0.5 * slope;
        if !exact && decrement < newton.switch_decrement * e.total.abs().max(1e-300) && alpha == 1.0 {
            exact = true;
            shift = 0.0;
        }
        recent.push_back(e.total);
        if recent.len() > window {
            recent.pop_front();
        }
        let quadratic = step_exact && used_shift == 0.0 && alpha == 1.0 && gn_after < newton.mixed_gradient_drop * gn;
        if stresses.is_some() && (decrement < newton.mixed_until * e.total.abs() || quadratic) {
            // Close to the minimum: the true Hessian from here (quadratic convergence, and the
            // last factorisation is the certificate's matrix).
            stresses = None;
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

/// Hager–Zhang's approximate Armijo test, for energies at their arithmetic noise: when E(α) is
/// within `ENERGY_NOISE`·|E| of E(0), the decrease is judged by the trapezoid rule on the two
/// slopes, ½α(gᵀd + g(α)ᵀd) ≤ c α gᵀd, which the gradients resolve far below that noise
/// (Hager & Zhang, SIAM J. Optim. 16 (2005) 170, their approximate Wolfe condition). Thin sheets
/// need it: at λ = 5e-6 the energy of one state evaluates with a scatter of ≈ 7e-13 |E| (the
/// stretching sums strains of 1e-5 multiplied by λ⁻² = 4e10), so the last full Newton step, which
/// lowers the gradient a hundredfold while its decrease (≈ 2e-12) is below that scatter, failed
/// the plain test and the line search crawled to α ~ 1e-9 for several factorisations.
fn noisy_armijo(e0: f64, e: f64, alpha: f64, slope0: f64, slope: f64, armijo: f64) -> bool {
    e - e0 <= ENERGY_NOISE * e0.abs() && 0.5 * alpha * (slope0 + slope) <= armijo * alpha * slope0
}

/// Relative size of energy changes that [`noisy_armijo`] treats as possibly arithmetic noise
/// (ten times the scatter measured at λ = 5e-6, far below any physical difference reported).
const ENERGY_NOISE: f64 = 1e-11;

/// An unconverged state, for the errors that carry the last state reached.
pub(crate) fn partial(q: Vec<f64>, e: Energies, gn: f64, iterations: usize, start: Instant, history: Vec<IterationRecord>) -> Minimized {
    Minimized {
        q,
        energies: e,
        gradient_norm: gn,
        iterations,
        last_energy_change: f64::NAN,
        stable: false,
        negative_eigenvalues: 0,
        reason: StopReason::NotConverged,
        seconds: start.elapsed().as_secs_f64(),
        history,
    }
}

/// Lowest eigenvalue of the exact Hessian at q: factorise H + σI positive definite, inverse
/// iteration for the dominant eigenvector of (H + σI)⁻¹, then the Rayleigh quotient with H.
pub fn lowest_eigenvalue(model: &Model, q: &[f64], par: faer::Par) -> Option<f64> {
    let mut ldlt = crate::solve::ordering::analyse(model).ok()?;
    lowest_eigenvalue_with(&mut ldlt, model, q, par)
}

/// [`lowest_eigenvalue`] reusing a symbolic analysis of the model's pattern (load paths).
pub fn lowest_eigenvalue_with(ldlt: &mut SparseLdlt, model: &Model, q: &[f64], par: faer::Par) -> Option<f64> {
    let n = model.n_dofs();
    let mut g = vec![0.0; n];
    let mut h = vec![0.0; model.pattern().nnz()];
    model.energy_gradient_hessian(q, &mut g, &mut h, HessianKind::Exact);
    let scale = diagonal_scale(model, &h);
    factorize_positive(ldlt, model, &h, f64::INFINITY, scale, par).ok()??;
    let v = lowest_mode(ldlt, n, par);
    let mut hv = vec![0.0; n];
    model.pattern().mul_vec(&h, &v, &mut hv);
    Some(dot(&v, &hv) / dot(&v, &v))
}

#[cfg(test)]
mod tests {
    use super::{LaggedShift, noisy_armijo};

    /// The factorisations one step of the exact phase costs under `plan` when the Hessian needs
    /// a shift of at least `needed` (0: none), on the ladder {0, floor, 10 floor, …}; and the shift used.
    fn search(plan: super::ShiftPlan, needed: f64, floor: f64) -> (usize, f64) {
        let mut tries = 0;
        let mut shift = match plan.start {
            Some(s) => s,
            None => {
                tries += 1;
                if needed == 0.0 {
                    return (tries, 0.0);
                }
                floor
            }
        };
        loop {
            tries += 1;
            if shift >= needed * (1.0 - 1e-12) {
                return (tries, shift);
            }
            shift *= 10.0;
        }
    }

    #[test]
    fn a_held_shift_costs_about_one_factorisation_a_step_and_decays_once_the_hessian_is_positive() {
        let floor = 1.0;
        let mut schedule = LaggedShift::default();
        let mut shift = 0.0;
        // Twenty steps that need a shift of 1e3 (three rungs above the floor) …
        let mut crawl = 0;
        for _ in 0..20 {
            let plan = schedule.plan(shift, floor);
            let (tries, used) = search(plan, 1e3, floor);
            schedule.record(plan, used);
            crawl += tries;
            shift = used;
            assert!((used - 1e3).abs() < 1e-9, "the shift used is the smallest that works");
        }
        // Entering costs 5 (σ = 0, 1, 10, 100, 1000); trying a tenth lower every step would cost
        // 2 a step after that (43 in all); with the holds 1, 2, 4, 8 only four tries fail.
        assert!(crawl <= 5 + 19 + 4, "{crawl} factorisations for 20 steps");
        // … then the Hessian is positive definite: the shift decays to 0 within a hold and the
        // three rungs down.
        let mut back = None;
        for step in 0..20 {
            let plan = schedule.plan(shift, floor);
            let (_, used) = search(plan, 0.0, floor);
            schedule.record(plan, used);
            shift = used;
            if used == 0.0 {
                back = Some(step);
                break;
            }
        }
        let back = back.expect("the shift returns to 0");
        assert!(back <= 16 + 4, "back to σ = 0 after {back} steps");
        // A lower shift that works is taken at once and clears the backoff.
        let mut s = LaggedShift { hold: 0, backoff: 8 };
        let plan = s.plan(1e3, floor);
        assert_eq!(plan.tried, Some(100.0));
        s.record(plan, 100.0);
        assert_eq!((s.hold, s.backoff), (0, 0));
    }

    /// A line given by its energy function and slope, counting the probes and keeps.
    struct Line<E: Fn(f64) -> f64, S: Fn(f64) -> f64> {
        energy: E,
        slope: S,
        probes: Vec<f64>,
        kept: Option<f64>,
    }

    impl<E: Fn(f64) -> f64, S: Fn(f64) -> f64> super::LineProbe for Line<E, S> {
        fn probe(&mut self, alpha: f64) -> (f64, f64) {
            self.probes.push(alpha);
            ((self.energy)(alpha), (self.slope)(alpha))
        }
        fn keep(&mut self) {
            self.kept = self.probes.last().copied();
        }
    }

    fn line<E: Fn(f64) -> f64, S: Fn(f64) -> f64>(energy: E, slope: S) -> Line<E, S> {
        Line { energy, slope, probes: Vec::new(), kept: None }
    }

    #[test]
    fn a_step_is_extended_to_the_minimum_of_a_quadratic_line_and_not_beyond_the_cap() {
        // E(α) = 10 − α + α²/6: minimum at α = 3; the secant of the slopes lands on it at once.
        let (e, s) = (|a: f64| 10.0 - a + a * a / 6.0, |a: f64| -1.0 + a / 3.0);
        let mut l = line(e, s);
        let a = super::extend_step(&mut l, e(1.0), s(0.0), s(1.0), 16.0);
        assert!((a - 3.0).abs() < 1e-12, "{a}");
        assert_eq!(l.kept, Some(a));
        assert_eq!(l.probes.len(), 1, "the slope there is zero: no further probe");
        // The same line with the cap at 2: stops at 2, still a decrease.
        let mut l = line(e, s);
        let a = super::extend_step(&mut l, e(1.0), s(0.0), s(1.0), 2.0);
        assert_eq!(a, 2.0);
        assert!(e(2.0) < e(1.0));
        // A full Newton step on an exact quadratic (minimum at α = 1) is left alone, unprobed.
        let mut l = line(|a: f64| (a - 1.0).powi(2), |a: f64| 2.0 * (a - 1.0));
        assert_eq!(super::extend_step(&mut l, 0.0, -2.0, 0.0, 16.0), 1.0);
        assert!(l.probes.is_empty() && l.kept.is_none());
    }

    #[test]
    fn a_shift_limited_step_on_a_quartic_line_is_extended_within_four_times_and_kept_only_lower() {
        // The crawl's line (docs/model.md §5): E(α) = −α + 0.03 α⁴/4, slope −0.97 at α = 1 (the
        // measured 0.97 … 0.99 of the start), minimum at α = 33^{1/3} ≈ 3.2.
        let (e, s) = (|a: f64| -a + 0.0075 * a.powi(4), |a: f64| -1.0 + 0.03 * a.powi(3));
        let mut l = line(e, s);
        let a = super::extend_step(&mut l, e(1.0), s(0.0), s(1.0), 16.0);
        assert_eq!(a, 4.0, "the secant's 33 is cut to four times the step");
        assert!(e(a) < e(1.0) - 1.0, "{} against {}", e(a), e(1.0));
        assert!(s(a) > 0.0, "the minimum is bracketed: stop");
        // Where the energy rises at the probe (a wall beyond α = 1.5), nothing is kept.
        let wall = |a: f64| if a > 1.5 { 1e3 } else { -a };
        let mut l = line(wall, |_| -1.0 + 1e-3);
        assert_eq!(super::extend_step(&mut l, wall(1.0), -1.0, -1.0 + 1e-3, 16.0), 1.0);
        assert_eq!((l.probes.len(), l.kept), (1, None));
        // A non-finite probe (the line search's overflow) counts as a rise.
        let mut l = line(|_| f64::INFINITY, |_| f64::NAN);
        assert_eq!(super::extend_step(&mut l, -1.0, -1.0, -0.9, 16.0), 1.0);
        assert!(l.kept.is_none());
    }

    #[test]
    fn the_noisy_armijo_test_trusts_slopes_only_within_the_energy_noise() {
        // E rose by 1e-12 relative (noise), the slope went from −1 to −0.1: a descent by the slopes.
        assert!(noisy_armijo(46.0, 46.0 * (1.0 + 1e-12), 1.0, -1.0, -0.1, 1e-4));
        // Same energies, but the slope changed sign and grew: the trapezoid says the energy rose.
        assert!(!noisy_armijo(46.0, 46.0 * (1.0 + 1e-12), 1.0, -1.0, 1.5, 1e-4));
        // A rise of 1e-9 relative is no noise, whatever the slopes say.
        assert!(!noisy_armijo(46.0, 46.0 * (1.0 + 1e-9), 1.0, -1.0, -0.1, 1e-4));
        // A plain decrease within the noise band with consistent slopes passes too.
        assert!(noisy_armijo(46.0, 46.0 - 1e-12, 0.5, -2.0, -1.0, 1e-4));
    }
}
