//! The certified minimiser (issue 3): converges, certifies, and reports failures honestly.

mod common;
use common::*;
use ridgesim::energy::HessianKind;
use ridgesim::geometry::Flanks;
use ridgesim::solve::ldlt::SparseLdlt;
use ridgesim::solve::{MinimizeError, SolveSettings, StopReason, newton};

#[test]
fn newton_finds_a_certified_minimum_from_the_sharp_fold() {
    for (dihedral, flanks) in [(90.0, Flanks::Short), (126.0, Flanks::Long)] {
        let model = ridge_model(1e-2, dihedral, flanks, 1);
        let q0 = vec![0.0; model.n_dofs()];
        let m = newton::minimize(&model, &q0, &SolveSettings { tolerance: 1e-8, ..Default::default() }, &Default::default()).unwrap();
        assert!(m.stable && m.reason == StopReason::Converged);
        assert!(m.gradient_norm < 1e-8 || m.iterations > 0);
        let start = model.energies(&q0);
        assert!(m.energies.total < start.total);
        // Independent check of the certificate: the exact Hessian at the result factors with
        // no negative pivot, and its dense eigenvalues are all positive.
        let h = model.hessian(&m.q, HessianKind::Exact);
        let mut l = SparseLdlt::analyse(model.pattern.symbolic_ref()).unwrap();
        assert_eq!(l.factorize(h.as_ref(), 0.0, faer::Par::Seq).unwrap().negative, 0);
        let ev = h.to_dense().self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
        assert!(ev[0] > 0.0, "lowest eigenvalue {}", ev[0]);
        // Bending dominates stretching at rest (virial ratio of order 5).
        let ratio = m.energies.bending / m.energies.stretching;
        assert!(ratio > 2.0 && ratio < 10.0, "B/S = {ratio}");
    }
}

#[test]
fn vertices_sit_inward_of_the_sharp_fold_corners() {
    let ridge = ridgesim::config::RidgeConfig { lambda: 1e-2, resolution: 1, ..Default::default() }.build().unwrap();
    let q0 = vec![0.0; ridge.model.n_dofs()];
    let m = newton::minimize(&ridge.model, &q0, &SolveSettings::default(), &Default::default()).unwrap();
    let obs = ridgesim::observe::ridge_observables(&ridge, &ridge.model.sheet.positions(&m.q));
    for inset in obs.insets {
        assert!(inset > 0.0, "inset {inset}");
    }
    // Symmetric loading-free ridge: both vertices equivalent.
    assert!((obs.insets[0] - obs.insets[1]).abs() < 1e-6 * obs.insets[0]);
    assert!(obs.vertex_distance < 1.0);
}

#[test]
fn an_iteration_limit_is_an_error_that_keeps_the_last_state() {
    let model = ridge_model(1e-2, 90.0, Flanks::Short, 1);
    let q0 = vec![0.0; model.n_dofs()];
    let err = newton::minimize(&model, &q0, &SolveSettings { max_iterations: 2, ..Default::default() }, &Default::default()).unwrap_err();
    let MinimizeError::MaxIterations { state, .. } = err else { panic!("expected MaxIterations") };
    assert!(!state.stable);
    assert!(state.energies.total < model.energies(&q0).total);
}

#[test]
fn a_non_finite_start_is_caught() {
    let mut model = ridge_model(1e-2, 90.0, Flanks::Short, 1);
    // The tip potential is infinite at the sharp-fold vertices themselves.
    let g = ridgesim::geometry::RidgeGeometry::new(90.0, Flanks::Short).unwrap();
    model.load = Some(ridgesim::energy::TipLoad { strength: 1.0, centres: [g.vertex_line(-1).0, g.vertex_line(1).0] });
    let q0 = vec![0.0; model.n_dofs()];
    assert!(matches!(newton::minimize(&model, &q0, &SolveSettings::default(), &Default::default()), Err(MinimizeError::NonFinite { .. })));
}
