//! Experiments across thicknesses (issue 4): the collapse of rescaled bisector profiles.

use ridgesim::experiment::{CollapseCurve, spread};
use std::process::Command;

fn curve(lambda: f64, factor: f64) -> CollapseCurve {
    let v: Vec<f64> = (0..50).map(|i| i as f64 * 0.05).collect();
    CollapseCurve {
        lambda,
        scaled_delta: 0.3,
        delta: 0.0,
        load: 0.0,
        energy: 0.0,
        curvature_scaled: v.iter().map(|x| factor / (1.0 + x * x)).collect(),
        v_scaled: v,
    }
}

#[test]
fn spread_is_zero_for_identical_curves_and_the_relative_gap_otherwise() {
    let (a, b) = (curve(1e-3, 1.0), curve(5e-4, 1.0));
    let (max, at_ridge) = spread(&[&a, &b], 0.0, 2.0, 100);
    assert!(max < 1e-14 && at_ridge < 1e-14);
    // Curves 20% apart everywhere: (1.2 − 1)/1.1 at every v.
    let c = curve(2.5e-4, 1.2);
    let (max, at_ridge) = spread(&[&a, &c], 0.5, 2.0, 100);
    assert!((max - 0.2 / 1.1).abs() < 1e-12 && (at_ridge - 0.2 / 1.1).abs() < 1e-12, "{max} {at_ridge}");
}

#[test]
fn collapse_command_writes_profiles_and_spreads() {
    let out = std::env::temp_dir().join(format!("ridgesim-collapse-{}", std::process::id()));
    let r = Command::new(env!("CARGO_BIN_EXE_ridgesim"))
        .args(["collapse", "--resolution", "1", "--lambdas", "1.25e-3,5e-4", "--scaled", "0.125", "--json", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let states = j["states"].as_array().unwrap();
    assert_eq!(states.len(), 2);
    for s in states {
        let l = s["lambda"].as_f64().unwrap();
        let scaled = s["delta"].as_f64().unwrap() * l.powf(-2.0 / 3.0);
        assert!((scaled - 0.125).abs() < 1e-3, "Δλ^(-2/3) = {scaled}");
    }
    // Rescaled profiles of λ 2.5× apart agree to within 25% on the coarsest mesh (≈ 12% measured).
    let spread = j["spreads"][0]["max_relative_spread"].as_f64().unwrap();
    assert!(spread < 0.25, "spread {spread}");
    let csv = std::fs::read_to_string(out.join("collapse.csv")).unwrap();
    assert!(csv.starts_with("lambda,scaled_delta,v_scaled,curvature_scaled\n") && csv.lines().count() > 20);
    // Bad input: exit 2 naming the option.
    let bad =
        Command::new(env!("CARGO_BIN_EXE_ridgesim")).args(["collapse", "--scaled", "0", "--out", out.to_str().unwrap()]).output().unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("scaled"));
}
