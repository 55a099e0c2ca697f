//! Bad input, exhaustively (issue 14 item 5): every case exits 2 with one stderr line naming
//! the problem, never panics, and writes nothing to --out. Options out of range, NaN, inf,
//! negative integers, wrong enums, repeated list items, conflicting combinations, and input
//! files that are unusable: not regular (FIFO, /dev/zero, a directory), too large, empty,
//! garbage, truncated, non-finite, without triangles, overflowing, or contradicting their
//! own provenance.

mod common;
use common::ridgesim;

use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> std::path::PathBuf {
    common::scratch("bad", name)
}

fn is_empty_or_missing(dir: &Path) -> bool {
    std::fs::read_dir(dir).map_or(true, |mut d| d.next().is_none())
}

/// Bad input files, made once: (name, path).
fn bad_files(dir: &Path) -> Vec<(&'static str, PathBuf)> {
    std::fs::create_dir_all(dir).unwrap();
    let mesh_dir = dir.join("mesh");
    let r = ridgesim(&["mesh", "--lambda", "1e-2", "--resolution", "1", "--out", mesh_dir.to_str().unwrap()]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let good = mesh_dir.join("mesh.vtu");
    let read = || ridgesim::io::vtu::read_vtu(&good).unwrap();
    let write = |name: &str, m: &ridgesim::io::vtu::VtuMesh| {
        let p = dir.join(name);
        // ASCII text, so that a non-finite value can be written in.
        std::fs::write(&p, ridgesim::io::vtu::to_string(m)).unwrap();
        p
    };
    let mut files = Vec::new();
    let fifo = dir.join("fifo.vtu");
    let made = Command::new("mkfifo").arg(&fifo).status().map(|s| s.success()).unwrap_or(false);
    if made {
        files.push(("FIFO", fifo));
    }
    files.push(("/dev/zero", PathBuf::from("/dev/zero")));
    files.push(("directory", mesh_dir.clone()));
    let huge = dir.join("huge.vtu");
    let f = std::fs::File::create(&huge).unwrap();
    f.set_len(3 << 30).unwrap(); // sparse: 3 GiB of nothing, never read
    files.push(("larger than 2 GiB", huge));
    let empty = dir.join("empty.vtu");
    std::fs::write(&empty, b"").unwrap();
    files.push(("empty", empty));
    let garbage = dir.join("garbage.vtu");
    std::fs::write(&garbage, (0..4096u32).map(|i| ((i.wrapping_mul(2654435761u32)) >> 24) as u8).collect::<Vec<u8>>()).unwrap();
    files.push(("binary garbage", garbage));
    let bytes = std::fs::read(&good).unwrap();
    let cut = dir.join("cut.vtu");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    files.push(("truncated binary", cut));
    // Issue 32: 10¹² points claimed by a few hundred bytes (aborted on allocation before).
    let claim = dir.join("claim.vtu");
    let ascii = |a: &str| {
        format!("<DataArray type=\"Int64\" Name=\"{a}\" format=\"ascii\">{}</DataArray>", if a == "types" { "5" } else { "0 1 2" })
    };
    std::fs::write(
        &claim,
        format!(
            "<?xml version=\"1.0\"?><VTKFile type=\"UnstructuredGrid\" header_type=\"UInt64\" compressor=\"vtkZLibDataCompressor\"><UnstructuredGrid><Piece NumberOfPoints=\"1000000000000\" NumberOfCells=\"1\"><Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"binary\">AQAAAAAAAAAAAAAAAAgAAAAAAAAAAAAACAAAAAAAAAA=eJwDAAAAAAE=</DataArray></Points><Cells>{}{}{}</Cells></Piece></UnstructuredGrid></VTKFile>",
            ascii("connectivity"),
            ascii("offsets"),
            ascii("types")
        ),
    )
    .unwrap();
    files.push(("10¹² points claimed", claim));
    let mut m = read();
    m.metadata.clear();
    let text = ridgesim::io::vtu::to_string(&m);
    let at = text.find("<Points>").unwrap();
    let nan_text = format!("{}{}", &text[..at], text[at..].replacen("\n          0 ", "\n          nan ", 1));
    let nan = dir.join("nan.vtu");
    std::fs::write(&nan, nan_text).unwrap();
    files.push(("non-finite position", nan));
    let mut m = read();
    m.triangles.clear();
    m.cell_data.clear();
    m.metadata.clear();
    files.push(("no triangles", write("notri.vtu", &m)));
    let mut m = read();
    m.metadata.clear();
    for p in &mut m.points {
        *p = p.map(|c| c * 1e200);
    }
    files.push(("overflowing coordinates", write("overflow.vtu", &m)));
    let mut m = read();
    m.point_data.retain(|a| a.name != "material");
    m.metadata.clear();
    files.push(("no material field", write("nomaterial.vtu", &m)));
    let mut m = read();
    m.metadata[0].1 = m.metadata[0].1.replace("\"resolution\":1", "\"resolution\":2");
    files.push(("provenance of another mesh", write("othermesh.vtu", &m)));
    let mut m = read();
    m.metadata[0].1 = m.metadata[0].1.replace("\"lambda\":0.01", "\"lambda\":\"thin\"");
    files.push(("unreadable provenance", write("badprov.vtu", &m)));
    let mut m = read();
    m.metadata[0].1 = m.metadata[0].1.replace("\"lambda\":0.01", "\"lambda\":1e-200");
    files.push(("provenance out of range", write("tinyprov.vtu", &m)));
    let mut m = read();
    m.points[5][2] += 0.01;
    m.points[0][1] += 0.01;
    files.push(("positions off the mirror planes", write("offplane.vtu", &m)));
    files
}

#[test]
fn every_bad_input_exits_2_with_one_line_and_writes_nothing() {
    let out = tmp("out");
    let o = out.to_str().unwrap();
    let files = tmp("files");
    // (arguments, text the one stderr line must contain)
    let mut cases: Vec<(Vec<String>, String)> = Vec::new();
    let mut add = |args: &[&str], field: &str| cases.push((args.iter().map(|s| s.to_string()).collect(), field.to_string()));
    // Every command's ridge options: out of range, NaN, inf, wrong enums, negative integers.
    for cmd in ["mesh", "relax", "buckle", "modes", "collapse"] {
        add(&[cmd, "--lambda", "1e-200"], "lambda");
        add(&[cmd, "--lambda", "inf"], "lambda");
        add(&[cmd, "--lambda", "nan"], "lambda");
        add(&[cmd, "--dihedral", "nan"], "dihedral");
        add(&[cmd, "--dihedral", "59"], "dihedral");
        add(&[cmd, "--nu", "0.5"], "nu");
        add(&[cmd, "--nu-b", "inf"], "nu-b");
        add(&[cmd, "--resolution", "-1"], "resolution");
        add(&[cmd, "--flanks", "medium"], "flanks");
        add(&[cmd, "--vertex-floor", "0.1"], "vertex-floor");
        add(&[cmd, "--vertex-floor", "nan"], "vertex-floor");
        add(&[cmd, "--ridge-cells", "1"], "ridge-cells");
        add(&[cmd, "--ridge-cells", "65"], "ridge-cells");
        add(&[cmd, "--ridge-cells", "-8"], "ridge-cells");
    }
    for cmd in ["mesh", "relax", "buckle", "modes"] {
        add(&[cmd, "--vtu", "xml"], "vtu");
    }
    add(&["relax", "--tolerance", "nan"], "tolerance");
    add(&["relax", "--tolerance", "inf"], "tolerance");
    add(&["relax", "--time-limit", "nan"], "time-limit");
    add(&["relax", "--time-limit", "inf"], "time-limit");
    add(&["relax", "--threads", "-1"], "threads");
    add(&["relax", "--max-iterations", "1e3"], "max-iterations");
    add(&["relax", "--sweep", "--lambdas", "1e-3,nan"], "lambdas");
    add(&["relax", "--sweep", "--lambdas", "1e-200"], "lambdas");
    add(&["relax", "--sweep", "--lambdas", "4e-4,1e-3,4e-4"], "lambdas");
    add(&["relax", "--lambda-step", "1.05"], "lambda-step");
    add(&["relax", "--lambda-step", "nan"], "lambda-step");
    add(&["relax", "--stage-mesh", "coarse"], "stage-mesh");
    add(&["relax", "--stage-secant", "1.5"], "stage-secant");
    add(&["relax", "--stage-secant", "-0.1"], "stage-secant");
    add(&["relax", "--no-continuation", "--stage-secant", "0"], "stage-secant");
    add(&["relax", "--no-continuation", "--stage-mesh", "default"], "stage-mesh");
    add(&["relax", "--no-continuation", "--start", "sharp"], "no-continuation");
    add(&["buckle", "--growth", "nan"], "growth");
    add(&["buckle", "--growth", "inf"], "growth");
    add(&["buckle", "--threshold-tolerance", "nan"], "threshold-tolerance");
    add(&["buckle", "--imperfection", "nan"], "imperfection");
    add(&["buckle", "--imperfection", "inf"], "imperfection");
    add(&["buckle", "--shape-imperfection", "0.02"], "shape-imperfection");
    add(&["buckle", "--shape-imperfection", "nan"], "shape-imperfection");
    add(&["buckle", "--shape-imperfection", "-1e-6"], "shape-imperfection");
    // (--seed takes no hyphen values: the error names the stray '-1'.)
    add(&["buckle", "--seed", "-1", "--imperfection", "1e-3"], "'-1'");
    add(&["buckle", "--max-steps", "0"], "max-steps");
    add(&["buckle", "--modes", "-1"], "modes");
    add(&["buckle", "--at-delta", "nan"], "at-delta");
    add(&["buckle", "--at-delta", "0"], "at-delta");
    add(&["buckle", "--at-delta", "2"], "at-delta");
    add(&["buckle", "--threads", "0"], "threads");
    add(&["modes", "--count", "0"], "count");
    add(&["modes", "--count", "201"], "count");
    add(&["modes", "--load", "-1"], "load");
    add(&["modes", "--load", "nan"], "load");
    add(&["modes", "--load", "inf"], "load");
    add(&["modes", "--delta", "0"], "delta");
    add(&["modes", "--delta", "nan"], "delta");
    add(&["modes", "--load", "1", "--delta", "0.01"], "delta");
    add(&["modes", "--growth", "1"], "growth");
    add(&["modes", "--metric", "euclid"], "metric");
    add(&["modes", "--method", "qr"], "method");
    add(&["modes", "--threads", "0"], "threads");
    add(&["collapse", "--lambdas", "nan"], "lambdas");
    add(&["collapse", "--scaled", "0.2,0.2"], "scaled");
    add(&["cylinder", "--radius", "-1"], "radius");
    add(&["cylinder", "--radius", "0.16", "--lambda", "nan"], "lambda");
    add(&["cylinder", "--radius", "0.16", "--sector-deg", "inf"], "sector-deg");
    add(&["cylinder", "--radius", "0.16", "--ends", "free"], "ends");
    add(&["cylinder", "--radius", "0.16", "--resolution", "1"], "resolution");
    add(&["mesh", "--resolution", "0"], "resolution");
    add(&["mesh", "--no-such-option"], "no-such-option");
    // energy: options before the file, then the files.
    let mesh = files.join("mesh/mesh.vtu");
    let m = mesh.to_str().unwrap().to_string();
    for (opt, v) in [("--lambda", "1e-200"), ("--lambda", "nan"), ("--lambda", "-1e-3"), ("--nu", "0.6"), ("--nu-b", "nan")] {
        cases.push((vec!["energy".into(), "--mesh".into(), m.clone(), opt.into(), v.into()], opt[2..].to_string()));
    }
    cases.push((vec!["energy".into()], "--mesh".into()));
    cases.push((vec!["energy".into(), "--mesh".into(), "/nonexistent/x.vtu".into()], "nonexistent".into()));
    let bad = bad_files(&files);
    let n_files = bad.len();
    for (what, path) in &bad {
        cases.push((vec!["energy".into(), "--mesh".into(), path.to_str().unwrap().into()], "mesh".into()));
        let _ = what;
    }
    cases.push((vec!["energy".into(), "--mesh".into(), m.clone(), "--lambda".into(), "1e-3".into()], "provenance".into()));
    // --from: a state file for relax and buckle.
    let fixture = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/meshio_zlib.vtu");
    for cmd in ["relax", "buckle"] {
        cases.push((vec![cmd.into(), "--from".into(), "/nonexistent/x.vtu".into()], "from".into()));
        cases.push((vec![cmd.into(), "--from".into(), fixture.into()], "provenance".into()));
        cases.push((vec![cmd.into(), "--from".into(), m.clone(), "--lambda".into(), "2e-3".into()], "lambda".into()));
        cases.push((vec![cmd.into(), "--from".into(), m.clone(), "--resolution".into(), "2".into()], "resolution".into()));
        cases.push((vec![cmd.into(), "--from".into(), m.clone(), "--dihedral".into(), "120".into()], "dihedral".into()));
        cases.push((vec![cmd.into(), "--from".into(), "/dev/zero".into()], "not a regular file".into()));
    }
    cases.push((vec!["relax".into(), "--from".into(), m.clone(), "--sweep".into()], "sweep".into()));
    cases.push((vec!["relax".into(), "--from".into(), m.clone(), "--no-continuation".into()], "no-continuation".into()));
    for (_, path) in bad.iter().filter(|(w, _)| w.contains("provenance") || w.contains("mirror")) {
        cases.push((vec!["relax".into(), "--from".into(), path.to_str().unwrap().into()], "from".into()));
    }
    assert!(cases.len() >= 100, "{} cases", cases.len());

    let mut failures = Vec::new();
    for (args, field) in &cases {
        let mut args: Vec<&str> = args.iter().map(String::as_str).collect();
        if args[0] != "energy" {
            args.extend(["--out", o]);
        }
        let r = ridgesim(&args);
        let err = String::from_utf8_lossy(&r.stderr);
        let ok = r.status.code() == Some(2)
            && err.trim().lines().count() == 1
            && err.contains(field.as_str())
            && !err.contains("panicked")
            && r.stdout.is_empty()
            && is_empty_or_missing(&out);
        if !ok {
            failures.push(format!("{args:?} (exit {:?}, should name {field}): {}", r.status.code(), err.trim()));
            let _ = std::fs::remove_dir_all(&out);
        }
    }
    assert!(failures.is_empty(), "{} of {} cases failed:\n{}", failures.len(), cases.len(), failures.join("\n"));
    eprintln!("{} bad inputs checked ({n_files} bad files)", cases.len());
    let _ = std::fs::remove_dir_all(&files);
}

/// Run ridgesim with a deadline: a reader that blocks (a FIFO) fails the test instead of hanging it.
fn ridgesim_within(args: &[&str], seconds: u64) -> std::process::Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_ridgesim"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > std::time::Duration::from_secs(seconds) {
            child.kill().unwrap();
            panic!("{args:?} did not finish within {seconds} s (a reader blocked)");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// Every text reader is bounded (issue 32 item 1): a plan, a checkpoint or a store index that is
/// a FIFO, /dev/zero (directly or through a symlink) or a directory is refused from its metadata
/// — exit 2 within seconds, one line naming the option, nothing written; a plan of two
/// 10³-value ranges (10⁶ cases) is refused with its count before anything is written.
#[test]
fn special_files_and_case_bombs_are_refused_before_reading() {
    let dir = tmp("special");
    std::fs::create_dir_all(&dir).unwrap();
    let fifo = dir.join("fifo");
    let have_fifo = Command::new("mkfifo").arg(&fifo).status().map(|s| s.success()).unwrap_or(false);
    let zero_link = dir.join("zero.toml");
    std::os::unix::fs::symlink("/dev/zero", &zero_link).unwrap();
    let mut specials = vec![PathBuf::from("/dev/zero"), zero_link, dir.clone()];
    if have_fifo {
        specials.push(fifo);
    }
    for special in &specials {
        let s = special.to_str().unwrap();
        let out = dir.join("out");
        let r = ridgesim_within(&["sweep", s, "--out", out.to_str().unwrap()], 20);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "sweep {s}: {err}");
        assert!(err.contains("plan") && err.trim().lines().count() == 1 && !out.exists(), "sweep {s}: {err}");

        // A checkpoint and a store index that are not regular files.
        for (file, args) in [
            ("checkpoint.json", vec!["buckle", "--lambda", "1e-2", "--resolution", "1", "--resume", "--out"]),
            ("study.json", vec!["collect"]),
        ] {
            let store = dir.join(format!("store-{file}"));
            std::fs::create_dir_all(&store).unwrap();
            let target = store.join(file);
            let _ = std::fs::remove_file(&target);
            std::os::unix::fs::symlink(special, &target).unwrap();
            let mut a = args.clone();
            a.push(store.to_str().unwrap());
            a.push("--quiet");
            let r = ridgesim_within(&a, 20);
            let err = String::from_utf8_lossy(&r.stderr);
            assert_eq!(r.status.code(), Some(2), "{a:?} with {file} → {s}: {err}");
            assert!(err.contains("regular file") && err.trim().lines().count() == 1, "{a:?}: {err}");
            assert_eq!(std::fs::read_dir(&store).unwrap().count(), 1, "{a:?}: nothing written beside {file}");
        }
    }
    let bomb = dir.join("bomb.toml");
    std::fs::write(
        &bomb,
        "[axes]\nlambda = { from = 1e-4, to = 1e-2, count = 1000 }\ndihedral_deg = { from = 60, to = 170, count = 1000 }\n[protocol]\nkind = \"relax\"\n",
    )
    .unwrap();
    let out = dir.join("bomb-out");
    let r = ridgesim_within(&["sweep", bomb.to_str().unwrap(), "--out", out.to_str().unwrap()], 20);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("1000000 cases") && err.contains("plan") && !out.exists(), "{err}");
    let _ = std::fs::remove_dir_all(dir);
}
