//! The benchmarks behind `ridgesim bench`, each returning a typed, serialisable result: assembly
//! timings at several thread counts ([`assembly`]), Newton against the CG / L-BFGS baselines to
//! the same gradient norm ([`solvers`], issue 3), shift-invert normal modes against LOBPCG
//! ([`modes`], issue 5) and Newton's LDLᵀ in AMD against nested-dissection order ([`factor`],
//! issue 10). Speed is measured here, not in tests (BENCHMARKS.md records the numbers).

use crate::Error;
use crate::config::RidgeConfig;
use crate::energy::HessianKind;
use crate::error::InputError;
use crate::modes::Metric;
use crate::solve::Method;
use serde::Serialize;
use std::time::Instant;

/// Assembly timings at one thread count, each the best of the repetitions.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AssemblyTiming {
    /// Threads in rayon's pool.
    pub threads: usize,
    /// Energy alone, in seconds.
    pub energy_s: f64,
    /// Energy and gradient, in seconds.
    pub energy_gradient_s: f64,
    /// Energy, gradient and exact Hessian, in seconds.
    pub energy_gradient_hessian_s: f64,
}

/// The result of [`assembly`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AssemblyBench {
    /// The ridgesim version.
    pub ridgesim_version: String,
    /// The ridge.
    pub config: RidgeConfig,
    /// Mesh nodes.
    pub nodes: usize,
    /// Mesh triangles.
    pub triangles: usize,
    /// Degrees of freedom.
    pub dofs: usize,
    /// Non-zeros of the Hessian pattern.
    pub hessian_nnz: usize,
    /// Node partitions of the parallel assembly (one per thread of the pool that built it).
    pub partitions: usize,
    /// Building the ridge (mesh, sheet, model), in seconds.
    pub setup_s: f64,
    /// One row per thread count, in the order asked for.
    pub timings: Vec<AssemblyTiming>,
}

/// One minimiser's run in [`solvers`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SolverRun {
    /// The minimiser.
    pub method: Method,
    /// Wall-clock time in seconds.
    pub seconds: f64,
    /// Iterations.
    pub iterations: usize,
    /// Final reduced gradient norm (κ/X).
    pub gradient_norm: f64,
    /// Final total energy (κ).
    pub energy: f64,
    /// Whether it reached the target gradient norm within the time limit.
    pub converged: bool,
    /// Newton only: whether the minimum is certified stable.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stable: Option<bool>,
    /// Baselines only: this run's time over Newton's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speedup_of_newton: Option<f64>,
}

/// The result of [`solvers`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SolverBench {
    /// The ridgesim version.
    pub ridgesim_version: String,
    /// The ridge.
    pub config: RidgeConfig,
    /// Mesh nodes.
    pub nodes: usize,
    /// The gradient norm every baseline runs to: Newton's final one (at least the default
    /// tolerance).
    pub target_gradient_norm: f64,
    /// Wall-clock limit per baseline run, in seconds.
    pub time_limit_s: f64,
    /// Newton first, then the baselines in the order asked for.
    pub runs: Vec<SolverRun>,
}

/// The shift-invert Krylov–Schur run of [`modes`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ShiftInvertRun {
    /// Wall-clock time in seconds.
    pub seconds: f64,
    /// Time spent factorising, in seconds.
    pub factor_seconds: f64,
    /// LDLᵀ factorisations.
    pub factorizations: usize,
    /// Solves with the factor.
    pub solves: usize,
    /// The shift.
    pub shift: f64,
    /// The inertia certificate (bound, number of eigenvalues below it), if any.
    pub certificate: Option<(f64, usize)>,
    /// The eigenvalues, ascending.
    pub eigenvalues: Vec<f64>,
    /// max ‖Av − λv‖ / |λ|.
    pub max_relative_residual: f64,
}

/// The LOBPCG baseline run of [`modes`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LobpcgRun {
    /// The method, `lobpcg (Jacobi)`.
    pub method: String,
    /// Wall-clock time in seconds.
    pub seconds: f64,
    /// Its wall-clock limit in seconds.
    pub time_limit_s: f64,
    /// Iterations.
    pub iterations: usize,
    /// Products with the Hessian.
    pub products: usize,
    /// Eigenpairs converged by the residual test.
    pub converged_by_residual: usize,
    /// The Ritz values at the stop, ascending.
    pub eigenvalues: Vec<f64>,
    /// max |λ − λ_si| / |λ_si| against shift-invert.
    pub max_relative_eigenvalue_error: f64,
    /// max ‖Av − λv‖ / |λ|.
    pub max_relative_residual: f64,
    /// First time at which every Ritz value was within 1e-3 of shift-invert's (none: never).
    #[serde(rename = "seconds_to_1e-3")]
    pub seconds_to_1e_3: Option<f64>,
    /// First time at which every Ritz value was within 1e-6 of shift-invert's (none: never).
    #[serde(rename = "seconds_to_1e-6")]
    pub seconds_to_1e_6: Option<f64>,
}

/// The result of [`modes`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ModesBench {
    /// The ridgesim version.
    pub ridgesim_version: String,
    /// The ridge.
    pub config: RidgeConfig,
    /// Mesh nodes.
    pub nodes: usize,
    /// Degrees of freedom.
    pub dofs: usize,
    /// Non-zeros of the Hessian pattern.
    pub hessian_nnz: usize,
    /// Threads of the eigensolvers.
    pub threads: usize,
    /// Number of modes.
    pub count: usize,
    /// The eigenproblem.
    pub metric: Metric,
    /// Relaxing to the equilibrium (Newton), in seconds.
    pub relax_s: f64,
    /// Assembling the exact Hessian there, in seconds.
    pub hessian_assembly_s: f64,
    /// The nested-dissection ordering, in seconds.
    pub ordering_s: f64,
    /// Shift-invert Krylov–Schur.
    pub shift_invert: ShiftInvertRun,
    /// Shift-invert block Lanczos on the same matrix (blocks of `count` solves at once).
    pub block: ShiftInvertRun,
    /// The baseline without shift-invert.
    pub baseline: LobpcgRun,
    /// LOBPCG's time to 1e-6 over shift-invert's time (none: LOBPCG never got there).
    #[serde(rename = "speedup_to_1e-6")]
    pub speedup_to_1e_6: Option<f64>,
}

/// Symbolic analysis and numeric factorisation with one ordering (medians).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OrderingTiming {
    /// Ordering and symbolic analysis, in seconds.
    pub analyse_s: f64,
    /// Numeric LDLᵀ, in seconds (the first after the analysis: it touches its factor's memory
    /// for the first time).
    pub factor_s: f64,
    /// The same numeric LDLᵀ again with the same analysis and buffers, as in every Newton step
    /// after the first, in seconds.
    pub refactor_s: f64,
    /// Non-zeros of the factor L.
    pub factor_nnz: usize,
    /// Floating-point operations of one numeric factorisation ([`crate::solve::ldlt::SparseLdlt::factor_flops`]).
    pub factor_flops: f64,
}

/// Both orderings at one thread count.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FactorTiming {
    /// Threads (rayon's pool and faer's parallelism).
    pub threads: usize,
    /// faer's approximate minimum degree.
    pub amd: OrderingTiming,
    /// METIS's nested dissection of the node graph (Newton's order).
    pub nested_dissection: OrderingTiming,
    /// The machine's measured dense peak on these threads, Gflop/s: faer's dense product
    /// C ← C + AB at n = [`DENSE_PEAK_SIZE`] (best of the repeats, at least three), the rate
    /// the factorisation's dense kernels could reach at most.
    pub dense_peak_gflops: f64,
}

/// Order of the dense product that measures the machine's peak (2n³ = 7.2 Gflop).
pub const DENSE_PEAK_SIZE: usize = 1536;

/// The dense peak of [`FactorTiming::dense_peak_gflops`] on `par`.
fn dense_peak_gflops(par: faer::Par, repeat: usize) -> f64 {
    let n = DENSE_PEAK_SIZE;
    let a = faer::Mat::<f64>::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 * 0.1 - 0.5);
    let b = faer::Mat::<f64>::from_fn(n, n, |i, j| ((i * 5 + j * 2) % 13) as f64 * 0.1 - 0.6);
    let mut c = faer::Mat::<f64>::zeros(n, n);
    let seconds = best(repeat.max(3), || {
        faer::linalg::matmul::matmul(c.as_mut(), faer::Accum::Add, a.as_ref(), b.as_ref(), 1.0, par);
    });
    2.0 * (n as f64).powi(3) / seconds / 1e9
}

/// The result of [`factor`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FactorBench {
    /// The ridgesim version.
    pub ridgesim_version: String,
    /// The ridge.
    pub config: RidgeConfig,
    /// Mesh nodes.
    pub nodes: usize,
    /// Degrees of freedom.
    pub dofs: usize,
    /// Non-zeros of the Hessian pattern.
    pub hessian_nnz: usize,
    /// Repetitions per timing (the median is reported).
    pub repeat: usize,
    /// One row per thread count, in the order asked for.
    pub timings: Vec<FactorTiming>,
}

/// Run `f` on a pool of `threads` threads; a zero count is bad input naming `threads`.
fn pooled<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> Result<R, Error> {
    crate::parallel::with_threads(threads, f).map_err(|e| match e {
        crate::parallel::ThreadPoolError::Zero => Error::Input(InputError::new("threads", "got 0, allowed 1 ≤ threads ≤ 256")),
        e => Error::Failed(e.to_string()),
    })
}

/// The least of `repeat` (at least one) wall-clock timings of `f`, in seconds.
fn best<F: FnMut()>(repeat: usize, mut f: F) -> f64 {
    (0..repeat.max(1))
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The median (upper one for an even count); NaN for none.
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() { f64::NAN } else { v[v.len() / 2] }
}

/// First time in a LOBPCG history at which every Ritz value is within `rel` of the reference.
fn time_to_accuracy(history: &[(f64, Vec<f64>)], reference: &[f64], rel: f64) -> Option<f64> {
    history.iter().find(|(_, v)| v.iter().zip(reference).all(|(a, b)| (a - b).abs() <= rel * b.abs())).map(|(t, _)| *t)
}

/// Energy, energy + gradient and energy + gradient + exact Hessian assembly at each thread count
/// (best of `repeat`, at least one), at the sharp fold with a small deterministic perturbation;
/// building the ridge is timed as `setup_s`.
///
/// # Errors
/// A configuration that cannot be built, a thread count of 0 (bad input), a pool that cannot
/// start.
pub fn assembly(config: &RidgeConfig, threads: &[usize], repeat: usize) -> Result<AssemblyBench, Error> {
    let t0 = Instant::now();
    let ridge = config.build()?;
    let setup_s = t0.elapsed().as_secs_f64();
    let model = &ridge.model;
    let n = model.n_dofs();
    // A generic configuration: the sharp fold with a small deterministic perturbation.
    let q: Vec<f64> = (0..n).map(|i| 1e-4 * ((i as f64 * 0.618).sin())).collect();
    let mut timings = Vec::new();
    for &n_threads in threads {
        timings.push(pooled(n_threads, || {
            let mut g = vec![0.0; n];
            let mut h = vec![0.0; model.pattern().nnz()];
            let energy_s = best(repeat, || {
                std::hint::black_box(model.energies(&q));
            });
            let energy_gradient_s = best(repeat, || {
                std::hint::black_box(model.energy_gradient(&q, &mut g));
            });
            let energy_gradient_hessian_s = best(repeat, || {
                std::hint::black_box(model.energy_gradient_hessian(&q, &mut g, &mut h, HessianKind::Exact));
            });
            AssemblyTiming { threads: n_threads, energy_s, energy_gradient_s, energy_gradient_hessian_s }
        })?);
    }
    Ok(AssemblyBench {
        ridgesim_version: crate::VERSION.to_string(),
        config: *config,
        nodes: model.sheet().n_nodes(),
        triangles: model.sheet().mesh.triangles.len(),
        dofs: n,
        hessian_nnz: model.pattern().nnz(),
        partitions: model.pattern().partitions.len(),
        setup_s,
        timings,
    })
}

/// Relax with Newton from the rest guess, then run each baseline from the same start to
/// Newton's final gradient norm (at least the default tolerance), each up to `time_limit`
/// seconds; a baseline stopped early is reported with its last state, not converged.
///
/// # Errors
/// A configuration that cannot be built, a `time_limit` that is not positive (bad input),
/// Newton failing, a baseline failing without a state to report.
pub fn solvers(config: &RidgeConfig, baselines: &[Method], time_limit: f64) -> Result<SolverBench, Error> {
    use crate::solve::SolveSettings;
    crate::error::positive("time-limit", time_limit)?;
    let ridge = config.build()?;
    let q0 = ridge.rest_guess();
    let newton = crate::solve::newton::minimize(&ridge.model, &q0, &SolveSettings::default(), &Default::default())
        .map_err(|e| Error::Failed(format!("newton: {e}")))?;
    let target = newton.gradient_norm.max(SolveSettings::default().tolerance);
    let mut runs = vec![SolverRun {
        method: Method::Newton,
        seconds: newton.seconds,
        iterations: newton.iterations,
        gradient_norm: newton.gradient_norm,
        energy: newton.energies.total,
        converged: true,
        stable: Some(newton.stable),
        speedup_of_newton: None,
    }];
    for &method in baselines {
        let settings = SolveSettings { tolerance: target, max_iterations: usize::MAX, time_limit, ..Default::default() };
        let (m, converged) = match crate::solve::baseline(&ridge.model, &q0, &settings, method) {
            Ok(m) => (m, true),
            Err(e) => match e.last_state() {
                Some(s) => (s.clone(), false),
                None => return Err(Error::Failed(format!("{method:?}: {e}"))),
            },
        };
        runs.push(SolverRun {
            method,
            seconds: m.seconds,
            iterations: m.iterations,
            gradient_norm: m.gradient_norm,
            energy: m.energies.total,
            converged,
            stable: None,
            speedup_of_newton: Some(m.seconds / newton.seconds),
        });
    }
    Ok(SolverBench {
        ridgesim_version: crate::VERSION.to_string(),
        config: *config,
        nodes: ridge.model.sheet().n_nodes(),
        target_gradient_norm: target,
        time_limit_s: time_limit,
        runs,
    })
}

/// Relax with Newton, then the `count` lowest normal modes of the exact Hessian there by
/// shift-invert Krylov–Schur and by Jacobi-preconditioned block LOBPCG (tolerance 1e-6, up to
/// `time_limit` seconds), both in the nested-dissection order (METIS); LOBPCG's times to
/// 1e-3 and 1e-6 of shift-invert's eigenvalues come from its history.
///
/// # Errors
/// A configuration that cannot be built, a `time_limit` that is not positive or a `count`
/// outside 1..=200 (bad input), Newton or an eigensolver failing.
pub fn modes(config: &RidgeConfig, count: usize, metric: Metric, time_limit: f64) -> Result<ModesBench, Error> {
    use crate::modes::{EigenMethod, ModeSettings, lowest_modes_ordered};
    use crate::solve::SolveSettings;
    use crate::solve::ordering::nested_dissection;
    crate::error::positive("time-limit", time_limit)?;
    if !(1..=200).contains(&count) {
        return Err(InputError::new("count", format!("got {count}, allowed 1 ≤ count ≤ 200")).into());
    }
    let ridge = config.build()?;
    let model = &ridge.model;
    let relax = crate::solve::newton::minimize(model, &ridge.rest_guess(), &SolveSettings::default(), &Default::default())
        .map_err(|e| Error::Failed(format!("newton: {e}")))?;
    let t = Instant::now();
    let h = model.hessian(&relax.q, HessianKind::Exact);
    let hessian_assembly_s = t.elapsed().as_secs_f64();
    let mass = (metric == Metric::Mass).then(|| crate::modes::dof_mass(model));
    let base = ModeSettings { count, metric, method: EigenMethod::ShiftInvert, ..Default::default() };
    let t = Instant::now();
    let order = nested_dissection(model);
    let ordering_s = t.elapsed().as_secs_f64();
    let failed = |e: crate::modes::ModeError| Error::Failed(e.to_string());
    let si = lowest_modes_ordered(h.as_ref(), mass.as_deref(), order.as_deref(), &base).map_err(failed)?;
    let block = lowest_modes_ordered(h.as_ref(), mass.as_deref(), order.as_deref(), &ModeSettings { method: EigenMethod::Block, ..base })
        .map_err(failed)?;
    let lob_settings = ModeSettings { method: EigenMethod::Lobpcg, tolerance: 1e-6, time_limit, ..base };
    let lob = lowest_modes_ordered(h.as_ref(), mass.as_deref(), order.as_deref(), &lob_settings).map_err(failed)?;
    let max_error = lob.eigenvalues.iter().zip(&si.eigenvalues).map(|(a, b)| (a - b).abs() / b.abs()).fold(0.0, f64::max);
    let t6 = time_to_accuracy(&lob.history, &si.eigenvalues, 1e-6);
    let t3 = time_to_accuracy(&lob.history, &si.eigenvalues, 1e-3);
    let speedup_to_1e_6 = t6.map(|t| t / si.seconds);
    Ok(ModesBench {
        ridgesim_version: crate::VERSION.to_string(),
        config: *config,
        nodes: model.sheet().n_nodes(),
        dofs: model.n_dofs(),
        hessian_nnz: model.pattern().nnz(),
        threads: base.threads,
        count,
        metric,
        relax_s: relax.seconds,
        hessian_assembly_s,
        ordering_s,
        block: shift_invert_run(block),
        shift_invert: shift_invert_run(si),
        baseline: LobpcgRun {
            method: "lobpcg (Jacobi)".to_string(),
            seconds: lob.seconds,
            time_limit_s: time_limit,
            iterations: lob.iterations,
            products: lob.applications,
            converged_by_residual: lob.converged,
            max_relative_eigenvalue_error: max_error,
            max_relative_residual: max_relative_residual(&lob),
            eigenvalues: lob.eigenvalues,
            seconds_to_1e_3: t3,
            seconds_to_1e_6: t6,
        },
        speedup_to_1e_6,
    })
}

/// The largest ‖Av − λv‖/|λ| of a set of modes.
fn max_relative_residual(m: &crate::modes::Modes) -> f64 {
    m.residuals.iter().zip(&m.eigenvalues).map(|(r, l)| r / l.abs().max(1e-300)).fold(0.0, f64::max)
}

/// A shift-invert run's figures, for [`ModesBench`].
fn shift_invert_run(m: crate::modes::Modes) -> ShiftInvertRun {
    ShiftInvertRun {
        seconds: m.seconds,
        factor_seconds: m.factor_seconds,
        factorizations: m.factorizations,
        solves: m.applications,
        shift: m.shift,
        certificate: m.certificate,
        max_relative_residual: max_relative_residual(&m),
        eigenvalues: m.eigenvalues,
    }
}

/// Newton's factorisation of the projected Hessian at the rest guess (shifted by 1e-8 of the
/// diagonal scale): symbolic analysis + numeric LDLᵀ (twice: the first and a repeated one) with
/// faer's AMD and with METIS's nested dissection (Newton's order, `solve::ordering`),
/// alternating, `repeat` times each (at least once), medians, at each thread count.
///
/// # Errors
/// A configuration that cannot be built, a thread count of 0 (bad input), a pool that cannot
/// start, a factorisation failing.
pub fn factor(config: &RidgeConfig, threads: &[usize], repeat: usize) -> Result<FactorBench, Error> {
    use crate::solve::ldlt::{LdltError, SparseLdlt};
    use crate::solve::ordering::nested_dissection;
    let ridge = config.build()?;
    let model = &ridge.model;
    let q = ridge.rest_guess();
    let mut g = vec![0.0; model.n_dofs()];
    let mut h = vec![0.0; model.pattern().nnz()];
    model.energy_gradient_hessian(&q, &mut g, &mut h, HessianKind::Projected);
    let scale = crate::solve::newton::diagonal_scale(model, &h);
    let fail = |e: LdltError| Error::Failed(e.to_string());
    let mut timings = Vec::new();
    for &n_threads in threads {
        let par = if n_threads > 1 { faer::Par::rayon(n_threads) } else { faer::Par::Seq };
        let mut t_analyse = [Vec::new(), Vec::new()];
        let mut t_factor = [Vec::new(), Vec::new()];
        let mut t_refactor = [Vec::new(), Vec::new()];
        let mut fill = [0usize; 2];
        let mut flops = [0.0f64; 2];
        pooled(n_threads, || -> Result<(), Error> {
            for _ in 0..repeat.max(1) {
                for (k, nd) in [false, true].into_iter().enumerate() {
                    let t = Instant::now();
                    let order = if nd { nested_dissection(model) } else { None };
                    let mut ldlt = SparseLdlt::analyse_ordered(model.pattern().symbolic_ref(), order.as_deref()).map_err(fail)?;
                    t_analyse[k].push(t.elapsed().as_secs_f64());
                    let t = Instant::now();
                    ldlt.factorize(model.pattern().matrix_ref(&h), 1e-8 * scale, par).map_err(fail)?;
                    t_factor[k].push(t.elapsed().as_secs_f64());
                    let t = Instant::now();
                    ldlt.factorize(model.pattern().matrix_ref(&h), 1e-8 * scale, par).map_err(fail)?;
                    t_refactor[k].push(t.elapsed().as_secs_f64());
                    fill[k] = ldlt.factor_nnz();
                    flops[k] = ldlt.factor_flops();
                }
            }
            Ok(())
        })??;
        let peak = pooled(n_threads, || dense_peak_gflops(par, repeat))?;
        let [aa, an] = t_analyse.map(median);
        let [fa, fnd] = t_factor.map(median);
        let [ra, rnd] = t_refactor.map(median);
        timings.push(FactorTiming {
            threads: n_threads,
            amd: OrderingTiming { analyse_s: aa, factor_s: fa, refactor_s: ra, factor_nnz: fill[0], factor_flops: flops[0] },
            nested_dissection: OrderingTiming {
                analyse_s: an,
                factor_s: fnd,
                refactor_s: rnd,
                factor_nnz: fill[1],
                factor_flops: flops[1],
            },
            dense_peak_gflops: peak,
        });
    }
    Ok(FactorBench {
        ridgesim_version: crate::VERSION.to_string(),
        config: *config,
        nodes: model.sheet().n_nodes(),
        dofs: model.n_dofs(),
        hessian_nnz: model.pattern().nnz(),
        repeat,
        timings,
    })
}

/// The `KEY:   N kB` line of a Linux /proc file, in bytes; None elsewhere.
fn proc_kb(path: &str, key: &str) -> Option<u64> {
    let text = std::fs::read_to_string(path).ok()?;
    let line = text.lines().find(|l| l.strip_prefix(key).is_some_and(|rest| rest.starts_with(':')))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Peak resident memory of this process so far (Linux `VmHWM`), in bytes; None elsewhere.
pub fn peak_rss_bytes() -> Option<u64> {
    proc_kb("/proc/self/status", "VmHWM")
}

/// Memory the kernel reports as available for new allocations (Linux `MemAvailable`), in bytes.
pub fn available_memory_bytes() -> Option<u64> {
    proc_kb("/proc/meminfo", "MemAvailable")
}

/// One stage of [`scale`]: its wall time and the process's peak resident memory after it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScaleStage {
    /// What was done.
    pub stage: String,
    /// Wall time, in seconds (None: skipped).
    pub seconds: Option<f64>,
    /// Peak resident memory of the process after the stage, in bytes (None: not on Linux).
    pub peak_rss_bytes: Option<u64>,
    /// Why the stage was skipped, if it was.
    pub skipped: Option<String>,
}

/// The result of [`scale`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScaleBench {
    /// The ridgesim version.
    pub ridgesim_version: String,
    /// The ridge.
    pub config: RidgeConfig,
    /// Mesh nodes.
    pub nodes: usize,
    /// Degrees of freedom.
    pub dofs: usize,
    /// Non-zeros of the Hessian pattern.
    pub hessian_nnz: usize,
    /// Threads.
    pub threads: usize,
    /// Stored entries of Newton's LDLᵀ factor (nested-dissection order), from the symbolic analysis.
    pub factor_nnz: usize,
    /// Memory the numeric factorisation needs beyond what is held before it: the factor's values
    /// (8 bytes per entry), the compact copy of the matrix values and, with more than one thread,
    /// the tree-parallel plan (16 bytes per lower-triangle entry), in bytes.
    pub factor_bytes: u64,
    /// Peak resident memory the process may reach with the numeric factorisation (bytes), or
    /// None for no limit.
    pub memory_budget_bytes: Option<u64>,
    /// Mesh + model, energy + gradient, + projected Hessian, symbolic analysis, numeric
    /// factorisation of that Hessian at the start guess (as Newton's first step).
    pub stages: Vec<ScaleStage>,
}

/// How far one ridge scales on this machine: building the mesh and model, one energy + gradient
/// and one energy + gradient + projected Hessian assembly, Newton's symbolic analysis (nested dissection) and one
/// numeric LDLᵀ of the projected Hessian at the start guess, each with its wall time and the
/// process's peak resident memory after it. The numeric factorisation is skipped, with the
/// reason, when the memory held before it plus what it needs (known exactly from the symbolic
/// analysis) exceeds `memory_budget` bytes (None: no limit).
///
/// # Errors
/// A configuration that cannot be built, a thread count of 0 (bad input), a factorisation failing.
pub fn scale(config: &RidgeConfig, threads: usize, memory_budget: Option<u64>) -> Result<ScaleBench, Error> {
    pooled(threads, || -> Result<ScaleBench, Error> {
        let mut stages = Vec::new();
        let mut done = |stage: &str, t: Instant| {
            stages.push(ScaleStage {
                stage: stage.to_string(),
                seconds: Some(t.elapsed().as_secs_f64()),
                peak_rss_bytes: peak_rss_bytes(),
                skipped: None,
            })
        };
        let t = Instant::now();
        let ridge = config.build()?;
        done("mesh and model", t);
        let model = &ridge.model;
        let n = model.n_dofs();
        let q = ridge.rest_guess();
        let mut g = vec![0.0; n];
        let t = Instant::now();
        std::hint::black_box(model.energy_gradient(&q, &mut g));
        done("energy + gradient", t);
        let t = Instant::now();
        let mut h = vec![0.0; model.pattern().nnz()];
        model.energy_gradient_hessian(&q, &mut g, &mut h, HessianKind::Projected);
        done("energy + gradient + Hessian", t);
        let t = Instant::now();
        let mut ldlt = crate::solve::ordering::analyse(model).map_err(|e| Error::Failed(e.to_string()))?;
        done("symbolic analysis (nested dissection)", t);
        let factor_nnz = ldlt.factor_nnz();
        // With more than one thread the tree-parallel factorisation adds its plan: a destination
        // and a source index per lower-triangle entry of the matrix (solve/supernodal.rs).
        let lower_entries = (model.pattern().nnz() + n) as u64 / 2;
        let tree_bytes = if threads > 1 { 16 * lower_entries } else { 0 };
        let factor_bytes = 8 * (factor_nnz as u64 + model.pattern().nnz() as u64) + tree_bytes;
        let par = if threads > 1 { faer::Par::rayon(threads) } else { faer::Par::Seq };
        let held = peak_rss_bytes().unwrap_or(0);
        match memory_budget {
            Some(budget) if held + factor_bytes > budget => stages.push(ScaleStage {
                stage: "numeric LDLᵀ".into(),
                seconds: None,
                peak_rss_bytes: peak_rss_bytes(),
                skipped: Some(format!(
                    "would reach {:.1} GB ({:.1} held + {:.1} for the factor), budget {:.1} GB",
                    (held + factor_bytes) as f64 / 1e9,
                    held as f64 / 1e9,
                    factor_bytes as f64 / 1e9,
                    budget as f64 / 1e9
                )),
            }),
            _ => {
                let scale = crate::solve::newton::diagonal_scale(model, &h);
                let t = Instant::now();
                ldlt.factorize(model.pattern().matrix_ref(&h), 1e-8 * scale, par).map_err(|e| Error::Failed(e.to_string()))?;
                done("numeric LDLᵀ", t);
            }
        }
        Ok(ScaleBench {
            ridgesim_version: crate::VERSION.to_string(),
            config: *config,
            nodes: model.sheet().n_nodes(),
            dofs: n,
            hessian_nnz: model.pattern().nnz(),
            threads,
            factor_nnz,
            factor_bytes,
            memory_budget_bytes: memory_budget,
            stages,
        })
    })?
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timing_helpers() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![4.0, 1.0, 3.0, 2.0]), 3.0);
        assert!(median(Vec::new()).is_nan());
        let mut calls = 0;
        assert!(best(0, || calls += 1) >= 0.0);
        assert_eq!(calls, 1, "at least one repetition");
        let history = vec![(0.1, vec![1.5, 3.0]), (0.2, vec![1.001, 2.001]), (0.3, vec![1.0, 2.0])];
        assert_eq!(time_to_accuracy(&history, &[1.0, 2.0], 1e-2), Some(0.2));
        assert_eq!(time_to_accuracy(&history, &[1.0, 2.0], 1e-9), Some(0.3));
        assert_eq!(time_to_accuracy(&history[..2], &[1.0, 2.0], 1e-9), None);
    }

    #[test]
    fn assembly_and_factor_on_the_coarsest_mesh() {
        let config = RidgeConfig { lambda: 1e-2, resolution: 1, ..Default::default() };
        let a = assembly(&config, &[1, 2], 1).unwrap();
        assert_eq!(a.timings.iter().map(|t| t.threads).collect::<Vec<_>>(), [1, 2]);
        assert!(a.timings.iter().all(|t| t.energy_s >= 0.0 && t.energy_gradient_hessian_s.is_finite()));
        let f = factor(&config, &[1], 1).unwrap();
        assert!(f.timings[0].amd.factor_nnz > 0 && f.timings[0].nested_dissection.factor_nnz > 0);
        assert!(matches!(assembly(&config, &[0], 1), Err(Error::Input(e)) if e.field == "threads"));
        assert!(matches!(modes(&config, 0, Metric::Plain, 1.0), Err(Error::Input(e)) if e.field == "count"));
        assert!(matches!(solvers(&config, &[], -1.0), Err(Error::Input(e)) if e.field == "time-limit"));
    }

    #[test]
    fn scale_reports_every_stage_and_skips_a_factorisation_over_budget() {
        let config = RidgeConfig { lambda: 1e-2, resolution: 1, ..Default::default() };
        let r = scale(&config, 1, None).unwrap();
        assert_eq!(r.stages.len(), 5);
        assert!(r.stages.iter().all(|s| s.seconds.is_some() && s.skipped.is_none()));
        assert!(r.factor_nnz > r.dofs && r.factor_bytes >= 8 * r.factor_nnz as u64);
        if cfg!(target_os = "linux") {
            // Peak memory (VmHWM, not the current RSS) does not fall — up to the kernel's own
            // accounting: on the development VM it once fell by 1.8% between two stages
            // ([8269824, 8118272, …] bytes, other test threads allocating beside this one).
            let peaks: Vec<u64> = r.stages.iter().map(|s| s.peak_rss_bytes.unwrap()).collect();
            assert!(peaks.windows(2).all(|w| w[1] as f64 >= 0.95 * w[0] as f64), "{peaks:?}");
            assert!(peaks.last() >= peaks.first(), "{peaks:?}");
        }
        let tight = scale(&config, 1, Some(1)).unwrap();
        let last = tight.stages.last().unwrap();
        assert!(last.seconds.is_none() && last.skipped.as_deref().is_some_and(|w| w.contains("budget")));
        assert_eq!(tight.factor_nnz, r.factor_nnz);
    }
}
