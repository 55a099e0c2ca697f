//! The baseline minimisers (nonlinear CG, L-BFGS) and their strong Wolfe line search: agreement
//! with the certified Newton minimum, the iteration / time limits, non-finite starts, and the
//! line search on 1-D functions.
//!
//! The small ridge (λ = 1e-2, resolution 1, 265 nodes) has several stable equilibria: from the
//! flat start q = 0 Newton's large projected steps reach E ≈ 4.0702 while the gradient methods
//! creep to another certified minimum, E ≈ 4.1898. Agreement with Newton is therefore tested
//! from a common start inside Newton's basin (its state after three iterations), and the
//! minimum the baselines reach from q = 0 is certified by Newton afterwards.

use ridgesim::config::RidgeConfig;
use ridgesim::energy::{Energies, Model};
use ridgesim::solve::linesearch::{self, WolfeSettings, Workspace};
use ridgesim::solve::{MinimizeError, Minimized, SolveSettings, StopReason, cg, lbfgs, newton};
use std::sync::OnceLock;

fn small_model() -> &'static Model {
    static MODEL: OnceLock<Model> = OnceLock::new();
    MODEL.get_or_init(|| RidgeConfig { lambda: 1e-2, resolution: 1, ..Default::default() }.build().unwrap().model)
}

fn newton_reference(model: &Model) -> Minimized {
    let q0 = vec![0.0; model.n_dofs()];
    newton::minimize(model, &q0, &SolveSettings { tolerance: 1e-8, ..Default::default() }, &Default::default()).unwrap()
}

fn baseline_settings() -> SolveSettings {
    SolveSettings { tolerance: 1e-5, max_iterations: 200_000, time_limit: 60.0, ..Default::default() }
}

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// A converged baseline outcome: gradient below tolerance, not certified, consistent history.
fn check_converged(name: &str, m: &Minimized, settings: &SolveSettings, start_energy: f64) {
    assert!(m.gradient_norm < settings.tolerance, "{name}: |g| = {:e}", m.gradient_norm);
    assert_eq!(m.reason, StopReason::Converged, "{name}");
    assert!(!m.stable, "{name}: baselines do not certify");
    assert_eq!(m.history.len(), m.iterations, "{name}");
    assert!(m.history.iter().all(|r| !r.exact && r.shift == 0.0 && r.step > 0.0), "{name}");
    assert!(m.energies.total < start_energy, "{name}");
    assert!(
        m.last_energy_change.is_finite() && m.last_energy_change <= 1e-12 * start_energy.abs(),
        "{name}: ΔE = {:e}",
        m.last_energy_change
    );
    assert!(m.seconds > 0.0, "{name}");
    // The recorded gradient norm is the one of the returned state.
    let mut g = vec![0.0; m.q.len()];
    let e = small_model().energy_gradient(&m.q, &mut g);
    assert!(relative(e.total, m.energies.total) < 1e-12, "{name}");
    assert!(relative(Model::gradient_norm(&g), m.gradient_norm) < 1e-6, "{name}");
}

#[test]
fn baselines_reach_the_newton_minimum_from_its_basin() {
    let model = small_model();
    let reference = newton_reference(model);
    assert!(reference.stable);
    let q0 = vec![0.0; model.n_dofs()];
    let three = SolveSettings { tolerance: 1e-8, max_iterations: 3, ..Default::default() };
    let err = newton::minimize(model, &q0, &three, &Default::default()).unwrap_err();
    let start = err.last_state().unwrap();
    let settings = baseline_settings();
    let runs = [("lbfgs", lbfgs::minimize(model, &start.q, &settings, 10)), ("cg", cg::minimize(model, &start.q, &settings))];
    for (name, run) in runs {
        let m = run.unwrap_or_else(|e| panic!("{name}: {e}"));
        check_converged(name, &m, &settings, start.energies.total);
        let r = relative(m.energies.total, reference.energies.total);
        assert!(r < 1e-6, "{name}: E = {} vs Newton {} (relative {r:e})", m.energies.total, reference.energies.total);
    }
}

#[test]
fn baselines_from_flat_start_reach_a_certified_minimum() {
    let model = small_model();
    let q0 = vec![0.0; model.n_dofs()];
    let e0 = model.energies(&q0).total;
    let settings = baseline_settings();
    let l = lbfgs::minimize(model, &q0, &settings, 10).unwrap();
    check_converged("lbfgs", &l, &settings, e0);
    let c = cg::minimize(model, &q0, &settings).unwrap();
    check_converged("cg", &c, &settings, e0);
    assert!(relative(l.energies.total, c.energies.total) < 1e-6, "lbfgs {} vs cg {}", l.energies.total, c.energies.total);
    // Newton started there certifies it as a stable minimum and does not move the energy.
    for (name, m) in [("lbfgs", &l), ("cg", &c)] {
        let n = newton::minimize(model, &m.q, &SolveSettings { tolerance: 1e-8, ..Default::default() }, &Default::default()).unwrap();
        assert!(n.stable && n.reason == StopReason::Converged, "{name}: {:?}", n.reason);
        assert!(relative(n.energies.total, m.energies.total) < 1e-9, "{name}: Newton {} vs {}", n.energies.total, m.energies.total);
    }
}

fn expect_max_iterations(name: &str, r: Result<Minimized, MinimizeError>, iterations: usize, e0: f64) -> Box<Minimized> {
    match r {
        Err(MinimizeError::MaxIterations { iterations: it, gradient_norm, state }) => {
            assert_eq!(it, iterations, "{name}");
            assert_eq!(state.iterations, iterations, "{name}");
            assert_eq!(state.history.len(), iterations, "{name}");
            assert_eq!(gradient_norm, state.gradient_norm, "{name}");
            assert_eq!(state.reason, StopReason::NotConverged, "{name}");
            assert!(!state.stable, "{name}");
            assert!(state.energies.total <= e0, "{name}");
            state
        }
        other => panic!("{name}: expected MaxIterations, got {:?}", other.map(|m| m.iterations)),
    }
}

#[test]
fn iteration_and_time_limits_return_the_last_state() {
    let model = small_model();
    let q0 = vec![0.0; model.n_dofs()];
    let e0 = model.energies(&q0).total;
    let three = SolveSettings { max_iterations: 3, ..Default::default() };
    for (name, r) in [("lbfgs", lbfgs::minimize(model, &q0, &three, 10)), ("cg", cg::minimize(model, &q0, &three))] {
        let state = expect_max_iterations(name, r, 3, e0);
        assert!(state.energies.total < e0, "{name}: {} vs start {e0}", state.energies.total);
        let energies: Vec<f64> = state.history.iter().map(|r| r.energy).collect();
        assert!(energies.windows(2).all(|w| w[1] < w[0]) && energies[0] < e0, "{name}: {energies:?}");
        assert_eq!(energies[2], state.energies.total, "{name}");
    }
    // A time limit that has passed before the first iteration: the start state comes back.
    let timed = SolveSettings { max_iterations: 1000, time_limit: 1e-12, ..Default::default() };
    for (name, r) in [("lbfgs", lbfgs::minimize(model, &q0, &timed, 10)), ("cg", cg::minimize(model, &q0, &timed))] {
        let state = expect_max_iterations(name, r, 0, e0);
        assert_eq!(state.q, q0, "{name}");
    }
}

#[test]
fn non_finite_start_is_an_error() {
    let model = small_model();
    let mut q0 = vec![0.0; model.n_dofs()];
    q0[7] = f64::NAN;
    let s = SolveSettings::default();
    assert!(matches!(lbfgs::minimize(model, &q0, &s, 10), Err(MinimizeError::NonFinite { iteration: 0, .. })));
    assert!(matches!(cg::minimize(model, &q0, &s), Err(MinimizeError::NonFinite { iteration: 0, .. })));
}

#[test]
fn memoryless_lbfgs_still_descends() {
    // m = 0 is steepest descent with the initial scaling: slow, but every step lowers E.
    let model = small_model();
    let q0 = vec![0.0; model.n_dofs()];
    let e0 = model.energies(&q0).total;
    let s = SolveSettings { max_iterations: 20, ..Default::default() };
    let state = expect_max_iterations("lbfgs m=0", lbfgs::minimize(model, &q0, &s, 0), 20, e0);
    assert!(state.energies.total < e0);
}

// ---------------------------------------------------------------------------------------------
// The line search on 1-D functions φ(x), searched from x = 0 along d = +1.

fn energies(total: f64) -> Energies {
    Energies { total, ..Default::default() }
}

fn search_1d(f: impl Fn(f64) -> (f64, f64), alpha0: f64, s: &WolfeSettings) -> Result<linesearch::Accepted, linesearch::Failed> {
    let (f0, df0) = f(0.0);
    let mut ws = Workspace::new(1);
    let r = linesearch::search(
        |x, g| {
            let (v, dv) = f(x[0]);
            g[0] = dv;
            energies(v)
        },
        &[0.0],
        f0,
        &[1.0],
        df0,
        alpha0,
        s,
        &mut ws,
    );
    if let Ok(a) = &r {
        // The workspace holds the accepted point and its gradient.
        assert_eq!(ws.q[0], a.alpha);
        assert_eq!(ws.g[0], f(a.alpha).1);
        assert_eq!(a.energies.total, f(a.alpha).0);
        assert_eq!(a.slope, f(a.alpha).1);
    }
    r
}

fn assert_strong_wolfe(f: impl Fn(f64) -> (f64, f64), a: &linesearch::Accepted, s: &WolfeSettings) {
    let (f0, df0) = f(0.0);
    let (fa, dfa) = f(a.alpha);
    assert!(a.wolfe);
    assert!(fa <= f0 + s.c1 * a.alpha * df0, "sufficient decrease at α = {}", a.alpha);
    assert!(dfa.abs() <= s.c2 * df0.abs(), "curvature at α = {}: φ' = {dfa}", a.alpha);
}

#[test]
fn line_search_strong_wolfe_on_1d_functions() {
    let quadratic = |x: f64| ((x - 3.0).powi(2), 2.0 * (x - 3.0));
    // Quartic with a flat bottom and a steep wall; minimum at x = 2.
    let quartic = |x: f64| ((x - 2.0).powi(4) - 4.0 * x, 4.0 * (x - 2.0).powi(3) - 4.0);
    for s in [WolfeSettings::cg(), WolfeSettings::lbfgs()] {
        for alpha0 in [1e-6, 1e-2, 1.0, 3.0, 10.0, 1e3] {
            let a = search_1d(quadratic, alpha0, &s).unwrap();
            assert_strong_wolfe(quadratic, &a, &s);
            assert!(a.evaluations <= 20, "quadratic α₀ = {alpha0}: {} evaluations", a.evaluations);
            let a = search_1d(quartic, alpha0, &s).unwrap();
            assert_strong_wolfe(quartic, &a, &s);
        }
        // The exact step of a quadratic is accepted at once.
        let a = search_1d(quadratic, 3.0, &s).unwrap();
        assert_eq!((a.alpha, a.evaluations), (3.0, 1));
    }
}

#[test]
fn line_search_shrinks_past_non_finite_energies() {
    // Finite only for x < 0.5 (a barrier like an inverted element); minimum at x = 0.4.
    let f = |x: f64| {
        if x < 0.5 { ((x - 0.4).powi(2), 2.0 * (x - 0.4)) } else { (f64::NAN, f64::NAN) }
    };
    let s = WolfeSettings::cg();
    let a = search_1d(f, 1e4, &s).unwrap();
    assert_strong_wolfe(f, &a, &s);
    let inf = |x: f64| {
        if x < 0.5 { (-x, -1.0) } else { (f64::INFINITY, 0.0) }
    };
    let a = search_1d(inf, 100.0, &WolfeSettings::lbfgs()).unwrap();
    assert!(a.alpha < 0.5 && a.energies.total < 0.0 && !a.wolfe);
}

#[test]
fn line_search_fails_without_sufficient_decrease() {
    // The reported slope says "down" but the energy only goes up: nothing to accept.
    let liar = |x: f64| (x, -1.0);
    let s = WolfeSettings::lbfgs();
    let r = search_1d(liar, 1.0, &s);
    let f = r.unwrap_err();
    assert!(f.evaluations >= 1 && f.evaluations <= s.max_evaluations);
}

/// Timings for the report: `LAMBDA=1e-3 RESOLUTION=2 LIMIT=60 cargo test --release --test
/// baselines -- --ignored --nocapture` (defaults shown; PROGRESS=1 for per-100-iteration lines).
#[test]
#[ignore]
fn report_timings() {
    let var = |k: &str, d: f64| std::env::var(k).ok().map_or(d, |s| s.parse().unwrap());
    let (lambda, resolution, limit) = (var("LAMBDA", 1e-3), var("RESOLUTION", 2.0) as u32, var("LIMIT", 60.0));
    let model = RidgeConfig { lambda, resolution, ..Default::default() }.build().unwrap().model;
    let q0 = vec![0.0; model.n_dofs()];
    println!("λ = {lambda:e}, resolution {resolution}: {} nodes, {} dofs", model.sheet().n_nodes(), model.n_dofs());
    let certify = SolveSettings { tolerance: 1e-8, ..Default::default() };
    let n = newton::minimize(&model, &q0, &certify, &Default::default()).unwrap();
    println!(
        "newton: E = {:.12e} |g| = {:.2e} iterations {} {:.3} s stable {}",
        n.energies.total, n.gradient_norm, n.iterations, n.seconds, n.stable
    );
    let s = SolveSettings {
        tolerance: 1e-5,
        max_iterations: 10_000_000,
        time_limit: limit,
        progress: std::env::var("PROGRESS").is_ok(),
        ..Default::default()
    };
    for (name, r) in [("lbfgs", lbfgs::minimize(&model, &q0, &s, 10)), ("cg", cg::minimize(&model, &q0, &s))] {
        let (m, status) = match r {
            Ok(m) => (Box::new(m), "converged".to_string()),
            Err(e) => {
                let status = e.to_string();
                match e {
                    MinimizeError::MaxIterations { state, .. } | MinimizeError::LineSearch { state, .. } => (state, status),
                    e => panic!("{name}: {e}"),
                }
            }
        };
        println!(
            "{name}: {status}: E = {:.12e} |g| = {:.2e} iterations {} {:.3} s",
            m.energies.total, m.gradient_norm, m.iterations, m.seconds
        );
        let c = newton::minimize(&model, &m.q, &certify, &Default::default()).unwrap();
        println!("  newton from it: E = {:.12e} iterations {} stable {} {:?}", c.energies.total, c.iterations, c.stable, c.reason);
    }
}
