//! Studies: plans (cases, order, validation naming TOML paths), the results store (hashes,
//! resume after SIGKILL, refusal of a foreign case.json, stray temp files), shards run as
//! concurrent processes, the SLURM script, and the relax / buckle / modes protocols.

use ridgesim::study::plan::{Plan, Protocol};
use ridgesim::study::shard::Shard;
use ridgesim::study::store::{Store, case_hash};
use ridgesim::study::table::{Headline, Status, Table, collect};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_ridgesim");
const SMOKE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/plans/smoke.toml");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ridgesim-study-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn sweep(args: &[&str]) -> std::process::Output {
    Command::new(BIN).arg("sweep").args(args).output().expect("runs ridgesim")
}

/// The merged table without its timing column.
fn untimed(dir: &Path) -> (String, Table) {
    let mut t = collect(&Store::new(dir)).expect("collects");
    for r in &mut t.rows {
        r.seconds = None;
    }
    let csv: String = t.csv().lines().map(|l| l.rsplit_once(',').map_or(l, |(a, _)| a).to_string() + "\n").collect();
    (csv, t)
}

fn bad(text: &str) -> ridgesim::error::InputError {
    Plan::from_toml(text).expect_err("a bad plan")
}

const RELAX: &str = "[protocol]\nkind = \"relax\"\n";

#[test]
fn cases_are_the_product_in_order() {
    let plan = Plan::from_toml(
        "[axes]\nlambda = { from = 1e-3, to = 1e-5, count = 3 }\ndihedral_deg = { from = 90, to = 126, count = 3 }\nflanks = [\"short\", \"long\"]\n[protocol]\nkind = \"relax\"\n",
    )
    .unwrap();
    let cases = plan.cases().unwrap();
    assert_eq!(cases.len(), 18);
    let l: Vec<f64> = cases.iter().step_by(6).map(|c| c.config.ridge.lambda).collect();
    assert_eq!(l, [1e-3, 1e-4, 1e-5], "geometric range, rounded to clean values");
    let d: Vec<f64> = cases[..6].iter().step_by(2).map(|c| c.config.ridge.dihedral_deg).collect();
    assert_eq!(d, [90.0, 108.0, 126.0], "linear range");
    assert_eq!(cases[1].config.ridge.flanks, ridgesim::geometry::Flanks::Long, "the last axis varies fastest");
    assert!(cases.iter().enumerate().all(|(i, c)| c.index == i));
    // Resolution defaults per λ.
    assert_eq!(cases[0].config.ridge.resolution, ridgesim::default_resolution(1e-3));
    // Every example plan parses and validates.
    for entry in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/plans")).unwrap() {
        let p = entry.unwrap().path();
        Plan::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    }
    let angles = Plan::read(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/plans/angles.toml").as_ref()).unwrap();
    let a: Vec<f64> = angles.cases().unwrap().iter().map(|c| c.config.ridge.dihedral_deg).collect();
    assert_eq!(a, [90.0, 99.0, 108.0, 117.0, 126.0]);
}

#[test]
fn validation_names_the_toml_path() {
    let e = bad(&format!("[axes]\nlambda = [1e-2, 5e-3, 0.5]\n{RELAX}"));
    assert_eq!(e.field, "axes.lambda[2]");
    assert!(e.message.contains("0 < lambda ≤ 0.1"), "{e}");
    assert_eq!(bad(&format!("[axes]\nlambda = [1e-2, 1e-2]\n{RELAX}")).field, "axes.lambda[1]");
    assert_eq!(bad(&format!("[axes]\nlambda = 1e-2\ndihedral_deg = [90, 200]\n{RELAX}")).field, "axes.dihedral_deg[1]");
    assert_eq!(bad(&format!("[axes]\nlambda = 1e-2\nresolution = [1, 0]\n{RELAX}")).field, "axes.resolution[1]");
    assert_eq!(bad(&format!("[axes]\nlambda = 1e-2\nvertex_floor = [0.4, 0.1]\n{RELAX}")).field, "axes.vertex_floor[1]");
    assert_eq!(bad(&format!("[axes]\nlambda = 1e-2\nridge_cells = [8, 1]\n{RELAX}")).field, "axes.ridge_cells[1]");
    assert_eq!(bad(&format!("[axes]\nlambda = 1e-2\nridge_cells = [8, 8]\n{RELAX}")).field, "axes.ridge_cells[1]");
    assert_eq!(bad(&format!("[axes]\nlambda = {{ from = 1e-2, to = 1e-3, count = 0 }}\n{RELAX}")).field, "axes.lambda.count");
    let e = bad(&format!("[axes]\nlambda = 1e-2\nshell = [false, true]\n{RELAX}"));
    assert_eq!(e.field, "axes.shell[1]");
    assert!(e.message.contains("buckle protocol only"), "{e}");
    assert_eq!(bad("[axes]\nlambda = 1e-2\nstart = \"both\"\n[protocol]\nkind = \"buckle\"\n").field, "axes.start[0]");
    assert_eq!(bad("[axes]\nlambda = 1e-2\n[protocol]\nkind = \"buckle\"\ngrowth = 1\n").field, "protocol.growth");
    assert_eq!(bad("[axes]\nlambda = 1e-2\n[protocol]\nkind = \"buckle\"\nat_delta = [0.01, -1]\n").field, "protocol.at_delta[1]");
    assert_eq!(bad("[axes]\nlambda = 1e-2\n[protocol]\nkind = \"modes\"\ncount = 0\n").field, "protocol.count");
    assert_eq!(bad(&format!("[axes]\nlambda = 1e-2\n[solver]\ntolerance = 1\n{RELAX}")).field, "solver.tolerance");
    assert_eq!(bad(&format!("[axes]\nlambda = 1e-2\n[material]\nnu = 0.7\n{RELAX}")).field, "material.nu");
    // Unknown keys anywhere, and unknown protocols, are parse errors that name the key.
    for (text, word) in [
        (format!("[axes]\nlambda = 1e-2\nlamda = 1\n{RELAX}"), "lamda"),
        (format!("colour = 1\n[axes]\nlambda = 1e-2\n{RELAX}"), "colour"),
        ("[axes]\nlambda = 1e-2\n[protocol]\nkind = \"buckle\"\ngrowht = 2\n".into(), "growht"),
        ("[axes]\nlambda = 1e-2\n[protocol]\nkind = \"collapse\"\n".into(), "collapse"),
    ] {
        let e = bad(&text);
        assert!(e.field == "plan" && e.message.contains(word), "{e}");
    }
}

#[test]
fn the_hash_is_a_stable_digest_of_the_configuration() {
    let plan = Plan::read(SMOKE.as_ref()).unwrap();
    let cases = plan.cases().unwrap();
    let hashes: Vec<String> = cases.iter().map(|c| case_hash(&c.config)).collect();
    // Pinned: a change here orphans every store (bump deliberately, with the version).
    assert_eq!(hashes[0], "68b25888777076ec"); // ridgesim 0.3 (0.2: b7a9d26cc9dc06b9, 0.1: e281dc82286ca8db)
    assert!(hashes.iter().all(|h| h.len() == 16 && h.chars().all(|c| c.is_ascii_hexdigit())));
    let mut other = cases[0].config.clone();
    other.solver.tolerance = 1e-8;
    assert_ne!(case_hash(&other), hashes[0], "solver settings are part of the configuration");
    let mut other = cases[0].config.clone();
    other.protocol = Protocol::Buckle(Default::default());
    assert_ne!(case_hash(&other), hashes[0]);
    // The vertex floor is part of the configuration, but only where it is not the default (so
    // the pinned hash above did not move when the knob came, in 0.3.1).
    let mut other = cases[0].config.clone();
    other.ridge.vertex_floor = 0.3;
    assert_ne!(case_hash(&other), hashes[0]);
    let floors = Plan::from_toml(&format!("[axes]\nlambda = [1e-2, 5e-3]\nvertex_floor = [0.4, 0.3]\nresolution = 1\n{RELAX}"))
        .unwrap()
        .cases()
        .unwrap();
    let f: Vec<(f64, f64)> = floors.iter().map(|c| (c.config.ridge.lambda, c.config.ridge.vertex_floor)).collect();
    assert_eq!(f, [(1e-2, 0.4), (1e-2, 0.3), (5e-3, 0.4), (5e-3, 0.3)], "the floor varies inside λ");
    assert_eq!(case_hash(&floors[0].config), hashes[0], "the default floor, explicit, hashes as before");
    // So are the cells per critical wavelength along the ridge (the resolved ridge, issue 30):
    // absent, the case hashes as before.
    let mut resolved = cases[0].config.clone();
    resolved.ridge.ridge_cells = Some(8);
    assert_ne!(case_hash(&resolved), hashes[0]);
    let cells = Plan::from_toml(&format!("[axes]\nlambda = [1e-2, 5e-3]\nridge_cells = [8, 16]\nresolution = 1\n{RELAX}"))
        .unwrap()
        .cases()
        .unwrap();
    let c: Vec<(f64, Option<u32>)> = cells.iter().map(|c| (c.config.ridge.lambda, c.config.ridge.ridge_cells)).collect();
    assert_eq!(c, [(1e-2, Some(8)), (1e-2, Some(16)), (5e-3, Some(8)), (5e-3, Some(16))], "the cells vary inside λ");
}

#[test]
fn a_bad_plan_exits_2_before_anything_is_written() {
    let dir = tmp("bad");
    let plan = dir.with_extension("toml");
    std::fs::write(&plan, format!("[axes]\nlambda = [1e-2, 5e-3, 0.5]\n{RELAX}")).unwrap();
    let out = sweep(&[plan.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("axes.lambda[2]") && err.contains("allowed"), "{err}");
    assert!(!dir.exists(), "nothing written");
    let _ = std::fs::remove_file(plan);
}

/// A sweep killed with SIGKILL after its first case loses at most the case in progress; the
/// rerun skips the finished cases, removes stray temp files, and the merged table equals an
/// uninterrupted run's bit for bit (but the timing column).
#[test]
fn a_killed_sweep_resumes_to_the_same_table() {
    let whole = tmp("whole");
    let out = sweep(&[SMOKE, "--out", whole.to_str().unwrap(), "--threads", "1"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("[1/3] case 0 ") && err.contains("[3/3] case 2 "), "one plain line per case off a terminal: {err}");
    let n = Plan::read(SMOKE.as_ref()).unwrap().cases().unwrap().len();

    let dir = tmp("killed");
    let summaries = |d: &Path| {
        std::fs::read_dir(d.join("cases")).map_or(0, |r| r.filter(|e| e.as_ref().unwrap().path().join("summary.json").exists()).count())
    };
    let mut interrupted = false;
    for _attempt in 0..20 {
        let _ = std::fs::remove_dir_all(&dir);
        let mut child = Command::new(BIN)
            .args(["sweep", SMOKE, "--out", dir.to_str().unwrap(), "--threads", "1", "--quiet"])
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        while summaries(&dir) == 0 && child.try_wait().unwrap().is_none() {
            std::thread::sleep(std::time::Duration::from_micros(200));
        }
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        let done = summaries(&dir);
        if (1..n).contains(&done) {
            interrupted = true;
            break;
        }
    }
    assert!(interrupted, "could not kill the sweep between its first and last case");
    // A stray temp file of an interrupted write, in an unfinished case's directory.
    let plan = Plan::read(SMOKE.as_ref()).unwrap();
    let last = case_hash(&plan.cases().unwrap()[n - 1].config);
    std::fs::create_dir_all(dir.join("cases").join(&last)).unwrap();
    let stray = dir.join("cases").join(&last).join(".sheet.vtu.ridgesim-tmp.4194305");
    std::fs::write(&stray, "partial").unwrap();
    // A user's file that only looks like a temp file stays (issue 32).
    let users = dir.join("cases").join(&last).join("notes.tmp.12345");
    std::fs::write(&users, "mine").unwrap();
    let (partial_csv, partial) = untimed(&dir);
    assert!(partial.count(Status::Missing) >= 1 && partial.count(Status::Ok) >= 1, "{partial_csv}");

    let out = sweep(&[SMOKE, "--out", dir.to_str().unwrap(), "--threads", "1"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("finished earlier"), "the rerun skips finished cases: {err}");
    assert!(!stray.exists(), "stray temp files are removed");
    assert!(users.exists(), "a user's file is not");
    std::fs::remove_file(&users).unwrap();
    let (a, ta) = untimed(&whole);
    let (b, tb) = untimed(&dir);
    assert_eq!(a, b, "the tables agree bit for bit (but seconds)");
    assert_eq!(ta.rows, tb.rows);
    assert_eq!(ta.count(Status::Ok), n);

    // A third run computes nothing.
    let out = sweep(&[SMOKE, "--out", dir.to_str().unwrap(), "--threads", "1"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains(&format!("0 computed, {n} finished earlier")));

    // A case directory whose case.json is another configuration is refused (exit 2).
    let first = case_hash(&plan.cases().unwrap()[0].config);
    let cj = dir.join("cases").join(&first).join("case.json");
    let text = std::fs::read_to_string(&cj).unwrap().replace("\"resolution\": 1", "\"resolution\": 2");
    std::fs::write(&cj, text).unwrap();
    let out = sweep(&[SMOKE, "--out", dir.to_str().unwrap(), "--threads", "1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("another configuration"), "{}", String::from_utf8_lossy(&out.stderr));

    // collect writes TABLE.csv and TABLE.json.
    let table = whole.join("merged");
    let out = Command::new(BIN).args(["collect", whole.to_str().unwrap(), "--out", table.to_str().unwrap(), "--quiet"]).output().unwrap();
    assert!(out.status.success());
    let json: Table = serde_json::from_str(&std::fs::read_to_string(table.with_extension("json")).unwrap()).unwrap();
    assert_eq!(json.rows.len(), n);
    assert!(std::fs::read_to_string(table.with_extension("csv")).unwrap().starts_with("index,hash,lambda,"));
    // Issue 32: a case hash edited in study.json (here to lead out of the store) is refused by
    // collect before anything is read, and a case directory that is a link out of the store is
    // refused by the sweep before it writes there.
    let index = whole.join("study.json");
    let original = std::fs::read_to_string(&index).unwrap();
    let outside = whole.join("outside");
    std::fs::create_dir_all(&outside).unwrap();
    std::fs::write(outside.join("summary.json"), "{}").unwrap();
    std::fs::write(&index, original.replacen(&format!("\"{first}\""), "\"../../outside\"", 1)).unwrap();
    let out = Command::new(BIN).args(["collect", whole.to_str().unwrap(), "--out", table.to_str().unwrap(), "--quiet"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("../../outside") && err.contains("edited"), "{err}");
    std::fs::write(&index, &original).unwrap();
    #[cfg(unix)]
    {
        let case = whole.join("cases").join(&first);
        std::fs::remove_dir_all(&case).unwrap();
        std::os::unix::fs::symlink(&outside, &case).unwrap();
        let out = sweep(&[SMOKE, "--out", whole.to_str().unwrap(), "--threads", "1"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains("symbolic link"), "{err}");
        assert_eq!(std::fs::read_dir(&outside).unwrap().count(), 1, "nothing written through the link");
    }
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Shards run as separate concurrent processes into one store merge to the single run's table;
/// a store with a missing case makes `collect` fail unless --partial.
#[test]
fn concurrent_shards_merge_to_the_single_run() {
    let single = tmp("single");
    assert!(sweep(&[SMOKE, "--out", single.to_str().unwrap(), "--threads", "1", "--quiet"]).status.success());
    let sharded = tmp("sharded");
    let children: Vec<_> = (0..3)
        .map(|i| {
            Command::new(BIN)
                .args(["sweep", SMOKE, "--out", sharded.to_str().unwrap(), "--threads", "1", "--quiet", "--shard", &format!("{i}/3")])
                .spawn()
                .unwrap()
        })
        .collect();
    for mut c in children {
        assert!(c.wait().unwrap().success());
    }
    assert_eq!(untimed(&single), untimed(&sharded));

    let partial = tmp("partial");
    assert!(sweep(&[SMOKE, "--out", partial.to_str().unwrap(), "--threads", "1", "--quiet", "--shard", "1/2"]).status.success());
    let t = collect(&Store::new(&partial)).unwrap();
    assert_eq!(t.rows.iter().map(|r| r.status).collect::<Vec<_>>(), [Status::Missing, Status::Ok, Status::Missing]);
    let collect_cmd =
        |extra: &[&str]| Command::new(BIN).args(["collect", partial.to_str().unwrap(), "--quiet"]).args(extra).output().unwrap();
    assert_eq!(collect_cmd(&[]).status.code(), Some(1));
    assert!(collect_cmd(&["--partial"]).status.success());
    assert_eq!(sweep(&[SMOKE, "--out", "x", "--shard", "3/3"]).status.code(), Some(2));
    for d in [single, sharded, partial] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn slurm_prints_a_job_array() {
    let dir = tmp("slurm");
    let out = sweep(&[SMOKE, "--out", dir.to_str().unwrap(), "--slurm", "--partition", "short", "--time", "0:30:00", "--cpus", "2"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let s = String::from_utf8_lossy(&out.stdout);
    for line in ["#!/bin/bash", "#SBATCH --array=0-2", "#SBATCH --cpus-per-task=2", "#SBATCH --partition=short", "#SBATCH --time=0:30:00"] {
        assert!(s.lines().any(|l| l == line), "{line} in\n{s}");
    }
    assert!(s.contains("--shard \"${SLURM_ARRAY_TASK_ID}/3\" --threads \"${SLURM_CPUS_PER_TASK:-1}\""), "{s}");
    assert!(dir.join("plan.toml").exists() && dir.join("study.json").exists() && dir.join("logs").is_dir());
    assert_eq!(sweep(&[SMOKE, "--out", dir.to_str().unwrap(), "--slurm", "--shard", "0/2"]).status.code(), Some(2));
    assert_eq!(sweep(&[SMOKE, "--out", dir.to_str().unwrap(), "--partition", "p"]).status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);

    // No injection (issue 32 item 3): a newline in --out or in the plan's name would put a line
    // of its own into the script (a command; the injected one below once ran). Exit 2 naming
    // the option, nothing written; a blank in --out cannot go into #SBATCH --output either.
    let injected = tmp("slurm-inject").join("x\ntouch /tmp/ridgesim-injected");
    for (out, field) in [(injected.clone(), "out"), (tmp("slurm blank"), "out")] {
        let r = sweep(&[SMOKE, "--out", out.to_str().unwrap(), "--slurm"]);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{err}");
        assert!(err.contains(field) && err.trim().lines().count() == 1, "{err}");
        assert!(r.stdout.is_empty() && !out.exists(), "nothing printed or written");
    }
    let plans = tmp("slurm-plan");
    std::fs::create_dir_all(&plans).unwrap();
    let named = plans.join("p\nrm -rf ~.toml");
    std::fs::copy(SMOKE, &named).unwrap();
    let r = sweep(&[named.to_str().unwrap(), "--out", dir.to_str().unwrap(), "--slurm"]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("plan") && r.stdout.is_empty() && !dir.exists(), "{err}");
    let _ = std::fs::remove_dir_all(plans);
}

/// The buckle and modes protocols write what `ridgesim buckle` and `modes` write, and their
/// headline numbers reach the table.
#[test]
fn buckle_and_modes_protocols() {
    let dir = tmp("buckle");
    let plan =
        Plan::from_toml("[axes]\nlambda = 2e-3\nresolution = 1\n[protocol]\nkind = \"buckle\"\ngrowth = 3\nthreshold_tolerance = 0.05\n")
            .unwrap();
    let store = Store::new(&dir);
    let report = ridgesim::study::sweep(&plan, None, &store, Shard::ALL, 1, &mut |_, _| {}).unwrap();
    assert_eq!((report.computed, report.failed, report.not_result), (1, 0, 0));
    let t = collect(&store).unwrap();
    let Some(Headline::Buckle(h)) = &t.rows[0].headline else { panic!("a buckle row") };
    assert!(h.delta_c.unwrap() > 0.0 && h.energy_ratio.unwrap() > 1.0, "{h:?}");
    let case = store.case_dir(&t.rows[0].hash);
    for f in ["path.csv", "rest.vtu", "threshold.vtu", "buckled.vtu", "profile_threshold.csv", "case.json", "summary.json"] {
        assert!(case.join(f).exists(), "{f}");
    }

    let dir = tmp("modes");
    let plan = Plan::from_toml("[axes]\nlambda = 2e-3\nresolution = 1\n[protocol]\nkind = \"modes\"\ncount = 4\n").unwrap();
    let store = Store::new(&dir);
    let report = ridgesim::study::sweep(&plan, None, &store, Shard::ALL, 1, &mut |_, _| {}).unwrap();
    assert_eq!((report.computed, report.failed, report.not_result), (1, 0, 0));
    let t = collect(&store).unwrap();
    let Some(Headline::Modes(h)) = &t.rows[0].headline else { panic!("a modes row") };
    assert_eq!(h.eigenvalues.len(), 4);
    assert!(h.eigenvalues.windows(2).all(|w| w[0] <= w[1]) && h.eigenvalues[0] > 0.0);
    assert!(t.csv().lines().next().unwrap().contains("eig_4"));
    let case = store.case_dir(&t.rows[0].hash);
    assert!(case.join("modes.vtu").exists() && case.join("modes.csv").exists());
    let _ = std::fs::remove_dir_all(tmp("buckle"));
    let _ = std::fs::remove_dir_all(dir);
}
