//! The resolved ridge: a mesh whose spacing along the ridge follows the critical wavelength
//! (docs/model.md §3, "along the ridge").
//!
//! The mesh is built row by row. Row j is the curve that the default mesh's row j follows
//! (it meets the sheet edge at distance w_j from the vertex and is spread across the ridge by the
//! same concave map), but each row carries its own points along the ridge instead of sharing the
//! columns of a tensor grid:
//! - all rows take their points from one fine set B: the 1-D grading's points w_k, each cell
//!   longer than the band spacing 2πλ^{2/3} X / n (n cells per critical wavelength) halved
//!   until it is not; each row keeps B's points up to a level per cell: all of them inside a band
//!   of [`BAND_HALF_WIDTH`] ridge widths λ^{1/3} of the ridge line, one level fewer per row
//!   beyond it (the target spacing growing at [`SPACING_GROWTH`] per unit distance), the default
//!   mesh's cells next to the sheet edges, one level more per cell inward;
//! - inside the band the even rows, the ridge line first, are staggered against the odd ones
//!   (they carry the midpoints of B's cells), so the middle cell of the ridge line straddles the
//!   midpoint, which is not a node, and every node of the band has six triangles, on the ridge
//!   line and on the bisector alike;
//! - the strip between two rows is triangulated by walking both rows at once (the diagonal to the
//!   nearer point, ties broken parallel to the nearest sheet edge, as in the default mesh).
//!
//! One quadrant (u ≤ 0, v ≥ 0) is built and mirrored about u = 0 and v = 0, so the mesh is mirror
//! symmetric. The bisector u = 0 holds a node on every aligned row: every other row inside the
//! band, every row beyond.

use super::{Mesh, NodeEdges, RidgeMesh, row_map, row_map_parameter, sheet_edges, sides};
use crate::geometry::Flanks;

/// Half-width of the band around the ridge line in which the along-ridge spacing is held at the
/// band spacing, in ridge widths λ^{1/3} X (wide enough to hold a new transverse ridge, which
/// is about one ridge width long; docs/model.md §3).
pub const BAND_HALF_WIDTH: f64 = 2.0;

/// How fast the along-ridge spacing may grow with distance outside the band: 0.5 per unit
/// distance.
pub const SPACING_GROWTH: f64 = 0.5;

/// The allowed cells per critical wavelength, n of `--ridge-cells`.
pub const RIDGE_CELLS_RANGE: (u32, u32) = (2, 64);

/// The classical buckling wavelength 2πλ^{2/3} X of a cylinder of the ridge's curvature
/// (docs/model.md §8; `ridgesim theory`).
pub fn critical_wavelength(lambda: f64) -> f64 {
    2.0 * std::f64::consts::PI * lambda.powf(2.0 / 3.0)
}

/// What the band needs: its along-ridge spacing and its half-width in material v.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Band {
    /// Target spacing along the ridge inside the band (X).
    pub spacing: f64,
    /// Half-width of the band (X).
    pub half_width: f64,
}

/// The rows' geometry: where row j lies at distance d from the vertex.
struct Rows<'a> {
    w: &'a [f64],
    f: f64,
    first_across: &'a dyn Fn(f64) -> f64,
}

impl Rows<'_> {
    /// v of row j at distance d ≥ w_j from the vertex: the default mesh's row map, evaluated
    /// at any d (`super::ridge_mesh_mapped` evaluates it at the columns d = w_k).
    fn v(&self, j: usize, d: f64) -> f64 {
        if j == 0 || d <= 0.0 {
            return 0.0;
        }
        let a = row_map_parameter((2.0 * (self.first_across)(d) / self.w[1] - 1.0).max(1.0));
        self.f * d * row_map((self.w[j] / d).min(1.0), a)
    }
}

/// A point of the fine set along the ridge: distance d from the vertex, the 1-D grading cell
/// k it lies in (w_{k−1} < d ≤ w_k), and its dyadic level (0 for the grading's own points w_k,
/// ℓ for the points that halving the cell ℓ times adds).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Point {
    d: f64,
    cell: usize,
    level: u32,
}

/// The fine set B of the left half (d ascending, 0 … ½): every grading point w_k, and each cell
/// longer than `spacing` halved p_k times, p_k the fewest halvings that bring it to at most
/// `spacing`. Rows j ≥ 1 are subsets of B, so a coarse row's points (and each row's sheet-edge
/// point w_j) are points of every finer row below it.
fn fine_set(w: &[f64], spacing: f64) -> (Vec<Point>, Vec<u32>) {
    let mut halvings = vec![0u32; w.len()];
    let mut b = vec![Point { d: 0.0, cell: 0, level: 0 }];
    for k in 1..w.len() {
        let cell = w[k] - w[k - 1];
        let p = if cell <= spacing { 0 } else { (cell / spacing).log2().ceil() as u32 };
        halvings[k] = p;
        let parts = 1usize << p;
        for i in 1..parts {
            let level = p - i.trailing_zeros();
            b.push(Point { d: w[k - 1] + cell * i as f64 / parts as f64, cell: k, level });
        }
        b.push(Point { d: w[k], cell: k, level: 0 });
    }
    (b, halvings)
}

/// A row staggered against the rows beside it: its `aligned` points up to the last at or before
/// `start` (the start of B's first halved cell; at most the third-last point), then the midpoints
/// of the aligned cells after the one that starts there, the last half a cell short of the
/// bisector d = ½, so that the middle cell straddles u = 0. Between a staggered and an aligned
/// row every node has three triangles on that side.
fn stagger(aligned: &[f64], start: f64) -> Vec<f64> {
    let s = aligned.iter().rposition(|&d| d <= start).unwrap_or(0).min(aligned.len() - 3);
    let mut out = aligned[..=s].to_vec();
    out.extend(aligned[s + 1..].windows(2).map(|x| 0.5 * (x[0] + x[1])));
    out
}

/// The start of B's first halved cell (its last grading point before the first halving; at most
/// the third-last point of B).
fn stagger_start(b: &[Point]) -> f64 {
    let leading_grading_points = b.iter().take_while(|p| p.level == 0).count();
    b[(leading_grading_points - 1).min(b.len() - 3)].d
}

/// The points of B that row j keeps: its sheet-edge point w_j and, in each grading cell to its
/// right, the points of level ≤ `levels[k]`.
fn row_points(b: &[Point], wj: f64, levels: &[u32]) -> Vec<f64> {
    b.iter().filter(|p| p.d >= wj && p.level <= levels[p.cell]).map(|p| p.d).collect()
}

/// Triangles of the strip between a lower and an upper row (left halves, points ascending in d),
/// as ((row, index), …) triples, counter-clockwise in the upper-left quadrant. The walk advances
/// along the row whose next point is nearer; at a tie the diagonal runs from the lower row's point
/// to the upper row's next one, parallel to the quadrant's sheet edge.
fn zip(lower: &[f64], upper: &[f64], rl: usize, ru: usize) -> Vec<[(usize, usize); 3]> {
    let mut out = Vec::with_capacity(lower.len() + upper.len());
    let (mut i, mut k) = (0, 0);
    let tol = 1e-12;
    while i + 1 < lower.len() || k + 1 < upper.len() {
        let advance_lower = if i + 1 >= lower.len() {
            false
        } else if k + 1 >= upper.len() {
            true
        } else {
            lower[i + 1] < upper[k + 1] - tol
        };
        if advance_lower {
            out.push([(rl, i), (rl, i + 1), (ru, k)]);
            i += 1;
        } else {
            out.push([(rl, i), (ru, k + 1), (ru, k)]);
            k += 1;
        }
    }
    out
}

/// The resolved-ridge mesh on the row grading `w` (w₀ = 0 … w_M = ½; row j meets the sheet edge
/// at distance w_j from the vertex), spread across the ridge by `first_across` like the default
/// mesh, with `band` along the ridge.
pub(super) fn band_mesh(w: &[f64], flanks: Flanks, first_across: &dyn Fn(f64) -> f64, band: Band) -> RidgeMesh {
    let m = w.len() - 1;
    let rows = Rows { w, f: 2.0 * flanks.corner_v(), first_across };
    // Left halves of the rows, d ascending; rows j ≥ 1 are subsets of B and end at the
    // bisector d = ½ (= w_M, a grading point).
    let (b, halvings) = fine_set(w, band.spacing);
    let all: Vec<f64> = b.iter().map(|p| p.d).collect();
    let mut left: Vec<Vec<f64>> = Vec::with_capacity(m + 1);
    left.push(all);
    let mut levels = halvings.clone();
    let mut row_levels = vec![halvings.clone()];
    for j in 1..=m {
        let wj = w[j];
        for k in j + 1..=m {
            // The coarsest level whose spacing in cell k meets the band's target (the row rises
            // away from the vertex: its lowest point in the cell decides); next to the sheet edge
            // level 0, one more per cell inward (each row's first cells are the default mesh's,
            // and the halvings come in 2:1 steps along the row); at most one level coarser than
            // the row below (2:1 steps between rows).
            let cell = w[k] - w[k - 1];
            let target = band.spacing + SPACING_GROWTH * (rows.v(j, w[k - 1]) - band.half_width).max(0.0);
            let needed = if cell <= target { 0 } else { (cell / target).log2().ceil() as u32 };
            let from_edge = (k - j - 1) as u32;
            levels[k] = needed.min(from_edge).clamp(levels[k].saturating_sub(1), levels[k]);
        }
        // Neighbouring cells of the row at most one level apart (refining the coarser one keeps
        // the row a subset of the row below, which is balanced the same way).
        for k in (j + 1..m).rev() {
            levels[k] = levels[k].max(levels[k + 1].saturating_sub(1));
        }
        for k in j + 2..=m {
            levels[k] = levels[k].max(levels[k - 1].saturating_sub(1));
        }
        left.push(row_points(&b, wj, &levels));
        row_levels.push(levels.clone());
    }
    // Inside the band the rows alternate: the even ones (the ridge line first, which so far holds
    // all of B) staggered against the odd ones, up to the last even row whose neighbour above
    // still lies in the band at mid-ridge. So every node of the band between the vertex grading
    // and the sheet edges has six triangles, on the bisector too; the one node of other valence
    // on the bisector sits at the band's edge, where C_⊥ is small. A row is staggered only where
    // the rows beside it carry B's full halvings: from the start of B's first halved cell, or
    // from where the row above leaves the sheet edge's coarser first cells behind.
    let b_start = stagger_start(&b);
    let mut staggered = vec![false; m + 1];
    let mut j = 0;
    while j < m && (j == 0 || rows.v(j + 1, 0.5) <= band.half_width) && left[j].len() >= 3 {
        let above = &row_levels[j + 1];
        let full_from = (j + 2..=m).rev().take_while(|&k| above[k] == halvings[k]).last().unwrap_or(m);
        left[j] = stagger(&left[j], b_start.max(w[full_from - 1]));
        staggered[j] = true;
        j += 2;
    }

    // v of every point of the left halves, once (the four quadrants share them).
    let left_v: Vec<Vec<f64>> = left.iter().enumerate().map(|(j, half)| half.iter().map(|&d| rows.v(j, d)).collect()).collect();

    // Nodes: rows r = −M … M (v ascending), each from u = −½ to ½.
    let mut material = Vec::new();
    let mut node_edges: Vec<NodeEdges> = Vec::new();
    let mut row_nodes: Vec<Vec<usize>> = Vec::with_capacity(2 * m + 1);
    for r in -(m as i64)..=(m as i64) {
        let j = r.unsigned_abs() as usize;
        let sv = if r < 0 { -1.0 } else { 1.0 };
        let half = left[j].iter().zip(&left_v[j]);
        // Full row: the left half, then the right half mirrored (the bisector point once).
        let mut full: Vec<(f64, f64)> = half.clone().map(|(&d, &v)| (d - 0.5, sv * v)).collect();
        let skip = usize::from(!staggered[j]);
        full.extend(half.rev().skip(skip).map(|(&d, &v)| (0.5 - d, sv * v)));
        let flank_sides = sides(r);
        let last = full.len() - 1;
        let mut ids = Vec::with_capacity(full.len());
        for (p, &(u, v)) in full.iter().enumerate() {
            ids.push(material.len());
            material.push([u, v]);
            let vertex_sides: &[i8] = match (p == 0, p == last) {
                (true, true) => &[-1, 1],
                (true, false) => &[-1],
                (false, true) => &[1],
                (false, false) => &[],
            };
            node_edges.push(sheet_edges(vertex_sides, flank_sides));
        }
        row_nodes.push(ids);
    }
    let node = |r: i64, p: usize| row_nodes[(r + m as i64) as usize][p];
    let full_len = |j: usize| row_nodes[m + j].len();

    let mut triangles = Vec::new();
    for j in 0..m {
        let strip = zip(&left[j], &left[j + 1], j, j + 1);
        // Quadrants: (vertex side, flank side); a mirror image reverses the orientation.
        for (su, sv) in [(-1i64, 1i64), (1, 1), (-1, -1), (1, -1)] {
            for t in &strip {
                let ids = t.map(|(row, i)| {
                    let p = if su < 0 { i } else { full_len(row) - 1 - i };
                    node(sv * row as i64, p)
                });
                triangles.push(if su * sv > 0 { [ids[0], ids[2], ids[1]] } else { ids });
            }
        }
        if staggered[j] || staggered[j + 1] {
            // The middle cell of the staggered row and the bisector point of the aligned one,
            // above and below the ridge line.
            let (lo, hi) = (j as i64, j as i64 + 1);
            for sv in [1i64, -1] {
                let t = if staggered[j] {
                    let (a, b) = (left[j].len() - 1, left[j].len());
                    [node(sv * lo, a), node(sv * lo, b), node(sv * hi, left[j + 1].len() - 1)]
                } else {
                    let (a, b) = (left[j + 1].len() - 1, left[j + 1].len());
                    [node(sv * lo, left[j].len() - 1), node(sv * hi, b), node(sv * hi, a)]
                };
                triangles.push(if sv < 0 { [t[0], t[2], t[1]] } else { t });
            }
        }
    }

    let ridge_line = row_nodes[m].clone();
    let bisector = (-(m as i64)..=(m as i64))
        .filter(|&r| !staggered[r.unsigned_abs() as usize])
        .map(|r| node(r, full_len(r.unsigned_abs() as usize) / 2))
        .collect();
    let vertex_nodes = [ridge_line[0], *ridge_line.last().expect("the ridge line has nodes")];
    RidgeMesh { mesh: Mesh { material, triangles }, node_edges, vertex_nodes, ridge_line, bisector, grading: w.to_vec() }
}

/// How well a mesh resolves the ridge along its length (`ridgesim mesh --json`; docs/model.md §3).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct BandReport {
    /// Length of the ridge-line cell at (or next to) the midpoint, X.
    pub along_ridge_spacing_mid: f64,
    /// The classical buckling wavelength 2πλ^{2/3} X.
    pub critical_wavelength: f64,
    /// `critical_wavelength / along_ridge_spacing_mid`.
    pub cells_per_wavelength: f64,
    /// Half-width of the band, [`BAND_HALF_WIDTH`] λ^{1/3} X.
    pub band_half_width: f64,
    /// The longest extent along the ridge (in u) of a triangle that lies in the band (|v| ≤
    /// half-width at its three nodes) with its centroid at least one half-width from the sheet
    /// edges (near the vertices the band meets the edges, whose first cells are the default
    /// mesh's, halved once more per cell inward), X.
    pub band_max_along_spacing: f64,
    /// The worst aspect ratio (longest edge over the height onto it) of those triangles.
    pub band_worst_aspect_ratio: f64,
}

/// Measure how `rm` resolves the ridge of thickness λ along its length.
pub fn band_report(rm: &RidgeMesh, lambda: f64) -> BandReport {
    let x = &rm.mesh.material;
    let line = &rm.ridge_line;
    let mid = line
        .windows(2)
        .min_by(|a, b| (x[a[0]][0] + x[a[1]][0]).abs().total_cmp(&(x[b[0]][0] + x[b[1]][0]).abs()))
        .map_or(f64::NAN, |s| (x[s[1]][0] - x[s[0]][0]).abs());
    let wavelength = critical_wavelength(lambda);
    let half_width = BAND_HALF_WIDTH * lambda.cbrt();
    // The sheet edges are the lines |v| = f (½ − |u|), f = 2 c (c = |v| of the far corners).
    let f = 2.0 * rm.bisector.iter().map(|&i| x[i][1].abs()).fold(0.0, f64::max);
    let (mut along, mut aspect) = (0.0f64, 1.0f64);
    for t in &rm.mesh.triangles {
        let p = t.map(|i| x[i]);
        let (cu, cv) = ((p[0][0] + p[1][0] + p[2][0]) / 3.0, (p[0][1] + p[1][1] + p[2][1]) / 3.0);
        let to_edge = (f * (0.5 - cu.abs()) - cv.abs()) / (1.0 + f * f).sqrt();
        if p.iter().any(|q| q[1].abs() > half_width) || to_edge < half_width {
            continue;
        }
        let us = p.map(|q| q[0]);
        along = along.max(us.iter().copied().fold(f64::MIN, f64::max) - us.iter().copied().fold(f64::MAX, f64::min));
        let longest =
            (0..3).map(|k| ((p[k][0] - p[(k + 1) % 3][0]).powi(2) + (p[k][1] - p[(k + 1) % 3][1]).powi(2)).sqrt()).fold(0.0, f64::max);
        let area = super::signed_area(p[0], p[1], p[2]).abs();
        aspect = aspect.max(longest * longest / (2.0 * area));
    }
    BandReport {
        along_ridge_spacing_mid: mid,
        critical_wavelength: wavelength,
        cells_per_wavelength: wavelength / mid,
        band_half_width: half_width,
        band_max_along_spacing: along,
        band_worst_aspect_ratio: aspect,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_walk_covers_a_strip_with_counter_clockwise_triangles() {
        let lower = [0.0, 1.0, 2.0, 3.0, 4.0];
        let upper = [0.5, 2.0, 4.0];
        let tris = zip(&lower, &upper, 0, 1);
        assert_eq!(tris.len(), lower.len() + upper.len() - 2);
        let at = |(r, i): (usize, usize)| if r == 0 { [lower[i], 0.0] } else { [upper[i], 1.0] };
        let area: f64 = tris.iter().map(|t| super::super::signed_area(at(t[0]), at(t[1]), at(t[2]))).sum();
        for t in &tris {
            assert!(super::super::signed_area(at(t[0]), at(t[1]), at(t[2])) > 0.0, "{t:?}");
        }
        // The trapezoid between the rows: ½ (4 + 3.5).
        assert!((area - 3.75).abs() < 1e-12);
    }

    #[test]
    fn the_fine_set_halves_long_cells_and_the_ridge_line_is_staggered_against_it() {
        let w = [0.0, 0.01, 0.02, 0.05, 0.1, 0.3, 0.5];
        let (b, halvings) = fine_set(&w, 0.012);
        assert_eq!(halvings, vec![0, 0, 0, 2, 3, 5, 5]);
        assert!(b.windows(2).all(|x| x[1].d > x[0].d && x[1].d - x[0].d <= 0.012 + 1e-15));
        for &wk in &w {
            assert!(b.iter().any(|p| p.d == wk && p.level == 0));
        }
        let all: Vec<f64> = b.iter().map(|p| p.d).collect();
        let line = stagger(&all, stagger_start(&b));
        // The grading points of the unhalved cells, then midpoints of B's cells.
        assert_eq!(&line[..3], &[0.0, 0.01, 0.02]);
        let last_cell = 0.2 / 32.0;
        assert!((line[line.len() - 1] - (0.5 - 0.5 * last_cell)).abs() < 1e-14);
        assert!(line.windows(2).all(|x| x[1] > x[0]));
        assert!(!line.iter().any(|&d| d > 0.02 && b.iter().any(|p| p.d == d)), "staggered: no point of B after the start");
    }
}
