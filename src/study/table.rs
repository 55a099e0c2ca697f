//! The merged table of a study: one row per case, in the plan's order, with its axes and the
//! protocol's headline numbers, read back from each case's `summary.json`.

use super::plan::{CaseConfig, Protocol};
use super::store::{CaseState, Store, StudyIndex};
use crate::experiment::buckle::BuckleSummary;
use crate::experiment::relax::RelaxSummary;
use crate::geometry::Flanks;
use crate::modes::ModesSummary;
use crate::solve::relax::Start;
use serde::{Deserialize, Serialize};

/// The headline numbers of a relax case.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RelaxHeadline {
    /// Total energy, κ.
    pub energy: f64,
    /// Bending energy, κ.
    pub energy_bending: f64,
    /// Stretching energy, κ.
    pub energy_stretching: f64,
    /// B/S.
    pub bending_to_stretching: Option<f64>,
    /// Vertex distance d.
    pub vertex_distance: f64,
    /// Inset of vertex A.
    pub vertex_inset: f64,
    /// FWHM of |C_⊥| on the bisector.
    pub ridge_width: Option<f64>,
    /// ε_ss λ^{−2/3} at the midpoint.
    pub midpoint_strain_scaled: Option<f64>,
    /// |C_⊥| λ^{1/3} at the midpoint.
    pub midpoint_curvature_scaled: Option<f64>,
    /// Iterations.
    pub iterations: usize,
    /// Elastic energy within 0.05 X of the vertices (`observe::VERTEX_CORE_RADIUS`), κ; None for
    /// summaries made before 0.3.1.
    #[serde(default)]
    pub energy_vertex_cores: Option<f64>,
}

/// The headline numbers of a buckle case.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BuckleHeadline {
    /// Resting energy E₀, κ.
    pub energy_rest: f64,
    /// Threshold load C_P.
    pub load_threshold: Option<f64>,
    /// Δ_c.
    pub delta_c: Option<f64>,
    /// Δ_c λ^{−2/3}.
    pub delta_c_scaled: Option<f64>,
    /// E_c, κ.
    pub energy_threshold: Option<f64>,
    /// E_c/E₀.
    pub energy_ratio: Option<f64>,
    /// Peak |ε_ss|/(h C_⊥) at threshold.
    pub max_ratio: Option<f64>,
    /// Γ of the free quadratic fit.
    pub gamma: Option<f64>,
    /// Δ₀ of the free fit.
    pub delta0: Option<f64>,
    /// Where the new ridge forms (fraction of the length from the nearer vertex).
    pub buckle_position: Option<f64>,
    /// Number of new ridges in the first buckled state (docs/model.md §7).
    #[serde(default)]
    pub new_ridges: Option<usize>,
    /// Length across the original ridge of the strongest new ridge, X.
    #[serde(default)]
    pub new_ridge_length: Option<f64>,
    /// Load steps.
    pub steps: usize,
    /// Resting elastic energy within 0.05 X of the vertices (`observe::VERTEX_CORE_RADIUS`), κ;
    /// None for summaries made before 0.3.1.
    #[serde(default)]
    pub energy_rest_vertex_cores: Option<f64>,
    /// The same at threshold, κ.
    #[serde(default)]
    pub energy_threshold_vertex_cores: Option<f64>,
}

/// The headline numbers of a modes case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModesHeadline {
    /// C_P of the equilibrium.
    pub load: f64,
    /// Δ of the equilibrium.
    pub delta: f64,
    /// Certified minimum.
    pub stable: bool,
    /// Eigenvalues, ascending (units of the metric).
    pub eigenvalues: Vec<f64>,
    /// Pairs converged.
    pub converged: usize,
}

/// A protocol's headline numbers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Headline {
    /// Relax.
    Relax(RelaxHeadline),
    /// Buckle.
    Buckle(BuckleHeadline),
    /// Modes.
    Modes(ModesHeadline),
}

/// The state of a row.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Finished, and a result (converged and certified; buckled; every mode converged).
    Ok,
    /// Finished, but not a result (the summary says why).
    NotResult,
    /// The computation failed (`error.json`).
    Failed,
    /// Not computed yet.
    Missing,
}

impl Status {
    /// As the table spells it.
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::NotResult => "not_result",
            Status::Failed => "failed",
            Status::Missing => "missing",
        }
    }
}

/// One row of the merged table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Position in the plan's order.
    pub index: usize,
    /// The case hash (its directory under `cases/`).
    pub hash: String,
    /// λ.
    pub lambda: f64,
    /// Dihedral angle, degrees.
    pub dihedral_deg: f64,
    /// Flanks.
    pub flanks: Flanks,
    /// Resolution.
    pub resolution: u32,
    /// Finest vertex spacing, units of h (docs/model.md §3).
    #[serde(default = "crate::config::default_vertex_floor")]
    pub vertex_floor: f64,
    /// Cells per critical wavelength along the ridge (None: the mesh without the resolved band).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ridge_cells: Option<u32>,
    /// Starting branch.
    pub start: Start,
    /// ok, not_result, failed or missing.
    pub status: Status,
    /// The headline numbers (None unless finished).
    pub headline: Option<Headline>,
    /// The error of a failed case.
    pub error: Option<String>,
    /// Wall time of the computation, seconds (the one column that differs between runs).
    pub seconds: Option<f64>,
}

fn parse<T: for<'de> Deserialize<'de>>(hash: &str, v: serde_json::Value) -> Result<T, crate::Error> {
    serde_json::from_value(v)
        .map_err(|e| crate::error::InputError::new("dir", format!("cases/{hash}/summary.json is not this protocol's summary ({e})")).into())
}

/// The energy within `observe::VERTEX_CORE_RADIUS` of the vertices, from a summary's split.
fn core_energy(split: Option<&[crate::observe::VertexCoreEnergy; 4]>) -> Option<f64> {
    crate::observe::core_radius_energy(split?)
}

/// The headline numbers, status and wall time of a finished case from its summary.
pub fn headline(protocol: &Protocol, hash: &str, summary: serde_json::Value) -> Result<(Headline, Status, f64), crate::Error> {
    let ok = |b: bool| if b { Status::Ok } else { Status::NotResult };
    Ok(match protocol {
        Protocol::Relax(_) => {
            let s: RelaxSummary = parse(hash, summary)?;
            let h = RelaxHeadline {
                energy: s.energy.total,
                energy_bending: s.energy.bending,
                energy_stretching: s.energy.stretching,
                bending_to_stretching: s.bending_to_stretching,
                vertex_distance: s.vertex_distance,
                vertex_inset: s.vertex_insets[0],
                ridge_width: s.ridge_width,
                midpoint_strain_scaled: s.midpoint_strain_scaled,
                midpoint_curvature_scaled: s.midpoint_curvature_scaled,
                iterations: s.iterations,
                energy_vertex_cores: core_energy(s.vertex_core.as_ref()),
            };
            (Headline::Relax(h), ok(s.converged), s.seconds)
        }
        Protocol::Buckle(_) => {
            let s: BuckleSummary = parse(hash, summary)?;
            let th = s.threshold.as_ref();
            let h = BuckleHeadline {
                energy_rest: s.rest.energy,
                load_threshold: th.map(|t| t.load),
                delta_c: th.map(|t| t.delta),
                delta_c_scaled: th.map(|t| t.delta * s.config.lambda.powf(-2.0 / 3.0)),
                energy_threshold: th.map(|t| t.energy),
                energy_ratio: s.energy_ratio,
                max_ratio: th.map(|t| t.max_ratio),
                gamma: s.gamma,
                delta0: s.delta0,
                buckle_position: s.buckle_position,
                new_ridges: s.new_ridges.as_ref().map(|n| n.count),
                new_ridge_length: s.new_ridges.as_ref().and_then(|n| n.ridges.first()).map(|r| r.length),
                steps: s.steps,
                energy_rest_vertex_cores: core_energy(s.rest.vertex_core.as_ref()),
                energy_threshold_vertex_cores: core_energy(th.and_then(|t| t.vertex_core.as_ref())),
            };
            (Headline::Buckle(h), ok(s.buckled), s.seconds)
        }
        Protocol::Modes(p) => {
            let s: ModesSummary = parse(hash, summary)?;
            let h = ModesHeadline {
                load: s.load,
                delta: s.delta,
                stable: s.stable,
                eigenvalues: s.eigenvalues.clone(),
                converged: s.converged,
            };
            (Headline::Modes(h), ok(s.converged >= p.count as usize), s.seconds.equilibrium + s.seconds.modes)
        }
    })
}

impl Headline {
    /// One short phrase for progress lines.
    pub fn phrase(&self) -> String {
        match self {
            Headline::Relax(h) => format!("E = {:.6}", h.energy),
            Headline::Buckle(h) => match (h.delta_c, h.energy_ratio, h.energy_threshold) {
                (Some(d), Some(r), _) => format!("Δ_c = {d:.5e}, E_c/E₀ = {r:.4}"),
                // A shell rests at E₀ = 0, so it has no ratio: its work E_c − E₀ instead.
                (Some(d), None, Some(e)) => format!("Δ_c = {d:.5e}, E_c − E₀ = {:.4}", e - h.energy_rest),
                _ => format!("E₀ = {:.6}, not buckled in {} steps", h.energy_rest, h.steps),
            },
            Headline::Modes(h) => format!("K₁ = {}", h.eigenvalues.first().map_or("—".into(), |k| format!("{k:.6e}"))),
        }
    }
}

/// Read the row of one case from the store.
pub fn row(store: &Store, index: usize, hash: &str, config: &CaseConfig) -> Result<Row, crate::Error> {
    let r = &config.ridge;
    let mut row = Row {
        index,
        hash: hash.into(),
        lambda: r.lambda,
        dihedral_deg: r.dihedral_deg,
        flanks: r.flanks,
        resolution: r.resolution,
        vertex_floor: r.vertex_floor,
        ridge_cells: r.ridge_cells,
        start: config.start,
        status: Status::Missing,
        headline: None,
        error: None,
        seconds: None,
    };
    match store.state(hash, config)? {
        CaseState::Missing => {}
        CaseState::Failed(e) => {
            row.status = Status::Failed;
            row.error = Some(e.message);
        }
        CaseState::Finished => {
            let summary = store.summary(hash)?.unwrap_or_default();
            let (h, status, seconds) = headline(&config.protocol, hash, summary)?;
            (row.headline, row.status, row.seconds) = (Some(h), status, Some(seconds));
        }
    }
    Ok(row)
}

/// The merged table of a store.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Table {
    /// The ridgesim version that merged it.
    pub ridgesim_version: String,
    /// The plan's name.
    pub name: String,
    /// The protocol.
    pub protocol: String,
    /// The rows, in the plan's order.
    pub rows: Vec<Row>,
}

/// Merge every case of the store's `study.json` into one table.
pub fn collect(store: &Store) -> Result<Table, crate::Error> {
    let index: StudyIndex = store.read_index()?;
    let mut rows = Vec::with_capacity(index.cases.len());
    for c in &index.cases {
        rows.push(row(store, c.index, &c.hash, &c.config)?);
    }
    rows.sort_by_key(|r| r.index);
    Ok(Table { ridgesim_version: crate::VERSION.into(), name: index.name, protocol: index.protocol, rows })
}

fn opt(x: Option<f64>) -> String {
    x.map_or(String::new(), |v| v.to_string())
}

impl Table {
    /// Rows of each status.
    pub fn count(&self, status: Status) -> usize {
        self.rows.iter().filter(|r| r.status == status).count()
    }

    /// The table as CSV: the axes, status, the protocol's columns, seconds last. Numbers in
    /// their shortest round-trip form, so the CSV is exact.
    pub fn csv(&self) -> String {
        let k = self
            .rows
            .iter()
            .filter_map(|r| match &r.headline {
                Some(Headline::Modes(h)) => Some(h.eigenvalues.len()),
                _ => None,
            })
            .max()
            .unwrap_or(0);
        let cols: Vec<String> = match self.protocol.as_str() {
            "relax" => [
                "energy",
                "energy_bending",
                "energy_stretching",
                "bending_to_stretching",
                "vertex_distance",
                "vertex_inset",
                "ridge_width",
                "midpoint_strain_scaled",
                "midpoint_curvature_scaled",
                "iterations",
                "energy_vertex_cores",
            ]
            .map(String::from)
            .to_vec(),
            "buckle" => [
                "energy_rest",
                "load_threshold",
                "delta_c",
                "delta_c_scaled",
                "energy_threshold",
                "energy_ratio",
                "max_ratio",
                "gamma",
                "delta0",
                "buckle_position",
                "new_ridges",
                "new_ridge_length",
                "steps",
                "energy_rest_vertex_cores",
                "energy_threshold_vertex_cores",
            ]
            .map(String::from)
            .to_vec(),
            _ => {
                ["load", "delta", "stable", "converged"].map(String::from).into_iter().chain((1..=k).map(|j| format!("eig_{j}"))).collect()
            }
        };
        let mut out =
            format!("index,hash,lambda,dihedral_deg,flanks,resolution,vertex_floor,ridge_cells,start,status,{},seconds\n", cols.join(","));
        for r in &self.rows {
            let values: Vec<String> = match &r.headline {
                None => vec![String::new(); cols.len()],
                Some(Headline::Relax(h)) => vec![
                    h.energy.to_string(),
                    h.energy_bending.to_string(),
                    h.energy_stretching.to_string(),
                    opt(h.bending_to_stretching),
                    h.vertex_distance.to_string(),
                    h.vertex_inset.to_string(),
                    opt(h.ridge_width),
                    opt(h.midpoint_strain_scaled),
                    opt(h.midpoint_curvature_scaled),
                    h.iterations.to_string(),
                    opt(h.energy_vertex_cores),
                ],
                Some(Headline::Buckle(h)) => vec![
                    h.energy_rest.to_string(),
                    opt(h.load_threshold),
                    opt(h.delta_c),
                    opt(h.delta_c_scaled),
                    opt(h.energy_threshold),
                    opt(h.energy_ratio),
                    opt(h.max_ratio),
                    opt(h.gamma),
                    opt(h.delta0),
                    opt(h.buckle_position),
                    h.new_ridges.map_or(String::new(), |n| n.to_string()),
                    opt(h.new_ridge_length),
                    h.steps.to_string(),
                    opt(h.energy_rest_vertex_cores),
                    opt(h.energy_threshold_vertex_cores),
                ],
                Some(Headline::Modes(h)) => [h.load.to_string(), h.delta.to_string(), h.stable.to_string(), h.converged.to_string()]
                    .into_iter()
                    .chain((0..k).map(|j| opt(h.eigenvalues.get(j).copied())))
                    .collect(),
            };
            out += &format!(
                "{},{},{},{},{},{},{},{},{},{},{},{}\n",
                r.index,
                r.hash,
                r.lambda,
                r.dihedral_deg,
                r.flanks.name(),
                r.resolution,
                r.vertex_floor,
                r.ridge_cells.map_or(String::new(), |n| n.to_string()),
                start_name(r.start),
                r.status.name(),
                values.join(","),
                opt(r.seconds)
            );
        }
        out
    }
}

/// `outward`, `sharp` or `both`.
pub fn start_name(s: Start) -> &'static str {
    match s {
        Start::Outward => "outward",
        Start::Sharp => "sharp",
        Start::Both => "both",
    }
}

#[cfg(test)]
mod tests {
    use super::{BuckleHeadline, Headline};

    fn buckle(energy_rest: f64, energy_threshold: Option<f64>, delta_c: Option<f64>) -> Headline {
        Headline::Buckle(BuckleHeadline {
            energy_rest,
            load_threshold: delta_c.map(|_| 1e-12),
            delta_c,
            delta_c_scaled: None,
            energy_threshold,
            energy_ratio: energy_threshold.filter(|_| energy_rest > 0.0).map(|e| e / energy_rest),
            max_ratio: None,
            gamma: None,
            delta0: None,
            buckle_position: None,
            new_ridges: None,
            new_ridge_length: None,
            steps: 32,
            energy_rest_vertex_cores: None,
            energy_threshold_vertex_cores: None,
        })
    }

    #[test]
    fn the_progress_phrase_tells_a_buckled_shell_from_an_unbuckled_path() {
        assert_eq!(buckle(8.0, Some(10.0), Some(3e-3)).phrase(), "Δ_c = 3.00000e-3, E_c/E₀ = 1.2500");
        // A shell rests at E₀ = 0: no ratio, but it buckled (this once read "not buckled").
        assert_eq!(buckle(0.0, Some(4.6937), Some(2.6e-3)).phrase(), "Δ_c = 2.60000e-3, E_c − E₀ = 4.6937");
        assert_eq!(buckle(8.0, None, None).phrase(), "E₀ = 8.000000, not buckled in 32 steps");
    }
}
