//! One run's results committed together (issue 14 item 4): `io::ResultSet` stages a run's
//! files and directories and commits them with a journal; `io::recover` rolls forward a commit
//! killed at any step, and removes what a run killed before its commit left.

use ridgesim::io::{ResultSet, recover, roll_forward};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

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
    assert!(t.len() == 6, "{t:?}");
    t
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
    let mine = format!("checkpoint.json.tmp.{}", std::process::id());
    std::fs::write(out.join(&mine), "mine").unwrap();
    std::fs::write(out.join("summary.json.tmp.4194305"), "dead").unwrap();
    std::fs::write(out.join("sheet.vtu.tmp.4194305"), "dead").unwrap();
    std::fs::write(out.join("notes.tmp.txt"), "a user's file").unwrap();
    let r = recover(&out).unwrap();
    assert_eq!((r.rolled_forward, r.staging_removed, r.temp_removed), (0, 0, 2), "{r:?}");
    assert!(live.staging().is_dir(), "a running writer's staging directory stays");
    assert!(out.join(&mine).is_file() && out.join("notes.tmp.txt").is_file());
    live.commit().unwrap();
    std::fs::remove_file(out.join(&mine)).unwrap();
    std::fs::remove_file(out.join("notes.tmp.txt")).unwrap();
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
