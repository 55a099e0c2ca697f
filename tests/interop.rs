//! Interop and round trips (issue 14): relax → sheet.vtu → energy on the file's own ridge, in
//! both encodings; the free-edge fallback; contradicting options; the .npy copies; the sweep
//! table on stdout and its sidecar. (The Python cross-check is scripts/check_interop.sh.)

mod common;
use common::ridgesim;

fn tmp(name: &str) -> std::path::PathBuf {
    common::scratch("interop", name)
}

fn json(o: &std::process::Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn relaxed_sheet_round_trips_through_energy_on_its_own_ridge() {
    for vtu in ["binary", "ascii"] {
        let out = tmp(&format!("relax-{vtu}"));
        let o = out.to_str().unwrap();
        let s =
            json(&ridgesim(&["relax", "--lambda", "1e-2", "--resolution", "1", "--vtu", vtu, "--npy", "--quiet", "--json", "--out", o]));
        let sheet = out.join("sheet.vtu");
        let text = String::from_utf8_lossy(&std::fs::read(&sheet).unwrap()).into_owned();
        assert_eq!(text.contains("vtkZLibDataCompressor"), vtu == "binary");
        assert!(text.contains("Name=\"ridgesim_summary\""), "provenance as field data");
        let e = json(&ridgesim(&["energy", "--mesh", sheet.to_str().unwrap(), "--json"]));
        assert_eq!(e["ridge"], "from file provenance");
        assert_eq!(e["config"], s["config"]);
        let (a, b) = (e["energy"]["total"].as_f64().unwrap(), s["energy"]["total"].as_f64().unwrap());
        assert!((a - b).abs() <= 1e-10 * b.abs(), "{vtu}: energy {a} vs summary {b}");
        let (ga, gb) = (e["gradient_norm"].as_f64().unwrap(), s["gradient_norm"].as_f64().unwrap());
        assert!(ga < 10.0 * gb && gb < 10.0 * ga, "{vtu}: |g| {ga} vs summary {gb}");
        // The same options as the file's are fine; contradicting ones name the option.
        let same = ridgesim(&["energy", "--mesh", sheet.to_str().unwrap(), "--lambda", "0.01", "--json"]);
        assert!(same.status.success());
        for (opt, v) in [("--lambda", "1e-3"), ("--nu", "0.3"), ("--nu-b", "0.1")] {
            let r = ridgesim(&["energy", "--mesh", sheet.to_str().unwrap(), opt, v]);
            assert_eq!(r.status.code(), Some(2));
            let err = String::from_utf8_lossy(&r.stderr);
            assert!(err.contains(&opt[2..]) && err.contains("provenance"), "{err}");
        }
        // The numpy copies.
        let npy = out.join("sheet_npy");
        for f in ["positions.npy", "triangles.npy", "material.npy", "energy_density.npy", "strain.npy", "index.json"] {
            assert!(npy.join(f).is_file(), "{f}");
        }
        let index: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(npy.join("index.json")).unwrap()).unwrap();
        assert_eq!(index["metadata"]["summary"]["energy"], s["energy"]);
        let strain = index["arrays"].as_array().unwrap().iter().find(|a| a["name"] == "strain").unwrap().clone();
        assert_eq!(strain["shape"], serde_json::json!([s["triangles"], 3]));
        assert_eq!(strain["kind"], "cell");
    }
}

#[test]
fn a_file_without_provenance_is_evaluated_with_free_edges() {
    let out = tmp("mesh");
    let r = ridgesim(&["mesh", "--lambda", "1e-2", "--resolution", "1", "--out", out.to_str().unwrap()]);
    assert!(r.status.success());
    let mut m = ridgesim::io::vtu::read_vtu(&out.join("mesh.vtu")).unwrap();
    assert!(ridgesim::io::state::provenance(&m).unwrap().is_some());
    m.metadata.clear();
    let bare = out.join("bare.vtu");
    ridgesim::io::vtu::write_vtu(&bare, &m).unwrap();
    let e = json(&ridgesim(&["energy", "--mesh", bare.to_str().unwrap(), "--lambda", "1e-2", "--json"]));
    assert_eq!(e["ridge"], "free edges, options");
    assert!(e["config"].is_null());
    // A ridgesim file whose positions leave the mirror planes is refused, naming mesh.
    let mut m = ridgesim::io::vtu::read_vtu(&out.join("mesh.vtu")).unwrap();
    let on_plane = m.points.iter().position(|p| p[1].abs() < 1e-15 && p[0].abs() > 0.1).unwrap_or(0);
    m.points[on_plane][2] += 1e-3;
    m.points[0][0] += 1e-3;
    let moved = out.join("moved.vtu");
    ridgesim::io::vtu::write_vtu(&moved, &m).unwrap();
    let r = ridgesim(&["energy", "--mesh", moved.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("--mesh") && err.contains("mirror-plane constraints"), "{err}");
}

#[test]
fn the_sweep_table_on_stdout_is_pure_csv_and_has_a_sidecar() {
    let out = tmp("sweep");
    let r = ridgesim(&["relax", "--sweep", "--resolution", "1", "--lambdas", "1e-2", "--no-refine", "--out", out.to_str().unwrap()]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let stdout = String::from_utf8(r.stdout).unwrap();
    assert_eq!(stdout, std::fs::read_to_string(out.join("sweep.csv")).unwrap());
    let header: Vec<&str> = stdout.lines().next().unwrap().split(',').collect();
    assert!(stdout.lines().all(|l| l.split(',').count() == header.len() && !l.starts_with('#')));
    let side: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("sweep.csv.json")).unwrap()).unwrap();
    assert_eq!(side["rows"], 1);
    assert_eq!(side["columns"].as_array().unwrap().len(), header.len());
    assert_eq!(side["columns"][3]["name"], "energy_total");
    assert_eq!(side["columns"][3]["unit"], "κ");
    assert!(side["columns"].as_array().unwrap().iter().all(|c| c["unit"].is_string()), "every column has a unit");
    assert_eq!(side["context"]["config"]["dihedral_deg"], 90.0);
    assert!(side["ridgesim_version"].is_string());
}

#[test]
fn relax_and_buckle_restart_from_a_written_state() {
    let out = tmp("restart");
    let first = out.join("first");
    let s = json(&ridgesim(&["relax", "--lambda", "1e-2", "--resolution", "1", "--quiet", "--json", "--out", first.to_str().unwrap()]));
    let sheet = first.join("sheet.vtu");
    // Relaxing the relaxed sheet again: its ridge from the file, already converged.
    let again = out.join("again");
    let r = json(&ridgesim(&["relax", "--from", sheet.to_str().unwrap(), "--quiet", "--json", "--out", again.to_str().unwrap()]));
    assert_eq!(r["config"], s["config"]);
    assert_eq!(r["converged"], true);
    assert_eq!(r["start_file"], sheet.to_str().unwrap());
    assert!(s["start_file"].is_null());
    // At most a projected step and the certificate: the first run may stop at the round-off
    // level of E with |g| above the tolerance (3.5e-5 at λ = 1e-2 with the mixed tangent).
    assert!(r["iterations"].as_u64().unwrap() <= 2, "{}", r["iterations"]);
    let (a, b) = (r["energy"]["total"].as_f64().unwrap(), s["energy"]["total"].as_f64().unwrap());
    assert!((a - b).abs() <= 1e-10 * b, "{a} vs {b}");
    // The load path from the written rest state starts at that rest energy.
    let bk = out.join("buckle");
    let r = json(&ridgesim(&["buckle", "--from", sheet.to_str().unwrap(), "--quiet", "--json", "--out", bk.to_str().unwrap()]));
    let e0 = r["rest"]["energy"].as_f64().unwrap();
    assert!((e0 - b).abs() <= 1e-9 * b, "{e0} vs {b}");
    assert_eq!(r["buckled"], true);
    assert_eq!(r["start_file"], sheet.to_str().unwrap());
}
