//! `ridgesim modes`: the lowest normal modes of the ridge at an equilibrium under load
//! (MODEL.md §8–9, paper §4.3.1): eigenvalues, each mode's normal displacement as a .vtu field,
//! its localisation and its position along the ridge.

use super::{CliError, RidgeArgs, print_json};
use crate::config::Ridge;
use crate::energy::TipLoad;
use crate::io::vtu::{DataArray, write_vtu};
use crate::load::tip_centres;
use crate::modes::{EigenMethod, Metric, ModeError, ModeSettings, Modes, lowest_modes, mode_shape};
use crate::observe::ridge_profile;
use crate::solve::{Minimized, SolveSettings, newton};
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct ModesArgs {
    #[command(flatten)]
    pub ridge: RidgeArgs,
    /// Tip load C_P ≥ 0 of the equilibrium (default: the resting ridge).
    #[arg(long, allow_hyphen_values = true, conflicts_with = "delta")]
    pub load: Option<f64>,
    /// Instead of --load: the inward vertex displacement Δ > 0 (units of X); the load giving it is
    /// found by bisection along the load path.
    #[arg(long, allow_hyphen_values = true)]
    pub delta: Option<f64>,
    /// How many of the lowest modes, 1 ≤ K ≤ 200.
    #[arg(long, default_value_t = 8, allow_hyphen_values = true)]
    pub count: i64,
    /// Eigenproblem: plain (H v = K v, spring constants K_δ in κ/X², the paper's) or mass
    /// (H v = ω M v with the lumped material area, mesh-independent ω in κ/X⁴).
    #[arg(long, default_value = "plain")]
    pub metric: String,
    /// sparse (shift-invert Krylov–Schur on the LDLᵀ factorisation), dense (small meshes, for
    /// validation) or lobpcg (the baseline without shift-invert; see --time-limit).
    #[arg(long, default_value = "sparse")]
    pub method: String,
    /// First shift σ tried (lowered until H − σI is positive definite); default 0.
    #[arg(long, allow_hyphen_values = true)]
    pub shift: Option<f64>,
    /// Wall-clock limit of --method lobpcg in seconds.
    #[arg(long, default_value_t = 60.0, allow_hyphen_values = true)]
    pub time_limit: f64,
    /// Ratio between successive loads on the way to the target (> 1).
    #[arg(long, default_value_t = 1.5, allow_hyphen_values = true)]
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

/// What the equilibrium is asked for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Target {
    Rest,
    Load(f64),
    Delta(f64),
}

/// An equilibrium on the load path.
pub struct Equilibrium {
    pub load: f64,
    pub delta: f64,
    pub minimized: Minimized,
    /// Mean ridge-line strain over the middle half of the ridge.
    pub ridge_strain: f64,
    /// The ridge-line strain collapsed on the way (MODEL.md §6): the state is past buckling.
    pub buckled: bool,
    /// Newton solves on the way.
    pub solves: usize,
    pub seconds: f64,
}

fn vertex_distance(ridge: &Ridge, q: &[f64]) -> f64 {
    let x = ridge.model.sheet.positions(q);
    let [a, b] = ridge.mesh.vertex_nodes;
    crate::vec3::norm(crate::vec3::sub(x[b], x[a]))
}

fn mid_ridge_strain(ridge: &Ridge, q: &[f64]) -> f64 {
    let x = ridge.model.sheet.positions(q);
    let p = ridge_profile(ridge, q, &x);
    let v: Vec<f64> = p.s.iter().zip(&p.strain).filter(|(s, _)| (**s - 0.5).abs() < 0.25).map(|(_, e)| *e).collect();
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// The equilibrium at a target: relax at rest from `rest_guess()`, then raise C_P geometrically
/// (each Newton solve from the last) to the target load, or to the load giving Δ = target by
/// bisection on log C_P. Fails for a Δ past the buckling threshold.
pub fn equilibrium(ridge: &mut Ridge, target: Target, solve: &SolveSettings, growth: f64) -> Result<Equilibrium, CliError> {
    let t0 = Instant::now();
    let centres = tip_centres(ridge);
    let solves = std::cell::Cell::new(0usize);
    let at = |ridge: &mut Ridge, load: f64, from: &[f64]| -> Result<(Minimized, f64, f64), CliError> {
        ridge.model.load = Some(TipLoad { strength: load, centres });
        solves.set(solves.get() + 1);
        let m = newton::minimize(&ridge.model, from, solve, &Default::default())
            .map_err(|e| CliError::Failed(format!("equilibrium at C_P = {load:e}: {e}")))?;
        let strain = mid_ridge_strain(ridge, &m.q);
        let d = vertex_distance(ridge, &m.q);
        Ok((m, strain, d))
    };
    let (rest, rest_strain, d0) = at(ridge, 0.0, &ridge.rest_guess())?;
    let done = |m: Minimized, load: f64, d: f64, strain: f64, buckled: bool, solves: usize| Equilibrium {
        load,
        delta: d0 - d,
        minimized: m,
        ridge_strain: strain,
        buckled,
        solves,
        seconds: t0.elapsed().as_secs_f64(),
    };
    let goal_load = match target {
        Target::Rest | Target::Load(0.0) => return Ok(done(rest, 0.0, d0, rest_strain, false, 1)),
        Target::Load(c) => c,
        Target::Delta(_) => f64::INFINITY,
    };
    // First load: the potential at rest holds 1e-3 of the resting energy (as `buckle`).
    ridge.model.load = Some(TipLoad { strength: 1.0, centres });
    let unit = ridge.model.energies(&rest.q).potential;
    let mut load = (1e-3 * rest.energies.total / unit).min(goal_load);
    let (mut last, mut last_strain, mut last_d, mut last_load) = (rest, rest_strain, d0, 0.0);
    let mut buckled = false;
    loop {
        let (m, strain, d) = at(ridge, load, &last.q)?;
        let collapsed = last_load > 0.0 && strain.abs() < 0.5 * last_strain.abs();
        if let Target::Delta(goal) = target
            && (collapsed || d0 - d >= goal)
        {
            // Bisection on log C_P: `lo` pre-buckled with Δ < goal, `hi` past the goal or buckled.
            let close = |d: f64| (d0 - d - goal).abs() <= 1e-4 * goal;
            let (mut lo, mut hi) = (last_load, load);
            let (mut lo_state, mut lo_strain, mut lo_d) = (last, last_strain, last_d);
            let mut hi_state = (!collapsed).then_some((m, strain, d));
            for _ in 0..80 {
                if let Some((hm, hs, hd)) = &hi_state
                    && close(*hd)
                {
                    return Ok(done(hm.clone(), hi, *hd, *hs, false, solves.get()));
                }
                if lo > 0.0 && close(lo_d) {
                    return Ok(done(lo_state, lo, lo_d, lo_strain, false, solves.get()));
                }
                if lo > 0.0 && hi / lo - 1.0 < 1e-7 {
                    break;
                }
                let mid = if lo > 0.0 { (lo * hi).sqrt() } else { 0.5 * hi };
                let (mm, ms, md) = at(ridge, mid, &lo_state.q)?;
                let buckles = ms.abs() < 0.5 * lo_strain.abs();
                if buckles || d0 - md >= goal {
                    hi = mid;
                    hi_state = (!buckles).then_some((mm, ms, md));
                } else {
                    (lo, lo_state, lo_strain, lo_d) = (mid, mm, ms, md);
                }
            }
            return match hi_state {
                // Δ(C_P) is steep near the goal: the closer of the two ends.
                Some((hm, hs, hd)) if (d0 - hd - goal).abs() < (d0 - lo_d - goal).abs() => Ok(done(hm, hi, hd, hs, false, solves.get())),
                Some(_) => Ok(done(lo_state, lo, lo_d, lo_strain, false, solves.get())),
                None => Err(CliError::Input(crate::error::InputError::new("delta", format!(
                    "got {goal}, but the ridge buckles first, at Δ_c ≈ {:.5e} (C_P ≈ {lo:.4e}); ask for a smaller Δ",
                    d0 - lo_d
                )))),
            };
        }
        buckled |= collapsed;
        if load >= goal_load {
            return Ok(done(m, load, d, strain, buckled, solves.get()));
        }
        if solves.get() > 400 {
            return Err(CliError::Failed(format!("no equilibrium reached the target within 400 load steps (last C_P = {load:e})")));
        }
        (last, last_strain, last_d, last_load) = (m, strain, d, load);
        load = (load * growth).min(goal_load);
    }
}

fn mode_error(e: ModeError) -> CliError {
    match e {
        ModeError::Input(e) => CliError::Input(e),
        e => CliError::Failed(e.to_string()),
    }
}

/// Per-mode rows: eigenvalue, residual and shape descriptors.
pub fn mode_rows(ridge: &Ridge, q: &[f64], modes: &Modes) -> Vec<(serde_json::Value, crate::modes::ModeShape)> {
    modes
        .eigenvalues
        .iter()
        .enumerate()
        .map(|(j, &l)| {
            let shape = mode_shape(&ridge.model, q, &modes.vectors[j]);
            let row = serde_json::json!({
                "index": j + 1,
                "eigenvalue": l,
                "residual": modes.residuals[j],
                "participation_ratio": shape.participation_ratio,
                "centre": shape.centre,
                "from_vertex": shape.from_vertex,
                "ridge_fraction": shape.ridge_fraction,
                "ridge_sign_changes": shape.ridge_sign_changes,
                "amplitude": shape.amplitude,
                "amplitude_stiffness": l / (shape.amplitude * shape.amplitude),
            });
            (row, shape)
        })
        .collect()
}

pub fn run(a: ModesArgs) -> Result<(), CliError> {
    let config = a.ridge.config()?;
    if !(1..=200).contains(&a.count) {
        return Err(CliError::Input(crate::error::InputError::new("count", format!("got {}, allowed 1 ≤ count ≤ 200", a.count))));
    }
    let metric: Metric = a.metric.parse()?;
    let method: EigenMethod = a.method.parse()?;
    let target = match (a.load, a.delta) {
        (Some(c), None) => Target::Load(crate::error::in_range("load", c, 0.0, 1e30)?),
        (None, Some(d)) => Target::Delta(crate::error::in_range("delta", d, 0.0, 0.5)?),
        (None, None) => Target::Rest,
        (Some(_), Some(_)) => return Err(CliError::Input(crate::error::InputError::new("delta", "give --load or --delta, not both"))),
    };
    if let Target::Delta(d) = target
        && d <= 0.0
    {
        return Err(CliError::Input(crate::error::InputError::new("delta", format!("got {d}, must be > 0 (Δ = 0 is the resting ridge)"))));
    }
    if !(a.growth.is_finite() && a.growth > 1.0 && a.growth <= 100.0) {
        return Err(CliError::Input(crate::error::InputError::new("growth", format!("got {}, allowed 1 < growth ≤ 100", a.growth))));
    }
    let settings = ModeSettings { count: a.count as usize, metric, method, shift: a.shift, time_limit: a.time_limit, ..Default::default() };
    settings.validate()?;
    let mut ridge = config.build()?;
    if settings.count > ridge.model.n_dofs() {
        return Err(CliError::Input(crate::error::InputError::new("count", format!("got {}, the mesh has {} dofs", settings.count, ridge.model.n_dofs()))));
    }
    if method == EigenMethod::Dense && ridge.model.n_dofs() > crate::modes::MAX_DENSE_DOFS {
        return Err(CliError::Input(crate::error::InputError::new("method", format!(
            "dense needs at most {} dofs, this mesh has {}; use --method sparse or a coarser --resolution",
            crate::modes::MAX_DENSE_DOFS,
            ridge.model.n_dofs()
        ))));
    }
    let show = !a.quiet && !a.json && std::io::IsTerminal::is_terminal(&std::io::stderr());
    if show {
        eprintln!("  equilibrium ({target:?}) …");
    }
    let eq = equilibrium(&mut ridge, target, &SolveSettings::default(), a.growth)?;
    if show {
        eprintln!(
            "  C_P = {:.4e}, Δ = {:.5e} ({} solves, {:.1} s); {} lowest modes …",
            eq.load, eq.delta, eq.solves, eq.seconds, settings.count
        );
    }
    let q = &eq.minimized.q;
    let modes = lowest_modes(&ridge.model, q, &settings).map_err(mode_error)?;
    let rows = mode_rows(&ridge, q, &modes);
    let summary = serde_json::json!({
        "ridgesim_version": super::VERSION,
        "config": config,
        "nodes": ridge.model.sheet.n_nodes(),
        "dofs": ridge.model.n_dofs(),
        "load": eq.load,
        "delta": eq.delta,
        "energies": eq.minimized.energies,
        "stable": eq.minimized.stable,
        "ridge_strain_mid": eq.ridge_strain,
        "buckled": eq.buckled,
        "metric": metric,
        "units": metric.units(),
        "method": method,
        "count": settings.count,
        "eigenvalues": modes.eigenvalues,
        "negative_eigenvalues": modes.negative_eigenvalues,
        "shift": modes.shift,
        "certificate": modes.certificate.map(|(tau, count)| serde_json::json!({"tau": tau, "eigenvalues_below": count})),
        "converged": modes.converged,
        "operator_norm": modes.operator_norm,
        "modes": rows.iter().map(|r| r.0.clone()).collect::<Vec<_>>(),
        "solves": {"equilibrium_newton_solves": eq.solves, "applications": modes.applications, "factorizations": modes.factorizations},
        "seconds": {"equilibrium": eq.seconds, "modes": modes.seconds, "factorizations": modes.factor_seconds},
        "mode_file": "modes.vtu",
    });
    // modes.csv: one row per mode, the keys of summary.json's "modes".
    let keys = [
        "index",
        "eigenvalue",
        "residual",
        "participation_ratio",
        "centre",
        "from_vertex",
        "ridge_fraction",
        "ridge_sign_changes",
        "amplitude",
        "amplitude_stiffness",
    ];
    let mut csv = keys.join(",") + "\n";
    for (r, _) in &rows {
        csv += &(keys.iter().map(|k| r[*k].to_string()).collect::<Vec<_>>().join(",") + "\n");
    }
    // modes.vtu: the state, and per mode its normal displacement and 3-D displacement.
    let x = ridge.model.sheet.positions(q);
    let mut vtu = super::mesh_cmd::sheet_vtu(&ridge.model.sheet, &x, &summary);
    for (j, (_, shape)) in rows.iter().enumerate() {
        vtu.point_data.push(DataArray { name: format!("mode_{}", j + 1), components: 1, values: shape.normal.clone() });
        vtu.point_data.push(DataArray {
            name: format!("mode_{}_vector", j + 1),
            components: 3,
            values: shape.displacement.iter().flatten().copied().collect(),
        });
    }
    write_vtu(&a.out.join("modes.vtu"), &vtu).map_err(|e| CliError::Failed(e.to_string()))?;
    super::write_file(&a.out.join("modes.csv"), &csv)?;
    let text = serde_json::to_string_pretty(&summary).unwrap_or_default();
    super::write_file(&a.out.join("summary.json"), &text)?;
    if a.json {
        print_json(&summary);
    } else {
        println!(
            "ridgesim {} modes: λ = {:e}, dihedral {}°, {} flanks, resolution {} ({} nodes, {} dofs)",
            super::VERSION,
            config.lambda,
            config.dihedral_deg,
            config.flanks.name(),
            config.resolution,
            ridge.model.sheet.n_nodes(),
            ridge.model.n_dofs()
        );
        println!(
            "  equilibrium: C_P = {:.4e}  Δ = {:.5e}  E = {:.6}  {}{}  ({} Newton solves, {:.1} s)",
            eq.load,
            eq.delta,
            eq.minimized.energies.bending + eq.minimized.energies.stretching,
            if eq.minimized.stable { "certified minimum" } else { "NOT a certified minimum" },
            if eq.buckled { ", buckled" } else { "" },
            eq.solves,
            eq.seconds
        );
        let certificate =
            modes.certificate.map_or(String::new(), |(tau, c)| format!(", inertia: {c} eigenvalues below τ = {tau:.6e} (certified)"));
        println!(
            "  {} lowest modes, {} metric ({}), {}: σ = {:.3e}, {} negative eigenvalue(s){certificate}, {:.2} s",
            settings.count,
            metric.name(),
            metric.units(),
            match method {
                EigenMethod::ShiftInvert => "shift-invert Krylov–Schur",
                EigenMethod::Dense => "dense",
                EigenMethod::Lobpcg => "LOBPCG",
            },
            modes.shift,
            modes.negative_eigenvalues.map_or("?".to_string(), |n| n.to_string()),
            modes.seconds
        );
        println!("     k   eigenvalue        ‖Av−λv‖    PR      centre   from vertex   on ridge   sign changes   K/C² (κ/X²)");
        for (r, _) in &rows {
            let f = |k: &str| r[k].as_f64().unwrap_or(f64::NAN);
            println!(
                "  {:>4}   {:<15.9e}  {:.2e}   {:.3}   {:.3}    {:.3}         {:.3}      {:<12}   {:.4e}",
                r["index"].as_u64().unwrap_or(0),
                f("eigenvalue"),
                f("residual"),
                f("participation_ratio"),
                f("centre"),
                f("from_vertex"),
                f("ridge_fraction"),
                r["ridge_sign_changes"].as_u64().map_or("—".to_string(), |c| c.to_string()),
                f("amplitude_stiffness")
            );
        }
        println!("  wrote {}/summary.json, modes.csv, modes.vtu", a.out.display());
    }
    if modes.converged < settings.count {
        return Err(CliError::Failed(format!(
            "only {} of {} modes converged within the limits; the estimates were written but are not results",
            modes.converged, settings.count
        )));
    }
    Ok(())
}
