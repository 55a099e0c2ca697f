//! `ridgesim bench`: assembly timings with 1 and 2 threads in one run.

use super::{CliError, RidgeArgs, print_json};
use crate::energy::HessianKind;
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    #[command(flatten)]
    pub ridge: RidgeArgs,
    /// Repetitions per timing (the minimum is reported).
    #[arg(long, default_value_t = 5)]
    pub repeat: usize,
    /// Thread counts to compare, comma separated.
    #[arg(long, default_value = "1,2", value_delimiter = ',')]
    pub threads: Vec<usize>,
    #[arg(long)]
    pub json: bool,
    /// Instead of assembly: relax with Newton, then run the CG and L-BFGS baselines on the same
    /// mesh from the same start to Newton's final gradient norm, side by side.
    #[arg(long)]
    pub solvers: bool,
    /// Wall-clock limit per baseline run in seconds (with --solvers: default 300; with --modes:
    /// default 60).
    #[arg(long, allow_hyphen_values = true)]
    pub time_limit: Option<f64>,
    /// Baselines to run with --solvers (comma separated: lbfgs, cg).
    #[arg(long, value_delimiter = ',', default_value = "lbfgs,cg")]
    pub baselines: Vec<String>,
    /// Instead of assembly: relax with Newton, then the --count lowest normal modes by
    /// shift-invert Krylov–Schur and by the baseline without shift-invert (Jacobi-preconditioned
    /// block LOBPCG, up to --time-limit) on the same Hessian, side by side.
    #[arg(long, conflicts_with = "solvers")]
    pub modes: bool,
    /// Number of modes with --modes.
    #[arg(long, default_value_t = 8)]
    pub count: usize,
    /// Eigenproblem with --modes: plain or mass.
    #[arg(long, default_value = "plain")]
    pub metric: String,
    /// Instead of assembly: the Newton factorisation of the projected Hessian at the start guess,
    /// symbolic analysis + numeric LDLᵀ, with faer's AMD ordering and with the mesh's nested
    /// dissection, side by side (alternating, --repeat times each, median).
    #[arg(long, conflicts_with_all = ["solvers", "modes"])]
    pub factor: bool,
}

fn best<F: FnMut()>(repeat: usize, mut f: F) -> f64 {
    (0..repeat.max(1))
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

pub fn run(a: BenchArgs) -> Result<(), CliError> {
    if a.solvers {
        return solvers(&a);
    }
    if a.modes {
        return modes(&a);
    }
    if a.factor {
        return factor(&a);
    }
    let config = a.ridge.config()?;
    let t0 = Instant::now();
    let ridge = config.build()?;
    let setup = t0.elapsed().as_secs_f64();
    let model = &ridge.model;
    let n = model.n_dofs();
    // A generic configuration: the sharp fold with a small deterministic perturbation.
    let q: Vec<f64> = (0..n).map(|i| 1e-4 * ((i as f64 * 0.618).sin())).collect();
    let mut rows = Vec::new();
    for &threads in &a.threads {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| CliError::Failed(e.to_string()))?;
        let (te, tg, th) = pool.install(|| {
            let mut g = vec![0.0; n];
            let mut h = vec![0.0; model.pattern().nnz()];
            let te = best(a.repeat, || {
                std::hint::black_box(model.energies(&q));
            });
            let tg = best(a.repeat, || {
                std::hint::black_box(model.energy_gradient(&q, &mut g));
            });
            let th = best(a.repeat, || {
                std::hint::black_box(model.energy_gradient_hessian(&q, &mut g, &mut h, HessianKind::Exact));
            });
            (te, tg, th)
        });
        rows.push(serde_json::json!({"threads": threads, "energy_s": te, "energy_gradient_s": tg, "energy_gradient_hessian_s": th}));
    }
    let summary = serde_json::json!({
        "ridgesim_version": super::VERSION,
        "config": config,
        "nodes": model.sheet().n_nodes(),
        "triangles": model.sheet().mesh.triangles.len(),
        "dofs": n,
        "hessian_nnz": model.pattern().nnz(),
        "colors": model.pattern().colors.len(),
        "setup_s": setup,
        "timings": rows,
    });
    if a.json {
        print_json(&summary);
    } else {
        println!(
            "ridgesim {} bench: λ = {:e}, resolution {}: {} nodes, {} dofs, Hessian nnz {} ({} colours), set-up {:.3} s",
            super::VERSION,
            config.lambda,
            config.resolution,
            model.sheet().n_nodes(),
            n,
            model.pattern().nnz(),
            model.pattern().colors.len(),
            setup
        );
        println!("  threads   energy      energy+grad   energy+grad+Hessian   (best of {})", a.repeat);
        for r in &rows {
            println!(
                "  {:>7}   {:>8.2} ms  {:>9.2} ms   {:>12.2} ms",
                r["threads"],
                r["energy_s"].as_f64().unwrap_or(0.0) * 1e3,
                r["energy_gradient_s"].as_f64().unwrap_or(0.0) * 1e3,
                r["energy_gradient_hessian_s"].as_f64().unwrap_or(0.0) * 1e3
            );
        }
    }
    Ok(())
}

/// Newton against the baselines to the same final gradient norm (issue 3).
fn solvers(a: &BenchArgs) -> Result<(), CliError> {
    use crate::solve::{Method, SolveSettings};
    let config = a.ridge.config()?;
    let time_limit = a.time_limit.unwrap_or(300.0);
    crate::error::positive("time-limit", time_limit)?;
    let ridge = config.build()?;
    let q0 = ridge.rest_guess();
    let newton = crate::solve::newton::minimize(&ridge.model, &q0, &SolveSettings::default(), &Default::default())
        .map_err(|e| CliError::Failed(format!("newton: {e}")))?;
    let target = newton.gradient_norm.max(SolveSettings::default().tolerance);
    let mut rows = vec![serde_json::json!({"method": "newton", "seconds": newton.seconds, "iterations": newton.iterations,
        "gradient_norm": newton.gradient_norm, "energy": newton.energies.total, "converged": true, "stable": newton.stable})];
    let methods: Vec<Method> = a.baselines.iter().map(|m| m.parse()).collect::<Result<_, _>>()?;
    for method in methods {
        let settings = SolveSettings { tolerance: target, max_iterations: usize::MAX, time_limit, ..Default::default() };
        let (m, converged) = match crate::solve::baseline(&ridge.model, &q0, &settings, method) {
            Ok(m) => (m, true),
            Err(e) => match e.last_state() {
                Some(s) => (s.clone(), false),
                None => return Err(CliError::Failed(format!("{method:?}: {e}"))),
            },
        };
        rows.push(serde_json::json!({"method": method, "seconds": m.seconds, "iterations": m.iterations,
            "gradient_norm": m.gradient_norm, "energy": m.energies.total, "converged": converged,
            "speedup_of_newton": m.seconds / newton.seconds}));
    }
    let summary = serde_json::json!({"ridgesim_version": super::VERSION, "config": config, "nodes": ridge.model.sheet().n_nodes(),
        "target_gradient_norm": target, "time_limit_s": time_limit, "runs": rows});
    if a.json {
        print_json(&summary);
    } else {
        println!(
            "ridgesim {} bench --solvers: λ = {:e}, resolution {} ({} nodes), target |g| = {:.2e}, limit {} s",
            super::VERSION,
            config.lambda,
            config.resolution,
            ridge.model.sheet().n_nodes(),
            target,
            time_limit
        );
        println!("  method   seconds     iterations   |g|         energy          converged   Newton speed-up");
        for r in &rows {
            let conv = r["converged"].as_bool().unwrap_or(false);
            let speed = r["speedup_of_newton"].as_f64().map_or("—".to_string(), |s| format!("{}{s:.0}×", if conv { "" } else { "> " }));
            println!(
                "  {:<7}  {:>9.2}  {:>11}   {:.2e}    {:.10}   {:<9}   {speed}",
                r["method"].as_str().unwrap_or(""),
                r["seconds"].as_f64().unwrap_or(0.0),
                r["iterations"],
                r["gradient_norm"].as_f64().unwrap_or(0.0),
                r["energy"].as_f64().unwrap_or(0.0),
                conv
            );
        }
    }
    Ok(())
}

/// First time in a LOBPCG history at which every Ritz value is within `rel` of the reference.
fn time_to_accuracy(history: &[(f64, Vec<f64>)], reference: &[f64], rel: f64) -> Option<f64> {
    history.iter().find(|(_, v)| v.iter().zip(reference).all(|(a, b)| (a - b).abs() <= rel * b.abs())).map(|(t, _)| *t)
}

/// Shift-invert normal modes against the baseline without shift-invert on the same Hessian
/// (issue 5).
fn modes(a: &BenchArgs) -> Result<(), CliError> {
    use crate::modes::{EigenMethod, Metric, ModeSettings, lowest_modes_ordered};
    use crate::solve::ordering::nested_dissection;
    use crate::solve::SolveSettings;
    let config = a.ridge.config()?;
    let time_limit = a.time_limit.unwrap_or(60.0);
    crate::error::positive("time-limit", time_limit)?;
    if !(1..=200).contains(&a.count) {
        return Err(CliError::Input(crate::error::InputError::new("count", format!("got {}, allowed 1 ≤ count ≤ 200", a.count))));
    }
    let metric: Metric = a.metric.parse()?;
    let ridge = config.build()?;
    let model = &ridge.model;
    let relax = crate::solve::newton::minimize(model, &ridge.rest_guess(), &SolveSettings::default(), &Default::default())
        .map_err(|e| CliError::Failed(format!("newton: {e}")))?;
    let t = Instant::now();
    let h = model.hessian(&relax.q, HessianKind::Exact);
    let assembly = t.elapsed().as_secs_f64();
    let mass = (metric == Metric::Mass).then(|| crate::modes::dof_mass(model));
    let base = ModeSettings { count: a.count, metric, ..Default::default() };
    let t = Instant::now();
    let order = nested_dissection(model);
    let ordering = t.elapsed().as_secs_f64();
    let si = lowest_modes_ordered(h.as_ref(), mass.as_deref(), Some(&order), &base).map_err(|e| CliError::Failed(e.to_string()))?;
    let lob_settings = ModeSettings { method: EigenMethod::Lobpcg, tolerance: 1e-6, time_limit, ..base };
    let lob =
        lowest_modes_ordered(h.as_ref(), mass.as_deref(), Some(&order), &lob_settings).map_err(|e| CliError::Failed(e.to_string()))?;
    let max_error = lob.eigenvalues.iter().zip(&si.eigenvalues).map(|(a, b)| (a - b).abs() / b.abs()).fold(0.0, f64::max);
    let t6 = time_to_accuracy(&lob.history, &si.eigenvalues, 1e-6);
    let t3 = time_to_accuracy(&lob.history, &si.eigenvalues, 1e-3);
    let rel_res =
        |m: &crate::modes::Modes| m.residuals.iter().zip(&m.eigenvalues).map(|(r, l)| r / l.abs().max(1e-300)).fold(0.0, f64::max);
    let summary = serde_json::json!({
        "ridgesim_version": super::VERSION, "config": config, "nodes": model.sheet().n_nodes(), "dofs": model.n_dofs(),
        "hessian_nnz": model.pattern().nnz(), "threads": base.threads, "count": a.count, "metric": metric,
        "relax_s": relax.seconds, "hessian_assembly_s": assembly, "ordering_s": ordering,
        "shift_invert": {"seconds": si.seconds, "factor_seconds": si.factor_seconds, "factorizations": si.factorizations,
            "solves": si.applications, "shift": si.shift, "certificate": si.certificate, "eigenvalues": si.eigenvalues,
            "max_relative_residual": rel_res(&si)},
        "baseline": {"method": "lobpcg (Jacobi)", "seconds": lob.seconds, "time_limit_s": time_limit, "iterations": lob.iterations,
            "products": lob.applications, "converged_by_residual": lob.converged, "eigenvalues": lob.eigenvalues,
            "max_relative_eigenvalue_error": max_error, "max_relative_residual": rel_res(&lob),
            "seconds_to_1e-3": t3, "seconds_to_1e-6": t6},
        "speedup_to_1e-6": t6.map(|t| t / si.seconds),
    });
    if a.json {
        print_json(&summary);
    } else {
        println!(
            "ridgesim {} bench --modes: λ = {:e}, resolution {} ({} nodes, {} dofs, Hessian nnz {}), {} lowest, {} metric, {} threads",
            super::VERSION,
            config.lambda,
            config.resolution,
            model.sheet().n_nodes(),
            model.n_dofs(),
            model.pattern().nnz(),
            a.count,
            metric.name(),
            base.threads
        );
        println!(
            "  equilibrium (Newton) {:.2} s, Hessian assembly {:.3} s, nested-dissection order {:.3} s",
            relax.seconds, assembly, ordering
        );
        println!(
            "  shift-invert Krylov–Schur: {:.3} s ({} factorisations {:.3} s, {} solves), max ‖Av−λv‖/|λ| {:.1e}, inertia-certified: {}",
            si.seconds,
            si.factorizations,
            si.factor_seconds,
            si.applications,
            rel_res(&si),
            si.certificate.is_some()
        );
        let fmt = |t: Option<f64>| t.map_or(format!("not within {time_limit} s"), |t| format!("{t:.2} s"));
        println!(
            "  baseline LOBPCG (Jacobi):  {:.3} s, {} iterations, {} products, {}/{} converged by residual, max |λ − λ_si|/λ_si {:.1e}",
            lob.seconds, lob.iterations, lob.applications, lob.converged, a.count, max_error
        );
        println!("    all {} eigenvalues to 1e-3: {}; to 1e-6: {}", a.count, fmt(t3), fmt(t6));
        match t6 {
            Some(t) => println!("  speed-up of shift-invert (to 1e-6): {:.0}×", t / si.seconds),
            None => println!("  speed-up of shift-invert (to 1e-6): > {:.0}×", lob.seconds / si.seconds),
        }
        println!("     k   shift-invert        LOBPCG at stop");
        for (j, (l, b)) in si.eigenvalues.iter().zip(&lob.eigenvalues).enumerate() {
            println!("  {:>4}   {l:<18.10e}  {b:<18.10e}", j + 1);
        }
    }
    Ok(())
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() { f64::NAN } else { v[v.len() / 2] }
}

/// AMD against nested dissection for Newton's LDLᵀ (issue 10).
fn factor(a: &BenchArgs) -> Result<(), CliError> {
    use crate::solve::ldlt::SparseLdlt;
    use crate::solve::ordering::nested_dissection;
    let config = a.ridge.config()?;
    let ridge = config.build()?;
    let model = &ridge.model;
    let q = ridge.rest_guess();
    let mut g = vec![0.0; model.n_dofs()];
    let mut h = vec![0.0; model.pattern().nnz()];
    model.energy_gradient_hessian(&q, &mut g, &mut h, HessianKind::Projected);
    let scale = crate::solve::newton::diagonal_scale(model, &h);
    let fail = |e: crate::solve::ldlt::LdltError| CliError::Failed(e.to_string());
    let mut rows = Vec::new();
    for &threads in &a.threads {
        let par = if threads > 1 { faer::Par::rayon(threads) } else { faer::Par::Seq };
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| CliError::Failed(e.to_string()))?;
        let mut t_analyse = [Vec::new(), Vec::new()];
        let mut t_factor = [Vec::new(), Vec::new()];
        let mut fill = [0usize; 2];
        pool.install(|| -> Result<(), CliError> {
            for _ in 0..a.repeat.max(1) {
                for (k, nd) in [false, true].into_iter().enumerate() {
                    let t = Instant::now();
                    let order = nd.then(|| nested_dissection(model));
                    let mut ldlt = SparseLdlt::analyse_ordered(model.pattern().symbolic_ref(), order.as_deref()).map_err(fail)?;
                    t_analyse[k].push(t.elapsed().as_secs_f64());
                    let t = Instant::now();
                    ldlt.factorize(model.pattern().matrix_ref(&h), 1e-8 * scale, par).map_err(fail)?;
                    t_factor[k].push(t.elapsed().as_secs_f64());
                    fill[k] = ldlt.factor_nnz();
                }
            }
            Ok(())
        })?;
        let [aa, an] = t_analyse.map(median);
        let [fa, fnd] = t_factor.map(median);
        rows.push(serde_json::json!({"threads": threads,
            "amd": {"analyse_s": aa, "factor_s": fa, "factor_nnz": fill[0]},
            "nested_dissection": {"analyse_s": an, "factor_s": fnd, "factor_nnz": fill[1]}}));
    }
    let summary = serde_json::json!({"ridgesim_version": super::VERSION, "config": config, "nodes": model.sheet().n_nodes(),
        "dofs": model.n_dofs(), "hessian_nnz": model.pattern().nnz(), "repeat": a.repeat, "timings": rows});
    if a.json {
        print_json(&summary);
    } else {
        println!(
            "ridgesim {} bench --factor: λ = {:e}, resolution {}: {} nodes, {} dofs, Hessian nnz {} (median of {})",
            super::VERSION,
            config.lambda,
            config.resolution,
            model.sheet().n_nodes(),
            model.n_dofs(),
            model.pattern().nnz(),
            a.repeat
        );
        println!("  threads   ordering            analyse      factorise    nnz(L)");
        for r in &rows {
            for (name, key) in [("AMD", "amd"), ("nested dissection", "nested_dissection")] {
                println!(
                    "  {:>7}   {:<18}  {:>8.3} s   {:>8.3} s   {}",
                    r["threads"],
                    name,
                    r[key]["analyse_s"].as_f64().unwrap_or(0.0),
                    r[key]["factor_s"].as_f64().unwrap_or(0.0),
                    r[key]["factor_nnz"]
                );
            }
        }
    }
    Ok(())
}
