//! Observables of an equilibrium (MODEL.md §7): vertex distance and insets, flank
//! displacement, per-triangle fields.

use crate::config::Ridge;
use crate::vec3::{Vec3, dot, norm, sub};

/// Scalar observables of a ridge state.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct RidgeObservables {
    /// d = |r_B − r_A| between the two vertex nodes (units of X).
    pub vertex_distance: f64,
    /// Inset of vertex A and B along its line, inward from the sharp-fold corner.
    pub insets: [f64; 2],
    /// Mean displacement of the far flank (|v| > 0.8·c) along its sharp-fold normal, per flank
    /// (C+ side, C− side); positive = outward (away from the ridge's concave side).
    pub flank_displacement: [f64; 2],
}

pub fn ridge_observables(ridge: &Ridge, x: &[Vec3]) -> RidgeObservables {
    let [a, b] = ridge.mesh.vertex_nodes;
    let mut insets = [0.0; 2];
    for (k, side) in [-1i8, 1].into_iter().enumerate() {
        let (p0, dir) = ridge.geometry.vertex_line(side);
        insets[k] = dot(sub(x[ridge.mesh.vertex_nodes[k]], p0), dir);
    }
    let c = ridge.config.flanks.corner_v();
    let mut flank = [0.0; 2];
    for (k, side) in [1i8, -1].into_iter().enumerate() {
        let n = ridge.geometry.flank_normal(side);
        let (mut sum, mut count) = (0.0, 0usize);
        for (i, p) in ridge.mesh.mesh.material.iter().enumerate() {
            if p[1] * side as f64 > 0.8 * c {
                sum += dot(sub(x[i], ridge.model.sheet.x0[i]), n);
                count += 1;
            }
        }
        // Flank normals (du × dv) point up on C+ and down on C−; report outward = +z side.
        flank[k] = if count > 0 { sum / count as f64 } else { 0.0 } * if n[2] >= 0.0 { 1.0 } else { -1.0 };
    }
    RidgeObservables { vertex_distance: norm(sub(x[b], x[a])), insets, flank_displacement: flank }
}
