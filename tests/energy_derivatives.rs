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

/// The mixed Newton tangent (docs/model.md §5) built from the iterate's own stresses is the
/// Hessian itself, bit for bit, in both kinds; and it is affine in the stresses given.
#[test]
fn the_mixed_tangent_with_the_iterates_own_stress_is_the_hessian() {
    let model = ridge_model(1e-2, 108.0, Flanks::Short, 1);
    let q = perturbed(&model, 5e-3, 21);
    let n = model.n_dofs();
    let nnz = model.pattern().nnz();
    let own = model.stresses(&q);
    for kind in [HessianKind::Exact, HessianKind::Projected] {
        let (mut g0, mut g1) = (vec![0.0; n], vec![0.0; n]);
        let (mut h0, mut h1) = (vec![0.0; nnz], vec![0.0; nnz]);
        let e0 = model.energy_gradient_hessian(&q, &mut g0, &mut h0, kind);
        let e1 = model.energy_gradient_hessian_mixed(&q, &mut g1, &mut h1, kind, &own);
        assert_eq!(e0, e1);
        assert_eq!(g0, g1);
        assert_eq!(h0, h1, "{kind:?}");
    }
    // Exact kind: H(σ) is affine in σ (only the geometric term sees it), and the energy and
    // gradient do not depend on it at all.
    let mut rng = Rng(5);
    let other: Vec<[[f64; 2]; 2]> = own
        .iter()
        .map(|s| {
            let b = rng.uniform() * s[0][1];
            [[-2.0 * s[0][0] + rng.uniform(), b], [b, 3.0 * s[1][1]]]
        })
        .collect();
    let mid: Vec<[[f64; 2]; 2]> = own.iter().zip(&other).map(|(a, b)| [0, 1].map(|i| [0, 1].map(|j| 0.5 * (a[i][j] + b[i][j])))).collect();
    let hess = |s: &[[[f64; 2]; 2]]| {
        let (mut g, mut h) = (vec![0.0; n], vec![0.0; nnz]);
        model.energy_gradient_hessian_mixed(&q, &mut g, &mut h, HessianKind::Exact, s);
        (g, h)
    };
    let ((ga, ha), (gb, hb), (gm, hm)) = (hess(&own), hess(&other), hess(&mid));
    assert_eq!(ga, gb);
    assert_eq!(ga, gm);
    let scale = ha.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let worst = (0..nnz).map(|k| (ha[k] + hb[k] - 2.0 * hm[k]).abs()).fold(0.0, f64::max);
    assert!(worst <= 1e-12 * scale, "not affine in the stress: {worst:e} (scale {scale:e})");
    assert!(ha.iter().zip(&hb).any(|(a, b)| (a - b).abs() > 1e-6 * scale), "the given stress was ignored");
    // Projected kind with compressive stresses: still positive semi-definite.
    let compressive: Vec<[[f64; 2]; 2]> = own.iter().map(|s| [[-s[0][0].abs() - 1.0, 0.3], [0.3, s[1][1]]]).collect();
    let (mut g, mut h) = (vec![0.0; n], vec![0.0; nnz]);
    model.energy_gradient_hessian_mixed(&q, &mut g, &mut h, HessianKind::Projected, &compressive);
    let ev = model.pattern().matrix(h).to_dense().self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
    let max = ev.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(ev.iter().all(|&v| v > -1e-10 * max), "min eigenvalue {}", ev[0]);
}

/// The mixed Newton's stress update is the stress of the strain linearised along the step: it
/// agrees with the stress at q + t·d to O(t²), and is the stress at q for t = 0.
#[test]
fn the_linearised_stress_is_first_order_accurate() {
    let model = ridge_model(1e-2, 90.0, Flanks::Long, 1);
    let q = perturbed(&model, 5e-3, 31);
    let d = perturbed(&model, 1.0, 37);
    let s0 = model.stresses(&q);
    assert_eq!(model.linearized_stresses(&q, &vec![0.0; model.n_dofs()]), s0);
    let error = |t: f64| {
        let step: Vec<f64> = d.iter().map(|x| t * x).collect();
        let moved: Vec<f64> = q.iter().zip(&step).map(|(a, b)| a + b).collect();
        let exact = model.stresses(&moved);
        let lin = model.linearized_stresses(&q, &step);
        let mut worst = 0.0f64;
        let mut change = 0.0f64;
        for t in 0..exact.len() {
            for i in 0..2 {
                for j in 0..2 {
                    worst = worst.max((exact[t][i][j] - lin[t][i][j]).abs());
                    change = change.max((exact[t][i][j] - s0[t][i][j]).abs());
                }
            }
        }
        (worst, change)
    };
    let (e1, c1) = error(1e-5);
    let (e2, _) = error(5e-6);
    assert!(c1 > 100.0 * e1, "the linearisation misses the first-order change: error {e1:e}, change {c1:e}");
    let ratio = e1 / e2;
    assert!((3.5..4.5).contains(&ratio), "error not O(t²): ratio {ratio}");
}
