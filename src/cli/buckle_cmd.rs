//! `ridgesim buckle`: push on the vertices until the ridge buckles (MODEL.md §6–7).

use super::{CliError, RidgeArgs, print_json};
use crate::load::{LoadRun, LoadSettings, LoadStep};
use crate::observe::ridge_profile;
use crate::solve::SolveSettings;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct BuckleArgs {
    #[command(flatten)]
    pub ridge: RidgeArgs,
    /// Output directory.
    #[arg(long, default_value = "out/buckle")]
    pub out: PathBuf,
    #[arg(long)]
    pub json: bool,
    #[arg(long)]
    pub quiet: bool,
    /// Initial ratio between successive loads C_P (> 1).
    #[arg(long, default_value_t = 1.5, allow_hyphen_values = true)]
    pub growth: f64,
    /// Relative precision of the threshold load, > 0.
    #[arg(long, default_value_t = 1e-3, allow_hyphen_values = true)]
    pub threshold_tolerance: f64,
    /// Amplitude (units of X) of a seeded random normal imperfection added at rest (0 = none).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub imperfection: f64,
    /// Seed of the imperfection.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print every Newton iteration of every equilibrium on stderr.
    #[arg(long)]
    pub trace: bool,
    /// Most load steps before giving up.
    #[arg(long, default_value_t = 200)]
    pub max_steps: usize,
    /// Record the K lowest Hessian eigenvalues (plain metric, κ/X²) at every equilibrium as
    /// path.csv columns eig_1..eig_K (0 = none, at most 64).
    #[arg(long, default_value_t = 0)]
    pub modes: usize,
    /// Displacement control: also solve for the pre-buckled states at these Δ (comma
    /// separated, 0 < Δ ≤ Δ_c); each writes delta_K.vtu, profile_delta_K.csv, bisector_delta_K.csv.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub at_delta: Vec<f64>,
}

/// Least-squares fit E = E₀ + ½Γ(Δ − Δ₀)² (as a quadratic c₀ + c₁Δ + c₂Δ²).
pub fn quadratic_fit(delta: &[f64], energy: &[f64]) -> Option<(f64, f64, f64)> {
    if delta.len() < 3 {
        return None;
    }
    // Normal equations of the 3-parameter fit, in scaled Δ for conditioning.
    let scale = delta.iter().fold(0.0f64, |m, d| m.max(d.abs())).max(1e-300);
    let mut a = [[0.0; 3]; 3];
    let mut b = [0.0; 3];
    for (d, e) in delta.iter().zip(energy) {
        let x = d / scale;
        let row = [1.0, x, x * x];
        for i in 0..3 {
            b[i] += row[i] * e;
            for j in 0..3 {
                a[i][j] += row[i] * row[j];
            }
        }
    }
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d0 = det(a);
    if d0.abs() < 1e-300 {
        return None;
    }
    let mut c = [0.0; 3];
    for k in 0..3 {
        let mut m = a;
        for i in 0..3 {
            m[i][k] = b[i];
        }
        c[k] = det(m) / d0;
    }
    let (c0, c1, c2) = (c[0], c[1] / scale, c[2] / (scale * scale));
    let gamma = 2.0 * c2;
    let delta0 = -c1 / (2.0 * c2);
    let e0 = c0 - c1 * c1 / (4.0 * c2);
    Some((e0, gamma, delta0))
}

fn step_csv_row(s: &LoadStep, modes: usize) -> String {
    let eig: String = (0..modes).map(|j| s.eigenvalues.get(j).map_or(",".to_string(), |v| format!(",{v:e}"))).collect();
    format!(
        "{:e},{:e},{},{},{},{},{},{},{},{},{:.3},{:.3}{eig}\n",
        s.load,
        s.delta,
        s.energies.bending,
        s.energies.stretching,
        s.energies.potential,
        s.lowest_eigenvalue.map_or(String::from(""), |v| format!("{v:e}")),
        s.stable,
        s.ridge_strain,
        s.buckled,
        s.iterations,
        s.solve_seconds,
        s.eigen_seconds
    )
}

pub fn run(a: BuckleArgs) -> Result<(), CliError> {
    let config = a.ridge.config()?;
    if !(a.growth.is_finite() && a.growth > 1.0 && a.growth <= 100.0) {
        return Err(CliError::Input(crate::error::InputError::new("growth", format!("got {}, allowed 1 < growth ≤ 100", a.growth))));
    }
    crate::error::positive("threshold-tolerance", a.threshold_tolerance)?;
    crate::error::in_range("imperfection", a.imperfection, 0.0, 0.1)?;
    if a.modes > 64 {
        return Err(CliError::Input(crate::error::InputError::new("modes", format!("got {}, allowed 0 ≤ modes ≤ 64", a.modes))));
    }
    let mut ridge = config.build()?;
    let load = LoadSettings {
        growth: a.growth,
        threshold_tolerance: a.threshold_tolerance,
        imperfection: a.imperfection,
        seed: a.seed,
        max_steps: a.max_steps,
        modes: a.modes,
        ..Default::default()
    };
    // LoadRun adds the seeded imperfection of `load` itself.
    let start = ridge.rest_guess();
    let show = !a.quiet && !a.json && std::io::IsTerminal::is_terminal(&std::io::stderr());
    let bar = if show { indicatif::ProgressBar::new_spinner() } else { indicatif::ProgressBar::hidden() };
    let mut on_step = |s: &LoadStep| {
        bar.set_message(format!(
            "C_P = {:.3e}  Δ = {:.4e}  E = {:.5}  {}",
            s.load,
            s.delta,
            s.energies.bending + s.energies.stretching,
            if s.buckled { "buckled" } else { "" }
        ));
        bar.tick();
    };
    let t0 = std::time::Instant::now();
    let (path, at_delta) = {
        let mut run = LoadRun::new(&mut ridge, SolveSettings { progress: a.trace, ..Default::default() }, load, &mut on_step);
        let path = run.run(&start).map_err(|e| CliError::Failed(e.to_string()))?;
        let mut at_delta = Vec::new();
        for &target in &a.at_delta {
            at_delta.push(run.at_delta(&path, target, 1e-4).map_err(|e| CliError::Failed(e.to_string()))?);
        }
        (path, at_delta)
    };
    bar.finish_and_clear();
    let seconds = t0.elapsed().as_secs_f64();
    // path.csv
    let mut csv = String::from(
        "load_cp,delta,energy_bending,energy_stretching,energy_potential,lowest_eigenvalue,stable,ridge_strain_mid,buckled,iterations,solve_seconds,eigen_seconds",
    );
    for j in 1..=a.modes {
        csv += &format!(",eig_{j}");
    }
    csv += "\n";
    csv += &step_csv_row(&path.rest, a.modes);
    for s in &path.steps {
        csv += &step_csv_row(s, a.modes);
    }
    super::write_file(&a.out.join("path.csv"), &csv)?;
    let write_state = |name: &str,
                       s: &LoadStep,
                       ridge: &mut crate::config::Ridge,
                       summary: &serde_json::Value|
     -> Result<crate::observe::RidgeProfile, CliError> {
        ridge.model.load = Some(crate::energy::TipLoad { strength: s.load, centres: crate::load::tip_centres(ridge) });
        let x = ridge.model.sheet.positions(&s.q);
        let profile = ridge_profile(ridge, &s.q, &x);
        let m = crate::solve::Minimized {
            q: s.q.clone(),
            energies: s.energies,
            gradient_norm: f64::NAN,
            iterations: s.iterations,
            last_energy_change: f64::NAN,
            stable: s.stable,
            negative_eigenvalues: 0,
            reason: crate::solve::StopReason::Converged,
            seconds: 0.0,
            history: vec![],
        };
        super::relax_cmd::write_vtu_state(&a.out.join(format!("{name}.vtu")), ridge, &m, summary)?;
        super::write_file(&a.out.join(format!("profile_{name}.csv")), &profile.ridge_csv())?;
        super::write_file(&a.out.join(format!("bisector_{name}.csv")), &profile.bisector_csv())?;
        Ok(profile)
    };
    let meta = serde_json::json!({"ridgesim_version": super::VERSION, "config": config, "load": load});
    let rest_profile = write_state("rest", &path.rest, &mut ridge, &meta)?;
    let e_rest = path.rest.energies.bending + path.rest.energies.stretching;
    let mut summary = serde_json::json!({
        "ridgesim_version": super::VERSION,
        "config": config,
        "load_settings": load,
        "nodes": ridge.model.sheet.n_nodes(),
        "rest": { "energy": e_rest, "energies": path.rest.energies, "ridge_width": rest_profile.ridge_width(), "max_ratio": rest_profile.max_ratio() },
        "steps": path.steps.len(),
        "seconds": seconds,
        "buckled": path.buckled.is_some(),
    });
    let (Some(ti), Some(bi)) = (path.threshold, path.buckled) else {
        let text = serde_json::to_string_pretty(&summary).unwrap_or_default();
        super::write_file(&a.out.join("summary.json"), &text)?;
        return Err(CliError::Failed(format!(
            "the ridge did not buckle within {} load steps (last C_P = {:e}); the path was written to {}/path.csv",
            path.steps.len(),
            path.steps.last().map_or(0.0, |s| s.load),
            a.out.display()
        )));
    };
    let th = &path.steps[ti];
    let bk = &path.steps[bi];
    let th_profile = write_state("threshold", th, &mut ridge, &meta)?;
    let bk_profile = write_state("buckled", bk, &mut ridge, &meta)?;
    let e_c = th.energies.bending + th.energies.stretching;
    let pre: Vec<&LoadStep> = path.steps[..=ti].iter().filter(|s| !s.buckled).collect();
    let fit = quadratic_fit(
        &pre.iter().map(|s| s.delta).collect::<Vec<_>>(),
        &pre.iter().map(|s| s.energies.bending + s.energies.stretching).collect::<Vec<_>>(),
    );
    summary["threshold"] = serde_json::json!({
        "load": th.load, "delta": th.delta, "energy": e_c, "energies": th.energies, "max_ratio": th_profile.max_ratio(),
        "ridge_strain_mid": th.ridge_strain, "lowest_eigenvalue": th.lowest_eigenvalue, "load_precision": bk.load / th.load - 1.0,
        "eigenvalues": th.eigenvalues,
    });
    summary["buckled_state"] = serde_json::json!({"load": bk.load, "delta": bk.delta, "energy": bk.energies.bending + bk.energies.stretching, "energies": bk.energies, "ridge_strain_mid": bk.ridge_strain});
    summary["energy_ratio"] = serde_json::json!(e_c / e_rest);
    summary["buckle_position"] = serde_json::json!(bk_profile.buckle_position());
    if let Some((e0, gamma, delta0)) = fit {
        summary["gamma"] = serde_json::json!(gamma);
        summary["delta0"] = serde_json::json!(delta0);
        summary["fit_e0"] = serde_json::json!(e0);
        // How well the quadratic form fits: rms residual relative to E₀, over the fitted states.
        let rms = (pre
            .iter()
            .map(|s| (s.energies.bending + s.energies.stretching - e0 - 0.5 * gamma * (s.delta - delta0).powi(2)).powi(2))
            .sum::<f64>()
            / pre.len().max(1) as f64)
            .sqrt();
        summary["fit_rms_relative"] = serde_json::json!(rms / e_rest);
    }
    let mut controlled = Vec::new();
    for (k, (s, &target)) in at_delta.iter().zip(&a.at_delta).enumerate() {
        let profile = write_state(&format!("delta_{k}"), s, &mut ridge, &meta)?;
        controlled.push(serde_json::json!({
            "target": target, "delta": s.delta, "delta_scaled": s.delta * config.lambda.powf(-2.0 / 3.0), "load": s.load,
            "energy": s.energies.bending + s.energies.stretching, "energies": s.energies, "ridge_strain_mid": s.ridge_strain,
            "max_ratio": profile.max_ratio(), "ridge_width": profile.ridge_width(),
            "files": [format!("delta_{k}.vtu"), format!("profile_delta_{k}.csv"), format!("bisector_delta_{k}.csv")],
        }));
    }
    summary["at_delta"] = serde_json::json!(controlled);
    let text = serde_json::to_string_pretty(&summary).unwrap_or_default();
    super::write_file(&a.out.join("summary.json"), &text)?;
    if a.json {
        print_json(&summary);
    } else {
        println!(
            "ridgesim {} buckle: λ = {:e}, dihedral {}°, {} flanks, resolution {} ({} nodes), {} load steps, {:.1} s",
            super::VERSION,
            config.lambda,
            config.dihedral_deg,
            config.flanks.name(),
            config.resolution,
            ridge.model.sheet.n_nodes(),
            path.steps.len(),
            seconds
        );
        println!("  rest:      E₀ = {e_rest:.6}");
        println!(
            "  threshold: C_P = {:.4e}  Δ_c = {:.5e}  E_c = {e_c:.6}  E_c/E₀ = {:.4}  max |ε|/(hC) = {:.3} (cylinder 0.61)",
            th.load,
            th.delta,
            e_c / e_rest,
            th_profile.max_ratio()
        );
        println!(
            "  buckled:   E = {:.6}  ridge strain {:.3e} (threshold {:.3e})  new ridge at {:.3} of the length from a vertex",
            bk.energies.bending + bk.energies.stretching,
            bk.ridge_strain,
            th.ridge_strain,
            bk_profile.buckle_position()
        );
        if let Some((_, gamma, delta0)) = fit {
            println!(
                "  fit E = E₀ + ½Γ(Δ−Δ₀)²: Γ = {gamma:.4e}, Δ₀ = {delta0:.4e}, rms residual {:.2e} E₀",
                summary["fit_rms_relative"].as_f64().unwrap_or(f64::NAN)
            );
        }
        for s in &at_delta {
            println!(
                "  at Δ = {:.5e} (Δ·λ^(-2/3) = {:.4}): C_P = {:.4e}  E = {:.6}  ridge strain {:.3e}",
                s.delta,
                s.delta * config.lambda.powf(-2.0 / 3.0),
                s.load,
                s.energies.bending + s.energies.stretching,
                s.ridge_strain
            );
        }
        println!("  wrote {}/summary.json, path.csv, profile_*.csv, bisector_*.csv, rest/threshold/buckled .vtu", a.out.display());
    }
    Ok(())
}
