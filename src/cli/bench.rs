//! `ridgesim bench`: options, their validation and the printing; the benchmarks themselves are
//! [`crate::bench`].

use super::{CliError, RidgeArgs, input, print_json};
use crate::bench::{AssemblyBench, FactorBench, ModesBench, ScaleBench, SolverBench};
use crate::modes::Metric;
use crate::solve::Method;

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
    /// shift-invert Krylov–Schur, by shift-invert block Lanczos (the default of `modes`) and by the
    /// baseline without shift-invert (Jacobi-preconditioned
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
    /// symbolic analysis + numeric LDLᵀ (the first and a repeated one, as in Newton), with faer's
    /// AMD ordering and with METIS's nested dissection (Newton's), side by side (alternating,
    /// --repeat times each, median); with nnz(L), the Gflop of one factorisation and the rate.
    #[arg(long, conflicts_with_all = ["solvers", "modes"])]
    pub factor: bool,
    /// Instead of assembly: how far one mesh scales here — build, one gradient, one Hessian, the
    /// symbolic analysis and one numeric LDLᵀ (Newton's first step), each with its wall time and
    /// the peak resident memory after it, on the first --threads count. The factorisation is
    /// skipped, with the memory it would need, when the process would exceed --memory-budget.
    #[arg(long, conflicts_with_all = ["solvers", "modes", "factor"])]
    pub scale: bool,
    /// Peak memory the process may reach with the numeric factorisation of --scale, in GB,
    /// 0.1 ≤ GB ≤ 100000 (default: 80% of the memory available at the start).
    #[arg(long, requires = "scale")]
    pub memory_budget: Option<f64>,
}

/// Check every option before computing: thread counts 1..=256 each, repeat ≥ 1, and the options
/// of the mode asked for.
fn check(a: &BenchArgs) -> Result<(), CliError> {
    for (i, &t) in a.threads.iter().enumerate() {
        if !(1..=256).contains(&t) {
            return Err(input("threads", format!("item {} ({t}): allowed 1 ≤ threads ≤ 256", i + 1)));
        }
    }
    if a.repeat < 1 {
        return Err(input("repeat", "got 0, must be ≥ 1"));
    }
    if a.solvers || a.modes {
        crate::error::positive("time-limit", time_limit(a))?;
    }
    if let Some(gb) = a.memory_budget {
        crate::error::in_range("memory-budget", gb, 0.1, 1e5)?;
    }
    if a.modes && !(1..=200).contains(&a.count) {
        return Err(input("count", format!("got {}, allowed 1 ≤ count ≤ 200", a.count)));
    }
    Ok(())
}

fn time_limit(a: &BenchArgs) -> f64 {
    a.time_limit.unwrap_or(if a.modes { 60.0 } else { 300.0 })
}

/// The --baselines list, each one named in an error as `baselines`.
fn baselines(a: &BenchArgs) -> Result<Vec<Method>, CliError> {
    a.baselines.iter().map(|m| m.parse().map_err(|e: crate::error::InputError| input("baselines", e.message))).collect()
}

/// JSON with its keys sorted, as `ridgesim bench` has always written them.
fn print_sorted(v: &impl serde::Serialize) {
    print_json(&serde_json::to_value(v).unwrap_or_default());
}

pub fn run(a: BenchArgs) -> Result<(), CliError> {
    check(&a)?;
    let config = a.ridge.config()?;
    if a.solvers {
        let r = crate::bench::solvers(&config, &baselines(&a)?, time_limit(&a))?;
        if a.json { print_sorted(&r) } else { print_solvers(&r) }
    } else if a.modes {
        let metric: Metric = a.metric.parse()?;
        let r = crate::bench::modes(&config, a.count, metric, time_limit(&a))?;
        if a.json { print_sorted(&r) } else { print_modes(&r) }
    } else if a.factor {
        let r = crate::bench::factor(&config, &a.threads, a.repeat)?;
        if a.json { print_sorted(&r) } else { print_factor(&r) }
    } else if a.scale {
        let budget = match a.memory_budget {
            Some(gb) => Some((gb * 1e9) as u64),
            None => crate::bench::available_memory_bytes().map(|b| b / 5 * 4),
        };
        let r = crate::bench::scale(&config, a.threads[0], budget)?;
        if a.json { print_sorted(&r) } else { print_scale(&r) }
    } else {
        let r = crate::bench::assembly(&config, &a.threads, a.repeat)?;
        if a.json { print_sorted(&r) } else { print_assembly(&r, a.repeat) }
    }
    Ok(())
}

fn print_assembly(r: &AssemblyBench, repeat: usize) {
    let c = &r.config;
    println!(
        "ridgesim {} bench: λ = {:e}, resolution {}: {} nodes, {} dofs, Hessian nnz {} ({} node partitions), set-up {:.3} s",
        r.ridgesim_version, c.lambda, c.resolution, r.nodes, r.dofs, r.hessian_nnz, r.partitions, r.setup_s
    );
    println!("  threads   energy      energy+grad   energy+grad+Hessian   (best of {repeat})");
    for t in &r.timings {
        println!(
            "  {:>7}   {:>8.2} ms  {:>9.2} ms   {:>12.2} ms",
            t.threads,
            t.energy_s * 1e3,
            t.energy_gradient_s * 1e3,
            t.energy_gradient_hessian_s * 1e3
        );
    }
}

fn print_solvers(r: &SolverBench) {
    println!(
        "ridgesim {} bench --solvers: λ = {:e}, resolution {} ({} nodes), target |g| = {:.2e}, limit {} s",
        r.ridgesim_version, r.config.lambda, r.config.resolution, r.nodes, r.target_gradient_norm, r.time_limit_s
    );
    println!("  method   seconds     iterations   |g|         energy          converged   Newton speed-up");
    for m in &r.runs {
        let speed = m.speedup_of_newton.map_or("—".to_string(), |s| format!("{}{s:.0}×", if m.converged { "" } else { "> " }));
        let name = format!("{:?}", m.method).to_lowercase();
        println!(
            "  {name:<7}  {:>9.2}  {:>11}   {:.2e}    {:.10}   {:<9}   {speed}",
            m.seconds, m.iterations, m.gradient_norm, m.energy, m.converged
        );
    }
}

fn print_modes(r: &ModesBench) {
    let (si, lob) = (&r.shift_invert, &r.baseline);
    println!(
        "ridgesim {} bench --modes: λ = {:e}, resolution {} ({} nodes, {} dofs, Hessian nnz {}), {} lowest, {} metric, {} threads",
        r.ridgesim_version,
        r.config.lambda,
        r.config.resolution,
        r.nodes,
        r.dofs,
        r.hessian_nnz,
        r.count,
        r.metric.name(),
        r.threads
    );
    println!(
        "  equilibrium (Newton) {:.2} s, Hessian assembly {:.3} s, nested-dissection order {:.3} s",
        r.relax_s, r.hessian_assembly_s, r.ordering_s
    );
    println!(
        "  shift-invert Krylov–Schur: {:.3} s ({} factorisations {:.3} s, {} solves), max ‖Av−λv‖/|λ| {:.1e}, inertia-certified: {}",
        si.seconds,
        si.factorizations,
        si.factor_seconds,
        si.solves,
        si.max_relative_residual,
        si.certificate.is_some()
    );
    let b = &r.block;
    println!(
        "  shift-invert block Lanczos: {:.3} s ({} factorisations {:.3} s, {} solves in blocks of {}), max ‖Av−λv‖/|λ| {:.1e}, inertia-certified: {}",
        b.seconds,
        b.factorizations,
        b.factor_seconds,
        b.solves,
        r.count,
        b.max_relative_residual,
        b.certificate.is_some()
    );
    let fmt = |t: Option<f64>| t.map_or(format!("not within {} s", lob.time_limit_s), |t| format!("{t:.2} s"));
    println!(
        "  baseline LOBPCG (Jacobi):  {:.3} s, {} iterations, {} products, {}/{} converged by residual, max |λ − λ_si|/λ_si {:.1e}",
        lob.seconds, lob.iterations, lob.products, lob.converged_by_residual, r.count, lob.max_relative_eigenvalue_error
    );
    println!("    all {} eigenvalues to 1e-3: {}; to 1e-6: {}", r.count, fmt(lob.seconds_to_1e_3), fmt(lob.seconds_to_1e_6));
    match r.speedup_to_1e_6 {
        Some(s) => println!("  speed-up of shift-invert (to 1e-6): {s:.0}×"),
        None => println!("  speed-up of shift-invert (to 1e-6): > {:.0}×", lob.seconds / si.seconds),
    }
    println!("     k   shift-invert        LOBPCG at stop");
    for (j, (l, b)) in si.eigenvalues.iter().zip(&lob.eigenvalues).enumerate() {
        println!("  {:>4}   {l:<18.10e}  {b:<18.10e}", j + 1);
    }
}

fn print_factor(r: &FactorBench) {
    println!(
        "ridgesim {} bench --factor: λ = {:e}, resolution {}: {} nodes, {} dofs, Hessian nnz {} (median of {})",
        r.ridgesim_version, r.config.lambda, r.config.resolution, r.nodes, r.dofs, r.hessian_nnz, r.repeat
    );
    println!("  threads   ordering            analyse      factorise    again        nnz(L)      Gflop   Gflop/s (again)   of dense peak");
    for t in &r.timings {
        for (name, o) in [("AMD", &t.amd), ("nested dissection", &t.nested_dissection)] {
            let rate = o.factor_flops / 1e9 / o.refactor_s;
            println!(
                "  {:>7}   {:<18}  {:>8.3} s   {:>8.3} s   {:>8.3} s   {:<10}  {:>6.1}   {:>6.1}            {:>5.1}%",
                t.threads,
                name,
                o.analyse_s,
                o.factor_s,
                o.refactor_s,
                o.factor_nnz,
                o.factor_flops / 1e9,
                rate,
                100.0 * rate / t.dense_peak_gflops
            );
        }
        println!(
            "  {:>7}   dense peak: {:.1} Gflop/s (faer's dense product at n = {})",
            t.threads,
            t.dense_peak_gflops,
            crate::bench::DENSE_PEAK_SIZE
        );
    }
}

fn print_scale(r: &ScaleBench) {
    let gb = |b: u64| b as f64 / 1e9;
    println!(
        "ridgesim {} bench --scale: λ = {:e}, resolution {}: {} nodes, {} dofs, Hessian nnz {}, {} thread(s)",
        r.ridgesim_version, r.config.lambda, r.config.resolution, r.nodes, r.dofs, r.hessian_nnz, r.threads
    );
    println!(
        "  LDLᵀ factor (nested dissection): {} entries; the numeric factorisation needs {:.2} GB more{}",
        r.factor_nnz,
        gb(r.factor_bytes),
        r.memory_budget_bytes.map_or(String::new(), |b| format!(" (budget for the process {:.1} GB)", gb(b)))
    );
    println!("  stage                          wall         peak memory");
    for s in &r.stages {
        let wall = s.seconds.map_or("skipped".to_string(), |t| format!("{t:.3} s"));
        let mem = s.peak_rss_bytes.map_or("—".to_string(), |b| format!("{:.2} GB", gb(b)));
        println!("  {:<30} {:>10}   {:>10}{}", s.stage, wall, mem, s.skipped.as_ref().map_or(String::new(), |w| format!("   ({w})")));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    fn args(extra: &[&str]) -> BenchArgs {
        #[derive(clap::Parser)]
        struct P {
            #[command(flatten)]
            b: BenchArgs,
        }
        P::try_parse_from(std::iter::once("bench").chain(extra.iter().copied())).unwrap().b
    }

    fn field(e: CliError) -> String {
        match e {
            crate::Error::Input(e) => e.field,
            e => panic!("not bad input: {e}"),
        }
    }

    #[test]
    fn bad_options_are_input_errors_naming_the_option_before_computing() {
        assert!(check(&args(&[])).is_ok());
        assert_eq!(field(run(args(&["--threads", "1,0"])).unwrap_err()), "threads");
        assert_eq!(field(run(args(&["--threads", "257"])).unwrap_err()), "threads");
        assert_eq!(field(run(args(&["--repeat", "0"])).unwrap_err()), "repeat");
        assert_eq!(field(run(args(&["--modes", "--count", "0"])).unwrap_err()), "count");
        assert_eq!(field(run(args(&["--modes", "--time-limit", "-1"])).unwrap_err()), "time-limit");
        assert_eq!(field(run(args(&["--solvers", "--time-limit", "0"])).unwrap_err()), "time-limit");
        assert_eq!(field(run(args(&["--solvers", "--baselines", "bfgs"])).unwrap_err()), "baselines");
        assert_eq!(field(run(args(&["--modes", "--metric", "weird"])).unwrap_err()), "metric");
        assert_eq!(field(run(args(&["--scale", "--memory-budget", "0"])).unwrap_err()), "memory-budget");
    }
}
