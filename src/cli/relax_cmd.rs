//! `ridgesim relax`: the resting ridge, certified (docs/model.md §5), and the resting-ridge study.

use super::{CliError, RidgeArgs, ThreadArgs, input, print_json, requires};
use crate::experiment::relax::RelaxSummary;
use crate::experiment::sweep::{self, SweepEvent, SweepSummary};
use crate::solve::relax::{Continuation, Relaxation, StageMesh, Start, ThicknessContinuation};
use crate::solve::{Method, SolveSettings, Tangent};
use std::path::PathBuf;

/// The paper's λ list, then two thinner sheets.
const DEFAULT_LAMBDAS: [f64; 7] = [1.25e-3, 4e-4, 1.25e-4, 4e-5, 1.77e-5, 5e-6, 1e-6];

#[derive(clap::Args, Debug)]
pub struct RelaxArgs {
    #[command(flatten)]
    pub ridge: RidgeArgs,
    #[command(flatten)]
    pub threads: ThreadArgs,
    #[command(flatten)]
    pub output: super::OutputArgs,
    /// Minimiser: newton (certified line-search Newton), trust (certified trust-region Newton),
    /// cg or lbfgs (the baselines, the paper's method; certified afterwards).
    #[arg(long, value_enum, default_value_t = Method::Newton)]
    pub method: Method,
    /// Stop when the reduced gradient norm (units κ/X) is below this, 0 < tolerance ≤ 1e-2.
    #[arg(long, default_value_t = 1e-7, allow_hyphen_values = true)]
    pub tolerance: f64,
    /// Iteration limit, 1 ≤ N ≤ 1000000.
    #[arg(long, default_value_t = 500, value_parser = clap::value_parser!(u32).range(1..=1_000_000), allow_hyphen_values = true)]
    pub max_iterations: u32,
    /// Wall-clock limit in seconds per minimisation (0 = none).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub time_limit: f64,
    /// Starting state: outward (sharp fold with the flanks displaced outward), sharp (the plain
    /// sharp fold), or both (relax from each, keep the lower certified minimum).
    #[arg(long, value_enum, default_value_t = Start::Outward)]
    pub start: Start,
    /// Start from the state in FILE.vtu, a .vtu ridgesim wrote (sheet.vtu, a buckle state):
    /// its ridge (λ, geometry, mesh) comes from the file's provenance; one minimisation, no
    /// continuation. Not with --sweep.
    #[arg(long, value_name = "FILE.vtu", conflicts_with_all = ["sweep", "no_continuation"])]
    pub from: Option<PathBuf>,
    /// Relax directly from the start guess (no coarse-mesh or thickness continuation).
    #[arg(long)]
    pub no_continuation: bool,
    /// Mesh of the thicker stages of the thickness continuation (below λ = 8e-6): target (the
    /// target's resolution, graded for each stage's λ), default (each stage's own default
    /// resolution, at most the target's: cheaper factorisations; at λ = 1e-6 another certified
    /// minimum, 9e-9 lower) or step-down (one resolution less per stage).
    #[arg(long, value_enum, default_value_t = StageMesh::Target, conflicts_with_all = ["no_continuation", "from"])]
    pub stage_mesh: StageMesh,
    /// Ratio of successive thicknesses in the thickness continuation, 1.1 ≤ ratio ≤ 10.
    #[arg(long, default_value_t = crate::solve::relax::LAMBDA_STEP, conflicts_with_all = ["no_continuation", "from"], allow_hyphen_values = true)]
    pub lambda_step: f64,
    /// Secant predictor of the thickness continuation, 0 ≤ W ≤ 1: each stage after the second
    /// starts from the last stage's minimum moved on by W times the step from the one before
    /// (0: from the last minimum itself; 1 overshoots at λ = 1e-6).
    #[arg(long, value_name = "W", default_value_t = crate::solve::relax::STAGE_SECANT, conflicts_with_all = ["no_continuation", "from"], allow_hyphen_values = true)]
    pub stage_secant: f64,
    /// Below λ = 8e-6: run the whole thickness chain, the target λ included, on resolution N
    /// (1 ≤ N ≤ 64; no effect unless N is below the target's), then finish on the target mesh from
    /// that minimum (cheaper; at λ = 1e-6 it reaches another certified minimum, 9e-9 lower).
    #[arg(long, value_name = "N", conflicts_with_all = ["no_continuation", "from"], value_parser = clap::value_parser!(u32).range(1..=64))]
    pub chain_resolution: Option<u32>,
    /// Newton's tangent: mixed (a membrane stress per triangle advanced by each step's
    /// linearised strain, a non-monotone line search in the exact phase; about half the
    /// iterations on thin sheets) or displacement (the iterate's own stress, as in ridgesim ≤
    /// 0.2.0; at λ = 1e-6 it rests on another certified minimum, 1.2e-8 higher).
    #[arg(long, value_enum, default_value_t = Tangent::Mixed)]
    pub tangent: Tangent,
    /// Output directory: summary.json and sheet.vtu (with --sweep: sweep.csv and sweep.json).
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
    /// λ values of the study (comma separated; default 1.25e-3,4e-4,1.25e-4,4e-5,1.77e-5,5e-6,1e-6).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub lambdas: Option<Vec<f64>>,
    /// In the study, skip the refinement column.
    #[arg(long)]
    pub no_refine: bool,
    /// In the study, reuse the rows already in OUT/sweep.json (same study only).
    #[arg(long)]
    pub resume: bool,
}

impl RelaxArgs {
    /// Everything knowable, validated before any computation.
    fn relaxation(&self) -> Result<Relaxation, CliError> {
        if !(self.tolerance.is_finite() && self.tolerance > 0.0 && self.tolerance <= 1e-2) {
            return Err(input("tolerance", format!("got {:e}, allowed 0 < tolerance ≤ 1e-2 (κ/X)", self.tolerance)));
        }
        crate::error::in_range("time-limit", self.time_limit, 0.0, 1e7)?;
        requires(!self.sweep && self.lambdas.is_some(), "lambdas", "--sweep")?;
        requires(!self.sweep && self.no_refine, "no-refine", "--sweep")?;
        requires(!self.sweep && self.resume, "resume", "--sweep")?;
        requires(self.no_continuation && self.start == Start::Sharp, "no-continuation", "--start outward or both")?;
        crate::error::in_range("lambda-step", self.lambda_step, 1.1, 10.0)?;
        crate::error::in_range("stage-secant", self.stage_secant, 0.0, 1.0)?;
        let settings = SolveSettings {
            tolerance: self.tolerance,
            max_iterations: self.max_iterations as usize,
            time_limit: self.time_limit,
            progress: super::show_progress(self.quiet, self.json),
            threads: self.threads.count(),
            tangent: self.tangent,
        };
        let continuation = if self.no_continuation {
            Continuation::NONE
        } else {
            let standard = Continuation::STANDARD;
            let thickness = standard.thickness.map(|t| ThicknessContinuation { step: self.lambda_step, secant: self.stage_secant, ..t });
            Continuation { thickness, stage_mesh: self.stage_mesh, chain_resolution: self.chain_resolution, ..standard }
        };
        Ok(Relaxation { method: self.method, settings, start: self.start, continuation })
    }
}

pub fn run(a: RelaxArgs) -> Result<(), CliError> {
    let config = a.ridge.config()?;
    let relaxation = a.relaxation()?;
    if a.sweep {
        return run_sweep(&a, config, relaxation);
    }
    let start = a.from.as_ref().map(|p| super::read_start("from", p, &a.ridge)).transpose()?;
    let _output_lock = super::prepare_output_dir(&a.out)?;
    let (ridge, q0) = match start {
        Some((ridge, q0)) => (ridge, Some(q0)),
        None => (config.build()?, None),
    };
    let result = a.threads.run(|| match &q0 {
        Some(q0) => relaxation.from(&ridge, q0),
        None => relaxation.run(&ridge),
    })?;
    let (m, error) = match result {
        Ok(m) => (m, None),
        Err(e) => (e.last_state().cloned().ok_or(e.to_string()).map_err(crate::Error::Failed)?, Some(e)),
    };
    let summary = RelaxSummary::new(&ridge, &m, &relaxation);
    // Committed together (the summary last): a summary always describes the sheet beside it.
    let recorded = super::with_start(&summary, a.from.as_deref());
    let mut set = super::begin(&a.out)?;
    a.output.write_vtu(&mut set, "sheet.vtu", &crate::io::state::state_vtu(&ridge, &m.q, &recorded))?;
    set.write_json("summary.json", &recorded)?;
    super::commit(set)?;
    if a.json {
        print_json(&recorded);
    } else {
        print_relax(&summary, &a.out);
    }
    match error {
        None if summary.converged => Ok(()),
        None => Err(crate::Error::Failed(format!(
            "the minimiser stopped at a state that is not a certified minimum ({:?}, {} negative eigenvalues); its last state was written to {} but is not a result",
            m.reason,
            m.negative_eigenvalues,
            a.out.display()
        ))),
        Some(e) => Err(crate::Error::Failed(format!("{e}; the last state was written to {} but is not a result", a.out.display()))),
    }
}

fn print_relax(s: &RelaxSummary, out: &std::path::Path) {
    let e = &s.energy;
    let c = &s.config;
    println!(
        "ridgesim {} relax: λ = {:e}, dihedral {}°, {} flanks, resolution {} ({} nodes)",
        s.ridgesim_version,
        c.lambda,
        c.dihedral_deg,
        c.flanks.name(),
        c.resolution,
        s.nodes
    );
    let bs = s.bending_to_stretching.map_or("—".into(), |v| format!("{v:.3}"));
    println!("  energy: bending {:.6}  stretching {:.6}  total {:.6}  (B/S = {bs})", e.bending, e.stretching, e.total);
    println!("  vertex distance {:.6}   insets {:.4e} {:.4e}", s.vertex_distance, s.vertex_insets[0], s.vertex_insets[1]);
    let last = s.last_energy_change.map_or("—".into(), |v| format!("{v:.2e}"));
    let verdict = if s.converged { "certified minimum (no negative Hessian eigenvalue)" } else { "NOT certified" };
    println!("  {} iterations, |g| = {:.2e}, last ΔE = {last}, {verdict}, {:.2} s", s.iterations, s.gradient_norm, s.seconds);
    println!("  wrote {}/sheet.vtu, {}/summary.json", out.display(), out.display());
}

fn run_sweep(a: &RelaxArgs, base: crate::config::RidgeConfig, relaxation: Relaxation) -> Result<(), CliError> {
    let lambdas = a.lambdas.clone().unwrap_or(DEFAULT_LAMBDAS.to_vec());
    crate::error::list("lambdas", &lambdas, |l| crate::config::RidgeConfig { lambda: l, ..base }.validate().map(|_| l))?;
    let _output_lock = super::prepare_output_dir(&a.out)?;
    let json_path = a.out.join("sweep.json");
    let earlier: Option<SweepSummary> = if a.resume { read_earlier(&json_path)? } else { None };
    let show = !a.quiet && !a.json;
    let mut on_row = |s: &SweepSummary, event: SweepEvent| -> Result<(), CliError> {
        // The table, its sidecar and sweep.json of every row committed together.
        let mut set = super::begin(&a.out)?;
        set.write_csv("sweep.csv", &s.csv(), &serde_json::json!({ "config": base, "solver": relaxation }))?;
        set.write_json("sweep.json", s)?;
        super::commit(set)?;
        match event {
            SweepEvent::Resumed(r) if show => eprintln!("  λ = {:.3e}: resumed from {}", r.lambda, json_path.display()),
            SweepEvent::Computed(r) if show => eprintln!(
                "  λ = {:.3e}: E = {:.6} (B/S {:.3}), {} its, {:.1} s{}",
                r.lambda,
                r.energy.total,
                r.bending_to_stretching,
                r.iterations,
                r.seconds,
                r.refined.map_or(String::new(), |f| format!("; refined E = {:.6} ({:+.3}%)", f.energy, 100.0 * f.change))
            ),
            _ => {}
        }
        Ok(())
    };
    let refine = !a.no_refine;
    let summary =
        a.threads.run(|| sweep::run(&base, a.ridge.resolution, &lambdas, &relaxation, refine, earlier.as_ref(), &mut on_row))??;
    if a.json {
        print_json(&summary);
    } else {
        // The table on stdout (pure CSV), the fits and file names on stderr.
        print!("{}", summary.csv());
        if let Some(f) = summary.fit {
            eprintln!("fit: E = {:.4} λ^{:.4}   (paper b = −0.32, theory −1/3)", f.prefactor, f.exponent_b);
        }
        if let Some(f) = summary.fit_paper_range {
            eprintln!("fit over the paper's range λ ≥ {:e}: b = {:.4}", sweep::PAPER_THINNEST, f.exponent_b);
        }
        eprintln!("wrote {}/sweep.csv, {}/sweep.json", a.out.display(), a.out.display());
    }
    Ok(())
}

/// The earlier study in OUT/sweep.json: none when there is no file; a file that cannot be
/// parsed is an error (never silently dropped).
fn read_earlier(path: &std::path::Path) -> Result<Option<SweepSummary>, CliError> {
    match crate::io::read_text_capped(path, 1 << 28) {
        Ok(text) => serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| input("resume", format!("{} is not a sweep summary ({e}); remove it or drop --resume", path.display()))),
        Err(crate::io::CappedReadError::NotFound(_)) => Ok(None),
        Err(e) => Err(e.into_error(path, "resume")),
    }
}
