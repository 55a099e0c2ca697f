//! `ridgesim cylinder`: a thin cylindrical shell compressed axially, its buckling strain found by
//! load stepping and the Hessian's inertia, against the classical value (docs/model.md "The
//! cylinder", §8; `experiment::cylinder`).

use super::{CliError, ThreadArgs, print_json};
use crate::experiment::cylinder::{self, BranchPoint, CylinderConfig, CylinderSummary, DEFAULT_RESOLUTION, Ends, Triangulation};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct CylinderArgs {
    /// Radius R of the cylinder (units of X), 10 ≤ R/h ≤ 1e5 with h = √(12(1−ν²)) λ.
    #[arg(long, allow_hyphen_values = true)]
    pub radius: f64,
    /// Length L (units of X), 0.1 ℓ … 200 ℓ (ℓ the classical half-wavelength π√(Rh)/(12(1−ν²))^¼).
    /// Default: 2 ℓ.
    #[arg(long, allow_hyphen_values = true)]
    pub length: Option<f64>,
    /// Opening angle of the sector between the two mirror planes through the axis, degrees,
    /// 0 < angle ≤ 120. Default: the angle whose arc is 2 ℓ.
    #[arg(long, allow_hyphen_values = true)]
    pub sector_deg: Option<f64>,
    /// Thickness aspect ratio λ = sqrt(κ/(Yh))/X, 1e-8 ≤ λ ≤ 0.1.
    #[arg(long, default_value_t = 1e-3, allow_hyphen_values = true)]
    pub lambda: f64,
    /// Poisson ratio of the stretching energy, −0.99 ≤ ν ≤ 0.499.
    #[arg(long, default_value_t = 1.0 / 3.0, allow_hyphen_values = true)]
    pub nu: f64,
    /// Poisson ratio of the bending energy (the paper's 0), −0.99 ≤ ν_b ≤ 0.99.
    #[arg(long = "nu-b", default_value_t = 0.0, allow_hyphen_values = true)]
    pub nu_b: f64,
    /// How the ends are held: symmetric (mirror planes: radial displacement free, slope zero;
    /// uniform prebuckling), clamped (radial displacement and slope zero) or simply-supported
    /// (radial displacement zero, rotation free). Axial end displacement prescribed in all.
    #[arg(long, value_enum, default_value_t = Ends::Symmetric)]
    pub ends: Ends,
    /// Mesh cells per classical half-wavelength, 2 ≤ N ≤ 64 (spacing never below 0.3 h).
    #[arg(long, default_value_t = DEFAULT_RESOLUTION, allow_hyphen_values = true)]
    pub resolution: u32,
    /// Strain step of the load schedule, in units of the classical strain, 0 < step ≤ 1.
    #[arg(long, default_value_t = 0.1, allow_hyphen_values = true)]
    pub step: f64,
    /// Largest strain tried, in units of the classical strain, step < max ≤ 100 (default: 3, or
    /// twice the Donnell strain of this sector and length where that is more).
    #[arg(long, allow_hyphen_values = true)]
    pub max_strain: Option<f64>,
    /// Relative width of the bracket bisection narrows the threshold to (the threshold is then
    /// interpolated where the lowest eigenvalue crosses zero), 1e-8 ≤ tolerance ≤ 0.1.
    #[arg(long, default_value_t = 1e-3, allow_hyphen_values = true)]
    pub tolerance: f64,
    /// How the mesh cells are split: diagonal (one diagonal direction, all nodes alike), or, to
    /// show why not, union-jack (alternating diagonals) or criss-cross (a centre node per cell),
    /// whose two kinds of node soften the bending of smooth modes by ~25%.
    #[arg(long, value_enum, default_value_t = Triangulation::Diagonal)]
    pub triangulation: Triangulation,
    #[command(flatten)]
    pub threads: ThreadArgs,
    #[command(flatten)]
    pub output: super::OutputArgs,
    /// Output directory: summary.json, path.csv (+ .json sidecar), cylinder.vtu.
    #[arg(long, default_value = "out/cylinder")]
    pub out: PathBuf,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(a: CylinderArgs) -> Result<(), CliError> {
    let config = CylinderConfig {
        radius: a.radius,
        length: a.length,
        sector_deg: a.sector_deg,
        lambda: a.lambda,
        nu: a.nu,
        nu_b: a.nu_b,
        ends: a.ends,
        resolution: a.resolution,
        step: a.step,
        max_strain: a.max_strain,
        tolerance: a.tolerance,
        triangulation: a.triangulation,
    };
    config.validate()?;
    let _output_lock = super::prepare_output_dir(&a.out)?;
    let show = super::show_progress(a.quiet, a.json);
    let threads = a.threads.count();
    let mut rows: Vec<BranchPoint> = Vec::new();
    let result = a.threads.run(|| {
        cylinder::run(&config, threads, &mut |p| {
            if show {
                eprintln!(
                    "  {:>9} ε = {:.6e} ({:.5} γ_cl): {} negative, λ_min = {}, {} its, {:.2} s",
                    p.stage,
                    p.strain,
                    p.strain_over_classical,
                    p.negative_eigenvalues.map_or("?".into(), |n| n.to_string()),
                    p.lowest_eigenvalue.map_or("—".into(), |v| format!("{v:.3e}")),
                    p.iterations,
                    p.seconds
                );
            }
            rows.push(p.clone());
        })
    })?;
    let csv_path = a.out.join("path.csv");
    let context = serde_json::json!({ "config": config.resolved() });
    let run = match result {
        Ok(r) => r,
        Err(e) => {
            if rows.is_empty() || e.class() != crate::ErrorClass::Computation {
                return Err(e);
            }
            let mut set = super::begin(&a.out)?;
            set.write_csv("path.csv", &cylinder::path_csv(&rows), &context)?;
            super::commit(set)?;
            return Err(crate::Error::Failed(format!("{e}; the path so far was written to {}", csv_path.display())));
        }
    };
    let s = &run.summary;
    // The state, the table and the summary committed together (summary last).
    let mut set = super::begin(&a.out)?;
    a.output.write_vtu(&mut set, &s.state_file, &cylinder::state_vtu(&run, s))?;
    set.write_csv("path.csv", &cylinder::path_csv(&run.path), &context)?;
    set.write_json("summary.json", s)?;
    super::commit(set)?;
    if a.json {
        print_json(s);
    } else {
        print_summary(s, &a.out);
    }
    Ok(())
}

fn print_summary(s: &CylinderSummary, out: &std::path::Path) {
    let m = &s.mesh;
    println!(
        "ridgesim {} cylinder: R = {:.5e} (R/h = {:.4}), L = {:.5e} ({:.3} ℓ), sector {:.3}° (arc {:.3} ℓ), λ = {:e}, ends {}",
        s.ridgesim_version,
        s.radius,
        s.radius_over_thickness,
        s.length,
        s.length_over_half_wavelength,
        s.sector_deg,
        s.arc_over_half_wavelength,
        s.config.lambda,
        s.config.ends.name()
    );
    println!(
        "  mesh {} × {} cells ({} nodes), spacing {:.3} h, {:.2} cells per half-wavelength ℓ = {:.4e}",
        m.cells[0], m.cells[1], m.nodes, m.spacing_over_h, m.cells_per_half_wavelength, s.half_wavelength
    );
    println!(
        "  critical strain {:.6e} = {:.5} × classical {:.6e}; Donnell for this sector and length {:.5} γ_cl (m = {}, j = {})",
        s.critical_strain,
        s.ratio,
        s.classical_strain,
        s.donnell_strain / s.classical_strain,
        s.donnell_mode[0],
        s.donnell_mode[1]
    );
    let md = &s.mode;
    println!(
        "  mode: {} axial half-waves, {} azimuthal half-waves (n = {:.2} around the whole cylinder), purity {:.3}, ω = {:.3e}",
        md.axial_half_waves, md.azimuthal_half_waves, md.circumferential_waves, md.purity, md.eigenvalue
    );
    println!("  {} equilibria, {} Newton iterations, {:.2} s", s.solves, s.newton_iterations, s.seconds);
    println!("  wrote {}/summary.json, {}/{}, {}/{}", out.display(), out.display(), s.path_file, out.display(), s.state_file);
}
