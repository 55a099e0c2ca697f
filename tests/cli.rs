//! The command line: outputs, keys scripts rely on, and bad input (exit code 2, one line).

mod common;
use common::ridgesim;

fn tmp(name: &str) -> std::path::PathBuf {
    common::scratch("test", name)
}

#[test]
fn bad_options_exit_2_with_a_one_line_error_naming_the_option() {
    let out = tmp("bad");
    let o = out.to_str().unwrap();
    for (args, field) in [
        (vec!["mesh", "--lambda", "0", "--out", o], "lambda"),
        (vec!["mesh", "--lambda", "-1e-3", "--out", o], "lambda"),
        (vec!["mesh", "--lambda", "NaN", "--out", o], "lambda"),
        (vec!["mesh", "--dihedral", "200", "--out", o], "dihedral"),
        (vec!["mesh", "--resolution", "0", "--out", o], "resolution"),
        (vec!["mesh", "--flanks", "medium", "--out", o], "flanks"),
        (vec!["relax", "--lambda", "0", "--out", o], "lambda"),
        (vec!["relax", "--method", "sgd", "--out", o], "method"),
        (vec!["relax", "--tolerance", "-1", "--out", o], "tolerance"),
        (vec!["energy", "--mesh", "/nonexistent.vtu"], "nonexistent"),
    ] {
        let r = ridgesim(&args);
        assert_eq!(r.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(field), "{args:?}: {err}");
        assert!(!err.contains("panicked"));
    }
}

#[test]
fn mesh_without_out_prints_the_summary_and_writes_nothing() {
    let here = tmp("mesh-no-out");
    std::fs::create_dir_all(&here).unwrap();
    let r = std::process::Command::new(env!("CARGO_BIN_EXE_ridgesim"))
        .args(["mesh", "--lambda", "5.6e-4", "--ridge-cells", "8", "--json"])
        .current_dir(&here)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert!(j["cells_per_wavelength"].as_f64().unwrap() >= 8.0, "{j}");
    assert_eq!(j["nodes"].as_u64(), Some(15186), "the resolved ridge at 5.6e-4, n = 8 (README's table)");
    assert!(j["mesh_file"].is_null());
    assert_eq!(std::fs::read_dir(&here).unwrap().count(), 0, "nothing written without --out");
}

#[test]
fn mesh_then_energy_round_trip() {
    let out = tmp("mesh");
    let r = ridgesim(&["mesh", "--lambda", "1e-2", "--resolution", "1", "--out", out.to_str().unwrap(), "--json"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    for key in ["nodes", "triangles", "min_spacing", "max_spacing", "worst_neighbour_ratio", "ridgesim_version", "config"] {
        assert!(!j[key].is_null(), "missing {key}");
    }
    let vtu = out.join("mesh.vtu");
    let r = ridgesim(&["energy", "--mesh", vtu.to_str().unwrap(), "--lambda", "1e-2", "--json"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let e: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    // The sharp fold is an isometry: no stretching; bending only.
    assert!(e["energy"]["stretching"].as_f64().unwrap() < 1e-12);
    assert!(e["energy"]["bending"].as_f64().unwrap() > 1.0);
    assert!(e["gradient_norm"].as_f64().unwrap() > 0.0);
    // A truncated file is a clear error, exit 2.
    let text = std::fs::read_to_string(&vtu).unwrap();
    let cut = out.join("cut.vtu");
    std::fs::write(&cut, &text[..text.len() / 2]).unwrap();
    let r = ridgesim(&["energy", "--mesh", cut.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("cut.vtu"));
}

#[test]
fn relax_writes_a_certified_summary_and_the_sheet() {
    let out = tmp("relax");
    let r = ridgesim(&["relax", "--lambda", "1e-2", "--resolution", "1", "--out", out.to_str().unwrap(), "--json"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    for key in [
        "lambda",
        "dihedral_deg",
        "flanks",
        "nodes",
        "triangles",
        "vertex_distance",
        "gradient_norm",
        "stable",
        "iterations",
        "seconds",
        "ridgesim_version",
    ] {
        assert!(!j[key].is_null(), "missing {key}");
    }
    for key in ["bending", "stretching", "potential", "total"] {
        assert!(j["energy"][key].is_number(), "missing energy.{key}");
    }
    assert_eq!(j["stable"], true);
    let on_disk: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(on_disk["energy"], j["energy"]);
    let vtu = ridgesim::io::vtu::read_vtu(&out.join("sheet.vtu")).unwrap();
    for f in ["bending_density", "stretching_density", "energy_density", "strain", "curvature"] {
        assert!(vtu.cell_array(f).is_some(), "missing cell field {f}");
    }
    assert!(vtu.point_array("displacement").is_some());
    assert!(vtu.metadata.iter().any(|(k, v)| k == "summary" && v.contains("ridgesim_version")));
}

#[test]
fn relax_that_cannot_converge_says_so_and_still_writes_its_state() {
    let out = tmp("noconv");
    let r =
        ridgesim(&["relax", "--lambda", "1e-2", "--resolution", "1", "--max-iterations", "2", "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains("not a result"));
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(j["converged"], false);
    assert_eq!(j["stable"], false);
}

#[test]
fn a_failed_continuation_still_writes_the_target_mesh_state() {
    // Resolution 4 relaxes on resolution 2 first; two iterations are not enough for either.
    let out = tmp("cont");
    let r =
        ridgesim(&["relax", "--lambda", "1e-2", "--resolution", "4", "--max-iterations", "2", "--out", out.to_str().unwrap(), "--quiet"]);
    assert_eq!(r.status.code(), Some(1), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(!String::from_utf8_lossy(&r.stderr).contains("panicked"));
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(j["converged"], false);
    assert_eq!(j["resolution"], 4);
}

#[test]
fn thin_sheets_start_from_a_relaxed_thicker_one_and_land_lower() {
    // Below λ = 8e-6 relax starts from the ridge relaxed at 2.2λ (thickness continuation). On the
    // coarsest mesh at λ = 7e-6 the direct start falls into a metastable state (E ≈ 66.7); the
    // continued one reaches the lower minimum (≈ 53.1). Both are certified.
    let energy = |extra: &[&str], name: &str| {
        let out = tmp(name);
        let mut args = vec!["relax", "--lambda", "7e-6", "--resolution", "1", "--json", "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        let r = ridgesim(&args);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
        assert_eq!(j["stable"], true);
        j["energy"]["total"].as_f64().unwrap()
    };
    let continued = energy(&[], "thin-continued");
    let direct = energy(&["--no-continuation"], "thin-direct");
    assert!(continued < 0.9 * direct, "continued {continued} vs direct {direct}");
}

/// `ridgesim relax --lambda L --resolution N --json` with `extra`, into a scratch directory `name`:
/// its summary, asserted successful and certified.
fn certified_relax(lambda: &str, resolution: &str, extra: &[&str], name: &str) -> serde_json::Value {
    let out = tmp(name);
    let mut args = vec!["relax", "--lambda", lambda, "--resolution", resolution, "--json", "--quiet", "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let r = ridgesim(&args);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(j["stable"], true);
    j
}

#[test]
fn the_continuation_options_are_applied_and_recorded() {
    // --chain-resolution runs the whole thickness chain (the target λ included) on that
    // resolution and finishes on the target mesh; --stage-mesh and --lambda-step shape the chain.
    // Each result is certified and records the strategy that made it. A chain on resolution 1 is
    // coarse at λ = 7e-6: with the displacement tangent it lands on the higher certified state
    // (E ≈ 53.1, as the direct start on resolution 1 does); the mixed tangent (the default)
    // stays on the lower one (measured 43.25297 against 43.25282 staged: a neighbouring minimum).
    let run = |extra: &[&str], name: &str| {
        let j = certified_relax("7e-6", "2", extra, name);
        assert_eq!(j["resolution"], 2);
        j
    };
    let chained = run(&["--chain-resolution", "1"], "chain-1");
    assert_eq!(chained["solver"]["continuation"]["chain_resolution"], 1);
    assert_eq!(chained["solver"]["settings"]["tangent"], "mixed");
    let chained_displacement = run(&["--chain-resolution", "1", "--tangent", "displacement"], "chain-1-displacement");
    assert_eq!(chained_displacement["solver"]["settings"]["tangent"], "displacement");
    let staged = run(&["--stage-mesh", "default", "--lambda-step", "3"], "stage-default");
    assert_eq!(staged["solver"]["continuation"]["stage_mesh"], "default");
    assert_eq!(staged["solver"]["continuation"]["thickness"]["step"], 3.0);
    assert!(staged["solver"]["continuation"]["chain_resolution"].is_null());
    let e = |j: &serde_json::Value| j["energy"]["total"].as_f64().unwrap();
    let (e_chain, e_chain_displacement, e_staged) = (e(&chained), e(&chained_displacement), e(&staged));
    assert!(e_staged < 45.0 && e_chain_displacement > 1.1 * e_staged, "chain {e_chain_displacement} vs staged {e_staged}");
    assert!((e_chain - e_staged).abs() < 1e-4 * e_staged, "mixed chain {e_chain} vs staged {e_staged}");
}

#[test]
fn the_secant_predictor_of_the_thickness_chain_keeps_the_minimum_and_is_recorded() {
    // λ = 3e-6 goes 1.45e-5 → 6.6e-6 → 3e-6: the last stage has two stages before it, so the
    // secant predictor applies there. With half a step (the default) the chain reaches the same
    // certified minimum as without it; the full step lands on another one on this coarse mesh.
    let run = |extra: &[&str], name: &str| certified_relax("3e-6", "1", extra, name);
    let plain = run(&["--stage-secant", "0"], "secant-0");
    let standard = run(&[], "secant-default");
    let full = run(&["--stage-secant", "1"], "secant-1");
    assert_eq!(plain["solver"]["continuation"]["thickness"]["secant"], 0.0);
    assert_eq!(standard["solver"]["continuation"]["thickness"]["secant"], 0.5);
    let e = |j: &serde_json::Value| j["energy"]["total"].as_f64().unwrap();
    let (e_plain, e_standard, e_full) = (e(&plain), e(&standard), e(&full));
    assert!((e_standard - e_plain).abs() <= 1e-10 * e_plain, "secant ½ {e_standard} vs none {e_plain}");
    // Measured: 63.90996039798 (none, ½) vs 63.91031908656 (1): a different certified state.
    assert!((e_full - e_plain).abs() > 1e-6 * e_plain, "secant 1 {e_full} vs none {e_plain}");
}

#[test]
fn an_interrupted_sweep_resumes_from_its_written_rows() {
    let out = tmp("sweep-resume");
    let o = out.to_str().unwrap();
    let first = ridgesim(&["relax", "--sweep", "--resolution", "1", "--lambdas", "1e-3", "--no-refine", "--out", o]);
    assert!(first.status.success(), "{}", String::from_utf8_lossy(&first.stderr));
    let row = |text: &str| -> serde_json::Value { serde_json::from_str::<serde_json::Value>(text).unwrap()["rows"][0].clone() };
    let before = row(&std::fs::read_to_string(out.join("sweep.json")).unwrap());
    // Extended by a second λ with --resume: the first row is reused as it was, the second computed.
    let second = ridgesim(&["relax", "--sweep", "--resolution", "1", "--lambdas", "1e-3,3e-4", "--no-refine", "--resume", "--out", o]);
    assert!(second.status.success(), "{}", String::from_utf8_lossy(&second.stderr));
    assert!(String::from_utf8_lossy(&second.stderr).contains("resumed"));
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(j["rows"].as_array().unwrap().len(), 2);
    assert_eq!(j["rows"][0], before);
    assert!(j["fit"]["exponent_b"].as_f64().unwrap() < 0.0);
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3);
    // Typed: the summary reads back as a SweepSummary, and the resumed row is bit-identical.
    let typed: ridgesim::experiment::sweep::SweepSummary = serde_json::from_value(j.clone()).unwrap();
    let earlier: ridgesim::experiment::sweep::SweepRow = serde_json::from_value(before).unwrap();
    assert_eq!(typed.rows[0].energy.total.to_bits(), earlier.energy.total.to_bits());
    assert_eq!(typed.rows[0], earlier);
    // Another tolerance is another study: nothing is resumed.
    let third = ridgesim(&[
        "relax",
        "--sweep",
        "--resolution",
        "1",
        "--lambdas",
        "1e-3",
        "--no-refine",
        "--resume",
        "--tolerance",
        "1e-6",
        "--out",
        o,
    ]);
    assert!(third.status.success(), "{}", String::from_utf8_lossy(&third.stderr));
    assert!(!String::from_utf8_lossy(&third.stderr).contains("resumed"));
    // A truncated sweep.json is an error under --resume, never silently dropped.
    let text = std::fs::read_to_string(out.join("sweep.json")).unwrap();
    std::fs::write(out.join("sweep.json"), &text[..text.len() / 2]).unwrap();
    let fourth = ridgesim(&["relax", "--sweep", "--resolution", "1", "--lambdas", "1e-3", "--no-refine", "--resume", "--out", o]);
    assert_eq!(fourth.status.code(), Some(2), "{}", String::from_utf8_lossy(&fourth.stderr));
    assert!(String::from_utf8_lossy(&fourth.stderr).contains("sweep.json"));
}

#[test]
fn the_default_resolution_follows_lambda_below_5e_6() {
    // 4 over the paper's range and down to 5e-6, then finer (6 at 1e-6) so that one more
    // refinement changes the energy by < 1% (measured: the mesh error falls like N⁻², its
    // prefactor grows like λ^−0.86).
    for (lambda, n) in [(1e-2, 4), (1.25e-3, 4), (1.77e-5, 4), (5e-6, 4), (2e-6, 5), (1e-6, 6)] {
        assert_eq!(ridgesim::default_resolution(lambda), n, "λ = {lambda}");
    }
    let out = tmp("auto-resolution");
    let r = ridgesim(&["mesh", "--lambda", "1e-6", "--json", "--out", out.to_str().unwrap()]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(j["config"]["resolution"].as_u64().or(j["resolution"].as_u64()), Some(6), "{j}");
}
