//! Energies against cases with a known answer (issue 2).

mod common;
use common::*;
use ridgesim::energy::{Material, Model};
use ridgesim::geometry::Flanks;
use ridgesim::mesh::Mesh;
use ridgesim::sheet::{Opposite, Sheet};
use ridgesim::vec3::Vec3;

/// A free (unmirrored) patch: the ridge mesh's material domain, positions from `embed`.
fn free_patch(embed: &dyn Fn([f64; 2]) -> Vec3) -> Sheet {
    let rm = ridgesim::mesh::MeshSpec {
        lambda: 1e-2,
        nu: 1.0 / 3.0,
        flanks: Flanks::Short,
        resolution: 2,
        vertex_floor: ridgesim::mesh::DEFAULT_VERTEX_FLOOR,
        ridge_cells: None,
    }
    .build()
    .unwrap();
    let start = rm.mesh.material.iter().map(|&p| embed(p)).collect();
    Sheet::new(rm.mesh.clone(), start, vec![], &|_, _| None).unwrap()
}

fn model(sheet: Sheet) -> Model {
    Model::new(sheet, Material::new(1e-2, 1.0 / 3.0, 0.0).unwrap())
}

fn rotation(axis: Vec3, angle: f64) -> [[f64; 3]; 3] {
    let a = ridgesim::vec3::normalize(axis);
    let (s, c) = angle.sin_cos();
    let k = ridgesim::vec3::skew(a);
    let kk = ridgesim::vec3::mat_mul(&k, &k);
    let mut r = ridgesim::vec3::IDENTITY;
    ridgesim::vec3::mat_axpy(&mut r, s, &k);
    ridgesim::vec3::mat_axpy(&mut r, 1.0 - c, &kk);
    r
}

#[test]
fn energy_is_invariant_under_rigid_motions() {
    let surface = |p: [f64; 2]| [1.01 * p[0], 0.99 * p[1], 0.3 * p[0] * p[0] - 0.2 * p[0] * p[1] + 0.1 * p[1] * p[1]];
    let m0 = model(free_patch(&surface));
    let e0 = m0.energies(&vec![0.0; m0.n_dofs()]);
    assert!(e0.bending > 0.01 && e0.stretching > 0.1);
    let r = rotation([0.3, -1.0, 0.7], 1.1);
    let moved = |p: [f64; 2]| {
        let x = ridgesim::vec3::mat_vec(&r, surface(p));
        [x[0] + 3.0, x[1] - 1.0, x[2] + 0.5]
    };
    let m1 = model(free_patch(&moved));
    let e1 = m1.energies(&vec![0.0; m1.n_dofs()]);
    assert!((e1.bending - e0.bending).abs() < 1e-9 * e0.bending, "{e0:?} vs {e1:?}");
    assert!((e1.stretching - e0.stretching).abs() < 1e-9 * e0.stretching);
}

#[test]
fn isometries_cost_no_stretching() {
    // A rotated flat sheet.
    let r = rotation([1.0, 2.0, 3.0], 0.7);
    let m = model(free_patch(&|p| ridgesim::vec3::mat_vec(&r, [p[0], p[1], 0.0])));
    let e = m.energies(&vec![0.0; m.n_dofs()]);
    assert!(e.stretching < 1e-20 && e.bending < 1e-20, "{e:?}");
    // The sharp fold: the ridge sheet folded along the mesh line v = 0.
    for dihedral in [90.0, 126.0] {
        let m = ridge_model(1e-3, dihedral, Flanks::Short, 1);
        let e = m.energies(&vec![0.0; m.n_dofs()]);
        assert!(e.stretching < 1e-16, "{e:?}");
        assert!(e.bending > 1.0, "the fold is bent: {e:?}");
    }
}

#[test]
fn uniform_stretch_has_the_analytic_energy() {
    let nu = 1.0 / 3.0;
    let young = 1e4;
    let area = 0.5;
    for (su, sv) in [(1.01, 1.0), (1.0, 0.98), (1.02, 1.02), (1.03, 0.99)] {
        let m = model(free_patch(&|p| [su * p[0], sv * p[1], 0.0]));
        let e = m.energies(&vec![0.0; m.n_dofs()]);
        let (e1, e2) = (0.5 * (su * su - 1.0), 0.5 * (sv * sv - 1.0));
        let expect = area * young / (2.0 * (1.0 - nu * nu)) * ((1.0 - nu) * (e1 * e1 + e2 * e2) + nu * (e1 + e2) * (e1 + e2));
        assert!((e.stretching - expect).abs() < 1e-10 * expect, "({su}, {sv}): {} vs {expect}", e.stretching);
        assert!(e.bending < 1e-20);
    }
}

#[test]
fn curvature_fit_recovers_a_quadratic_surface() {
    let (a, b, c) = (0.08, -0.05, 0.12);
    let m = model(free_patch(&|p| [p[0], p[1], 0.5 * (a * p[0] * p[0] + 2.0 * b * p[0] * p[1] + c * p[1] * p[1])]));
    let fields = m.triangle_fields(&vec![0.0; m.n_dofs()]);
    let mut checked = 0;
    for (t, bend) in m.sheet().bend.iter().enumerate() {
        if bend.opposite.iter().any(|o| matches!(o, Opposite::Free)) {
            continue;
        }
        let k = fields.curvature[t];
        // Leading order: errors O(slope²) ≈ 1e-3 relative here.
        for (got, want) in [(k[0], a), (k[1], b), (k[2], c)] {
            assert!((got - want).abs() < 0.02 * 0.12, "triangle {t}: {k:?} vs ({a}, {b}, {c})");
        }
        checked += 1;
    }
    assert!(checked > 100);
}

#[test]
fn cylinder_has_curvature_one_over_radius() {
    let radius = 2.0;
    let m = model(free_patch(&|p| [radius * (p[0] / radius).sin(), p[1], radius * (1.0 - (p[0] / radius).cos())]));
    let fields = m.triangle_fields(&vec![0.0; m.n_dofs()]);
    for (t, bend) in m.sheet().bend.iter().enumerate() {
        if bend.opposite.iter().all(|o| !matches!(o, Opposite::Free)) {
            let k = fields.curvature[t];
            assert!((k[0].abs() - 1.0 / radius).abs() < 2e-3, "{k:?}");
            assert!(k[1].abs() < 2e-3 && k[2].abs() < 2e-3);
            // Energy density ½κ C₁₁² (ν_b = 0).
            assert!((fields.bending_density[t] - 0.5 / (radius * radius)).abs() < 0.01 * 0.5 / (radius * radius));
        }
    }
}

#[test]
fn flat_sheet_has_no_bending_energy() {
    let m = model(free_patch(&|p| [p[0], p[1], 0.0]));
    let e = m.energies(&vec![0.0; m.n_dofs()]);
    assert_eq!(e.bending, 0.0);
    let mut g = vec![0.0; m.n_dofs()];
    m.energy_gradient(&vec![0.0; m.n_dofs()], &mut g);
    assert!(g.iter().all(|v| v.abs() < 1e-12));
}

#[test]
fn mirror_plane_constraints_hold_for_any_reduced_coordinates() {
    for (dihedral, flanks) in [(90.0, Flanks::Short), (108.0, Flanks::Long), (126.0, Flanks::Short), (60.0, Flanks::Long)] {
        let sheet = ridge_sheet(1e-3, dihedral, flanks, 1);
        let mut rng = Rng(42);
        let q: Vec<f64> = (0..sheet.n_dofs).map(|_| 0.3 * rng.uniform()).collect();
        let x = sheet.positions(&q);
        let mut constrained = 0;
        for (i, planes) in sheet.node_planes.iter().enumerate() {
            for &p in planes {
                assert!(sheet.planes[p].signed_distance(x[i]).abs() < 1e-14);
                constrained += 1;
            }
            let expected_dofs = 3 - planes.len() as u8;
            assert_eq!(sheet.dof_count[i], expected_dofs);
        }
        assert!(constrained > 20);
        // Exactly four nodes sit on two planes (vertices A, B and corners C±), and the
        // reduce/positions round trip is exact.
        assert_eq!(sheet.node_planes.iter().filter(|p| p.len() == 2).count(), 4);
        let q2 = sheet.reduce(&x);
        assert!(q.iter().zip(&q2).all(|(a, b)| (a - b).abs() < 1e-14));
    }
}

#[test]
fn user_mesh_with_a_bad_triangle_is_rejected() {
    let mesh = Mesh { material: vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]], triangles: vec![[0, 1, 2], [1, 2, 3]] };
    let start = vec![[0.0; 3]; 4];
    assert!(Sheet::new(mesh, start, vec![], &|_, _| None).is_err());
}
