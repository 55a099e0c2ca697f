//! `ridgesim energy`: energy terms of a configuration read from a .vtu file — on the ridge
//! its provenance records (a ridgesim file), or on a free-edge sheet from the options.

use super::{CliError, print_json};
use crate::config::RidgeConfig;
use crate::energy::{Energies, Material, Model};
use crate::error::InputError;
use crate::io::state::{provenance, ridge_state_from_vtu, sheet_from_vtu};
use crate::io::vtu::{VtuError, read_vtu};
use std::path::PathBuf;

/// Defaults of the material options when the file has no provenance.
const DEFAULT_LAMBDA: f64 = 1e-3;
const DEFAULT_NU: f64 = 1.0 / 3.0;
const DEFAULT_NU_B: f64 = 0.0;

/// Options of `ridgesim energy`.
#[derive(clap::Args, Debug)]
pub struct EnergyArgs {
    /// A .vtu whose points are the current positions and whose 2-component point field
    /// `material` holds the material coordinates. A file ridgesim wrote (its summary records
    /// the ridge's config) is evaluated on that ridge, mirror planes included; any other on a
    /// sheet with free edges.
    #[arg(long)]
    pub mesh: PathBuf,
    /// Thickness aspect ratio λ (Yh = 1/λ²), 1e-10 ≤ λ ≤ 1 (default 1e-3, or the file's own; a value
    /// that contradicts the file's provenance is an error).
    #[arg(long, allow_hyphen_values = true)]
    pub lambda: Option<f64>,
    /// Poisson ratio of the stretching energy, −0.99 ≤ ν ≤ 0.499 (default 1/3, or the file's).
    #[arg(long, allow_hyphen_values = true)]
    pub nu: Option<f64>,
    /// Poisson ratio of the bending energy (default 0, or the file's).
    #[arg(long = "nu-b", allow_hyphen_values = true)]
    pub nu_b: Option<f64>,
    /// Print the result as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Which sheet the energy was evaluated on (the `ridge` field of the output).
const FROM_PROVENANCE: &str = "from file provenance";
const FREE_EDGES: &str = "free edges, options";

/// The result printed with `--json`.
#[derive(serde::Serialize)]
struct EnergySummary {
    ridgesim_version: &'static str,
    mesh: String,
    /// [`FROM_PROVENANCE`] or [`FREE_EDGES`].
    ridge: &'static str,
    /// The ridge configuration (from the file's provenance only).
    config: Option<RidgeConfig>,
    material: Material,
    nodes: usize,
    triangles: usize,
    dofs: usize,
    energy: Energies,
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

/// An explicit option that contradicts the file's provenance.
fn agrees(field: &str, given: Option<f64>, recorded: f64) -> Result<(), CliError> {
    match given {
        Some(v) if !((v - recorded).abs() <= 1e-12 * recorded.abs().max(1e-300)) => Err(InputError::new(
            field,
            format!(
                "got {v}, but the file's provenance records {recorded}; drop --{field} (the file's own is used) or pass the same value"
            ),
        )
        .into()),
        _ => Ok(()),
    }
}

/// Read the configuration, evaluate its energy terms and gradient, print them.
pub fn run(a: EnergyArgs) -> Result<(), CliError> {
    // The options first (nothing read on bad options), then the file.
    if let Some(l) = a.lambda {
        // Thinner than 1e-10 the stretching modulus 1/λ² overflows energies; thicker than 1 is no sheet.
        crate::error::in_range("lambda", l, 1e-10, 1.0)?;
    }
    let given = Material::new(a.lambda.unwrap_or(DEFAULT_LAMBDA), a.nu.unwrap_or(DEFAULT_NU), a.nu_b.unwrap_or(DEFAULT_NU_B))?;
    super::settle_input(&a.mesh);
    let vtu = read_vtu(&a.mesh).map_err(mesh_error)?;
    let name = a.mesh.display().to_string();
    let bad = |m: String| -> CliError { InputError::new("mesh", format!("{name}: {m}")).into() };
    if vtu.triangles.is_empty() {
        return Err(bad("the mesh has no triangles".into()));
    }
    let config = provenance(&vtu).map_err(|e| bad(e.to_string()))?;
    let (model, q, ridge, config) = match config {
        Some(c) => {
            agrees("lambda", a.lambda, c.lambda)?;
            agrees("nu", a.nu, c.nu)?;
            agrees("nu-b", a.nu_b, c.nu_b)?;
            let (r, q) = ridge_state_from_vtu(&vtu, &c).map_err(|e| bad(e.to_string()))?;
            (r.model, q, FROM_PROVENANCE, Some(c))
        }
        None => {
            let sheet = sheet_from_vtu(&vtu).map_err(|e| bad(e.to_string()))?;
            let model = Model::new(sheet, given);
            let q = vec![0.0; model.n_dofs()];
            (model, q, FREE_EDGES, None)
        }
    };
    let mut g = vec![0.0; model.n_dofs()];
    let e = model.energy_gradient(&q, &mut g);
    let gn = Model::gradient_norm(&g);
    if !(e.total.is_finite() && gn.is_finite()) {
        return Err(bad(format!("the energy is not finite (E = {:e}, |g| = {gn:e}): coordinates too large or degenerate", e.total)));
    }
    let material = model.material;
    if a.json {
        let s = EnergySummary {
            ridgesim_version: super::VERSION,
            mesh: name,
            ridge,
            config,
            material,
            nodes: model.sheet().n_nodes(),
            triangles: model.sheet().mesh.triangles.len(),
            dofs: model.n_dofs(),
            energy: e,
            gradient_norm: gn,
            free_edges: if config.is_some() {
                "none: the ridge's edges lie on its mirror planes (reflected stencils); no load term"
            } else {
                "bending fit uses a zero-height ghost (the own vertex reflected across the edge in the triangle's plane)"
            },
        };
        print_json(&serde_json::to_value(&s).unwrap_or_default());
    } else {
        println!(
            "ridgesim {} — energy of {name} (λ = {:e}, ν = {}, ν_b = {}; ridge {ridge})",
            super::VERSION,
            material.lambda,
            material.nu,
            material.nu_b
        );
        println!("  energy.bending    {:.10e}", e.bending);
        println!("  energy.stretching {:.10e}", e.stretching);
        println!("  energy.total      {:.10e}", e.total);
        println!("  gradient norm     {:.4e}", gn);
    }
    Ok(())
}
