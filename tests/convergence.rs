//! Mesh convergence rate of the resting energy (BENCHMARKS.md: error ∝ N⁻²).
//!
//! Resolution N scales the mesh spacing like h ∝ 1/N everywhere but at the vertex floor
//! (src/mesh.rs: growth rate β = 0.45/N, coarsest spacing 0.06/N; the finest spacing ≈ 0.4
//! thickness is fixed). For piecewise-linear stretching and the quadratic 6-point curvature fit
//! we expect the energy error to fall like h², i.e. E(N) = E∞ + C N⁻ᵖ with p = 2, so that
//!
//!   (E₁ − E₂)/(E₂ − E₃) = (1 − 2⁻ᵖ)/(2⁻ᵖ − 3⁻ᵖ)   (5.4 for p = 2, 3 for p = 1).
//!
//! The case is λ = 1e-4 at resolutions 1, 2, 3 (925, 2813, 5725 nodes; about 15 s on one core),
//! where the mesh error is large enough to dominate. Measured: E = 17.9874, 17.2376, 17.0943,
//! p = 1.95 (and 2.19 from 2, 3, 4). At λ ≥ 1e-3 the mesh error is ≲ 1e-4 of E and E(N) is not
//! monotone on resolutions 1–8 (other O(1e-4) effects of the grading dominate), so no rate can be
//! read there.

use ridgesim::config::RidgeConfig;
use ridgesim::solve::SolveSettings;
use ridgesim::solve::newton::minimize;

/// The resting energy at one resolution, relaxed by Newton from `rest_guess` (no continuation).
fn resting_energy(resolution: u32) -> f64 {
    let ridge = RidgeConfig { lambda: 1e-4, resolution, ..Default::default() }.build().unwrap();
    let m = minimize(&ridge.model, &ridge.rest_guess(), &SolveSettings::default(), &Default::default()).unwrap();
    assert!(m.stable, "resolution {resolution}: not a certified minimum");
    m.energies.total
}

/// (1 − 2⁻ᵖ)/(2⁻ᵖ − 3⁻ᵖ): increasing in p, from ln 2/ln 1.5 at p → 0.
fn difference_ratio(p: f64) -> f64 {
    (1.0 - 2f64.powf(-p)) / (2f64.powf(-p) - 3f64.powf(-p))
}

/// The order p with `difference_ratio(p) = r`, by bisection on [0.01, 10].
fn observed_order(r: f64) -> f64 {
    let (mut lo, mut hi) = (0.01, 10.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if difference_ratio(mid) < r { lo = mid } else { hi = mid }
    }
    0.5 * (lo + hi)
}

#[test]
fn order_helper_inverts_the_ratio() {
    for p in [0.5, 1.0, 2.0, 3.0] {
        assert!((observed_order(difference_ratio(p)) - p).abs() < 1e-9);
    }
    assert!((difference_ratio(2.0) - 5.4).abs() < 1e-12);
}

#[test]
fn resting_energy_converges_like_n_to_the_minus_two() {
    let e: Vec<f64> = (1..=3).map(resting_energy).collect();
    let (d1, d2) = (e[0] - e[1], e[1] - e[2]);
    eprintln!("λ = 1e-4: E(1, 2, 3) = {e:?}, differences {d1:e}, {d2:e}");
    // Monotone convergence: the differences have one sign and shrink.
    assert!(d1 * d2 > 0.0 && d2.abs() < d1.abs(), "E(N) = {e:?} does not converge monotonically");
    let p = observed_order(d1 / d2);
    let extrapolated = e[2] - d2 * 3f64.powf(-p) / (2f64.powf(-p) - 3f64.powf(-p));
    eprintln!("observed order p = {p:.3}, Richardson E∞ ≈ {extrapolated:.4}");
    assert!((1.5..=2.5).contains(&p), "observed order {p:.3} not in [1.5, 2.5] (E = {e:?})");
}
