//! The library's relaxation entry (`solve::relax`): continuation as data, certification of
//! every method, iteration and time limits, and the typed summary.

use ridgesim::config::RidgeConfig;
use ridgesim::experiment::relax::RelaxSummary;
use ridgesim::solve::relax::{Continuation, Relaxation, Start};
use ridgesim::solve::{Method, MinimizeError, SolveSettings, StopReason};

fn ridge(lambda: f64, resolution: u32) -> ridgesim::config::Ridge {
    RidgeConfig { lambda, resolution, ..Default::default() }.build().unwrap()
}

#[test]
fn a_state_that_meets_the_tolerance_on_its_last_allowed_iteration_is_a_result() {
    let r = ridge(1e-2, 1);
    let free = Relaxation { continuation: Continuation::NONE, ..Default::default() };
    let m = free.run(&r).unwrap();
    assert!(m.is_result() && m.iterations > 1);
    // Exactly the iterations it needed: still a result.
    let tight = Relaxation { settings: SolveSettings { max_iterations: m.iterations, ..free.settings }, ..free };
    let again = tight.run(&r).unwrap();
    assert!(again.is_result());
    assert_eq!(again.energies.total.to_bits(), m.energies.total.to_bits());
    // One fewer: not converged, and the error carries the state.
    let short = Relaxation { settings: SolveSettings { max_iterations: m.iterations - 1, ..free.settings }, ..free };
    match short.run(&r) {
        Err(MinimizeError::MaxIterations { iterations, state, .. }) => {
            assert_eq!(iterations, m.iterations - 1);
            assert!(!state.is_result());
        }
        other => panic!("expected MaxIterations, got {other:?}"),
    }
}

#[test]
fn newton_and_trust_honour_the_time_limit() {
    let r = ridge(1e-3, 1);
    for method in [Method::Newton, Method::Trust] {
        let limited = Relaxation {
            method,
            continuation: Continuation::NONE,
            settings: SolveSettings { time_limit: 1e-9, ..Default::default() },
            ..Default::default()
        };
        match limited.run(&r) {
            Err(MinimizeError::TimeLimit { state, .. }) => assert_eq!(state.reason, StopReason::NotConverged),
            other => panic!("{method:?}: expected TimeLimit, got {other:?}"),
        }
    }
}

#[test]
fn a_failed_continuation_counts_the_iterations_of_every_stage() {
    // Resolution 3: a first stage on resolution 1, then the target mesh. With a budget the target
    // stage cannot meet, the error's state counts the first stage's iterations too.
    let r = ridge(1e-3, 3);
    let settings = SolveSettings { max_iterations: 3, ..Default::default() };
    let e = Relaxation { settings, ..Default::default() }.run(&r).unwrap_err();
    let state = e.last_state().expect("a state to write");
    assert!(state.iterations > settings.max_iterations, "{} iterations over both stages", state.iterations);
}

#[test]
fn the_baselines_are_certified_afterwards() {
    let r = ridge(1e-2, 1);
    for method in [Method::Cg, Method::Lbfgs] {
        let relax = Relaxation {
            method,
            settings: SolveSettings { tolerance: 1e-6, max_iterations: 200_000, ..Default::default() },
            ..Default::default()
        };
        let m = relax.run(&r).unwrap();
        assert!(m.stable && m.negative_eigenvalues == 0 && m.is_result(), "{method:?}: {:?}", m.reason);
    }
}

#[test]
fn both_starts_keep_the_lower_certified_minimum() {
    let r = ridge(1e-3, 1);
    let run = |start| Relaxation { start, ..Default::default() }.run(&r).unwrap();
    let (outward, sharp, both) = (run(Start::Outward), run(Start::Sharp), run(Start::Both));
    let lower = outward.energies.total.min(sharp.energies.total);
    assert!(both.is_result());
    assert_eq!(both.energies.total.to_bits(), lower.to_bits());
    assert_eq!(both.iterations, outward.iterations + sharp.iterations);
}

#[test]
fn the_relax_summary_round_trips_exactly() {
    let r = ridge(1e-3, 1);
    let relax = Relaxation::default();
    let m = relax.run(&r).unwrap();
    let s = RelaxSummary::new(&r, &m, &relax);
    assert!(s.converged && s.stable);
    let text = serde_json::to_string_pretty(&s).unwrap();
    let back: RelaxSummary = serde_json::from_str(&text).unwrap();
    assert_eq!(back, s);
    assert_eq!(back.energy.total.to_bits(), s.energy.total.to_bits());
    // The documented keys.
    let j: serde_json::Value = serde_json::from_str(&text).unwrap();
    for key in ["lambda", "energy", "vertex_insets", "ridge_width", "midpoint_curvature_scaled", "stable", "converged", "config", "solver"]
    {
        assert!(!j[key].is_null(), "{key}");
    }
}
