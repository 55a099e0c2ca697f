//! Modes tracked along the load path (issue 11 item 4): tracking by overlap through a crossing,
//! N_eff and K/C² as defined, the ridge-line descriptors on known fields, the track on a coarse
//! ridge (the softening mode's eigenvalue falls towards 0 as Δ → Δ_c) and `modes --track`.

mod common;
use common::ridgesim;

use ridgesim::config::{Ridge, RidgeConfig};
use ridgesim::load::LoadSettings;
use ridgesim::modes::track::{
    COLUMNS, ModeTrack, ModeTrackSummary, ModeTracker, Parity, TrackSettings, effective_nodes, equally_spaced, linear_fit, log_slope,
    match_by_overlap, mirror_map, mirror_parity, overlap, ridge_line_shape, track_load_path,
};
use ridgesim::modes::{Metric, ModeSettings};
use ridgesim::solve::SolveSettings;
use std::sync::OnceLock;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

fn unit(v: Vec<f64>) -> Vec<f64> {
    let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    v.into_iter().map(|x| x / n).collect()
}

#[test]
fn tracking_by_overlap_follows_modes_through_a_crossing() {
    // State 1: modes a (lower) and b. State 2: their eigenvalues have crossed, so the solver
    // returns b' first, then a' (both slightly rotated; a' with the opposite sign).
    let a = unit(vec![1.0, 0.0, 0.1, 0.0]);
    let b = unit(vec![0.0, 1.0, 0.0, 0.1]);
    let b2 = unit(vec![0.2, 1.0, 0.0, 0.1]);
    let a2 = unit(vec![-1.0, 0.2, -0.1, 0.0]);
    let mut tracker = ModeTracker::new(None, 0.5);
    let first = tracker.advance(&mut [a.clone(), b.clone()]);
    assert_eq!(first, vec![(1, None), (2, None)]);
    let mut second = [b2.clone(), a2.clone()];
    let ids = tracker.advance(&mut second);
    assert_eq!(ids.iter().map(|x| x.0).collect::<Vec<_>>(), vec![2, 1], "the identities follow the vectors, not the order");
    assert!(ids.iter().all(|x| x.1.unwrap() > 0.9), "{ids:?}");
    // a' was flipped to keep the sign of a.
    assert!(second[1].iter().zip(&a).map(|(x, y)| x * y).sum::<f64>() > 0.0);
    assert_eq!(second[0], b2);
    // A third state: one continues, one is new (orthogonal to both tracks) and starts track 3.
    let c = unit(vec![0.0, 0.0, -0.1, 1.0]);
    let ids = tracker.advance(&mut [second[1].clone(), c]);
    assert_eq!(ids[0].0, 1);
    assert_eq!((ids[1].0, ids[1].1), (3, None));
    assert_eq!(tracker.tracks(), 3);

    // Greedy by the largest overlap overall, not row by row: previous 0 matches current 0 best
    // (0.8) but current 0 is previous 1's much better partner (0.95).
    let m = match_by_overlap(&[vec![0.8, 0.6], vec![0.95, 0.1]], 0.5);
    assert_eq!(m, vec![Some(1), Some(0)]);
    assert_eq!(match_by_overlap(&[vec![0.4]], 0.5), vec![None]);

    // The mass metric weights the components.
    let w = [4.0, 1.0];
    assert!((overlap(&[1.0, 1.0], &[1.0, 0.0], Some(&w)) - (4.0f64 / 5.0).sqrt()).abs() < 1e-15);
    assert!((overlap(&[1.0, 1.0], &[1.0, 0.0], None) - 0.5f64.sqrt()).abs() < 1e-15);
}

#[test]
fn effective_nodes_of_known_vectors() {
    // A normal displacement 1 on each of n nodes, nothing in-plane: N_eff = n.
    let n = 37;
    let v: Vec<f64> = (0..n).flat_map(|_| [1.0, 0.0, 0.0]).collect();
    let w = vec![1.0; n];
    assert!((effective_nodes(&v, &w) - n as f64).abs() < 1e-12);
    // One node: 1, whatever the scale.
    let mut v1 = vec![0.0; 3 * n];
    v1[6] = 3.0;
    let mut w1 = vec![0.0; n];
    w1[2] = 3.0;
    assert!((effective_nodes(&v1, &w1) - 1.0).abs() < 1e-15);
    // In-plane motion counts in |v| but not in C.
    v1[7] = 4.0;
    assert!((effective_nodes(&v1, &w1) - 25.0 / 9.0).abs() < 1e-15);
}

#[test]
fn ridge_line_descriptors_of_known_fields() {
    let s: Vec<f64> = (0..=400).map(|i| i as f64 / 400.0).collect();
    // Three full waves: wavelength 1/3 by both measures; a full-length sine has envelope 2/3.
    let w: Vec<f64> = s.iter().map(|x| (6.0 * std::f64::consts::PI * x).sin()).collect();
    let r = ridge_line_shape(&s, &w, 1.0);
    assert!(rel(r.wavelength.unwrap(), 1.0 / 3.0) < 1e-3, "{r:?}");
    assert!(rel(r.wavelength_sign_changes.unwrap(), 1.0 / 3.0) < 1e-3, "{r:?}");
    assert!(rel(r.envelope_length.unwrap(), 2.0 / 3.0) < 1e-3, "{r:?}");
    // Uniform: no wavenumber, no crossings, envelope the whole ridge, RMS width 1/√12.
    let u = vec![0.5; s.len()];
    let r = ridge_line_shape(&s, &u, 0.5);
    assert_eq!((r.wavelength, r.wavelength_sign_changes), (None, None));
    assert!(rel(r.envelope_length.unwrap(), 1.0) < 1e-12);
    assert!(rel(r.envelope_rms.unwrap(), 1.0 / 12f64.sqrt()) < 1e-4);
    // A packet w = exp(−x²/2σ²) cos(kx), kσ ≫ 1: (∫w²)²/∫w⁴ = (π/4)σ² / ((3/8)√(π/2) σ) ≈ 1.671 σ.
    let sigma = 0.03;
    let p: Vec<f64> = s.iter().map(|x| (-(x - 0.4f64).powi(2) / (2.0 * sigma * sigma)).exp() * (80.0 * x).cos()).collect();
    let r = ridge_line_shape(&s, &p, 1.0);
    let env = r.envelope_length.unwrap();
    let expected = (std::f64::consts::PI / 4.0) / (0.375 * (std::f64::consts::PI / 2.0).sqrt()) * sigma;
    assert!(rel(env, expected) < 0.03, "{env} vs {expected}");
    assert!(rel(r.wavelength_sign_changes.unwrap(), 2.0 * std::f64::consts::PI / 80.0) < 0.05, "{r:?}");
    // A mode that hardly moves the line (10% rule): nothing.
    assert_eq!(ridge_line_shape(&s, &w, 20.0), Default::default());
}

#[test]
fn ridge_line_halves_locate_two_mirror_packets() {
    // Two packets 0.28 X from their vertices (s = 0.28 and 0.72), the second twice as large, on a
    // line without a node at the midpoint (as the resolved ridge): each half's centroid is its
    // packet's distance from that half's vertex, its envelope the one-packet value ≈ 1.671 σ, and
    // the shares of ∫w² are 1 : 4.
    let s: Vec<f64> = (0..600).map(|i| (i as f64 + 0.5) / 600.0).collect();
    let sigma = 0.03;
    let packet = |x: f64, c: f64| (-(x - c).powi(2) / (2.0 * sigma * sigma)).exp() * (200.0 * (x - c)).sin();
    let w: Vec<f64> = s.iter().map(|&x| packet(x, 0.28) - 2.0 * packet(1.0 - x, 0.28)).collect();
    let r = ridge_line_shape(&s, &w, 2.0);
    let one_packet = (std::f64::consts::PI / 4.0) / (0.375 * (std::f64::consts::PI / 2.0).sqrt()) * sigma;
    for h in 0..2 {
        assert!((r.half_positions[h].unwrap() - 0.28).abs() < 1e-3, "{r:?}");
        assert!(rel(r.half_envelopes[h].unwrap(), one_packet) < 0.03, "{r:?}");
    }
    assert!((r.half_shares[0] - 0.2).abs() < 1e-3 && (r.half_shares[1] - 0.8).abs() < 1e-3, "{r:?}");
    // The whole line's envelope counts both packets (more than one's); its RMS width their separation.
    assert!(r.envelope_length.unwrap() > 1.2 * one_packet, "{r:?}");
    // One packet only, in half B: half A has no centroid and no share.
    let b: Vec<f64> = s.iter().map(|&x| packet(1.0 - x, 0.1)).collect();
    let r = ridge_line_shape(&s, &b, 1.0);
    assert!(r.half_shares[0] < 1e-12 && (r.half_shares[1] - 1.0).abs() < 1e-12, "{r:?}");
    assert!((r.half_positions[1].unwrap() - 0.1).abs() < 1e-3, "{r:?}");
}

#[test]
fn parity_on_the_ridge_mesh_and_fits() {
    let ridge = RidgeConfig { lambda: 2e-3, resolution: 1, ..Default::default() }.build().unwrap();
    let sheet = ridge.model.sheet();
    let material = &sheet.mesh.material;
    let (mu, mv) = (mirror_map(material, 0).unwrap(), mirror_map(material, 1).unwrap());
    let area = &sheet.lumped_area;
    // u + 0.3uv² is odd under the vertex swap and even across the ridge, u² + v even under the
    // swap, v(1 + u) odd across the ridge and mixed under the swap.
    let odd: Vec<f64> = material.iter().map(|p| p[0] + 0.3 * p[0] * p[1] * p[1]).collect();
    let even: Vec<f64> = material.iter().map(|p| p[0] * p[0] + p[1]).collect();
    let across: Vec<f64> = material.iter().map(|p| p[1] * (1.0 + p[0])).collect();
    assert!((mirror_parity(&odd, area, &mu).unwrap() + 1.0).abs() < 1e-12);
    assert!((mirror_parity(&odd, area, &mv).unwrap() - 1.0).abs() < 1e-12);
    assert!((mirror_parity(&even, area, &mu).unwrap() - 1.0).abs() < 1e-12);
    assert!((mirror_parity(&across, area, &mv).unwrap() + 1.0).abs() < 1e-12);
    assert!(mirror_parity(&across, area, &mu).unwrap().abs() < 0.99);
    assert_eq!(Parity::of(Some(-0.95)), Parity::Odd);
    assert_eq!(Parity::of(Some(0.5)), Parity::Mixed);
    assert_eq!(Parity::of(None), Parity::Mixed);
    let (a, b) = linear_fit(&[0.0, 1.0, 2.0], &[1.0, 3.0, 5.0]).unwrap();
    assert!((a - 2.0).abs() < 1e-14 && (b - 1.0).abs() < 1e-14);
    assert_eq!(linear_fit(&[1.0, 1.0], &[0.0, 1.0]), None);
    let x = [0.01, 0.04, 0.09, 0.0];
    let y: Vec<f64> = x.iter().map(|a: &f64| 3.0 * a.sqrt()).collect();
    assert!((log_slope(&x, &y).unwrap() - 0.5).abs() < 1e-12, "σ̃ = 0 is left out");
    assert_eq!(equally_spaced(3), vec![0.0, 0.5, 1.0]);
}

/// The track at λ = 2e-3 on the coarsest mesh (421 nodes): Δ/Δ_c = 0, 0.5, 0.9, 0.99, 1.
fn track(metric: Metric) -> &'static (Ridge, ModeTrack) {
    static PLAIN: OnceLock<(Ridge, ModeTrack)> = OnceLock::new();
    static MASS: OnceLock<(Ridge, ModeTrack)> = OnceLock::new();
    let cell = if metric == Metric::Plain { &PLAIN } else { &MASS };
    cell.get_or_init(|| {
        let mut ridge = RidgeConfig { lambda: 2e-3, resolution: 1, ..Default::default() }.build().unwrap();
        let start = ridge.rest_guess();
        let settings = TrackSettings { modes: ModeSettings { count: 6, metric, ..Default::default() }, ..Default::default() };
        let (_, track) = track_load_path(
            &mut ridge,
            &start,
            SolveSettings::default(),
            LoadSettings::default(),
            &[0.0, 0.5, 0.9, 0.99, 1.0],
            &settings,
            &mut |_| {},
        )
        .unwrap();
        (ridge, track)
    })
}

#[test]
fn amplitude_stiffness_and_n_eff_are_as_defined() {
    for metric in [Metric::Plain, Metric::Mass] {
        let (_, t) = track(metric);
        for s in &t.states {
            for m in &s.modes {
                // K/C² = eigenvalue / C², C = max |w|.
                assert_eq!(m.amplitude_stiffness, m.eigenvalue / (m.amplitude * m.amplitude));
                // = vᵀHv/C² = (vᵀHv/|v|²)(|v|²/C²): the plain eigenvalue is K/C² over N_eff.
                assert!(rel(m.plain_rayleigh * m.n_eff, m.amplitude_stiffness) < 1e-8, "{m:?}");
                match metric {
                    Metric::Plain => {
                        assert!(rel(m.plain_rayleigh, m.eigenvalue) < 1e-8);
                        // |v| = 1: N_eff = 1/C².
                        assert!(rel(m.n_eff, 1.0 / (m.amplitude * m.amplitude)) < 1e-12);
                    }
                    Metric::Mass => assert!(rel(m.mass_rayleigh, m.eigenvalue) < 1e-8),
                }
                assert!(m.n_eff >= 1.0 && m.n_eff <= 421.0 * 3.0, "{m:?}");
            }
        }
    }
}

#[test]
fn the_softening_mode_goes_to_zero_at_the_threshold() {
    let (_, t) = track(Metric::Plain);
    assert_eq!(t.states.len(), 5);
    assert!(t.states.iter().all(|s| s.stable && s.negative_eigenvalues == Some(0)));
    assert!((t.states[4].delta - t.threshold.delta).abs() == 0.0 && t.states[4].sigma_tilde == 0.0);
    assert!(rel(t.states[2].delta_fraction, 0.9) < 1e-4, "{}", t.states[2].delta_fraction);
    // The lowest eigenvalue falls towards 0 as Δ → Δ_c.
    let lowest: Vec<f64> = t.states.iter().map(|s| s.modes[0].eigenvalue).collect();
    assert!(lowest.windows(2).skip(1).all(|p| p[1] < p[0]), "{lowest:?}");
    assert!(lowest[4] > 0.0 && lowest[4] < 0.1 * lowest[0], "{lowest:?}");
    // It belongs to the softening track, which is followed from the rest state, where it is not
    // the lowest: its eigenvalue and K/C² fall monotonically from Δ/Δ_c = 0.5 on.
    let soft = t.softening_track.unwrap();
    let path: Vec<_> = t.states.iter().map(|s| s.modes.iter().find(|m| m.track == soft).expect("tracked at every state")).collect();
    assert!(path[0].rank > 1, "at rest the buckling mode is not the lowest: {:?}", path[0]);
    assert!(path.windows(2).skip(1).all(|p| p[1].eigenvalue < p[0].eigenvalue && p[1].amplitude_stiffness < p[0].amplitude_stiffness));
    assert!(path[4].eigenvalue < 0.02 * path[0].eigenvalue, "{} vs {}", path[4].eigenvalue, path[0].eigenvalue);
    assert!(path.iter().skip(1).all(|m| m.overlap.unwrap() > 0.5));
    // It is odd under the vertex swap, lives on the ridge and has a wavelength along it.
    assert!(path.iter().all(|m| m.parity == Parity::Odd), "{:?}", path.iter().map(|m| m.parity_value).collect::<Vec<_>>());
    assert!(path[4].ridge_fraction > 0.8 && path[4].wavelength.is_some());
    // At the symmetric pre-buckled states every mode is even or odd.
    for s in &t.states {
        assert!(s.modes.iter().all(|m| m.parity_value.unwrap().abs() > 1.0 - 1e-6), "state {}", s.index);
    }
    // Its slopes: positive (softening), the K² slope and the cylinder estimate present.
    let sl = &t.slopes[soft - 1];
    assert_eq!(sl.track, soft);
    assert!(sl.eigenvalue_slope.unwrap() > 0.0 && sl.amplitude_stiffness_slope.unwrap() > 0.0, "{sl:?}");
    let exponent = sl.eigenvalue_exponent.unwrap();
    assert!(exponent > 0.2 && exponent < 1.5 && sl.cylinder_estimate.unwrap() > 0.0, "{sl:?}");
    // Metric independence at the threshold: where K → 0 the mode is H's near-null vector in
    // either metric, so K/C² agrees.
    let (_, tm) = track(Metric::Mass);
    let mm = tm.states[4].modes.iter().find(|m| m.track == tm.softening_track.unwrap()).unwrap();
    assert!(
        rel(mm.amplitude_stiffness, path[4].amplitude_stiffness) < 0.05,
        "{} vs {}",
        mm.amplitude_stiffness,
        path[4].amplitude_stiffness
    );
    assert!(rel(mm.plain_rayleigh, path[4].eigenvalue) < 0.05);
}

fn tmp(name: &str) -> std::path::PathBuf {
    common::scratch("test", name)
}

#[test]
fn modes_track_command_writes_the_table_and_summary() {
    let out = tmp("modes-track");
    let o = out.to_str().unwrap();
    // A single-state run first: its files are superseded by the track's.
    let r = ridgesim(&["modes", "--lambda", "2e-3", "--resolution", "1", "--count", "2", "--out", o]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(out.join("modes.csv").exists() && out.join("modes.vtu").exists());
    let r = ridgesim(&[
        "modes",
        "--track",
        "--lambda",
        "2e-3",
        "--resolution",
        "1",
        "--states",
        "4",
        "--count",
        "6",
        "--slope-window",
        "0.5",
        "--json",
        "--out",
        o,
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    for stale in ["modes.csv", "modes.csv.json", "modes.vtu"] {
        assert!(!out.join(stale).exists(), "{stale} of the earlier run left behind");
    }
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let stdout: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(s, stdout);
    let typed: ModeTrackSummary = serde_json::from_value(s.clone()).unwrap();
    assert_eq!(serde_json::to_value(&typed).unwrap(), s);
    assert_eq!(typed.config.resolution, 1);
    assert_eq!((typed.nodes, typed.modes.count, typed.states.len()), (421, 6, 4));
    assert_eq!(typed.fractions, vec![0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0]);
    assert_eq!(typed.ridgesim_version, ridgesim::VERSION);
    assert!(typed.threshold.delta > 0.0 && typed.softening_track.is_some());
    let soft = typed.slopes.iter().find(|t| Some(t.track) == typed.softening_track).unwrap();
    assert!(soft.amplitude_stiffness_slope.unwrap() > 0.0 && soft.points == 2, "{soft:?}");
    // The critical mode is that track's mode at the threshold, with the theory's scales.
    let c = typed.critical_mode.as_ref().expect("a critical mode at the threshold");
    let at_threshold = typed.states.last().unwrap();
    assert_eq!((Some(c.track), c.delta_fraction), (typed.softening_track, at_threshold.delta_fraction));
    assert_eq!((c.wavelength, c.parity, c.cylinder_estimate), (soft.wavelength, soft.parity, soft.cylinder_estimate));
    assert!(rel(c.critical_wavelength, 2.0 * std::f64::consts::PI * 2e-3f64.powf(2.0 / 3.0)) < 1e-12);
    assert!(rel(c.wavelength_over_critical.unwrap(), c.wavelength.unwrap() / c.critical_wavelength) < 1e-12);
    assert!((c.half_shares[0] + c.half_shares[1] - 1.0).abs() < 1e-9, "{c:?}");
    assert!(c.position.is_some_and(|p| p > 0.0 && p <= 0.5) && c.envelope.unwrap() > 0.0, "{c:?}");
    // A symmetric sheet's mode (even or odd) has mirror halves: equal shares and positions.
    assert!((c.half_shares[0] - 0.5).abs() < 1e-6 && (c.half_positions[0].unwrap() - c.half_positions[1].unwrap()).abs() < 1e-6, "{c:?}");
    assert!(String::from_utf8_lossy(&r.stderr).contains("critical mode") || s["critical_mode"].is_object());
    for key in ["sigma_tilde", "sigma_tilde_stress", "amplitude_stiffness", "n_eff", "cylinder_estimate"] {
        assert!(s["definitions"][key].is_string(), "{key}");
    }
    assert!(s["theory"]["short_mode_stiffness"].is_number());
    // The table: the documented columns, one row per state × mode.
    let csv = std::fs::read_to_string(out.join("modes_track.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), COLUMNS.join(","));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 4 * 6);
    assert!(rows.iter().all(|r| r.len() == COLUMNS.len()));
    let col = |name: &str| COLUMNS.iter().position(|c| *c == name).unwrap();
    assert!(rows.iter().all(|r| ["even", "odd", "mixed"].contains(&r[col("parity")])));
    assert!(rows.iter().all(|r| r[col("amplitude_stiffness")].parse::<f64>().unwrap() > 0.0));
    assert_eq!(rows[0][col("sigma_tilde")], "1.0");
    assert_eq!(rows[23][col("sigma_tilde")], "0.0");
    // Its sidecar describes every column with a unit.
    let side: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("modes_track.csv.json")).unwrap()).unwrap();
    assert_eq!(side["rows"], 24);
    let cols = side["columns"].as_array().unwrap();
    assert_eq!(cols.len(), COLUMNS.len());
    for c in cols {
        assert!(c["unit"].is_string() && c["description"].is_string(), "{c}");
    }
    assert_eq!(side["context"]["config"]["lambda"], 2e-3);
    // A plain run afterwards removes the track's table again.
    let r = ridgesim(&["modes", "--lambda", "2e-3", "--resolution", "1", "--count", "2", "--out", o]);
    assert!(r.status.success());
    assert!(!out.join("modes_track.csv").exists() && !out.join("modes_track.csv.json").exists());
}

#[test]
fn modes_track_rejects_bad_options_with_exit_2() {
    let out = tmp("modes-track-bad");
    let o = out.to_str().unwrap();
    for (args, field) in [
        (vec!["--track", "--states", "1"], "states"),
        (vec!["--track", "--states", "101"], "states"),
        (vec!["--track", "--fractions", "0.5"], "fractions"),
        (vec!["--track", "--fractions", "0,0.5,0.2"], "fractions"),
        (vec!["--track", "--fractions", "0,0.5,0.5"], "fractions"),
        (vec!["--track", "--fractions", "0,1.5"], "fractions"),
        (vec!["--track", "--fractions", "-0.1,1"], "fractions"),
        (vec!["--track", "--fractions", "0,nan"], "fractions"),
        (vec!["--track", "--slope-window", "0"], "slope-window"),
        (vec!["--track", "--slope-window", "1.5"], "slope-window"),
        (vec!["--track", "--min-overlap", "0"], "min-overlap"),
        (vec!["--track", "--min-overlap", "2"], "min-overlap"),
        (vec!["--track", "--count", "0"], "count"),
        (vec!["--track", "--delta", "1e-3"], "delta"),
        (vec!["--track", "--load", "1e-12"], "load"),
        (vec!["--states", "4"], "track"),
        (vec!["--fractions", "0,1"], "track"),
    ] {
        let mut full = vec!["modes", "--lambda", "2e-3", "--resolution", "1"];
        full.extend(&args);
        full.extend(["--out", o]);
        let r = ridgesim(&full);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(field), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?}: bad input must write nothing");
    }
}
