//! `ridgesim theory`: the cylinder theory of docs/model.md §8 as numbers.

use super::{CliError, input, print_json};
use crate::theory::{Cylinder, RidgeTheory, second_curvature_factor};

#[derive(clap::Args, Debug)]
pub struct TheoryArgs {
    /// A ridge of thickness λ (1e-8 ≤ λ ≤ 0.1): the cylinder of its transverse radius 1/C_⊥.
    #[arg(long, allow_hyphen_values = true, conflicts_with_all = ["radius", "thickness"])]
    pub lambda: Option<f64>,
    /// With --lambda: C_⊥ λ^{1/3} at the ridge (default 0.5, docs/model.md §7), 0 < c ≤ 10.
    #[arg(long, default_value_t = 0.5, allow_hyphen_values = true)]
    pub curvature_scaled: f64,
    /// A cylinder of radius R (units of X), > 0 (with --thickness).
    #[arg(long, allow_hyphen_values = true, requires = "thickness")]
    pub radius: Option<f64>,
    /// Its thickness h (units of X), 0 < h < R.
    #[arg(long, allow_hyphen_values = true, requires = "radius")]
    pub thickness: Option<f64>,
    /// Poisson ratio, −0.99 ≤ ν ≤ 0.499.
    #[arg(long, default_value_t = 1.0 / 3.0, allow_hyphen_values = true)]
    pub nu: f64,
    /// Second-curvature correction: R₁/R₂ of the surface (0 = cylinder).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub r1_over_r2: f64,
    /// Second-curvature correction: axial-to-azimuthal wavenumber ratio r > 0.
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub ratio: f64,
    /// Second-curvature correction: azimuthal wavenumber N ≥ 0.
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub wavenumber: f64,
    /// Print the numbers as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

#[derive(serde::Serialize)]
struct TheorySummary {
    ridgesim_version: &'static str,
    ridge: Option<RidgeTheory>,
    cylinder: Cylinder,
    classical_strain: f64,
    second_curvature_factor: f64,
    corrected_stress: f64,
}

pub fn run(a: TheoryArgs) -> Result<(), CliError> {
    crate::error::in_range("nu", a.nu, -0.99, 0.499)?;
    crate::error::in_range("r1-over-r2", a.r1_over_r2, -100.0, 100.0)?;
    crate::error::in_range("ratio", a.ratio, 1e-6, 1e6)?;
    crate::error::in_range("wavenumber", a.wavenumber, 0.0, 1e6)?;
    let ridge = match (a.lambda, a.radius, a.thickness) {
        (Some(l), _, _) => {
            crate::error::in_range("lambda", l, 1e-8, 0.1)?;
            crate::error::in_range("curvature-scaled", a.curvature_scaled, 1e-6, 10.0)?;
            Some(RidgeTheory::new(l, a.nu, a.curvature_scaled))
        }
        (None, Some(r), Some(h)) => {
            crate::error::positive("radius", r)?;
            crate::error::in_range("thickness", h, f64::MIN_POSITIVE, r)?;
            None
        }
        _ => return Err(input("lambda", "give --lambda L, or --radius R with --thickness H")),
    };
    let cylinder = ridge.map_or_else(|| Cylinder::new(a.radius.unwrap_or(1.0), a.thickness.unwrap_or(1.0), a.nu), |r| r.cylinder);
    let factor = second_curvature_factor(a.ratio, a.wavenumber, a.r1_over_r2);
    let s = TheorySummary {
        ridgesim_version: crate::VERSION,
        ridge,
        cylinder,
        classical_strain: cylinder.classical_strain,
        second_curvature_factor: factor,
        corrected_stress: factor * cylinder.classical_stress,
    };
    if a.json {
        print_json(&s);
        return Ok(());
    }
    let c = &cylinder;
    println!("ridgesim {} theory (docs/model.md §8): R = {:.5e}, h = {:.5e}, ν = {}", crate::VERSION, c.radius, c.thickness, c.nu);
    println!("  σ_cl = 4√(3(1−ν²)) κ/(Rh) = {:.5e} κ/X³   η_cl = {:.5e}", c.classical_stress, c.eta);
    println!("  γ_cl = h/(R√(3(1−ν²))) = {:.5e}  (ε/C = {:.4} h)", c.classical_strain, c.strain_over_curvature_h);
    println!("  classical half-wavelength π√(Rh)/(12(1−ν²))^¼ = {:.5e} X", c.half_wavelength);
    println!("  second-curvature factor (r² − (R₁/R₂)N²)/r² = {factor:.5} → σ = {:.5e}", s.corrected_stress);
    if let Some(r) = &ridge {
        println!(
            "  ridge λ = {:e}: C_⊥ = {:.4} /X (C_⊥λ^⅓ = {}); wavelengths {:.4e} … {} X; K_short ~ {:.3e}, K_long ~ {:.3e} N⁴ (κ/X² per σ̃)",
            r.lambda,
            r.curvature,
            r.curvature_scaled,
            r.shortest_wavelength,
            r.longest_wavelength,
            r.short_mode_stiffness,
            r.long_mode_stiffness
        );
    }
    Ok(())
}
