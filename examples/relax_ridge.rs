//! The main job as a library call: relax the cube-edge ridge to a certified minimum, print its
//! energies and observables, write the summary and the sheet.
//!
//! `cargo run --release --example relax_ridge -- [LAMBDA] [RESOLUTION]` (default 1e-3, 1).

use ridgesim::config::RidgeConfig;
use ridgesim::experiment::relax::RelaxSummary;
use ridgesim::solve::relax::Relaxation;

fn main() -> Result<(), ridgesim::Error> {
    let mut args = std::env::args().skip(1);
    let lambda = args.next().map_or(Ok(1e-3), |s| s.parse()).expect("LAMBDA: a number");
    let resolution = args.next().map_or(Ok(1), |s| s.parse()).expect("RESOLUTION: an integer ≥ 1");

    // Geometry, mesh and material in one validated configuration (docs/model.md §1–4).
    let ridge = RidgeConfig { lambda, resolution, ..Default::default() }.build()?;
    // Certified Newton with the standard continuation, from the outward start (§5).
    let relaxation = Relaxation::default();
    let rest = relaxation.run(&ridge)?;
    let summary = RelaxSummary::new(&ridge, &rest, &relaxation);

    println!(
        "λ = {lambda:e}, {} nodes: E = {:.6} (bending {:.6}, stretching {:.6})",
        summary.nodes, rest.energies.total, rest.energies.bending, rest.energies.stretching
    );
    println!("certified minimum: {}, {} iterations, ridge width {:?}", summary.converged, summary.iterations, summary.ridge_width);

    let out = std::env::temp_dir().join("ridgesim-example-relax");
    ridgesim::io::state::write_state_vtu(&out.join("sheet.vtu"), &ridge, &rest.q, &summary)?;
    let json = serde_json::to_string_pretty(&summary).expect("a summary serialises");
    ridgesim::io::write_atomic(&out.join("summary.json"), json.as_bytes()).map_err(|e| ridgesim::Error::io(&out, e))?;
    println!("wrote {}", out.display());
    Ok(())
}
