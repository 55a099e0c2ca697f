//! `ridgesim energy`: energy terms of a user's configuration.

use super::{CliError, print_json};
use crate::energy::{Material, Model};
use crate::io::vtu::read_vtu;
use crate::mesh::Mesh;
use crate::sheet::Sheet;
use std::path::PathBuf;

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
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: EnergyArgs) -> Result<(), CliError> {
    let material = Material::new(a.lambda, a.nu, a.nu_b)?;
    let vtu = read_vtu(&a.mesh)?;
    let name = a.mesh.display().to_string();
    let field = vtu
        .point_array("material")
        .ok_or_else(|| CliError::Input(crate::error::InputError::new("mesh", format!("{name}: no point field 'material' (2 components: the material coordinates)"))))?;
    if field.components != 2 {
        return Err(CliError::Input(crate::error::InputError::new("mesh", format!("{name}: point field 'material' has {} components, expected 2", field.components))));
    }
    let material_xy: Vec<[f64; 2]> = field.values.chunks(2).map(|c| [c[0], c[1]]).collect();
    if material_xy.iter().any(|p| !p[0].is_finite() || !p[1].is_finite()) {
        return Err(CliError::Input(crate::error::InputError::new("mesh", format!("{name}: point field 'material' has a non-finite value"))));
    }
    let mesh = Mesh { material: material_xy, triangles: vtu.triangles.clone() };
    let sheet = Sheet::new(mesh, vtu.points.clone(), vec![], &|_, _| None).map_err(|e| CliError::Input(crate::error::InputError::new("mesh", format!("{name}: {e}"))))?;
    let model = Model::new(sheet, material);
    let q = vec![0.0; model.n_dofs()];
    let mut g = vec![0.0; model.n_dofs()];
    let e = model.energy_gradient(&q, &mut g);
    let gn = Model::gradient_norm(&g);
    let summary = serde_json::json!({
        "ridgesim_version": super::VERSION,
        "mesh": name,
        "material": material,
        "nodes": model.sheet.n_nodes(),
        "triangles": model.sheet.mesh.triangles.len(),
        "energy": { "bending": e.bending, "stretching": e.stretching, "total": e.total },
        "gradient_norm": gn,
        "free_edges": "bending fit uses a zero-height ghost (the own vertex reflected across the edge in the triangle's plane)",
    });
    if a.json {
        print_json(&summary);
    } else {
        println!("ridgesim {} — energy of {name} (λ = {:e}, ν = {}, ν_b = {})", super::VERSION, a.lambda, a.nu, a.nu_b);
        println!("  energy.bending    {:.10e}", e.bending);
        println!("  energy.stretching {:.10e}", e.stretching);
        println!("  energy.total      {:.10e}", e.total);
        println!("  gradient norm     {:.4e}", gn);
    }
    Ok(())
}
