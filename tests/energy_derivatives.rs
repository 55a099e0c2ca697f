//! Every energy term's gradient and Hessian against centred finite differences (issue 2),
//! on small ridge meshes, including triangles on sheet edges and at corners.

mod common;
use common::*;
use ridgesim::energy::{HessianKind, Model, Reference, TipLoad};
use ridgesim::geometry::{Flanks, RidgeGeometry};

/// A generic, non-symmetric configuration near the sharp fold.
fn perturbed(model: &Model, amplitude: f64, seed: u64) -> Vec<f64> {
    let mut rng = Rng(seed);
    (0..model.n_dofs()).map(|_| amplitude * rng.uniform()).collect()
}

/// Dofs to probe: those of both vertices, a far corner, an edge node, interior nodes.
fn probe_dofs(model: &Model) -> Vec<usize> {
    let s = &model.sheet();
    let mut nodes = vec![];
    for (i, planes) in s.node_planes.iter().enumerate() {
        if planes.len() == 2 && nodes.iter().filter(|&&n: &&usize| s.node_planes[n].len() == 2).count() < 4 {
            nodes.push(i);
        }
    }
    let edge = s.node_planes.iter().position(|p| p.len() == 1).unwrap();
    nodes.push(edge);
    nodes.push(s.n_nodes() / 2);
    nodes.push(s.n_nodes() / 3);
    let mut dofs = vec![];
    for n in nodes {
        for c in 0..s.dof_count[n] as usize {
            dofs.push(s.dof_offset[n] + c);
        }
    }
    dofs
}

fn check_gradient(model: &Model, q: &[f64], what: &str) {
    let mut g = vec![0.0; model.n_dofs()];
    model.energy_gradient(q, &mut g);
    let gscale = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let h = 1e-6;
    for i in probe_dofs(model) {
        let mut qp = q.to_vec();
        qp[i] += h;
        let ep = model.energies(&qp).total;
        qp[i] -= 2.0 * h;
        let em = model.energies(&qp).total;
        let fd = (ep - em) / (2.0 * h);
        let err = (fd - g[i]).abs();
        assert!(err <= 1e-6 * gscale + 1e-7 * g[i].abs().max(1.0), "{what}: dof {i}: analytic {} fd {fd}", g[i]);
    }
}

fn check_hessian(model: &Model, q: &[f64], kind: HessianKind, what: &str) {
    let hm = model.hessian(q, kind).to_dense();
    let n = model.n_dofs();
    let h = 1e-6;
    let mut g0 = vec![0.0; n];
    let mut g1 = vec![0.0; n];
    let hscale = (0..n).map(|i| hm[(i, i)].abs()).fold(0.0, f64::max);
    for j in probe_dofs(model) {
        let mut qp = q.to_vec();
        qp[j] += h;
        model.energy_gradient(&qp, &mut g1);
        qp[j] -= 2.0 * h;
        model.energy_gradient(&qp, &mut g0);
        for i in 0..n {
            let fd = (g1[i] - g0[i]) / (2.0 * h);
            let err = (fd - hm[(i, j)]).abs();
            assert!(err <= 2e-5 * hscale, "{what}: H[{i},{j}] analytic {} fd {fd} (scale {hscale})", hm[(i, j)]);
            // Symmetry of the assembled matrix.
            assert!((hm[(i, j)] - hm[(j, i)]).abs() <= 1e-12 * hscale);
        }
    }
}

#[test]
fn stretching_and_bending_derivatives_match_finite_differences() {
    for (dihedral, flanks) in [(90.0, Flanks::Short), (108.0, Flanks::Long), (126.0, Flanks::Short)] {
        let model = ridge_model(1e-2, dihedral, flanks, 1);
        let q = perturbed(&model, 2e-3, 7);
        let what = format!("{dihedral}° {flanks:?}");
        check_gradient(&model, &q, &what);
        check_hessian(&model, &q, HessianKind::Exact, &what);
    }
}

/// Bending-dominated: a thick material (Yh = 1/λ² small) on the same mesh, so that errors in the
/// bending Hessian are not hidden under the stretching scale.
#[test]
fn bending_dominated_derivatives_match_finite_differences() {
    for (dihedral, flanks) in [(90.0, Flanks::Short), (126.0, Flanks::Long)] {
        let mut model = ridge_model(1e-2, dihedral, flanks, 1);
        model.material.lambda = 30.0;
        let q = perturbed(&model, 2e-2, 17);
        let what = format!("bending-dominated {dihedral}°");
        check_gradient(&model, &q, &what);
        check_hessian(&model, &q, HessianKind::Exact, &what);
    }
}

#[test]
fn bending_derivatives_with_nonzero_bending_poisson_ratio() {
    let mut model = ridge_model(1e-2, 90.0, Flanks::Short, 1);
    model.material.nu_b = 0.3;
    model.material.lambda = 30.0;
    let q = perturbed(&model, 2e-3, 11);
    check_gradient(&model, &q, "nu_b = 0.3");
    check_hessian(&model, &q, HessianKind::Exact, "nu_b = 0.3");
}

#[test]
fn tip_potential_derivatives_match_finite_differences() {
    let mut model = ridge_model(1e-2, 90.0, Flanks::Short, 1);
    let g = RidgeGeometry::new(90.0, Flanks::Short).unwrap();
    // Move the vertices off the centres so the potential is finite, then load.
    let mut q = perturbed(&model, 1e-3, 3);
    for side in 0..2 {
        let v = if side == 0 { -1 } else { 1 };
        let node = model.sheet().mesh.material.iter().position(|p| p[0] == 0.5 * v as f64 && p[1] == 0.0).unwrap();
        q[model.sheet().dof_offset[node]] += 0.02;
    }
    model.load = Some(TipLoad { strength: 1e-12, centres: [g.vertex_line(-1).0, g.vertex_line(1).0] });
    let e = model.energies(&q);
    assert!(e.potential > 0.0 && e.potential.is_finite());
    check_gradient(&model, &q, "tip");
    check_hessian(&model, &q, HessianKind::Exact, "tip");
}

#[test]
fn shell_reference_derivatives_and_zero_rest_energy() {
    let mut model = ridge_model(1e-2, 90.0, Flanks::Short, 1);
    let q_ref = perturbed(&model, 5e-3, 5);
    let x_ref = model.sheet().positions(&q_ref);
    model.reference = Some(Reference::from_configuration(model.sheet(), &x_ref));
    let e = model.energies(&q_ref);
    assert!(e.total.abs() < 1e-20, "reference state has energy {e:?}");
    let mut g = vec![0.0; model.n_dofs()];
    model.energy_gradient(&q_ref, &mut g);
    assert!(g.iter().all(|v| v.abs() < 1e-9));
    let q = perturbed(&model, 2e-3, 9);
    check_gradient(&model, &q, "shell");
    check_hessian(&model, &q, HessianKind::Exact, "shell");
}

#[test]
fn projected_hessian_is_positive_semidefinite() {
    let model = ridge_model(1e-2, 90.0, Flanks::Short, 1);
    let q = perturbed(&model, 5e-3, 13);
    let h = model.hessian(&q, HessianKind::Projected).to_dense();
    let ev = h.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
    let max = ev.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(ev.iter().all(|&v| v > -1e-10 * max), "min eigenvalue {}", ev[0]);
}
