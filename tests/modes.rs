//! Normal modes (issue 5): shift-invert Krylov–Schur against the dense eigendecomposition and
//! against a matrix with known spectrum, residuals, inertia, indefinite Hessians, mode shapes,
//! and the `modes` / `buckle --modes` command lines.

mod common;
use common::ridgesim;

use ridgesim::ErrorClass;
use ridgesim::config::{Ridge, RidgeConfig};
use ridgesim::energy::HessianKind;
use ridgesim::load::{LoadError, LoadRun, LoadSettings, LoadStep};
use ridgesim::modes::{EigenMethod, Metric, ModeSettings, Modes, dof_mass, lowest_modes, lowest_modes_of, mode_shape};
use ridgesim::solve::SolveSettings;
use ridgesim::solve::ldlt::SparseLdlt;
use std::sync::OnceLock;

/// The resting ridge at λ = 2e-3 on the coarsest mesh (421 nodes, 1203 dofs), relaxed once.
fn rest() -> &'static (Ridge, Vec<f64>) {
    static REST: OnceLock<(Ridge, Vec<f64>)> = OnceLock::new();
    REST.get_or_init(|| {
        let ridge = RidgeConfig { lambda: 2e-3, resolution: 1, ..Default::default() }.build().unwrap();
        let m =
            ridgesim::solve::newton::minimize(&ridge.model, &ridge.rest_guess(), &SolveSettings::default(), &Default::default()).unwrap();
        assert!(m.stable);
        (ridge, m.q)
    })
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

fn check_against_dense(sparse: &Modes, dense: &Modes, what: &str) {
    assert!(matches!(sparse.method, EigenMethod::ShiftInvert | EigenMethod::Block), "{what}");
    assert_eq!(dense.method, EigenMethod::Dense, "{what}");
    assert_eq!(sparse.eigenvalues.len(), dense.eigenvalues.len());
    assert!(sparse.eigenvalues.is_sorted(), "{what}: not ascending: {:?}", sparse.eigenvalues);
    for (j, (s, d)) in sparse.eigenvalues.iter().zip(&dense.eigenvalues).enumerate() {
        assert!(rel(*s, *d) < 1e-8, "{what}: eigenvalue {j}: sparse {s:e}, dense {d:e}");
    }
    for (j, r) in sparse.residuals.iter().enumerate() {
        // Backward error at round-off of ‖A‖, and small on the eigenvalue's own scale.
        assert!(*r <= 1e-12 * sparse.operator_norm, "{what}: residual {j}: {r:e} vs ‖A‖ {:e}", sparse.operator_norm);
        assert!(*r <= 1e-8 * sparse.eigenvalues[j].abs(), "{what}: residual {j}: {r:e} vs λ {:e}", sparse.eigenvalues[j]);
    }
    assert_eq!(sparse.negative_eigenvalues, dense.negative_eigenvalues, "{what}");
    let (tau, below) = sparse.certificate.expect("certified");
    assert!(tau > sparse.eigenvalues[sparse.eigenvalues.len() - 1]);
    assert_eq!(below, sparse.eigenvalues.len(), "{what}: inertia below τ");
}

#[test]
fn sparse_matches_dense_at_rest_in_both_metrics() {
    let (ridge, q) = rest();
    for metric in [Metric::Plain, Metric::Mass] {
        let s = ModeSettings { count: 8, metric, threads: 1, ..Default::default() };
        let sparse = lowest_modes(&ridge.model, q, &s).unwrap();
        let dense = lowest_modes(&ridge.model, q, &ModeSettings { method: EigenMethod::Dense, ..s }).unwrap();
        check_against_dense(&sparse, &dense, metric.name());
        assert_eq!(sparse.negative_eigenvalues, Some(0), "a certified minimum has no negative eigenvalue");
        assert!(sparse.eigenvalues[0] > 0.0);
        // Eigenvectors: unit (plain) or M-normalised (mass), and agreeing with the dense ones.
        let m = dof_mass(&ridge.model);
        for (j, (v, w)) in sparse.vectors.iter().zip(&dense.vectors).enumerate() {
            let weight = |i: usize| if metric == Metric::Mass { m[i] } else { 1.0 };
            let norm: f64 = v.iter().enumerate().map(|(i, x)| weight(i) * x * x).sum();
            assert!((norm - 1.0).abs() < 1e-10, "{metric:?} mode {j} norm {norm}");
            let overlap: f64 = v.iter().zip(w).enumerate().map(|(i, (x, y))| weight(i) * x * y).sum();
            assert!(overlap.abs() > 1.0 - 1e-6, "{metric:?} mode {j}: overlap with dense {overlap}");
        }
    }
}

#[test]
fn mass_metric_is_the_generalised_problem() {
    // H v = ω M v: check the residual in the original coordinates.
    let (ridge, q) = rest();
    let modes = lowest_modes(&ridge.model, q, &ModeSettings { count: 4, metric: Metric::Mass, threads: 1, ..Default::default() }).unwrap();
    let h = ridge.model.hessian(q, HessianKind::Exact);
    let m = dof_mass(&ridge.model);
    let n = m.len();
    for (w, v) in modes.eigenvalues.iter().zip(&modes.vectors) {
        let mut hv = vec![0.0; n];
        for (j, vj) in v.iter().enumerate() {
            for (&i, &x) in h.row_idx_of_col_raw(j).iter().zip(h.val_of_col(j)) {
                hv[i] += x * vj;
            }
        }
        let r: f64 = (0..n).map(|i| (hv[i] - w * m[i] * v[i]).powi(2) / m[i]).sum::<f64>().sqrt();
        assert!(r < 1e-8 * w, "‖M^(-1/2)(Hv − ωMv)‖ = {r:e}, ω = {w:e}");
    }
    // Mesh-independent scale: ω = K / (area per node) ≫ K.
    let plain = lowest_modes(&ridge.model, q, &ModeSettings { count: 1, threads: 1, ..Default::default() }).unwrap();
    assert!(modes.eigenvalues[0] > 100.0 * plain.eigenvalues[0]);
}

#[test]
fn indefinite_matrices_negative_count_equals_inertia() {
    // The resting Hessian shifted down past its third eigenvalue: three negative eigenvalues,
    // and the lowest ones must still come out, in order, with the inertia agreeing.
    let (ridge, q) = rest();
    let h = ridge.model.hessian(q, HessianKind::Exact);
    let s = ModeSettings { count: 6, threads: 1, ..Default::default() };
    let exact = lowest_modes_of(h.as_ref(), None, &s).unwrap().eigenvalues;
    let c = 0.5 * (exact[2] + exact[3]);
    let mut shifted = h.clone();
    for j in 0..shifted.ncols() {
        let p = shifted.row_idx_of_col_raw(j).iter().position(|&i| i == j).unwrap();
        shifted.val_of_col_mut(j)[p] -= c;
    }
    let sparse = lowest_modes_of(shifted.as_ref(), None, &s).unwrap();
    let dense = lowest_modes_of(shifted.as_ref(), None, &ModeSettings { method: EigenMethod::Dense, ..s }).unwrap();
    check_against_dense(&sparse, &dense, "shifted");
    for (a, b) in sparse.eigenvalues.iter().zip(&exact) {
        assert!((a - (b - c)).abs() < 1e-8 * b.abs(), "{a} vs {}", b - c);
    }
    let mut ldlt = SparseLdlt::analyse(shifted.symbolic()).unwrap();
    let inertia = ldlt.factorize(shifted.as_ref(), 0.0, faer::Par::Seq).unwrap();
    assert_eq!(inertia.negative, 3);
    assert_eq!(sparse.negative_eigenvalues, Some(inertia.negative));
    assert_eq!(sparse.eigenvalues.iter().filter(|&&l| l < 0.0).count(), inertia.negative);
    assert!(sparse.shift < sparse.eigenvalues[0], "σ below the spectrum: {} vs {}", sparse.shift, sparse.eigenvalues[0]);

    // A genuinely indefinite Hessian: the sharp fold at rest is not an equilibrium.
    let q0 = vec![0.0; ridge.model.n_dofs()];
    for metric in [Metric::Plain, Metric::Mass] {
        let s = ModeSettings { count: 5, metric, threads: 1, ..Default::default() };
        let sparse = lowest_modes(&ridge.model, &q0, &s).unwrap();
        let dense = lowest_modes(&ridge.model, &q0, &ModeSettings { method: EigenMethod::Dense, ..s }).unwrap();
        check_against_dense(&sparse, &dense, "sharp fold");
        let h0 = ridge.model.hessian(&q0, HessianKind::Exact);
        let inertia = SparseLdlt::analyse(h0.symbolic()).unwrap().factorize(h0.as_ref(), 0.0, faer::Par::Seq).unwrap();
        assert!(inertia.negative > 0, "the sharp fold should be unstable");
        assert_eq!(sparse.negative_eigenvalues, Some(inertia.negative), "{metric:?}");
        let found = sparse.eigenvalues.iter().filter(|&&l| l < 0.0).count();
        assert_eq!(found, inertia.negative.min(s.count), "{metric:?}");
    }
}

/// Tridiagonal (−1, 2, −1) of size n: λ_j = 2 − 2cos(jπ/(n+1)).
fn path_laplacian(n: usize) -> faer::sparse::SparseColMat<usize, f64> {
    let mut triplets = Vec::new();
    for i in 0..n {
        triplets.push(faer::sparse::Triplet::new(i, i, 2.0));
        if i + 1 < n {
            triplets.push(faer::sparse::Triplet::new(i, i + 1, -1.0));
            triplets.push(faer::sparse::Triplet::new(i + 1, i, -1.0));
        }
    }
    faer::sparse::SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &triplets).unwrap()
}

#[test]
fn known_spectrum_of_a_path_laplacian() {
    // Tridiagonal (−1, 2, −1) with n = 2000: λ_j = 2 − 2cos(jπ/(n+1)), tightly clustered at the
    // bottom (relative gaps ~ 1).
    let n = 2000;
    let a = path_laplacian(n);
    let k = 10;
    let m = lowest_modes_of(a.as_ref(), None, &ModeSettings { count: k, threads: 1, ..Default::default() }).unwrap();
    for j in 0..k {
        let exact = 2.0 - 2.0 * ((j + 1) as f64 * std::f64::consts::PI / (n + 1) as f64).cos();
        assert!(rel(m.eigenvalues[j], exact) < 1e-8, "λ_{j}: {} vs {exact}", m.eigenvalues[j]);
    }
    assert_eq!(m.certificate.map(|c| c.1), Some(k));
    // The baseline converges here too (small, mildly conditioned), to the same values.
    let b = lowest_modes_of(
        a.as_ref(),
        None,
        &ModeSettings { count: 3, method: EigenMethod::Lobpcg, tolerance: 1e-6, time_limit: 5.0, threads: 1, ..Default::default() },
    )
    .unwrap();
    for j in 0..3 {
        assert!(rel(b.eigenvalues[j], m.eigenvalues[j]) < 1e-5, "lobpcg λ_{j}: {} vs {}", b.eigenvalues[j], m.eigenvalues[j]);
    }
}

#[test]
fn mode_shapes_are_sane_at_the_symmetric_rest_state() {
    let (ridge, q) = rest();
    let modes = lowest_modes(&ridge.model, q, &ModeSettings { count: 4, threads: 1, ..Default::default() }).unwrap();
    for v in &modes.vectors {
        let s = mode_shape(&ridge.model, q, v);
        assert!(s.participation_ratio > 0.0 && s.participation_ratio <= 1.0, "{s:?}");
        // The resting ridge is mirror symmetric about u = 0: |w|² of every (simple) mode too.
        assert!((s.centre - 0.5).abs() < 1e-6, "centre {}", s.centre);
        assert!((0.0..=0.5).contains(&s.from_vertex));
        assert!((0.0..=1.0).contains(&s.ridge_fraction));
        assert_eq!(s.normal.len(), ridge.model.sheet().n_nodes());
    }
    // The two lowest are the soft flank translations (docs/model.md §5): extended, mostly off the ridge.
    let s = mode_shape(&ridge.model, q, &modes.vectors[0]);
    assert!(s.ridge_fraction < 0.5, "{s:?}");
}

#[test]
fn bad_settings_are_input_errors() {
    let (ridge, q) = rest();
    for (s, field) in [
        (ModeSettings { count: 0, ..Default::default() }, "count"),
        (ModeSettings { count: 100_000, ..Default::default() }, "count"),
        (ModeSettings { tolerance: -1.0, ..Default::default() }, "tolerance"),
        (ModeSettings { shift: Some(f64::NAN), ..Default::default() }, "shift"),
    ] {
        match lowest_modes(&ridge.model, q, &s) {
            Err(ridgesim::modes::ModeError::Input(e)) => assert_eq!(e.field, field),
            other => panic!("{field}: {:?}", other.map(|m| m.eigenvalues)),
        }
    }
    assert!("plain".parse::<Metric>().is_ok() && "mass".parse::<Metric>().is_ok() && "lumped".parse::<Metric>().is_err());
    assert!("sparse".parse::<EigenMethod>().is_ok() && "dense".parse::<EigenMethod>().is_ok() && "arpack".parse::<EigenMethod>().is_err());
}

fn tmp(name: &str) -> std::path::PathBuf {
    common::scratch("test", name)
}

#[test]
fn modes_command_writes_eigenvalues_shapes_and_vtu() {
    let out = tmp("modes");
    let o = out.to_str().unwrap();
    let r = ridgesim(&["modes", "--lambda", "2e-3", "--resolution", "1", "--delta", "1.5e-3", "--count", "4", "--json", "--out", o]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let stdout: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(s["eigenvalues"], stdout["eigenvalues"]);
    // The typed summary reads back (the library's struct is the format).
    let typed: ridgesim::modes::ModesSummary = serde_json::from_value(s.clone()).unwrap();
    assert_eq!(typed.modes.len(), 4);
    assert_eq!(serde_json::to_value(&typed).unwrap(), s);
    let e: Vec<f64> = s["eigenvalues"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    assert_eq!(e.len(), 4);
    assert!(e.is_sorted() && e[0] > 0.0, "{e:?}");
    assert!((s["delta"].as_f64().unwrap() - 1.5e-3).abs() <= 1e-4 * 1.5e-3 + 1e-12, "Δ = {}", s["delta"]);
    assert!(s["load"].as_f64().unwrap() > 0.0);
    assert_eq!(s["negative_eigenvalues"], 0);
    assert_eq!(s["stable"], true);
    for m in s["modes"].as_array().unwrap() {
        for key in ["participation_ratio", "centre", "from_vertex", "ridge_fraction", "residual"] {
            assert!(m[key].as_f64().is_some(), "{key}");
        }
    }
    let vtu = ridgesim::io::vtu::read_vtu(&out.join("modes.vtu")).unwrap();
    for j in 1..=4 {
        assert_eq!(vtu.point_array(&format!("mode_{j}")).map(|a| a.components), Some(1));
        assert_eq!(vtu.point_array(&format!("mode_{j}_vector")).map(|a| a.components), Some(3));
    }
    let csv = std::fs::read_to_string(out.join("modes.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5);
}

#[test]
fn modes_command_rejects_bad_options_with_exit_2() {
    let out = tmp("modes-bad");
    let o = out.to_str().unwrap();
    for (args, field) in [
        (vec!["modes", "--count", "0", "--out", o], "count"),
        (vec!["modes", "--count", "-3", "--out", o], "count"),
        (vec!["modes", "--metric", "lumped", "--out", o], "metric"),
        (vec!["modes", "--method", "arpack", "--out", o], "method"),
        (vec!["modes", "--delta", "-1e-3", "--out", o], "delta"),
        (vec!["modes", "--delta", "0", "--out", o], "delta"),
        (vec!["modes", "--load", "NaN", "--out", o], "load"),
        (vec!["modes", "--growth", "1", "--out", o], "growth"),
        (vec!["modes", "--shift", "inf", "--out", o], "shift"),
        (vec!["modes", "--method", "dense", "--resolution", "8", "--out", o], "method"),
        (vec!["buckle", "--modes", "100", "--out", o], "modes"),
    ] {
        let r = ridgesim(&args);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&r.stderr));
        let err = String::from_utf8_lossy(&r.stderr);
        if ["metric", "method"].contains(&field) && !args.contains(&"dense") {
            // Parsed by clap (ValueEnum): its usage error names the option and the allowed values.
            assert!(err.contains(&format!("'--{field}")) && err.contains("possible values"), "{args:?}: {err}");
        } else {
            assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
            assert!(err.contains(field), "{args:?}: {err}");
        }
    }
}

#[test]
fn buckle_records_eigenvalue_columns() {
    // Three load steps are not enough to buckle (exit 1), but path.csv is written with eig_1..3.
    let out = tmp("buckle-modes");
    let o = out.to_str().unwrap();
    let r = ridgesim(&["buckle", "--lambda", "2e-3", "--resolution", "1", "--modes", "3", "--max-steps", "3", "--quiet", "--out", o]);
    assert_eq!(r.status.code(), Some(1), "{}", String::from_utf8_lossy(&r.stderr));
    let csv = std::fs::read_to_string(out.join("path.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&header[header.len() - 3..], &["eig_1", "eig_2", "eig_3"]);
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').rev().take(3).map(|x| x.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 4, "rest + 3 steps");
    for r in &rows {
        // Reversed: eig_3 ≥ eig_2 ≥ eig_1 > 0 on the stable pre-buckled branch.
        assert!(r[0] >= r[1] && r[1] >= r[2] && r[2] > 0.0, "{r:?}");
    }
    let lowest_col = header.iter().position(|h| *h == "lowest_eigenvalue").unwrap();
    let first: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    let l: f64 = first[lowest_col].parse().unwrap();
    let e1: f64 = first[header.len() - 3].parse().unwrap();
    assert!((l - e1).abs() <= 1e-9 * e1.abs());
}

#[test]
fn load_run_gives_the_equilibrium_at_a_load_and_at_a_delta() {
    // The `modes` equilibria through `LoadRun` (λ = 2e-3, coarsest mesh). Before `modes` used
    // `LoadRun`, its own bisection put Δ = 3e-3 at C_P = 1.1563818686901924e-12, where raising
    // C_P geometrically by 1.5 gave d₀ − d = 0.0029998567710332047 (Δ per vertex is half of it).
    let mut ridge = RidgeConfig { lambda: 2e-3, resolution: 1, ..Default::default() }.build().unwrap();
    let start = ridge.rest_guess();
    let mut quiet = |_: &LoadStep| {};
    let mut run = LoadRun::new(&mut ridge, SolveSettings::default(), LoadSettings::default(), &mut quiet);
    assert_eq!(run.load.growth, 1.5);
    let rest = run.at_load(0.0, &start).unwrap();
    assert_eq!((rest.load, rest.delta, rest.buckled), (0.0, 0.0, false));
    let at = run.at_load(1.1563818686901924e-12, &start).unwrap();
    assert!(at.stable && !at.buckled);
    assert!(rel(at.delta, 0.0029998567710332047 / 2.0) < 1e-6, "Δ = {}", at.delta);
    // Displacement control lands on the same state: Δ to its tolerance, the same load.
    let d = run.to_delta(at.delta, 1e-6, &start).unwrap();
    assert!(rel(d.delta, at.delta) <= 1e-6, "Δ = {} for {}", d.delta, at.delta);
    assert!(rel(d.load, at.load) < 1e-4, "C_P = {:e} for {:e}", d.load, at.load);
    assert!(d.stable && !d.buckled);
    // A Δ past the buckling threshold is an input error that names Δ_c.
    match run.to_delta(0.05, 1e-4, &start) {
        Err(e @ LoadError::PastThreshold { .. }) => {
            let LoadError::PastThreshold { delta_c, load_c, .. } = e else { unreachable!() };
            assert!(delta_c > 2.5e-3 && delta_c < 0.05 && load_c > at.load, "Δ_c = {delta_c}, C_P = {load_c:e}");
            assert_eq!(e.class(), ErrorClass::Input);
            assert!(e.to_string().contains("Δ_c"), "{e}");
        }
        other => panic!("{:?}", other.map(|s| s.delta)),
    }
    assert!(matches!(run.to_delta(-1e-3, 1e-4, &start), Err(LoadError::Target { .. })));
}

#[test]
fn block_lanczos_matches_dense_and_krylov_schur() {
    // The block variant of shift-invert: the same eigenpairs as dense and as Krylov–Schur, at
    // rest in both metrics, on an indefinite shifted Hessian and on a clustered known spectrum,
    // certified by the same inertia count.
    let (ridge, q) = rest();
    for metric in [Metric::Plain, Metric::Mass] {
        let s = ModeSettings { count: 8, metric, threads: 1, method: EigenMethod::Block, ..Default::default() };
        let block = lowest_modes(&ridge.model, q, &s).unwrap();
        assert_eq!(block.method, EigenMethod::Block);
        let dense = lowest_modes(&ridge.model, q, &ModeSettings { method: EigenMethod::Dense, ..s }).unwrap();
        check_against_dense(&block, &dense, metric.name());
        let ks = lowest_modes(&ridge.model, q, &ModeSettings { method: EigenMethod::ShiftInvert, ..s }).unwrap();
        for (a, b) in block.eigenvalues.iter().zip(&ks.eigenvalues) {
            assert!(rel(*a, *b) < 1e-9, "block {a} vs Krylov–Schur {b}");
        }
    }
    let h = ridge.model.hessian(q, HessianKind::Exact);
    let s = ModeSettings { count: 6, threads: 1, method: EigenMethod::Block, ..Default::default() };
    let exact = lowest_modes_of(h.as_ref(), None, &ModeSettings { method: EigenMethod::Dense, ..s }).unwrap().eigenvalues;
    let c = 0.5 * (exact[2] + exact[3]);
    let mut shifted = h.clone();
    for j in 0..shifted.ncols() {
        let p = shifted.row_idx_of_col_raw(j).iter().position(|&i| i == j).unwrap();
        shifted.val_of_col_mut(j)[p] -= c;
    }
    let block = lowest_modes_of(shifted.as_ref(), None, &s).unwrap();
    let dense = lowest_modes_of(shifted.as_ref(), None, &ModeSettings { method: EigenMethod::Dense, ..s }).unwrap();
    check_against_dense(&block, &dense, "shifted, block");
    assert_eq!(block.negative_eigenvalues, Some(3));

    let n = 2000;
    let a = path_laplacian(n);
    let k = 10;
    let m = lowest_modes_of(a.as_ref(), None, &ModeSettings { count: k, threads: 1, method: EigenMethod::Block, ..Default::default() })
        .unwrap();
    for j in 0..k {
        let exact = 2.0 - 2.0 * ((j + 1) as f64 * std::f64::consts::PI / (n + 1) as f64).cos();
        assert!(rel(m.eigenvalues[j], exact) < 1e-8, "block λ_{j}: {} vs {exact}", m.eigenvalues[j]);
    }
    assert_eq!(m.certificate.map(|c| c.1), Some(k));
}
