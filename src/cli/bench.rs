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
    /// Wall-clock limit per baseline run in seconds (with --solvers).
    #[arg(long, default_value_t = 300.0)]
    pub time_limit: f64,
    /// Baselines to run with --solvers (comma separated: lbfgs, cg).
    #[arg(long, value_delimiter = ',', default_value = "lbfgs,cg")]
    pub baselines: Vec<String>,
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
    let config = a.ridge.config()?;
    let t0 = Instant::now();
    let ridge = config.build().map_err(|e| CliError::Input(e.to_string()))?;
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
            let mut h = vec![0.0; model.pattern.nnz()];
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
        "nodes": model.sheet.n_nodes(),
        "triangles": model.sheet.mesh.triangles.len(),
        "dofs": n,
        "hessian_nnz": model.pattern.nnz(),
        "colors": model.pattern.colors.len(),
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
            model.sheet.n_nodes(),
            n,
            model.pattern.nnz(),
            model.pattern.colors.len(),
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
    crate::error::positive("time-limit", a.time_limit)?;
    let ridge = config.build().map_err(|e| CliError::Input(e.to_string()))?;
    let q0 = ridge.rest_guess();
    let newton = crate::solve::newton::minimize(&ridge.model, &q0, &SolveSettings::default(), &Default::default())
        .map_err(|e| CliError::Failed(format!("newton: {e}")))?;
    let target = newton.gradient_norm.max(SolveSettings::default().tolerance);
    let mut rows = vec![serde_json::json!({"method": "newton", "seconds": newton.seconds, "iterations": newton.iterations,
        "gradient_norm": newton.gradient_norm, "energy": newton.energies.total, "converged": true, "stable": newton.stable})];
    let methods: Vec<Method> = a.baselines.iter().map(|m| m.parse()).collect::<Result<_, _>>()?;
    for method in methods {
        let settings = SolveSettings { tolerance: target, max_iterations: usize::MAX, time_limit: a.time_limit, ..Default::default() };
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
    let summary = serde_json::json!({"ridgesim_version": super::VERSION, "config": config, "nodes": ridge.model.sheet.n_nodes(),
        "target_gradient_norm": target, "time_limit_s": a.time_limit, "runs": rows});
    if a.json {
        print_json(&summary);
    } else {
        println!(
            "ridgesim {} bench --solvers: λ = {:e}, resolution {} ({} nodes), target |g| = {:.2e}, limit {} s",
            super::VERSION,
            config.lambda,
            config.resolution,
            ridge.model.sheet.n_nodes(),
            target,
            a.time_limit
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
