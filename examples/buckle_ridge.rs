//! Push on the ridge's vertices until it buckles (docs/model.md §6–7), as a library call:
//! the threshold, the energy ratio, the fit E = E₀ + ½Γ(Δ−Δ₀)², where the new ridge forms.
//!
//! `cargo run --release --example buckle_ridge -- [LAMBDA] [RESOLUTION]` (default 1.25e-3, 1).

use ridgesim::config::RidgeConfig;
use ridgesim::experiment::buckle::buckle;
use ridgesim::load::LoadSettings;
use ridgesim::solve::SolveSettings;

fn main() -> Result<(), ridgesim::Error> {
    let mut args = std::env::args().skip(1);
    let lambda = args.next().map_or(Ok(1.25e-3), |s| s.parse()).expect("LAMBDA: a number");
    let resolution = args.next().map_or(Ok(1), |s| s.parse()).expect("RESOLUTION: an integer ≥ 1");

    let mut ridge = RidgeConfig { lambda, resolution, ..Default::default() }.build()?;
    let start = ridge.rest_guess();
    let mut steps = 0;
    let mut on_step = |_: &ridgesim::load::LoadStep| steps += 1;
    let run = buckle(&mut ridge, &start, SolveSettings::default(), LoadSettings::default(), &[], &mut on_step)?;
    let s = &run.summary;
    let Some(th) = &s.threshold else {
        return Err(ridgesim::Error::Failed(format!("no buckling within {} load steps", s.steps)));
    };
    println!(
        "λ = {lambda:e}: E₀ = {:.6}, threshold C_P = {:.4e}, Δ_c = {:.5e}, E_c/E₀ = {:.4}",
        s.rest.energy,
        th.load,
        th.delta,
        s.energy_ratio.unwrap_or(f64::NAN)
    );
    println!(
        "peak |ε|/(hC) at threshold {:.3} (cylinder 0.61); new ridge at {:.3} of the length from a vertex",
        th.max_ratio,
        s.buckle_position.unwrap_or(f64::NAN)
    );
    if let (Some(free), Some(fixed)) = (s.fit, s.fit_fixed_e0) {
        println!("Γ = {:.4e} (E₀ free), {:.4e} (E₀ fixed to the resting energy)", free.gamma, fixed.gamma);
    }
    println!("{steps} equilibria on the path");
    Ok(())
}
