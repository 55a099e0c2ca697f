//! `ridgesim reproduce`: the studies of the paper (docs/model.md §9) as study plans run into
//! one results store per study, then the report — a table of every measured claim against the
//! paper's number with a band and a verdict, and the figures — written from what the stores
//! hold. The stores make it resumable: a rerun skips every finished case and only redraws.
//!
//! ```no_run
//! use ridgesim::reproduce::{Options, Scale, reproduce};
//!
//! let report = reproduce("out/reproduce".as_ref(), &Options { scale: Scale::Quick, threads: 2 }, &mut |_, _, line| eprintln!("{line}"))?;
//! println!("{} claims, {} pass", report.claims.len(), report.passed());
//! # Ok::<(), ridgesim::Error>(())
//! ```

pub mod claims;
pub mod data;
pub mod figures;
pub mod plots;
pub mod report;

use crate::experiment::collapse::{CollapseSummary, collapse};
use crate::load::LoadSettings;
use crate::solve::SolveSettings;
use crate::study::plan::Plan;
use crate::study::shard::Shard;
use crate::study::store::Store;
use crate::study::{CaseEvent, sweep};
use std::path::{Path, PathBuf};

/// How much of the study `reproduce` runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Scale {
    /// A check of the pipeline in about a minute: two or three λ per study at the thick end
    /// (λ ≥ 8e-4), the coarsest meshes. Its numbers are checks of the plumbing, not the paper's.
    Smoke,
    /// The paper's range with fewer λ and coarse meshes: minutes on a laptop.
    Quick,
    /// The paper's λ down to 1.77e-5 at the default resolution of each λ: hours.
    Full,
}

impl Scale {
    /// As the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            Scale::Smoke => "smoke",
            Scale::Quick => "quick",
            Scale::Full => "full",
        }
    }
}

/// What `reproduce` runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Options {
    /// How much of the study.
    pub scale: Scale,
    /// Threads per case.
    pub threads: usize,
}

/// One study of the reproduction: a plan and what it is for.
#[derive(Clone, Debug)]
pub struct Study {
    /// Directory name under `studies/` and the plan's name.
    pub name: &'static str,
    /// The plan (TOML text, kept beside the store as `plan.toml`).
    pub plan_text: String,
    /// The parsed plan.
    pub plan: Plan,
}

/// The axis values of each study at a scale (TOML fragments).
struct Axes {
    resting: &'static str,
    resting_resolution: &'static str,
    thickness: &'static str,
    sharp: &'static str,
    sharp_resolution: &'static str,
    thickness_resolution: &'static str,
    angles_lambda: &'static str,
    angles: &'static str,
    long: &'static str,
    long_resolution: &'static str,
    shells: &'static str,
    modes_lambda: &'static str,
    nu_b_lambda: &'static str,
    resolution: &'static str,
}

fn axes(scale: Scale) -> Axes {
    match scale {
        Scale::Smoke => Axes {
            resting: "[2e-3, 1.25e-3, 8e-4]",
            resting_resolution: "resolution = [1]\n",
            thickness: "[2e-3, 1.25e-3]",
            sharp: "[2e-3, 1.25e-3]",
            sharp_resolution: "resolution = [1]\n",
            thickness_resolution: "resolution = [1]\n",
            angles_lambda: "1.25e-3",
            angles: "[90, 126]",
            long: "[1.25e-3]",
            long_resolution: "resolution = [1]\n",
            shells: "[1.25e-3]",
            modes_lambda: "2e-3",
            nu_b_lambda: "1.25e-3",
            resolution: "resolution = [1]\n",
        },
        Scale::Quick => Axes {
            // Relaxation is cheap: the resting study keeps the default resolution of each λ.
            resting: "{ from = 1.25e-3, to = 1.77e-5, count = 6 }",
            resting_resolution: "",
            // Resolution 2 (resolution 1 mis-resolves the threshold below λ ≈ 7e-5: peak
            // ε/(hC) 1.49 at 4e-5).
            thickness: "[1.25e-3, 7.1e-4, 4e-4, 2.2e-4, 1.25e-4, 7e-5]",
            thickness_resolution: "resolution = [2]\n",
            // The sharp-fold branch is slow below λ ≈ 1e-4 (at 4e-5, 197 load steps) and at
            // resolution 2: resolution 1 (see `sharp_resolution`).
            sharp: "[1.25e-3, 7.1e-4, 4e-4, 2.2e-4, 1.25e-4]",
            sharp_resolution: "resolution = [1]\n",
            angles_lambda: "[1.25e-3, 5.6e-4, 2.5e-4]",
            angles: "{ from = 90, to = 126, count = 5 }",
            long: "[1.25e-3, 5e-4, 2.5e-4]",
            // Resolution 1 puts the new ridge on the same segment for both flank lengths.
            long_resolution: "resolution = [2]\n",
            shells: "[1.25e-3, 5e-4, 2.5e-4]",
            modes_lambda: "2e-3",
            nu_b_lambda: "1.25e-3",
            resolution: "resolution = [1]\n",
        },
        // The default resolution of each λ everywhere (finer for thinner sheets; docs/model.md §3).
        Scale::Full => Axes {
            resting: "{ from = 1.25e-3, to = 1.77e-5, count = 8 }",
            resting_resolution: "",
            // Seven λ from 1.25e-3 to 1.25e-4 for the threshold profiles (issue 11 item 3), on
            // to the paper's thinnest sheet; the sharp branch at the same thin end.
            thickness: "[1.25e-3, 8.8e-4, 5e-4, 3.5e-4, 2.5e-4, 1.77e-4, 1.25e-4, 4e-5, 1.77e-5]",
            sharp: "[1.25e-3, 8.8e-4, 5e-4, 2.5e-4, 1.25e-4, 7e-5, 4e-5, 1.77e-5]",
            sharp_resolution: "",
            thickness_resolution: "",
            // On to 6e-5, where the α exponents reach the paper's values (docs/fidelity.md row 5).
            angles_lambda: "[1.25e-3, 5.6e-4, 2.5e-4, 1.25e-4, 6e-5]",
            angles: "{ from = 90, to = 126, count = 5 }",
            long: "[1.25e-3, 5e-4, 2.5e-4, 1.25e-4]",
            long_resolution: "",
            shells: "[1.25e-3, 5e-4, 2.5e-4, 1.25e-4]",
            modes_lambda: "2e-3",
            nu_b_lambda: "1.25e-3",
            resolution: "",
        },
    }
}

/// The collapse experiment's thicknesses, rescaled loads Δλ^{−2/3} and resolution.
pub fn collapse_setup(scale: Scale) -> (Vec<f64>, Vec<f64>, u32) {
    let lambdas = match scale {
        Scale::Smoke => vec![2e-3, 1.25e-3],
        Scale::Quick => vec![1.25e-3, 5e-4, 2.5e-4],
        Scale::Full => vec![1.25e-3, 8.8e-4, 6.25e-4, 4.4e-4, 3.1e-4, 2.2e-4, 1.25e-4],
    };
    let resolution = match scale {
        Scale::Smoke => 1,
        // Resolution 1 spreads the peaks by 14%, resolution 4 by 1–6% (docs/fidelity.md row 4).
        Scale::Quick => 2,
        Scale::Full => crate::DEFAULT_RESOLUTION,
    };
    (lambdas, vec![0.075, 0.15, 0.225], resolution)
}

/// The studies of `ridgesim reproduce` (docs/model.md §9), in the order they run.
pub fn studies(scale: Scale) -> Result<Vec<Study>, crate::Error> {
    let a = axes(scale);
    let res = a.resolution;
    let texts = [
        (
            "resting",
            format!(
                "description = \"The resting ridge against λ: E ∝ λ^b (paper b = −0.32), bending : stretching → 5 : 1\"\n\
                 [axes]\nlambda = {}\n{}[protocol]\nkind = \"relax\"\n",
                a.resting, a.resting_resolution
            ),
        ),
        (
            "thickness",
            format!(
                "description = \"The load path to buckling against λ from the outward resting branch: E₀, E_c, Δ_c, Γ, ε/(hC), position\"\n\
                 [axes]\nlambda = {}\n{}[protocol]\nkind = \"buckle\"\n",
                a.thickness, a.thickness_resolution
            ),
        ),
        (
            "sharp",
            format!(
                "description = \"The same from the other resting branch (the relaxed plain sharp fold, flanks inward)\"\n\
                 [axes]\nlambda = {}\n{}start = \"sharp\"\n[protocol]\nkind = \"buckle\"\n",
                a.sharp, a.sharp_resolution
            ),
        ),
        (
            "angles",
            format!(
                "description = \"Dihedral angles 90°…126° (the paper's λ = 5.6e-4 and others): α scaling, Eλ^(1/3), E_c/E₀, Γ, ε/(hC) at threshold\"\n\
                 [axes]\nlambda = {}\ndihedral_deg = {}\n{res}[protocol]\nkind = \"buckle\"\n",
                a.angles_lambda, a.angles
            ),
        ),
        (
            "long_flanks",
            format!(
                "description = \"Long flanks against short: E_c/E₀, where the new ridge forms, ε/(hC) at threshold\"\n\
                 [axes]\nlambda = {}\nflanks = [\"short\", \"long\"]\n{}[protocol]\nkind = \"buckle\"\n",
                a.long, a.long_resolution
            ),
        ),
        (
            "shells",
            format!(
                "description = \"Shells (the relaxed ridge as reference state) against ridges: work to buckle, ε/(hC)\"\n\
                 [axes]\nlambda = {}\nshell = [false, true]\n{res}[protocol]\nkind = \"buckle\"\n",
                a.shells
            ),
        ),
        (
            "modes",
            format!(
                "description = \"The eight lowest Hessian eigenvalues along the load path\"\n\
                 [axes]\nlambda = {}\n{res}[protocol]\nkind = \"buckle\"\nmodes = 8\n",
                a.modes_lambda
            ),
        ),
        (
            "nu_b",
            format!(
                "description = \"The Gaussian-curvature term: ν_b = 0.3 against the thickness study's ν_b = 0\"\n\
                 [axes]\nlambda = {}\n{}[material]\nnu_b = 0.3\n[protocol]\nkind = \"buckle\"\n",
                a.nu_b_lambda, a.thickness_resolution
            ),
        ),
    ];
    texts
        .into_iter()
        .map(|(name, body)| {
            let plan_text = format!("name = \"{name}\"\n{body}");
            let plan = Plan::from_toml(&plan_text).map_err(crate::Error::from)?;
            Ok(Study { name, plan_text, plan })
        })
        .collect()
}

/// Where a study's store lives.
pub fn study_dir(out: &Path, name: &str) -> PathBuf {
    out.join("studies").join(name)
}

/// The outcome: the claims and the figures written.
#[derive(Clone, Debug)]
pub struct Report {
    /// One row per measured claim.
    pub claims: Vec<claims::Claim>,
    /// The figures, with their files.
    pub figures: Vec<(figures::Figure, Vec<PathBuf>)>,
    /// Cases computed now, skipped (finished before), failed.
    pub cases: (usize, usize, usize),
    /// Wall time, seconds.
    pub seconds: f64,
}

impl Report {
    /// Claims within their band.
    pub fn passed(&self) -> usize {
        self.claims.iter().filter(|c| c.verdict == claims::Verdict::Pass).count()
    }
}

/// Run every study into `out/studies/*` (skipping finished cases), then write `out/REPORT.md`,
/// `out/claims.csv`, `out/claims.json` and the figures under `out/figures/`. `log` receives
/// (cases done, cases in all, a line) per finished case and per stage.
pub fn reproduce(out: &Path, options: &Options, log: &mut dyn FnMut(usize, usize, &str)) -> Result<Report, crate::Error> {
    let t0 = std::time::Instant::now();
    let studies = studies(options.scale)?;
    // One reproduce per directory at a time: two would race on the same stores.
    let _lock = crate::io::lock_dir(out, ".reproduce.lock").map_err(|e| crate::Error::io(out, e))?.ok_or_else(|| {
        crate::error::InputError::new(
            "out",
            format!("another ridgesim reproduce is writing into {}; wait for it or choose another --out", out.display()),
        )
    })?;
    crate::io::recover(out).map_err(|e| crate::Error::io(out, e))?;
    let total: usize = studies.iter().map(|s| s.plan.cases().map_or(0, |c| c.len())).sum();
    let mut done = 0;
    let (mut computed, mut skipped, mut failed) = (0, 0, 0);
    for study in &studies {
        let store = Store::new(study_dir(out, study.name));
        let mut on_case = |_, event: CaseEvent| {
            done += 1;
            let line = match event {
                CaseEvent::Skipped(r) => format!("[{done}/{total}] {}: λ = {:.3e} finished before", study.name, r.lambda),
                CaseEvent::Computed(r) => {
                    format!(
                        "[{done}/{total}] {}: λ = {:.3e} {:.0}° {} {} in {:.1} s",
                        study.name,
                        r.lambda,
                        r.dihedral_deg,
                        r.flanks.name(),
                        r.status.name(),
                        r.seconds.unwrap_or(f64::NAN)
                    )
                }
                CaseEvent::Failed(c, _, e) => format!("[{done}/{total}] {}: λ = {:.3e} FAILED: {e}", study.name, c.config.ridge.lambda),
                CaseEvent::Busy(c, _) => {
                    format!("[{done}/{total}] {}: λ = {:.3e} being computed by another run", study.name, c.config.ridge.lambda)
                }
            };
            log(done, total, &line);
        };
        let r = sweep(&study.plan, Some(&study.plan_text), &store, Shard::ALL, options.threads, &mut on_case)?;
        computed += r.computed;
        skipped += r.skipped;
        failed += r.failed;
    }
    log(done, total, "collapse: C_⊥ profiles at equal Δλ^{−2/3}");
    let collapse = collapse_study(out, options)?;
    log(done, total, "report: claims and figures");
    let data = data::Data::load(out, &studies, collapse)?;
    let claims = claims::claims(&data);
    // The report, its tables and figures/ are one result set: a kill leaves the old report or
    // the new one, never a mixture (crate::io::ResultSet).
    let io = |e: std::io::Error| crate::Error::io(out, e);
    let mut set = crate::io::ResultSet::begin(out).map_err(io)?;
    let staged = set.dir("figures").map_err(io)?;
    let mut figures = Vec::new();
    for figure in plots::figures(&data) {
        let files = figures::write_figure(&figure, &staged)?;
        figures.push((figure, files));
    }
    if let Some(f) = plots::render_sheet(&data, &staged)? {
        figures.push(f);
    }
    // Name the files where they will be once committed.
    let final_dir = out.join("figures");
    for (_, files) in &mut figures {
        for f in files.iter_mut() {
            *f = final_dir.join(f.file_name().unwrap_or_default());
        }
    }
    let report = Report { claims, figures, cases: (computed, skipped, failed), seconds: t0.elapsed().as_secs_f64() };
    report::write(&mut set, options, &studies, &data, &report)?;
    set.commit().map_err(io)?;
    Ok(report)
}

/// The collapse experiment, cached as `studies/collapse/summary.json` (+ `collapse.csv`):
/// recomputed only when its configuration differs.
fn collapse_study(out: &Path, options: &Options) -> Result<data::CollapseData, crate::Error> {
    let dir = study_dir(out, "collapse");
    let (lambdas, scaled, resolution) = collapse_setup(options.scale);
    let base = crate::config::RidgeConfig { resolution, ..Default::default() };
    let load = LoadSettings::default();
    let summary_path = dir.join("summary.json");
    let csv_path = dir.join("collapse.csv");
    if let (Ok(text), Ok(csv)) = (std::fs::read_to_string(&summary_path), std::fs::read_to_string(&csv_path))
        && let Ok(s) = serde_json::from_str::<CollapseSummary>(&text)
        && s.config == base
        && s.lambdas == lambdas
        && s.scaled == scaled
        && s.ridgesim_version == crate::VERSION
    {
        return Ok(data::CollapseData { summary: s, profiles: data::Csv::parse(&csv, &csv_path)? });
    }
    let t = std::time::Instant::now();
    let solve = SolveSettings { threads: options.threads, ..Default::default() };
    let result =
        crate::parallel::with_threads(options.threads, || collapse(&base, &lambdas, &scaled, &load, &solve, 0.5, 2.0, &mut |_| {}))
            .map_err(|e| crate::Error::Failed(e.to_string()))??;
    let summary = result.summary(&base, &lambdas, &scaled, &load, t.elapsed().as_secs_f64());
    let csv = result.csv();
    crate::io::write_atomic(&csv_path, csv.as_bytes()).map_err(|e| crate::Error::io(&csv_path, e))?;
    crate::io::write_json(&summary_path, &summary)?;
    Ok(data::CollapseData { summary, profiles: data::Csv::parse(&csv, &csv_path)? })
}
