//! One run's results committed together (issue 14 item 4): `io::ResultSet` stages a run's
//! files and directories and commits them with a journal; `io::recover` rolls forward a commit
//! killed at any step, and removes what a run killed before its commit left. Then the real
//! thing: `ridgesim relax` SIGKILLed at random moments over an earlier result, after which
//! `summary.json`, `sheet.vtu` and `sheet_npy/` always belong to one run.

use ridgesim::io::{ResultSet, recover, roll_forward};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ridgesim-commit-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Every file under `dir` (relative path → contents), hidden entries included.
fn tree(dir: &Path) -> BTreeMap<String, String> {
    fn walk(base: &Path, dir: &Path, out: &mut BTreeMap<String, String>) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(base, &p, out);
            } else {
                let rel = p.strip_prefix(base).unwrap().to_string_lossy().into_owned();
                out.insert(rel, std::fs::read_to_string(&p).unwrap_or_default());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// The names in `dir` that start with a dot (staging directories, journals).
fn hidden(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .filter_map(|e| e.file_name().to_str().map(str::to_string))
        .filter(|n| n.starts_with('.'))
        .collect()
}

/// A result set of version `v`: a state, a directory of arrays (different file names per
/// version, so a directory merged instead of replaced shows), a table with its sidecar, and
/// the summary.
fn stage(out: &Path, v: &str) -> ResultSet {
    let mut set = ResultSet::begin(out).unwrap();
    set.write("sheet.vtu", format!("sheet {v}").as_bytes()).unwrap();
    set.write(&format!("sheet_npy/only_{v}.npy"), format!("array {v}").as_bytes()).unwrap();
    set.write("sheet_npy/index.json", format!("index {v}").as_bytes()).unwrap();
    set.write_csv("table.csv", &format!("a,b\n{v},1\n"), &serde_json::json!({ "v": v })).unwrap();
    set.write_json("summary.json", &serde_json::json!({ "v": v })).unwrap();
    set
}

/// The tree of a complete set of version `v`.
fn expected(v: &str) -> BTreeMap<String, String> {
    let d = tmp(&format!("expected-{v}"));
    stage(&d, v).commit().unwrap();
    let t = tree(&d);
    std::fs::remove_dir_all(&d).unwrap();
    // Five files and the marker of the committed directory.
    assert!(t.len() == 7 && t.get("sheet_npy/.ridgesim").is_some_and(|m| m.is_empty()), "{t:?}");
    t
}

#[test]
fn a_commit_never_replaces_or_removes_what_ridgesim_did_not_make() {
    // Issue 32: a user's folder named like a result file (out/sheet.vtu/) was deleted by the next
    // run; a planted journal made even a reader delete notes.txt; any .staging-* folder went.
    let out = tmp("foreign");
    std::fs::create_dir_all(out.join("sheet.vtu")).unwrap();
    std::fs::write(out.join("sheet.vtu").join("mine.txt"), "mine").unwrap();
    let e = stage(&out, "1").commit().unwrap_err();
    assert!(e.to_string().contains("sheet.vtu") && e.to_string().contains("did not make"), "{e}");
    assert!(out.join("sheet.vtu/mine.txt").is_file() && !out.join("summary.json").exists() && hidden(&out).is_empty());
    std::fs::remove_dir_all(out.join("sheet.vtu")).unwrap();
    // A directory named like one the set writes, but without the marker: refused too; with it
    // (an earlier commit's), replaced.
    std::fs::create_dir_all(out.join("sheet_npy")).unwrap();
    std::fs::write(out.join("sheet_npy").join("data.npy"), "mine").unwrap();
    assert!(stage(&out, "1").commit().is_err());
    assert!(out.join("sheet_npy/data.npy").is_file());
    std::fs::remove_dir_all(out.join("sheet_npy")).unwrap();
    stage(&out, "1").commit().unwrap();
    stage(&out, "2").commit().unwrap();
    assert_eq!(tree(&out), expected("2"));
    // A superseded directory goes only with the marker: a user's folder of that name stays.
    std::fs::create_dir_all(out.join("old_npy")).unwrap();
    let mut set = stage(&out, "3");
    set.remove("old_npy").unwrap();
    set.remove("sheet_npy").unwrap(); // staged again, so it stays
    set.commit().unwrap();
    assert!(out.join("old_npy").is_dir());
    std::fs::remove_dir_all(out.join("old_npy")).unwrap();
    // A planted journal whose staging directory does not exist (or has no lock) does nothing.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let planted = r#"{"ridgesim_commit":1,"staging":".staging-4194305-0","entries":[],"remove":["notes.txt"]}"#;
    std::fs::write(out.join(".commit-4194305-0.json"), planted).unwrap();
    let r = recover(&out).unwrap();
    assert_eq!(r.rolled_forward, 0, "{r:?}");
    assert!(out.join("notes.txt").is_file());
    std::fs::create_dir_all(out.join(".staging-4194305-0")).unwrap();
    std::fs::write(out.join(".staging-4194305-0/keep.txt"), "mine").unwrap();
    let r = recover(&out).unwrap();
    assert_eq!((r.rolled_forward, r.staging_removed), (0, 0), "{r:?}");
    assert!(out.join("notes.txt").is_file() && out.join(".staging-4194305-0/keep.txt").is_file());
    // A staging folder ridgesim left empty as it was killed starting goes.
    std::fs::remove_file(out.join(".commit-4194305-0.json")).unwrap();
    std::fs::create_dir_all(out.join(".staging-4194305-1")).unwrap();
    let r = recover(&out).unwrap();
    assert_eq!(r.staging_removed, 1, "{r:?}");
    assert!(!out.join(".staging-4194305-1").exists() && out.join(".staging-4194305-0/keep.txt").is_file());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_commit_puts_every_file_in_place_and_leaves_nothing_else() {
    let out = tmp("whole");
    stage(&out, "1").commit().unwrap();
    let t = tree(&out);
    assert_eq!(t["sheet.vtu"], "sheet 1");
    assert_eq!(t["sheet_npy/only_1.npy"], "array 1");
    assert_eq!(t["table.csv"], "a,b\n1,1\n");
    assert!(t["table.csv.json"].contains("\"v\": \"1\""));
    assert!(t["summary.json"].contains("\"v\": \"1\""));
    assert!(hidden(&out).is_empty(), "{:?}", hidden(&out));
    // The next set replaces the directory whole (no only_1.npy beside only_2.npy).
    stage(&out, "2").commit().unwrap();
    assert_eq!(tree(&out), expected("2"));
    assert!(hidden(&out).is_empty());
    // Dropped without a commit: nothing changes, the staging directory goes.
    let set = stage(&out, "3");
    assert_eq!(hidden(&out).len(), 1);
    drop(set);
    assert_eq!(tree(&out), expected("2"));
    assert!(hidden(&out).is_empty());
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_commit_killed_at_any_step_recovers_to_the_old_or_the_new_set() {
    let (old, new) = (expected("old"), expected("new"));
    // The steps of this commit: the journal, 3 renames of files, move aside + rename of the
    // directory, the removal, the summary, the journal's removal, the staging directory's.
    const STEPS: usize = 10;
    for k in 0..=STEPS {
        let out = tmp(&format!("step-{k}"));
        stage(&out, "old").commit().unwrap();
        std::fs::write(out.join("stale.csv"), "of an earlier run").unwrap();
        let mut set = stage(&out, "new");
        set.remove("stale.csv").unwrap();
        set.remove("not_there").unwrap();
        let interrupted = set.commit_interrupted(k).unwrap();
        assert_eq!(interrupted, k < STEPS, "step {k}");
        // What the kill left: the staging directory (but after the last step), a journal
        // from the first step until the journal's removal.
        let journal_left = (1..STEPS - 1).contains(&k);
        let journals = hidden(&out).iter().filter(|n| n.starts_with(".commit-")).count();
        assert_eq!(journals, usize::from(journal_left), "step {k}: {:?}", hidden(&out));
        // A reader's roll-forward and the writer's recovery, twice (idempotent).
        let rolled = roll_forward(&out).unwrap();
        assert_eq!(rolled, usize::from(journal_left), "step {k}");
        let r = recover(&out).unwrap();
        assert_eq!(r.rolled_forward, 0);
        assert_eq!(r.staging_removed, usize::from(k == 0 || k == STEPS - 1), "step {k}: {r:?}");
        assert_eq!(recover(&out).unwrap(), Default::default());
        assert!(hidden(&out).is_empty(), "step {k}: {:?}", hidden(&out));
        let mut t = tree(&out);
        let stale = t.remove("stale.csv");
        if k == 0 {
            assert_eq!(t, old, "step {k}: the old set, untouched");
            assert!(stale.is_some());
        } else {
            assert_eq!(t, new, "step {k}: the new set, complete");
            assert!(stale.is_none(), "step {k}: the superseded file goes with the commit");
        }
        std::fs::remove_dir_all(&out).unwrap();
    }
}

#[test]
fn recovery_spares_a_running_writer_and_removes_dead_temp_files() {
    let out = tmp("live");
    stage(&out, "old").commit().unwrap();
    // A set that is still being written (its lock held by this process) and one of this
    // process's temp files stay; a temp file of a pid no process can have (above Linux's
    // pid_max) goes.
    let live = stage(&out, "new");
    let mine = format!(".checkpoint.json.ridgesim-tmp.{}", std::process::id());
    std::fs::write(out.join(&mine), "mine").unwrap();
    std::fs::write(out.join(".summary.json.ridgesim-tmp.4194305"), "dead").unwrap();
    std::fs::write(out.join(".sheet.vtu.ridgesim-tmp.4194305"), "dead").unwrap();
    // A user's files that only look like temp files (issue 32): never removed — not even one
    // named as ridgesim's temp files were before 0.3.3, nor a link named as they are now.
    let users = ["notes.tmp.txt", "data.tmp.4194305", "sheet.vtu.tmp.4194305"];
    for u in users {
        std::fs::write(out.join(u), "a user's file").unwrap();
    }
    #[cfg(unix)]
    std::os::unix::fs::symlink("notes.tmp.txt", out.join(".link.ridgesim-tmp.4194305")).unwrap();
    let r = recover(&out).unwrap();
    assert_eq!((r.rolled_forward, r.staging_removed, r.temp_removed), (0, 0, 2), "{r:?}");
    assert!(live.staging().is_dir(), "a running writer's staging directory stays");
    assert!(out.join(&mine).is_file() && users.iter().all(|u| out.join(u).is_file()));
    live.commit().unwrap();
    std::fs::remove_file(out.join(&mine)).unwrap();
    for u in users {
        std::fs::remove_file(out.join(u)).unwrap();
    }
    #[cfg(unix)]
    std::fs::remove_file(out.join(".link.ridgesim-tmp.4194305")).unwrap();
    assert_eq!(tree(&out), expected("new"));
    // A journal that is not one is an error naming it, never guessed at.
    std::fs::write(out.join(".commit-4194305-0.json"), "{").unwrap();
    let e = recover(&out).unwrap_err();
    assert!(e.to_string().contains(".commit-4194305-0.json"), "{e}");
    std::fs::write(out.join(".commit-4194305-0.json"), r#"{"ridgesim_commit":1,"staging":"../x","entries":[],"remove":[]}"#).unwrap();
    assert!(recover(&out).is_err(), "a journal pointing outside OUT");
    std::fs::remove_dir_all(&out).unwrap();
    // Names of result files are plain relative names.
    let names = tmp("names");
    let mut set = ResultSet::begin(&names).unwrap();
    for bad in ["../x", "/etc/x", ".hidden", "a/../../b", "a/.b", ""] {
        assert!(set.write(bad, b"x").is_err(), "{bad:?}");
        assert!(set.remove(bad).is_err(), "{bad:?}");
    }
    assert!(set.remove("a/b").is_err(), "only entries of OUT itself");
    drop(set);
    std::fs::remove_dir_all(&names).unwrap();
}

// --- the real process --------------------------------------------------------------------

fn ridgesim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ridgesim"))
}

fn relax(out: &Path, lambda: &str, resolution: &str) -> Command {
    let mut c = ridgesim();
    c.args(["relax", "--lambda", lambda, "--resolution", resolution, "--threads", "1", "--npy", "--quiet", "--out"]).arg(out);
    c.stdout(std::process::Stdio::null());
    c
}

/// The summaries that summary.json, sheet.vtu and sheet_npy/index.json of `out` record; they
/// must be one.
fn check_one_set(out: &Path) -> f64 {
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let vtu = ridgesim::io::vtu::read_vtu(&out.join("sheet.vtu")).unwrap();
    let (_, text) = vtu.metadata.iter().find(|(k, _)| k == "summary").unwrap();
    let in_vtu: serde_json::Value = serde_json::from_str(text).unwrap();
    assert_eq!(in_vtu, summary, "sheet.vtu and summary.json of different runs");
    let config = ridgesim::io::state::provenance(&vtu).unwrap().unwrap();
    assert_eq!(config.lambda, summary["lambda"].as_f64().unwrap());
    assert_eq!(vtu.points.len() as u64, summary["nodes"].as_u64().unwrap());
    let index: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("sheet_npy/index.json")).unwrap()).unwrap();
    assert_eq!(index["metadata"]["summary"], summary, "sheet_npy and summary.json of different runs");
    let positions = std::fs::metadata(out.join("sheet_npy/positions.npy")).unwrap().len();
    assert!(positions >= 24 * vtu.points.len() as u64, "positions.npy of another mesh");
    config.lambda
}

#[test]
fn relax_killed_at_random_moments_leaves_one_complete_result() {
    let out = tmp("killed");
    let t0 = Instant::now();
    assert!(relax(&out, "1e-2", "1").status().unwrap().success());
    assert_eq!(check_one_set(&out), 1e-2);
    // Each attempt relaxes another λ on a finer mesh (about 0.1 s on an idle machine, the last
    // third of it writing) and is killed after a seeded random delay of 0.3–1.1 times what an
    // uninterrupted run takes here and now.
    let whole = tmp("whole-run");
    let t = Instant::now();
    assert!(relax(&whole, "2e-2", "2").status().unwrap().success());
    let span = t.elapsed().as_micros() as u64;
    std::fs::remove_dir_all(&whole).unwrap();
    let lambdas = ["2e-2", "1.5e-2", "3e-2", "1e-2", "2.5e-2"];
    let mut rng = 0x5eed_u64;
    let (mut killed, mut mid_commit, mut new_set) = (0, 0, 0);
    let mut last = 1e-2;
    for attempt in 0..40 {
        let lambda = lambdas[attempt % lambdas.len()];
        rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let delay = Duration::from_micros(span * 3 / 10 + (rng >> 33) % (span * 8 / 10));
        let mut child = relax(&out, lambda, "2").spawn().unwrap();
        std::thread::sleep(delay);
        let finished = child.try_wait().unwrap().is_some();
        let _ = child.kill(); // SIGKILL
        child.wait().unwrap();
        killed += usize::from(!finished);
        mid_commit += usize::from(hidden(&out).iter().any(|n| n.starts_with(".commit-")));
        // Recovery: the library call, a reader (energy on the sheet), or the next run itself.
        match attempt % 3 {
            0 => {
                recover(&out).unwrap();
                assert!(hidden(&out).is_empty(), "{:?}", hidden(&out));
                let names = std::fs::read_dir(&out).unwrap().flatten().map(|e| e.file_name().into_string().unwrap()).collect::<Vec<_>>();
                assert!(names.iter().all(|n| !n.contains(".tmp.") && !n.contains(ridgesim::io::TEMP_TAG)), "{names:?}");
            }
            1 => {
                let o = ridgesim().args(["energy", "--json", "--mesh"]).arg(out.join("sheet.vtu")).output().unwrap();
                assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
                let e: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
                let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
                assert_eq!(e["config"], summary["config"], "energy read the sheet of another run");
            }
            _ => {} // the next attempt's own recovery at its start
        }
        if attempt % 3 != 2 {
            let lambda = check_one_set(&out);
            new_set += usize::from(lambda != last);
            last = lambda;
        }
    }
    // Finally a run to the end over whatever the last kill left.
    assert!(relax(&out, "4e-2", "1").status().unwrap().success());
    assert_eq!(check_one_set(&out), 4e-2);
    assert!(hidden(&out).is_empty());
    eprintln!(
        "a whole run {span} µs; {killed} of 40 runs killed, {mid_commit} of them between journal and its removal, {new_set} changes of set seen"
    );
    assert!(killed >= 10, "too few runs were killed before they ended ({killed})");
    assert!(t0.elapsed() < Duration::from_secs(60));
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn buckle_commits_its_states_series_and_tables_together_and_drops_what_a_rerun_does_not_write() {
    let out = tmp("buckle");
    let buckle = |extra: &[&str]| {
        let mut c = ridgesim();
        c.args(["buckle", "--lambda", "1.25e-3", "--resolution", "1", "--threads", "1", "--quiet", "--out"]).arg(&out).args(extra);
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    buckle(&["--pvd", "--npy", "--at-delta", "1e-3"]);
    for f in [
        "path.pvd",
        "path/step_0001.vtu",
        "delta_0.vtu",
        "profile_delta_0.csv.json",
        "rest_npy/index.json",
        "path/step_0001_npy/index.json",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    assert!(hidden(&out).is_empty() && !out.join("checkpoint.json").exists());
    // The rerun without those options: the states, series and copies of the first run would
    // describe another run beside the new summary, so they go with the commit.
    buckle(&[]);
    let mut names: Vec<String> = std::fs::read_dir(&out).unwrap().flatten().map(|e| e.file_name().into_string().unwrap()).collect();
    names.sort();
    let mut want: Vec<String> = vec!["path.csv".into(), "path.csv.json".into(), "summary.json".into()];
    for s in ["rest", "threshold", "buckled"] {
        want.extend([format!("{s}.vtu"), format!("profile_{s}.csv"), format!("profile_{s}.csv.json")]);
        want.extend([format!("bisector_{s}.csv"), format!("bisector_{s}.csv.json")]);
    }
    want.sort();
    assert_eq!(names, want);
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_second_run_into_a_busy_output_directory_is_refused() {
    // Issue 32: two runs into one --out raced silently. The first holds a lock on DIR for its
    // whole run; a second is refused with exit 2 before it computes or writes anything.
    let out = tmp("busy");
    let _ = std::fs::remove_dir_all(&out);
    let o = out.to_str().unwrap();
    let mut first = ridgesim().args(["relax", "--lambda", "1e-4", "--quiet", "--threads", "1", "--out", o]).spawn().unwrap();
    // (Probing the lock from here could refuse the first run itself: wait instead; the
    // relaxation takes seconds, its lock is taken in its first milliseconds.)
    std::thread::sleep(Duration::from_millis(700));
    let second = ridgesim().args(["mesh", "--lambda", "1e-2", "--resolution", "1", "--out", o]).output().unwrap();
    let running = first.try_wait().unwrap().is_none();
    if running {
        let err = String::from_utf8_lossy(&second.stderr);
        assert_eq!(second.status.code(), Some(2), "{err}");
        assert!(err.contains("another ridgesim run") && err.lines().count() == 1, "{err}");
        assert!(!out.join("mesh.vtu").exists());
    } else {
        eprintln!("note: the first run finished before the second started");
    }
    assert!(first.wait().unwrap().success());
    assert!(out.join("summary.json").is_file());
    // Once it is done the directory is free again.
    let third = ridgesim().args(["mesh", "--lambda", "1e-2", "--resolution", "1", "--out", o]).output().unwrap();
    assert!(third.status.success(), "{}", String::from_utf8_lossy(&third.stderr));
    let _ = std::fs::remove_dir_all(&out);
}
