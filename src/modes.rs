//! Normal modes: the lowest eigenpairs of the reduced Hessian at an equilibrium (MODEL.md §8–9,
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
//! * [`EigenMethod::ShiftInvert`] (default): Krylov–Schur (faer's
//!   `partial_self_adjoint_eigen`, a thick-restart Lanczos) on (A − σI)⁻¹ applied by one sparse
//!   LDLᵀ solve; θ maps back to λ = σ + 1/θ, refined by a Rayleigh–Ritz step on A itself. σ is
//!   lowered until A − σI is positive definite (inertia of the factorisation), so the largest θ
//!   are exactly the lowest λ, for indefinite Hessians too. A second factorisation at τ just above
//!   the k-th eigenvalue certifies (Sylvester's law of inertia) that no eigenvalue below τ was
//!   missed. The factorisations use a geometric [`nested_dissection`] order of the mesh (a third
//!   faster than AMD at 10⁵ nodes, same fill).
//! * [`EigenMethod::Dense`]: dense eigendecompositions, for small meshes, to validate the sparse
//!   path: of A (the inertia) and of (A − σI)⁻¹ by dense Cholesky (the lowest modes to relative
//!   precision also for the graded mass metric, where Householder on A is good only to ~1e-4).
//! * [`EigenMethod::Lobpcg`]: the baseline without shift-invert — block LOBPCG (Knyazev 2001)
//!   on A with a Jacobi preconditioner, as a block Lanczos/LOBPCG code without a factorisation
//!   would do it (the paper's block Lanczos took days); stops at a wall-clock limit.

use crate::energy::{HessianKind, Model};
use crate::solve::ldlt::{Inertia, LdltError, SparseLdlt};
use crate::vec3::{Vec3, add, dot, norm, normalize, scale};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::matmul::matmul;
use faer::matrix_free::LinOp;
use faer::matrix_free::eigen::{PartialEigenParams, partial_self_adjoint_eigen, partial_self_adjoint_eigen_scratch};
use faer::sparse::{SparseColMat, SparseColMatRef};
use faer::{Accum, Col, Mat, MatMut, MatRef, Par};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Which eigenproblem.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Metric {
    /// H v = K v in reduced coordinates: spring constants K in κ/X² (the paper's K_δ).
    Plain,
    /// H v = ω M v with the lumped material area on each node's dofs: ω in κ/X⁴.
    Mass,
}

impl std::str::FromStr for Metric {
    type Err = crate::error::InputError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "plain" => Ok(Metric::Plain),
            "mass" => Ok(Metric::Mass),
            _ => Err(crate::error::InputError::new("metric", format!("got '{s}', allowed: plain, mass"))),
        }
    }
}

impl Metric {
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EigenMethod {
    /// Shift-invert Krylov–Schur on the sparse LDLᵀ factorisation (default).
    #[serde(rename = "sparse")]
    ShiftInvert,
    /// Dense symmetric eigendecomposition (small meshes only).
    Dense,
    /// Baseline without shift-invert: Jacobi-preconditioned block LOBPCG.
    Lobpcg,
}

impl std::str::FromStr for EigenMethod {
    type Err = crate::error::InputError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "sparse" => Ok(EigenMethod::ShiftInvert),
            "dense" => Ok(EigenMethod::Dense),
            "lobpcg" => Ok(EigenMethod::Lobpcg),
            _ => Err(crate::error::InputError::new("method", format!("got '{s}', allowed: sparse, dense, lobpcg"))),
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
    pub metric: Metric,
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
            method: EigenMethod::ShiftInvert,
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
    pub fn par(&self) -> Par {
        if self.threads <= 1 { Par::Seq } else { Par::rayon(self.threads) }
    }

    pub fn validate(&self) -> Result<(), crate::error::InputError> {
        if self.count == 0 {
            return Err(crate::error::InputError::new("count", "got 0, must be ≥ 1"));
        }
        if let Some(s) = self.shift
            && !s.is_finite()
        {
            return Err(crate::error::InputError::new("shift", format!("got {s}, must be finite")));
        }
        crate::error::positive("tolerance", self.tolerance)?;
        if !(self.time_limit.is_finite() && self.time_limit >= 0.0) {
            return Err(crate::error::InputError::new("time-limit", format!("got {}, must be ≥ 0", self.time_limit)));
        }
        Ok(())
    }
}

/// The lowest eigenpairs, ascending.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Modes {
    pub metric: Metric,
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
    pub seconds: f64,
    /// Of which in factorisations.
    pub factor_seconds: f64,
    /// LOBPCG only: (seconds since its start, Ritz values) after every iteration, so that a
    /// benchmark can read off when the baseline reached a given accuracy.
    #[serde(skip)]
    pub history: Vec<(f64, Vec<f64>)>,
}

#[derive(Debug, Clone)]
pub enum ModeError {
    Input(crate::error::InputError),
    Linear(String),
    /// The Krylov–Schur iteration stopped before `wanted` pairs converged.
    NotConverged {
        converged: usize,
        wanted: usize,
    },
}

impl std::fmt::Display for ModeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ModeError::Input(e) => write!(f, "{e}"),
            ModeError::Linear(m) => write!(f, "normal modes: {m}"),
            ModeError::NotConverged { converged, wanted } => {
                write!(f, "normal modes: only {converged} of {wanted} eigenpairs converged; raise the restarts or loosen the tolerance")
            }
        }
    }
}
impl std::error::Error for ModeError {}

impl ModeError {
    /// Bad settings are input errors; everything else is a failed computation.
    pub fn class(&self) -> crate::error::ErrorClass {
        match self {
            ModeError::Input(_) => crate::error::ErrorClass::Input,
            _ => crate::error::ErrorClass::Computation,
        }
    }
}

impl From<LdltError> for ModeError {
    fn from(e: LdltError) -> Self {
        ModeError::Linear(e.to_string())
    }
}

/// Lumped material area of each node repeated on its reduced dofs (the mass metric).
pub fn dof_mass(model: &Model) -> Vec<f64> {
    let sheet = &model.sheet;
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
/// [`nested_dissection`] order of the mesh).
pub fn lowest_modes(model: &Model, q: &[f64], settings: &ModeSettings) -> Result<Modes, ModeError> {
    let h = model.hessian(q, HessianKind::Exact);
    let mass = (settings.metric == Metric::Mass).then(|| dof_mass(model));
    let order = nested_dissection(model);
    lowest_modes_ordered(h.as_ref(), mass.as_deref(), Some(&order), settings)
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
        return Err(ModeError::Linear(format!("matrix must be square, got {}x{}", n, h.ncols())));
    }
    if let Some(m) = mass
        && (m.len() != n || m.iter().any(|a| !(a.is_finite() && *a > 0.0)))
    {
        return Err(ModeError::Linear("the mass must be positive and finite on every dof".into()));
    }
    if settings.count > n {
        return Err(ModeError::Input(crate::error::InputError::new(
            "count",
            format!("got {}, the matrix has only {n} rows", settings.count),
        )));
    }
    // Parallel overhead dominates below a few thousand unknowns.
    let settings = &ModeSettings { threads: if n < SEQUENTIAL_BELOW { 1 } else { settings.threads }, ..*settings };
    let start = Instant::now();
    let a = standard_matrix(h, mass);
    let a = a.as_ref();
    let mut out = match settings.method {
        EigenMethod::Dense => dense_modes(a, settings)?,
        EigenMethod::ShiftInvert if n <= krylov_max_dim(settings.count + 2) + 1 => {
            // Too small for a Krylov subspace: the dense problem is cheap and exact.
            let mut m = dense_modes(a, settings)?;
            m.method = EigenMethod::ShiftInvert;
            m
        }
        EigenMethod::ShiftInvert => shift_invert(a, order, settings)?,
        EigenMethod::Lobpcg => lobpcg(a, order, settings)?,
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

/// Largest absolute row sum (≥ ‖A‖₂ for a symmetric matrix).
fn gershgorin(a: SparseColMatRef<'_, usize, f64>) -> f64 {
    // Symmetric: column sums equal row sums.
    (0..a.ncols()).map(|j| a.val_of_col(j).iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max)
}

fn diagonal(a: SparseColMatRef<'_, usize, f64>) -> Vec<f64> {
    (0..a.ncols())
        .map(|j| {
            let rows = a.row_idx_of_col_raw(j);
            rows.iter().position(|&i| i == j).map_or(0.0, |p| a.val_of_col(j)[p])
        })
        .collect()
}

/// y = A x for a CSC matrix that stores both triangles.
fn spmv(a: SparseColMatRef<'_, usize, f64>, x: &[f64], y: &mut [f64]) {
    y.iter_mut().for_each(|v| *v = 0.0);
    for (j, &xj) in x.iter().enumerate().take(a.ncols()) {
        if xj != 0.0 {
            for (&i, &v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j)) {
                y[i] += v * xj;
            }
        }
    }
}

fn col_slice(m: &Mat<f64>, j: usize) -> &[f64] {
    m.col(j).try_as_col_major().expect("contiguous column").as_slice()
}

/// Deterministic pseudo-random start vector (SplitMix64), uniform in [−1, 1).
fn start_vector(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s.wrapping_add(0x9E3779B97F4A7C15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        })
        .collect()
}

/// C = Aᵀ B.
fn tmul(a: MatRef<'_, f64>, b: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let mut c = Mat::zeros(a.ncols(), b.ncols());
    matmul(c.as_mut(), Accum::Replace, a.transpose(), b, 1.0, par);
    c
}

/// C = A B.
fn mul(a: MatRef<'_, f64>, b: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let mut c = Mat::zeros(a.nrows(), b.ncols());
    matmul(c.as_mut(), Accum::Replace, a, b, 1.0, par);
    c
}

/// A −= B C.
fn sub_mul(a: MatMut<'_, f64>, b: MatRef<'_, f64>, c: MatRef<'_, f64>, par: Par) {
    matmul(a, Accum::Add, b, c, -1.0, par);
}

/// Dense symmetric eigendecomposition, ascending, with explicit parallelism.
fn dense_eigen(a: MatRef<'_, f64>, par: Par) -> Result<(Vec<f64>, Mat<f64>), ModeError> {
    use faer::linalg::evd::{ComputeEigenvectors, self_adjoint_evd, self_adjoint_evd_scratch};
    let n = a.nrows();
    let mut s = Col::<f64>::zeros(n);
    let mut u = Mat::<f64>::zeros(n, n);
    let mut mem = MemBuffer::new(self_adjoint_evd_scratch::<f64>(n, ComputeEigenvectors::Yes, par, Default::default()));
    self_adjoint_evd(a, s.as_diagonal_mut(), Some(u.as_mut()), par, MemStack::new(&mut mem), Default::default())
        .map_err(|e| ModeError::Linear(format!("dense eigendecomposition: {e:?}")))?;
    // faer sorts ascending; make sure.
    let mut idx: Vec<usize> = (0..n).collect();
    idx.sort_by(|&i, &j| s[i].total_cmp(&s[j]));
    let vals = idx.iter().map(|&i| s[i]).collect();
    let vecs = Mat::from_fn(n, n, |r, c| u[(r, idx[c])]);
    Ok((vals, vecs))
}

fn inertia_at_zero(ldlt: &mut SparseLdlt, a: SparseColMatRef<'_, usize, f64>, par: Par) -> Result<Option<usize>, ModeError> {
    match ldlt.factorize(a, 0.0, par) {
        Ok(i) => Ok(Some(i.negative)),
        Err(LdltError::Breakdown(_)) => Ok(None),
        Err(e) => Err(e.into()),
    }
}

/// The dense path: a dense symmetric eigendecomposition of A (which brackets the spectrum and
/// counts the negative eigenvalues), then the dense eigendecomposition of (A − σI)⁻¹ by dense
/// Cholesky, σ just below the lowest eigenvalue, and a Rayleigh–Ritz step on A. The second
/// stage matters for graded matrices (the mass metric on a mesh graded 10³×): Householder
/// tridiagonalisation of A has absolute errors ~ ε‖A‖, ~1e-4 relative on the lowest modes there,
/// while the dominant eigenvalues of the inverse come out to relative precision.
fn dense_modes(a: SparseColMatRef<'_, usize, f64>, settings: &ModeSettings) -> Result<Modes, ModeError> {
    use faer::linalg::solvers::DenseSolveCore;
    let n = a.nrows();
    if n > MAX_DENSE_DOFS {
        return Err(ModeError::Input(crate::error::InputError::new(
            "method",
            format!("dense needs at most {MAX_DENSE_DOFS} dofs, this mesh has {n}; use --method sparse or a coarser --resolution"),
        )));
    }
    let par = settings.par();
    let k = settings.count;
    let anorm = gershgorin(a);
    let dense = a.to_dense();
    let (vals0, _) = dense_eigen(dense.as_ref(), par)?;
    let negative = vals0.iter().filter(|&&l| l < 0.0).count();
    // σ safely below the lowest eigenvalue (the dense values are good to ~ n ε ‖A‖).
    let slack = 0.5 * vals0[0].abs() + 1e2 * n as f64 * f64::EPSILON * anorm;
    let mut sigma = vals0[0] - slack;
    let mut factorizations = 0;
    let inverse = loop {
        factorizations += 1;
        let shifted = Mat::from_fn(n, n, |i, j| dense[(i, j)] - if i == j { sigma } else { 0.0 });
        match shifted.llt(faer::Side::Lower) {
            Ok(llt) => break llt.inverse(),
            Err(_) if factorizations < 60 => sigma -= slack * 4f64.powi(factorizations as i32),
            Err(e) => return Err(ModeError::Linear(format!("dense Cholesky of A − σI: {e:?}"))),
        }
    };
    let inverse = Mat::from_fn(n, n, |i, j| 0.5 * (inverse[(i, j)] + inverse[(j, i)]));
    let (theta, u) = dense_eigen(inverse.as_ref(), par)?;
    // Largest θ last (ascending): the k lowest λ.
    let top = Mat::from_fn(n, k, |i, j| u[(i, n - 1 - j)]);
    let _ = theta;
    let (vals, vecs) = rayleigh_ritz(a, top.as_ref(), par)?;
    let vectors: Vec<Vec<f64>> = (0..k).map(|j| col_slice(&vecs, j).to_vec()).collect();
    let residuals = residuals(a, &vals[..k], &vectors);
    Ok(Modes {
        metric: settings.metric,
        method: EigenMethod::Dense,
        eigenvalues: vals[..k].to_vec(),
        vectors,
        residuals,
        operator_norm: anorm,
        negative_eigenvalues: Some(negative),
        shift: sigma,
        certificate: None,
        converged: k,
        applications: 0,
        factorizations,
        iterations: 1,
        seconds: 0.0,
        factor_seconds: 0.0,
        history: Vec::new(),
    })
}

fn residuals(a: SparseColMatRef<'_, usize, f64>, vals: &[f64], vecs: &[Vec<f64>]) -> Vec<f64> {
    let mut av = vec![0.0; a.nrows()];
    vals.iter()
        .zip(vecs)
        .map(|(&l, v)| {
            spmv(a, v, &mut av);
            let nv = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            av.iter().zip(v).map(|(x, y)| (x - l * y).powi(2)).sum::<f64>().sqrt() / nv
        })
        .collect()
}

/// A nested-dissection elimination order of the reduced dofs from the mesh geometry: split the
/// nodes at the median of their material coordinate along the longer extent, the nodes of the
/// second half coupled to the first (in the Hessian's node graph) are the separator, eliminated
/// last; recurse on both halves down to 96 nodes. Each node's dofs stay together.
pub fn nested_dissection(model: &Model) -> Vec<usize> {
    let sheet = &model.sheet;
    let p = &model.pattern;
    let nn = sheet.n_nodes();
    let mut node_of = vec![0usize; sheet.n_dofs];
    for i in 0..nn {
        for c in 0..sheet.dof_count[i] as usize {
            node_of[sheet.dof_offset[i] + c] = i;
        }
    }
    let mut adjacency: Vec<Vec<usize>> = vec![Vec::new(); nn];
    for (i, a) in adjacency.iter_mut().enumerate() {
        if sheet.dof_count[i] == 0 {
            continue;
        }
        let j = sheet.dof_offset[i];
        a.extend(p.row_idx[p.col_ptr[j]..p.col_ptr[j + 1]].iter().map(|&r| node_of[r]).filter(|&m| m != i));
        a.sort_unstable();
        a.dedup();
    }
    fn dissect(nodes: &mut [usize], xy: &[[f64; 2]], adjacency: &[Vec<usize>], mark: &mut [u32], tag: &mut u32, out: &mut Vec<usize>) {
        if nodes.len() <= 96 {
            out.extend_from_slice(nodes);
            return;
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for &i in nodes.iter() {
            for d in 0..2 {
                lo[d] = lo[d].min(xy[i][d]);
                hi[d] = hi[d].max(xy[i][d]);
            }
        }
        let axis = if hi[0] - lo[0] >= hi[1] - lo[1] { 0 } else { 1 };
        nodes.sort_unstable_by(|&a, &b| xy[a][axis].total_cmp(&xy[b][axis]).then(a.cmp(&b)));
        let half = nodes.len() / 2;
        *tag += 1;
        let left_tag = *tag;
        for &i in &nodes[..half] {
            mark[i] = left_tag;
        }
        let (mut right, mut separator) = (Vec::new(), Vec::new());
        for &i in &nodes[half..] {
            if adjacency[i].iter().any(|&j| mark[j] == left_tag) { separator.push(i) } else { right.push(i) }
        }
        let mut left = nodes[..half].to_vec();
        dissect(&mut left, xy, adjacency, mark, tag, out);
        dissect(&mut right, xy, adjacency, mark, tag, out);
        out.extend_from_slice(&separator);
    }
    let mut nodes: Vec<usize> = (0..nn).collect();
    let mut order_nodes = Vec::with_capacity(nn);
    let (mut mark, mut tag) = (vec![0u32; nn], 0u32);
    dissect(&mut nodes, &sheet.mesh.material, &adjacency, &mut mark, &mut tag, &mut order_nodes);
    order_nodes.iter().flat_map(|&i| (0..sheet.dof_count[i] as usize).map(move |c| sheet.dof_offset[i] + c)).collect()
}

/// (A − σI)⁻¹ scaled by `scale`, one LDLᵀ solve per column.
struct ShiftInvertOp<'a> {
    n: usize,
    ldlt: Mutex<&'a mut SparseLdlt>,
    scale: f64,
    par: Par,
    applications: AtomicUsize,
}

impl std::fmt::Debug for ShiftInvertOp<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ShiftInvertOp").field("n", &self.n).field("scale", &self.scale).finish()
    }
}

impl ShiftInvertOp<'_> {
    fn solve(&self, x: &mut [f64]) {
        let mut ldlt = self.ldlt.lock().unwrap_or_else(|e| e.into_inner());
        ldlt.solve_in_place(x, self.par);
        if self.scale != 1.0 {
            x.iter_mut().for_each(|v| *v *= self.scale);
        }
        self.applications.fetch_add(1, Ordering::Relaxed);
    }
}

impl LinOp<f64> for ShiftInvertOp<'_> {
    fn apply_scratch(&self, _rhs_ncols: usize, _par: Par) -> StackReq {
        StackReq::EMPTY
    }
    fn nrows(&self) -> usize {
        self.n
    }
    fn ncols(&self) -> usize {
        self.n
    }
    fn apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, _par: Par, _stack: &mut MemStack) {
        let mut out = out;
        let mut buf = vec![0.0; self.n];
        for j in 0..rhs.ncols() {
            for (i, b) in buf.iter_mut().enumerate() {
                *b = rhs[(i, j)];
            }
            self.solve(&mut buf);
            for (i, b) in buf.iter().enumerate() {
                out[(i, j)] = *b;
            }
        }
    }
    fn conj_apply(&self, out: MatMut<'_, f64>, rhs: MatRef<'_, f64>, par: Par, stack: &mut MemStack) {
        self.apply(out, rhs, par, stack);
    }
}

/// Krylov subspace size for `want` pairs (faer's own rule: at least 64 and 2·want).
fn krylov_max_dim(want: usize) -> usize {
    (2 * want).max(64)
}

/// Rayleigh–Ritz of A on the span of the columns of `y` (orthonormalised first):
/// ascending Ritz values and vectors.
fn rayleigh_ritz(a: SparseColMatRef<'_, usize, f64>, y: MatRef<'_, f64>, par: Par) -> Result<(Vec<f64>, Mat<f64>), ModeError> {
    let n = y.nrows();
    let q = orthonormalize(y.to_owned());
    let mut aq = Mat::<f64>::zeros(n, q.ncols());
    for j in 0..q.ncols() {
        let mut col = vec![0.0; n];
        spmv(a, col_slice(&q, j), &mut col);
        for (i, c) in col.iter().enumerate() {
            aq[(i, j)] = *c;
        }
    }
    let t = tmul(q.as_ref(), aq.as_ref(), par);
    let t = Mat::from_fn(t.nrows(), t.ncols(), |i, j| 0.5 * (t[(i, j)] + t[(j, i)]));
    let (vals, z) = dense_eigen(t.as_ref(), par)?;
    Ok((vals, mul(q.as_ref(), z.as_ref(), par)))
}

/// Orthonormal basis of the columns (modified Gram–Schmidt, twice; dependent columns dropped).
fn orthonormalize(mut y: Mat<f64>) -> Mat<f64> {
    let n = y.nrows();
    let mut kept: Vec<usize> = Vec::new();
    for j in 0..y.ncols() {
        let n0 = y.col(j).norm_l2();
        for _ in 0..2 {
            for &i in &kept {
                let r = (0..n).map(|t| y[(t, i)] * y[(t, j)]).sum::<f64>();
                for t in 0..n {
                    let v = y[(t, i)];
                    y[(t, j)] -= r * v;
                }
            }
        }
        let nj = y.col(j).norm_l2();
        if nj > 1e-10 * n0 && nj > 0.0 {
            for t in 0..n {
                y[(t, j)] /= nj;
            }
            kept.push(j);
        }
    }
    Mat::from_fn(n, kept.len(), |i, c| y[(i, kept[c])])
}

/// Factorise A − σI positive definite, lowering σ from `first` (the factorisation has no
/// pivoting, so a breakdown is treated like a negative pivot). Returns σ.
fn positive_shift(
    ldlt: &mut SparseLdlt,
    a: SparseColMatRef<'_, usize, f64>,
    first: f64,
    step0: f64,
    par: Par,
    count: &mut usize,
) -> Result<f64, ModeError> {
    let mut sigma = first;
    let mut step = step0.max(first.abs() * 1e-3);
    for _ in 0..200 {
        *count += 1;
        match ldlt.factorize(a, -sigma, par) {
            Ok(i) if i.is_positive_definite() => return Ok(sigma),
            Ok(_) | Err(LdltError::Breakdown(_)) => {
                sigma -= step;
                step *= 4.0;
            }
            Err(e) => return Err(e.into()),
        }
    }
    Err(ModeError::Linear("no shift made A − σI positive definite".into()))
}

fn shift_invert(a: SparseColMatRef<'_, usize, f64>, order: Option<&[usize]>, settings: &ModeSettings) -> Result<Modes, ModeError> {
    let n = a.nrows();
    let k = settings.count;
    let par = settings.par();
    let anorm = gershgorin(a);
    let diag_scale = diagonal(a).iter().map(|d| d.abs()).sum::<f64>() / n.max(1) as f64;
    let t_factor = Instant::now();
    let mut ldlt = SparseLdlt::analyse_ordered(a.symbolic(), order)?;
    // Inertia of A itself (σ = 0): the number of negative eigenvalues (Sylvester; M^{-1/2}
    // H M^{-1/2} is congruent to H, so the count is the Hessian's in both metrics).
    let mut factorizations = 1;
    let negative = inertia_at_zero(&mut ldlt, a, par)?;
    let first = settings.shift.unwrap_or(0.0);
    let sigma = if first == 0.0 && negative == Some(0) {
        0.0 // the factorisation at σ = 0 is positive definite and in place
    } else {
        let step = 1e-8 * diag_scale.max(f64::MIN_POSITIVE);
        let from = if first == 0.0 { -step } else { first };
        positive_shift(&mut ldlt, a, from, step, par, &mut factorizations)?
    };
    let mut factor_seconds = t_factor.elapsed().as_secs_f64();
    let mut applications = 0;
    let mut want = k;
    let mut attempts = 0;
    loop {
        attempts += 1;
        let (vecs, apps) = krylov_schur(&mut ldlt, n, want, settings, par)?;
        applications += apps;
        // Rayleigh–Ritz on A itself: λ to round-off, residuals in A's own terms.
        let (vals, vecs) = rayleigh_ritz(a, vecs.as_ref(), par)?;
        if vals.len() < k {
            return Err(ModeError::NotConverged { converged: vals.len(), wanted: k });
        }
        let vectors: Vec<Vec<f64>> = (0..vals.len()).map(|j| col_slice(&vecs, j).to_vec()).collect();
        let mut certificate = None;
        if settings.certify {
            let t = Instant::now();
            let lk = vals[k - 1];
            let mut delta = 1e-6 * (lk - sigma).abs() + 1e-14 * anorm;
            let mut below = None;
            for _ in 0..8 {
                factorizations += 1;
                match ldlt.factorize(a, -(lk + delta), par) {
                    Ok(Inertia { negative, .. }) => {
                        below = Some((lk + delta, negative));
                        break;
                    }
                    Err(LdltError::Breakdown(_)) => delta *= 10.0,
                    Err(e) => return Err(e.into()),
                }
            }
            factor_seconds += t.elapsed().as_secs_f64();
            let Some((tau, count)) = below else {
                return Err(ModeError::Linear("the inertia certificate's factorisation broke down".into()));
            };
            let found = vals.iter().filter(|&&l| l < tau).count();
            if count != found && attempts < 3 && want + 1 < n {
                // Missed eigenvalues below τ: ask for more and try again.
                want = (count + 2).max(want + 2).min(n - 1);
                factorizations += 1;
                ldlt.factorize(a, -sigma, par)?;
                continue;
            }
            if count != found {
                return Err(ModeError::Linear(format!(
                    "inertia says {count} eigenvalues lie below τ = {tau:e}, the iteration found {found}"
                )));
            }
            certificate = Some((tau, count));
        }
        let residuals = residuals(a, &vals[..k], &vectors[..k]);
        return Ok(Modes {
            metric: settings.metric,
            method: EigenMethod::ShiftInvert,
            eigenvalues: vals[..k].to_vec(),
            vectors: vectors[..k].to_vec(),
            residuals,
            operator_norm: anorm,
            negative_eigenvalues: negative,
            shift: sigma,
            certificate,
            converged: k,
            applications,
            factorizations,
            iterations: attempts,
            seconds: 0.0,
            factor_seconds,
            history: Vec::new(),
        });
    }
}

/// Krylov–Schur on (A − σI)⁻¹ with the factorisation in `ldlt`: the vectors of the `want`
/// largest θ (n × want) and the number of solves.
fn krylov_schur(ldlt: &mut SparseLdlt, n: usize, want: usize, settings: &ModeSettings, par: Par) -> Result<(Mat<f64>, usize), ModeError> {
    // Scale the operator so that its dominant eigenvalue is about 1 (faer's tolerance is
    // absolute): three power steps, whose vector, rich in the wanted modes, starts the iteration.
    let mut v = start_vector(n, 0x05EE_D0F4_D0E5);
    let mut scale = 1.0;
    let op = ShiftInvertOp { n, ldlt: Mutex::new(ldlt), scale: 1.0, par, applications: AtomicUsize::new(0) };
    for _ in 0..3 {
        let nv = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        v.iter_mut().for_each(|x| *x /= nv);
        op.solve(&mut v);
        scale = 1.0 / v.iter().map(|x| x * x).sum::<f64>().sqrt();
    }
    let op = ShiftInvertOp { scale, ..op };
    let v0 = Col::<f64>::from_fn(n, |i| v[i]);
    let max_dim = krylov_max_dim(want);
    if max_dim >= n {
        return Err(ModeError::Linear(format!(
            "{want} eigenpairs need a Krylov space of {max_dim} vectors, more than n = {n} allows; use the dense method"
        )));
    }
    let params =
        PartialEigenParams { min_dim: (max_dim / 2).max(want), max_dim, max_restarts: settings.max_restarts, ..Default::default() };
    let mut mem = MemBuffer::new(partial_self_adjoint_eigen_scratch::<f64>(&op, want, par, params));
    let mut vecs = Mat::<f64>::zeros(n, want);
    let mut vals = vec![0.0; want];
    let info =
        partial_self_adjoint_eigen(vecs.as_mut(), &mut vals, &op, v0.as_ref(), settings.tolerance, par, MemStack::new(&mut mem), params);
    if info.n_converged_eigen < want {
        return Err(ModeError::NotConverged { converged: info.n_converged_eigen, wanted: want });
    }
    Ok((vecs, op.applications.load(Ordering::Relaxed)))
}

/// The baseline without shift-invert: block LOBPCG (Knyazev 2001) on A with the Jacobi
/// preconditioner |diag A|⁻¹, soft-locked, until every pair has ‖Ay − θy‖ ≤ tol·|θ| (θ ≠ 0) or
/// the time / iteration limit.
fn lobpcg(a: SparseColMatRef<'_, usize, f64>, order: Option<&[usize]>, settings: &ModeSettings) -> Result<Modes, ModeError> {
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
    let seeds: Vec<Vec<f64>> = (0..k).map(|j| start_vector(n, 0xB0B + j as u64)).collect();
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
    let residuals = residuals(a, &theta, &vectors);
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

/// Where a mode lives (MODEL.md §7; paper §4.3.1, Fig. 13).
#[derive(Clone, Debug, serde::Serialize)]
pub struct ModeShape {
    /// PR = (Σ a w²)² / ((Σ a) Σ a w⁴): 1 for a uniform field, small for a localised one.
    pub participation_ratio: f64,
    /// Centre along the ridge, Σ a w² (u + ½) / Σ a w²: 0 at vertex A, 1 at vertex B.
    pub centre: f64,
    /// Distance of the weight from the nearer vertex as a fraction of the ridge length,
    /// ½ − Σ a w² |u| / Σ a w² (the paper's buckling position ≈ 2/5; at a symmetric state every
    /// mode has `centre` = ½, and this says where its two mirror lobes sit).
    pub from_vertex: f64,
    /// Fraction of Σ a w² within |v| < 2 λ^{1/3} of the ridge-line.
    pub ridge_fraction: f64,
    /// Sign changes of w along the ridge-line, counted between nodes where |w| ≥ 20% of its
    /// largest value there: a rough wavenumber (half-wavelength ≈ ridge length spanned / changes).
    /// None when the mode hardly moves the ridge-line (its largest |w| there < 10% of the mode's),
    /// e.g. a mode odd across the ridge.
    pub ridge_sign_changes: Option<usize>,
    /// Largest |w_n|: the mode's amplitude C. vᵀHv / C² (= eigenvalue / C², whichever metric
    /// normalised v) is the mesh-independent spring constant K_δ of W = ½ K_δ C² (paper §4.3.1).
    pub amplitude: f64,
    /// Normal displacement per node w_n = (B_n v_n)·n̂_n, n̂ the normalised sum of the normals of
    /// the triangles at the node, in the state.
    #[serde(skip)]
    pub normal: Vec<f64>,
    /// 3-D displacement per node B_n v_n.
    #[serde(skip)]
    pub displacement: Vec<Vec3>,
}

/// Node normals at a state: the normalised sum of the incident triangles' unit normals.
pub fn node_normals(model: &Model, x: &[Vec3]) -> Vec<Vec3> {
    let sheet = &model.sheet;
    let mut nn = vec![[0.0; 3]; sheet.n_nodes()];
    for t in 0..sheet.mesh.triangles.len() {
        let nt = sheet.triangle_normal(t, x);
        for &i in &sheet.mesh.triangles[t] {
            nn[i] = add(nn[i], nt);
        }
    }
    nn.into_iter().map(|v| if norm(v) > 0.0 { normalize(v) } else { v }).collect()
}

/// Shape descriptors of a mode `v` (reduced coordinates) at the state `q`.
pub fn mode_shape(model: &Model, q: &[f64], v: &[f64]) -> ModeShape {
    let sheet = &model.sheet;
    let x = sheet.positions(q);
    let normals = node_normals(model, &x);
    let displacement: Vec<Vec3> = (0..sheet.n_nodes())
        .map(|i| {
            let o = sheet.dof_offset[i];
            (0..sheet.dof_count[i] as usize).fold([0.0; 3], |acc, c| add(acc, scale(v[o + c], sheet.basis[i][c])))
        })
        .collect();
    let normal: Vec<f64> = displacement.iter().zip(&normals).map(|(d, n)| dot(*d, *n)).collect();
    let a = &sheet.lumped_area;
    let width = 2.0 * model.material.lambda.cbrt();
    let (mut s2, mut s4, mut sa, mut su, mut sr, mut sabs) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..sheet.n_nodes() {
        let w2 = normal[i] * normal[i];
        let [u, vv] = sheet.mesh.material[i];
        s2 += a[i] * w2;
        s4 += a[i] * w2 * w2;
        sa += a[i];
        su += a[i] * w2 * (u + 0.5);
        sabs += a[i] * w2 * u.abs();
        if vv.abs() < width {
            sr += a[i] * w2;
        }
    }
    // Ridge-line nodes ordered by u.
    let mut line: Vec<usize> = (0..sheet.n_nodes()).filter(|&i| sheet.mesh.material[i][1] == 0.0).collect();
    line.sort_by(|&i, &j| sheet.mesh.material[i][0].total_cmp(&sheet.mesh.material[j][0]));
    let wmax = line.iter().fold(0.0f64, |m, &i| m.max(normal[i].abs()));
    let amplitude = normal.iter().fold(0.0f64, |m, w| m.max(w.abs()));
    let ridge_sign_changes = (wmax >= 0.1 * amplitude && wmax > 0.0).then(|| {
        let significant: Vec<f64> = line.iter().map(|&i| normal[i]).filter(|w| w.abs() >= 0.2 * wmax).collect();
        significant.windows(2).filter(|p| p[0].signum() != p[1].signum()).count()
    });
    let safe = |num: f64, den: f64| if den > 0.0 { num / den } else { f64::NAN };
    ModeShape {
        participation_ratio: safe(s2 * s2, sa * s4),
        centre: safe(su, s2),
        from_vertex: 0.5 - safe(sabs, s2),
        ridge_fraction: safe(sr, s2),
        ridge_sign_changes,
        amplitude,
        normal,
        displacement,
    }
}
