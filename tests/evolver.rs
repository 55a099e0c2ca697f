//! `ridgesim export --evolver`: the Surface Evolver datafile holds the identical mesh, the
//! mirror-plane constraints, the material coordinates and the form factors; and, where `evolver`
//! is installed, Evolver's stretching energy of a stretched state equals ridgesim's.

use ridgesim::config::{Ridge, RidgeConfig};
use ridgesim::io::evolver::{evolver_datafile, form_factors};
use std::path::PathBuf;
use std::process::{Command, Stdio};

fn ridge() -> Ridge {
    RidgeConfig { resolution: 1, ..Default::default() }.build().unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ridgesim-evolver-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The lines of the section `name` (up to the next blank line).
fn section<'a>(text: &'a str, name: &str) -> Vec<&'a str> {
    let mut lines = text.lines().skip_while(|l| l.trim() != name);
    lines.next().expect("section present");
    lines.take_while(|l| !l.trim().is_empty()).collect()
}

/// The numbers in `{a, b, c}` after `key` on a line.
fn braced(line: &str, key: &str) -> Vec<f64> {
    let rest = &line[line.find(key).unwrap_or_else(|| panic!("{key} on {line}")) + key.len()..];
    let inner = &rest[rest.find('{').unwrap() + 1..rest.find('}').unwrap()];
    inner.split(',').map(|s| s.trim().parse().unwrap()).collect()
}

/// Constraint ids after `constraints` on a line (empty if none).
fn constraint_ids(line: &str) -> Vec<usize> {
    let words: Vec<&str> = line.split_whitespace().collect();
    match words.iter().position(|w| *w == "constraints") {
        Some(i) => words[i + 1..].iter().map_while(|w| w.parse().ok()).collect(),
        None => Vec::new(),
    }
}

#[test]
fn datafile_holds_the_mesh_constraints_material_coordinates_and_form_factors() {
    let r = ridge();
    let sheet = r.model.sheet();
    let q = vec![0.0; r.model.n_dofs()];
    let text = evolver_datafile(&r, &q);
    assert!(text.contains(ridgesim::VERSION) && text.contains("\"resolution\":1"), "version and config recorded");
    for needle in [
        "quantity stretch energy",
        "linear_elastic",
        "quantity bend energy",
        "star_perp_sq_mean_curvature",
        "parameter lam",
        "hessian_normal off",
    ] {
        assert!(text.contains(needle), "{needle}");
    }
    for k in 1..=4 {
        assert!(text.contains(&format!("constraint {k}\nformula:")), "constraint {k}");
    }
    let vertices = section(&text, "vertices");
    assert_eq!(vertices.len(), sheet.n_nodes());
    let x = sheet.positions(&q);
    let mut on_two = 0;
    for (i, line) in vertices.iter().enumerate() {
        let w: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(w[0].parse::<usize>().unwrap(), i + 1);
        for d in 0..3 {
            assert_eq!(w[1 + d].parse::<f64>().unwrap(), x[i][d], "vertex {i} position");
        }
        let mut ids = constraint_ids(line);
        let mut expect: Vec<usize> = sheet.node_planes[i].iter().map(|p| p + 1).collect();
        ids.sort();
        expect.sort();
        assert_eq!(ids, expect, "vertex {i} constraints");
        on_two += (ids.len() == 2) as usize;
        let rc = braced(line, "ref_coord");
        assert_eq!(rc, sheet.mesh.material[i].to_vec(), "vertex {i} ref_coord");
    }
    assert_eq!(on_two, 4, "A, B, C+ and C- lie on two planes");
    assert!(sheet.node_planes.iter().filter(|p| !p.is_empty()).count() > 4);
    // Edges, and facets as oriented edge loops over the triangle's own vertices.
    let edges: Vec<(usize, usize)> = section(&text, "edges")
        .iter()
        .map(|l| {
            let w: Vec<usize> = l.split_whitespace().take(3).map(|s| s.parse().unwrap()).collect();
            (w[1], w[2])
        })
        .collect();
    let faces = section(&text, "faces");
    assert_eq!(faces.len(), sheet.mesh.triangles.len());
    for (t, line) in faces.iter().enumerate() {
        let w: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(w[0].parse::<usize>().unwrap(), t + 1);
        let tri = sheet.mesh.triangles[t];
        for k in 0..3 {
            let e: i64 = w[1 + k].parse().unwrap();
            let (a, b) = edges[e.unsigned_abs() as usize - 1];
            let (tail, head) = if e > 0 { (a, b) } else { (b, a) };
            assert_eq!((tail, head), (tri[k] + 1, tri[(k + 1) % 3] + 1), "facet {t} edge {k}");
        }
        let ff = braced(line, "form_factors");
        let p = tri.map(|i| sheet.mesh.material[i]);
        let s = [p[1][0] - p[0][0], p[1][1] - p[0][1]];
        let u = [p[2][0] - p[0][0], p[2][1] - p[0][1]];
        let expect = [s[0] * s[0] + s[1] * s[1], s[0] * u[0] + s[1] * u[1], u[0] * u[0] + u[1] * u[1]];
        assert_eq!(ff, expect.to_vec(), "facet {t} form factors");
        assert_eq!(form_factors(p), expect);
        assert!(line.contains("density 0") && line.contains(&format!("poisson_ratio {}", r.config.nu)));
    }
}

#[test]
fn a_bad_state_file_exits_2_naming_the_option() {
    let dir = tmp("bad-state");
    let fe = dir.join("r.fe");
    let run = |args: &[&str]| Command::new(env!("CARGO_BIN_EXE_ridgesim")).args(args).output().unwrap();
    // A mesh of another resolution, a file that is not a .vtu, a missing file.
    let mesh_dir = dir.join("mesh2");
    let r = run(&["mesh", "--resolution", "2", "--out", mesh_dir.to_str().unwrap()]);
    assert!(r.status.success());
    let junk = dir.join("junk.vtu");
    std::fs::write(&junk, "not a vtu").unwrap();
    let other = mesh_dir.join("mesh.vtu");
    for state in [other.clone(), junk, dir.join("missing.vtu")] {
        let r = run(&["export", "--resolution", "1", "--evolver", fe.to_str().unwrap(), "--state", state.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{}: {err}", state.display());
        assert!(err.contains("--state"), "{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(!fe.exists(), "nothing written");
    }
    // The matching mesh is accepted and its positions are the file's.
    let r = run(&["export", "--resolution", "2", "--evolver", fe.to_str().unwrap(), "--state", other.to_str().unwrap()]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(std::fs::read_to_string(&fe).unwrap().contains("\"resolution\":2"));
}

/// The point shared by all four mirror planes (where the vertex lines of A and B meet): scaling
/// about it keeps every constrained node on its planes.
fn planes_centre(r: &Ridge) -> [f64; 3] {
    let (a0, d) = r.geometry.vertex_line(-1);
    let t = -a0[0] / d[0];
    let o = [a0[0] + t * d[0], a0[1] + t * d[1], a0[2] + t * d[2]];
    for p in &r.model.sheet().planes {
        assert!(p.signed_distance(o).abs() < 1e-12);
    }
    o
}

/// Evolver's `stretch` and `bend` of a datafile, or None when `evolver` is not installed.
fn evolver_energies(path: &std::path::Path) -> Option<(f64, f64)> {
    let child = Command::new("evolver").arg("-p1").arg(path).stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn();
    let Ok(mut child) = child else {
        return None;
    };
    use std::io::Write;
    child.stdin.take().unwrap().write_all(b"printf \"RIDGESIM %.17g %.17g\\n\", stretch.value, bend.value\nq\n").unwrap();
    let out = child.wait_with_output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().find_map(|l| l.trim().strip_prefix("RIDGESIM ")).unwrap_or_else(|| panic!("no energies from evolver:\n{text}"));
    let v: Vec<f64> = line.split_whitespace().map(|s| s.parse().unwrap()).collect();
    Some((v[0], v[1]))
}

#[test]
fn evolver_stretching_of_a_uniformly_scaled_state_equals_ridgesims() {
    for dihedral in [90.0, 120.0] {
        let r = RidgeConfig { resolution: 1, dihedral_deg: dihedral, ..Default::default() }.build().unwrap();
        let sheet = r.model.sheet();
        let o = planes_centre(&r);
        let scale = 1.01;
        let x: Vec<[f64; 3]> = sheet.x0.iter().map(|p| [0, 1, 2].map(|d| o[d] + scale * (p[d] - o[d]))).collect();
        let q = sheet.reduce(&x);
        let e = r.model.energies(&q);
        let dir = tmp(&format!("scaled-{dihedral}"));
        let fe = dir.join("scaled.fe");
        std::fs::write(&fe, evolver_datafile(&r, &q)).unwrap();
        let Some((stretch, bend)) = evolver_energies(&fe) else {
            // CI installs Evolver and sets RIDGESIM_REQUIRE_EVOLVER, so there the cross-check
            // cannot be skipped silently (issue 37).
            assert!(
                std::env::var_os("RIDGESIM_REQUIRE_EVOLVER").is_none(),
                "RIDGESIM_REQUIRE_EVOLVER is set but `evolver` is not installed"
            );
            println!("note: `evolver` is not installed (apt-get install evolver-nox); skipping the Evolver cross-check");
            return;
        };
        let rel = (stretch - e.stretching).abs() / e.stretching;
        println!(
            "dihedral {dihedral}: stretching ridgesim {:.12e} Evolver {stretch:.12e} (rel {rel:.1e}); bending ridgesim {:.6e} Evolver {bend:.6e}",
            e.stretching, e.bending
        );
        // Measured 7.5e-15 (90°) and 5.3e-15 (120°) with Debian's evolver-nox 2.70: the same
        // sums in another order; 1e-12 leaves room for other platforms, not for another formula.
        assert!(rel < 1e-12, "stretching: ridgesim {} vs Evolver {stretch} (rel {rel:e})", e.stretching);
    }
}
