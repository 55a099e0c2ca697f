//! The README's exit-code table, one case per class and command: 0 = a result, 1 = the
//! computation failed, 2 = bad input (one line naming the option, nothing written), 3 = I/O
//! failure. Plus reruns: the same command twice gives bit-identical numbers.

mod common;
use common::ridgesim;

use std::path::Path;

fn tmp(name: &str) -> std::path::PathBuf {
    common::scratch("exit", name)
}

fn is_empty_or_missing(dir: &Path) -> bool {
    std::fs::read_dir(dir).map_or(true, |mut d| d.next().is_none())
}

#[test]
fn bad_input_exits_2_before_any_computation_naming_the_option() {
    let out = tmp("bad");
    let o = out.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["theory", "--radius", "-1", "--thickness", "0.1"], "radius"),
        (vec!["relax", "--tolerance", "1e300"], "tolerance"),
        (vec!["relax", "--tolerance", "0"], "tolerance"),
        (vec!["relax", "--max-iterations", "-5"], "max-iterations"),
        (vec!["relax", "--max-iterations", "0"], "max-iterations"),
        (vec!["relax", "--threads", "0"], "threads"),
        (vec!["relax", "--threads", "100000"], "threads"),
        (vec!["relax", "--resume"], "resume"),
        (vec!["relax", "--no-refine"], "no-refine"),
        (vec!["relax", "--lambdas", "1e-3"], "lambdas"),
        (vec!["relax", "--sweep", "--lambdas", "1e-3,1e-3"], "lambdas"),
        (vec!["relax", "--sweep", "--lambdas", "1e-3,0"], "lambdas"),
        (vec!["relax", "--start", "inward"], "start"),
        (vec!["relax", "--method", "sgd"], "method"),
        (vec!["relax", "--time-limit", "-1"], "time-limit"),
        (vec!["relax", "--flanks", "medium"], "flanks"),
        (vec!["buckle", "--seed", "3"], "seed"),
        (vec!["buckle", "--start", "both"], "start"),
        (vec!["buckle", "--growth", "1"], "growth"),
        (vec!["buckle", "--threshold-tolerance", "2"], "threshold-tolerance"),
        (vec!["buckle", "--imperfection", "-1"], "imperfection"),
        (vec!["buckle", "--at-delta", "1e-3,-1e-3"], "at-delta"),
        (vec!["buckle", "--at-delta", "1e-3,1e-3"], "at-delta"),
        (vec!["buckle", "--modes", "65"], "modes"),
        (vec!["buckle", "--max-steps", "-1"], "max-steps"),
        (vec!["collapse", "--lambdas", "1e-3,1e-3"], "lambdas"),
        (vec!["collapse", "--scaled", "0.2,-0.1"], "scaled"),
        (vec!["collapse", "--v-max", "0.1"], "v-max"),
        (vec!["collapse", "--threads", "0"], "threads"),
        (vec!["theory"], "lambda"),
        (vec!["theory", "--lambda", "0"], "lambda"),
        (vec!["theory", "--radius", "1", "--thickness", "2"], "thickness"),
        (vec!["theory", "--lambda", "1e-3", "--nu", "0.6"], "nu"),
    ];
    for (mut args, field) in cases {
        if args[0] != "theory" {
            args.extend(["--out", o]);
        }
        let r = ridgesim(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(field), "{args:?} should name {field}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(is_empty_or_missing(&out), "{args:?} wrote into {o}");
    }
}

#[test]
fn each_failure_class_has_its_exit_code() {
    // 0: a certified result.
    let ok = tmp("ok");
    let r = ridgesim(&["relax", "--lambda", "1e-2", "--resolution", "1", "--quiet", "--out", ok.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(0), "{}", String::from_utf8_lossy(&r.stderr));
    // 1: the computation failed (no convergence in 2 iterations; never buckles in 1 load step).
    let failed = tmp("failed");
    let f = failed.to_str().unwrap();
    let r = ridgesim(&["relax", "--resolution", "1", "--max-iterations", "2", "--no-continuation", "--quiet", "--out", f]);
    assert_eq!(r.status.code(), Some(1), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(String::from_utf8_lossy(&r.stderr).contains("not a result"));
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(failed.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["converged"], false);
    let r = ridgesim(&["buckle", "--lambda", "1e-2", "--resolution", "1", "--max-steps", "1", "--quiet", "--out", f]);
    assert_eq!(r.status.code(), Some(1), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(String::from_utf8_lossy(&r.stderr).contains("did not buckle"));
    // 3: I/O failure — an output directory that cannot be created (its parent is a file),
    // found before any computation.
    let file = tmp("file");
    std::fs::write(&file, b"not a directory").unwrap();
    let inside = file.join("out");
    for cmd in ["relax", "buckle", "collapse", "mesh"] {
        let r = ridgesim(&[cmd, "--resolution", "1", "--out", inside.to_str().unwrap()]);
        assert_eq!(r.status.code(), Some(3), "{cmd}: {}", String::from_utf8_lossy(&r.stderr));
        assert!(String::from_utf8_lossy(&r.stderr).contains(file.to_str().unwrap()), "the error names the path");
    }
    // 2 for an input file that is not a mesh.
    let r = ridgesim(&["energy", "--mesh", file.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(2), "{}", String::from_utf8_lossy(&r.stderr));
}

fn energy_bits(args: &[&str], name: &str) -> (u64, u64, serde_json::Value) {
    let out = tmp(name);
    let mut all = args.to_vec();
    all.extend(["--quiet", "--json", "--out", out.to_str().unwrap()]);
    let r = ridgesim(&all);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let e = j["energy"]["total"].as_f64().unwrap();
    let g = j["gradient_norm"].as_f64().unwrap();
    (e.to_bits(), g.to_bits(), j)
}

#[test]
fn reruns_are_bit_identical_and_thread_counts_agree() {
    let args = ["relax", "--resolution", "2", "--threads", "1"];
    let (e1, g1, _) = energy_bits(&args, "rerun-a");
    let (e2, g2, _) = energy_bits(&args, "rerun-b");
    assert_eq!((e1, g1), (e2, g2), "the same command twice gives the same bits");
    let (e3, _, j) = energy_bits(&["relax", "--resolution", "2", "--threads", "2"], "rerun-c");
    assert_eq!(j["solver"]["settings"]["threads"], 2);
    let (a, b) = (f64::from_bits(e1), f64::from_bits(e3));
    assert!((a - b).abs() <= 1e-12 * a.abs(), "1 vs 2 threads: {a} vs {b}");
}

#[test]
fn theory_gives_the_classical_cylinder_numbers() {
    let r = ridgesim(&["theory", "--radius", "100", "--thickness", "1", "--json"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    // γ_cl = h/(R√(3(1−ν²))) = 0.01·√(3/8) at ν = 1/3.
    let g = j["classical_strain"].as_f64().unwrap();
    assert!((g - 0.01 * (3.0f64 / 8.0).sqrt()).abs() < 1e-15, "{g}");
    let r = ridgesim(&["theory", "--lambda", "1e-3", "--json"]);
    let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    // The ridge's cylinder: R = λ^{1/3}/0.5 = 0.2, h = √(32/3)·1e-3; γ_cl = 0.01 exactly.
    assert!((j["classical_strain"].as_f64().unwrap() - 0.01).abs() < 1e-14);
    assert!((j["ridge"]["shortest_wavelength"].as_f64().unwrap() - 2.0 * std::f64::consts::PI * 1e-2).abs() < 1e-12);
}

/// Output that cannot be written is an I/O failure, not a panic (issue 32 item 5): a full
/// stdout exits 3 with one line naming the write; a closed pipe, whose reader wanted no more
/// (`ridgesim theory | head -c 1`), exits 0.
#[test]
fn a_full_or_closed_stdout_is_an_io_failure_not_a_panic() {
    use std::process::{Command, Stdio};
    let bin = env!("CARGO_BIN_EXE_ridgesim");
    for args in [vec!["theory", "--lambda", "1e-3"], vec!["config", "--print", "relax"], vec!["mesh", "--resolution", "1", "--json"]] {
        let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
        let r = Command::new(bin).args(&args).stdout(full).output().unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(3), "{args:?} into /dev/full: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains("writing the output") && !err.contains("panicked"), "{args:?}: {err}");

        let mut child = Command::new(bin).args(&args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
        drop(child.stdout.take());
        let r = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(0), "{args:?} into a closed pipe: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}
