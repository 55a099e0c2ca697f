//! `ridgesim mesh`: the graded mesh in its sharp-fold start.

use super::{CliError, RidgeArgs, print_json};
use crate::io::vtu::{DataArray, VtuMesh, write_vtu};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct MeshArgs {
    #[command(flatten)]
    pub ridge: RidgeArgs,
    /// Output directory (created if missing); the mesh is written as DIR/mesh.vtu.
    #[arg(long)]
    pub out: PathBuf,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: MeshArgs) -> Result<(), CliError> {
    let config = a.ridge.config()?;
    let ridge = config.build()?;
    let sheet = &ridge.model.sheet;
    let q = ridge.mesh.mesh.quality();
    let h = crate::mesh::thickness(config.lambda, config.nu);
    let w = &ridge.mesh.grading;
    let bis = &ridge.mesh.bisector;
    let mid = bis.len() / 2;
    let across_mid = ridge.mesh.mesh.material[bis[mid + 1]][1] - ridge.mesh.mesh.material[bis[mid]][1];
    let summary = serde_json::json!({
        "ridgesim_version": super::VERSION,
        "config": config,
        "lambda": config.lambda,
        "dihedral_deg": config.dihedral_deg,
        "flanks": config.flanks,
        "resolution": config.resolution,
        "thickness_h": h,
        "nodes": q.nodes,
        "triangles": q.triangles,
        "dofs": sheet.n_dofs,
        "min_spacing": q.min_spacing,
        "max_spacing": q.max_spacing,
        "vertex_spacing": w[1] - w[0],
        "across_ridge_spacing_mid": across_mid,
        "ridge_width_scale": config.lambda.cbrt(),
        "worst_neighbour_ratio": q.worst_neighbour_ratio,
        "worst_fit_condition": sheet.worst_fit_condition(),
        "mesh_file": "mesh.vtu",
    });
    let vtu = sheet_vtu(sheet, &sheet.x0, &summary);
    let path = a.out.join("mesh.vtu");
    write_vtu(&path, &vtu).map_err(|e| CliError::Failed(e.to_string()))?;
    if a.json {
        print_json(&summary);
    } else {
        println!("ridgesim {} — mesh: {}", super::VERSION, crate::mesh::describe(&config.mesh_spec(), &ridge.geometry));
        println!("  nodes {}   triangles {}   reduced dofs {}", q.nodes, q.triangles, sheet.n_dofs);
        println!(
            "  spacing {:.3e} … {:.3e}  (h = {:.3e}; vertex {:.2} h; across mid-ridge {:.3e} = λ^(1/3)/{:.0})",
            q.min_spacing,
            q.max_spacing,
            h,
            (w[1] - w[0]) / h,
            summary["across_ridge_spacing_mid"].as_f64().unwrap_or(0.0),
            config.lambda.cbrt() / summary["across_ridge_spacing_mid"].as_f64().unwrap_or(1.0)
        );
        println!(
            "  worst neighbour size ratio {:.3}   worst bending-fit condition {:.1}",
            q.worst_neighbour_ratio,
            sheet.worst_fit_condition()
        );
        println!("  wrote {}", path.display());
    }
    Ok(())
}

/// A sheet configuration as a VTU: positions, material coordinates, dof counts, metadata.
pub fn sheet_vtu(sheet: &crate::sheet::Sheet, x: &[crate::vec3::Vec3], meta: &serde_json::Value) -> VtuMesh {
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
        metadata: vec![("summary".into(), meta.to_string())],
    }
}
