//! `ridgesim energy`: energy terms of a user's configuration.

use super::{CliError, print_json};
use crate::energy::{Material, Model};
use crate::error::InputError;
use crate::io::state::sheet_from_vtu;
use crate::io::vtu::{VtuError, read_vtu};
use std::path::PathBuf;

/// Options of `ridgesim energy`.
#[derive(clap::Args, Debug)]
pub struct EnergyArgs {
    /// A .vtu whose points are the current positions and whose 2-component point field
    /// `material` holds the material coordinates.
    #[arg(long)]
    pub mesh: PathBuf,
    /// Thickness aspect ratio λ (Yh = 1/λ²), > 0.
    #[arg(long, default_value_t = 1e-3, allow_hyphen_values = true)]
    pub lambda: f64,
    /// Poisson ratio of the stretching energy, −0.99 ≤ ν ≤ 0.499.
    #[arg(long, default_value_t = 1.0 / 3.0, allow_hyphen_values = true)]
    pub nu: f64,
    /// Poisson ratio of the bending energy.
    #[arg(long = "nu-b", default_value_t = 0.0, allow_hyphen_values = true)]
    pub nu_b: f64,
    /// Print the result as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// The energy terms, as printed with `--json`.
#[derive(serde::Serialize)]
struct EnergyTerms {
    bending: f64,
    stretching: f64,
    total: f64,
}

/// The result printed with `--json`.
#[derive(serde::Serialize)]
struct EnergySummary {
    ridgesim_version: &'static str,
    mesh: String,
    material: Material,
    nodes: usize,
    triangles: usize,
    energy: EnergyTerms,
    gradient_norm: f64,
    free_edges: &'static str,
}

/// A --mesh file that is missing or unusable is bad input naming `mesh` (exit 2); other
/// failures to read it stay I/O failures (exit 3).
fn mesh_error(e: VtuError) -> CliError {
    match &e {
        VtuError::Io { source, .. } if source.kind() != std::io::ErrorKind::NotFound => e.into(),
        _ => InputError::new("mesh", e.to_string()).into(),
    }
}

/// Read the configuration, evaluate its energy terms and gradient at rest, print them.
pub fn run(a: EnergyArgs) -> Result<(), CliError> {
    let material = Material::new(a.lambda, a.nu, a.nu_b)?;
    let vtu = read_vtu(&a.mesh).map_err(mesh_error)?;
    let name = a.mesh.display().to_string();
    let sheet = sheet_from_vtu(&vtu).map_err(|e| InputError::new("mesh", format!("{name}: {e}")))?;
    let model = Model::new(sheet, material);
    let mut g = vec![0.0; model.n_dofs()];
    let e = model.energy_gradient(&vec![0.0; model.n_dofs()], &mut g);
    let gn = Model::gradient_norm(&g);
    if a.json {
        let s = EnergySummary {
            ridgesim_version: super::VERSION,
            mesh: name,
            material,
            nodes: model.sheet().n_nodes(),
            triangles: model.sheet().mesh.triangles.len(),
            energy: EnergyTerms { bending: e.bending, stretching: e.stretching, total: e.total },
            gradient_norm: gn,
            free_edges: "bending fit uses a zero-height ghost (the own vertex reflected across the edge in the triangle's plane)",
        };
        print_json(&serde_json::to_value(&s).unwrap_or_default());
    } else {
        println!("ridgesim {} — energy of {name} (λ = {:e}, ν = {}, ν_b = {})", super::VERSION, a.lambda, a.nu, a.nu_b);
        println!("  energy.bending    {:.10e}", e.bending);
        println!("  energy.stretching {:.10e}", e.stretching);
        println!("  energy.total      {:.10e}", e.total);
        println!("  gradient norm     {:.4e}", gn);
    }
    Ok(())
}
