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
        // Converged to the tolerance, or certified where the energy no longer changes beyond
        // round-off (the gradient's round-off floor grows like λ⁻²).
        // Newton certifies at round-off when its decrement ½gᵀH⁻¹g is below 1e-14 |E|; with the
        // stiff in-plane modes that leaves |g| far below its start but possibly above 1e-8.
        let mut g0 = vec![0.0; model.n_dofs()];
        model.energy_gradient(&q0, &mut g0);
        let g0 = g0.iter().map(|x| x * x).sum::<f64>().sqrt();
        assert!(m.iterations > 0, "iterated from the sharp fold");
        assert!(m.gradient_norm < 1e-8 || m.gradient_norm < 1e-6 * g0, "|g| = {:e} (start {g0:e})", m.gradient_norm);
        let start = model.energies(&q0);
        assert!(m.energies.total < start.total);
        // Independent check of the certificate: the exact Hessian at the result factors with
        // no negative pivot, and its dense eigenvalues are all positive.
        let h = model.hessian(&m.q, HessianKind::Exact);
        let mut l = SparseLdlt::analyse(model.pattern().symbolic_ref()).unwrap();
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
    let obs = ridgesim::observe::ridge_observables(&ridge, &ridge.model.sheet().positions(&m.q));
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

/// The resting ridge is multistable (docs/model.md §5): the rest state has the flanks displaced
/// outward along their soft modes; from the plain sharp fold Newton falls into a certified but
/// higher branch with the flanks displaced inward. The default start finds the lower one.
#[test]
fn the_default_start_finds_the_outward_rest_state_below_the_inward_branch() {
    let ridge = ridgesim::config::RidgeConfig { lambda: 1e-3, resolution: 1, ..Default::default() }.build().unwrap();
    let settings = SolveSettings::default();
    let outward = newton::minimize(&ridge.model, &ridge.rest_guess(), &settings, &Default::default()).unwrap();
    let sharp = newton::minimize(&ridge.model, &vec![0.0; ridge.model.n_dofs()], &settings, &Default::default()).unwrap();
    assert!(outward.stable && sharp.stable);
    assert!(outward.energies.total < 0.97 * sharp.energies.total, "{} vs {}", outward.energies.total, sharp.energies.total);
    let obs_out = ridgesim::observe::ridge_observables(&ridge, &ridge.model.sheet().positions(&outward.q));
    let obs_in = ridgesim::observe::ridge_observables(&ridge, &ridge.model.sheet().positions(&sharp.q));
    // docs/model.md §5: outward by ~0.05 at λ = 1e-3.
    for d in obs_out.flank_displacement {
        assert!(d > 0.03 && d < 0.07, "outward branch flank displacement {d}");
    }
    assert!(obs_in.flank_displacement.iter().all(|&d| d < 0.0));
    // docs/model.md §7 orientation values at the midpoint: ε_ss λ^{-2/3} ≈ −0.2 … −0.3, C_⊥ λ^{1/3} ≈ 0.5.
    let x = ridge.model.sheet().positions(&outward.q);
    let (e_mid, c_mid) = ridgesim::observe::ridge_profile(&ridge, &outward.q).near_midpoint();
    let (e_s, c_s) = (e_mid * 1e-3f64.powf(-2.0 / 3.0), c_mid * 1e-3f64.cbrt());
    assert!((-0.35..=-0.15).contains(&e_s), "scaled midpoint strain {e_s}");
    assert!((0.35..=0.65).contains(&c_s), "scaled midpoint curvature {c_s}");
    // The midpoint sags below the crease of the displaced flanks.
    let sag = ridgesim::observe::sag(&ridge, &x);
    assert!(sag > 0.02 && sag < 0.3, "sag {sag}");
    // Lobkovsky's virial ratio: bending ≈ 5× stretching (≈ 5.8 at λ = 1e-3).
    let ratio = outward.energies.bending / outward.energies.stretching;
    assert!(ratio > 4.5 && ratio < 6.5, "B/S = {ratio}");
}

/// Mesh continuation: a state interpolated onto the same mesh is the same state; a coarse
/// solution interpolated onto a finer mesh is close to its minimum and Newton finishes there at
/// the same energy as from the plain start.
#[test]
fn mesh_continuation_reaches_the_same_minimum() {
    let coarse = ridgesim::config::RidgeConfig { lambda: 1e-3, resolution: 1, ..Default::default() }.build().unwrap();
    let fine = ridgesim::config::RidgeConfig { lambda: 1e-3, resolution: 2, ..Default::default() }.build().unwrap();
    let s = SolveSettings::default();
    let c = newton::minimize(&coarse.model, &coarse.rest_guess(), &s, &Default::default()).unwrap();
    let same = coarse.interpolate_from(&coarse, &c.q);
    assert!(same.iter().zip(&c.q).all(|(a, b)| (a - b).abs() < 1e-12));
    let q0 = fine.interpolate_from(&coarse, &c.q);
    let e_interp = fine.model.energies(&q0).total;
    let direct = newton::minimize(&fine.model, &fine.rest_guess(), &s, &Default::default()).unwrap();
    let cont = newton::minimize(&fine.model, &q0, &s, &Default::default()).unwrap();
    assert!(cont.stable);
    assert!((cont.energies.total - direct.energies.total).abs() < 1e-8 * direct.energies.total);
    assert!(e_interp < 1.2 * direct.energies.total, "interpolated start energy {e_interp}");
    assert!(cont.iterations <= direct.iterations);
}

#[test]
fn trust_region_newton_reaches_the_same_certified_minimum_as_line_search_newton() {
    let ridge = ridgesim::config::RidgeConfig { lambda: 1e-3, resolution: 1, ..Default::default() }.build().unwrap();
    let q0 = ridge.rest_guess();
    let settings = SolveSettings { tolerance: 1e-8, ..Default::default() };
    let line = newton::minimize(&ridge.model, &q0, &settings, &Default::default()).unwrap();
    let trust = ridgesim::solve::trust::minimize(&ridge.model, &q0, &settings, &Default::default()).unwrap();
    assert!(trust.stable && trust.reason == StopReason::Converged, "{:?}", trust.reason);
    let rel = (trust.energies.total - line.energies.total).abs() / line.energies.total;
    assert!(rel < 1e-9, "trust {} vs line search {}", trust.energies.total, line.energies.total);
    // The truncated-CG steps are monotone: every accepted step lowers the energy (to round-off).
    for w in trust.history.windows(2) {
        assert!(w[1].energy <= w[0].energy * (1.0 + 1e-13), "{} → {}", w[0].energy, w[1].energy);
    }
}

/// The mesh of a thicker continuation stage: the target's, the stage's own default (never finer
/// than the target's), or one less per stage.
#[test]
fn stage_mesh_resolutions() {
    use ridgesim::solve::relax::{Continuation, StageMesh};
    assert_eq!(Continuation::STANDARD.stage_mesh, StageMesh::Target);
    assert_eq!(StageMesh::Target.resolution(1.06e-5, 6), 6);
    assert_eq!(StageMesh::Default.resolution(1.06e-5, 6), 4);
    assert_eq!(StageMesh::Default.resolution(2.2e-6, 6), 5);
    assert_eq!(StageMesh::Default.resolution(2.2e-6, 3), 3);
    assert_eq!(StageMesh::StepDown.resolution(2.2e-6, 6), 5);
    assert_eq!(StageMesh::StepDown.resolution(2.2e-6, 1), 1);
    // Records written before the fields existed read back as the strategy of then: the standard
    // one without the secant predictor (added in the seventh session).
    let old: Continuation = serde_json::from_str(r#"{"mesh_above": 2, "thickness": {"below": 8e-6, "step": 2.2}}"#).unwrap();
    let then = Continuation {
        thickness: Continuation::STANDARD.thickness.map(|t| ridgesim::solve::relax::ThicknessContinuation { secant: 0.0, ..t }),
        ..Continuation::STANDARD
    };
    assert_eq!(old, then);
    assert_eq!(Continuation::STANDARD.thickness.unwrap().secant, 0.5);
}

#[test]
fn a_workspace_reuses_its_analysis_and_the_factorised_minimum_for_the_lowest_eigenvalue() {
    // Two solves in one workspace give the same minima as fresh solves, and the lowest
    // eigenvalue from the kept factorisation equals the one assembled and factorised anew —
    // and the dense spectrum's lowest value.
    let mut ridge = ridgesim::config::RidgeConfig { lambda: 1e-2, resolution: 1, ..Default::default() }.build().unwrap();
    let model = &ridge.model;
    let q0 = vec![0.0; model.n_dofs()];
    let settings = SolveSettings { tolerance: 1e-8, ..Default::default() };
    let mut workspace = newton::Workspace::new(model).unwrap();
    let a = newton::minimize_in(&mut workspace, model, &q0, &settings, &Default::default()).unwrap();
    let fresh = newton::minimize(model, &q0, &settings, &Default::default()).unwrap();
    assert_eq!(a.q, fresh.q);
    let par = faer::Par::Seq;
    let reused = workspace.lowest_eigenvalue(model, &a.q, par).unwrap();
    let anew = newton::lowest_eigenvalue(model, &a.q, par).unwrap();
    // The kept factorisation is used by Lanczos, the fresh one by inverse iteration: the same
    // eigenvalue, Lanczos's to 1e-10 of the dense one.
    assert!((reused - anew).abs() <= 1e-9 * anew.abs(), "{reused} vs {anew}");
    let h = model.hessian(&a.q, HessianKind::Exact);
    let dense = h.to_dense().self_adjoint_eigenvalues(faer::Side::Lower).unwrap()[0];
    assert!((reused - dense).abs() <= 1e-10 * dense.abs(), "{reused} vs dense {dense}");
    // At another state the workspace does not pretend: it factorises there.
    let q1: Vec<f64> = a.q.iter().map(|x| 0.999 * x).collect();
    let other = workspace.lowest_eigenvalue(model, &q1, par).unwrap();
    assert!((other - newton::lowest_eigenvalue(model, &q1, par).unwrap()).abs() <= 1e-12 * other.abs().max(1.0));
    // A second solve (another load) in the same workspace.
    let start = a.q.clone();
    ridgesim::load::set_load(&mut ridge, 1e-9);
    let model = &ridge.model;
    let b = newton::minimize_in(&mut workspace, model, &start, &settings, &Default::default()).unwrap();
    let b_fresh = newton::minimize(model, &start, &settings, &Default::default()).unwrap();
    assert!(b.energies.potential > 0.0);
    assert_eq!(b.q, b_fresh.q);
}

/// The mixed Newton (docs/model.md §5) changes the path, not the minimum: from the same start on
/// a thin sheet it reaches the displacement tangent's certified minimum in fewer projected steps
/// (measured at λ = 1.77e-5, resolution 1: 32 against 48 projected, 38 against 53 iterations in
/// all, energies equal to 1.4e-14; at resolution 2, 29 against 64 iterations).
#[test]
fn the_mixed_tangent_reaches_the_same_minimum_in_fewer_projected_steps() {
    use ridgesim::solve::Tangent;
    let ridge = ridgesim::config::RidgeConfig { lambda: 1.77e-5, resolution: 1, ..Default::default() }.build().unwrap();
    let run = |tangent: Tangent| {
        let settings = SolveSettings { tangent, ..Default::default() };
        let m = newton::minimize(&ridge.model, &ridge.rest_guess(), &settings, &Default::default()).unwrap();
        assert!(m.is_result(), "{tangent:?}: not a certified minimum");
        let projected = m.history.iter().filter(|r| !r.exact).count();
        (m, projected)
    };
    let (mixed, mixed_projected) = run(Tangent::Mixed);
    let (plain, plain_projected) = run(Tangent::Displacement);
    let (e_mixed, e_plain) = (mixed.energies.total, plain.energies.total);
    assert!((e_mixed - e_plain).abs() <= 1e-10 * e_plain, "mixed {e_mixed} vs displacement {e_plain}");
    assert!(mixed_projected < plain_projected, "projected steps: mixed {mixed_projected}, displacement {plain_projected}");
    assert!(mixed.iterations < plain.iterations, "iterations: mixed {}, displacement {}", mixed.iterations, plain.iterations);
}
