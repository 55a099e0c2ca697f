//! A whole relaxation of a ridge to its resting state (docs/model.md §5): the start, the
//! minimiser, and the continuation strategy as data. This is the library entry behind
//! `ridgesim relax`.
//!
//! ```no_run
//! use ridgesim::config::RidgeConfig;
//! use ridgesim::solve::relax::Relaxation;
//!
//! let ridge = RidgeConfig { lambda: 1e-3, ..Default::default() }.build()?;
//! let rest = Relaxation::default().run(&ridge)?;
//! assert!(rest.stable);
//! # Ok::<(), ridgesim::Error>(())
//! ```

use super::ldlt::LdltError;
use super::{Method, MinimizeError, Minimized, SolveSettings, StopReason};
use crate::config::{Ridge, RidgeConfig};
use crate::energy::HessianKind;
use serde::{Deserialize, Serialize};

/// Where a relaxation starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Start {
    /// The sharp fold with each flank displaced outward along its normal by 0.5 λ^{1/3}
    /// ([`Ridge::rest_guess`]): the rest state of docs/model.md §5.
    Outward,
    /// The plain sharp fold: for λ ≲ 4e-3 Newton finds the higher branch with the flanks
    /// displaced inward.
    Sharp,
    /// Relax from each and keep the lower certified minimum.
    Both,
}

impl std::str::FromStr for Start {
    type Err = crate::error::InputError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        <Start as clap::ValueEnum>::from_str(s, false)
            .map_err(|_| crate::error::InputError::new("start", format!("got '{s}', allowed: outward, sharp, both")))
    }
}

impl Start {
    /// The starting state on `ridge`: the outward guess ([`Ridge::rest_guess`]; also for `Both`,
    /// whose outward half it is) or the plain sharp fold.
    pub fn state(self, ridge: &Ridge) -> Vec<f64> {
        match self {
            Start::Sharp => vec![0.0; ridge.model.n_dofs()],
            Start::Outward | Start::Both => ridge.rest_guess(),
        }
    }
}

/// Thickness continuation: below `below`, relax the same ridge at λ·`step` first (recursively)
/// and start from that state, interpolated.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ThicknessContinuation {
    /// Used for λ below this.
    pub below: f64,
    /// Ratio of successive thicknesses (> 1).
    pub step: f64,
    /// Secant predictor: a stage with two thicker stages before it starts from the last one's
    /// minimum q₁ moved on by this fraction of the step from the one before, q₁ + w (q₁ − q₀)
    /// (both interpolated onto the stage's mesh). 0 = plain q₁ (absent in records written before
    /// it existed: 0, the strategy of then).
    #[serde(default)]
    pub secant: f64,
}

/// How a relaxation reaches the target mesh and thickness. From the start guess alone, Newton
/// crawls along the soft flank modes of thin sheets for hundreds of iterations and can land on
/// a higher metastable state; both continuations start it close to the minimum instead.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Continuation {
    /// Mesh continuation: at a resolution above this, relax first on the mesh of half the
    /// resolution and finish from the interpolated state (cheap factorisations first).
    pub mesh_above: Option<u32>,
    /// Thickness continuation (takes precedence over mesh continuation where both apply).
    pub thickness: Option<ThicknessContinuation>,
    /// The mesh each thicker stage of the thickness continuation is relaxed on (absent in
    /// records written before it existed: [`StageMesh::Target`], the strategy of then).
    #[serde(default)]
    pub stage_mesh: StageMesh,
    /// Where thickness continuation applies and the target's resolution is above this: run the
    /// whole thickness chain, the target λ included, on this resolution, then finish on the
    /// target mesh from its interpolated minimum (mesh continuation at the target λ). None: the
    /// chain's stages use `stage_mesh` and the target λ is relaxed on the target mesh only
    /// (absent in records written before it existed: None, the strategy of then).
    #[serde(default)]
    pub chain_resolution: Option<u32>,
}

/// The mesh of a thicker stage of the thickness continuation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum StageMesh {
    /// The target's resolution (graded for the stage's λ).
    #[default]
    Target,
    /// The stage's own default resolution, [`crate::default_resolution`] of its λ, at most the
    /// target's: a thicker sheet needs fewer nodes, so its factorisations are cheaper.
    Default,
    /// One resolution less than the next thinner stage (at least 1).
    #[value(name = "step-down")]
    StepDown,
}

impl StageMesh {
    /// The resolution of the stage at λ `lambda` above a stage of resolution `thinner`.
    pub fn resolution(self, lambda: f64, thinner: u32) -> u32 {
        match self {
            StageMesh::Target => thinner,
            StageMesh::Default => crate::default_resolution(lambda).min(thinner),
            StageMesh::StepDown => thinner.saturating_sub(1).max(1),
        }
    }
}

/// Below this λ the standard relaxation starts from a relaxed thicker sheet.
pub const LAMBDA_CONTINUATION_BELOW: f64 = 8e-6;
/// Ratio of successive thicknesses in that continuation.
pub const LAMBDA_STEP: f64 = 2.2;
/// Weight of the secant predictor between thickness stages ([`ThicknessContinuation::secant`]).
pub const STAGE_SECANT: f64 = 0.5;

impl Continuation {
    /// No continuation: Newton from the start guess on the target mesh.
    pub const NONE: Continuation =
        Continuation { mesh_above: None, thickness: None, stage_mesh: StageMesh::Target, chain_resolution: None };
    /// The standard strategy: mesh continuation above resolution 2, thickness continuation
    /// below λ = 8e-6 in steps of 2.2 (so λ = 1e-6 goes 1.06e-5 → 4.84e-6 → 2.2e-6 → 1e-6), each
    /// stage after the second started by the secant predictor with weight ½.
    pub const STANDARD: Continuation = Continuation {
        mesh_above: Some(2),
        thickness: Some(ThicknessContinuation { below: LAMBDA_CONTINUATION_BELOW, step: LAMBDA_STEP, secant: STAGE_SECANT }),
        stage_mesh: StageMesh::Target,
        chain_resolution: None,
    };
}

impl Default for Continuation {
    fn default() -> Self {
        Continuation::STANDARD
    }
}

/// A relaxation: start, minimiser, its settings and the continuation strategy.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Relaxation {
    /// The minimiser.
    pub method: Method,
    /// Tolerance, iteration and time limits, threads.
    pub settings: SolveSettings,
    /// The starting state.
    pub start: Start,
    /// How the target mesh and thickness are reached (Newton and trust only: the baselines
    /// always start from the guess on the target mesh).
    pub continuation: Continuation,
}

impl Default for Relaxation {
    fn default() -> Self {
        Relaxation {
            method: Method::Newton,
            settings: SolveSettings::default(),
            start: Start::Outward,
            continuation: Continuation::STANDARD,
        }
    }
}

impl Relaxation {
    /// Relax `ridge` to a minimum. `Ok` means the minimiser stopped at a stationary point; whether
    /// it is a certified minimum is [`Minimized::stable`] (every method is certified by the
    /// inertia of the exact Hessian: Newton and trust as they go, CG and L-BFGS afterwards), and
    /// [`Minimized::is_result`] combines both. Iterations and time add up over every stage of
    /// the continuation, also in the state an error carries.
    pub fn run(&self, ridge: &Ridge) -> Result<Minimized, MinimizeError> {
        match self.start {
            Start::Outward => self.continued(ridge),
            Start::Sharp => self.from(ridge, &vec![0.0; ridge.model.n_dofs()]),
            Start::Both => {
                let a = self.continued(ridge)?;
                let b = self.from(ridge, &vec![0.0; ridge.model.n_dofs()])?;
                // The lower of the certified ones (a certified state beats an uncertified one).
                let (mut best, other) =
                    if (b.is_result(), -b.energies.total) > (a.is_result(), -a.energies.total) { (b, a) } else { (a, b) };
                best.iterations += other.iterations;
                best.seconds += other.seconds;
                Ok(best)
            }
        }
    }

    /// From the outward start, with the continuation strategy.
    fn continued(&self, ridge: &Ridge) -> Result<Minimized, MinimizeError> {
        let c = &ridge.config;
        let newton_like = matches!(self.method, Method::Newton | Method::Trust);
        let thickness = self.continuation.thickness.filter(|t| c.lambda < t.below);
        if newton_like
            && thickness.is_some()
            && let Some(chain) = self.continuation.chain_resolution.filter(|&r| r < c.resolution)
        {
            let coarse = build(RidgeConfig { resolution: chain, ..*c })?;
            return self.finish_from(ridge, &coarse, self.continued(&coarse));
        }
        if newton_like && thickness.is_some() {
            return self.thickness_chain(ridge).map(|(m, _)| m);
        }
        if newton_like && self.continuation.mesh_above.is_some_and(|m| c.resolution > m) {
            let coarse = build(RidgeConfig { resolution: (c.resolution / 2).max(1), ..*c })?;
            return self.finish_from(ridge, &coarse, self.from(&coarse, &coarse.rest_guess()));
        }
        self.from(ridge, &ridge.rest_guess())
    }

    /// The thickness continuation down to `ridge`'s λ: the minimum there, and the thicker stage
    /// it started from (its ridge and minimum, for the next stage's secant predictor).
    fn thickness_chain(&self, ridge: &Ridge) -> Result<(Minimized, Option<(Ridge, Vec<f64>)>), MinimizeError> {
        let c = &ridge.config;
        let Some(t) = self.continuation.thickness.filter(|t| c.lambda < t.below) else {
            return self.continued(ridge).map(|m| (m, None));
        };
        let lambda = c.lambda * t.step;
        let thick = build(RidgeConfig { lambda, resolution: self.continuation.stage_mesh.resolution(lambda, c.resolution), ..*c })?;
        let (first, before) = match self.thickness_chain(&thick) {
            Ok((m, before)) => (m, before),
            // A stage that stopped short still gives a start: its last state (no secant).
            Err(e) => match e.last_state() {
                Some(s) => (s.clone(), None),
                None => return Err(e),
            },
        };
        let mut q0 = ridge.interpolate_from(&thick, &first.q);
        // (`before` is consumed here: its ridge is not kept alive through this stage's solve.)
        if let Some((older, q_older)) = before.filter(|_| t.secant != 0.0) {
            // Along the chain the minimum moves smoothly with log λ (the ridge narrows and sags
            // as λ^{1/3}): step on along the last step. The full step (w = 1) overshoots at
            // λ = 1e-6 into a slow crawl; half a step keeps the minima (BENCHMARKS.md).
            let q_prev = ridge.interpolate_from(&older, &q_older);
            for (a, b) in q0.iter_mut().zip(&q_prev) {
                *a += t.secant * (*a - b);
            }
        }
        let m = self.after_stage(ridge, &q0, &first)?;
        Ok((m, Some((thick, first.q))))
    }

    /// Finish on `ridge` from a relaxation of `other` (same geometry, another mesh or thickness),
    /// interpolated. A first stage that stopped short still gives a good start: its last state
    /// is used. Iterations and time of both stages add up.
    pub fn finish_from(&self, ridge: &Ridge, other: &Ridge, first: Result<Minimized, MinimizeError>) -> Result<Minimized, MinimizeError> {
        let first = match first {
            Ok(f) => f,
            Err(e) => match e.last_state() {
                Some(s) => s.clone(),
                None => return Err(e),
            },
        };
        self.after_stage(ridge, &ridge.interpolate_from(other, &first.q), &first)
    }

    /// Relax `ridge` from `q0`, a start made from the earlier stage `first`, whose iterations and
    /// time are added to the result (or to the state an error carries).
    fn after_stage(&self, ridge: &Ridge, q0: &[f64], first: &Minimized) -> Result<Minimized, MinimizeError> {
        match self.from(ridge, q0) {
            Ok(mut m) => {
                m.iterations += first.iterations;
                m.seconds += first.seconds;
                Ok(m)
            }
            Err(mut e) => {
                e.add_stage(first.iterations, first.seconds);
                Err(e)
            }
        }
    }

    /// One minimisation from `q0` on `ridge`, certified.
    pub fn from(&self, ridge: &Ridge, q0: &[f64]) -> Result<Minimized, MinimizeError> {
        let m = match self.method {
            Method::Newton => super::newton::minimize(&ridge.model, q0, &self.settings, &Default::default()),
            Method::Trust => super::trust::minimize(&ridge.model, q0, &self.settings, &Default::default()),
            Method::Cg | Method::Lbfgs => super::baseline(&ridge.model, q0, &self.settings, self.method),
        }?;
        if matches!(self.method, Method::Cg | Method::Lbfgs) && m.reason == StopReason::Converged {
            return certify(ridge, m, self.settings.par());
        }
        Ok(m)
    }
}

fn build(config: RidgeConfig) -> Result<Ridge, MinimizeError> {
    config
        .build()
        .map_err(|e| MinimizeError::Linear(format!("continuation stage at λ = {:e}, resolution {}: {e}", config.lambda, config.resolution)))
}

/// Certify a state after the fact by the inertia of the exact Hessian: `stable` when no pivot
/// of its LDLᵀ factorisation is negative or zero.
pub fn certify(ridge: &Ridge, mut m: Minimized, par: faer::Par) -> Result<Minimized, MinimizeError> {
    let model = &ridge.model;
    let mut g = vec![0.0; model.n_dofs()];
    let mut h = vec![0.0; model.pattern().nnz()];
    model.energy_gradient_hessian(&m.q, &mut g, &mut h, HessianKind::Exact);
    let mut ldlt = crate::solve::ordering::analyse(model).map_err(|e| MinimizeError::Linear(e.to_string()))?;
    match ldlt.factorize(model.pattern().matrix_ref(&h), 0.0, par) {
        Ok(inertia) => {
            m.stable = inertia.negative == 0 && inertia.zero == 0;
            m.negative_eigenvalues = inertia.negative;
        }
        Err(LdltError::Breakdown(_)) => m.stable = false,
        Err(e) => return Err(MinimizeError::Linear(e.to_string())),
    }
    if !m.stable {
        m.reason = StopReason::Saddle;
    }
    Ok(m)
}
