//! `ridgesim buckle --resume` (issue 14 item 4): a load path killed part way and resumed from
//! its checkpoint ends exactly where the uninterrupted run ends; a checkpoint made with another
//! configuration is refused, naming the field.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const ARGS: [&str; 9] = ["buckle", "--lambda", "1.25e-3", "--resolution", "1", "--threads", "1", "--quiet", "--out"];

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ridgesim-resume-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn command(out: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ridgesim"));
    c.args(ARGS).arg(out).args(extra);
    c
}

fn run(out: &Path, extra: &[&str]) -> Output {
    command(out, extra).output().unwrap()
}

/// The checkpoint's (load steps, phase), when there is one to read.
fn progress(out: &Path) -> Option<(usize, String)> {
    let text = std::fs::read_to_string(out.join("checkpoint.json")).ok()?;
    let j: serde_json::Value = serde_json::from_str(&text).ok()?;
    let cp = &j["stored"]["checkpoint"];
    let phase = cp["phase"].as_object()?.keys().next()?.clone();
    Some((cp["steps"].as_array()?.len(), phase))
}

/// SIGKILL `child` as soon as its checkpoint satisfies `when`; false if it finished first.
fn kill_when(mut child: Child, out: &Path, when: impl Fn(usize, &str) -> bool) -> bool {
    let t0 = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success(), "run ended with {status}");
            return false;
        }
        if let Some((steps, phase)) = progress(out)
            && when(steps, &phase)
        {
            child.kill().unwrap();
            let status = child.wait().unwrap();
            assert!(!status.success());
            return true;
        }
        assert!(t0.elapsed() < Duration::from_secs(300), "no checkpoint came");
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn summary(out: &Path) -> serde_json::Value {
    let mut j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    j.as_object_mut().unwrap().remove("seconds").expect("seconds");
    j.as_object_mut().unwrap().remove("timings").expect("timings");
    j
}

/// path.csv without its timing columns (solve_seconds, eigen_seconds).
fn path_rows(out: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(out.join("path.csv")).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let keep: Vec<usize> = (0..header.len()).filter(|&i| !header[i].ends_with("_seconds")).collect();
    assert_eq!(keep.len() + 2, header.len());
    text.lines()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            keep.iter().map(|&i| f[i]).collect::<Vec<_>>().join(",")
        })
        .collect()
}

#[test]
fn a_killed_load_path_resumes_to_the_uninterrupted_result() {
    // The uninterrupted run (--resume with no checkpoint: from scratch, saying so).
    let whole = dir("whole");
    let r = run(&whole, &["--resume"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(String::from_utf8_lossy(&r.stderr).contains("starting from scratch"));
    assert!(!whole.join("checkpoint.json").exists(), "the checkpoint is removed once the summary is written");

    // Killed while stepping, resumed and killed while bisecting (if caught), resumed to the end.
    let out = dir("killed");
    let child = command(&out, &[]).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    assert!(kill_when(child, &out, |steps, phase| steps >= 3 && phase == "stepping"), "the run ended before it was killed");
    assert!(!out.join("summary.json").exists());
    let (steps, _) = progress(&out).unwrap();
    assert!(steps >= 3);

    // A checkpoint from another configuration is refused, naming the field.
    let other = dir("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::copy(out.join("checkpoint.json"), other.join("checkpoint.json")).unwrap();
    let r = run(&other, &["--resume", "--growth", "1.3"]);
    assert_eq!(r.status.code(), Some(2), "{}", String::from_utf8_lossy(&r.stderr));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("growth"), "{err}");
    assert!(!other.join("summary.json").exists());

    // A stale temp file of a killed writer is removed at the start.
    std::fs::write(out.join(".summary.json.ridgesim-tmp.4194305"), b"partial").unwrap();
    let child = command(&out, &["--resume"]).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let killed_bisecting = kill_when(child, &out, |s, phase| s > steps && phase == "bisecting");
    if killed_bisecting {
        let r = run(&out, &["--resume"]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        assert!(String::from_utf8_lossy(&r.stderr).is_empty(), "--quiet resumes silently");
    } else {
        eprintln!("note: the resumed run finished before it could be killed while bisecting");
    }
    assert!(!out.join(".summary.json.ridgesim-tmp.4194305").exists());
    assert!(!out.join("checkpoint.json").exists());
    assert_eq!(summary(&out), summary(&whole), "summary.json differs from the uninterrupted run's");
    assert_eq!(path_rows(&out), path_rows(&whole), "path.csv differs from the uninterrupted run's");

    // A checkpoint is sealed by the SHA-256 of its body and checked (issue 32 item 4): an edit
    // is refused, and so is a consistently re-sealed one that cannot be a path's state (d₀ = 0,
    // a state of the wrong length) — exit 2 naming the field, nothing written, no panic.
    let text = std::fs::read_to_string(other.join("checkpoint.json")).unwrap();
    let body = text.strip_prefix("{\"sha256\":\"").unwrap()[64..].strip_prefix("\",\"stored\":").unwrap().strip_suffix('}').unwrap();
    let seal = |body: &str| {
        use sha2::Digest;
        let d: String = sha2::Sha256::digest(body.as_bytes()).iter().map(|b| format!("{b:02x}")).collect();
        format!("{{\"sha256\":\"{d}\",\"stored\":{body}}}")
    };
    let mut stored: serde_json::Value = serde_json::from_str(body).unwrap();
    let d0 = stored["checkpoint"]["d0"].clone();
    stored["checkpoint"]["d0"] = serde_json::json!(0.0);
    let zero_d0 = seal(&serde_json::to_string(&stored).unwrap());
    stored["checkpoint"]["d0"] = d0;
    stored["checkpoint"]["steps"][0][1].as_array_mut().unwrap().pop();
    let short_state = seal(&serde_json::to_string(&stored).unwrap());
    let edited = text.replacen("\"d0\":", "\"d0\":1", 1);
    for (case, content, needle) in [("edited", edited, "SHA-256"), ("d0 = 0", zero_d0, "d0"), ("short state", short_state, "steps[0]")] {
        let t = dir(&format!("tampered-{}", case.replace(' ', "_")));
        std::fs::create_dir_all(&t).unwrap();
        std::fs::write(t.join("checkpoint.json"), content).unwrap();
        let r = run(&t, &["--resume"]);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{case}: {err}");
        assert!(err.contains("resume") && err.contains(needle) && !err.contains("panicked"), "{case}: {err}");
        assert_eq!(std::fs::read_dir(&t).unwrap().count(), 1, "{case}: nothing written");
        let _ = std::fs::remove_dir_all(t);
    }
    for d in [whole, out, other] {
        let _ = std::fs::remove_dir_all(d);
    }
}
