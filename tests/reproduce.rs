//! `ridgesim reproduce --smoke` end to end: every study runs into its store, the report carries
//! the claims table and at least eight figures (PNG and SVG), the claims parse, a rerun
//! computes nothing and rewrites the report byte for byte, and bad options exit 2 with nothing
//! written. (The smoke scale's numbers are not the paper's; `--quick` is the reproduction,
//! too slow for a test.)

use std::path::PathBuf;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_ridgesim");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ridgesim-reproduce-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn smoke_reproduction_writes_the_report_and_reruns_identically() {
    let out = tmp("smoke");
    let run = || Command::new(BIN).args(["reproduce", "--smoke", "--quiet", "--out"]).arg(&out).output().expect("runs ridgesim");
    let first = run();
    let stdout = String::from_utf8_lossy(&first.stdout);
    assert!(first.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&first.stderr));
    assert!(stdout.contains("0 failed"), "{stdout}");

    let report = std::fs::read_to_string(out.join("REPORT.md")).expect("REPORT.md");
    assert!(report.contains("| # | quantity | paper | ridgesim | rel. diff. | band | verdict | study |"), "the claims table");
    let figures: Vec<&str> = report.lines().filter(|l| l.starts_with("![")).collect();
    assert!(figures.len() >= 8, "at least eight figures, got {}", figures.len());
    for line in &figures {
        let file = line.split("](").nth(1).and_then(|r| r.strip_suffix(')')).expect("a link");
        let png = std::fs::read(out.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(&png[1..4], b"PNG", "{file} is a PNG");
        let svg = out.join(file).with_extension("svg");
        if !file.contains("fig_sheet") {
            assert!(std::fs::read_to_string(&svg).is_ok_and(|t| t.contains("<svg")), "{} beside it", svg.display());
        }
    }

    let claims: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("claims.json")).unwrap()).unwrap();
    let claims = claims.as_array().expect("a list of claims");
    assert!(claims.len() >= 20, "{} claims", claims.len());
    for c in claims {
        let verdict = c["verdict"].as_str().unwrap();
        assert!(["pass", "fail", "info", "missing"].contains(&verdict), "{c}");
        if verdict == "pass" || verdict == "fail" {
            assert!(c["value"].is_number(), "a graded claim carries its value: {c}");
        }
    }
    // The resting study is measured at every scale, and its exponent is close to the paper's
    // even on thick sheets (b ≈ −0.31 for λ = 8e-4 … 2e-3 at resolution 1).
    let rest = claims.iter().find(|c| c["id"] == "rest_exponent").expect("rest_exponent");
    assert!(claims.iter().any(|c| c["id"] == "alpha_exponent_outside_vertex_cores"), "the vertex-core split of the angle study");
    let b = rest["value"].as_f64().expect("measured");
    assert!((-0.40..=-0.25).contains(&b), "E₀ ∝ λ^{b}");

    let csv = std::fs::read_to_string(out.join("claims.csv")).unwrap();
    assert_eq!(csv.lines().count(), claims.len() + 1, "one CSV row per claim");
    let plan = std::fs::read_to_string(out.join("studies/thickness/plan.toml")).expect("each store keeps its plan");
    assert!(plan.contains("kind = \"buckle\""), "{plan}");

    // Rerun: nothing recomputed, the same report.
    let second = run();
    let stdout = String::from_utf8_lossy(&second.stdout);
    assert!(second.status.success(), "{stdout}");
    assert!(stdout.contains(" 0 cases computed"), "{stdout}");
    assert_eq!(std::fs::read_to_string(out.join("REPORT.md")).unwrap(), report, "a rerun rewrites the report byte for byte");
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn conflicting_scales_are_bad_input_and_write_nothing() {
    let out = tmp("bad");
    let o = Command::new(BIN).args(["reproduce", "--smoke", "--quick", "--out"]).arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--quick"), "names the option");
    let o = Command::new(BIN).args(["reproduce", "--threads", "0", "--out"]).arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(!out.exists(), "nothing written");
}

#[test]
fn a_second_reproduce_into_the_same_directory_is_refused() {
    let out = tmp("locked");
    let lock = ridgesim::io::lock_dir(&out, ".reproduce.lock").unwrap().expect("free");
    let o = Command::new(BIN).args(["reproduce", "--smoke", "--quiet", "--out"]).arg(&out).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("another ridgesim reproduce"), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!out.join("studies").exists(), "nothing computed");
    drop(lock);
    std::fs::remove_dir_all(&out).unwrap();
}
