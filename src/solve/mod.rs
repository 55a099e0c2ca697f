//! Equilibria (MODEL.md §5): minimisers with a common settings / outcome / error trio.
//! Newton (the default, certified by LDLᵀ inertia) and the baselines nonlinear CG and L-BFGS.

pub mod cg;
pub mod lbfgs;
pub mod ldlt;
pub mod linesearch;
pub mod newton;
pub mod ordering;
pub(crate) mod sparse;
pub mod trust;

use crate::energy::Energies;

/// Which minimiser.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    Newton,
    /// Trust-region Newton (truncated CG preconditioned by the projected Hessian).
    Trust,
    Cg,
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

/// Settings common to all minimisers.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct SolveSettings {
    /// Stop when the reduced gradient norm, in units of κ/X, is below this.
    pub tolerance: f64,
    pub max_iterations: usize,
    /// Threads for the linear algebra (assembly uses rayon's pool).
    pub threads: usize,
    /// Print one line per iteration on stderr.
    pub progress: bool,
    /// Wall-clock limit in seconds (0 = none).
    pub time_limit: f64,
}

impl Default for SolveSettings {
    fn default() -> Self {
        SolveSettings { tolerance: 1e-7, max_iterations: 500, threads: rayon::current_num_threads(), progress: false, time_limit: 0.0 }
    }
}

impl SolveSettings {
    pub fn par(&self) -> faer::Par {
        if self.threads <= 1 { faer::Par::Seq } else { faer::Par::rayon(self.threads) }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    Converged,
    /// Gradient small but the Hessian has a negative eigenvalue and no descent was found.
    Saddle,
    NotConverged,
}

#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct IterationRecord {
    pub iteration: usize,
    pub energy: f64,
    pub gradient_norm: f64,
    pub step: f64,
    pub shift: f64,
    pub exact: bool,
}

/// The outcome of a minimisation.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Minimized {
    #[serde(skip)]
    pub q: Vec<f64>,
    pub energies: Energies,
    pub gradient_norm: f64,
    pub iterations: usize,
    /// Energy change of the last step.
    pub last_energy_change: f64,
    /// Certified: no negative Hessian eigenvalue (LDLᵀ inertia). Only Newton certifies; the
    /// baselines report false unless certified afterwards.
    pub stable: bool,
    pub negative_eigenvalues: usize,
    pub reason: StopReason,
    pub seconds: f64,
    #[serde(skip)]
    pub history: Vec<IterationRecord>,
}

#[derive(Debug)]
pub enum MinimizeError {
    /// The energy is NaN or infinite at the state reached at this iteration.
    NonFinite {
        iteration: usize,
        energies: Energies,
    },
    MaxIterations {
        iterations: usize,
        gradient_norm: f64,
        state: Box<Minimized>,
    },
    LineSearch {
        iteration: usize,
        gradient_norm: f64,
        state: Box<Minimized>,
    },
    Linear(String),
}

impl MinimizeError {
    /// The last state reached, when there is one worth writing.
    pub fn last_state(&self) -> Option<&Minimized> {
        match self {
            MinimizeError::MaxIterations { state, .. } | MinimizeError::LineSearch { state, .. } => Some(state),
            _ => None,
        }
    }
}

impl std::fmt::Display for MinimizeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MinimizeError::NonFinite { iteration, energies } => {
                write!(f, "the energy is not finite at iteration {iteration} ({energies:?})")
            }
            MinimizeError::MaxIterations { iterations, gradient_norm, .. } => {
                write!(f, "did not converge in {iterations} iterations (gradient norm {gradient_norm:.3e})")
            }
            MinimizeError::LineSearch { iteration, gradient_norm, .. } => {
                write!(f, "line search failed at iteration {iteration} (gradient norm {gradient_norm:.3e})")
            }
            MinimizeError::Linear(m) => write!(f, "linear algebra failed: {m}"),
        }
    }
}
impl std::error::Error for MinimizeError {}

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
