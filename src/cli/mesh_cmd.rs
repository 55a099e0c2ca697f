//! `ridgesim mesh`: the graded mesh in its sharp-fold start.

use super::{CliError, RidgeArgs, print_json};
use crate::config::RidgeConfig;
use crate::geometry::Flanks;
use std::path::PathBuf;

use crate::io::state::sheet_vtu;

/// Options of `ridgesim mesh`.
#[derive(clap::Args, Debug)]
pub struct MeshArgs {
    #[command(flatten)]
    pub ridge: RidgeArgs,
    #[command(flatten)]
    pub output: super::OutputArgs,
    /// Output directory (created if missing); the mesh is written as DIR/mesh.vtu. Without it
    /// nothing is written: the summary only.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// The summary printed with `--json` and embedded in mesh.vtu.
#[derive(serde::Serialize)]
struct MeshSummary {
    ridgesim_version: &'static str,
    config: RidgeConfig,
    lambda: f64,
    dihedral_deg: f64,
    flanks: Flanks,
    resolution: u32,
    thickness_h: f64,
    nodes: usize,
    triangles: usize,
    dofs: usize,
    min_spacing: f64,
    max_spacing: f64,
    vertex_spacing: f64,
    across_ridge_spacing_mid: f64,
    ridge_width_scale: f64,
    #[serde(flatten)]
    along_ridge: crate::mesh::BandReport,
    midpoint_node: bool,
    worst_neighbour_ratio: f64,
    worst_fit_condition: f64,
    /// The file written in the output directory; None without `--out`.
    mesh_file: Option<&'static str>,
}

/// Build the ridge's mesh, write DIR/mesh.vtu in the sharp-fold start (with `--out`), print the
/// summary.
pub fn run(a: MeshArgs) -> Result<(), CliError> {
    let config = a.ridge.config()?;
    if let Some(out) = &a.out {
        let _output_lock = super::prepare_output_dir(out)?;
    }
    let ridge = config.build()?;
    let (sheet, mesh) = (&ridge.model.sheet(), &ridge.mesh);
    let q = mesh.mesh.quality();
    let h = crate::mesh::thickness(config.lambda, config.nu);
    let w = &mesh.grading;
    let s = MeshSummary {
        ridgesim_version: super::VERSION,
        config,
        lambda: config.lambda,
        dihedral_deg: config.dihedral_deg,
        flanks: config.flanks,
        resolution: config.resolution,
        thickness_h: h,
        nodes: q.nodes,
        triangles: q.triangles,
        dofs: sheet.n_dofs,
        min_spacing: q.min_spacing,
        max_spacing: q.max_spacing,
        vertex_spacing: w[1] - w[0],
        across_ridge_spacing_mid: mesh.across_ridge_spacing_mid(),
        ridge_width_scale: config.lambda.cbrt(),
        along_ridge: crate::mesh::band_report(mesh, config.lambda),
        midpoint_node: mesh.has_midpoint_node(),
        worst_neighbour_ratio: q.worst_neighbour_ratio,
        worst_fit_condition: sheet.worst_fit_condition(),
        mesh_file: a.out.as_ref().map(|_| "mesh.vtu"),
    };
    let path = match &a.out {
        Some(out) => {
            let mut set = super::begin(out)?;
            a.output.write_vtu(&mut set, "mesh.vtu", &sheet_vtu(sheet, &sheet.x0, &s))?;
            super::commit(set)?;
            Some(out.join("mesh.vtu"))
        }
        None => None,
    };
    if a.json {
        print_json(&serde_json::to_value(&s).unwrap_or_default());
        return Ok(());
    }
    println!("ridgesim {} — mesh: {}", super::VERSION, crate::mesh::describe(&config.mesh_spec(), &ridge.geometry));
    println!("  nodes {}   triangles {}   reduced dofs {}", q.nodes, q.triangles, sheet.n_dofs);
    println!(
        "  spacing {:.3e} … {:.3e}  (h = {h:.3e}; vertex {:.2} h; across mid-ridge {:.3e} = λ^(1/3)/{:.0})",
        q.min_spacing,
        q.max_spacing,
        s.vertex_spacing / h,
        s.across_ridge_spacing_mid,
        s.ridge_width_scale / s.across_ridge_spacing_mid
    );
    let b = &s.along_ridge;
    println!(
        "  along mid-ridge {:.3e} = {:.1} cells per critical wavelength 2πλ^(2/3) = {:.3e}; band |v| ≤ {:.3e}: longest cell along {:.3e}, worst aspect {:.1}{}",
        b.along_ridge_spacing_mid,
        b.cells_per_wavelength,
        b.critical_wavelength,
        b.band_half_width,
        b.band_max_along_spacing,
        b.band_worst_aspect_ratio,
        if s.midpoint_node { "; the midpoint is a node" } else { "" }
    );
    println!("  worst neighbour size ratio {:.3}   worst bending-fit condition {:.1}", q.worst_neighbour_ratio, s.worst_fit_condition);
    if let Some(path) = path {
        println!("  wrote {}", path.display());
    }
    Ok(())
}
