//! Cylinder theory (docs/model.md §8, paper §4.1–4.2): the classical buckling of a thin
//! cylindrical shell under axial compression, which the paper compares the ridge with. Lengths in
//! units of X, stresses in κ/X³ (2-D stress of the sheet: force per length, κ/X² per X).
//!
//! For a cylinder of radius R and thickness h with bending modulus κ:
//! - critical axial stress σ_cl = 4√(3(1−ν²)) κ/(R h);
//! - η_cl = h/(R √(12(1−ν²))) (the critical stress over the 2-D Young modulus Yh, as a strain
//!   scale);
//! - critical strain γ_cl = h/(R √(3(1−ν²))) ≈ 0.61 h/R at ν = 1/3 — on a ridge, with R = 1/C_⊥,
//!   the local criterion ε_ss/C_⊥ = 0.61 h;
//! - classical half-wavelength of the axisymmetric and checkerboard modes π √(R h)/(12(1−ν²))^{1/4};
//! - allowed wavelengths on a ridge of length X: 2π X λ^{2/3} ≤ ζ ≤ X;
//! - second-curvature correction: the critical stress times (r² − (R₁/R₂) N²)/r²;
//! - mode stiffness near threshold: K_δ ~ (κ/X²) λ^{−7/3} σ̃_δ (short modes),
//!   (κ/X²) N⁴ λ^{−1} σ̃_δ (long modes) — scaling estimates, prefactors of order one.

use serde::{Deserialize, Serialize};

/// The classical numbers of a cylinder of radius R and thickness h (κ = 1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cylinder {
    /// Radius R, X.
    pub radius: f64,
    /// Thickness h, X.
    pub thickness: f64,
    /// Poisson ratio ν.
    pub nu: f64,
    /// σ_cl = 4√(3(1−ν²)) κ/(R h), κ/X³.
    pub classical_stress: f64,
    /// η_cl = h/(R √(12(1−ν²))).
    pub eta: f64,
    /// γ_cl = h/(R √(3(1−ν²))), the critical axial strain.
    pub classical_strain: f64,
    /// γ_cl R / h = 1/√(3(1−ν²)) (0.612 at ν = 1/3): the criterion ε/C = this × h.
    pub strain_over_curvature_h: f64,
    /// π √(R h)/(12(1−ν²))^{1/4}, X.
    pub half_wavelength: f64,
}

impl Cylinder {
    /// The classical numbers for radius `radius`, thickness `thickness`, Poisson ratio `nu`.
    pub fn new(radius: f64, thickness: f64, nu: f64) -> Cylinder {
        let s3 = (3.0 * (1.0 - nu * nu)).sqrt();
        let s12 = (12.0 * (1.0 - nu * nu)).sqrt();
        Cylinder {
            radius,
            thickness,
            nu,
            classical_stress: 4.0 * s3 / (radius * thickness),
            eta: thickness / (radius * s12),
            classical_strain: thickness / (radius * s3),
            strain_over_curvature_h: 1.0 / s3,
            half_wavelength: std::f64::consts::PI * (radius * thickness).sqrt() / s12.sqrt(),
        }
    }
}

/// The second-curvature correction factor (r² − (R₁/R₂) N²)/r² of the critical stress, for a
/// mode of axial-to-azimuthal wavenumber ratio r and azimuthal wavenumber N on a surface whose
/// second principal radius is R₂ (R₁/R₂ = 0: a cylinder, factor 1).
pub fn second_curvature_factor(r: f64, n: f64, r1_over_r2: f64) -> f64 {
    (r * r - r1_over_r2 * n * n) / (r * r)
}

/// The paper's estimate of a buckling mode's stiffness slope from its wavelength ζ along the
/// ridge (paper §4.3.1, before the scaling forms are substituted):
/// K_δ ≈ (κ/R²)(X/h) σ̃_δ r² with r = kR the axial wavenumber in units of 1/R and k = 2π/ζ, so
/// R cancels and dK_δ/dσ̃_δ ≈ κ X k²/h (κ = X = 1; h = √(12(1−ν²)) λ). The prefactor is of
/// order one (the paper drops σ_cl's 4√(3(1−ν²)) and the mode's averaging factors). With the
/// shortest wavelength 2πλ^{2/3} it is λ^{−7/3}/√(12(1−ν²)), with ζ = 2πX/N² it is
/// N⁴λ^{−1}/√(12(1−ν²)): the paper's two limits, [`RidgeTheory::short_mode_stiffness`] and
/// [`RidgeTheory::long_mode_stiffness`], divided by √(12(1−ν²)) ≈ 3.27.
pub fn mode_stiffness_slope(lambda: f64, nu: f64, wavelength: f64) -> f64 {
    let k = 2.0 * std::f64::consts::PI / wavelength;
    k * k / crate::mesh::thickness(lambda, nu)
}

/// The cylinder theory applied to a ridge of thickness λ (X = 1, κ = 1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RidgeTheory {
    /// λ.
    pub lambda: f64,
    /// The cylinder with the ridge's transverse radius R = 1/C_⊥ and h = √(12(1−ν²)) λ.
    pub cylinder: Cylinder,
    /// The transverse curvature used, C_⊥ = `curvature_scaled` λ^{−1/3}, 1/X.
    pub curvature: f64,
    /// C_⊥ λ^{1/3} assumed (docs/model.md §7: ≈ 0.5 at the ridge midpoint).
    pub curvature_scaled: f64,
    /// Shortest allowed buckling wavelength on the ridge, 2π λ^{2/3}, X.
    pub shortest_wavelength: f64,
    /// Longest, the ridge length X = 1.
    pub longest_wavelength: f64,
    /// Short-mode stiffness scale λ^{−7/3} (κ/X² per unit σ̃).
    pub short_mode_stiffness: f64,
    /// Long-mode stiffness scale N⁴ λ^{−1} for N = 1 (κ/X² per unit σ̃).
    pub long_mode_stiffness: f64,
}

impl RidgeTheory {
    /// The estimates at thickness λ, with C_⊥ λ^{1/3} = `curvature_scaled`.
    pub fn new(lambda: f64, nu: f64, curvature_scaled: f64) -> RidgeTheory {
        let curvature = curvature_scaled / lambda.cbrt();
        let h = crate::mesh::thickness(lambda, nu);
        RidgeTheory {
            lambda,
            cylinder: Cylinder::new(1.0 / curvature, h, nu),
            curvature,
            curvature_scaled,
            shortest_wavelength: 2.0 * std::f64::consts::PI * lambda.powf(2.0 / 3.0),
            longest_wavelength: 1.0,
            short_mode_stiffness: lambda.powf(-7.0 / 3.0),
            long_mode_stiffness: 1.0 / lambda,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classical_values_at_nu_one_third() {
        let c = Cylinder::new(100.0, 1.0, 1.0 / 3.0);
        // 1/√(3·8/9) = √(3/8) = 0.6123724…
        assert!((c.strain_over_curvature_h - (3.0f64 / 8.0).sqrt()).abs() < 1e-15);
        assert!((c.classical_strain - 0.01 * (3.0f64 / 8.0).sqrt()).abs() < 1e-15);
        // σ_cl = Yh γ_cl with κ = Yh h²/(12(1−ν²)): Yh = 12(1−ν²)/h² = 32/3 at h = 1.
        assert!((c.classical_stress - 32.0 / 3.0 * c.classical_strain).abs() < 1e-12 * c.classical_stress);
        // η_cl = γ_cl / 2.
        assert!((c.eta - 0.5 * c.classical_strain).abs() < 1e-15);
        let l = std::f64::consts::PI * 10.0 / (12.0f64 * 8.0 / 9.0).powf(0.25);
        assert!((c.half_wavelength - l).abs() < 1e-12);
    }

    #[test]
    fn second_curvature_factor_is_one_on_a_cylinder() {
        assert_eq!(second_curvature_factor(2.0, 3.0, 0.0), 1.0);
        assert!((second_curvature_factor(2.0, 1.0, 1.0) - 0.75).abs() < 1e-15);
    }

    #[test]
    fn ridge_estimates_scale_as_the_paper_says() {
        let a = RidgeTheory::new(1e-3, 1.0 / 3.0, 0.5);
        assert!((a.shortest_wavelength - 2.0 * std::f64::consts::PI * 1e-2).abs() < 1e-12);
        assert!((a.cylinder.radius - 2.0 * 0.1).abs() < 1e-12);
        let b = RidgeTheory::new(8e-3, 1.0 / 3.0, 0.5);
        assert!((a.short_mode_stiffness / b.short_mode_stiffness - 8f64.powf(7.0 / 3.0)).abs() < 1e-9);
    }

    #[test]
    fn mode_stiffness_slope_has_the_paper_limits() {
        let (l, nu) = (2e-3, 1.0 / 3.0);
        let s12 = (12.0f64 * (1.0 - nu * nu)).sqrt();
        // Shortest wavelength 2πλ^{2/3}: λ^{−7/3}/√(12(1−ν²)).
        let short = mode_stiffness_slope(l, nu, 2.0 * std::f64::consts::PI * l.powf(2.0 / 3.0));
        assert!((short * s12 / l.powf(-7.0 / 3.0) - 1.0).abs() < 1e-12);
        // ζ = 2π/N²: N⁴ λ^{−1}/√(12(1−ν²)).
        let n = 2.0f64;
        let long = mode_stiffness_slope(l, nu, 2.0 * std::f64::consts::PI / (n * n));
        assert!((long * s12 * l / n.powi(4) - 1.0).abs() < 1e-12);
    }
}
