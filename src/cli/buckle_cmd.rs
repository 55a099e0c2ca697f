//! `ridgesim buckle`: push on the vertices until the ridge buckles (docs/model.md §6–7).

use super::{CliError, RidgeArgs, ThreadArgs, input, print_json, requires};
use crate::experiment::buckle::{BuckleSummary, Buckling, buckle_resumable, path_csv, set_load};
use crate::load::{Checkpoint, LoadSettings, LoadStep};
use crate::solve::SolveSettings;
use crate::solve::relax::Start;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct BuckleArgs {
    #[command(flatten)]
    pub ridge: RidgeArgs,
    #[command(flatten)]
    pub threads: ThreadArgs,
    #[command(flatten)]
    pub output: super::OutputArgs,
    /// Also write every load-path state (rest, then each load step) as path/step_NNNN.vtu and
    /// the ParaView time series path.pvd over them (timestep = C_P; the rest state is 0).
    #[arg(long)]
    pub pvd: bool,
    /// Start the load path from the state in FILE.vtu, a .vtu ridgesim wrote (relax's
    /// sheet.vtu): its ridge (λ, geometry, mesh) comes from the file's provenance.
    #[arg(long, value_name = "FILE.vtu")]
    pub from: Option<PathBuf>,
    /// Output directory.
    #[arg(long, default_value = "out/buckle")]
    pub out: PathBuf,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// Continue the load path of a killed run from OUT/checkpoint.json (written after every
    /// equilibrium): it must have been made with the same configuration (ridge, load, threads,
    /// start, shell, start state), else this refuses, naming what differs. Without a checkpoint
    /// the path starts from scratch.
    #[arg(long)]
    pub resume: bool,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
    /// Initial ratio between successive loads C_P, 1 < growth ≤ 100.
    #[arg(long, default_value_t = LoadSettings::default().growth, allow_hyphen_values = true)]
    pub growth: f64,
    /// Relative precision of the threshold load, 1e-8 ≤ T ≤ 0.5.
    #[arg(long, default_value_t = 1e-3, allow_hyphen_values = true)]
    pub threshold_tolerance: f64,
    /// Amplitude (units of X) of a seeded random displacement added to the start of the resting
    /// relaxation, 0 ≤ A ≤ 0.1; the relaxation removes it again (rest state and threshold as the
    /// perfect sheet's to ~1e-8): for a persistent imperfection use --shape-imperfection.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub imperfection: f64,
    /// Height (units of X) of a persistent shape imperfection, 0 ≤ A ≤ 1e-2: the sheet's
    /// stress-free shape deviates from flat by a smooth seeded bump field along the ridge
    /// (wavelengths from X down to 2πλ^{2/3}, across it a Gaussian of width λ^{1/3}), which stays
    /// in the energy along the path. (--imperfection perturbs only the start of the resting
    /// relaxation, which relaxes it away.)
    #[arg(long = "shape-imperfection", default_value_t = 0.0, allow_hyphen_values = true)]
    pub shape_imperfection: f64,
    /// Seed of the imperfection (needs --imperfection or --shape-imperfection; default 1).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Resting branch the path starts from: outward (the rest state of docs/model.md §5, the
    /// default) or sharp (the plain sharp fold: the inward branch for λ ≲ 4e-3).
    #[arg(long, value_enum, default_value_t = Start::Outward)]
    pub start: Start,
    /// A shell: the relaxed resting ridge (same λ, angle, flanks, mesh) becomes the stress-free
    /// reference state, which is then loaded like the ridge.
    #[arg(long)]
    pub shell: bool,
    /// Print every Newton iteration of every equilibrium on stderr.
    #[arg(long)]
    pub trace: bool,
    /// Most load steps before giving up, 1 ≤ N ≤ 10000.
    #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u32).range(1..=10_000), allow_hyphen_values = true)]
    pub max_steps: u32,
    /// Record the K lowest Hessian eigenvalues (plain metric, κ/X²) at every equilibrium as
    /// path.csv columns eig_1..eig_K, 0 ≤ K ≤ 64.
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u32).range(0..=64), allow_hyphen_values = true)]
    pub modes: u32,
    /// Displacement control: also solve for the pre-buckled states at these Δ (comma
    /// separated, 0 < Δ ≤ Δ_c, no repeats); each writes delta_K.vtu, profile_delta_K.csv,
    /// bisector_delta_K.csv.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub at_delta: Vec<f64>,
}

impl BuckleArgs {
    /// Everything knowable, validated before any computation.
    fn load_settings(&self) -> Result<LoadSettings, CliError> {
        if !(self.growth.is_finite() && self.growth > 1.0 && self.growth <= 100.0) {
            return Err(input("growth", format!("got {}, allowed 1 < growth ≤ 100", self.growth)));
        }
        crate::error::in_range("threshold-tolerance", self.threshold_tolerance, 1e-8, 0.5)?;
        crate::error::in_range("imperfection", self.imperfection, 0.0, 0.1)?;
        crate::error::in_range("shape-imperfection", self.shape_imperfection, 0.0, 1e-2)?;
        requires(
            self.seed.is_some() && self.imperfection == 0.0 && self.shape_imperfection == 0.0,
            "seed",
            "--imperfection or --shape-imperfection",
        )?;
        if self.start == Start::Both {
            return Err(input("start", "a load path starts from one branch: outward or sharp"));
        }
        crate::error::list("at-delta", &self.at_delta, |d| crate::error::in_range("at-delta", d, 1e-12, 1.0))?;
        Ok(LoadSettings {
            growth: self.growth,
            threshold_tolerance: self.threshold_tolerance,
            imperfection: self.imperfection,
            seed: self.seed.unwrap_or(1),
            shape_imperfection: self.shape_imperfection,
            max_steps: self.max_steps as usize,
            modes: self.modes as usize,
            ..Default::default()
        })
    }
}

pub fn run(a: BuckleArgs) -> Result<(), CliError> {
    let config = a.ridge.config()?;
    let load = a.load_settings()?;
    if a.shell && a.from.is_some() {
        return Err(super::input("from", "a shell is made from the relaxed resting ridge: give --shell or --from, not both"));
    }
    let from = a.from.as_ref().map(|p| super::read_start("from", p, &a.ridge)).transpose()?;
    // Also removes the temp files (`.NAME.ridgesim-tmp.PID`) that a killed run left.
    let _output_lock = super::prepare_output_dir(&a.out)?;
    // LoadRun adds the seeded imperfection of `load` to the start itself.
    let (mut ridge, from_q) = match from {
        Some((ridge, q)) => (ridge, Some(q)),
        None => (config.build()?, None),
    };
    let (start, load) = if a.shell {
        let relaxation = crate::solve::relax::Relaxation {
            start: a.start,
            settings: SolveSettings { threads: a.threads.count(), ..Default::default() },
            ..Default::default()
        };
        let (q, scale) = a.threads.run(|| crate::experiment::buckle::make_shell(&mut ridge, &relaxation))??;
        (q, LoadSettings { energy_scale: Some(scale), ..load })
    } else {
        let q = from_q.unwrap_or_else(|| a.start.state(&ridge));
        (q, load)
    };
    let bar = if super::show_progress(a.quiet, a.json) { indicatif::ProgressBar::new_spinner() } else { indicatif::ProgressBar::hidden() };
    let mut on_step = |s: &LoadStep| {
        let e = s.energies.elastic();
        bar.set_message(format!("C_P = {:.3e}  Δ = {:.4e}  E = {e:.5}  {}", s.load, s.delta, if s.buckled { "buckled" } else { "" }));
        bar.tick();
    };
    let solve = SolveSettings { progress: a.trace, threads: a.threads.count(), ..Default::default() };
    let configuration = serde_json::json!({
        "config": ridge.config, "load": load, "threads": solve.threads, "start": a.start, "shell": a.shell,
        "start_state": state_hash(&start),
    });
    let checkpoint_path = a.out.join(CHECKPOINT);
    let resume = if a.resume { read_checkpoint(&checkpoint_path, &configuration, ridge.model.n_dofs())? } else { None };
    match &resume {
        Some(cp) if !a.quiet => {
            eprintln!("ridgesim buckle: resuming from {} ({} load steps, {})", checkpoint_path.display(), cp.steps(), cp.phase())
        }
        None if a.resume => eprintln!("ridgesim buckle --resume: no {} found: starting from scratch", checkpoint_path.display()),
        _ => {}
    }
    let mut warned = false;
    let mut write_checkpoint = |cp: &Checkpoint| {
        let stored = StoredRef { ridgesim_version: crate::VERSION, configuration: &configuration, checkpoint: cp };
        let written = serde_json::to_string(&stored)
            .map_err(|e| e.to_string())
            .and_then(|body| crate::io::write_atomic(&checkpoint_path, sealed(&body).as_bytes()).map_err(|e| e.to_string()));
        if let Err(e) = written
            && !std::mem::replace(&mut warned, true)
        {
            eprintln!("ridgesim buckle: warning: could not write {}: {e} (the run goes on without checkpoints)", checkpoint_path.display());
        }
    };
    let mut b = a
        .threads
        .run(|| buckle_resumable(&mut ridge, &start, solve, load, &a.at_delta, &mut on_step, Some(&mut write_checkpoint), resume))??;
    b.summary.start = Some(a.start);
    bar.finish_and_clear();
    let context = serde_json::json!({ "config": b.summary.config, "load": b.summary.load_settings });
    // Every file of the run committed together, the summary last; the checkpoint of the
    // finished run goes with the commit.
    let mut set = super::begin(&a.out)?;
    set.write_csv("path.csv", &path_csv(&b.path, load.modes), &context)?;
    write_states(&a, &mut set, &mut ridge, &b)?;
    if a.pvd {
        write_path_series(&a, &mut set, &mut ridge, &b)?;
    }
    let recorded = super::with_start(&b.summary, a.from.as_deref());
    set.write_json("summary.json", &recorded)?;
    // Outputs of an earlier run into OUT that this one does not write: states of other
    // --at-delta values, a load-path series without --pvd.
    let staged = set.entries();
    set.remove_matching(|n| !staged.iter().any(|s| s == n) && is_buckle_output(n)).map_err(|e| crate::Error::io(&a.out, e))?;
    set.remove(CHECKPOINT).map_err(|e| crate::Error::io(&checkpoint_path, e))?;
    super::commit(set)?;
    if !b.summary.buckled {
        return Err(crate::Error::Failed(format!(
            "the ridge did not buckle within {} load steps (last C_P = {:e}); the path was written to {}/path.csv",
            b.path.steps.len(),
            b.path.steps.last().map_or(0.0, |s| s.load),
            a.out.display()
        )));
    }
    if a.json {
        print_json(&recorded)
    } else {
        print_buckle(&b.summary, &a.out)
    }
    Ok(())
}

/// The load path's checkpoint in OUT.
const CHECKPOINT: &str = "checkpoint.json";

/// OUT/checkpoint.json as written: the run's configuration beside the load path's state.
#[derive(serde::Serialize)]
struct StoredRef<'a> {
    ridgesim_version: &'a str,
    configuration: &'a serde_json::Value,
    checkpoint: &'a Checkpoint,
}

/// OUT/checkpoint.json as read.
#[derive(serde::Deserialize)]
struct Stored {
    configuration: serde_json::Value,
    checkpoint: Checkpoint,
}

/// The checkpoint file's text: `{"sha256": DIGEST, "stored": BODY}`, DIGEST the SHA-256 of
/// BODY's bytes (issue 32 item 4: any edit is refused on `--resume`).
fn sealed(body: &str) -> String {
    format!("{SEAL_HEAD}{}\",\"stored\":{body}}}", sha256_hex(body))
}

/// The start of a sealed checkpoint, up to its digest.
const SEAL_HEAD: &str = "{\"sha256\":\"";

fn sha256_hex(text: &str) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(text.as_bytes()).iter().map(|b| format!("{b:02x}")).collect()
}

/// The body of a sealed checkpoint whose digest matches it; None for anything else.
fn unsealed(text: &str) -> Option<&str> {
    let rest = text.strip_prefix(SEAL_HEAD)?;
    let (digest, rest) = (rest.get(..64)?, rest.get(64..)?);
    let body = rest.strip_prefix("\",\"stored\":")?.strip_suffix('}')?;
    (sha256_hex(body) == digest).then_some(body)
}

/// FNV-1a over the bits of the start state (it is the start of `--from` and of a shell).
fn state_hash(q: &[f64]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for x in q {
        for b in x.to_bits().to_le_bytes() {
            h = (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    format!("{h:016x}")
}

/// The first leaf (dotted path) where two configurations differ, with both values.
fn first_difference(path: &str, there: &serde_json::Value, here: &serde_json::Value) -> Option<(String, String, String)> {
    use serde_json::Value;
    match (there, here) {
        (Value::Object(x), Value::Object(y)) => x.keys().chain(y.keys()).find_map(|k| {
            let sub = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
            first_difference(&sub, x.get(k).unwrap_or(&Value::Null), y.get(k).unwrap_or(&Value::Null))
        }),
        _ if there == here => None,
        _ => Some((path.to_string(), there.to_string(), here.to_string())),
    }
}

/// Largest checkpoint read by `--resume`: every state of the path so far, as JSON (≈ 60 MB at
/// 4·10⁴ nodes and 30 states; the cap leaves room for 10⁶ nodes).
const MAX_CHECKPOINT_BYTES: u64 = 16 << 30;

/// The checkpoint at `path` for `--resume`: None when there is none; an input error (exit 2)
/// naming the first field of the configuration that differs from this run's.
fn read_checkpoint(path: &std::path::Path, configuration: &serde_json::Value, n_dofs: usize) -> Result<Option<Checkpoint>, CliError> {
    let text = match crate::io::read_text_capped(path, MAX_CHECKPOINT_BYTES) {
        Ok(t) => t,
        Err(crate::io::CappedReadError::NotFound(_)) => return Ok(None),
        Err(e) => return Err(e.into_error(path, "resume")),
    };
    let body = unsealed(&text).ok_or_else(|| {
        input(
            "resume",
            format!(
                "{} is not a checkpoint this version wrote, or was changed since (its SHA-256 does not match); remove it or run without --resume",
                path.display()
            ),
        )
    })?;
    let stored: Stored = serde_json::from_str(body).map_err(|e| {
        input("resume", format!("{} is not a ridgesim buckle checkpoint ({e}); remove it or run without --resume", path.display()))
    })?;
    if let Some((field, there, here)) = first_difference("", &stored.configuration, configuration) {
        let option = field.rsplit('.').next().unwrap_or(&field).replace('_', "-");
        return Err(input(
            &option,
            format!(
                "--resume: {} was made with another configuration: {field} = {there} there, {here} in this run; run without --resume to start over",
                path.display()
            ),
        ));
    }
    stored
        .checkpoint
        .validate(n_dofs)
        .map_err(|e| input("resume", format!("{}: {e}; remove it or run without --resume", path.display())))?;
    Ok(Some(stored.checkpoint))
}

/// Whether `name` in OUT is an output of some `buckle` run that not every run writes: a named
/// state's files (`rest`, `threshold`, `buckled`, `delta_K`: .vtu, `_npy`, profile and
/// bisector tables) and the `--pvd` series.
fn is_buckle_output(name: &str) -> bool {
    let state = |n: &str| {
        matches!(n, "rest" | "threshold" | "buckled")
            || n.strip_prefix("delta_").is_some_and(|k| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit()))
    };
    let table = |n: &str| {
        let stem = n.strip_suffix(".csv.json").or_else(|| n.strip_suffix(".csv"));
        stem.and_then(|t| t.strip_prefix("profile_").or_else(|| t.strip_prefix("bisector_"))).is_some_and(state)
    };
    matches!(name, "path" | "path.pvd")
        || name.strip_suffix(".vtu").is_some_and(state)
        || name.strip_suffix("_npy").is_some_and(state)
        || table(name)
}

/// Each named state's .vtu and profile CSVs.
fn write_states(a: &BuckleArgs, set: &mut crate::io::ResultSet, ridge: &mut crate::config::Ridge, b: &Buckling) -> Result<(), CliError> {
    let meta = serde_json::json!({ "ridgesim_version": crate::VERSION, "config": b.summary.config, "load": b.summary.load_settings });
    for s in &b.states {
        set_load(ridge, s.step.load);
        a.output.write_vtu(set, &format!("{}.vtu", s.name), &s.vtu(ridge, &meta))?;
        let context = serde_json::json!({ "config": b.summary.config, "state": s.name, "load_cp": s.step.load, "delta": s.step.delta });
        set.write_csv(&format!("profile_{}.csv", s.name), &s.profile.ridge_csv(), &context)?;
        set.write_csv(&format!("bisector_{}.csv", s.name), &s.profile.bisector_csv(), &context)?;
    }
    Ok(())
}

/// With --pvd: every load-path state as path/step_NNNN.vtu (0000 = rest) and path.pvd over
/// them, timestep = C_P.
fn write_path_series(
    a: &BuckleArgs,
    set: &mut crate::io::ResultSet,
    ridge: &mut crate::config::Ridge,
    b: &Buckling,
) -> Result<(), CliError> {
    let mut entries = Vec::new();
    for (k, step) in std::iter::once(&b.path.rest).chain(&b.path.steps).enumerate() {
        set_load(ridge, step.load);
        let file = format!("path/step_{k:04}.vtu");
        let meta = serde_json::json!({
            "ridgesim_version": crate::VERSION, "config": b.summary.config, "load": b.summary.load_settings,
            "step": k, "load_cp": step.load, "delta": step.delta, "stable": step.stable, "buckled": step.buckled,
        });
        a.output.write_vtu(set, &file, &crate::io::state::state_vtu(ridge, &step.q, &meta))?;
        entries.push(crate::io::pvd::PvdEntry { timestep: step.load, file });
    }
    set.write_pvd("path.pvd", &entries)
}

fn print_buckle(s: &BuckleSummary, out: &std::path::Path) {
    let c = &s.config;
    println!(
        "ridgesim {} buckle: λ = {:e}, dihedral {}°, {} flanks, resolution {} ({} nodes), {} load steps, {:.1} s",
        s.ridgesim_version,
        c.lambda,
        c.dihedral_deg,
        c.flanks.name(),
        c.resolution,
        s.nodes,
        s.steps,
        s.seconds
    );
    println!("  rest:      E₀ = {:.6}{}", s.rest.energy, if s.shell { " (shell: the relaxed ridge is its reference state)" } else { "" });
    let num = |x: Option<f64>, p: usize| x.map_or("—".to_string(), |v| format!("{v:.p$}"));
    if let (Some(th), Some(bk)) = (&s.threshold, &s.buckled_state) {
        println!(
            "  threshold: C_P = {:.4e}  Δ_c = {:.5e}  E_c = {:.6}  E_c/E₀ = {}  max |ε|/(hC) = {:.3} (cylinder 0.61)",
            th.load,
            th.delta,
            th.energy,
            num(s.energy_ratio, 4),
            th.max_ratio
        );
        println!(
            "  buckled:   E = {:.6}  ridge strain {:.3e} (threshold {:.3e})  new ridge at {} of the length from a vertex",
            bk.energy,
            bk.ridge_strain_mid,
            th.ridge_strain_mid,
            num(s.buckle_position, 3)
        );
        if let Some(n) = &s.new_ridges {
            let width = s.rest.ridge_width.unwrap_or(f64::NAN);
            let each: Vec<String> = n
                .ridges
                .iter()
                .take(4)
                .map(|r| format!("at {:.3}, {:.3} long ({:.2} ridge widths)", r.position, r.length, r.length / width))
                .collect();
            println!(
                "  new ridges: {} (|ΔC_uu| ≥ {:.3}){}{}",
                n.count,
                n.threshold_curvature,
                if each.is_empty() { String::new() } else { format!(": {}", each.join("; ")) },
                if n.count > 4 { " …" } else { "" }
            );
        }
    }
    if let Some(w) = s.work {
        println!("  work to the threshold E_c − E₀ = {w:.6}");
    }
    if let Some(f) = s.fit {
        let scale = s.load_settings.energy_scale.unwrap_or(s.rest.energy);
        println!(
            "  fit E = E₀ + ½Γ(Δ−Δ₀)², E₀ free:  Γ = {:.4e}, Δ₀ = {:.4e}, E₀ = {:.6}, rms {:.2e} of the resting ridge's energy",
            f.gamma,
            f.delta0,
            f.e0,
            f.rms / scale
        );
    }
    if let Some(f) = s.fit_fixed_e0 {
        let scale = s.load_settings.energy_scale.unwrap_or(s.rest.energy);
        println!(
            "  fit with E₀ = resting energy:     Γ = {:.4e}, Δ₀ = {:.4e}, rms {:.2e} of the resting ridge's energy",
            f.gamma,
            f.delta0,
            f.rms / scale
        );
    }
    for d in &s.at_delta {
        println!(
            "  at Δ = {:.5e} (Δ·λ^(-2/3) = {:.4}): C_P = {:.4e}  E = {:.6}  ridge strain {:.3e}",
            d.delta, d.delta_scaled, d.load, d.energy, d.ridge_strain_mid
        );
    }
    println!("  wrote {}/path.csv, profile_*.csv, bisector_*.csv, rest/threshold/buckled .vtu, summary.json", out.display());
}
