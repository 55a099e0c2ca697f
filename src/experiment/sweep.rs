//! The resting-ridge study over thickness (docs/model.md §9): the certified rest state at each λ,
//! a refinement column on the next finer mesh, and the power-law fit E = A λ^b — over all λ and
//! over the paper's range λ ≥ 1.77e-5 alone. Rows are handed to the caller as they finish, so an
//! interrupted study keeps what it has, and rows of an earlier run of the same study are reused.

use super::finite;
use crate::analysis::{PowerFit, power_fit};
use crate::config::RidgeConfig;
use crate::energy::Energies;
use crate::observe::RidgeObservables;
use crate::solve::relax::Relaxation;
use serde::{Deserialize, Serialize};

/// The thinnest sheet of the paper's study (its fit range ends here).
pub const PAPER_THINNEST: f64 = 1.77e-5;
/// The paper's exponent of the resting energy, E ∝ λ^−0.32.
pub const PAPER_EXPONENT: f64 = -0.32;
/// The theory's exponent, −1/3.
pub const THEORY_EXPONENT: f64 = -1.0 / 3.0;

/// The same state on the next finer mesh.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Refinement {
    /// Its resolution (the row's + 1).
    pub resolution: u32,
    /// Its total energy, κ.
    pub energy: f64,
    /// (E_refined − E)/E.
    pub change: f64,
}

/// One λ of the study.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepRow {
    /// Thickness λ.
    pub lambda: f64,
    /// Mesh resolution used.
    pub resolution: u32,
    /// Mesh nodes.
    pub nodes: usize,
    /// Energy terms, κ.
    pub energy: Energies,
    /// B/S.
    pub bending_to_stretching: f64,
    /// Vertex distance, insets, flank displacement.
    pub observables: RidgeObservables,
    /// Newton iterations over all stages.
    pub iterations: usize,
    /// Wall time, seconds.
    pub seconds: f64,
    /// Certified minimum.
    pub stable: bool,
    /// The refinement column (None with `--no-refine`).
    pub refined: Option<Refinement>,
}

/// The fit E = A λ^b over the study's rows.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepFit {
    /// A.
    pub prefactor: f64,
    /// b.
    pub exponent_b: f64,
    /// Standard error of b (None with two points).
    pub exponent_stderr: Option<f64>,
    /// The paper's b, −0.32.
    pub paper_b: f64,
    /// The theory's b, −1/3.
    pub theory_b: f64,
    /// Exponent of the vertex inset against λ (None when an inset is not positive).
    pub inset_exponent: Option<f64>,
    /// Smallest λ fitted.
    pub lambda_min: f64,
    /// Points fitted.
    pub points: usize,
}

impl SweepFit {
    fn of(rows: &[&SweepRow]) -> Option<SweepFit> {
        let ls: Vec<f64> = rows.iter().map(|r| r.lambda).collect();
        let es: Vec<f64> = rows.iter().map(|r| r.energy.total).collect();
        let insets: Vec<f64> = rows.iter().map(|r| r.observables.insets[0]).collect();
        let PowerFit { prefactor, exponent, exponent_stderr, points, .. } = power_fit(&ls, &es)?;
        Some(SweepFit {
            prefactor,
            exponent_b: exponent,
            exponent_stderr: finite(exponent_stderr),
            paper_b: PAPER_EXPONENT,
            theory_b: THEORY_EXPONENT,
            inset_exponent: power_fit(&ls, &insets).map(|f| f.exponent),
            lambda_min: ls.iter().copied().fold(f64::INFINITY, f64::min),
            points,
        })
    }
}

/// The study: its configuration, the rows done so far and the fits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepSummary {
    /// The ridgesim version that made it.
    pub ridgesim_version: String,
    /// The base ridge configuration (λ and resolution vary per row).
    pub config: RidgeConfig,
    /// The resolution asked for (None: the λ-dependent default).
    pub resolution: Option<u32>,
    /// How each λ was relaxed.
    pub relaxation: Relaxation,
    /// Whether each row has a refinement column.
    pub refine: bool,
    /// The rows, in the order of the λ list.
    pub rows: Vec<SweepRow>,
    /// E ∝ λ^b over every row (None with fewer than two).
    pub fit: Option<SweepFit>,
    /// The same over the paper's range λ ≥ 1.77e-5 alone, when thinner rows extend the study.
    pub fit_paper_range: Option<SweepFit>,
}

impl SweepSummary {
    /// A study with no rows yet.
    pub fn new(config: RidgeConfig, resolution: Option<u32>, relaxation: Relaxation, refine: bool) -> SweepSummary {
        SweepSummary {
            ridgesim_version: crate::VERSION.to_string(),
            config,
            resolution,
            relaxation,
            refine,
            rows: Vec::new(),
            fit: None,
            fit_paper_range: None,
        }
    }

    /// Whether `other` is the same study (so its rows can be reused): the same ridge, mesh rule,
    /// refinement and relaxation — method, tolerance, iteration and time limits, start and
    /// continuation (threads and progress output do not change the numbers).
    pub fn same_study(&self, other: &SweepSummary) -> bool {
        let (a, b) = (&self.relaxation, &other.relaxation);
        self.config == other.config
            && self.resolution == other.resolution
            && self.refine == other.refine
            && a.method == b.method
            && a.start == b.start
            && a.continuation == b.continuation
            && a.settings.tolerance == b.settings.tolerance
            && a.settings.max_iterations == b.settings.max_iterations
            && a.settings.time_limit == b.settings.time_limit
    }

    fn push(&mut self, row: SweepRow) {
        self.rows.push(row);
        let all: Vec<&SweepRow> = self.rows.iter().collect();
        self.fit = SweepFit::of(&all);
        let paper: Vec<&SweepRow> = self.rows.iter().filter(|r| r.lambda >= PAPER_THINNEST * (1.0 - 1e-9)).collect();
        self.fit_paper_range = if paper.len() >= 2 && paper.len() < all.len() { SweepFit::of(&paper) } else { None };
    }

    /// The CSV table (one row per λ; refinement columns empty with `--no-refine`).
    pub fn csv(&self) -> String {
        let mut out = String::from(
            "lambda,resolution,nodes,energy_total,energy_bending,energy_stretching,bending_to_stretching,vertex_distance,inset_a,inset_b,iterations,seconds,stable,refined_resolution,refined_energy,refinement_change\n",
        );
        for r in &self.rows {
            let (rr, re, rc) = r.refined.map_or((String::new(), String::new(), String::new()), |f| {
                (f.resolution.to_string(), f.energy.to_string(), f.change.to_string())
            });
            out += &format!(
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{rr},{re},{rc}\n",
                r.lambda,
                r.resolution,
                r.nodes,
                r.energy.total,
                r.energy.bending,
                r.energy.stretching,
                r.bending_to_stretching,
                r.observables.vertex_distance,
                r.observables.insets[0],
                r.observables.insets[1],
                r.iterations,
                r.seconds,
                r.stable
            );
        }
        out
    }
}

/// What happened to one λ (progress).
pub enum SweepEvent<'a> {
    /// A row reused from the earlier run.
    Resumed(&'a SweepRow),
    /// A row computed now.
    Computed(&'a SweepRow),
}

/// Run the study over `lambdas`: each relaxed by `relaxation` at `resolution` (or the λ-dependent
/// default), with a refinement column when `refine` (the same state on the next finer mesh,
/// started from this one interpolated, so both columns follow the same branch of the
/// multistable rest). Rows of `earlier` that belong to the same study are reused.
/// `on_row` sees the summary after every row (to write it: an interrupted study keeps its rows)
/// and what happened.
pub fn run(
    base: &RidgeConfig,
    resolution: Option<u32>,
    lambdas: &[f64],
    relaxation: &Relaxation,
    refine: bool,
    earlier: Option<&SweepSummary>,
    on_row: &mut dyn FnMut(&SweepSummary, SweepEvent) -> Result<(), crate::Error>,
) -> Result<SweepSummary, crate::Error> {
    let mut summary = SweepSummary::new(*base, resolution, *relaxation, refine);
    let earlier = earlier.filter(|e| e.same_study(&summary));
    for &lambda in lambdas {
        if let Some(row) = earlier.and_then(|e| e.rows.iter().find(|r| r.lambda == lambda)) {
            summary.push(*row);
            on_row(&summary, SweepEvent::Resumed(row))?;
            continue;
        }
        let row = relax_row(base, resolution, lambda, relaxation, refine)?;
        summary.push(row);
        on_row(&summary, SweepEvent::Computed(&row))?;
    }
    Ok(summary)
}

/// One row of the study.
pub fn relax_row(
    base: &RidgeConfig,
    resolution: Option<u32>,
    lambda: f64,
    relaxation: &Relaxation,
    refine: bool,
) -> Result<SweepRow, crate::Error> {
    let config = RidgeConfig { lambda, resolution: resolution.unwrap_or_else(|| crate::default_resolution(lambda)), ..*base };
    let ridge = config.build()?;
    let m = relaxation.run(&ridge).map_err(|e| crate::Error::Failed(format!("λ = {lambda:e}: {e}")))?;
    if !m.is_result() {
        return Err(crate::Error::Failed(format!("λ = {lambda:e}: the minimiser stopped at a state that is not a certified minimum")));
    }
    let x = ridge.model.sheet().positions(&m.q);
    let observables = crate::observe::ridge_observables(&ridge, &x);
    let refined = if refine {
        let fine = RidgeConfig { resolution: config.resolution + 1, ..config }.build()?;
        let fm = relaxation
            .from(&fine, &fine.interpolate_from(&ridge, &m.q))
            .map_err(|e| crate::Error::Failed(format!("λ = {lambda:e}, refined: {e}")))?;
        let energy = fm.energies.total;
        Some(Refinement { resolution: config.resolution + 1, energy, change: (energy - m.energies.total) / m.energies.total })
    } else {
        None
    };
    Ok(SweepRow {
        lambda,
        resolution: config.resolution,
        nodes: ridge.model.sheet().n_nodes(),
        energy: m.energies,
        bending_to_stretching: m.energies.bending / m.energies.stretching,
        observables,
        iterations: m.iterations,
        seconds: m.seconds,
        stable: m.stable,
        refined,
    })
}
