//! One ridge between four mirror planes (docs/model.md §2).
//!
//! Material coordinates (u, v): the ridge-line runs from A = (−½, 0) to B = (½, 0); the far
//! corners are C± = (0, ±c) with c = ½ (short flanks) or c = 1 (long flanks). The sharp-fold
//! embedding r(u, v) = (u, v cos α, −|v| sin α) tilts each flank by α; the dihedral angle is π − 2α.

use crate::error::InputError;
use crate::vec3::{Vec3, cross, dot, normalize, sub};

/// Flank length: the paper's default square sheet, or the kite of paper §4.4.2.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Flanks {
    /// The square sheet |u| + |v| ≤ ½ (corners C± at v = ±½).
    Short,
    /// The kite with corners C± at v = ±1 (paper §4.4.2).
    Long,
}

impl Flanks {
    /// |v| of the far corners C±.
    pub fn corner_v(self) -> f64 {
        match self {
            Flanks::Short => 0.5,
            Flanks::Long => 1.0,
        }
    }
    /// The name used on the command line and in summaries.
    pub fn name(self) -> &'static str {
        match self {
            Flanks::Short => "short",
            Flanks::Long => "long",
        }
    }
}

impl std::str::FromStr for Flanks {
    type Err = InputError;
    fn from_str(s: &str) -> Result<Self, InputError> {
        match s {
            "short" => Ok(Flanks::Short),
            "long" => Ok(Flanks::Long),
            _ => Err(InputError::new("flanks", format!("got '{s}', allowed: short, long"))),
        }
    }
}

/// A plane {x : (x − point)·normal = 0}, |normal| = 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// A point of the plane.
    pub point: Vec3,
    /// Unit normal.
    pub normal: Vec3,
}

impl Plane {
    /// Mirror image of a point: r − 2((r − p)·m) m. Affine in r, linear part I − 2 m mᵀ.
    pub fn reflect(&self, r: Vec3) -> Vec3 {
        let d = dot(sub(r, self.point), self.normal);
        [r[0] - 2.0 * d * self.normal[0], r[1] - 2.0 * d * self.normal[1], r[2] - 2.0 * d * self.normal[2]]
    }
    /// The 3×3 linear part of [`Plane::reflect`], row-major.
    pub fn reflection_matrix(&self) -> [[f64; 3]; 3] {
        let m = self.normal;
        let mut r = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                r[i][j] = if i == j { 1.0 } else { 0.0 } - 2.0 * m[i] * m[j];
            }
        }
        r
    }
    /// Signed distance (r − point)·normal.
    pub fn signed_distance(&self, r: Vec3) -> f64 {
        dot(sub(r, self.point), self.normal)
    }
}

/// Dihedral angles accepted, in degrees (docs/model.md §2; issue 2).
pub const DIHEDRAL_RANGE_DEG: (f64, f64) = (60.0, 170.0);

/// The ridge geometry: dihedral angle and flank length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RidgeGeometry {
    /// Dihedral angle between the flanks, degrees (90 = cube edge).
    pub dihedral_deg: f64,
    /// Flank length.
    pub flanks: Flanks,
}

/// Which of the four sheet edges: from vertex A or B to corner C+ or C−.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SheetEdge {
    /// −1 for A (u = −½), +1 for B (u = +½).
    pub vertex_side: i8,
    /// +1 for C+, −1 for C−.
    pub flank_side: i8,
}

impl SheetEdge {
    /// The four sheet edges: A–C+, A–C−, B–C+, B–C− (index order of the mirror planes).
    pub const ALL: [SheetEdge; 4] = [
        SheetEdge { vertex_side: -1, flank_side: 1 },
        SheetEdge { vertex_side: -1, flank_side: -1 },
        SheetEdge { vertex_side: 1, flank_side: 1 },
        SheetEdge { vertex_side: 1, flank_side: -1 },
    ];
    /// Index 0..4 in [`SheetEdge::ALL`].
    pub fn index(self) -> usize {
        SheetEdge::ALL.iter().position(|e| *e == self).unwrap()
    }
}

impl RidgeGeometry {
    /// A validated geometry: the dihedral angle within [`DIHEDRAL_RANGE_DEG`].
    pub fn new(dihedral_deg: f64, flanks: Flanks) -> Result<Self, InputError> {
        let (lo, hi) = DIHEDRAL_RANGE_DEG;
        if !dihedral_deg.is_finite() || dihedral_deg < lo || dihedral_deg > hi {
            return Err(InputError::new("dihedral", format!("got {dihedral_deg}, allowed {lo} ≤ dihedral ≤ {hi} degrees")));
        }
        Ok(RidgeGeometry { dihedral_deg, flanks })
    }

    /// The flank tilt α = (π − dihedral)/2.
    pub fn alpha(&self) -> f64 {
        0.5 * (std::f64::consts::PI - self.dihedral_deg.to_radians())
    }

    /// Sharp-fold embedding r(u, v) = (u, v cos α, −|v| sin α).
    pub fn sharp_fold(&self, p: [f64; 2]) -> Vec3 {
        let a = self.alpha();
        [p[0], p[1] * a.cos(), -p[1].abs() * a.sin()]
    }

    /// Material coordinates of A (side −1) or B (side +1).
    pub fn vertex_material(side: i8) -> [f64; 2] {
        [0.5 * side as f64, 0.0]
    }
    /// Material coordinates of C+ (side +1) or C− (side −1).
    pub fn corner_material(&self, side: i8) -> [f64; 2] {
        [0.0, self.flanks.corner_v() * side as f64]
    }

    /// Unit normal of the flank on side `flank_side` in the sharp fold.
    pub fn flank_normal(&self, flank_side: i8) -> Vec3 {
        let du = [1.0, 0.0, 0.0];
        let dv = self.sharp_fold([0.0, flank_side as f64]);
        normalize(cross(du, dv))
    }

    /// The mirror plane of a sheet edge: contains the edge in the sharp fold and is
    /// perpendicular to the flank it bounds (normal m = normalize(e × n), docs/model.md §2).
    pub fn mirror_plane(&self, edge: SheetEdge) -> Plane {
        let a = self.sharp_fold(Self::vertex_material(edge.vertex_side));
        let c = self.sharp_fold(self.corner_material(edge.flank_side));
        let e = normalize(sub(c, a));
        let n = self.flank_normal(edge.flank_side);
        Plane { point: a, normal: normalize(cross(e, n)) }
    }

    /// The line on which vertex A (side −1) or B (+1) slides: the intersection of its two
    /// mirror planes. Returns (sharp-fold point A₀ or B₀, unit direction pointing inward,
    /// i.e. towards the other side of the sheet below the ridge).
    pub fn vertex_line(&self, side: i8) -> (Vec3, Vec3) {
        let p1 = self.mirror_plane(SheetEdge { vertex_side: side, flank_side: 1 });
        let p2 = self.mirror_plane(SheetEdge { vertex_side: side, flank_side: -1 });
        let mut d = normalize(cross(p1.normal, p2.normal));
        // Inward: towards the ridge midpoint along u.
        if d[0] * (side as f64) > 0.0 {
            d = [-d[0], -d[1], -d[2]];
        }
        (self.sharp_fold(Self::vertex_material(side)), d)
    }

    /// The line through corner C± shared by its two mirror planes (A–C± and B–C±).
    pub fn corner_line(&self, side: i8) -> (Vec3, Vec3) {
        let p1 = self.mirror_plane(SheetEdge { vertex_side: -1, flank_side: side });
        let p2 = self.mirror_plane(SheetEdge { vertex_side: 1, flank_side: side });
        (self.sharp_fold(self.corner_material(side)), normalize(cross(p1.normal, p2.normal)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_edge_mirror_planes_are_cube_diagonals() {
        let g = RidgeGeometry::new(90.0, Flanks::Short).unwrap();
        let p = g.mirror_plane(SheetEdge { vertex_side: -1, flank_side: 1 });
        // For α = π/4 the plane through A–C+ has normal ±(1/√2, −1/2, 1/2).
        let expect = [1.0 / 2f64.sqrt(), -0.5, 0.5];
        let s = dot(p.normal, expect).abs();
        assert!((s - 1.0).abs() < 1e-12, "normal {:?}", p.normal);
        // The vertex line of A points at the cube centre (0, 0, −1/√2).
        let (a0, d) = g.vertex_line(-1);
        let to_centre = normalize(sub([0.0, 0.0, -1.0 / 2f64.sqrt()], a0));
        assert!((dot(d, to_centre) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn edges_lie_in_their_planes_for_all_angles() {
        for flanks in [Flanks::Short, Flanks::Long] {
            for deg in [60.0, 90.0, 108.0, 126.0, 170.0] {
                let g = RidgeGeometry::new(deg, flanks).unwrap();
                for e in SheetEdge::ALL {
                    let p = g.mirror_plane(e);
                    let a = g.sharp_fold(RidgeGeometry::vertex_material(e.vertex_side));
                    let c = g.sharp_fold(g.corner_material(e.flank_side));
                    let mid = g.sharp_fold([0.25 * e.vertex_side as f64, 0.5 * g.corner_material(e.flank_side)[1]]);
                    for x in [a, c, mid] {
                        assert!(p.signed_distance(x).abs() < 1e-14);
                    }
                    // Perpendicular to its flank.
                    assert!(dot(p.normal, g.flank_normal(e.flank_side)).abs() < 1e-14);
                }
            }
        }
    }

    #[test]
    fn rejects_angles_out_of_range() {
        for bad in [59.9, 170.1, f64::NAN, -90.0] {
            let err = RidgeGeometry::new(bad, Flanks::Short).unwrap_err();
            assert_eq!(err.field, "dihedral");
        }
        assert!("medium".parse::<Flanks>().is_err());
    }
}
