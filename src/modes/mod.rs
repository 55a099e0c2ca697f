//! Normal modes: the lowest eigenpairs of the reduced Hessian at an equilibrium (docs/model.md §8–9,
//! paper §4.3.1), the soft modes that lead to buckling.
//!
//! Two metrics:
//! * [`Metric::Plain`]: H v = K v in reduced coordinates (orthonormal per node, units of X), so
//!   K is the paper's spring constant K_δ in κ/X² as the paper computed it (it depends on the
//!   mesh: a mode spread over N nodes has K ~ 1/N of its continuum stiffness; [`ModeShape`]'s
//!   `amplitude` C gives the mesh-independent K/C², the K_δ of W = ½K_δC²);
//! * [`Metric::Mass`]: H v = ω M v with M the lumped material area a_n of each node on its dofs:
//!   mesh-independent eigenvalues ω in κ/X⁴, solved as the symmetric standard problem
//!   M^{-1/2} H M^{-1/2} y = ω y, v = M^{-1/2} y (so vᵀ M v = 1).
//!
//! Methods:
//! * [`EigenMethod::ShiftInvert`]: Krylov–Schur (faer's
//!   `partial_self_adjoint_eigen`, a thick-restart Lanczos) on (A − σI)⁻¹ applied by one sparse
//!   LDLᵀ solve; θ maps back to λ = σ + 1/θ, refined by a Rayleigh–Ritz step on A itself. σ is
//!   lowered until A − σI is positive definite (inertia of the factorisation), so the largest θ
//!   are exactly the lowest λ, for indefinite Hessians too. A second factorisation at τ just above
//!   the k-th eigenvalue certifies (Sylvester's law of inertia) that no eigenvalue below τ was
//!   missed. The factorisations use METIS's
//!   [`crate::solve::ordering::nested_dissection`] order of the Hessian's node graph (at 10⁵
//!   nodes 23% less fill than AMD and a factorisation 2.3× faster).
//! * [`EigenMethod::Block`] (default): the same shift-invert, certificate and Rayleigh–Ritz, with a block
//!   Lanczos (full reorthogonalisation, restarts from the wanted Ritz vectors, one final block
//!   inverse-iteration step) whose every step solves `count` right-hand sides at once, so the
//!   factor is read once per block. BENCHMARKS.md says where that pays.
//! * [`EigenMethod::Dense`]: dense eigendecompositions, for small meshes, to validate the sparse
//!   path: of A (the inertia) and of (A − σI)⁻¹ by dense Cholesky (the lowest modes to relative
//!   precision also for the graded mass metric, where Householder on A is good only to ~1e-4).
//! * [`EigenMethod::Lobpcg`]: the baseline without shift-invert — block LOBPCG (Knyazev 2001)
//!   on A with a Jacobi preconditioner, as a block Lanczos/LOBPCG code without a factorisation
//!   would do it (the paper's block Lanczos took days); stops at a wall-clock limit.

//!
//! Layout: this module holds the settings, the result, the error and the entry points;
//! `shift_invert`, `dense` and `lobpcg` the three methods, `linalg` their small dense linear
//! algebra, `shape` the mode-shape descriptors, `summary` the typed `modes` summary and
//! [`track`] the modes followed along the load path by overlap (`modes --track`).

mod dense;
mod linalg;
mod lobpcg;
mod shape;
mod shift_invert;
pub(crate) use shift_invert::block_lanczos;
mod summary;
pub mod track;

pub use shape::{ModeShape, mode_shape, node_normals};
pub use summary::{Certificate, ModeSolves, ModeSummary, ModeTimings, ModesSummary, mode_rows};

use crate::energy::{HessianKind, Model};
use crate::error::InputError;
use crate::solve::ldlt::LdltError;
use crate::solve::ordering::nested_dissection;
use faer::Par;
use faer::sparse::{SparseColMat, SparseColMatRef};
use std::time::Instant;

/// Which eigenproblem.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Metric {
    /// H v = K v in reduced coordinates: spring constants K in κ/X² (the paper's K_δ).
    Plain,
    /// H v = ω M v with the lumped material area on each node's dofs: ω in κ/X⁴.
    Mass,
}

impl std::str::FromStr for Metric {
    type Err = InputError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "plain" => Ok(Metric::Plain),
            "mass" => Ok(Metric::Mass),
            _ => Err(InputError::new("metric", format!("got '{s}', allowed: plain, mass"))),
        }
    }
}

impl Metric {
    /// The name as the CLI and the summaries spell it (`plain`, `mass`).
    pub fn name(&self) -> &'static str {
        match self {
            Metric::Plain => "plain",
            Metric::Mass => "mass",
        }
    }
    /// Units of the eigenvalues.
    pub fn units(&self) -> &'static str {
        match self {
            Metric::Plain => "kappa/X^2",
            Metric::Mass => "kappa/X^4",
        }
    }
}

/// How the eigenpairs are computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum EigenMethod {
    /// Shift-invert Krylov–Schur on the sparse LDLᵀ factorisation.
    #[serde(rename = "sparse")]
    #[value(name = "sparse")]
    ShiftInvert,
    /// Shift-invert block Lanczos on the same factorisation (default): each Krylov step solves a
    /// block of `count` right-hand sides at once, reading the factor once per block (1.4 … 1.85×
    /// faster than Krylov–Schur from 5e3 to 1e5 nodes, BENCHMARKS.md).
    Block,
    /// Dense symmetric eigendecomposition (small meshes only).
    Dense,
    /// Baseline without shift-invert: Jacobi-preconditioned block LOBPCG.
    Lobpcg,
}

impl EigenMethod {
    /// A human name of the method, for progress and summaries.
    pub fn description(&self) -> &'static str {
        match self {
            EigenMethod::ShiftInvert => "shift-invert Krylov–Schur",
            EigenMethod::Block => "shift-invert block Lanczos",
            EigenMethod::Dense => "dense",
            EigenMethod::Lobpcg => "LOBPCG",
        }
    }
}

impl std::str::FromStr for EigenMethod {
    type Err = InputError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "sparse" => Ok(EigenMethod::ShiftInvert),
            "block" => Ok(EigenMethod::Block),
            "dense" => Ok(EigenMethod::Dense),
            "lobpcg" => Ok(EigenMethod::Lobpcg),
            _ => Err(InputError::new("method", format!("got '{s}', allowed: sparse, block, dense, lobpcg"))),
        }
    }
}

/// Matrices smaller than this are handled with `Par::Seq` whatever `ModeSettings::threads` says.
pub const SEQUENTIAL_BELOW: usize = 3000;

/// Largest matrix the dense method accepts (an n×n f64 matrix plus its eigenvectors).
pub const MAX_DENSE_DOFS: usize = 6000;

/// Settings of [`lowest_modes`].
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct ModeSettings {
    /// How many of the lowest eigenpairs (k ≥ 1).
    pub count: usize,
    /// Which eigenproblem (plain or mass metric).
    pub metric: Metric,
    /// How the eigenpairs are computed.
    pub method: EigenMethod,
    /// First shift σ tried (shift-invert); None = 0. It is lowered until A − σI is positive
    /// definite, so the result is always the k lowest eigenpairs.
    pub shift: Option<f64>,
    /// Krylov–Schur tolerance on the residual of (A − σI)⁻¹, relative to its largest eigenvalue;
    /// LOBPCG tolerance on ‖Av − λv‖ relative to |λ| (or to 1e-12‖A‖ when λ ≈ 0).
    pub tolerance: f64,
    /// Krylov–Schur restarts.
    pub max_restarts: usize,
    /// Certify with the inertia of A − τI (τ just above λ_k) that no eigenvalue was missed.
    pub certify: bool,
    /// Threads for the linear algebra (1 = `Par::Seq`).
    pub threads: usize,
    /// Wall-clock limit in seconds of the LOBPCG baseline (0 = none).
    pub time_limit: f64,
    /// Iteration limit of the LOBPCG baseline.
    pub max_iterations: usize,
}

impl Default for ModeSettings {
    fn default() -> Self {
        ModeSettings {
            count: 8,
            metric: Metric::Plain,
            method: EigenMethod::Block,
            shift: None,
            tolerance: 1e-12,
            max_restarts: 1000,
            certify: true,
            threads: rayon::current_num_threads(),
            time_limit: 0.0,
            max_iterations: 1_000_000,
        }
    }
}

impl ModeSettings {
    /// faer's parallelism for `threads`.
    pub fn par(&self) -> Par {
        if self.threads <= 1 { Par::Seq } else { Par::rayon(self.threads) }
    }

    /// Check the settings, naming the offending option.
    pub fn validate(&self) -> Result<(), InputError> {
        if self.count == 0 {
            return Err(InputError::new("count", "got 0, must be ≥ 1"));
        }
        if let Some(s) = self.shift
            && !s.is_finite()
        {
            return Err(InputError::new("shift", format!("got {s}, must be finite")));
        }
        crate::error::positive("tolerance", self.tolerance)?;
        if !(self.time_limit.is_finite() && self.time_limit >= 0.0) {
            return Err(InputError::new("time-limit", format!("got {}, must be ≥ 0", self.time_limit)));
        }
        Ok(())
    }
}

/// The lowest eigenpairs, ascending.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Modes {
    /// The eigenproblem solved.
    pub metric: Metric,
    /// The method that solved it.
    pub method: EigenMethod,
    /// Eigenvalues, ascending (K in κ/X² or ω in κ/X⁴).
    pub eigenvalues: Vec<f64>,
    /// Eigenvectors in reduced coordinates: unit length (plain) or vᵀMv = 1 (mass); the
    /// largest-magnitude component is positive.
    #[serde(skip)]
    pub vectors: Vec<Vec<f64>>,
    /// ‖A y − λ y‖ of each pair in the standard form (A = H or M^{-1/2}HM^{-1/2}, ‖y‖ = 1).
    pub residuals: Vec<f64>,
    /// Upper bound on ‖A‖₂ (largest absolute row sum), the scale of the residuals.
    pub operator_norm: f64,
    /// Negative eigenvalues of the Hessian (inertia of its LDLᵀ factorisation at σ = 0);
    /// None where that factorisation broke down (an exactly singular pivot).
    pub negative_eigenvalues: Option<usize>,
    /// The shift σ used (A − σI positive definite).
    pub shift: f64,
    /// τ of the certificate and the number of eigenvalues below it by inertia (None when not
    /// certified or not shift-invert).
    pub certificate: Option<(f64, usize)>,
    /// Pairs that met the convergence criterion (LOBPCG may stop short of `count`).
    pub converged: usize,
    /// Operator applications: LDLᵀ solves (shift-invert) or sparse products (LOBPCG), per vector.
    pub applications: usize,
    /// LDLᵀ factorisations (shift search, inertia at 0, certificate).
    pub factorizations: usize,
    /// LOBPCG iterations or Krylov–Schur attempts.
    pub iterations: usize,
    /// Wall time of the whole computation, seconds.
    pub seconds: f64,
    /// Of which in factorisations.
    pub factor_seconds: f64,
    /// LOBPCG only: (seconds since its start, Ritz values) after every iteration, so that a
    /// benchmark can read off when the baseline reached a given accuracy.
    #[serde(skip)]
    pub history: Vec<(f64, Vec<f64>)>,
}

/// Why the normal modes could not be computed.
#[derive(Debug, Clone, thiserror::Error)]
pub enum ModeError {
    /// Bad settings: the count, shift, tolerance or time limit, or a dense problem too large.
    #[error(transparent)]
    Input(#[from] InputError),
    /// A sparse LDLᵀ analysis or factorisation failed.
    #[error("normal modes: {0}")]
    Linear(#[from] LdltError),
    /// The matrix is not square.
    #[error("normal modes: the matrix must be square, got {rows}×{cols}")]
    NotSquare {
        /// Rows of the matrix.
        rows: usize,
        /// Columns of the matrix.
        cols: usize,
    },
    /// The diagonal mass has the wrong length or is not positive and finite on every dof.
    #[error("normal modes: the mass must be positive and finite on every one of the {dofs} dofs")]
    Mass {
        /// Rows of the matrix.
        dofs: usize,
    },
    /// A dense symmetric eigendecomposition did not converge.
    #[error("normal modes: dense eigendecomposition: {0:?}")]
    DenseEigen(faer::linalg::evd::EvdError),
    /// The dense Cholesky factorisation of A − σI failed at every σ tried.
    #[error("normal modes: dense Cholesky of A − σI: {0}")]
    DenseCholesky(#[source] faer::linalg::solvers::LltError),
    /// No shift σ made the sparse A − σI positive definite.
    #[error("normal modes: no shift made A − σI positive definite")]
    NoPositiveShift,
    /// The Krylov space the wanted pairs need is as large as the matrix.
    #[error("normal modes: {want} eigenpairs need a Krylov space of {max_dim} vectors, more than n = {n} allows; use the dense method")]
    KrylovSpace {
        /// Eigenpairs wanted.
        want: usize,
        /// Krylov space size they need.
        max_dim: usize,
        /// Size of the matrix.
        n: usize,
    },
    /// The factorisation of the inertia certificate broke down at every τ tried.
    #[error("normal modes: the inertia certificate's factorisation broke down")]
    CertificateBreakdown,
    /// The inertia counts more eigenvalues below τ than the iteration found, after retries.
    #[error("normal modes: inertia says {below} eigenvalues lie below τ = {tau:e}, the iteration found {found}")]
    Missed {
        /// τ of the certificate.
        tau: f64,
        /// Eigenvalues below τ by inertia.
        below: usize,
        /// Eigenvalues below τ found.
        found: usize,
    },
    /// The Krylov–Schur iteration stopped before `wanted` pairs converged.
    #[error("normal modes: only {converged} of {wanted} eigenpairs converged; raise the restarts or loosen the tolerance")]
    NotConverged {
        /// Pairs converged.
        converged: usize,
        /// Pairs wanted.
        wanted: usize,
    },
}

impl ModeError {
    /// Bad settings are input errors; everything else is a failed computation.
    pub fn class(&self) -> crate::error::ErrorClass {
        match self {
            ModeError::Input(_) => crate::error::ErrorClass::Input,
            _ => crate::error::ErrorClass::Computation,
        }
    }
}

/// Lumped material area of each node repeated on its reduced dofs (the mass metric).
pub fn dof_mass(model: &Model) -> Vec<f64> {
    let sheet = &model.sheet();
    let mut m = vec![0.0; sheet.n_dofs];
    for i in 0..sheet.n_nodes() {
        for c in 0..sheet.dof_count[i] as usize {
            m[sheet.dof_offset[i] + c] = sheet.lumped_area[i];
        }
    }
    m
}

/// The matrix of the standard problem: H (plain) or M^{-1/2} H M^{-1/2} (mass), same pattern.
pub fn standard_matrix(h: SparseColMatRef<'_, usize, f64>, mass: Option<&[f64]>) -> SparseColMat<usize, f64> {
    let mut values = h.val().to_vec();
    if let Some(m) = mass {
        let d: Vec<f64> = m.iter().map(|a| 1.0 / a.sqrt()).collect();
        for j in 0..h.ncols() {
            let range = h.col_ptr()[j]..h.col_ptr()[j + 1];
            for k in range {
                values[k] *= d[h.row_idx()[k]] * d[j];
            }
        }
    }
    SparseColMat::new(h.symbolic().to_owned().expect("pattern copy"), values)
}

/// The k lowest eigenpairs of the exact Hessian of `model` at `q` (factorised in the
/// [`nested_dissection`] order, `crate::solve::ordering`).
pub fn lowest_modes(model: &Model, q: &[f64], settings: &ModeSettings) -> Result<Modes, ModeError> {
    let h = model.hessian(q, HessianKind::Exact);
    let mass = (settings.metric == Metric::Mass).then(|| dof_mass(model));
    let order = nested_dissection(model);
    lowest_modes_ordered(h.as_ref(), mass.as_deref(), order.as_deref(), settings)
}

/// The k lowest eigenpairs of a symmetric sparse matrix (both triangles stored, diagonal
/// present), in the plain metric (`mass = None`) or with a diagonal mass (`Some(m)`, m > 0);
/// factorised in AMD order.
pub fn lowest_modes_of(h: SparseColMatRef<'_, usize, f64>, mass: Option<&[f64]>, settings: &ModeSettings) -> Result<Modes, ModeError> {
    lowest_modes_ordered(h, mass, None, settings)
}

/// As [`lowest_modes_of`], with the elimination order of the sparse factorisations
/// (`order[k]` = the k-th dof eliminated; None = AMD).
pub fn lowest_modes_ordered(
    h: SparseColMatRef<'_, usize, f64>,
    mass: Option<&[f64]>,
    order: Option<&[usize]>,
    settings: &ModeSettings,
) -> Result<Modes, ModeError> {
    settings.validate().map_err(ModeError::Input)?;
    let n = h.nrows();
    if h.ncols() != n {
        return Err(ModeError::NotSquare { rows: n, cols: h.ncols() });
    }
    if let Some(m) = mass
        && (m.len() != n || m.iter().any(|a| !(a.is_finite() && *a > 0.0)))
    {
        return Err(ModeError::Mass { dofs: n });
    }
    if settings.count > n {
        return Err(ModeError::Input(InputError::new("count", format!("got {}, the matrix has only {n} rows", settings.count))));
    }
    // Parallel overhead dominates below a few thousand unknowns.
    let settings = &ModeSettings { threads: if n < SEQUENTIAL_BELOW { 1 } else { settings.threads }, ..*settings };
    let start = Instant::now();
    let a = standard_matrix(h, mass);
    let a = a.as_ref();
    let mut out = match settings.method {
        EigenMethod::Dense => dense::dense_modes(a, settings)?,
        EigenMethod::ShiftInvert | EigenMethod::Block if n <= shift_invert::krylov_max_dim(settings.count + 2) + 1 => {
            // Too small for a Krylov subspace: the dense problem is cheap and exact.
            let mut m = dense::dense_modes(a, settings)?;
            m.method = settings.method;
            m
        }
        EigenMethod::ShiftInvert | EigenMethod::Block => shift_invert::shift_invert(a, order, settings)?,
        EigenMethod::Lobpcg => lobpcg::lobpcg(a, order, settings)?,
    };
    out.metric = settings.metric;
    if let Some(m) = mass {
        for v in &mut out.vectors {
            for (x, a) in v.iter_mut().zip(m) {
                *x /= a.sqrt();
            }
        }
    }
    for v in &mut out.vectors {
        let big = v.iter().fold(0.0f64, |b, x| if x.abs() > b.abs() { *x } else { b });
        if big < 0.0 {
            v.iter_mut().for_each(|x| *x = -*x);
        }
    }
    out.seconds = start.elapsed().as_secs_f64();
    Ok(out)
}
