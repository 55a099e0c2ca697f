//! The simulated sheet: mesh, linear constraints in reduced coordinates, bending stencils.
//!
//! Constraints (docs/model.md §2) are linear: x = x₀ + P q. P is block diagonal with one orthonormal
//! 3×k block per node (k = 3 free, 2 on a mirror plane, 1 on the line where two planes meet), so
//! the mirror-plane constraints hold exactly for any q.

use crate::geometry::{Plane, RidgeGeometry};
use crate::mesh::{Mesh, MeshError, RidgeMesh, signed_area};
use crate::vec3::{IDENTITY, Mat3, Vec3, cross, dot, norm, normalize, scale, sub};

/// What stands opposite a triangle's vertex, across the edge it faces (docs/model.md §4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Opposite {
    /// An ordinary neighbour node.
    Node(usize),
    /// Sheet edge with a mirror plane: the mirror image of the triangle's own vertex `node`
    /// across plane `plane`.
    Mirror {
        /// The triangle's own vertex that is mirrored.
        node: usize,
        /// The mirror plane (index into the sheet's planes).
        plane: usize,
    },
    /// Free edge: the triangle's own vertex reflected across the edge line inside the triangle's
    /// current plane. Its height is zero whatever the configuration, so it carries no derivative.
    Free,
}

/// One triangle's bending stencil: the fit matrix K maps the three opposite heights to the
/// curvature components (C₁₁, C₁₂, C₂₂) in material coordinates.
#[derive(Clone, Copy, Debug)]
pub struct BendStencil {
    /// What stands opposite each of the triangle's three vertices.
    pub opposite: [Opposite; 3],
    /// K: (C₁₁, C₁₂, C₂₂) = K·(heights of the three opposite points).
    pub fit: Mat3,
    /// Condition number (1-norm) of the normalised 6-point fit.
    pub condition: f64,
}

/// Per-triangle material data for stretching: area and shape-function gradients β_a
/// (F = Σ_a r_a β_aᵀ).
#[derive(Clone, Copy, Debug)]
pub struct StretchElement {
    /// Material area of the triangle.
    pub area: f64,
    /// Shape-function gradients β_a in material coordinates.
    pub beta: [[f64; 2]; 3],
}

/// A point of an element stencil in terms of reduced coordinates:
/// r_p = offset + Σ_c `jac[c]`·q[dof + c], c < ndof.
#[derive(Clone, Copy, Debug)]
pub struct StencilPoint {
    /// Index into the element's local node list.
    pub local: u8,
    /// Columns of ∂r_p/∂q for the node's dofs (unused columns zero).
    pub jac: [Vec3; 3],
}

/// The element of assembly: one triangle, its stretching and its bending, on up to six nodes.
#[derive(Clone, Debug)]
pub struct Element {
    /// Distinct nodes touched: the triangle's own three first, then neighbours.
    pub nodes: Vec<usize>,
    /// Six stencil points (three own, three opposite); None for a free-edge ghost.
    pub points: [Option<StencilPoint>; 6],
}

/// A sheet ready for the energy: the mesh, its constraints in reduced coordinates
/// (x = x₀ + P q), and per-triangle stretching data and bending stencils.
#[derive(Clone, Debug)]
pub struct Sheet {
    /// The material mesh.
    pub mesh: Mesh,
    /// Start embedding x₀ (satisfies every constraint).
    pub x0: Vec<Vec3>,
    /// Mirror planes.
    pub planes: Vec<Plane>,
    /// Planes each node is confined to.
    pub node_planes: Vec<Vec<usize>>,
    /// First reduced dof of each node and how many it has.
    pub dof_offset: Vec<usize>,
    /// Number of reduced dofs of each node (3 free, 2 on one plane, 1 on two).
    pub dof_count: Vec<u8>,
    /// Orthonormal basis of each node's allowed motion (columns).
    pub basis: Vec<[Vec3; 3]>,
    /// Total number of reduced dofs.
    pub n_dofs: usize,
    /// Stretching data, one per triangle.
    pub stretch: Vec<StretchElement>,
    /// Bending stencils, one per triangle.
    pub bend: Vec<BendStencil>,
    /// Assembly elements, one per triangle.
    pub elements: Vec<Element>,
    /// Lumped material area of each node (a third of each incident triangle).
    pub lumped_area: Vec<f64>,
}

/// Why a sheet cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SheetError {
    /// The mesh is invalid.
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// The six-point fit is singular or badly conditioned (points on a conic).
    #[error(
        "triangle {triangle}: the 6-point curvature fit is singular or ill-conditioned \
         (condition number {condition:.3e}); its neighbours lie on a conic — remesh there"
    )]
    BendingFit {
        /// The triangle whose fit fails.
        triangle: usize,
        /// Condition number of its normalised fit (infinite when singular).
        condition: f64,
    },
    /// A node is confined to planes whose intersection leaves no motion or is inconsistent.
    #[error("node {node}: {message}")]
    Constraint {
        /// The node.
        node: usize,
        /// What is wrong with its planes.
        message: String,
    },
}

/// Largest accepted condition number of the normalised fit (docs/model.md §3 sees ≲ 30).
pub const MAX_FIT_CONDITION: f64 = 1e5;

/// Reflect a material point across the line through a and b.
fn reflect_2d(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let d = [b[0] - a[0], b[1] - a[1]];
    let l2 = d[0] * d[0] + d[1] * d[1];
    let t = ((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / l2;
    let foot = [a[0] + t * d[0], a[1] + t * d[1]];
    [2.0 * foot[0] - p[0], 2.0 * foot[1] - p[1]]
}

/// Invert a small dense matrix by Gauss–Jordan with partial pivoting; None if singular.
fn invert<const N: usize>(a: [[f64; N]; N]) -> Option<[[f64; N]; N]> {
    let mut m = a;
    let mut inv = [[0.0; N]; N];
    for (i, row) in inv.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for col in 0..N {
        let piv = (col..N).max_by(|&i, &j| m[i][col].abs().total_cmp(&m[j][col].abs()))?;
        if m[piv][col].abs() < 1e-300 {
            return None;
        }
        m.swap(col, piv);
        inv.swap(col, piv);
        let d = 1.0 / m[col][col];
        for j in 0..N {
            m[col][j] *= d;
            inv[col][j] *= d;
        }
        for i in 0..N {
            if i != col {
                let f = m[i][col];
                if f != 0.0 {
                    for j in 0..N {
                        m[i][j] -= f * m[col][j];
                        inv[i][j] -= f * inv[col][j];
                    }
                }
            }
        }
    }
    Some(inv)
}

fn norm1<const N: usize>(a: &[[f64; N]; N]) -> f64 {
    (0..N).map(|j| (0..N).map(|i| a[i][j].abs()).sum::<f64>()).fold(0.0, f64::max)
}

/// The 6-point quadratic fit of docs/model.md §4, solved in coordinates normalised to the triangle
/// (ξ = D⁻¹(X − X₀) maps it to the reference triangle). Own heights are zero, so only the three
/// opposite heights enter: returns K with (C₁₁, C₁₂, C₂₂) = K·z_opp, and the condition number.
pub fn bending_fit(own: [[f64; 2]; 3], opp: [[f64; 2]; 3]) -> Option<(Mat3, f64)> {
    let d = [[own[1][0] - own[0][0], own[2][0] - own[0][0]], [own[1][1] - own[0][1], own[2][1] - own[0][1]]];
    let det = d[0][0] * d[1][1] - d[0][1] * d[1][0];
    let dinv = [[d[1][1] / det, -d[0][1] / det], [-d[1][0] / det, d[0][0] / det]];
    let to_ref = |x: [f64; 2]| {
        let r = [x[0] - own[0][0], x[1] - own[0][1]];
        [dinv[0][0] * r[0] + dinv[0][1] * r[1], dinv[1][0] * r[0] + dinv[1][1] * r[1]]
    };
    let mut v = [[0.0; 6]; 6];
    for (p, x) in own.iter().chain(opp.iter()).enumerate() {
        let [s, t] = to_ref(*x);
        v[p] = [1.0, s, t, s * s, s * t, t * t];
    }
    let vinv = invert(v)?;
    let condition = norm1(&v) * norm1(&vinv);
    if !condition.is_finite() {
        return None;
    }
    // Hessian in ξ: [[2b₃, b₄], [b₄, 2b₅]]; in X: D⁻ᵀ H_ξ D⁻¹. Linear in z, column by column.
    let mut k = [[0.0; 3]; 3];
    for p in 0..3 {
        let b = |i: usize| vinv[i][3 + p];
        let hxi = [[2.0 * b(3), b(4)], [b(4), 2.0 * b(5)]];
        let mut hx = [[0.0; 2]; 2];
        for i in 0..2 {
            for j in 0..2 {
                for a in 0..2 {
                    for c in 0..2 {
                        hx[i][j] += dinv[a][i] * hxi[a][c] * dinv[c][j];
                    }
                }
            }
        }
        k[0][p] = hx[0][0];
        k[1][p] = hx[0][1];
        k[2][p] = hx[1][1];
    }
    Some((k, condition))
}

/// Orthonormal basis of the directions orthogonal to the given unit normals (k = 0 when they
/// span space: a fixed node, an error unless `allow_fixed`).
fn free_basis(normals: &[Vec3], allow_fixed: bool) -> Result<(u8, [Vec3; 3]), String> {
    let mut ortho: Vec<Vec3> = Vec::new();
    for &n in normals {
        let mut v = n;
        for o in &ortho {
            v = sub(v, scale(dot(v, *o), *o));
        }
        let l = norm(v);
        if l > 1e-10 {
            ortho.push(scale(1.0 / l, v));
        }
    }
    let mut basis = [[0.0; 3]; 3];
    let mut k = 0;
    for e in IDENTITY {
        let mut v = e;
        for o in ortho.iter().chain(basis[..k].iter()) {
            v = sub(v, scale(dot(v, *o), *o));
        }
        let l = norm(v);
        if l > 1e-6 && k + ortho.len() < 3 {
            basis[k] = scale(1.0 / l, v);
            k += 1;
        }
    }
    if k == 0 && !allow_fixed {
        return Err("its mirror planes leave it no freedom to move".into());
    }
    Ok((k as u8, basis))
}

/// Project a point onto the intersection of planes: a few sweeps of alternating projection are
/// exact for one plane and converge for two or three independent ones.
fn project(mut x: Vec3, on: &[usize], planes: &[Plane]) -> Vec3 {
    for _ in 0..200 {
        for &p in on {
            let d = planes[p].signed_distance(x);
            x = sub(x, scale(d, planes[p].normal));
        }
    }
    x
}

impl Sheet {
    /// A sheet from any triangle mesh: material coordinates, start positions, mirror planes and
    /// the plane (if any) of each boundary edge, keyed by its node pair (low, high). Boundary edges
    /// without a plane are free. Constrained start positions are projected onto their planes.
    pub fn new(
        mesh: Mesh,
        start: Vec<Vec3>,
        planes: Vec<Plane>,
        edge_plane: &dyn Fn(usize, usize) -> Option<usize>,
    ) -> Result<Sheet, SheetError> {
        Sheet::with_node_planes(mesh, start, planes, edge_plane, &|_| Vec::new(), &|own, _, _| own)
    }

    /// [`Sheet::new`] with two more choices.
    /// - Extra planes per node (indices into `planes`): node `i` is also confined to each plane
    ///   of `node_planes_extra(i)`, which (unlike an edge's plane) gives no mirror ghost to the
    ///   bending stencils — a prescribed displacement, not a symmetry. A node whose planes leave
    ///   it no freedom is fixed at its (projected) start, with no dofs.
    /// - Which node's mirror image stands across a mirror edge (a, b) opposite a triangle's own
    ///   vertex `own`: `mirror_ghost(own, a, b)` (in [`Sheet::new`], `own` itself). The ghost's
    ///   material point is that node's reflected across the edge line. On a structured mesh with
    ///   one diagonal direction, the node that completes the parallelogram a + b − own once
    ///   mirrored makes the boundary stencil the interior one, so that a uniform state of the
    ///   unfolded sheet is exactly an equilibrium (`experiment::cylinder`).
    pub fn with_node_planes(
        mesh: Mesh,
        start: Vec<Vec3>,
        planes: Vec<Plane>,
        edge_plane: &dyn Fn(usize, usize) -> Option<usize>,
        node_planes_extra: &dyn Fn(usize) -> Vec<usize>,
        mirror_ghost: &dyn Fn(usize, usize, usize) -> usize,
    ) -> Result<Sheet, SheetError> {
        mesh.check()?;
        let n = mesh.material.len();
        assert_eq!(start.len(), n, "one start position per node");
        let edges = mesh.edge_triangles()?;
        let mut node_planes: Vec<Vec<usize>> = vec![Vec::new(); n];
        // Sorted maps: `edges` is visited in key order, so each node's planes (and with them
        // its constraint basis) come out in the same order in every run.
        let mut boundary_plane = std::collections::BTreeMap::new();
        for (&(a, b), tris) in &edges {
            if tris.len() == 1
                && let Some(p) = edge_plane(a, b)
            {
                boundary_plane.insert((a, b), p);
                for node in [a, b] {
                    if !node_planes[node].contains(&p) {
                        node_planes[node].push(p);
                    }
                }
            }
        }
        let extra: Vec<Vec<usize>> = (0..n).map(node_planes_extra).collect();
        for (list, more) in node_planes.iter_mut().zip(&extra) {
            for &p in more {
                if !list.contains(&p) {
                    list.push(p);
                }
            }
        }
        // Reduced coordinates.
        let mut dof_offset = Vec::with_capacity(n);
        let mut dof_count = Vec::with_capacity(n);
        let mut basis = Vec::with_capacity(n);
        let mut x0 = start;
        let mut n_dofs = 0;
        for node in 0..n {
            let normals: Vec<Vec3> = node_planes[node].iter().map(|&p| planes[p].normal).collect();
            let (k, b) = free_basis(&normals, !extra[node].is_empty()).map_err(|message| SheetError::Constraint { node, message })?;
            x0[node] = project(x0[node], &node_planes[node], &planes);
            dof_offset.push(n_dofs);
            dof_count.push(k);
            basis.push(b);
            n_dofs += k as usize;
        }
        // Elements: stretching data and bending stencils.
        let mut stretch = Vec::with_capacity(mesh.triangles.len());
        let mut bend = Vec::with_capacity(mesh.triangles.len());
        for (t, tri) in mesh.triangles.iter().enumerate() {
            let x = tri.map(|i| mesh.material[i]);
            let area = signed_area(x[0], x[1], x[2]);
            let d = [[x[1][0] - x[0][0], x[2][0] - x[0][0]], [x[1][1] - x[0][1], x[2][1] - x[0][1]]];
            let det = d[0][0] * d[1][1] - d[0][1] * d[1][0];
            let dinv = [[d[1][1] / det, -d[0][1] / det], [-d[1][0] / det, d[0][0] / det]];
            let b2 = [dinv[0][0], dinv[0][1]];
            let b3 = [dinv[1][0], dinv[1][1]];
            stretch.push(StretchElement { area, beta: [[-b2[0] - b3[0], -b2[1] - b3[1]], b2, b3] });

            let mut opposite = [Opposite::Free; 3];
            let mut opp_material = [[0.0; 2]; 3];
            for k in 0..3 {
                let (a, b) = (tri[(k + 1) % 3], tri[(k + 2) % 3]);
                let key = (a.min(b), a.max(b));
                let across = edges[&key].iter().copied().find(|&s| s != t);
                let own_x = mesh.material[tri[k]];
                match across {
                    Some(s) => {
                        let other = *mesh.triangles[s].iter().find(|&&i| i != a && i != b).unwrap();
                        opposite[k] = Opposite::Node(other);
                        opp_material[k] = mesh.material[other];
                    }
                    None => match boundary_plane.get(&key) {
                        Some(&plane) => {
                            let node = mirror_ghost(tri[k], a, b);
                            opp_material[k] = reflect_2d(mesh.material[node], mesh.material[a], mesh.material[b]);
                            opposite[k] = Opposite::Mirror { node, plane };
                        }
                        None => {
                            opp_material[k] = reflect_2d(own_x, mesh.material[a], mesh.material[b]);
                            opposite[k] = Opposite::Free;
                        }
                    },
                }
            }
            let (fit, condition) = bending_fit(x, opp_material).ok_or(SheetError::BendingFit { triangle: t, condition: f64::INFINITY })?;
            if condition > MAX_FIT_CONDITION {
                return Err(SheetError::BendingFit { triangle: t, condition });
            }
            bend.push(BendStencil { opposite, fit, condition });
        }
        let mut sheet = Sheet {
            lumped_area: mesh.lumped_areas(),
            mesh,
            x0,
            planes,
            node_planes,
            dof_offset,
            dof_count,
            basis,
            n_dofs,
            stretch,
            bend,
            elements: Vec::new(),
        };
        sheet.elements = (0..sheet.mesh.triangles.len()).map(|t| sheet.element(t)).collect();
        Ok(sheet)
    }

    /// Move plane `plane` to pass through `point` (its normal unchanged) and the start
    /// positions of the nodes confined to it with it: a prescribed boundary displacement (the
    /// cylinder's end, `experiment::cylinder`). Bases, stencils and the Hessian pattern stay
    /// valid; a state q now means x₀ + P q with the new x₀.
    pub fn move_plane(&mut self, plane: usize, point: Vec3) {
        self.planes[plane].point = point;
        for node in 0..self.n_nodes() {
            if self.node_planes[node].contains(&plane) {
                self.x0[node] = project(self.x0[node], &self.node_planes[node], &self.planes);
            }
        }
    }

    /// The ridge of docs/model.md §2 in its sharp-fold start.
    pub fn ridge(rm: &RidgeMesh, geometry: &RidgeGeometry) -> Result<Sheet, SheetError> {
        let planes: Vec<Plane> = crate::geometry::SheetEdge::ALL.iter().map(|&e| geometry.mirror_plane(e)).collect();
        let start = rm.mesh.material.iter().map(|&p| geometry.sharp_fold(p)).collect();
        let node_edges = &rm.node_edges;
        let edge_plane = |a: usize, b: usize| node_edges[a].iter().find(|e| node_edges[b].contains(e)).map(|e| e.index());
        Sheet::new(rm.mesh.clone(), start, planes, &edge_plane)
    }

    fn element(&self, t: usize) -> Element {
        let tri = self.mesh.triangles[t];
        let mut nodes: Vec<usize> = tri.to_vec();
        let local_of = |node: usize, nodes: &mut Vec<usize>| -> u8 {
            match nodes.iter().position(|&n| n == node) {
                Some(i) => i as u8,
                None => {
                    nodes.push(node);
                    (nodes.len() - 1) as u8
                }
            }
        };
        let mut points = [None; 6];
        for k in 0..3 {
            points[k] = Some(StencilPoint { local: k as u8, jac: self.basis[tri[k]] });
        }
        for k in 0..3 {
            points[3 + k] = match self.bend[t].opposite[k] {
                Opposite::Node(node) => Some(StencilPoint { local: local_of(node, &mut nodes), jac: self.basis[node] }),
                Opposite::Mirror { node, plane } => {
                    let r = self.planes[plane].reflection_matrix();
                    let b = self.basis[node];
                    let jac = b.map(|col| crate::vec3::mat_vec(&r, col));
                    Some(StencilPoint { local: local_of(node, &mut nodes), jac })
                }
                Opposite::Free => None,
            };
        }
        Element { nodes, points }
    }

    /// Number of mesh nodes.
    pub fn n_nodes(&self) -> usize {
        self.mesh.material.len()
    }

    /// Positions x = x₀ + P q.
    pub fn positions(&self, q: &[f64]) -> Vec<Vec3> {
        assert_eq!(q.len(), self.n_dofs);
        (0..self.n_nodes())
            .map(|i| {
                let mut r = self.x0[i];
                let o = self.dof_offset[i];
                for c in 0..self.dof_count[i] as usize {
                    for d in 0..3 {
                        r[d] += self.basis[i][c][d] * q[o + c];
                    }
                }
                r
            })
            .collect()
    }

    /// Reduced coordinates of positions that satisfy the constraints: q = Pᵀ(x − x₀).
    pub fn reduce(&self, x: &[Vec3]) -> Vec<f64> {
        let mut q = vec![0.0; self.n_dofs];
        for i in 0..self.n_nodes() {
            let d = sub(x[i], self.x0[i]);
            for c in 0..self.dof_count[i] as usize {
                q[self.dof_offset[i] + c] = dot(self.basis[i][c], d);
            }
        }
        q
    }

    /// The six stencil positions of triangle t (None for a free-edge ghost).
    pub fn stencil_positions(&self, t: usize, x: &[Vec3]) -> [Option<Vec3>; 6] {
        let tri = self.mesh.triangles[t];
        let mut out = [None; 6];
        for k in 0..3 {
            out[k] = Some(x[tri[k]]);
            out[3 + k] = match self.bend[t].opposite[k] {
                Opposite::Node(n) => Some(x[n]),
                Opposite::Mirror { node, plane } => Some(self.planes[plane].reflect(x[node])),
                Opposite::Free => None,
            };
        }
        out
    }

    /// Unit normal of triangle t in configuration x.
    pub fn triangle_normal(&self, t: usize, x: &[Vec3]) -> Vec3 {
        let [a, b, c] = self.mesh.triangles[t].map(|i| x[i]);
        normalize(cross(sub(b, a), sub(c, a)))
    }

    /// Worst condition number of the bending fits.
    pub fn worst_fit_condition(&self) -> f64 {
        self.bend.iter().map(|b| b.condition).fold(0.0, f64::max)
    }
}
