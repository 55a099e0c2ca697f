//! `ridgesim collapse`: the bisector curvature profiles of several thicknesses at equal
//! Δ·λ^{−2/3}, rescaled (C_⊥·λ^{1/3} against v·λ^{−1/3}), and how well they collapse.

use super::{CliError, RidgeArgs, ThreadArgs, print_json};
use crate::config::RidgeConfig;
use crate::experiment::{CollapseRun, collapse};
use crate::load::LoadSettings;
use crate::solve::SolveSettings;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct CollapseArgs {
    /// Geometry, mesh and material (--lambda is not used: see --lambdas).
    #[command(flatten)]
    pub ridge: RidgeArgs,
    #[command(flatten)]
    pub threads: ThreadArgs,
    /// Thicknesses λ compared (comma separated, no repeats).
    #[arg(long, value_delimiter = ',', default_value = "1.25e-3,5e-4,2.5e-4", allow_hyphen_values = true)]
    pub lambdas: Vec<f64>,
    /// Rescaled loads Δ·λ^{−2/3} at which the profiles are compared (comma separated, no
    /// repeats, each below every λ's threshold Δ_c·λ^{−2/3}, ≈ 0.26–0.32 on the default mesh; Δ per vertex).
    #[arg(long, value_delimiter = ',', default_value = "0.125,0.225", allow_hyphen_values = true)]
    pub scaled: Vec<f64>,
    /// The spread is measured on v·λ^{−1/3} ∈ [v_min, v_max]; below ~0.5 the mesh's midpoint
    /// dimple (docs/model.md §3) depresses C_⊥ (its spread at v = 0 is reported separately).
    #[arg(long, default_value_t = 0.5, allow_hyphen_values = true)]
    pub v_min: f64,
    /// Upper end of the spread's range, v_min < v_max ≤ 100.
    #[arg(long, default_value_t = 2.0, allow_hyphen_values = true)]
    pub v_max: f64,
    /// Output directory: collapse.csv and summary.json.
    #[arg(long, default_value = "out/collapse")]
    pub out: PathBuf,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(a: CollapseArgs) -> Result<(), CliError> {
    let base = a.ridge.config()?;
    crate::error::list("lambdas", &a.lambdas, |l| {
        RidgeConfig { lambda: l, resolution: a.ridge.resolution_for(l), ..base }.validate().map(|_| l)
    })?;
    crate::error::list("scaled", &a.scaled, |s| crate::error::in_range("scaled", s, 1e-6, 10.0))?;
    if a.lambdas.is_empty() || a.scaled.is_empty() {
        return Err(super::input("lambdas", "give at least one value each to --lambdas and --scaled"));
    }
    crate::error::in_range("v-min", a.v_min, 0.0, 100.0)?;
    crate::error::in_range("v-max", a.v_max, a.v_min + 1e-3, 100.0)?;
    let _output_lock = super::prepare_output_dir(&a.out)?;
    let show = !a.quiet && !a.json;
    let mut on_run = |r: &CollapseRun| {
        if show {
            let th = r.threshold_scaled_delta.map_or("not reached".into(), |d| format!("{d:.4}"));
            eprintln!("  λ = {:e}: {} nodes, threshold Δ_c·λ^(-2/3) = {th}, {:.1} s", r.lambda, r.nodes, r.seconds);
        }
    };
    let t0 = std::time::Instant::now();
    let (load, solve) = (LoadSettings::default(), SolveSettings { threads: a.threads.count(), ..Default::default() });
    let result = a.threads.run(|| collapse(&base, &a.lambdas, &a.scaled, &load, &solve, a.v_min, a.v_max, &mut on_run))??;
    let summary = result.summary(&base, &a.lambdas, &a.scaled, &load, t0.elapsed().as_secs_f64());
    let context = serde_json::json!({ "config": base, "lambdas": a.lambdas, "scaled": a.scaled, "load_settings": load });
    let mut set = super::begin(&a.out)?;
    set.write_csv("collapse.csv", &result.csv(), &context)?;
    set.write_json("summary.json", &summary)?;
    super::commit(set)?;
    if a.json {
        print_json(&summary);
        return Ok(());
    }
    println!(
        "ridgesim {} collapse: dihedral {}°, {} flanks, resolution {}, λ = {:?}, {:.1} s",
        crate::VERSION,
        base.dihedral_deg,
        base.flanks.name(),
        base.resolution,
        a.lambdas,
        summary.seconds
    );
    for s in &result.spreads {
        println!(
            "  Δ·λ^(-2/3) = {}: spread of C_⊥·λ^(1/3) over v·λ^(-1/3) ∈ [{}, {}]: max {:.1}%; peaks {:.1}% apart at v·λ^(-1/3) = {:.2?}; at the ridge-line {:.1}%",
            s.scaled_delta,
            s.v_min,
            s.v_max,
            100.0 * s.max_relative_spread,
            100.0 * s.peak_spread,
            s.peak_positions,
            100.0 * s.spread_at_ridge
        );
    }
    println!("  wrote {}/collapse.csv, summary.json", a.out.display());
    Ok(())
}
