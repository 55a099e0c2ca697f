//! The graded triangular mesh of the material domain (docs/model.md §3).
//!
//! Each quadrant of the sheet is a tensor grid u = ±(½ − w_k), v = ±f·w_j with j ≤ k (clipped
//! exactly to the sheet edge), the same 1-D grading w in both directions, f = 2·c (c = |v| of the
//! far corners). Every cell is split along the diagonal parallel to the nearest sheet edge, so the
//! ridge-line, the bisector and the four sheet edges are mesh lines and the mesh is mirror
//! symmetric about u = 0 and v = 0.
//!
//! The 1-D grading is geometric near w = 0 and uniform far from it: the spacing function is
//! s(w) = min(s_min + β w, s_max). Linear growth is what a cone needs (its curvature falls off as
//! 1/distance from the vertex) and what the ridge's cross-section needs at every λ; the number of
//! points grows only logarithmically as λ → 0. s_min is the vertex floor of docs/model.md §3
//! (≈ 0.4 h, never below 0.3 h); β = 0.45/N and s_max = 0.06/N for resolution N, so neighbouring
//! spacings differ by at most a factor 1 + β ≤ 1.45.

use crate::error::InputError;
use crate::geometry::{Flanks, RidgeGeometry, SheetEdge};

pub mod band;
pub use band::{BandReport, RIDGE_CELLS_RANGE, band_report, critical_wavelength};

/// A triangle mesh in material coordinates; triangles are counter-clockwise.
#[derive(Clone, Debug)]
pub struct Mesh {
    /// Material coordinates (u, v) of the nodes.
    pub material: Vec<[f64; 2]>,
    /// Node indices of each triangle, counter-clockwise.
    pub triangles: Vec<[usize; 3]>,
}

/// The 1-D grading for one resolution and one thickness.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grading {
    /// Finest spacing (at w = 0), before the final rescaling to an integer number of cells.
    pub s_min: f64,
    /// Growth rate of the spacing with distance.
    pub beta: f64,
    /// Coarsest spacing.
    pub s_max: f64,
}

/// Physical thickness h = sqrt(12(1 − ν²)) λ X (docs/model.md §1).
pub fn thickness(lambda: f64, nu: f64) -> f64 {
    (12.0 * (1.0 - nu * nu)).sqrt() * lambda
}

impl Grading {
    /// docs/model.md §3: the vertex floor ≈ 0.4 h (never below 0.3 h); finer only where the ridge
    /// width λ^{1/3}/20 asks for it and the floor allows. `vertex_floor` is that floor in units of
    /// h ([`DEFAULT_VERTEX_FLOOR`] = 0.4).
    pub fn new(lambda: f64, nu: f64, resolution: u32, vertex_floor: f64) -> Grading {
        let h = thickness(lambda, nu);
        let across_ridge = lambda.cbrt() / 20.0;
        // Target for the first cell; 0.8 of the floor (0.32 h by default) leaves room for the
        // rescaling in `points`.
        let first_cell = (vertex_floor * h).min(across_ridge).max(0.8 * vertex_floor * h);
        let n = resolution as f64;
        let beta = 0.45 / n;
        // Within the first cell the spacing grows by e^β; start lower so the cell is on target.
        let s_min = first_cell * beta / beta.exp_m1();
        let s_max = (0.06 / n).max(first_cell);
        Grading { s_min, beta, s_max }
    }

    /// Φ(w) = ∫₀ʷ dw'/s(w'), the number of cells up to w.
    fn cells_to(&self, w: f64) -> f64 {
        let wc = (self.s_max - self.s_min) / self.beta;
        if w <= wc {
            (1.0 + self.beta * w / self.s_min).ln() / self.beta
        } else {
            (1.0 + self.beta * wc / self.s_min).ln() / self.beta + (w - wc) / self.s_max
        }
    }

    /// Inverse of [`Grading::cells_to`].
    fn position_at(&self, phi: f64) -> f64 {
        let wc = (self.s_max - self.s_min) / self.beta;
        let phic = self.cells_to(wc);
        if phi <= phic { self.s_min * ((self.beta * phi).exp() - 1.0) / self.beta } else { wc + (phi - phic) * self.s_max }
    }

    /// Points 0 = w₀ < … < w_M = ½, M = ⌈Φ(½)⌉, placed at equal steps of Φ.
    pub fn points(&self) -> Vec<f64> {
        let total = self.cells_to(0.5);
        let m = (total.ceil() as usize).max(2);
        let mut w: Vec<f64> = (0..=m).map(|k| self.position_at(total * k as f64 / m as f64)).collect();
        w[0] = 0.0;
        w[m] = 0.5;
        w
    }
}

/// What makes a mesh: the ridge geometry, the thickness and one resolution knob.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshSpec {
    /// Thickness aspect ratio λ.
    pub lambda: f64,
    /// Poisson ratio (enters the thickness h, hence the vertex floor).
    pub nu: f64,
    /// Flank length.
    pub flanks: Flanks,
    /// The resolution knob N ≥ 1: spacing ∝ 1/N away from the vertex floor.
    pub resolution: u32,
    /// The finest spacing at the vertices in units of h (docs/model.md §3; default
    /// [`DEFAULT_VERTEX_FLOOR`]), for refinement studies of the vertex cores.
    pub vertex_floor: f64,
    /// Cells per critical wavelength 2πλ^{2/3} X along the ridge (docs/model.md §3, "along the
    /// ridge"): `Some(n)` builds the resolved-ridge mesh of [`band`]; `None` the mesh whose
    /// spacing along the ridge is 0.06/N X at every λ.
    pub ridge_cells: Option<u32>,
}

/// The vertex floor of docs/model.md §3: finest spacing 0.4 h.
pub const DEFAULT_VERTEX_FLOOR: f64 = 0.4;

/// The allowed vertex floors, in units of h: below ~0.3 h the Green-strain energy lets corner
/// triangles collapse (docs/model.md §3; the certificate and the vertex insets show it), so 0.2 h
/// is the lowest offered.
pub const VERTEX_FLOOR_RANGE: (f64, f64) = (0.2, 2.0);

/// Which sheet edges a node of the ridge mesh lies on (none, one, or two at a corner).
pub type NodeEdges = Vec<SheetEdge>;

/// The side(s) of an index or position along one mirror line: −1, +1, or both on the line itself.
fn sides(i: i64) -> &'static [i8] {
    match i.signum() {
        0 => &[-1, 1],
        -1 => &[-1],
        _ => &[1],
    }
}

/// The sheet edges of a node on the vertex side(s) `vertex_sides` and flank side(s)
/// `flank_sides` (each −1, +1, or both at a vertex or a far corner), vertex side first.
fn sheet_edges(vertex_sides: &[i8], flank_sides: &[i8]) -> NodeEdges {
    vertex_sides.iter().flat_map(|&a| flank_sides.iter().map(move |&b| SheetEdge { vertex_side: a, flank_side: b })).collect()
}

/// A ridge mesh with the bookkeeping the sheet needs.
#[derive(Clone, Debug)]
pub struct RidgeMesh {
    /// The triangle mesh.
    pub mesh: Mesh,
    /// Sheet edges each node lies on.
    pub node_edges: Vec<NodeEdges>,
    /// Node index of vertex A (u = −½) and B (u = +½).
    pub vertex_nodes: [usize; 2],
    /// Nodes on the ridge-line v = 0, ordered from A to B.
    pub ridge_line: Vec<usize>,
    /// Nodes on the bisector u = 0, ordered from C− to C+.
    pub bisector: Vec<usize>,
    /// The 1-D grading points w_k.
    pub grading: Vec<f64>,
}

impl MeshSpec {
    /// Check the ranges: 1e-7 ≤ λ ≤ 0.1 ([`LAMBDA_MIN`]), −0.99 ≤ ν ≤ 0.499, 1 ≤ resolution ≤ 128 (about 2.3 million
    /// nodes), 0.2 ≤ vertex floor ≤ 2 (units of h).
    pub fn validate(&self) -> Result<(), InputError> {
        crate::error::positive("lambda", self.lambda)?;
        if self.lambda > 0.1 {
            return Err(InputError::new("lambda", format!("got {}, allowed 0 < lambda ≤ 0.1", self.lambda)));
        }
        if self.lambda < LAMBDA_MIN {
            return Err(InputError::new(
                "lambda",
                format!(
                    "got {:e}, allowed lambda ≥ {LAMBDA_MIN:e} (thinner sheets are λ⁻² > 1e14 stiffer in-plane than in bending, beyond double precision)",
                    self.lambda
                ),
            ));
        }
        crate::error::in_range("nu", self.nu, -0.99, 0.499)?;
        if self.resolution < 1 || self.resolution > 128 {
            return Err(InputError::new("resolution", format!("got {}, allowed 1 ≤ resolution ≤ 128", self.resolution)));
        }
        crate::error::in_range("vertex-floor", self.vertex_floor, VERTEX_FLOOR_RANGE.0, VERTEX_FLOOR_RANGE.1)?;
        if let Some(n) = self.ridge_cells
            && !(RIDGE_CELLS_RANGE.0..=RIDGE_CELLS_RANGE.1).contains(&n)
        {
            return Err(InputError::new(
                "ridge-cells",
                format!("got {n}, allowed {} ≤ ridge-cells ≤ {}", RIDGE_CELLS_RANGE.0, RIDGE_CELLS_RANGE.1),
            ));
        }
        Ok(())
    }

    /// Build the graded ridge mesh.
    pub fn build(&self) -> Result<RidgeMesh, InputError> {
        self.validate()?;
        let grading = Grading::new(self.lambda, self.nu, self.resolution, self.vertex_floor);
        let w = grading.points();
        // Off the vertices the spacing across the ridge-line grows like the distance from the
        // vertex (the cone's own scale) up to the ridge-width resolution λ^{1/3}/20.
        let across = (self.lambda.cbrt() / 20.0).max(w[1]);
        let beta = grading.beta;
        let first = move |dist: f64| (beta * dist).clamp(0.0, across);
        Ok(match self.band(&grading) {
            Some(b) => band::band_mesh(&w, self.flanks, &first, b),
            None => ridge_mesh_mapped(&w, self.flanks, &first),
        })
    }

    /// The band of the resolved-ridge mesh (None without `ridge_cells`): spacing along the ridge
    /// 2πλ^{2/3}/n, never coarser than the default mesh's 0.06/N, within
    /// [`band::BAND_HALF_WIDTH`] ridge widths λ^{1/3} of the ridge line.
    fn band(&self, grading: &Grading) -> Option<band::Band> {
        let n = self.ridge_cells?;
        Some(band::Band {
            spacing: (critical_wavelength(self.lambda) / n as f64).min(grading.s_max),
            half_width: band::BAND_HALF_WIDTH * self.lambda.cbrt(),
        })
    }
}

/// F(x) = ½x + ½ ln(1 + A x)/ln(1 + A): monotone, concave, F(0) = 0, F(1) = 1,
/// F'(0) = ½ + ½A/ln(1+A); the linear half keeps F'(1) ≥ ½ so the rows next to the sheet
/// edge are compressed at most twofold (the cells there stay well shaped for the bending fit).
fn row_map(x: f64, a_big: f64) -> f64 {
    if a_big < 1e-12 { x } else { 0.5 * x + 0.5 * (a_big * x).ln_1p() / a_big.ln_1p() }
}

/// The A with A/ln(1 + A) = slope (slope ≥ 1), by Newton's method on ln A.
fn row_map_parameter(slope: f64) -> f64 {
    if slope <= 1.0 + 1e-12 {
        return 0.0;
    }
    // g(A) = A − slope·ln(1+A) has a root A > 0 when slope > 1.
    let mut a: f64 = (2.0 * (slope - 1.0)).max(slope * slope.ln().max(1.0));
    for _ in 0..100 {
        let g = a - slope * a.ln_1p();
        let dg = 1.0 - slope / (1.0 + a);
        let next = if dg > 0.0 { a - g / dg } else { 2.0 * a };
        let next = next.max(0.5 * a);
        if (next - a).abs() < 1e-14 * a {
            return next;
        }
        a = next;
    }
    a
}

/// The diamond grid |iu| + |iv| ≤ M on the 1-D grading `w` (w₀ = 0, w_M = ½).
///
/// Across the ridge the rows of column k (distance w_k from the vertex) are spread by the
/// concave map v = w_k F(w_j/w_k) so that the first spacing off the ridge-line is
/// `first_across(w_k)` instead of w₁: the vertex floor (≈ 0.4 h) is needed only at the
/// vertices, and keeping it along the whole ridge-line makes cells of aspect ratio ~λ^{-1}
/// at mid-ridge, which lock in bending (docs/model.md §3 asks the ridge width λ^{1/3} to be resolved,
/// not the vertex scale everywhere). `first_across = |_| w₁` gives the plain tensor grid.
pub fn ridge_mesh_mapped(w: &[f64], flanks: Flanks, first_across: &dyn Fn(f64) -> f64) -> RidgeMesh {
    let m = (w.len() - 1) as i64;
    let f = 2.0 * flanks.corner_v();
    let params: Vec<f64> =
        (0..=m as usize).map(|k| if k == 0 { 0.0 } else { row_map_parameter((2.0 * first_across(w[k]) / w[1] - 1.0).max(1.0)) }).collect();
    let coord_u = |iu: i64| iu.signum() as f64 * (0.5 - w[(m - iu.abs()) as usize]);
    let coord_v_at = |iu: i64, iv: i64| {
        let k = (m - iu.abs()) as usize;
        let j = iv.unsigned_abs() as usize;
        let wk = w[k];
        let v = if k == 0 { 0.0 } else { wk * row_map(w[j] / wk, params[k]) };
        iv.signum() as f64 * f * v
    };
    let inside = |iu: i64, iv: i64| iu.abs() + iv.abs() <= m;
    let width = (2 * m + 1) as usize;
    let mut index = vec![usize::MAX; width * width];
    let key = |iu: i64, iv: i64| ((iu + m) as usize) * width + (iv + m) as usize;
    let mut material = Vec::new();
    let mut node_edges = Vec::new();
    for iu in -m..=m {
        let span = m - iu.abs();
        for iv in -span..=span {
            index[key(iu, iv)] = material.len();
            material.push([coord_u(iu), coord_v_at(iu, iv)]);
            let on_edge = iu.abs() + iv.abs() == m;
            node_edges.push(if on_edge { sheet_edges(sides(iu), sides(iv)) } else { Vec::new() });
        }
    }
    let mut triangles = Vec::new();
    for iu in -m..m {
        for iv in -m..m {
            let su = if iu >= 0 { 1 } else { -1 };
            let sv = if iv >= 0 { 1 } else { -1 };
            let c00 = (iu, iv);
            let c10 = (iu + 1, iv);
            let c01 = (iu, iv + 1);
            let c11 = (iu + 1, iv + 1);
            // Diagonal parallel to the quadrant's sheet edge, direction (−su, sv) in index space.
            let tris = if su * sv < 0 { [[c00, c10, c11], [c00, c11, c01]] } else { [[c00, c10, c01], [c10, c11, c01]] };
            for t in tris {
                if t.iter().all(|&(a, b)| inside(a, b)) {
                    triangles.push([index[key(t[0].0, t[0].1)], index[key(t[1].0, t[1].1)], index[key(t[2].0, t[2].1)]]);
                }
            }
        }
    }
    let ridge_line = (-m..=m).map(|iu| index[key(iu, 0)]).collect();
    let bisector = (-m..=m).map(|iv| index[key(0, iv)]).collect();
    let vertex_nodes = [index[key(-m, 0)], index[key(m, 0)]];
    RidgeMesh { mesh: Mesh { material, triangles }, node_edges, vertex_nodes, ridge_line, bisector, grading: w.to_vec() }
}

impl RidgeMesh {
    /// Is the ridge midpoint a node? It is on the default mesh (where it has four triangles and
    /// shows a curvature dimple, docs/model.md §3); on the resolved-ridge mesh it is the centre
    /// of the middle cell of the ridge line.
    pub fn has_midpoint_node(&self) -> bool {
        self.ridge_line.len() % 2 == 1
    }

    /// The ridge-line node(s) at the midpoint: the midpoint node, or the two ends of the middle
    /// cell.
    pub fn midpoint_nodes(&self) -> Vec<usize> {
        let n = self.ridge_line.len();
        if self.has_midpoint_node() { vec![self.ridge_line[n / 2]] } else { vec![self.ridge_line[n / 2 - 1], self.ridge_line[n / 2]] }
    }

    /// The first spacing across the ridge at mid-ridge: the smallest |v| of a bisector node off
    /// the ridge line.
    pub fn across_ridge_spacing_mid(&self) -> f64 {
        self.bisector.iter().map(|&i| self.mesh.material[i][1].abs()).filter(|&v| v > 0.0).fold(f64::INFINITY, f64::min)
    }
}

/// Signed area of a material triangle (positive when counter-clockwise).
pub fn signed_area(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]))
}

/// The triangles on either side of each undirected edge (low, high): see
/// [`Mesh::edge_triangles`].
pub type EdgeTriangles = std::collections::BTreeMap<(usize, usize), Vec<usize>>;

/// Mesh statistics for reports (issue 2).
#[derive(Clone, Debug, serde::Serialize)]
pub struct MeshQuality {
    /// Number of nodes.
    pub nodes: usize,
    /// Number of triangles.
    pub triangles: usize,
    /// Shortest and longest edge.
    pub min_spacing: f64,
    /// Longest edge.
    pub max_spacing: f64,
    /// Largest ratio of linear sizes sqrt(area) of two triangles sharing an edge.
    pub worst_neighbour_ratio: f64,
    /// Smallest triangle area.
    pub min_area: f64,
}

/// Why a mesh is invalid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// A triangle with non-positive area (inverted or degenerate), by index.
    #[error("triangle {triangle} is inverted or degenerate (signed material area {area:e})")]
    Degenerate {
        /// The triangle.
        triangle: usize,
        /// Its signed material area.
        area: f64,
    },
    /// A triangle refers to a node index out of range or repeats a node.
    #[error("triangle {triangle} refers to a node that does not exist")]
    BadIndex {
        /// The triangle.
        triangle: usize,
    },
    /// An edge shared by more than two triangles.
    #[error("edge {a}–{b} is shared by more than two triangles")]
    NonManifold {
        /// Lower node of the edge.
        a: usize,
        /// Higher node of the edge.
        b: usize,
    },
}

/// The thinnest sheet accepted. Measured (0.3.3, resolution 1): λ = 1e-7 relaxes to a certified
/// minimum (721 Newton iterations, 19 s); at 1e-8, where Yh/κ = λ⁻² = 1e16 is the reciprocal of
/// double precision, Newton stalls at |g| ~ 6e8 after 800 iterations. The mesh itself is fine
/// there ([`Mesh::check`] judges each triangle by its own size).
pub const LAMBDA_MIN: f64 = 1e-7;

/// The smallest area of an accepted triangle relative to its longest edge squared (an
/// equilateral triangle has √3/4 ≈ 0.43; 1e-10 is a sliver no mesh generator here makes).
pub const SLIVER_AREA: f64 = 1e-10;

impl Mesh {
    /// Reject inverted, degenerate or out-of-range triangles. Degenerate is judged against the
    /// triangle's own size — area ≤ [`SLIVER_AREA`] × (longest edge)² — not the sheet's: the
    /// vertex cores of a thin sheet are fine (0.4 h = 1.3e-8 X at λ = 1e-8, areas ~1e-16 X²),
    /// and a fixed threshold relative to the domain refused every mesh below λ ≈ 6e-8.
    pub fn check(&self) -> Result<(), MeshError> {
        for (t, tri) in self.triangles.iter().enumerate() {
            if tri.iter().any(|&i| i >= self.material.len()) || tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
                return Err(MeshError::BadIndex { triangle: t });
            }
            let p = tri.map(|i| self.material[i]);
            let a = signed_area(p[0], p[1], p[2]);
            let longest = (0..3).map(|k| (p[(k + 1) % 3][0] - p[k][0]).hypot(p[(k + 1) % 3][1] - p[k][1])).fold(0.0f64, f64::max);
            if !(a > SLIVER_AREA * longest * longest) {
                return Err(MeshError::Degenerate { triangle: t, area: a });
            }
        }
        Ok(())
    }

    /// Map from each undirected edge (low, high) to the triangles on either side (in triangle
    /// order). A `BTreeMap`, so iterating it visits the edges in the same (sorted) order in every
    /// run: a `HashMap`'s random order once made the order of a node's mirror planes, hence its
    /// constraint basis, differ in the last bits from run to run.
    pub fn edge_triangles(&self) -> Result<EdgeTriangles, MeshError> {
        let mut map = EdgeTriangles::new();
        for (t, tri) in self.triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[(k + 1) % 3], tri[(k + 2) % 3]);
                let e = (a.min(b), a.max(b));
                let list = map.entry(e).or_default();
                list.push(t);
                if list.len() > 2 {
                    return Err(MeshError::NonManifold { a: e.0, b: e.1 });
                }
            }
        }
        Ok(map)
    }

    /// Spacing, area and neighbour-size statistics.
    pub fn quality(&self) -> MeshQuality {
        let mut min_spacing = f64::INFINITY;
        let mut max_spacing = 0.0f64;
        let mut min_area = f64::INFINITY;
        let areas: Vec<f64> =
            self.triangles.iter().map(|t| signed_area(self.material[t[0]], self.material[t[1]], self.material[t[2]])).collect();
        for (t, tri) in self.triangles.iter().enumerate() {
            min_area = min_area.min(areas[t]);
            for k in 0..3 {
                let (a, b) = (self.material[tri[k]], self.material[tri[(k + 1) % 3]]);
                let l = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
                min_spacing = min_spacing.min(l);
                max_spacing = max_spacing.max(l);
            }
        }
        let mut worst = 1.0f64;
        if let Ok(edges) = self.edge_triangles() {
            for list in edges.values() {
                if list.len() == 2 {
                    let r = (areas[list[0]] / areas[list[1]]).abs().sqrt();
                    worst = worst.max(r.max(1.0 / r));
                }
            }
        }
        MeshQuality {
            nodes: self.material.len(),
            triangles: self.triangles.len(),
            min_spacing,
            max_spacing,
            worst_neighbour_ratio: worst,
            min_area,
        }
    }

    /// Lumped material area per node: a third of the area of each incident triangle.
    pub fn lumped_areas(&self) -> Vec<f64> {
        let mut a = vec![0.0; self.material.len()];
        for t in &self.triangles {
            let area = signed_area(self.material[t[0]], self.material[t[1]], self.material[t[2]]);
            for &i in t {
                a[i] += area / 3.0;
            }
        }
        a
    }
}

/// The dihedral angle does not change the material mesh, only its embedding; kept here so the
/// summary of `ridgesim mesh` can report both.
pub fn describe(spec: &MeshSpec, geometry: &RidgeGeometry) -> String {
    format!("λ = {:e}, dihedral {}°, {} flanks, resolution {}", spec.lambda, geometry.dihedral_deg, spec.flanks.name(), spec.resolution)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(lambda: f64, resolution: u32, flanks: Flanks) -> MeshSpec {
        MeshSpec { lambda, nu: 1.0 / 3.0, flanks, resolution, vertex_floor: DEFAULT_VERTEX_FLOOR, ridge_cells: None }
    }

    #[test]
    fn mesh_is_valid_symmetric_and_resolves_the_ridge() {
        for &lambda in &[1e-2, 1e-3, 1e-4, 1e-5, 1e-6] {
            let rm = spec(lambda, 1, Flanks::Short).build().unwrap();
            let m = &rm.mesh;
            m.check().unwrap();
            let q = m.quality();
            assert!(q.nodes <= 2200, "λ = {lambda}: {} nodes at resolution 1", q.nodes);
            assert!(q.worst_neighbour_ratio <= 1.5, "λ = {lambda}: ratio {}", q.worst_neighbour_ratio);
            let h = thickness(lambda, 1.0 / 3.0);
            // Vertex floor (docs/model.md §3) and the across-ridge requirement.
            assert!(q.min_spacing >= 0.29 * h && q.min_spacing <= 0.41 * h, "λ = {lambda}: {} vs h {h}", q.min_spacing);
            let mid = rm.bisector[rm.bisector.len() / 2];
            let next = rm.bisector[rm.bisector.len() / 2 + 1];
            let across = m.material[next][1] - m.material[mid][1];
            if lambda <= 1.2e-2 {
                assert!(across <= lambda.cbrt() / 20.0 * 1.0001, "λ = {lambda}: across {across}");
            }
            // Mirror symmetry about u = 0 and v = 0: every reflected node is a node.
            let mut set = std::collections::HashSet::new();
            for p in &m.material {
                set.insert(((p[0] * 1e12).round() as i64, (p[1] * 1e12).round() as i64));
            }
            for p in &m.material {
                assert!(set.contains(&((-p[0] * 1e12).round() as i64, (p[1] * 1e12).round() as i64)));
                assert!(set.contains(&((p[0] * 1e12).round() as i64, (-p[1] * 1e12).round() as i64)));
            }
            // Total area is that of the square |u| + |v| ≤ ½.
            let area: f64 = m.lumped_areas().iter().sum();
            assert!((area - 0.5).abs() < 1e-12);
        }
    }

    #[test]
    fn the_vertex_floor_sets_the_finest_spacing() {
        // λ = 1e-4: the across-ridge requirement (λ^{1/3}/20 = 2.3e-3) is coarser than every
        // floor below, so the floor alone sets the finest spacing.
        let lambda = 1e-4;
        let h = thickness(lambda, 1.0 / 3.0);
        let mut nodes = 0;
        for floor in [2.0, 0.8, DEFAULT_VERTEX_FLOOR, 0.3, 0.2] {
            let rm = MeshSpec { vertex_floor: floor, ..spec(lambda, 2, Flanks::Short) }.build().unwrap();
            rm.mesh.check().unwrap();
            let q = rm.mesh.quality();
            assert!(q.worst_neighbour_ratio <= 1.5, "floor {floor}: ratio {}", q.worst_neighbour_ratio);
            let s = q.min_spacing / h;
            assert!(s >= 0.72 * floor && s <= 1.03 * floor, "floor {floor} h: finest spacing {s} h");
            assert!(q.nodes > nodes, "a finer floor adds nodes ({} after {nodes})", q.nodes);
            nodes = q.nodes;
        }
        for bad in [0.19, 2.01, f64::NAN] {
            let e = MeshSpec { vertex_floor: bad, ..spec(lambda, 2, Flanks::Short) }.validate().unwrap_err();
            assert_eq!(e.field, "vertex-floor");
        }
    }

    /// Mirror symmetry about u = 0 and v = 0: every reflected node is a node.
    fn assert_mirror_symmetric(m: &Mesh) {
        let key = |u: f64, v: f64| ((u * 1e12).round() as i64, (v * 1e12).round() as i64);
        let set: std::collections::HashSet<_> = m.material.iter().map(|p| key(p[0], p[1])).collect();
        for p in &m.material {
            assert!(set.contains(&key(-p[0], p[1])) && set.contains(&key(p[0], -p[1])), "no mirror image of {p:?}");
        }
    }

    /// Triangles per node.
    fn valence(m: &Mesh) -> Vec<usize> {
        let mut n = vec![0; m.material.len()];
        for t in &m.triangles {
            for &i in t {
                n[i] += 1;
            }
        }
        n
    }

    #[test]
    fn the_resolved_ridge_meets_the_band_spacing_and_keeps_the_mesh_rules() {
        for (lambda, flanks, cells) in [
            (1e-2, Flanks::Short, 2),
            (1e-3, Flanks::Short, 8),
            (1e-3, Flanks::Long, 8),
            (2.5e-4, Flanks::Short, 4),
            (1e-4, Flanks::Short, 2),
        ] {
            let s = MeshSpec { ridge_cells: Some(cells), ..spec(lambda, 1, flanks) };
            let rm = s.build().unwrap();
            let m = &rm.mesh;
            m.check().unwrap();
            let q = m.quality();
            let what = format!("λ = {lambda}, {flanks:?}, n = {cells}");
            assert!(q.worst_neighbour_ratio <= 1.5, "{what}: neighbour ratio {}", q.worst_neighbour_ratio);
            let h = thickness(lambda, 1.0 / 3.0);
            assert!(q.min_spacing >= 0.29 * h && q.min_spacing <= 0.41 * h, "{what}: vertex floor {} h", q.min_spacing / h);
            let area: f64 = m.lumped_areas().iter().sum();
            assert!((area - flanks.corner_v()).abs() < 1e-12, "{what}: area {area}");
            assert_mirror_symmetric(m);
            // Along the ridge: at most 2πλ^{2/3}/n in the band, and no finer than half that in
            // the middle (dyadic halving). Where the default mesh's 0.06/N is finer (thick
            // sheets: no cell is halved), the ridge line is staggered at the middle with a cell
            // of 1.5 × 0.06/N.
            let b = band::band_report(&rm, lambda);
            let s_max = Grading::new(lambda, 1.0 / 3.0, 1, DEFAULT_VERTEX_FLOOR).s_max;
            let target = (critical_wavelength(lambda) / cells as f64).min(s_max);
            let bound = if target < s_max { target } else { 1.5 * s_max };
            assert!(b.band_max_along_spacing <= bound * (1.0 + 1e-12), "{what}: {} > {bound}", b.band_max_along_spacing);
            assert!(b.along_ridge_spacing_mid > 0.5 * target && b.along_ridge_spacing_mid <= target * (1.0 + 1e-12), "{what}");
            // No midpoint node, and every ridge-line node between the vertices has six triangles.
            assert!(!rm.has_midpoint_node(), "{what}");
            let val = valence(m);
            let line = &rm.ridge_line;
            for &i in &line[1..line.len() - 1] {
                assert_eq!(val[i], 6, "{what}: ridge-line node at u = {} has {} triangles", m.material[i][0], val[i]);
            }
            // Inside the band the rows alternate staggered and aligned: the bisector nodes there
            // have six triangles too (the one of other valence sits at the band's edge).
            let half_width = band::BAND_HALF_WIDTH * lambda.cbrt();
            for &i in rm.bisector.iter().filter(|&&i| m.material[i][1].abs() < 0.5 * half_width) {
                assert_eq!(val[i], 6, "{what}: bisector node at v = {} has {} triangles", m.material[i][1], val[i]);
            }
            // The ridge line runs from A to B along v = 0, the middle cell straddles u = 0.
            assert!(line.windows(2).all(|w| m.material[w[1]][0] > m.material[w[0]][0] && m.material[w[0]][1] == 0.0));
            let mid = rm.midpoint_nodes();
            assert_eq!(mid.len(), 2);
            assert!((m.material[mid[0]][0] + m.material[mid[1]][0]).abs() < 1e-15);
            // The bisector: nodes on u = 0 from C− to C+, none on the ridge line.
            assert!(rm.bisector.windows(2).all(|w| m.material[w[1]][1] > m.material[w[0]][1]));
            assert!(rm.bisector.iter().all(|&i| m.material[i][0] == 0.0 && m.material[i][1] != 0.0));
            // Across the ridge: the default mesh's first spacing at mid-ridge, λ^{1/3}/20 at most
            // (twice that with long flanks, whose rows are spread twice as far).
            let across = rm.across_ridge_spacing_mid();
            assert_eq!(across, spec(lambda, 1, flanks).build().unwrap().across_ridge_spacing_mid(), "{what}");
            assert!(across <= 2.0 * flanks.corner_v() * lambda.cbrt() / 20.0 * 1.0001, "{what}: across {across}");
        }
    }

    #[test]
    fn doubling_the_ridge_cells_halves_the_spacing_along_the_ridge() {
        let mut last: Option<(f64, usize)> = None;
        for cells in [4, 8, 16] {
            let rm = MeshSpec { ridge_cells: Some(cells), ..spec(2.5e-4, 1, Flanks::Short) }.build().unwrap();
            let b = band::band_report(&rm, 2.5e-4);
            assert!(b.cells_per_wavelength >= cells as f64, "n = {cells}: {} cells per wavelength", b.cells_per_wavelength);
            if let Some((spacing, nodes)) = last {
                assert!(
                    (b.along_ridge_spacing_mid / spacing - 0.5f64).abs() < 1e-9,
                    "n = {cells}: {} after {spacing}",
                    b.along_ridge_spacing_mid
                );
                assert!(rm.mesh.material.len() > nodes);
            }
            last = Some((b.along_ridge_spacing_mid, rm.mesh.material.len()));
        }
    }

    #[test]
    fn degeneracy_is_judged_by_each_triangle_s_own_size() {
        // A well-shaped triangle 1e-9 across, far from the origin (the vertex core of a sheet at
        // λ ~ 1e-8 in a unit domain), is accepted; a fixed threshold relative to the domain
        // (1e-14) refused it. A sliver, a flat and an inverted triangle are not.
        let tri = |c: [[f64; 2]; 3]| Mesh { material: c.to_vec(), triangles: vec![[0, 1, 2]] };
        let d = 1e-9;
        assert!(tri([[0.5, 0.0], [0.5 + d, 0.0], [0.5, d]]).check().is_ok());
        assert!(tri([[0.5, 0.0], [0.5 + d, 0.0], [0.5 + 0.5 * d, 1e-12 * d]]).check().is_err());
        assert!(tri([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]).check().is_err());
        assert!(tri([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]]).check().is_err());
        // The meshes of the thinnest sheets accepted are fine, and thinner ones are refused by
        // the λ range, not by the mesh.
        assert!(spec(LAMBDA_MIN, 1, Flanks::Short).build().is_ok());
        let e = spec(0.5 * LAMBDA_MIN, 1, Flanks::Short).validate().unwrap_err();
        assert_eq!(e.field, "lambda");
    }

    #[test]
    fn the_default_mesh_keeps_its_midpoint_node_and_ridge_cells_are_validated() {
        let rm = spec(1e-3, 1, Flanks::Short).build().unwrap();
        assert!(rm.has_midpoint_node());
        assert_eq!(valence(&rm.mesh)[rm.midpoint_nodes()[0]], 4, "the default mesh's midpoint has four triangles");
        let b = band::band_report(&rm, 1e-3);
        assert!((b.along_ridge_spacing_mid - rm.mesh.material[rm.ridge_line[rm.ridge_line.len() / 2 + 1]][0]).abs() < 1e-15);
        for bad in [0, 1, 65, u32::MAX] {
            let e = MeshSpec { ridge_cells: Some(bad), ..spec(1e-3, 1, Flanks::Short) }.validate().unwrap_err();
            assert_eq!(e.field, "ridge-cells");
        }
    }

    #[test]
    fn long_flanks_cover_the_kite() {
        let rm = spec(1e-3, 1, Flanks::Long).build().unwrap();
        rm.mesh.check().unwrap();
        let area: f64 = rm.mesh.lumped_areas().iter().sum();
        assert!((area - 1.0).abs() < 1e-12);
    }

    #[test]
    fn node_count_grows_with_resolution() {
        let a = spec(1e-3, 1, Flanks::Short).build().unwrap().mesh.material.len();
        let b = spec(1e-3, 2, Flanks::Short).build().unwrap().mesh.material.len();
        assert!(b > 2 * a);
    }

    #[test]
    fn bad_specs_name_the_field() {
        for (s, field) in [
            (spec(0.0, 1, Flanks::Short), "lambda"),
            (spec(-1e-3, 1, Flanks::Short), "lambda"),
            (spec(f64::NAN, 1, Flanks::Short), "lambda"),
            (spec(1e-3, 0, Flanks::Short), "resolution"),
        ] {
            assert_eq!(s.build().unwrap_err().field, field);
        }
    }

    #[test]
    fn degenerate_triangles_are_rejected() {
        let m = Mesh { material: vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]], triangles: vec![[0, 1, 2]] };
        assert!(matches!(m.check(), Err(MeshError::Degenerate { .. })));
        let m = Mesh { material: vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]], triangles: vec![[0, 2, 1]] };
        assert!(matches!(m.check(), Err(MeshError::Degenerate { .. })));
    }
}
