//! `ridgesim collapse`: the bisector curvature profiles of several thicknesses at equal
//! Δ·λ^{−2/3}, rescaled (C_⊥·λ^{1/3} against v·λ^{−1/3}), and how well they collapse.

use super::{CliError, RidgeArgs, print_json};
use crate::experiment::{CollapseRun, collapse};
use crate::load::LoadSettings;
use crate::solve::SolveSettings;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct CollapseArgs {
    /// Geometry, mesh and material (--lambda is not used: see --lambdas).
    #[command(flatten)]
    pub ridge: RidgeArgs,
    /// Thicknesses λ compared (comma separated).
    #[arg(long, value_delimiter = ',', default_value = "1.25e-3,5e-4,2.5e-4")]
    pub lambdas: Vec<f64>,
    /// Rescaled loads Δ·λ^{−2/3} at which the profiles are compared (comma separated, each
    /// below every λ's threshold Δ_c·λ^{−2/3}, ≈ 0.5–0.65 on the default mesh).
    #[arg(long, value_delimiter = ',', default_value = "0.25,0.45")]
    pub scaled: Vec<f64>,
    /// The spread is measured on v·λ^{−1/3} ∈ [v_min, v_max]; below ~0.5 the mesh's midpoint
    /// dimple (MODEL.md §3) depresses C_⊥ (its spread at v = 0 is reported separately).
    #[arg(long, default_value_t = 0.5, allow_hyphen_values = true)]
    pub v_min: f64,
    #[arg(long, default_value_t = 2.0, allow_hyphen_values = true)]
    pub v_max: f64,
    /// Output directory: collapse.csv and summary.json.
    #[arg(long, default_value = "out/collapse")]
    pub out: PathBuf,
    #[arg(long)]
    pub json: bool,
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(a: CollapseArgs) -> Result<(), CliError> {
    let base = a.ridge.config()?;
    if a.lambdas.is_empty() || a.scaled.is_empty() {
        return Err(CliError::Input(crate::error::InputError::new("lambdas", "give at least one value each to --lambdas and --scaled")));
    }
    for &l in &a.lambdas {
        crate::config::RidgeConfig { lambda: l, ..base }.validate().map_err(|e| crate::error::InputError::new("lambdas", e.message))?;
    }
    for &s in &a.scaled {
        crate::error::in_range("scaled", s, 1e-6, 10.0)?;
    }
    crate::error::in_range("v-min", a.v_min, 0.0, 100.0)?;
    crate::error::in_range("v-max", a.v_max, a.v_min + 1e-3, 100.0)?;
    let show = !a.quiet && !a.json;
    let mut on_run = |r: &CollapseRun| {
        if show {
            eprintln!(
                "  λ = {:e}: {} nodes, threshold Δ_c·λ^(-2/3) = {}, {:.1} s",
                r.lambda,
                r.nodes,
                r.threshold_scaled_delta.map_or("not reached".into(), |d| format!("{d:.4}")),
                r.seconds
            );
        }
    };
    let t0 = std::time::Instant::now();
    let result = collapse(&base, &a.lambdas, &a.scaled, &LoadSettings::default(), &SolveSettings::default(), a.v_min, a.v_max, &mut on_run)
        .map_err(|e| CliError::Failed(e.to_string()))?;
    let mut csv = String::from("lambda,scaled_delta,v_scaled,curvature_scaled\n");
    for c in &result.curves {
        for (v, k) in c.v_scaled.iter().zip(&c.curvature_scaled) {
            csv += &format!("{:e},{},{},{}\n", c.lambda, c.scaled_delta, v, k);
        }
    }
    super::write_file(&a.out.join("collapse.csv"), &csv)?;
    let summary = serde_json::json!({
        "ridgesim_version": super::VERSION,
        "config": base,
        "lambdas": a.lambdas,
        "scaled": a.scaled,
        "load_settings": LoadSettings::default(),
        "runs": result.runs,
        "spreads": result.spreads,
        "states": result.curves.iter().map(|c| serde_json::json!({
            "lambda": c.lambda, "scaled_delta": c.scaled_delta, "delta": c.delta, "load": c.load, "energy": c.energy,
        })).collect::<Vec<_>>(),
        "seconds": t0.elapsed().as_secs_f64(),
        "profiles_file": "collapse.csv",
    });
    super::write_file(&a.out.join("summary.json"), &serde_json::to_string_pretty(&summary).unwrap_or_default())?;
    if a.json {
        print_json(&summary);
    } else {
        println!(
            "ridgesim {} collapse: dihedral {}°, {} flanks, resolution {}, λ = {:?}, {:.1} s",
            super::VERSION,
            base.dihedral_deg,
            base.flanks.name(),
            base.resolution,
            a.lambdas,
            t0.elapsed().as_secs_f64()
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
    }
    Ok(())
}
