//! Surface Evolver datafiles of a ridge state, for cross-checks and benchmarks against Evolver
//! on the identical mesh (issue 10).
//!
//! [`evolver_datafile`] writes the ridge's triangulation as it is — node i → vertex i + 1,
//! triangle t → facet t + 1 (same vertex order, so the same orientation), with its edges — at
//! the positions of a state `q`, together with:
//!
//! * the four mirror planes as level-set constraints `constraint k formula: m·x = m·p` (exact
//!   plane equations of [`crate::geometry::RidgeGeometry::mirror_plane`], in the order of
//!   [`crate::geometry::SheetEdge::ALL`], k = plane index + 1; they do not pass through the
//!   origin); each vertex on a mirror plane carries `constraints a [b]` (two at the vertices A, B
//!   and the corners C±), and so does each boundary edge lying in a plane;
//! * the material (reference) coordinates as the vertex attribute `ref_coord` (2 components), so
//!   a command file can find the ridge-line (`ref_coord[2] == 0`) or the vertices A, B;
//! * the stretching energy as the named quantity `stretch`, Evolver's `linear_elastic` method with
//!   per-facet `form_factors` {s·s, s·t, t·t} of the material triangle (s, t: its edge vectors
//!   from the first vertex to the second and the third) and `poisson_ratio` ν. Evolver's
//!   `linear_elastic` energy is A₀ · Y/(2(1−ν²)) · [(1−ν) tr(C²) + ν (tr C)²] with
//!   C = ½(F Q − I), F the Gram matrix of the current edges and Q the inverse of the form
//!   factors' Gram matrix, A₀ the reference area: exactly ridgesim's plane-stress stretching
//!   (docs/model.md §4) with the Green strain, so Y = Yh = 1/λ². The modulus is written as
//!   `1/lam^2` of the parameter `lam`; after changing `lam` a command file sets
//!   `stretch.modulus := 1/lam^2`;
//! * the bending energy as the named quantity `bend`, `star_perp_sq_mean_curvature` with
//!   modulus 2κ = 2 (parameter `kappa`);
//! * `hessian_normal off` in the `read` section (the constraints already fix the motion of
//!   boundary vertices; Newton steps move vertices in all free directions, as ridgesim does);
//! * facets with `density 0` (no surface tension); ridgesim's version and the full
//!   [`crate::config::RidgeConfig`] as JSON in a comment.
//!
//! # How the bending energies differ
//!
//! ridgesim's bending (docs/model.md §4) fits a quadratic height function through each
//! triangle's three vertices and the three vertices across its edges (mirror images across a
//! mirror plane at the sheet edge), giving a constant curvature tensor C per triangle, and
//! integrates ½κ[(tr C)² − 2(1−ν_b) det C] over the material triangle. Evolver's
//! `star_perp_sq_mean_curvature` is a vertex-based estimate: the mean curvature at a vertex is
//! the area gradient projected on the vertex normal divided by (twice) a third of its star's
//! area, and the energy is Σ h² A_star/3, i.e. ∫H² with H = (k₁+k₂)/2, so the modulus 2κ gives
//! ½κ∫(tr C)². The two differ by the Gaussian-curvature term −(1−ν_b)κ∫det C, which
//! ridgesim carries and Evolver does not, and they are different discretisations (per-triangle
//! fit of the full curvature tensor vs. per-vertex mean curvature from the area gradient, with
//! Evolver's current-area weighting). In the continuum the Gaussian term is a constant here: the sheet meets each
//! mirror plane at right angles, so its edges are geodesics and, by Gauss–Bonnet, ∫K is fixed
//! by the corner angles between the planes; the two functionals then have the same minimisers.
//! On the mesh, ridgesim's ∫det C is not constant. Measured on the relaxed λ = 1e-3 ridge
//! (default mesh, ridgesim's minimum): Evolver's `bend` 8.2407, ridgesim's bending 7.2162, its
//! ½κ∫(tr C)² 8.0968 (1.8% below Evolver's) and ∫det C 0.881. Evolver's gradient at ridgesim's
//! minimum is concentrated at the vertices A and B, where the cone makes the two estimates differ
//! most. ν_b does not enter Evolver's energy.
//!
//! A tip load or shell reference state of the model is not exported.

use crate::config::Ridge;
use std::collections::BTreeMap;
use std::fmt::Write;

/// A number as Evolver reads it back exactly: the shortest round-trip decimal, without an
/// exponent (Evolver's lexer rejects forms such as `0e0`).
fn num(x: f64) -> String {
    let x = if x == 0.0 { 0.0 } else { x };
    format!("{x}")
}

/// The Surface Evolver datafile of `ridge` at the state `q` (reduced coordinates, see
/// [`crate::sheet::Sheet::positions`]; `q = 0` is the sharp fold). See the module
/// documentation for what the file holds. Panics if `q` has the wrong length.
pub fn evolver_datafile(ridge: &Ridge, q: &[f64]) -> String {
    let sheet = ridge.model.sheet();
    let x = sheet.positions(q);
    let mesh = &sheet.mesh;
    let c = &ridge.config;
    let mut f = String::new();
    let config_json = serde_json::to_string(c).unwrap_or_default();
    let _ = writeln!(f, "// Surface Evolver datafile written by ridgesim {} (ridgesim export --evolver).", crate::VERSION);
    let _ = writeln!(f, "// config: {config_json}");
    let _ = writeln!(
        f,
        "// {} vertices (ridgesim nodes, +1), {} facets (ridgesim triangles, +1), {} mirror-plane constraints.",
        mesh.material.len(),
        mesh.triangles.len(),
        sheet.planes.len()
    );
    let _ = writeln!(f, "// Stretching: linear_elastic, modulus Yh = 1/lam^2 (after `lam := ...` set `stretch.modulus := 1/lam^2`).");
    let _ =
        writeln!(f, "// Bending: star_perp_sq_mean_curvature, modulus 2 kappa (ridgesim: 6-point quadratic fit; see src/io/evolver.rs).");
    let _ = writeln!(f, "// ref_coord: material coordinates (u, v); the ridge-line is v = 0, vertices A, B at (-1/2, 0), (1/2, 0).");
    let _ = writeln!(f);
    let _ = writeln!(f, "parameter lam = {}", num(c.lambda));
    let _ = writeln!(f, "parameter kappa = 1");
    let _ = writeln!(f, "parameter nu = {}", num(c.nu));
    let _ = writeln!(f);
    let _ = writeln!(f, "define vertex attribute ref_coord real[2]");
    let _ = writeln!(f, "define facet attribute poisson_ratio real");
    let _ = writeln!(f, "define facet attribute form_factors real[3]");
    let _ = writeln!(f);
    let _ = writeln!(f, "quantity stretch energy modulus 1/lam^2 method linear_elastic global");
    let _ = writeln!(f, "quantity bend energy modulus 2*kappa method star_perp_sq_mean_curvature global");
    let _ = writeln!(f);
    for (k, p) in sheet.planes.iter().enumerate() {
        let e = crate::geometry::SheetEdge::ALL[k];
        let d = crate::vec3::dot(p.normal, p.point);
        let _ = writeln!(
            f,
            "// mirror plane of sheet edge {}-C{}",
            if e.vertex_side < 0 { "A" } else { "B" },
            if e.flank_side > 0 { "+" } else { "-" }
        );
        let _ = writeln!(f, "constraint {}", k + 1);
        let [mx, my, mz] = p.normal.map(num);
        let _ = writeln!(f, "formula: ({mx})*x + ({my})*y + ({mz})*z = {}", num(d));
    }
    let _ = writeln!(f);
    let constraints = |planes: &[usize]| -> String {
        if planes.is_empty() {
            return String::new();
        }
        let ids: Vec<String> = planes.iter().map(|p| (p + 1).to_string()).collect();
        format!(" constraints {}", ids.join(" "))
    };
    let _ = writeln!(f, "vertices");
    for (i, r) in x.iter().enumerate() {
        let m = mesh.material[i];
        let _ = writeln!(
            f,
            "{} {} {} {}{} ref_coord {{{}, {}}}",
            i + 1,
            num(r[0]),
            num(r[1]),
            num(r[2]),
            constraints(&sheet.node_planes[i]),
            num(m[0]),
            num(m[1])
        );
    }
    // Edges in order of first appearance, oriented as first met; with their triangle count.
    let mut edge_id: BTreeMap<(usize, usize), usize> = BTreeMap::new();
    let mut edges: Vec<(usize, usize, usize)> = Vec::new();
    let mut facet_edges: Vec<[i64; 3]> = Vec::with_capacity(mesh.triangles.len());
    for tri in &mesh.triangles {
        let mut fe = [0i64; 3];
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            let key = (a.min(b), a.max(b));
            let id = *edge_id.entry(key).or_insert_with(|| {
                edges.push((a, b, 0));
                edges.len()
            });
            edges[id - 1].2 += 1;
            fe[k] = if edges[id - 1].0 == a { id as i64 } else { -(id as i64) };
        }
        facet_edges.push(fe);
    }
    let _ = writeln!(f);
    let _ = writeln!(f, "edges");
    for (id, &(a, b, count)) in edges.iter().enumerate() {
        let shared: Vec<usize> = if count == 1 {
            sheet.node_planes[a].iter().copied().filter(|p| sheet.node_planes[b].contains(p)).collect()
        } else {
            Vec::new()
        };
        let _ = writeln!(f, "{} {} {}{}", id + 1, a + 1, b + 1, constraints(&shared));
    }
    let _ = writeln!(f);
    let _ = writeln!(f, "faces");
    let nu = num(c.nu);
    for (t, (tri, fe)) in mesh.triangles.iter().zip(&facet_edges).enumerate() {
        let [s11, s12, s22] = form_factors(tri.map(|i| mesh.material[i]));
        let _ = writeln!(
            f,
            "{} {} {} {} density 0 poisson_ratio {nu} form_factors {{{}, {}, {}}}",
            t + 1,
            fe[0],
            fe[1],
            fe[2],
            num(s11),
            num(s12),
            num(s22)
        );
    }
    let _ = writeln!(f);
    let _ = writeln!(f, "read");
    let _ = writeln!(f, "hessian_normal off");
    f
}

/// Evolver's `form_factors` of a material triangle (p₀, p₁, p₂): with s = p₁ − p₀ and
/// t = p₂ − p₀, the dot products {s·s, s·t, t·t}.
pub fn form_factors(p: [[f64; 2]; 3]) -> [f64; 3] {
    let s = [p[1][0] - p[0][0], p[1][1] - p[0][1]];
    let t = [p[2][0] - p[0][0], p[2][1] - p[0][1]];
    [s[0] * s[0] + s[1] * s[1], s[0] * t[0] + s[1] * t[1], t[0] * t[0] + t[1] * t[1]]
}
