//! Tip-forcing potential (docs/model.md §4): V = C_P Σ_n a_n (|r_n − A₀|⁻⁸ + |r_n − B₀|⁻⁸),
//! a_n the node's lumped material area, A₀ and B₀ the sharp-fold vertex positions.

use crate::vec3::{Mat3, Vec3, ZERO3, add, diag, dot, mat_axpy, outer, scale, sub};

/// The load: strength C_P ≥ 0 and the two centres A₀, B₀.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TipLoad {
    /// Strength C_P ≥ 0.
    pub strength: f64,
    /// The centres A₀ and B₀ (sharp-fold vertex positions).
    pub centres: [Vec3; 2],
}

/// Energy, gradient and Hessian of one node with lumped area `area`. `project`: drop the
/// negative transverse curvature of |d|⁻⁸ so the block is positive semi-definite.
pub fn evaluate(load: &TipLoad, area: f64, r: Vec3, project: bool) -> (f64, Vec3, Mat3) {
    let mut e = 0.0;
    let mut g = [0.0; 3];
    let mut h = ZERO3;
    let s = load.strength * area;
    for c in load.centres {
        let d = sub(r, c);
        let d2 = dot(d, d);
        let inv8 = 1.0 / (d2 * d2 * d2 * d2);
        e += s * inv8;
        // ∇|d|⁻⁸ = −8 |d|⁻¹⁰ d; ∇² = −8|d|⁻¹⁰ I + 80 |d|⁻¹² d dᵀ.
        g = add(g, scale(-8.0 * s * inv8 / d2, d));
        if project {
            mat_axpy(&mut h, 72.0 * s * inv8 / (d2 * d2), &outer(d, d));
        } else {
            mat_axpy(&mut h, 1.0, &diag(-8.0 * s * inv8 / d2));
            mat_axpy(&mut h, 80.0 * s * inv8 / (d2 * d2), &outer(d, d));
        }
    }
    (e, g, h)
}
