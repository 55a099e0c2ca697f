//! Running one case into its directory: the files `ridgesim relax`, `buckle` and `modes` write,
//! with `summary.json` last.

use super::plan::{BuckleProtocol, CaseConfig, ModesProtocol, Protocol};
use crate::config::Ridge;
use crate::experiment::buckle::{buckle, path_csv, set_load};
use crate::experiment::relax::RelaxSummary;
use crate::load::{LoadError, LoadRun, LoadSettings, LoadStep};
use crate::modes::{ModeSettings, ModesSummary, lowest_modes, mode_rows};
use crate::solve::SolveSettings;
use crate::solve::relax::{Continuation, Relaxation};
use std::path::Path;

fn write(path: &Path, text: &str) -> Result<(), crate::Error> {
    crate::io::write_atomic(path, text.as_bytes()).map_err(|e| crate::Error::io(path, e))
}

use crate::io::write_json;

/// The solver settings of a case at `threads` threads.
pub fn solve_settings(config: &CaseConfig, threads: usize) -> SolveSettings {
    SolveSettings {
        tolerance: config.solver.tolerance,
        max_iterations: config.solver.max_iterations as usize,
        threads,
        progress: false,
        time_limit: 0.0,
        tangent: crate::solve::Tangent::Mixed,
    }
}

/// The relaxation of a relax case.
pub fn relaxation(config: &CaseConfig, threads: usize) -> Relaxation {
    Relaxation {
        method: config.solver.method.unwrap_or(crate::solve::Method::Newton),
        settings: solve_settings(config, threads),
        start: config.start,
        continuation: if config.solver.continuation.unwrap_or(true) { Continuation::STANDARD } else { Continuation::NONE },
    }
}

/// Compute the case `config` into `dir` with `threads` threads (call inside a pool of that
/// size). `Ok` when `summary.json` was written — also for a state that is not a result (not
/// converged, not buckled: the summary says so); `Err` when there is nothing to summarise.
pub fn run_case(config: &CaseConfig, dir: &Path, threads: usize) -> Result<(), crate::Error> {
    let ridge = config.ridge.build()?;
    match &config.protocol {
        Protocol::Relax(_) => relax(config, ridge, dir, threads),
        Protocol::Buckle(b) => buckle_case(config, b, ridge, dir, threads),
        Protocol::Modes(m) => modes(config, m, ridge, dir, threads),
    }
}

fn relax(config: &CaseConfig, ridge: Ridge, dir: &Path, threads: usize) -> Result<(), crate::Error> {
    let relaxation = relaxation(config, threads);
    let m = match relaxation.run(&ridge) {
        Ok(m) => m,
        Err(e) => e.last_state().cloned().ok_or_else(|| crate::Error::Failed(e.to_string()))?,
    };
    let summary = RelaxSummary::new(&ridge, &m, &relaxation);
    crate::io::state::write_state_vtu(&dir.join("sheet.vtu"), &ridge, &m.q, &summary)?;
    write_json(&dir.join("summary.json"), &summary)
}

/// The load-path settings of a buckle case.
pub fn load_settings(b: &BuckleProtocol) -> LoadSettings {
    LoadSettings {
        growth: b.growth,
        threshold_tolerance: b.threshold_tolerance,
        max_steps: b.max_steps as usize,
        modes: b.modes as usize,
        ..Default::default()
    }
}

fn buckle_case(config: &CaseConfig, b: &BuckleProtocol, mut ridge: Ridge, dir: &Path, threads: usize) -> Result<(), crate::Error> {
    let mut load = load_settings(b);
    let start = if config.shell {
        // As `ridgesim buckle --shell`: the certified resting ridge becomes the reference state.
        let relaxation = Relaxation { start: config.start, settings: solve_settings(config, threads), ..Default::default() };
        let (q, scale) = crate::experiment::buckle::make_shell(&mut ridge, &relaxation)?;
        load.energy_scale = Some(scale);
        q
    } else {
        config.start.state(&ridge)
    };
    let mut quiet = |_: &LoadStep| {};
    let mut run = buckle(&mut ridge, &start, solve_settings(config, threads), load, &b.at_delta, &mut quiet)?;
    run.summary.start = Some(config.start);
    write(&dir.join("path.csv"), &path_csv(&run.path, load.modes))?;
    let meta = serde_json::json!({ "ridgesim_version": crate::VERSION, "config": run.summary.config, "load": run.summary.load_settings });
    for s in &run.states {
        set_load(&mut ridge, s.step.load);
        crate::io::vtu::write_vtu(&dir.join(format!("{}.vtu", s.name)), &s.vtu(&ridge, &meta))?;
        write(&dir.join(format!("profile_{}.csv", s.name)), &s.profile.ridge_csv())?;
        write(&dir.join(format!("bisector_{}.csv", s.name)), &s.profile.bisector_csv())?;
    }
    write_json(&dir.join("summary.json"), &run.summary)
}

/// Relative precision of Δ at a `delta` target (as `ridgesim modes`).
const DELTA_TOLERANCE: f64 = 1e-5;

fn modes(config: &CaseConfig, p: &ModesProtocol, mut ridge: Ridge, dir: &Path, threads: usize) -> Result<(), crate::Error> {
    let settings = ModeSettings { count: p.count as usize, metric: p.metric, threads, ..Default::default() };
    let dofs = ridge.model.n_dofs();
    if settings.count > dofs {
        return Err(crate::error::InputError::new("protocol.count", format!("got {}, the mesh has {dofs} dofs", settings.count)).into());
    }
    let t0 = std::time::Instant::now();
    let start = config.start.state(&ridge);
    let load = LoadSettings { growth: p.growth, ..Default::default() };
    let mut quiet = |_: &LoadStep| {};
    let (state, solves) = {
        let mut run = LoadRun::new(&mut ridge, solve_settings(config, threads), load, &mut quiet);
        let state = match p.delta {
            Some(d) => run.to_delta(d, DELTA_TOLERANCE, &start).map_err(|e| match e {
                LoadError::Target { .. } | LoadError::PastThreshold { .. } => {
                    crate::error::InputError::new("protocol.delta", e.to_string()).into()
                }
                e => crate::Error::from(e),
            })?,
            None => run.at_load(p.load.unwrap_or(0.0), &start)?,
        };
        (state, run.solves())
    };
    let seconds = t0.elapsed().as_secs_f64();
    let modes = lowest_modes(&ridge.model, &state.q, &settings)?;
    let rows = mode_rows(&ridge.model, &state.q, &modes);
    let summary = ModesSummary::new(&ridge, &state, &modes, &settings, rows.iter().map(|r| r.0.clone()).collect(), (solves, seconds));
    let json = serde_json::to_value(&summary).unwrap_or_default();
    let shapes: Vec<_> = rows.iter().map(|r| &r.1).collect();
    let vtu = crate::io::state::modes_vtu(&ridge, &state.q, &shapes, &json);
    crate::io::vtu::write_vtu(&dir.join("modes.vtu"), &vtu)?;
    write(&dir.join("modes.csv"), &summary.csv())?;
    write_json(&dir.join("summary.json"), &summary)
}
