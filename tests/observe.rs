//! The profile analysis of `observe` (issue 9 item 8) on synthetic profiles with known answers:
//! ridge width (FWHM of |C_⊥| on the bisector), buckle position (peak of |C_ss|) and the peak
//! strain/curvature ratio with its documented exclusions.

use ridgesim::observe::RidgeProfile;

/// Midpoints of `n` equal segments of [a, b].
fn midpoints(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n).map(|k| a + (b - a) * (k as f64 + 0.5) / n as f64).collect()
}

/// A profile with only a bisector.
fn bisector(v: Vec<f64>, c: Vec<f64>) -> RidgeProfile {
    RidgeProfile::new(vec![], vec![], vec![], vec![], 1.0, v, c)
}

/// A profile with only a ridge line (ratio from strain and curvature with h = 1).
fn ridge_line(s: Vec<f64>, strain: Vec<f64>, curvature: Vec<f64>, longitudinal: Vec<f64>) -> RidgeProfile {
    RidgeProfile::new(s, strain, curvature, longitudinal, 1.0, vec![], vec![])
}

#[test]
fn ridge_width_of_a_gaussian_is_its_fwhm() {
    let sigma = 0.03;
    let fwhm = 2.0 * (2.0 * 2f64.ln()).sqrt() * sigma;
    // Off-centre peak, negative sign (the width uses |C_⊥|), uneven sampling.
    let v: Vec<f64> = midpoints(-0.5, 0.5, 1601).iter().map(|&x| x + 0.05 * x * x).collect();
    let c: Vec<f64> = v.iter().map(|&x| -7.0 * (-(x - 0.013f64).powi(2) / (2.0 * sigma * sigma)).exp()).collect();
    let w = bisector(v, c).ridge_width();
    assert!((w - fwhm).abs() <= 1e-4 * fwhm, "width {w} vs FWHM {fwhm}");
}

#[test]
fn ridge_width_of_a_tent_is_exact() {
    // |C| = max(0, 1 − |v − v0|/a) peaking on a sample: half maximum at v0 ± a/2, inside
    // linear pieces, so the interpolation is exact.
    let v = midpoints(-0.5, 0.5, 333);
    let (a, v0) = (0.1, v[150]);
    let c: Vec<f64> = v.iter().map(|&x| (1.0 - (x - v0).abs() / a).max(0.0)).collect();
    let w = bisector(v, c).ridge_width();
    assert!((w - a).abs() < 1e-12, "width {w} vs {a}");
}

#[test]
fn ridge_width_without_a_half_maximum_crossing_runs_to_the_ends() {
    // Never below half the peak: the width is the whole sampled line.
    let v = midpoints(-0.5, 0.5, 10);
    let c: Vec<f64> = v.iter().map(|&x| 2.0 - x.abs()).collect();
    let w = bisector(v.clone(), c).ridge_width();
    assert!((w - (v[9] - v[0])).abs() < 1e-15, "width {w}");
    assert!(bisector(vec![], vec![]).ridge_width().is_nan());
}

#[test]
fn buckle_position_is_the_peak_of_the_longitudinal_curvature() {
    let s = midpoints(0.0, 1.0, 200);
    // A background, a bigger spike in the vertex core (s < 0.05, ignored) and the transverse
    // ridge at s = 0.3025 (a sample point) with negative sign.
    let bump = |centre: f64, x: f64| -3.0 * (-(x - centre).powi(2) / (2.0 * 0.01f64.powi(2))).exp();
    let make = |centre: f64| -> Vec<f64> {
        s.iter().map(|&x| 0.1 * (7.0 * x).sin() + bump(centre, x) + if x < 0.05 { 50.0 } else { 0.0 }).collect()
    };
    let zeros = vec![0.0; s.len()];
    let ones = vec![1.0; s.len()];
    let p = ridge_line(s.clone(), zeros.clone(), ones.clone(), make(0.3025));
    assert_eq!(p.buckle_position(), 0.3025);
    // On the far half: the distance from the nearer vertex (B).
    let p = ridge_line(s.clone(), zeros.clone(), ones.clone(), make(0.8025));
    assert!((p.buckle_position() - 0.1975).abs() < 1e-15, "{}", p.buckle_position());
    // Nothing away from the vertex cores: NaN.
    let p = ridge_line(vec![0.01, 0.99], vec![0.0; 2], vec![1.0; 2], vec![1.0; 2]);
    assert!(p.buckle_position().is_nan());
}

#[test]
fn max_ratio_skips_the_vertex_cores_and_the_midpoint_segments() {
    let n = 100;
    let s = midpoints(0.0, 1.0, n);
    let curvature: Vec<f64> = s.iter().map(|&x| -2.0 - x).collect();
    // Ratio 0.2 background; 0.61 at s = 0.305 (the known answer), 5 on the two midpoint
    // segments (indices 49 and 50, the midpoint dimple) and 9 in a vertex core (s = 0.045).
    let mut ratio = vec![0.2; n];
    ratio[30] = 0.61;
    ratio[n / 2 - 1] = 5.0;
    ratio[n / 2] = 5.0;
    ratio[4] = 9.0;
    let strain: Vec<f64> = ratio.iter().zip(&curvature).map(|(r, c)| -r * c.abs()).collect();
    let p = ridge_line(s.clone(), strain, curvature.clone(), vec![0.0; n]);
    for (i, r) in ratio.iter().enumerate() {
        assert!((p.ratio[i] - r).abs() <= 1e-15 * r, "ratio[{i}] = {} vs {r}", p.ratio[i]);
    }
    assert!((p.max_ratio() - 0.61).abs() < 1e-15, "max ratio {}", p.max_ratio());
    // The segments next to the midpoint pair count.
    let mut strain2 = p.strain.clone();
    strain2[n / 2 + 1] = 0.9 * curvature[n / 2 + 1].abs();
    let p2 = ridge_line(s, strain2, curvature, vec![0.0; n]);
    assert!((p2.max_ratio() - 0.9).abs() < 1e-15, "max ratio {}", p2.max_ratio());
}

#[test]
fn near_midpoint_averages_the_segments_beside_the_midpoint_pair() {
    let n = 8;
    let s = midpoints(0.0, 1.0, n);
    let strain: Vec<f64> = (0..n).map(|i| i as f64).collect();
    let curvature: Vec<f64> = (0..n).map(|i| -10.0 * i as f64).collect();
    let (e, c) = ridge_line(s, strain, curvature, vec![0.0; n]).near_midpoint();
    // Indices 2 and 5.
    assert_eq!(e, 3.5);
    assert_eq!(c, 35.0);
    let (e, _) = ridge_line(vec![0.2, 0.5, 0.8], vec![0.0; 3], vec![1.0; 3], vec![0.0; 3]).near_midpoint();
    assert!(e.is_nan());
}

/// A structured triangulation of the square |u|, |v| ≤ ½ with n × n cells, each cut along a
/// diagonal, and the per-triangle material areas.
fn square_grid(n: usize) -> (ridgesim::mesh::Mesh, Vec<f64>) {
    let node = |i: usize, j: usize| i * (n + 1) + j;
    let material: Vec<[f64; 2]> =
        (0..=n).flat_map(|i| (0..=n).map(move |j| [i as f64 / n as f64 - 0.5, j as f64 / n as f64 - 0.5])).collect();
    let mut triangles = Vec::new();
    for i in 0..n {
        for j in 0..n {
            triangles.push([node(i, j), node(i + 1, j), node(i + 1, j + 1)]);
            triangles.push([node(i, j), node(i + 1, j + 1), node(i, j + 1)]);
        }
    }
    let area = vec![0.5 / (n * n) as f64; triangles.len()];
    (ridgesim::mesh::Mesh { material, triangles }, area)
}

/// Per-triangle curvature (C_uu, C_uv, C_vv) from a function of the centroid.
fn curvature_field(mesh: &ridgesim::mesh::Mesh, f: impl Fn(f64, f64) -> [f64; 3]) -> Vec<[f64; 3]> {
    mesh.triangles
        .iter()
        .map(|t| {
            let c = |k: usize| t.iter().map(|&n| mesh.material[n][k]).sum::<f64>() / 3.0;
            f(c(0), c(1))
        })
        .collect()
}

#[test]
fn new_ridges_are_the_patches_where_the_longitudinal_curvature_changed() {
    let (mesh, area) = square_grid(100);
    // Before: a ridge along v = 0 (large C_vv) and a smooth C_uu everywhere.
    let before = curvature_field(&mesh, |u, v| [0.3 * u, 0.0, -10.0 * (-(v * v) / 0.002).exp()]);
    // After: two bands of C_uu across the ridge at u = −0.2 (|v| < 0.1) and u = 0.3 (|v| < 0.05,
    // weaker), the ridge flattened (C_vv halved: not a new ridge), and a spike in the core of
    // vertex B (left out).
    let after = curvature_field(&mesh, |u, v| {
        let mut c = 0.3 * u;
        if (u + 0.2).abs() < 0.02 && v.abs() < 0.1 {
            c += 8.0;
        }
        if (u - 0.3).abs() < 0.015 && v.abs() < 0.05 {
            c -= 6.0;
        }
        if (u - 0.5).hypot(v) < 0.03 {
            c += 50.0;
        }
        [c, 0.0, -5.0 * (-(v * v) / 0.002).exp()]
    });
    let found = ridgesim::observe::new_ridges(&mesh, &area, &before, &after, -10.0);
    assert_eq!(found.threshold_curvature, 5.0);
    assert_eq!(found.count, 2, "{found:?}");
    let (a, b) = (&found.ridges[0], &found.ridges[1]);
    // The strongest first; positions from the nearer vertex; lengths across the ridge from the
    // nodes of the patch (the band's centroids span |v| < 0.1, its nodes one cell more).
    assert_eq!((a.peak_curvature, b.peak_curvature), (8.0, 6.0));
    assert!((a.position - 0.3).abs() < 0.01 && (b.position - 0.2).abs() < 0.01, "{a:?} {b:?}");
    assert!((a.length - 0.2).abs() <= 0.021 && (b.length - 0.1).abs() <= 0.021, "{} {}", a.length, b.length);
    assert!(a.extent_along < 0.06 && b.extent_along < 0.05);
    assert!((a.area - 0.04 * 0.2).abs() < 0.25 * 0.008, "area {}", a.area);
    assert_eq!(found.weak_patches, 0);
    // Labels: each ridge's triangles carry its 1-based rank, every other triangle 0.
    assert_eq!(found.labels.len(), mesh.triangles.len());
    for (k, r) in found.ridges.iter().enumerate() {
        assert_eq!(found.labels.iter().filter(|&&l| l as usize == k + 1).count(), r.triangles);
    }
    assert_eq!(found.labels.iter().filter(|&&l| l == 0).count(), mesh.triangles.len() - a.triangles - b.triangles);
    // A patch above the threshold but below half the strongest one's peak is a ripple, not a
    // new ridge.
    let rippled = curvature_field(&mesh, |u, v| {
        let mut c = 0.3 * u;
        if (u + 0.2).abs() < 0.02 && v.abs() < 0.1 {
            c += 16.0;
        }
        if (u - 0.3).abs() < 0.015 && v.abs() < 0.05 {
            c -= 6.0;
        }
        [c, 0.0, 0.0]
    });
    let found = ridgesim::observe::new_ridges(&mesh, &area, &before, &rippled, -10.0);
    assert_eq!((found.count, found.weak_patches), (1, 1), "{found:?}");
    assert_eq!(found.ridges[0].peak_curvature, 16.0);
    // Nothing changed: no new ridge.
    assert_eq!(ridgesim::observe::new_ridges(&mesh, &area, &before, &before, -10.0).count, 0);
    // Below half the reference curvature a band is not a new ridge.
    assert_eq!(ridgesim::observe::new_ridges(&mesh, &area, &before, &after, -20.0).count, 0);
}

#[test]
fn longitudinal_radius_is_one_over_the_mean_curvature_of_the_middle_half() {
    // C_ss = 0.1 over the middle half (radius 10), wild values outside it and on the two
    // midpoint segments (the dimple), which must not count.
    let s = midpoints(0.0, 1.0, 40);
    let mid = s.len() / 2;
    let c: Vec<f64> = s
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            if i + 1 == mid || i == mid {
                50.0
            } else if (x - 0.5).abs() < 0.25 {
                -0.1
            } else {
                7.0
            }
        })
        .collect();
    let n = s.len();
    let p = ridge_line(s, vec![0.0; n], vec![-1.0; n], c);
    assert!((p.longitudinal_radius() - 10.0).abs() < 1e-12, "{}", p.longitudinal_radius());
    // A straight ridge line has an infinite radius; no segments, none at all.
    let straight = ridge_line(midpoints(0.0, 1.0, 8), vec![0.0; 8], vec![-1.0; 8], vec![0.0; 8]);
    assert!(straight.longitudinal_radius().is_infinite());
    assert!(ridge_line(vec![], vec![], vec![], vec![]).longitudinal_radius().is_nan());
}

/// Per-triangle "energies" equal to the material area: the energy within r of the vertices is
/// then the area of the domain within r of them, known exactly.
fn unit_density(mesh: &ridgesim::mesh::Mesh) -> Vec<[f64; 2]> {
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| mesh.material[i]);
            [0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])).abs(), 0.0]
        })
        .collect()
}

#[test]
fn energy_within_the_vertex_cores_of_a_unit_density_is_the_area_of_the_cores() {
    use ridgesim::geometry::Flanks;
    use ridgesim::mesh::MeshSpec;
    use ridgesim::observe::energy_within;
    // Short flanks: the domain |u| + |v| ≤ ½ meets each vertex in a right angle, so the cores are
    // two quarter discs, πr²/2 in all. Long flanks (corner at v = ±1): each vertex's wedge has
    // half-angle atan(2), so the cores are 2·atan(2)·r² in all.
    for (flanks, total_area, wedge) in [(Flanks::Short, 0.5, std::f64::consts::FRAC_PI_4), (Flanks::Long, 1.0, 2f64.atan())] {
        let rm = MeshSpec {
            lambda: 1e-3,
            nu: 1.0 / 3.0,
            flanks,
            resolution: 3,
            vertex_floor: ridgesim::mesh::DEFAULT_VERTEX_FLOOR,
            ridge_cells: None,
        }
        .build()
        .unwrap();
        let density = unit_density(&rm.mesh);
        let centres = rm.vertex_nodes.map(|i| rm.mesh.material[i]);
        assert_eq!(centres, [[-0.5, 0.0], [0.5, 0.0]]);
        let all = energy_within(&rm.mesh, &density, &centres, 10.0);
        assert!((all[0] - total_area).abs() < 1e-12 && all[1] == 0.0, "{flanks:?}: whole domain {all:?}");
        assert_eq!(energy_within(&rm.mesh, &density, &centres, 0.0), [0.0, 0.0]);
        let from_vertex = |p: [f64; 2]| (p[0].abs() - 0.5).hypot(p[1]);
        for r in ridgesim::observe::VERTEX_CORE_RADII {
            let exact = 2.0 * wedge * r * r;
            let got = energy_within(&rm.mesh, &density, &centres, r)[0];
            // Triangles are assigned by centroid, so only the triangles the circle cuts (a node
            // on either side) can be misassigned: their area bounds the error. The cut ones are
            // the mesh spacing wide: the bound is loose (up to half the core at r = 0.02 on this
            // mesh), the error itself under 5% (2 … 4.5% measured at r ≤ 0.05, < 1% beyond).
            let cut: f64 = rm
                .mesh
                .triangles
                .iter()
                .zip(&density)
                .filter(|(t, _)| {
                    let d = t.map(|i| from_vertex(rm.mesh.material[i]));
                    d.iter().any(|&x| x < r) && d.iter().any(|&x| x >= r)
                })
                .map(|(_, a)| a[0])
                .sum();
            assert!((got / exact - 1.0).abs() < 0.05, "{flanks:?}, r = {r}: {got} vs {exact}");
            assert!((got - exact).abs() <= cut, "{flanks:?}, r = {r}: {got} vs {exact}, more than the cut triangles' {cut}");
        }
        // One vertex alone holds half (the mesh is mirror symmetric about u = 0).
        let one = energy_within(&rm.mesh, &density, &centres[..1], 0.1)[0];
        let both = energy_within(&rm.mesh, &density, &centres, 0.1)[0];
        assert!((2.0 * one / both - 1.0).abs() < 1e-12, "{one} vs {both}");
    }
}

#[test]
fn the_vertex_core_split_of_a_relaxed_ridge_adds_up_to_its_energy() {
    use ridgesim::config::RidgeConfig;
    use ridgesim::observe::{VERTEX_CORE_RADII, vertex_core_energies};
    let ridge = RidgeConfig { lambda: 2e-3, resolution: 1, ..Default::default() }.build().unwrap();
    let m = ridgesim::solve::relax::Relaxation::default().run(&ridge).unwrap();
    let split = vertex_core_energies(&ridge, &m.q);
    let elastic = m.energies.bending + m.energies.stretching;
    let mut last = 0.0;
    for (c, r) in split.iter().zip(VERTEX_CORE_RADII) {
        assert_eq!(c.radius, r);
        assert!((c.energy - c.bending - c.stretching).abs() <= 1e-14 * elastic);
        assert!(c.bending > 0.0 && c.stretching > 0.0 && c.energy > last, "{c:?}");
        let f = c.fraction.unwrap();
        assert!((f - c.energy / elastic).abs() < 1e-9 && f < 1.0, "{c:?}");
        last = c.energy;
    }
    // The cores of a resting ridge are where its energy concentrates: within 0.05 X of the
    // vertices (2% of the area) lie far more than 2% of the energy (about half, docs/fidelity.md row 5).
    assert!(split[1].fraction.unwrap() > 0.3, "{:?}", split[1]);
    // The summary carries the same split.
    let s = ridgesim::experiment::relax::RelaxSummary::new(&ridge, &m, &Default::default());
    assert_eq!(s.vertex_core, Some(split));
}

#[test]
fn the_ratio_peak_position_is_measured_from_the_nearer_vertex() {
    // |ε|/(hC) = strain/curvature with h = 1: a bump at s = 0.7425 (a sample point), a bigger
    // one in the vertex core (s < 0.1, ignored) and one on the midpoint segments (ignored).
    let s = midpoints(0.0, 1.0, 200);
    let strain: Vec<f64> = s
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            let bump = 0.8 * (-(x - 0.7425f64).powi(2) / (2.0 * 0.02f64.powi(2))).exp();
            let core = if x < 0.05 { 5.0 } else { 0.0 };
            let mid = if i == 99 || i == 100 { 3.0 } else { 0.0 };
            -(0.1 + bump + core + mid)
        })
        .collect();
    let p = ridge_line(s.clone(), strain, vec![-1.0; 200], vec![0.0; 200]);
    assert!((p.max_ratio() - 0.9).abs() < 1e-12, "{}", p.max_ratio());
    assert!((p.max_ratio_position() - (1.0 - 0.7425)).abs() < 1e-12, "{}", p.max_ratio_position());
    assert!(ridge_line(vec![], vec![], vec![], vec![]).max_ratio_position().is_nan());
}

/// The resolved-ridge mesh (no midpoint node, docs/model.md §3): the profiles of a relaxed ridge
/// are mirror symmetric and complete (the bisector segment across the ridge line, which no edge
/// joins, is measured), the middle segment of the ridge line is observed like any other, and the
/// bisector has no midpoint dimple (the default mesh's has one). At resolution 1 the default
/// mesh is coarse along the ridge: the resting energy on the resolved ridge is 2.5% lower.
#[test]
fn the_profiles_of_the_resolved_ridge_are_symmetric_and_miss_no_segment() {
    use ridgesim::config::RidgeConfig;
    let base = RidgeConfig { lambda: 2e-3, resolution: 1, ..Default::default() };
    let ridge = RidgeConfig { ridge_cells: Some(4), ..base }.build().unwrap();
    assert!(!ridge.mesh.has_midpoint_node());
    let m = ridgesim::solve::relax::Relaxation::default().run(&ridge).unwrap();
    let p = ridgesim::observe::ridge_profile(&ridge, &m.q);
    assert!(!p.midpoint_node);
    let n = p.s.len();
    assert_eq!(n % 2, 1, "an odd number of ridge-line segments: the middle one straddles the midpoint");
    for i in 0..n {
        let j = n - 1 - i;
        assert!((p.s[i] + p.s[j] - 1.0).abs() < 1e-12);
        for (a, b) in [(p.strain[i], p.strain[j]), (p.curvature[i], p.curvature[j])] {
            assert!(a.is_finite() && (a - b).abs() <= 1e-6 * b.abs().max(1e-3), "segment {i}: {a} vs {b}");
        }
    }
    // The bisector: one value per pair of consecutive bisector nodes, the middle one at v = 0
    // and the largest |C_⊥| (the ridge), from the triangles between the two nodes.
    let k = p.bisector_curvature.len();
    assert_eq!(k % 2, 1);
    assert_eq!(p.bisector_v[k / 2], 0.0);
    // Inside the band every node has six triangles, on the bisector too: |C_⊥| peaks on the
    // ridge line and falls off smoothly (no dimple), where the default mesh's four-triangle
    // midpoint node dips to 0.43 of the peak.
    let peak = p.bisector_curvature.iter().map(|c| c.abs()).fold(0.0, f64::max);
    assert_eq!(p.bisector_curvature[k / 2].abs(), peak, "{:?}", &p.bisector_curvature[k / 2 - 3..k / 2 + 4]);
    for i in k / 2..k / 2 + 3 {
        assert!(p.bisector_curvature[i + 1].abs() < p.bisector_curvature[i].abs(), "{:?}", &p.bisector_curvature[k / 2..k / 2 + 4]);
    }
    let line_mid = p.curvature[n / 2].abs();
    assert!((p.bisector_curvature[k / 2].abs() / line_mid - 1.0).abs() < 0.01, "bisector {peak} vs ridge line {line_mid} at the midpoint");
    let default_ridge = base.build().unwrap();
    let d = ridgesim::observe::ridge_profile(&default_ridge, &ridgesim::solve::relax::Relaxation::default().run(&default_ridge).unwrap().q);
    let dc = &d.bisector_curvature;
    let default_dip = dc[dc.len() / 2].abs() / dc.iter().map(|c| c.abs()).fold(0.0, f64::max);
    assert!(default_dip < 0.6, "the default mesh's midpoint dimple: {default_dip}");
    assert!(p.ridge_width().is_finite() && p.ridge_width() > 0.0);
    // Nothing is left out at the midpoint: the mean near it is the middle segment's own.
    let (e, c) = p.near_midpoint();
    assert_eq!((e, c), (p.strain[n / 2], p.curvature[n / 2].abs()));
    assert!(p.observed_ratio().iter().any(|&(s, _)| s == p.s[n / 2]));
    let default = ridgesim::solve::relax::Relaxation::default().run(&base.build().unwrap()).unwrap();
    let (e1, e0) = (m.energies.bending + m.energies.stretching, default.energies.bending + default.energies.stretching);
    assert!(e1 < e0 && e1 / e0 > 0.96, "resting energy {e1} on the resolved ridge, {e0} on the default mesh");
}

#[test]
fn gauss_bonnet_approaches_its_fixed_value_as_the_vertices_are_refined() {
    use ridgesim::config::RidgeConfig;
    // Edges on mirror planes are geodesics: ∫K dA = 2 arcsin(sin²α) whatever the state (π/3 at
    // the cube edge). The discrete ∫det C dA misses the part the vertex cores do not resolve, so it
    // must rise towards that value as the finest spacing at the vertices shrinks — and the
    // missing part lives at the vertices: nearly all of ∫det C lies within 0.05 X of them.
    let mut last = 0.0;
    for floor in [1.0, 0.4, 0.25] {
        let ridge = RidgeConfig { lambda: 1e-3, resolution: 1, vertex_floor: floor, ..Default::default() }.build().unwrap();
        let m = ridgesim::solve::relax::Relaxation::default().run(&ridge).unwrap();
        let g = ridgesim::observe::gauss_bonnet(&ridge, &m.q);
        assert!((g.expected - std::f64::consts::PI / 3.0).abs() < 1e-15, "{g:?}");
        assert!((g.ratio - g.integral / g.expected).abs() < 1e-15);
        assert!(g.ratio > last && g.ratio < 1.0, "floor {floor}: {g:?} after {last}");
        assert!((g.within_cores - g.integral).abs() < 0.05 * g.expected, "floor {floor}: {g:?}");
        // The summary carries it.
        let s = ridgesim::experiment::relax::RelaxSummary::new(&ridge, &m, &Default::default());
        assert_eq!(s.gauss_bonnet, Some(g));
        last = g.ratio;
    }
    assert!(last > 0.6, "{last}");
    // At 126°, α = 27°: 2 arcsin(sin² 27°).
    let ridge = RidgeConfig { lambda: 1e-3, resolution: 1, dihedral_deg: 126.0, ..Default::default() }.build().unwrap();
    let m = ridgesim::solve::relax::Relaxation::default().run(&ridge).unwrap();
    let g = ridgesim::observe::gauss_bonnet(&ridge, &m.q);
    let alpha = 27f64.to_radians();
    assert!((g.expected - 2.0 * (alpha.sin() * alpha.sin()).asin()).abs() < 1e-12 && g.ratio > 0.6 && g.ratio < 1.0, "{g:?}");
}
