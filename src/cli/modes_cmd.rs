//! `ridgesim modes`: the lowest normal modes of the ridge at an equilibrium under load
//! (docs/model.md §8–9, paper §4.3.1): eigenvalues, each mode's normal displacement as a .vtu field,
//! its localisation and its position along the ridge. The equilibrium comes from
//! [`LoadRun`] (at a load or a Δ), the summary from [`ModesSummary`]. With `--track`, the modes
//! at several states along the load path to the threshold, followed by overlap
//! ([`crate::modes::track`]).

use super::{CliError, RidgeArgs, print_json};
use crate::error::{InputError, in_range};
use crate::load::{LoadError, LoadRun, LoadSettings, LoadStep};
use crate::modes::track::{ModeTrackSummary, TrackSettings, equally_spaced, track_load_path, validate_fractions};
use crate::modes::{EigenMethod, MAX_DENSE_DOFS, Metric, ModeSettings, ModesSummary, lowest_modes, mode_rows};
use crate::solve::SolveSettings;
use std::path::PathBuf;
use std::time::Instant;

/// Options of `ridgesim modes`.
#[derive(clap::Args, Debug)]
pub struct ModesArgs {
    #[command(flatten)]
    pub ridge: RidgeArgs,
    #[command(flatten)]
    pub threads: super::ThreadArgs,
    #[command(flatten)]
    pub output: super::OutputArgs,
    /// Tip load C_P ≥ 0 of the equilibrium (default: the resting ridge).
    #[arg(long, allow_hyphen_values = true, conflicts_with_all = ["delta", "track"])]
    pub load: Option<f64>,
    /// Instead of --load: the inward vertex displacement Δ > 0 (units of X); the load giving it is
    /// solved for along the load path.
    #[arg(long, allow_hyphen_values = true, conflicts_with = "track")]
    pub delta: Option<f64>,
    /// Track the modes along the load path instead: the path to the buckling threshold Δ_c,
    /// the states at --states equally spaced Δ/Δ_c (or at --fractions), the --count lowest modes
    /// at each, followed from state to state by maximum overlap; writes modes_track.csv and
    /// summary.json (slopes dK/dσ̃, σ̃ = 1 − Δ/Δ_c).
    #[arg(long)]
    pub track: bool,
    /// With --track: states at equally spaced Δ/Δ_c from 0 (rest) to 1 (threshold), 2 ≤ N ≤ 100
    /// (default 8).
    #[arg(long, allow_hyphen_values = true, requires = "track", conflicts_with = "fractions")]
    pub states: Option<i64>,
    /// With --track: the states' Δ/Δ_c instead, ascending, each in [0, 1] (0 = rest, 1 = the
    /// threshold).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true, requires = "track")]
    pub fractions: Vec<f64>,
    /// With --track: the slopes near the threshold use the states with σ̃ ≤ this, 0 < W ≤ 1.
    #[arg(long, default_value_t = TrackSettings::default().slope_window, allow_hyphen_values = true)]
    pub slope_window: f64,
    /// With --track: a mode continues a track when its overlap with the track's last vector is
    /// at least this, 0 < X ≤ 1.
    #[arg(long, default_value_t = TrackSettings::default().min_overlap, allow_hyphen_values = true)]
    pub min_overlap: f64,
    /// How many of the lowest modes, 1 ≤ K ≤ 200.
    #[arg(long, default_value_t = 8, allow_hyphen_values = true)]
    pub count: i64,
    /// Eigenproblem: plain (H v = K v, spring constants K_δ in κ/X², the paper's) or mass
    /// (H v = ω M v with the lumped material area, mesh-independent ω in κ/X⁴).
    #[arg(long, value_enum, default_value_t = Metric::Plain)]
    pub metric: Metric,
    /// block (shift-invert block Lanczos on the LDLᵀ factorisation, --count solves at once; the
    /// default), sparse (shift-invert Krylov–Schur on the same factorisation), dense (small
    /// meshes, for validation) or lobpcg (the baseline without shift-invert; see --time-limit).
    #[arg(long, value_enum, default_value_t = EigenMethod::Block)]
    pub method: EigenMethod,
    /// First shift σ tried (lowered until H − σI is positive definite); default 0.
    #[arg(long, allow_hyphen_values = true)]
    pub shift: Option<f64>,
    /// Wall-clock limit of --method lobpcg in seconds.
    #[arg(long, default_value_t = 60.0, allow_hyphen_values = true)]
    pub time_limit: f64,
    /// Ratio between successive loads on the way to the target (> 1).
    #[arg(long, default_value_t = LoadSettings::default().growth, allow_hyphen_values = true)]
    pub growth: f64,
    /// Output directory: summary.json, modes.csv, modes.vtu.
    #[arg(long, default_value = "out/modes")]
    pub out: PathBuf,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

/// Relative precision of Δ at a `--delta` target.
const DELTA_TOLERANCE: f64 = 1e-5;

/// The checked options: the target load, the load-path settings and the mode settings.
fn settings(a: &ModesArgs) -> Result<(Option<f64>, LoadSettings, ModeSettings), CliError> {
    if !(1..=200).contains(&a.count) {
        return Err(InputError::new("count", format!("got {}, allowed 1 ≤ count ≤ 200", a.count)).into());
    }
    if let Some(d) = a.delta
        && !(in_range("delta", d, 0.0, 0.5)? > 0.0)
    {
        return Err(InputError::new("delta", format!("got {d}, must be > 0 (Δ = 0 is the resting ridge)")).into());
    }
    let load = a.load.map(|c| in_range("load", c, 0.0, 1e30)).transpose()?;
    let load_settings = LoadSettings { growth: a.growth, ..Default::default() };
    load_settings.validate()?;
    let settings = ModeSettings {
        count: a.count as usize,
        metric: a.metric,
        method: a.method,
        shift: a.shift,
        time_limit: a.time_limit,
        ..Default::default()
    };
    settings.validate()?;
    Ok((load, load_settings, settings))
}

/// The checked --track options: the fractions Δ/Δ_c and the track settings.
fn track_settings(a: &ModesArgs, modes: ModeSettings) -> Result<(Vec<f64>, TrackSettings), CliError> {
    let fractions = if a.fractions.is_empty() {
        let n = a.states.unwrap_or(8);
        if !(2..=100).contains(&n) {
            return Err(InputError::new("states", format!("got {n}, allowed 2 ≤ states ≤ 100")).into());
        }
        equally_spaced(n as usize)
    } else {
        validate_fractions("fractions", &a.fractions)?;
        a.fractions.clone()
    };
    let settings = TrackSettings { modes, min_overlap: a.min_overlap, slope_window: a.slope_window, delta_tolerance: DELTA_TOLERANCE };
    settings.validate()?;
    Ok((fractions, settings))
}

/// The mesh-size checks of the mode settings (after the ridge is built, before computing).
fn check_mesh(ridge: &crate::config::Ridge, settings: &ModeSettings) -> Result<(), CliError> {
    let dofs = ridge.model.n_dofs();
    if settings.count > dofs {
        return Err(InputError::new("count", format!("got {}, the mesh has {dofs} dofs", settings.count)).into());
    }
    if settings.method == EigenMethod::Dense && dofs > MAX_DENSE_DOFS {
        let message =
            format!("dense needs at most {MAX_DENSE_DOFS} dofs, this mesh has {dofs}; use --method sparse or a coarser --resolution");
        return Err(InputError::new("method", message).into());
    }
    Ok(())
}

/// Run `ridgesim modes`.
pub fn run(a: ModesArgs) -> Result<(), CliError> {
    let config = a.ridge.config()?;
    let (load, load_settings, settings) = settings(&a)?;
    let settings = ModeSettings { threads: a.threads.count(), ..settings };
    if a.track {
        return run_track(a, config, load_settings, settings);
    }
    if !a.fractions.is_empty() || a.states.is_some() {
        return Err(InputError::new("track", "--states and --fractions need --track").into());
    }
    let _output_lock = super::prepare_output_dir(&a.out)?;
    let mut ridge = config.build()?;
    check_mesh(&ridge, &settings)?;
    let show = !a.quiet && !a.json && std::io::IsTerminal::is_terminal(&std::io::stderr());
    let t0 = Instant::now();
    let (state, solves, seconds, modes, rows) = a.threads.run(|| -> Result<_, CliError> {
        let (state, solves) = equilibrium(&mut ridge, load, a.delta, load_settings, show)?;
        let seconds = t0.elapsed().as_secs_f64();
        if show {
            eprintln!(
                "  C_P = {:.4e}, Δ = {:.5e} ({solves} solves, {seconds:.1} s); {} lowest modes …",
                state.load, state.delta, settings.count
            );
        }
        let modes = lowest_modes(&ridge.model, &state.q, &settings)?;
        let rows = mode_rows(&ridge.model, &state.q, &modes);
        Ok((state, solves, seconds, modes, rows))
    })??;
    let summary = ModesSummary::new(&ridge, &state, &modes, &settings, rows.iter().map(|r| r.0.clone()).collect(), (solves, seconds));
    let json = serde_json::to_value(&summary).unwrap_or_default();
    // modes.vtu: the state, and per mode its normal displacement and 3-D displacement.
    let shapes: Vec<_> = rows.iter().map(|r| &r.1).collect();
    let vtu = crate::io::state::modes_vtu(&ridge, &state.q, &shapes, &json);
    let mut set = super::begin(&a.out)?;
    a.output.write_vtu(&mut set, "modes.vtu", &vtu)?;
    set.write_csv("modes.csv", &summary.csv(), &serde_json::json!({ "config": config, "metric": settings.metric }))?;
    set.write_json("summary.json", &json)?;
    // A --track run's table in the same folder described another computation.
    for stale in [crate::modes::track::TABLE.to_string(), format!("{}.json", crate::modes::track::TABLE)] {
        set.remove(&stale).map_err(|e| crate::Error::io(set.final_path(&stale), e))?;
    }
    super::commit(set)?;
    if a.json {
        print_json(&json);
    } else {
        print!("{}", summary.report());
        println!("  wrote {}/summary.json, modes.csv, modes.vtu", a.out.display());
    }
    if modes.converged < settings.count {
        let (c, k) = (modes.converged, settings.count);
        return Err(CliError::Failed(format!(
            "only {c} of {k} modes converged within the limits; the estimates were written but are not results"
        )));
    }
    Ok(())
}

/// Run `ridgesim modes --track`: the load path to the threshold, the states at the fractions
/// of Δ_c, the tracked modes; modes_track.csv and summary.json committed together.
fn run_track(a: ModesArgs, config: crate::config::RidgeConfig, load_settings: LoadSettings, modes: ModeSettings) -> Result<(), CliError> {
    let (fractions, settings) = track_settings(&a, modes)?;
    let _output_lock = super::prepare_output_dir(&a.out)?;
    let mut ridge = config.build()?;
    check_mesh(&ridge, &settings.modes)?;
    let show = !a.quiet && !a.json && std::io::IsTerminal::is_terminal(&std::io::stderr());
    if show {
        eprintln!("  load path to the threshold, then {} states and {} modes each …", fractions.len(), settings.modes.count);
    }
    let t0 = Instant::now();
    let start = ridge.rest_guess();
    let mut on_step = |s: &LoadStep| {
        if show {
            eprint!("\r  C_P = {:.4e}  Δ = {:.5e}   ", s.load, s.delta);
        }
    };
    let (path, track) = a
        .threads
        .run(|| track_load_path(&mut ridge, &start, SolveSettings::default(), load_settings, &fractions, &settings, &mut on_step))??;
    if show {
        eprintln!();
    }
    let summary = ModeTrackSummary::new(&ridge, &path, &track, &settings, load_settings, &fractions, t0.elapsed().as_secs_f64());
    let json = serde_json::to_value(&summary).unwrap_or_default();
    let table = crate::modes::track::TABLE;
    let mut set = super::begin(&a.out)?;
    let context = serde_json::json!({ "config": config, "metric": settings.modes.metric, "units": settings.modes.metric.units(),
        "definitions": summary.definitions, "threshold": summary.threshold });
    set.write_csv(table, &track.csv(), &context)?;
    set.write_json("summary.json", &json)?;
    // The single-state outputs of a plain `modes` run in the same folder described another state.
    for stale in ["modes.csv", "modes.csv.json", "modes.vtu", "modes_npy"] {
        set.remove(stale).map_err(|e| crate::Error::io(set.final_path(stale), e))?;
    }
    super::commit(set)?;
    if a.json {
        print_json(&json);
    } else {
        let c = &config;
        println!(
            "ridgesim {} modes --track: λ = {:e}, dihedral {}°, {} flanks, resolution {} ({} nodes, {} dofs), {:.1} s",
            crate::VERSION,
            c.lambda,
            c.dihedral_deg,
            c.flanks.name(),
            c.resolution,
            summary.nodes,
            summary.dofs,
            summary.seconds.total
        );
        print!("{}", track.report());
        println!("  wrote {}/summary.json, {table}", a.out.display());
    }
    if let Some(s) = track.states.iter().find(|s| !s.stable || s.negative_eigenvalues.is_some_and(|n| n > 0)) {
        return Err(CliError::Failed(format!(
            "state {} (Δ = {:.5e}) is not a certified minimum; the table was written but its modes there are not results",
            s.index, s.delta
        )));
    }
    Ok(())
}

/// The equilibrium at `--load` or `--delta` (the resting ridge without either) and the Newton
/// solves it took; a Δ past the buckling threshold is an input error on --delta naming Δ_c.
fn equilibrium(
    ridge: &mut crate::config::Ridge,
    load: Option<f64>,
    delta: Option<f64>,
    settings: LoadSettings,
    show: bool,
) -> Result<(LoadStep, usize), CliError> {
    if show {
        eprintln!("  equilibrium (load {load:?}, Δ {delta:?}) …");
    }
    let start = ridge.rest_guess();
    let mut quiet = |_: &LoadStep| {};
    let mut run = LoadRun::new(ridge, SolveSettings::default(), settings, &mut quiet);
    let state = match delta {
        Some(d) => run.to_delta(d, DELTA_TOLERANCE, &start).map_err(|e| match e {
            LoadError::Target { .. } | LoadError::PastThreshold { .. } => CliError::Input(InputError::new("delta", e.to_string())),
            e => e.into(),
        })?,
        None => run.at_load(load.unwrap_or(0.0), &start)?,
    };
    Ok((state, run.solves()))
}
