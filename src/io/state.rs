//! Sheet states as `.vtu` meshes, and sheets read back from them.
//!
//! [`sheet_vtu`] writes a configuration of a sheet (positions, material coordinates, dof
//! counts, triangle areas and fit conditions); [`state_vtu`] adds the displacement and the
//! per-triangle energy densities, strain and curvature of a state `q` of a ridge. Both embed a
//! JSON summary as the metadata comment `<!-- ridgesim:summary=… -->`. [`sheet_from_vtu`] is
//! the inverse used by `ridgesim energy` for foreign files: a free-edge sheet whose material
//! coordinates come from the point field `material` and whose start positions are the file's
//! points. For ridgesim's own files, [`provenance`] reads the ridge configuration back from the
//! summary and [`ridge_state_from_vtu`] rebuilds that ridge (mirror planes included) and
//! recovers the state `q` of the file's positions, checked.

use super::vtu::{DataArray, VtuError, VtuFormat, VtuMesh, write_vtu_as};
use crate::config::{Ridge, RidgeConfig};
use crate::mesh::Mesh;
use crate::sheet::{Sheet, SheetError};
use crate::vec3::Vec3;
use serde::Serialize;
use std::path::Path;

/// The metadata key under which the summary is stored.
pub const SUMMARY_KEY: &str = "summary";

/// A configuration `x` of `sheet` as a VTU mesh: the positions `x` as points, the triangles,
/// the point fields `material` (2 components) and `dofs` (free dofs of each node), the cell
/// fields `area` and `fit_condition` (of the bending fit), and `summary` as compact JSON in
/// the metadata entry [`SUMMARY_KEY`].
///
/// The JSON is that of `serde_json::Value` (object keys sorted), whatever type `summary` is.
/// A summary that cannot be represented as JSON (a map with non-string keys) is stored as
/// `{"summary_error": "<why>"}`.
pub fn sheet_vtu(sheet: &Sheet, x: &[Vec3], summary: &impl Serialize) -> VtuMesh {
    let summary = match serde_json::to_value(summary) {
        Ok(v) => v.to_string(),
        Err(e) => serde_json::json!({ "summary_error": e.to_string() }).to_string(),
    };
    VtuMesh {
        points: x.to_vec(),
        triangles: sheet.mesh.triangles.clone(),
        point_data: vec![
            DataArray { name: "material".into(), components: 2, values: sheet.mesh.material.iter().flat_map(|p| *p).collect() },
            DataArray { name: "dofs".into(), components: 1, values: sheet.dof_count.iter().map(|&k| k as f64).collect() },
        ],
        cell_data: vec![
            DataArray { name: "area".into(), components: 1, values: sheet.stretch.iter().map(|s| s.area).collect() },
            DataArray { name: "fit_condition".into(), components: 1, values: sheet.bend.iter().map(|b| b.condition).collect() },
        ],
        metadata: vec![(SUMMARY_KEY.into(), summary)],
    }
}

/// The state `q` (reduced dofs) of `ridge` as a VTU mesh: [`sheet_vtu`] at the positions of
/// `q`, plus the point field `displacement` (3 components, from the start positions) and the
/// cell fields `bending_density`, `stretching_density`, `energy_density` (their sum; energy
/// per unit material area), `strain` (Green strain ε₁₁, ε₁₂, ε₂₂) and `curvature` (C₁₁, C₁₂,
/// C₂₂), both in material coordinates.
pub fn state_vtu(ridge: &Ridge, q: &[f64], summary: &impl Serialize) -> VtuMesh {
    model_state_vtu(&ridge.model, q, summary)
}

/// [`state_vtu`] of any model (a ridge's, a cylinder's): the same point and cell fields.
pub fn model_state_vtu(model: &crate::energy::Model, q: &[f64], summary: &impl Serialize) -> VtuMesh {
    let sheet = &model.sheet();
    let x = sheet.positions(q);
    let f = model.triangle_fields(q);
    let mut vtu = sheet_vtu(sheet, &x, summary);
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
    vtu
}

/// The .vtu of a normal-mode analysis: the state's sheet ([`sheet_vtu`]) with, per mode j,
/// its normal displacement `mode_j` and 3-D displacement `mode_j_vector` as point fields.
pub fn modes_vtu(ridge: &Ridge, q: &[f64], shapes: &[&crate::modes::ModeShape], summary: &impl Serialize) -> VtuMesh {
    let mut vtu = sheet_vtu(ridge.model.sheet(), &ridge.model.sheet().positions(q), summary);
    for (j, shape) in shapes.iter().enumerate() {
        vtu.point_data.push(DataArray { name: format!("mode_{}", j + 1), components: 1, values: shape.normal.clone() });
        let values = shape.displacement.iter().flatten().copied().collect();
        vtu.point_data.push(DataArray { name: format!("mode_{}_vector", j + 1), components: 3, values });
    }
    vtu
}

/// Write [`state_vtu`] of `ridge` at `q` to `path`, atomically, in the default format
/// (compressed binary; see [`super::vtu::write_vtu`]).
pub fn write_state_vtu(path: &Path, ridge: &Ridge, q: &[f64], summary: &impl Serialize) -> Result<(), VtuError> {
    write_state_vtu_as(path, ridge, q, summary, VtuFormat::default())
}

/// [`write_state_vtu`] in `format`.
pub fn write_state_vtu_as(path: &Path, ridge: &Ridge, q: &[f64], summary: &impl Serialize, format: VtuFormat) -> Result<(), VtuError> {
    write_vtu_as(path, &state_vtu(ridge, q, summary), format)
}

/// Why a `.vtu` mesh does not describe a sheet ([`sheet_from_vtu`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SheetFromVtuError {
    /// The mesh has no point field `material`.
    #[error("no point field 'material' (2 components: the material coordinates)")]
    NoMaterial,
    /// The point field `material` does not have 2 components.
    #[error("point field 'material' has {components} components, expected 2")]
    MaterialComponents {
        /// The number of components it has.
        components: usize,
    },
    /// The point field `material` does not have one entry per point.
    #[error("point field 'material' has {entries} entries, but there are {points} points")]
    MaterialCount {
        /// Its number of entries.
        entries: usize,
        /// The number of points.
        points: usize,
    },
    /// The mesh has no triangles (nothing to evaluate).
    #[error("the mesh has no triangles")]
    NoTriangles,
    /// A material coordinate is NaN or infinite.
    #[error("point field 'material' has a non-finite value at point {point}")]
    NonFiniteMaterial {
        /// The first point with one.
        point: usize,
    },
    /// The mesh is not a valid sheet (bad triangles, a singular bending fit, …).
    #[error(transparent)]
    Sheet(#[from] SheetError),
}

/// The free sheet (no constraint planes) that `vtu` describes: material coordinates from the
/// 2-component point field `material`, start positions from the points, triangles as they are.
pub fn sheet_from_vtu(vtu: &VtuMesh) -> Result<Sheet, SheetFromVtuError> {
    if vtu.triangles.is_empty() {
        return Err(SheetFromVtuError::NoTriangles);
    }
    let field = vtu.point_array("material").ok_or(SheetFromVtuError::NoMaterial)?;
    if field.components != 2 {
        return Err(SheetFromVtuError::MaterialComponents { components: field.components });
    }
    if field.values.len() != 2 * vtu.points.len() {
        return Err(SheetFromVtuError::MaterialCount { entries: field.values.len() / 2, points: vtu.points.len() });
    }
    let material: Vec<[f64; 2]> = field.values.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
    if let Some(point) = material.iter().position(|p| !p[0].is_finite() || !p[1].is_finite()) {
        return Err(SheetFromVtuError::NonFiniteMaterial { point });
    }
    let mesh = Mesh { material, triangles: vtu.triangles.clone() };
    Ok(Sheet::new(mesh, vtu.points.clone(), vec![], &|_, _| None)?)
}

/// Why a ridgesim file does not describe the ridge of its provenance ([`provenance`],
/// [`ridge_state_from_vtu`]).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RidgeFromVtuError {
    /// The summary is not JSON, or its `config` is not a ridge configuration.
    #[error("its ridgesim summary has an unreadable config ({0})")]
    Provenance(String),
    /// The configuration is out of range or its ridge cannot be built.
    #[error("the ridge of its provenance cannot be built: {0}")]
    Build(String),
    /// The file's mesh is not the ridge's mesh.
    #[error("its mesh is not the mesh of its provenance: {0}")]
    Mesh(String),
    /// The positions are not a configuration of the ridge (off its mirror planes or vertex
    /// lines): rebuilding them from their reduced coordinates moves a node.
    #[error("point {point} is {distance:.3e} off the mirror-plane constraints of its provenance (tolerance {tolerance:e})")]
    Constraints {
        /// The node that moved most.
        point: usize,
        /// How far it moved.
        distance: f64,
        /// The tolerance.
        tolerance: f64,
    },
}

/// How far from the positions their reduction may rebuild them ([`ridge_state_from_vtu`]).
pub const REDUCTION_TOLERANCE: f64 = 1e-9;
/// How far the file's material coordinates may lie from the rebuilt mesh's.
pub const MATERIAL_TOLERANCE: f64 = 1e-12;

/// The ridge configuration a ridgesim file records: the `config` of the summary (metadata
/// [`SUMMARY_KEY`], written by [`sheet_vtu`]). `None` for a file without a summary or whose
/// summary has no `config` (a foreign file); an error for a `config` that cannot be read.
pub fn provenance(vtu: &VtuMesh) -> Result<Option<RidgeConfig>, RidgeFromVtuError> {
    let Some((_, text)) = vtu.metadata.iter().find(|(k, _)| k == SUMMARY_KEY) else {
        return Ok(None);
    };
    let summary: serde_json::Value = serde_json::from_str(text).map_err(|e| RidgeFromVtuError::Provenance(e.to_string()))?;
    match summary.get("config") {
        None => Ok(None),
        Some(c) => serde_json::from_value(c.clone()).map(Some).map_err(|e| RidgeFromVtuError::Provenance(e.to_string())),
    }
}

/// The ridge of `config` (mirror planes and all) and the reduced state `q` of the positions of
/// `vtu`: checks that the file's mesh is the ridge's (node count, triangles, material
/// coordinates to [`MATERIAL_TOLERANCE`]) and that the positions rebuilt from `q` are the
/// file's to [`REDUCTION_TOLERANCE`].
pub fn ridge_state_from_vtu(vtu: &VtuMesh, config: &RidgeConfig) -> Result<(Ridge, Vec<f64>), RidgeFromVtuError> {
    let ridge = config.build().map_err(|e| RidgeFromVtuError::Build(e.to_string()))?;
    let sheet = ridge.model.sheet();
    let mesh = |m: String| RidgeFromVtuError::Mesh(m);
    if vtu.points.len() != sheet.n_nodes() {
        return Err(mesh(format!("{} points, the ridge has {} nodes", vtu.points.len(), sheet.n_nodes())));
    }
    if vtu.triangles != sheet.mesh.triangles {
        let t = vtu
            .triangles
            .iter()
            .zip(&sheet.mesh.triangles)
            .position(|(a, b)| a != b)
            .unwrap_or(vtu.triangles.len().min(sheet.mesh.triangles.len()));
        return Err(mesh(format!(
            "triangle {t} differs ({} triangles, the ridge has {})",
            vtu.triangles.len(),
            sheet.mesh.triangles.len()
        )));
    }
    if let Some(field) = vtu.point_array("material") {
        if field.components != 2 || field.values.len() != 2 * sheet.n_nodes() {
            return Err(mesh("point field 'material' is not 2 components per point".into()));
        }
        for (i, (m, r)) in field.values.chunks_exact(2).zip(&sheet.mesh.material).enumerate() {
            let d = (m[0] - r[0]).abs().max((m[1] - r[1]).abs());
            if !(d <= MATERIAL_TOLERANCE) {
                return Err(mesh(format!("material coordinate of point {i} is {d:.3e} from the ridge's")));
            }
        }
    }
    let q = sheet.reduce(&vtu.points);
    let back = sheet.positions(&q);
    let (point, distance) = back
        .iter()
        .zip(&vtu.points)
        .map(|(a, b)| crate::vec3::norm(crate::vec3::sub(*a, *b)))
        .enumerate()
        .fold((0, 0.0), |(bi, bd), (i, d)| if !(d <= bd) { (i, d) } else { (bi, bd) });
    if !(distance <= REDUCTION_TOLERANCE) {
        return Err(RidgeFromVtuError::Constraints { point, distance, tolerance: REDUCTION_TOLERANCE });
    }
    Ok((ridge, q))
}
