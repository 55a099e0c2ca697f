//! `ridgesim relax`: the resting ridge, certified (MODEL.md §5), and the resting-ridge study.

use super::{CliError, RidgeArgs, print_json};
use crate::config::{Ridge, RidgeConfig};
use crate::io::vtu::{DataArray, write_vtu};
use crate::solve::{Method, MinimizeError, Minimized, SolveSettings};
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct RelaxArgs {
    #[command(flatten)]
    pub ridge: RidgeArgs,
    /// Minimiser: newton (certified line-search Newton, default), trust (certified trust-region
    /// Newton), cg or lbfgs (the baselines, the paper's method).
    #[arg(long, default_value = "newton")]
    pub method: String,
    /// Stop when the reduced gradient norm (units κ/X) is below this, > 0.
    #[arg(long, default_value_t = 1e-7, allow_hyphen_values = true)]
    pub tolerance: f64,
    /// Iteration limit.
    #[arg(long, default_value_t = 500)]
    pub max_iterations: usize,
    /// Starting state: outward (sharp fold with the flanks displaced outward, the default), sharp
    /// (the plain sharp fold), or both (relax from each, keep the lower certified minimum).
    #[arg(long, default_value = "outward")]
    pub start: String,
    /// Relax directly from the start guess (no coarse-mesh or thickness continuation).
    #[arg(long)]
    pub no_continuation: bool,
    /// Output directory: summary.json and sheet.vtu.
    #[arg(long, default_value = "out/relax")]
    pub out: PathBuf,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
    /// Resting-ridge study: relax at each of --lambdas (and at resolution + 1) and fit E ∝ λ^b.
    #[arg(long)]
    pub sweep: bool,
    /// λ values of the study (comma separated).
    #[arg(long, value_delimiter = ',', default_value = "1.25e-3,4e-4,1.25e-4,4e-5,1.77e-5,5e-6,1e-6")]
    pub lambdas: Vec<f64>,
    /// In the study, skip the refinement column.
    #[arg(long)]
    pub no_refine: bool,
    /// In the study, reuse the rows already in OUT/sweep.json (same configuration and method).
    #[arg(long)]
    pub resume: bool,
}

/// Where a relaxation starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Start {
    Outward,
    Sharp,
    Both,
}

impl std::str::FromStr for Start {
    type Err = crate::error::InputError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "outward" => Ok(Start::Outward),
            "sharp" => Ok(Start::Sharp),
            "both" => Ok(Start::Both),
            _ => Err(crate::error::InputError::new("start", format!("got '{s}', allowed: outward, sharp, both"))),
        }
    }
}

fn relax_from(ridge: &Ridge, q0: &[f64], method: Method, settings: &SolveSettings) -> Result<Minimized, MinimizeError> {
    match method {
        Method::Newton => crate::solve::newton::minimize(&ridge.model, q0, settings, &Default::default()),
        Method::Trust | Method::Cg | Method::Lbfgs => crate::solve::baseline(&ridge.model, q0, settings, method),
    }
}

/// The thinnest sheet of the paper's study (its fit range ends here).
pub const PAPER_THINNEST: f64 = 1.77e-5;

/// Finish on `ridge` from a relaxation of `other` (same geometry, another mesh or thickness),
/// interpolated. A first run that stopped short still gives a good start: its last state is used.
/// Iterations and time of both runs add up.
fn finish_from(
    ridge: &Ridge,
    other: &Ridge,
    first: Result<Minimized, MinimizeError>,
    method: Method,
    settings: &SolveSettings,
) -> Result<Minimized, MinimizeError> {
    let first = match first {
        Ok(f) => f,
        Err(e) => match e.last_state() {
            Some(s) => s.clone(),
            None => return Err(e),
        },
    };
    let mut m = relax_from(ridge, &ridge.interpolate_from(other, &first.q), method, settings)?;
    m.iterations += first.iterations;
    m.seconds += first.seconds;
    Ok(m)
}

/// Below this λ the default relaxation starts from a relaxed thicker sheet.
pub const LAMBDA_CONTINUATION_BELOW: f64 = 8e-6;
/// Ratio of successive thicknesses in that continuation.
pub const LAMBDA_STEP: f64 = 2.2;

/// Relax a ridge. The resting ridge is multistable: besides the rest state with the flanks
/// displaced outward (MODEL.md §5) there is a branch with the flanks displaced inward, lower only
/// for thick sheets (λ ≳ 5e-3); `Start::Both` relaxes from each start and keeps the lower.
/// With `continuation`, Newton from the outward start first relaxes on a mesh of half the
/// resolution and finishes on this one (2–3× faster at λ = 1e-4, same minimum).
pub fn relax(
    ridge: &Ridge,
    method: Method,
    settings: &SolveSettings,
    start: Start,
    continuation: bool,
) -> Result<Minimized, MinimizeError> {
    let newton_like = matches!(method, Method::Newton | Method::Trust);
    match start {
        Start::Outward if continuation && newton_like && ridge.config.lambda < LAMBDA_CONTINUATION_BELOW => {
            // Thickness continuation: start from the resting ridge relaxed at λ × LAMBDA_STEP
            // (recursively), interpolated onto this mesh. From the guess alone Newton crawls along
            // the soft flank modes for hundreds of iterations at λ ≲ 5e-6.
            let thick_config = RidgeConfig { lambda: ridge.config.lambda * LAMBDA_STEP, ..ridge.config };
            let thick = thick_config.build().map_err(|e| MinimizeError::Linear(format!("thicker sheet: {e}")))?;
            finish_from(ridge, &thick, relax(&thick, method, settings, start, continuation), method, settings)
        }
        Start::Outward if continuation && newton_like && ridge.config.resolution > 2 => {
            // Mesh continuation: relax on a coarser mesh first (cheap factorisations), then
            // finish on this one from the interpolated state.
            let coarse_config = RidgeConfig { resolution: (ridge.config.resolution / 2).max(1), ..ridge.config };
            let coarse = coarse_config.build().map_err(|e| MinimizeError::Linear(format!("coarse mesh: {e}")))?;
            finish_from(ridge, &coarse, relax_from(&coarse, &coarse.rest_guess(), method, settings), method, settings)
        }
        Start::Outward => relax_from(ridge, &ridge.rest_guess(), method, settings),
        Start::Sharp => relax_from(ridge, &vec![0.0; ridge.model.n_dofs()], method, settings),
        Start::Both => {
            let a = relax_from(ridge, &ridge.rest_guess(), method, settings)?;
            let b = relax_from(ridge, &vec![0.0; ridge.model.n_dofs()], method, settings)?;
            let (mut best, other) = if b.energies.total < a.energies.total { (b, a) } else { (a, b) };
            best.iterations += other.iterations;
            best.seconds += other.seconds;
            Ok(best)
        }
    }
}

fn summary_json(
    ridge: &Ridge,
    m: &Minimized,
    method: Method,
    settings: &SolveSettings,
    start: Start,
    continuation: bool,
    converged: bool,
) -> serde_json::Value {
    let x = ridge.model.sheet.positions(&m.q);
    let obs = crate::observe::ridge_observables(ridge, &x);
    let c = &ridge.config;
    let profile = crate::observe::ridge_profile(ridge, &m.q, &x);
    let (mid_strain, mid_curvature) = profile.near_midpoint();
    serde_json::json!({
        "ridge_width": profile.ridge_width(),
        "sag": crate::observe::sag(ridge, &x),
        "midpoint_strain": mid_strain,
        "midpoint_strain_scaled": mid_strain * c.lambda.powf(-2.0 / 3.0),
        "midpoint_curvature": mid_curvature,
        "midpoint_curvature_scaled": mid_curvature * c.lambda.cbrt(),
        "ridgesim_version": super::VERSION,
        "config": c,
        "solver": { "method": method, "settings": settings, "start": start, "continuation": continuation },
        "lambda": c.lambda,
        "dihedral_deg": c.dihedral_deg,
        "flanks": c.flanks,
        "resolution": c.resolution,
        "nodes": ridge.model.sheet.n_nodes(),
        "triangles": ridge.model.sheet.mesh.triangles.len(),
        "dofs": ridge.model.n_dofs(),
        "energy": m.energies,
        "bending_to_stretching": m.energies.bending / m.energies.stretching,
        "vertex_distance": obs.vertex_distance,
        "vertex_insets": obs.insets,
        "flank_displacement": obs.flank_displacement,
        "thickness_h": ridge.model.material.thickness(),
        "gradient_norm": m.gradient_norm,
        "last_energy_change": m.last_energy_change,
        "stable": m.stable,
        "negative_eigenvalues": m.negative_eigenvalues,
        "converged": converged,
        "reason": m.reason,
        "iterations": m.iterations,
        "seconds": m.seconds,
        "mesh_file": "sheet.vtu",
    })
}

/// Write sheet.vtu (positions, displacement, per-triangle fields) and summary.json.
pub fn write_state(dir: &Path, ridge: &Ridge, m: &Minimized, summary: &serde_json::Value) -> Result<(), CliError> {
    write_vtu_state(&dir.join("sheet.vtu"), ridge, m, summary)?;
    let text = serde_json::to_string_pretty(summary).unwrap_or_default();
    super::write_file(&dir.join("summary.json"), &text)?;
    Ok(())
}

/// One state as a .vtu: positions, displacement, per-triangle energy densities, strain, curvature.
pub fn write_vtu_state(path: &Path, ridge: &Ridge, m: &Minimized, summary: &serde_json::Value) -> Result<(), CliError> {
    let sheet = &ridge.model.sheet;
    let x = sheet.positions(&m.q);
    let f = ridge.model.triangle_fields(&m.q);
    let mut vtu = super::mesh_cmd::sheet_vtu(sheet, &x, summary);
    vtu.point_data.push(DataArray {
        name: "displacement".into(),
        components: 3,
        values: x.iter().zip(&sheet.x0).flat_map(|(a, b)| crate::vec3::sub(*a, *b)).collect(),
    });
    let total: Vec<f64> = f.bending_density.iter().zip(&f.stretching_density).map(|(a, b)| a + b).collect();
    vtu.cell_data.extend([
        DataArray { name: "bending_density".into(), components: 1, values: f.bending_density },
        DataArray { name: "stretching_density".into(), components: 1, values: f.stretching_density },
        DataArray { name: "energy_density".into(), components: 1, values: total },
        DataArray { name: "strain".into(), components: 3, values: f.strain.iter().flatten().copied().collect() },
        DataArray { name: "curvature".into(), components: 3, values: f.curvature.iter().flatten().copied().collect() },
    ]);
    write_vtu(path, &vtu).map_err(|e| CliError::Failed(e.to_string()))?;
    Ok(())
}

fn settings_from(a: &RelaxArgs) -> Result<SolveSettings, CliError> {
    crate::error::positive("tolerance", a.tolerance)?;
    Ok(SolveSettings {
        tolerance: a.tolerance,
        max_iterations: a.max_iterations,
        progress: !a.quiet && !a.json && std::io::IsTerminal::is_terminal(&std::io::stderr()),
        ..Default::default()
    })
}

pub fn run(a: RelaxArgs) -> Result<(), CliError> {
    let method: Method = a.method.parse()?;
    let start: Start = a.start.parse()?;
    let config = a.ridge.config()?;
    let settings = settings_from(&a)?;
    if a.sweep {
        return sweep(&a, config, method, &settings, start);
    }
    let ridge = config.build()?;
    let (m, converged, err) = match relax(&ridge, method, &settings, start, !a.no_continuation) {
        Ok(m) => (m, true, None),
        Err(e) => match e.last_state() {
            Some(s) => (s.clone(), false, Some(e.to_string())),
            None => return Err(CliError::Failed(e.to_string())),
        },
    };
    let converged = converged && (m.stable || method != Method::Newton);
    let summary = summary_json(&ridge, &m, method, &settings, start, !a.no_continuation, converged);
    write_state(&a.out, &ridge, &m, &summary)?;
    if a.json {
        print_json(&summary);
    } else {
        let e = &m.energies;
        println!(
            "ridgesim {} relax: λ = {:e}, dihedral {}°, {} flanks, resolution {} ({} nodes)",
            super::VERSION,
            config.lambda,
            config.dihedral_deg,
            config.flanks.name(),
            config.resolution,
            ridge.model.sheet.n_nodes()
        );
        println!(
            "  energy: bending {:.6}  stretching {:.6}  total {:.6}  (B/S = {:.3})",
            e.bending,
            e.stretching,
            e.total,
            e.bending / e.stretching
        );
        println!(
            "  vertex distance {:.6}   insets {:.4e} {:.4e}",
            summary["vertex_distance"].as_f64().unwrap_or(f64::NAN),
            summary["vertex_insets"][0].as_f64().unwrap_or(f64::NAN),
            summary["vertex_insets"][1].as_f64().unwrap_or(f64::NAN)
        );
        println!(
            "  {} iterations, |g| = {:.2e}, last ΔE = {:.2e}, {}, {:.2} s",
            m.iterations,
            m.gradient_norm,
            m.last_energy_change,
            if m.stable { "certified minimum (no negative Hessian eigenvalue)" } else { "NOT certified" },
            m.seconds
        );
        println!("  wrote {}/summary.json, {}/sheet.vtu", a.out.display(), a.out.display());
    }
    match err {
        None if converged => Ok(()),
        None => Err(CliError::Failed(
            "the minimiser stopped at a state that is not a certified minimum; its last state was written but is not a result".into(),
        )),
        Some(e) => Err(CliError::Failed(format!("{e}; the last state was written to {} but is not a result", a.out.display()))),
    }
}

/// Least-squares fit of log E = a + b log λ.
pub fn power_fit(lambdas: &[f64], energies: &[f64]) -> (f64, f64) {
    let n = lambdas.len() as f64;
    let xs: Vec<f64> = lambdas.iter().map(|l| l.ln()).collect();
    let ys: Vec<f64> = energies.iter().map(|e| e.ln()).collect();
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    let b = sxy / sxx;
    ((my - b * mx).exp(), b)
}

const SWEEP_COLUMNS: [&str; 16] = [
    "lambda",
    "resolution",
    "nodes",
    "energy_total",
    "energy_bending",
    "energy_stretching",
    "bending_to_stretching",
    "vertex_distance",
    "inset_a",
    "inset_b",
    "iterations",
    "seconds",
    "stable",
    "refined_resolution",
    "refined_energy",
    "refinement_change",
];

fn sweep_csv(rows: &[serde_json::Value]) -> String {
    let mut csv = SWEEP_COLUMNS.join(",") + "\n";
    for r in rows {
        csv += &SWEEP_COLUMNS.iter().map(|k| r["csv"][k].to_string()).collect::<Vec<_>>().join(",");
        csv += "\n";
    }
    csv
}

/// The study's summary over the rows done so far: rows, the fit E ∝ λ^b, the paper-range fit.
fn sweep_summary(base: &RidgeConfig, method: Method, rows: &[serde_json::Value]) -> serde_json::Value {
    let ls: Vec<f64> = rows.iter().map(|r| r["lambda"].as_f64().unwrap_or(f64::NAN)).collect();
    let es: Vec<f64> = rows.iter().map(|r| r["energy"]["total"].as_f64().unwrap_or(f64::NAN)).collect();
    let insets: Vec<f64> = rows.iter().map(|r| r["observables"]["insets"][0].as_f64().unwrap_or(f64::NAN)).collect();
    let (prefactor, b) = power_fit(&ls, &es);
    let (_, b_inset) = power_fit(&ls, &insets);
    // The paper's range, λ ≥ 1.77e-5, fitted on its own too (thinner points extend the study).
    let paper: Vec<usize> = (0..ls.len()).filter(|&i| ls[i] >= PAPER_THINNEST * (1.0 - 1e-9)).collect();
    let paper_fit = (paper.len() >= 2 && paper.len() < ls.len()).then(|| {
        let (p, b) = power_fit(&paper.iter().map(|&i| ls[i]).collect::<Vec<_>>(), &paper.iter().map(|&i| es[i]).collect::<Vec<_>>());
        serde_json::json!({ "prefactor": p, "exponent_b": b, "lambda_min": PAPER_THINNEST })
    });
    serde_json::json!({
        "ridgesim_version": super::VERSION,
        "config": base,
        "method": method,
        "rows": rows,
        "fit": { "prefactor": prefactor, "exponent_b": b, "paper_b": -0.32, "theory_b": -1.0 / 3.0, "inset_exponent": b_inset },
        "fit_paper_range": paper_fit,
    })
}

/// Resting-ridge study. Rows are written after every λ (sweep.csv, sweep.json), and `--resume`
/// reuses the rows of an earlier run into the same directory with the same configuration.
fn sweep(a: &RelaxArgs, base: RidgeConfig, method: Method, settings: &SolveSettings, start: Start) -> Result<(), CliError> {
    let earlier: Vec<serde_json::Value> = if a.resume {
        std::fs::read_to_string(a.out.join("sweep.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .filter(|j| j["config"] == serde_json::json!(base) && j["method"] == serde_json::json!(method))
            .and_then(|j| j["rows"].as_array().cloned())
            .unwrap_or_default()
    } else {
        Vec::new()
    };
    let mut rows: Vec<serde_json::Value> = Vec::new();
    for &lambda in &a.lambdas {
        let done =
            earlier.iter().find(|r| r["lambda"].as_f64() == Some(lambda) && (r["refined_resolution"].as_u64() == Some(0)) == a.no_refine);
        if let Some(r) = done {
            if !a.quiet && !a.json {
                eprintln!("  λ = {lambda:.3e}: resumed from {}", a.out.join("sweep.json").display());
            }
            rows.push(r.clone());
            continue;
        }
        let config = RidgeConfig { lambda, resolution: a.ridge.resolution_for(lambda), ..base };
        config.validate()?;
        let ridge = config.build()?;
        let m = relax(&ridge, method, settings, start, !a.no_continuation).map_err(|e| CliError::Failed(format!("λ = {lambda:e}: {e}")))?;
        let x = ridge.model.sheet.positions(&m.q);
        let obs = crate::observe::ridge_observables(&ridge, &x);
        // The refinement column: the same state on the next finer mesh (started from this one,
        // interpolated, so that both columns follow the same branch of the multistable rest).
        let (rres, renergy) = if a.no_refine {
            (0, f64::NAN)
        } else {
            let fine = RidgeConfig { resolution: config.resolution + 1, ..config };
            let fr = fine.build()?;
            let fm = relax_from(&fr, &fr.interpolate_from(&ridge, &m.q), method, settings)
                .map_err(|e| CliError::Failed(format!("λ = {lambda:e} refined: {e}")))?;
            (fine.resolution, fm.energies.total)
        };
        let change = (renergy - m.energies.total) / m.energies.total;
        let e = m.energies;
        if !a.quiet && !a.json {
            eprintln!(
                "  λ = {lambda:.3e}: E = {:.6} (B/S {:.3}), {} its, {:.1} s; refined E = {renergy:.6} ({:+.3}%)",
                e.total,
                e.bending / e.stretching,
                m.iterations,
                m.seconds,
                change * 100.0
            );
        }
        let csv = serde_json::json!({
            "lambda": lambda, "resolution": config.resolution, "nodes": ridge.model.sheet.n_nodes(), "energy_total": e.total,
            "energy_bending": e.bending, "energy_stretching": e.stretching, "bending_to_stretching": e.bending / e.stretching,
            "vertex_distance": obs.vertex_distance, "inset_a": obs.insets[0], "inset_b": obs.insets[1], "iterations": m.iterations,
            "seconds": m.seconds, "stable": m.stable, "refined_resolution": rres, "refined_energy": renergy, "refinement_change": change,
        });
        rows.push(serde_json::json!({"lambda": lambda, "energy": e, "observables": obs, "iterations": m.iterations, "seconds": m.seconds, "stable": m.stable, "refined_resolution": rres, "refined_energy": renergy, "refinement_change": change, "csv": csv}));
        // Written after every λ: an interrupted study keeps what it has (--resume goes on).
        super::write_file(&a.out.join("sweep.csv"), &sweep_csv(&rows))?;
        super::write_file(
            &a.out.join("sweep.json"),
            &serde_json::to_string_pretty(&sweep_summary(&base, method, &rows)).unwrap_or_default(),
        )?;
    }
    let summary = sweep_summary(&base, method, &rows);
    let csv = sweep_csv(&rows);
    let (prefactor, b, b_inset) = (
        summary["fit"]["prefactor"].as_f64().unwrap_or(f64::NAN),
        summary["fit"]["exponent_b"].as_f64().unwrap_or(f64::NAN),
        summary["fit"]["inset_exponent"].as_f64().unwrap_or(f64::NAN),
    );
    let paper_fit = summary["fit_paper_range"].as_object().cloned();
    super::write_file(&a.out.join("sweep.csv"), &csv)?;
    super::write_file(&a.out.join("sweep.json"), &serde_json::to_string_pretty(&summary).unwrap_or_default())?;
    if a.json {
        print_json(&summary);
    } else {
        print!("{csv}");
        println!("fit: E = {prefactor:.4} λ^{b:.4}   (paper b = −0.32, theory −1/3); vertex inset ∝ λ^{b_inset:.3}");
        if let Some(f) = &paper_fit {
            println!("fit over the paper's range λ ≥ {PAPER_THINNEST:e}: b = {:.4}", f["exponent_b"].as_f64().unwrap_or(f64::NAN));
        }
        println!("wrote {}/sweep.csv, {}/sweep.json", a.out.display(), a.out.display());
    }
    Ok(())
}
