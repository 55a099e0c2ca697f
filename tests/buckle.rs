//! Loading and buckling (issue 4) on a coarse mesh: the threshold, the energy jump and the new
//! ridge, against docs/model.md §9 with the tolerances.

use std::process::Command;

#[test]
fn the_ridge_buckles_like_the_paper_says() {
    let out = std::env::temp_dir().join(format!("ridgesim-buckle-{}", std::process::id()));
    let r = Command::new(env!("CARGO_BIN_EXE_ridgesim"))
        .args(["buckle", "--lambda", "1.25e-3", "--resolution", "1", "--at-delta", "5e-4,2e-3", "--json", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let j: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    let get = |path: &[&str]| path.iter().fold(&j, |v, k| &v[*k]).as_f64().unwrap_or_else(|| panic!("missing {path:?}"));
    // E_c/E₀ in [1.1, 1.35] (paper ≈ 1.2).
    let ratio = get(&["energy_ratio"]);
    assert!((1.1..=1.35).contains(&ratio), "E_c/E_0 = {ratio}");
    // The first buckled state is lower in energy and its ridge-line strain has collapsed.
    assert!(get(&["buckled_state", "energy"]) < get(&["threshold", "energy"]));
    assert!(get(&["buckled_state", "ridge_strain_mid"]).abs() < 0.3 * get(&["threshold", "ridge_strain_mid"]).abs());
    // The new ridge between 0.3 and 0.5 of the ridge length from a vertex (paper ≈ 2/5).
    let pos = get(&["buckle_position"]);
    assert!((0.3..=0.5).contains(&pos), "buckle position {pos}");
    // One new ridge across the original one, about a ridge width long (paper §4.2 at this λ;
    // the coarse mesh resolves the resting width to ~0.2 X, the default mesh to 0.35 X).
    let nr = &j["new_ridges"];
    assert_eq!(nr["count"].as_u64(), Some(1), "new ridges {nr}");
    let length = nr["ridges"][0]["length"].as_f64().unwrap() / get(&["rest", "ridge_width"]);
    assert!((0.5..=2.5).contains(&length), "new ridge {length} ridge widths long");
    // buckled.vtu carries the change of C_uu and the new ridge's triangles, for ParaView.
    let vtu = ridgesim::io::vtu::read_vtu(&out.join("buckled.vtu")).unwrap();
    let labels = &vtu.cell_array("new_ridge").expect("new_ridge cell field").values;
    let tris = nr["ridges"][0]["triangles"].as_u64().unwrap() as usize;
    assert_eq!(labels.iter().filter(|&&l| l == 1.0).count(), tris);
    assert!(vtu.cell_array("curvature_uu_change").is_some_and(|a| a.values.len() == vtu.triangles.len()));
    // The threshold is refined to the requested precision and is a certified stable state whose
    // lowest eigenvalue has fallen towards zero.
    assert!(get(&["threshold", "load_precision"]) <= 1.001e-3);
    let path = std::fs::read_to_string(out.join("path.csv")).unwrap();
    let rows: Vec<Vec<&str>> = path.lines().skip(1).map(|l| l.split(',').collect()).collect();
    let rest_eig: f64 = rows[0][5].parse().unwrap();
    let th_eig = get(&["threshold", "lowest_eigenvalue"]);
    assert!(th_eig > 0.0 && th_eig < 0.2 * rest_eig, "lowest eigenvalue {th_eig} vs {rest_eig} at rest");
    assert!(rows.iter().filter(|r| r[8] == "false").all(|r| r[6] == "true"), "pre-buckled states are certified");
    // Per-step observables: on the outward branch both far flanks sit outward, symmetrically;
    // the mid-ridge |C_⊥| falls under load (paper: to about half its resting value at threshold).
    let header: Vec<&str> = path.lines().next().unwrap().split(',').collect();
    let at = |row: &Vec<&str>, name: &str| -> f64 { row[header.iter().position(|h| *h == name).unwrap()].parse().unwrap() };
    let (plus, minus) = (at(&rows[0], "flank_displacement_plus"), at(&rows[0], "flank_displacement_minus"));
    assert!(plus > 0.0 && (plus - minus).abs() < 1e-6 * plus, "resting flank displacement {plus}, {minus}");
    let threshold_row = rows.iter().filter(|r| r[8] == "false").max_by(|a, b| at(a, "load_cp").total_cmp(&at(b, "load_cp"))).unwrap();
    let softening = at(threshold_row, "midpoint_curvature") / at(&rows[0], "midpoint_curvature");
    assert!((0.2..0.8).contains(&softening), "mid-ridge C_⊥ at threshold / at rest = {softening}");
    assert!((at(threshold_row, "max_ratio") - get(&["threshold", "max_ratio"])).abs() < 1e-12);
    // Δ_c positive and of the paper's order (Δ ~ λ^{2/3}); the quadratic fit exists.
    let dc = get(&["threshold", "delta"]);
    assert!(dc > 0.0 && dc < 0.025);
    assert!(get(&["gamma"]) > 0.0);
    // E(Δ) is well fitted by the quadratic form (rms residual below 1% of E₀).
    assert!(get(&["fit_rms_relative"]) < 1e-2, "fit residual {}", get(&["fit_rms_relative"]));
    // Displacement control hits its targets on the pre-buckled branch: Δ to 1e-4, the load
    // between rest and threshold and rising with Δ, the energy between E₀ and E_c.
    let controlled = j["at_delta"].as_array().unwrap();
    assert_eq!(controlled.len(), 2);
    let mut previous_load = 0.0;
    for (c, target) in controlled.iter().zip([5e-4, 2e-3]) {
        let f = |k: &str| c[k].as_f64().unwrap();
        assert!((f("delta") - target).abs() <= 1e-4 * target, "Δ = {} for target {target}", f("delta"));
        assert!(f("load") > previous_load && f("load") < get(&["threshold", "load"]));
        assert!(f("energy") > get(&["rest", "energy"]) && f("energy") < get(&["threshold", "energy"]));
        previous_load = f("load");
    }
    assert!(out.join("bisector_delta_1.csv").exists() && out.join("delta_0.vtu").exists());
    // The cylinder criterion: the peak ratio within a factor of two of 0.61 (paper: ~20% above).
    let mr = get(&["threshold", "max_ratio"]);
    assert!(mr > 0.5 && mr < 1.2, "max ratio {mr}");
    for f in
        ["rest.vtu", "threshold.vtu", "buckled.vtu", "profile_rest.csv", "profile_threshold.csv", "bisector_threshold.csv", "summary.json"]
    {
        assert!(out.join(f).exists(), "missing {f}");
    }
}

#[test]
fn a_shell_rests_at_zero_energy_and_needs_more_work_to_buckle_than_its_ridge() {
    // λ = 1.25e-3 on the coarsest mesh: the shell made from the relaxed ridge (docs/model.md §4).
    let run = |extra: &[&str], name: &str| -> serde_json::Value {
        let out = std::env::temp_dir().join(format!("ridgesim-shell-{}-{name}", std::process::id()));
        let mut args = vec!["buckle", "--lambda", "1.25e-3", "--resolution", "1", "--json", "--quiet", "--out", out.to_str().unwrap()];
        args.extend(extra);
        let r = Command::new(env!("CARGO_BIN_EXE_ridgesim")).args(&args).output().unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        serde_json::from_slice(&r.stdout).unwrap()
    };
    let shell = run(&["--shell"], "shell");
    let ridge = run(&[], "ridge");
    assert_eq!(shell["shell"], true);
    assert!(shell["rest"]["energy"].as_f64().unwrap().abs() < 1e-9, "shell rest energy {}", shell["rest"]["energy"]);
    assert!(shell["energy_ratio"].is_null(), "no E_c/E₀ for a shell");
    let (ws, wr) = (shell["work"].as_f64().unwrap(), ridge["work"].as_f64().unwrap());
    assert!(ws > wr, "shell work {ws} vs ridge {wr} (paper: shells need more work)");
    // Nearly the same total ε/(hC) on the ridge-line at threshold (paper §4.4.3): within 15%.
    let (rs, rr) = (shell["threshold"]["max_ratio"].as_f64().unwrap(), ridge["threshold"]["max_ratio"].as_f64().unwrap());
    assert!((rs / rr - 1.0).abs() < 0.15, "max ratio shell {rs} vs ridge {rr}");
}
