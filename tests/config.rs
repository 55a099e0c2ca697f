//! `--config FILE.toml` and `ridgesim config --print`: the printed defaults are a valid config,
//! command-line options override the file, and a bad file or key is exit 2 naming it.

use std::process::Command;

fn ridgesim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ridgesim")).args(args).output().unwrap()
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("ridgesim-config-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn printed_defaults_are_a_config_and_options_override_the_file() {
    let dir = tmp("print");
    for command in ["relax", "buckle", "modes", "collapse", "mesh", "theory"] {
        let r = ridgesim(&["config", "--print", command]);
        assert!(r.status.success(), "{command}: {}", String::from_utf8_lossy(&r.stderr));
        let text = String::from_utf8(r.stdout).unwrap();
        let table: toml::Table = text.parse().unwrap_or_else(|e| panic!("{command}: not TOML: {e}\n{text}"));
        assert!(command == "theory" || table.contains_key("lambda") || table.contains_key("lambdas"), "{command}: {text}");
    }
    // relax from its own printed defaults, with a file overriding two of them and the command
    // line overriding the file.
    let r = ridgesim(&["config", "--print", "relax"]);
    let mut text = String::from_utf8(r.stdout).unwrap();
    text = text.replace("lambda = 0.001", "lambda = 0.01").replace("# resolution =", "resolution = 1");
    let file = dir.join("relax.toml");
    std::fs::write(&file, text).unwrap();
    let out = dir.join("out");
    let run = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec!["relax", "--config", file.to_str().unwrap(), "--quiet", "--json", "--out", out.to_str().unwrap()];
        args.extend(extra);
        let r = ridgesim(&args);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        serde_json::from_slice(&r.stdout).unwrap()
    };
    let j = run(&[]);
    assert_eq!((j["lambda"].as_f64(), j["resolution"].as_u64()), (Some(0.01), Some(1)));
    let j = run(&["--lambda", "5e-3"]);
    assert_eq!(j["lambda"].as_f64(), Some(5e-3), "the command line overrides the file");
}

#[test]
fn a_bad_config_is_exit_2_naming_it() {
    let dir = tmp("bad");
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let cases = [
        (write("unknown.toml", "lamda = 1e-3\n"), "lamda"),
        (write("notoml.toml", "lambda = = 1\n"), "config"),
        (write("range.toml", "lambda = 0\n"), "lambda"),
        (write("table.toml", "[lambda]\nx = 1\n"), "config"),
        ("/nonexistent.toml".to_string(), "config"),
        (dir.to_str().unwrap().to_string(), "config"),
    ];
    for (file, field) in cases {
        let r = ridgesim(&["relax", "--config", &file, "--out", dir.join("out").to_str().unwrap()]);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{file}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{file}: {err}");
        assert!(err.contains(field), "{file}: {err}");
        assert!(!dir.join("out").exists(), "{file}: wrote output");
    }
    let r = ridgesim(&["config", "--print", "nosuch"]);
    assert_eq!(r.status.code(), Some(2));
}
