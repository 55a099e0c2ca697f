//! Equilibria (docs/model.md §5): minimisers with a common settings / outcome / error trio.
//! Newton (the default, certified by LDLᵀ inertia) and the baselines nonlinear CG and L-BFGS.

pub mod cg;
pub mod lbfgs;
pub mod ldlt;
pub mod linesearch;
pub mod newton;
pub mod ordering;
pub mod relax;
pub(crate) mod sparse;
pub(crate) mod supernodal;
pub mod trust;

use crate::energy::Energies;

/// Which minimiser.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Certified line-search Newton (projected, then exact Hessian; LDLᵀ inertia certificate).
    Newton,
    /// Trust-region Newton (truncated CG preconditioned by the projected Hessian).
    Trust,
    /// Nonlinear conjugate gradients (Polak–Ribière+, strong Wolfe): the paper's method.
    Cg,
    /// L-BFGS with a strong-Wolfe line search.
    Lbfgs,
}

impl std::str::FromStr for Method {
    type Err = crate::error::InputError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "newton" => Ok(Method::Newton),
            "trust" => Ok(Method::Trust),
            "cg" => Ok(Method::Cg),
            "lbfgs" => Ok(Method::Lbfgs),
            _ => Err(crate::error::InputError::new("method", format!("got '{s}', allowed: newton, trust, cg, lbfgs"))),
        }
    }
}

/// Newton's tangent: where the stretching term's geometric stiffness gets its stress
/// (docs/model.md §5).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Tangent {
    /// A membrane stress of its own per triangle, advanced by each step's linearised strain (the
    /// mixed, Hellinger–Reissner Newton of Magisano, Leonetti & Garcea, CMAME 2017), with a
    /// non-monotone line search in the exact phase: thin sheets take about half the iterations.
    #[default]
    Mixed,
    /// The iterate's own stress and the monotone line search (ridgesim ≤ 0.2.0).
    Displacement,
}

impl Tangent {
    /// What a record written before the option existed used.
    fn before_0_3() -> Tangent {
        Tangent::Displacement
    }
}

/// Settings common to all minimisers.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolveSettings {
    /// Stop when the reduced gradient norm, in units of κ/X, is below this.
    pub tolerance: f64,
    /// Iteration limit.
    pub max_iterations: usize,
    /// Threads for the linear algebra (assembly uses rayon's pool).
    pub threads: usize,
    /// Print one line per iteration on stderr.
    pub progress: bool,
    /// Wall-clock limit in seconds (0 = none).
    pub time_limit: f64,
    /// Newton's tangent (Newton only; absent in records written before 0.3.0:
    /// displacement, the tangent of then).
    #[serde(default = "Tangent::before_0_3")]
    pub tangent: Tangent,
}

impl Default for SolveSettings {
    fn default() -> Self {
        SolveSettings {
            tolerance: 1e-7,
            max_iterations: 500,
            threads: rayon::current_num_threads(),
            progress: false,
            time_limit: 0.0,
            tangent: Tangent::Mixed,
        }
    }
}

impl Minimized {
    /// A result: the minimiser converged and the state is a certified minimum (no negative
    /// Hessian eigenvalue). Anything else is a state, not a result.
    pub fn is_result(&self) -> bool {
        self.reason == StopReason::Converged && self.stable
    }
}

impl SolveSettings {
    /// faer's parallelism for these settings' thread count.
    pub fn par(&self) -> faer::Par {
        if self.threads <= 1 { faer::Par::Seq } else { faer::Par::rayon(self.threads) }
    }
}

/// Why a minimiser stopped with a state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The gradient met the tolerance (or the Newton decrement reached round-off).
    Converged,
    /// Gradient small but the Hessian has a negative eigenvalue and no descent was found.
    Saddle,
    /// Stopped short (iterations, time, or a failed line search).
    NotConverged,
}

/// One iteration of a minimiser (progress and history).
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct IterationRecord {
    /// Iteration number.
    pub iteration: usize,
    /// Total energy after the step, κ.
    pub energy: f64,
    /// Reduced gradient norm after the step, κ/X.
    pub gradient_norm: f64,
    /// Step length taken (line search α, or the trust step's P-norm).
    pub step: f64,
    /// Diagonal shift of the Hessian factorised.
    pub shift: f64,
    /// Whether the exact (not the projected) Hessian was used.
    pub exact: bool,
}

/// The outcome of a minimisation.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Minimized {
    #[serde(skip)]
    /// The state: reduced coordinates.
    pub q: Vec<f64>,
    /// Its energy terms, κ.
    pub energies: Energies,
    /// Reduced gradient norm, κ/X.
    pub gradient_norm: f64,
    /// Iterations taken (over every continuation stage).
    pub iterations: usize,
    /// Energy change of the last step.
    pub last_energy_change: f64,
    /// Certified: no negative Hessian eigenvalue (LDLᵀ inertia). Only Newton certifies; the
    /// baselines report false unless certified afterwards.
    pub stable: bool,
    /// Negative eigenvalues of the exact Hessian found by the certificate.
    pub negative_eigenvalues: usize,
    /// Why the minimiser stopped.
    pub reason: StopReason,
    /// Wall time, seconds.
    pub seconds: f64,
    #[serde(skip)]
    /// Per-iteration record.
    pub history: Vec<IterationRecord>,
}

/// Why a minimisation gave no result. The variants that stop short carry the last state reached
/// (see [`MinimizeError::last_state`]), so a caller can write it (marked unconverged) or continue.
#[derive(Debug, thiserror::Error)]
pub enum MinimizeError {
    /// The energy is NaN or infinite at the state reached at this iteration.
    #[error("the energy is not finite at iteration {iteration} ({energies:?})")]
    NonFinite {
        /// The iteration.
        iteration: usize,
        /// The energies there.
        energies: Energies,
    },
    /// The iteration limit was reached before the tolerance.
    #[error("did not converge in {iterations} iterations (gradient norm {gradient_norm:.3e})")]
    MaxIterations {
        /// Iterations done (over every continuation stage).
        iterations: usize,
        /// Reduced gradient norm at the last state, κ/X.
        gradient_norm: f64,
        /// The last state.
        state: Box<Minimized>,
    },
    /// The wall-clock limit ([`SolveSettings::time_limit`]) was reached before the tolerance.
    #[error("stopped at the time limit of {seconds} s (gradient norm {gradient_norm:.3e})")]
    TimeLimit {
        /// The limit, seconds.
        seconds: f64,
        /// Reduced gradient norm at the last state, κ/X.
        gradient_norm: f64,
        /// The last state.
        state: Box<Minimized>,
    },
    /// No acceptable step along a descent direction.
    #[error("line search failed at iteration {iteration} (gradient norm {gradient_norm:.3e})")]
    LineSearch {
        /// The iteration.
        iteration: usize,
        /// Reduced gradient norm there, κ/X.
        gradient_norm: f64,
        /// The state reached.
        state: Box<Minimized>,
    },
    /// A factorisation or linear solve failed.
    #[error("linear algebra failed: {0}")]
    Linear(String),
}

impl MinimizeError {
    /// The last state reached, when there is one worth writing.
    pub fn last_state(&self) -> Option<&Minimized> {
        match self {
            MinimizeError::MaxIterations { state, .. }
            | MinimizeError::TimeLimit { state, .. }
            | MinimizeError::LineSearch { state, .. } => Some(state),
            _ => None,
        }
    }

    /// Add the iterations and time of earlier stages (continuation) to the carried state.
    pub(crate) fn add_stage(&mut self, iterations: usize, seconds: f64) {
        match self {
            MinimizeError::MaxIterations { state, iterations: total, .. } => {
                *total += iterations;
                state.iterations += iterations;
                state.seconds += seconds;
            }
            MinimizeError::TimeLimit { state, .. } | MinimizeError::LineSearch { state, .. } => {
                state.iterations += iterations;
                state.seconds += seconds;
            }
            _ => {}
        }
    }
}

/// Relative resolution of the energy: changes below `ENERGY_ROUNDOFF · |E|` are round-off.
/// Thin sheets are λ⁻² stiffer in-plane than in bending, so E is a sum of large stretching and
/// bending parts and its differences drown in round-off well above machine ε. The solvers'
/// round-off tests are this constant or a stated multiple of it: energy changes at 1×, a Newton
/// decrement (computed more accurately than a difference) and a saddle escape at 0.1×, the
/// line searches' sufficient-decrease slack at 10×.
pub const ENERGY_ROUNDOFF: f64 = 1e-13;

pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
pub(crate) fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// Run the named minimiser with its default knobs.
pub fn baseline(model: &crate::energy::Model, q0: &[f64], settings: &SolveSettings, method: Method) -> Result<Minimized, MinimizeError> {
    match method {
        Method::Cg => cg::minimize(model, q0, settings),
        Method::Lbfgs => lbfgs::minimize(model, q0, settings, 10),
        Method::Newton => newton::minimize(model, q0, settings, &Default::default()),
        Method::Trust => trust::minimize(model, q0, settings, &Default::default()),
    }
}
