//! A sheet state as a .vtu (temporary: replaced by the io split).

use crate::config::Ridge;
use crate::io::vtu::{DataArray, VtuError, VtuMesh, write_vtu};
use std::path::Path;

/// One state as a .vtu: positions, displacement, per-triangle energy densities, strain, curvature.
pub fn state_vtu(ridge: &Ridge, q: &[f64], summary: &impl serde::Serialize) -> VtuMesh {
    let sheet = &ridge.model.sheet;
    let x = sheet.positions(q);
    let f = ridge.model.triangle_fields(q);
    let meta = serde_json::to_value(summary).unwrap_or_default();
    let mut vtu = crate::cli::sheet_vtu_compat(sheet, &x, &meta);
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

/// Write [`state_vtu`] atomically.
pub fn write_state_vtu(path: &Path, ridge: &Ridge, q: &[f64], summary: &impl serde::Serialize) -> Result<(), VtuError> {
    write_vtu(path, &state_vtu(ridge, q, summary))
}
