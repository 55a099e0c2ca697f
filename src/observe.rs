//! Observables of an equilibrium (docs/model.md §7): vertex distance and insets, flank
//! displacement, per-triangle fields.

use crate::config::Ridge;
use crate::vec3::{Vec3, cross, dot, norm, sub};

/// Scalar observables of a ridge state.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RidgeObservables {
    /// d = |r_B − r_A| between the two vertex nodes (units of X).
    pub vertex_distance: f64,
    /// Inset of vertex A and B along its line, inward from the sharp-fold corner.
    pub insets: [f64; 2],
    /// Mean displacement of the far flank (|v| > 0.8·c) along its sharp-fold normal, per flank
    /// (C+ side, C− side); positive = outward (away from the ridge's concave side).
    pub flank_displacement: [f64; 2],
}

/// Vertex distance, vertex insets and flank displacement of the state with positions `x`.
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
                sum += dot(sub(x[i], ridge.model.sheet().x0[i]), n);
                count += 1;
            }
        }
        // Flank normals (du × dv) point up on C+ and down on C−; report outward = +z side.
        flank[k] = if count > 0 { sum / count as f64 } else { 0.0 } * if n[2] >= 0.0 { 1.0 } else { -1.0 };
    }
    RidgeObservables { vertex_distance: norm(sub(x[b], x[a])), insets, flank_displacement: flank }
}

/// Ridge-line and bisector profiles (docs/model.md §7), from the triangles on either side of each
/// mesh segment of the line.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct RidgeProfile {
    /// Position along the ridge, s ∈ [0, 1] from A to B (segment midpoints).
    pub s: Vec<f64>,
    /// Longitudinal Green strain ε_ss (along u).
    pub strain: Vec<f64>,
    /// Transverse curvature C_⊥ (C_vv).
    pub curvature: Vec<f64>,
    /// Longitudinal curvature C_ss (C_uu): a new transverse ridge shows here after buckling.
    pub longitudinal_curvature: Vec<f64>,
    /// |ε_ss| / (h C_⊥), to compare with the cylinder value 0.61 (docs/model.md §8).
    pub ratio: Vec<f64>,
    /// Bisector u = 0: positions v and transverse curvature C_vv.
    pub bisector_v: Vec<f64>,
    /// Bisector transverse curvature C_vv, one per entry of `bisector_v`.
    pub bisector_curvature: Vec<f64>,
    /// Is the ridge midpoint a mesh node (the default mesh, where it has four triangles and a
    /// curvature dimple)? Then the two segments that touch it are left out of the observables
    /// that take a peak or a mean along the ridge; on the resolved-ridge mesh nothing is left out.
    #[serde(skip)]
    pub midpoint_node: bool,
}

/// Averages of per-triangle fields over the triangles touching both ends of each segment.
fn line_averages(ridge: &Ridge, line: &[usize], strain: &[[f64; 3]], curvature: &[[f64; 3]]) -> Vec<([f64; 3], [f64; 3])> {
    let mesh = &ridge.model.sheet().mesh;
    // Triangles of each line node, in triangle order (an index array: no hash order).
    let mut on_line = vec![false; mesh.material.len()];
    for &n in line {
        on_line[n] = true;
    }
    let mut node_tris: Vec<Vec<usize>> = vec![Vec::new(); mesh.material.len()];
    for (t, tri) in mesh.triangles.iter().enumerate() {
        for &n in tri {
            if on_line[n] {
                node_tris[n].push(t);
            }
        }
    }
    line.windows(2)
        .map(|w| {
            let mut tris: Vec<usize> = node_tris[w[0]].iter().copied().filter(|t| mesh.triangles[*t].contains(&w[1])).collect();
            if tris.is_empty() {
                // Two consecutive line nodes with no edge between them (on the resolved ridge,
                // bisector nodes two rows apart, with a staggered row between them: across the
                // ridge line's middle cell and in the band): the triangles at either node whose
                // centroids lie between the two along the line.
                let (a, b) = (mesh.material[w[0]], mesh.material[w[1]]);
                let dir = [b[0] - a[0], b[1] - a[1]];
                let along = |p: [f64; 2]| (p[0] - a[0]) * dir[0] + (p[1] - a[1]) * dir[1];
                let span = along(b);
                let mut near: Vec<usize> = node_tris[w[0]].iter().chain(&node_tris[w[1]]).copied().collect();
                near.sort_unstable();
                near.dedup();
                tris = near
                    .into_iter()
                    .filter(|&t| {
                        let c = mesh.triangles[t]
                            .iter()
                            .fold([0.0; 2], |c, &n| [c[0] + mesh.material[n][0] / 3.0, c[1] + mesh.material[n][1] / 3.0]);
                        (0.0..=span).contains(&along(c))
                    })
                    .collect();
            }
            let mut e = [0.0; 3];
            let mut c = [0.0; 3];
            for &t in &tris {
                for k in 0..3 {
                    e[k] += strain[t][k] / tris.len() as f64;
                    c[k] += curvature[t][k] / tris.len() as f64;
                }
            }
            (e, c)
        })
        .collect()
}

/// The ridge-line and bisector profiles of the state `q` (the `x` argument is unused; kept for
/// the callers' convenience): per mesh segment of each line, the fields averaged over the
/// triangles that touch both of its ends.
pub fn ridge_profile(ridge: &Ridge, q: &[f64]) -> RidgeProfile {
    let fields = ridge.model.triangle_fields(q);
    let h = ridge.model.material.thickness();
    let material = &ridge.model.sheet().mesh.material;
    let line = &ridge.mesh.ridge_line;
    let (mut s, mut strain, mut curvature, mut longitudinal) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (k, (e, c)) in line_averages(ridge, line, &fields.strain, &fields.curvature).into_iter().enumerate() {
        let u = 0.5 * (material[line[k]][0] + material[line[k + 1]][0]);
        s.push(u + 0.5);
        strain.push(e[0]);
        curvature.push(c[2]);
        longitudinal.push(c[0]);
    }
    let bis = &ridge.mesh.bisector;
    let (mut bisector_v, mut bisector_curvature) = (Vec::new(), Vec::new());
    for (k, (_, c)) in line_averages(ridge, bis, &fields.strain, &fields.curvature).into_iter().enumerate() {
        bisector_v.push(0.5 * (material[bis[k]][1] + material[bis[k + 1]][1]));
        bisector_curvature.push(c[2]);
    }
    RidgeProfile {
        midpoint_node: ridge.mesh.has_midpoint_node(),
        ..RidgeProfile::new(s, strain, curvature, longitudinal, h, bisector_v, bisector_curvature)
    }
}

impl RidgeProfile {
    /// A profile from plain data (what [`ridge_profile`] builds from a state, and what tests
    /// feed the analysis with): per ridge-line segment its position `s`, longitudinal strain,
    /// transverse and longitudinal curvature; the thickness `h` for the ratio
    /// |ε_ss| / (h |C_⊥|); per bisector segment its position v and transverse curvature.
    ///
    /// # Panics
    /// If the ridge-line columns or the two bisector columns differ in length.
    pub fn new(
        s: Vec<f64>,
        strain: Vec<f64>,
        curvature: Vec<f64>,
        longitudinal_curvature: Vec<f64>,
        h: f64,
        bisector_v: Vec<f64>,
        bisector_curvature: Vec<f64>,
    ) -> RidgeProfile {
        assert!(strain.len() == s.len() && curvature.len() == s.len() && longitudinal_curvature.len() == s.len());
        assert_eq!(bisector_v.len(), bisector_curvature.len());
        let ratio = strain.iter().zip(&curvature).map(|(e, c)| e.abs() / (h * c.abs()).max(1e-300)).collect();
        RidgeProfile { s, strain, curvature, longitudinal_curvature, ratio, bisector_v, bisector_curvature, midpoint_node: true }
    }

    /// Full width at half maximum of |C_⊥| on the bisector (the ridge width, docs/model.md §7):
    /// from the peak outward on each side, the first point below half the peak, its position
    /// interpolated linearly between the samples around it; a side that never drops below half
    /// counts up to its last sample. NaN for an empty bisector.
    pub fn ridge_width(&self) -> f64 {
        let c: Vec<f64> = self.bisector_curvature.iter().map(|c| c.abs()).collect();
        let Some((imax, &cmax)) = c.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)) else { return f64::NAN };
        let half = 0.5 * cmax;
        let cross = |range: &mut dyn Iterator<Item = usize>| -> f64 {
            let mut prev = imax;
            for i in range {
                if c[i] < half {
                    // Linear interpolation between prev and i.
                    let t = (c[prev] - half) / (c[prev] - c[i]);
                    return self.bisector_v[prev] + t * (self.bisector_v[i] - self.bisector_v[prev]);
                }
                prev = i;
            }
            self.bisector_v[prev]
        };
        let hi = cross(&mut (imax + 1..c.len()));
        let lo = cross(&mut (0..imax).rev());
        hi - lo
    }

    /// Is segment i one of the two that touch the ridge midpoint node? That node has only four
    /// triangles and shows a curvature dimple (docs/model.md §3): not an observable. False on a
    /// mesh without a midpoint node.
    fn at_midpoint(&self, i: usize) -> bool {
        let mid = self.s.len() / 2;
        self.midpoint_node && (i + 1 == mid || i == mid)
    }

    /// Peak of |ε_ss|/(h C_⊥) over the middle of the ridge (0.1 ≤ s ≤ 0.9, away from the vertex
    /// cores, without the two midpoint segments: indices len/2 − 1 and len/2); 0 if none.
    pub fn max_ratio(&self) -> f64 {
        self.observed_ratio().into_iter().map(|(_, r)| r).fold(0.0, f64::max)
    }

    /// Where [`RidgeProfile::max_ratio`] peaks, as a fraction of the ridge length from the nearer
    /// vertex (min(s, 1 − s) of the peak segment; the paper's long flanks move it towards the
    /// vertices, §4.4.2). NaN if no segment qualifies.
    pub fn max_ratio_position(&self) -> f64 {
        self.observed_ratio().into_iter().max_by(|a, b| a.1.total_cmp(&b.1)).map_or(f64::NAN, |(s, _)| s.min(1.0 - s))
    }

    /// The (s, |ε_ss|/(h C_⊥)) pairs [`RidgeProfile::max_ratio`] is taken over.
    pub fn observed_ratio(&self) -> Vec<(f64, f64)> {
        (0..self.s.len()).filter(|&i| (self.s[i] - 0.5).abs() <= 0.4 && !self.at_midpoint(i)).map(|i| (self.s[i], self.ratio[i])).collect()
    }

    /// Position of a new transverse ridge: the peak of |C_ss| away from the vertex cores
    /// (segments with |s − ½| ≤ 0.45), as a fraction of the ridge length from the nearer vertex,
    /// min(s, 1 − s) of the peak segment. NaN if no segment qualifies.
    pub fn buckle_position(&self) -> f64 {
        let best = self
            .s
            .iter()
            .zip(&self.longitudinal_curvature)
            .filter(|(s, _)| (**s - 0.5).abs() <= 0.45)
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
        best.map_or(f64::NAN, |(s, _)| s.min(1.0 - s))
    }

    /// Longitudinal radius of curvature of the ridge line, X: 1/|mean C_ss| over the middle half
    /// (|s − ½| < ¼), the two midpoint segments left out (paper §4.2: it grows as λ^{−1/3}, about
    /// 10 X at λ = 1e-3). Infinite for a straight ridge line, NaN without segments.
    pub fn longitudinal_radius(&self) -> f64 {
        let c: Vec<f64> = (0..self.s.len())
            .filter(|&i| (self.s[i] - 0.5).abs() < 0.25 && !self.at_midpoint(i))
            .map(|i| self.longitudinal_curvature[i])
            .collect();
        if c.is_empty() {
            return f64::NAN;
        }
        1.0 / (c.iter().sum::<f64>() / c.len() as f64).abs()
    }

    /// Longitudinal strain and |transverse curvature| near the ridge midpoint: the mean over the
    /// two segments on either side of the midpoint pair (which carry the mesh dimple), i.e.
    /// indices len/2 − 2 and len/2 + 1 (NaN for fewer than four segments); without a midpoint
    /// node, the middle segment, which straddles the midpoint.
    pub fn near_midpoint(&self) -> (f64, f64) {
        let mid = self.s.len() / 2;
        if !self.midpoint_node {
            // The middle segment straddles the midpoint and is as regular as any other.
            return self.s.get(mid).map_or((f64::NAN, f64::NAN), |_| (self.strain[mid], self.curvature[mid].abs()));
        }
        if mid < 2 || mid + 1 >= self.s.len() {
            return (f64::NAN, f64::NAN);
        }
        let idx = [mid - 2, mid + 1];
        let e = idx.iter().map(|&i| self.strain[i]).sum::<f64>() / 2.0;
        let c = idx.iter().map(|&i| self.curvature[i].abs()).sum::<f64>() / 2.0;
        (e, c)
    }

    /// CSV text of the ridge-line profile.
    pub fn ridge_csv(&self) -> String {
        let mut out = String::from("s,strain_ss,curvature_perp,curvature_ss,ratio_over_h\n");
        for i in 0..self.s.len() {
            out +=
                &format!("{},{},{},{},{}\n", self.s[i], self.strain[i], self.curvature[i], self.longitudinal_curvature[i], self.ratio[i]);
        }
        out
    }

    /// CSV text of the bisector profile.
    pub fn bisector_csv(&self) -> String {
        let mut out = String::from("v,curvature_perp\n");
        for i in 0..self.bisector_v.len() {
            out += &format!("{},{}\n", self.bisector_v[i], self.bisector_curvature[i]);
        }
        out
    }
}

/// Least-squares plane through points: (centroid, unit normal).
fn fit_plane(points: &[Vec3]) -> (Vec3, Vec3) {
    let n = points.len().max(1) as f64;
    let c = points.iter().fold([0.0; 3], |a, p| crate::vec3::add(a, *p));
    let c = crate::vec3::scale(1.0 / n, c);
    let cov = faer::Mat::<f64>::from_fn(3, 3, |i, j| points.iter().map(|p| (p[i] - c[i]) * (p[j] - c[j])).sum::<f64>());
    match cov.self_adjoint_eigen(faer::Side::Lower) {
        Ok(eig) => {
            let u = eig.U();
            ([c[0], c[1], c[2]], crate::vec3::normalize([u[(0, 0)], u[(1, 0)], u[(2, 0)]]))
        }
        Err(_) => (c, [f64::NAN; 3]),
    }
}

/// Sag (docs/model.md §7): distance of the ridge midpoint from the crease of the displaced flanks,
/// the line where planes fitted to the far flanks (|v| > 0.6 c) intersect.
pub fn sag(ridge: &Ridge, x: &[Vec3]) -> f64 {
    let c = ridge.config.flanks.corner_v();
    let material = &ridge.model.sheet().mesh.material;
    let flank = |side: f64| -> Vec<Vec3> { (0..x.len()).filter(|&i| material[i][1] * side > 0.6 * c).map(|i| x[i]).collect() };
    let (c1, n1) = fit_plane(&flank(1.0));
    let (c2, n2) = fit_plane(&flank(-1.0));
    let d = cross(n1, n2);
    let dd = dot(d, d);
    let (h1, h2) = (dot(n1, c1), dot(n2, c2));
    let p = crate::vec3::scale(1.0 / dd, crate::vec3::add(crate::vec3::scale(h1, cross(n2, d)), crate::vec3::scale(h2, cross(d, n1))));
    let mid = ridge.mesh.midpoint_nodes();
    let m = crate::vec3::scale(1.0 / mid.len() as f64, mid.iter().fold([0.0; 3], |s, &i| crate::vec3::add(s, x[i])));
    let r = sub(m, p);
    let dh = crate::vec3::scale(1.0 / dd.sqrt(), d);
    norm(sub(r, crate::vec3::scale(dot(r, dh), dh)))
}

/// Distance from either vertex (u = ±½, v = 0) inside which triangles belong to a vertex core
/// and are left out of the new-ridge search (the cores carry large curvatures of every sign
/// before and after buckling; the same 0.05 the buckle position uses on the ridge line).
pub const VERTEX_CORE_RADIUS: f64 = 0.05;

/// Radii (material distance from the nearer vertex, units of X) at which the summaries split the
/// elastic energy between the vertex cores and the rest of the sheet ([`vertex_core_energies`]).
pub const VERTEX_CORE_RADII: [f64; 4] = [0.02, VERTEX_CORE_RADIUS, 0.1, 0.2];

/// The elastic energy near the two vertices (docs/model.md §7, "vertex cores"): the triangles
/// whose material centroid lies within `radius` of either vertex (u = ±½, v = 0).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VertexCoreEnergy {
    /// Radius, X (material distance from the nearer vertex).
    pub radius: f64,
    /// Bending energy within it, κ.
    pub bending: f64,
    /// Stretching energy within it, κ.
    pub stretching: f64,
    /// Their sum, κ.
    pub energy: f64,
    /// `energy` over the whole sheet's elastic energy (bending + stretching); None where that is
    /// zero (a shell at rest).
    pub fraction: Option<f64>,
}

/// The energy within [`VERTEX_CORE_RADIUS`] of the vertices from a split of
/// [`vertex_core_energies`]: the radius the study tables and the report use.
pub fn core_radius_energy(split: &[VertexCoreEnergy]) -> Option<f64> {
    split.iter().find(|c| c.radius == VERTEX_CORE_RADIUS).map(|c| c.energy)
}

/// Sum of the per-triangle energies `element_energies` ([bending, stretching]) over the triangles of
/// `mesh` whose material centroid lies closer than `radius` to one of `centres`.
pub fn energy_within(mesh: &crate::mesh::Mesh, element_energies: &[[f64; 2]], centres: &[[f64; 2]], radius: f64) -> [f64; 2] {
    let mut sum = [0.0; 2];
    for (t, e) in mesh.triangles.iter().zip(element_energies) {
        let p = t.iter().fold([0.0; 2], |c, &i| [c[0] + mesh.material[i][0] / 3.0, c[1] + mesh.material[i][1] / 3.0]);
        if centres.iter().any(|c| (p[0] - c[0]).hypot(p[1] - c[1]) < radius) {
            sum = [sum[0] + e[0], sum[1] + e[1]];
        }
    }
    sum
}

/// The elastic energy of the state `q` within each radius of [`VERTEX_CORE_RADII`] of the
/// vertices. Away from the cores the ridge carries energy ∝ α^{7/3} λ^{−1/3} (docs/model.md §9);
/// the cores are cone-like and scale otherwise (docs/fidelity.md row 5), so the split tells which
/// part sets a fitted exponent.
pub fn vertex_core_energies(ridge: &Ridge, q: &[f64]) -> [VertexCoreEnergy; 4] {
    vertex_core_energies_of(ridge, &ridge.model.triangle_fields(q))
}

/// [`vertex_core_energies`] from the state's per-triangle fields, for a caller that has them.
pub fn vertex_core_energies_of(ridge: &Ridge, fields: &crate::energy::TriangleFields) -> [VertexCoreEnergy; 4] {
    let sheet = ridge.model.sheet();
    let energies: Vec<[f64; 2]> = (0..sheet.mesh.triangles.len())
        .map(|t| [fields.bending_density[t] * sheet.stretch[t].area, fields.stretching_density[t] * sheet.stretch[t].area])
        .collect();
    let total: f64 = energies.iter().map(|e| e[0] + e[1]).sum();
    let centres = ridge.mesh.vertex_nodes.map(|i| sheet.mesh.material[i]);
    VERTEX_CORE_RADII.map(|radius| {
        let [bending, stretching] = energy_within(&sheet.mesh, &energies, &centres, radius);
        let energy = bending + stretching;
        let fraction = Some(energy / total).filter(|f| f.is_finite());
        VertexCoreEnergy { radius, bending, stretching, energy, fraction }
    })
}

/// Gauss–Bonnet as a check of the vertex discretisation (docs/model.md §7): the sheet meets each
/// mirror plane at right angles, so its edges are geodesics and the total Gaussian curvature is
/// fixed by the geometry, ∫K dA = 2 arcsin(sin²α) (π/3 at the cube edge, α = π/4), whatever the
/// state. The discrete ∫det C dA falls short by what the mesh does not resolve at the vertices.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GaussBonnet {
    /// Σ_t A_t det C_t over the sheet (A_t the material area, C_t the fitted curvature).
    pub integral: f64,
    /// The same sum over the triangles within [`VERTEX_CORE_RADIUS`] of the vertices.
    pub within_cores: f64,
    /// The continuum value 2 arcsin(sin²α), α = (π − dihedral)/2.
    pub expected: f64,
    /// `integral` / `expected`.
    pub ratio: f64,
}

/// [`GaussBonnet`] of the state `q`.
pub fn gauss_bonnet(ridge: &Ridge, q: &[f64]) -> GaussBonnet {
    gauss_bonnet_of(ridge, &ridge.model.triangle_fields(q))
}

/// [`gauss_bonnet`] from the state's per-triangle fields, for a caller that has them.
pub fn gauss_bonnet_of(ridge: &Ridge, fields: &crate::energy::TriangleFields) -> GaussBonnet {
    let sheet = ridge.model.sheet();
    // Per triangle [A det C, 0]: the pair that `energy_within` sums, its second slot unused.
    let gaussian: Vec<[f64; 2]> =
        fields.curvature.iter().zip(&sheet.stretch).map(|(c, s)| [s.area * (c[0] * c[2] - c[1] * c[1]), 0.0]).collect();
    let integral: f64 = gaussian.iter().map(|g| g[0]).sum();
    let centres = ridge.mesh.vertex_nodes.map(|i| sheet.mesh.material[i]);
    let within_cores = energy_within(&sheet.mesh, &gaussian, &centres, VERTEX_CORE_RADIUS)[0];
    let expected = 2.0 * ridge.geometry.alpha().sin().powi(2).asin();
    GaussBonnet { integral, within_cores, expected, ratio: integral / expected }
}

/// A patch whose peak |ΔC_uu| is below this fraction of the strongest patch's is not counted as
/// a new ridge (it is a ripple beside one; `NewRidges::weak_patches` counts them).
pub const WEAK_PATCH_FRACTION: f64 = 0.5;

/// One new ridge of a buckled state (docs/model.md §7): a connected patch of triangles (sharing
/// at least a node) where the longitudinal curvature changed by at least the search threshold.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NewRidge {
    /// Area-weighted centre (u, v) of the patch, material coordinates (X).
    pub centre: [f64; 2],
    /// The centre's position as a fraction of the ridge length from the nearer vertex, ≤ ½.
    pub position: f64,
    /// Extent across the original ridge (v) of the patch's nodes, X: the new ridge's length
    /// when it runs across the ridge line, as the paper's do.
    pub length: f64,
    /// Extent along the original ridge (u) of the patch's nodes, X.
    pub extent_along: f64,
    /// Largest |ΔC_uu| in the patch, 1/X.
    pub peak_curvature: f64,
    /// Material area of the patch, X².
    pub area: f64,
    /// Triangles in the patch.
    pub triangles: usize,
}

/// The new ridges of a buckled state, found against the state before buckling.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct NewRidges {
    /// The scale the threshold is a fraction of: |C_⊥| at the resting ridge's midpoint, 1/X.
    pub reference_curvature: f64,
    /// |ΔC_uu| a triangle needs to belong to a new ridge: half the reference, 1/X.
    pub threshold_curvature: f64,
    /// Number of new ridges.
    pub count: usize,
    /// Patches above the threshold left out because their peak is below
    /// [`WEAK_PATCH_FRACTION`] of the strongest patch's.
    #[serde(default)]
    pub weak_patches: usize,
    /// The new ridges, the strongest first.
    pub ridges: Vec<NewRidge>,
    /// Per triangle: k ≥ 1 for the k-th new ridge of `ridges`, 0 elsewhere (weak patches too);
    /// written into the buckled state's .vtu, not into the summary.
    #[serde(skip)]
    pub labels: Vec<u32>,
}

/// New ridges (docs/model.md §7): the connected patches of triangles, outside the vertex cores,
/// whose longitudinal curvature C_uu changed between `before` (the threshold) and `after` (the
/// first buckled state) by at least ½·`reference_curvature` in magnitude, and whose peak change
/// is at least [`WEAK_PATCH_FRACTION`] of the strongest patch's. A new ridge crossing
/// the original one folds the sheet about an axis across it, so it shows in C_uu, while the
/// original ridge's own flattening shows in C_vv and is not counted. Patches are connected
/// through shared nodes; extents are those of their nodes. `curvature` arrays hold
/// (C_uu, C_uv, C_vv) per triangle of `mesh`, `area` its material areas.
pub fn new_ridges(mesh: &crate::mesh::Mesh, area: &[f64], before: &[[f64; 3]], after: &[[f64; 3]], reference_curvature: f64) -> NewRidges {
    let threshold = 0.5 * reference_curvature.abs();
    let material = &mesh.material;
    let centroid = |t: usize| -> [f64; 2] {
        let tri = mesh.triangles[t];
        let c = |k: usize| (material[tri[0]][k] + material[tri[1]][k] + material[tri[2]][k]) / 3.0;
        [c(0), c(1)]
    };
    let in_core = |p: [f64; 2]| (p[0].abs() - 0.5).hypot(p[1]) < VERTEX_CORE_RADIUS;
    let change: Vec<f64> = before.iter().zip(after).map(|(b, a)| (a[0] - b[0]).abs()).collect();
    let selected: Vec<usize> =
        (0..mesh.triangles.len()).filter(|&t| change[t] >= threshold && change[t].is_finite() && !in_core(centroid(t))).collect();
    // Union–find over nodes: triangles that share a node fall into one patch.
    let mut parent: Vec<usize> = (0..material.len()).collect();
    fn root(parent: &mut [usize], mut a: usize) -> usize {
        while parent[a] != a {
            parent[a] = parent[parent[a]];
            a = parent[a];
        }
        a
    }
    for &t in &selected {
        let [a, b, c] = mesh.triangles[t];
        let ra = root(&mut parent, a);
        for n in [b, c] {
            let rn = root(&mut parent, n);
            if rn != ra {
                parent[rn] = ra;
            }
        }
    }
    // Patches in order of their first triangle (deterministic), then sorted by strength.
    let mut patch_of_root: Vec<Option<usize>> = vec![None; material.len()];
    let mut patches: Vec<Vec<usize>> = Vec::new();
    for &t in &selected {
        let r = root(&mut parent, mesh.triangles[t][0]);
        let k = *patch_of_root[r].get_or_insert_with(|| {
            patches.push(Vec::new());
            patches.len() - 1
        });
        patches[k].push(t);
    }
    let mut ridges: Vec<(NewRidge, usize)> = patches
        .iter()
        .enumerate()
        .map(|(k, tris)| {
            let (mut a_sum, mut cu, mut cv, mut peak) = (0.0, 0.0, 0.0, 0.0f64);
            let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            for &t in tris {
                let c = centroid(t);
                a_sum += area[t];
                cu += area[t] * c[0];
                cv += area[t] * c[1];
                peak = peak.max(change[t]);
                for &n in &mesh.triangles[t] {
                    for k in 0..2 {
                        lo[k] = lo[k].min(material[n][k]);
                        hi[k] = hi[k].max(material[n][k]);
                    }
                }
            }
            let centre = [cu / a_sum, cv / a_sum];
            let s = centre[0] + 0.5;
            let ridge = NewRidge {
                centre,
                position: s.min(1.0 - s),
                length: hi[1] - lo[1],
                extent_along: hi[0] - lo[0],
                peak_curvature: peak,
                area: a_sum,
                triangles: tris.len(),
            };
            (ridge, k)
        })
        .collect();
    ridges.sort_by(|(a, _), (b, _)| b.peak_curvature.total_cmp(&a.peak_curvature).then(a.centre[0].total_cmp(&b.centre[0])));
    // Weak patches (a fraction of the strongest fold) are ripples around the new ridges, not ridges.
    let strongest = ridges.first().map_or(0.0, |r| r.0.peak_curvature);
    let all = ridges.len();
    ridges.retain(|(r, _)| r.peak_curvature >= WEAK_PATCH_FRACTION * strongest);
    let mut labels = vec![0u32; mesh.triangles.len()];
    for (rank, (_, k)) in ridges.iter().enumerate() {
        for &t in &patches[*k] {
            labels[t] = rank as u32 + 1;
        }
    }
    NewRidges {
        reference_curvature: reference_curvature.abs(),
        threshold_curvature: threshold,
        count: ridges.len(),
        weak_patches: all - ridges.len(),
        ridges: ridges.into_iter().map(|(r, _)| r).collect(),
        labels,
    }
}
