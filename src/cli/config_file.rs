//! `--config FILE.toml` for every command, and `ridgesim config --print COMMAND`.
//!
//! A config file holds a command's options under their long names (`lambda = 1e-3`,
//! `at_delta = [1e-3, 2e-3]`, `no_refine = true`; `-` or `_` alike). Its options are put on the
//! command line *before* the user's own, and every option overrides an earlier occurrence of
//! itself, so options given on the command line override the file. An unknown key is the same
//! error as an unknown option (exit 2, naming it).

use super::{CliError, input};
use std::ffi::OsString;

/// Largest config file read (a config is a few lines).
const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// The command line with `--config FILE` replaced by the file's options, inserted right after the
/// subcommand name. Without `--config` the arguments are returned as they are.
pub fn expand(args: Vec<OsString>) -> Result<Vec<OsString>, CliError> {
    let Some(k) = args.iter().position(|a| a == "--config" || a.to_string_lossy().starts_with("--config=")) else {
        return Ok(args);
    };
    let (path, remove) = match args[k].to_string_lossy().strip_prefix("--config=") {
        Some(p) => (p.to_string(), 1),
        None => (args.get(k + 1).ok_or_else(|| input("config", "needs a file: --config FILE.toml"))?.to_string_lossy().into_owned(), 2),
    };
    let options = options_of(&read(&path)?, &path)?;
    let mut out: Vec<OsString> = args[..k].iter().chain(&args[k + remove..]).cloned().collect();
    if out.iter().skip(1).any(|a| a == "--config" || a.to_string_lossy().starts_with("--config=")) {
        return Err(input("config", "give one --config file"));
    }
    // After the program and subcommand names, before the user's own options.
    let at = 2.min(out.len());
    for (i, o) in options.into_iter().enumerate() {
        out.insert(at + i, o.into());
    }
    Ok(out)
}

fn read(path: &str) -> Result<toml::Table, CliError> {
    let meta = std::fs::metadata(path).map_err(|e| input("config", format!("{path}: {e}")))?;
    if !meta.is_file() {
        return Err(input("config", format!("{path}: not a regular file")));
    }
    if meta.len() > MAX_CONFIG_BYTES {
        return Err(input("config", format!("{path}: {} bytes, a config holds at most {MAX_CONFIG_BYTES}", meta.len())));
    }
    let text = std::fs::read_to_string(path).map_err(|e| input("config", format!("{path}: {e}")))?;
    text.parse::<toml::Table>().map_err(|e| input("config", format!("{path}: {}", e.to_string().lines().next().unwrap_or("not TOML"))))
}

/// The `--option value` pairs of a config table.
fn options_of(table: &toml::Table, path: &str) -> Result<Vec<String>, CliError> {
    let mut out = Vec::new();
    for (key, value) in table {
        let flag = format!("--{}", key.replace('_', "-"));
        let scalar = |v: &toml::Value| -> Result<String, CliError> {
            match v {
                toml::Value::String(s) => Ok(s.clone()),
                toml::Value::Integer(i) => Ok(i.to_string()),
                toml::Value::Float(f) => Ok(format!("{f:e}")),
                toml::Value::Boolean(b) => Ok(b.to_string()),
                _ => Err(input("config", format!("{path}: {key}: a number, string, boolean or list of them"))),
            }
        };
        match value {
            toml::Value::Boolean(true) => out.push(flag),
            toml::Value::Boolean(false) => {}
            toml::Value::Array(items) => {
                let items: Vec<String> = items.iter().map(scalar).collect::<Result<_, _>>()?;
                out.push(format!("{flag}={}", items.join(",")));
            }
            v => out.push(format!("{flag}={}", scalar(v)?)),
        }
    }
    Ok(out)
}

/// The defaults of `command`'s options as a TOML config (options without a default commented
/// out), for `ridgesim config --print COMMAND`.
pub fn defaults_toml(cli: &clap::Command, command: &str) -> Result<String, CliError> {
    let names: Vec<String> = cli.get_subcommands().map(|s| s.get_name().to_string()).filter(|n| n != "config").collect();
    let sub = cli
        .find_subcommand(command)
        .filter(|_| command != "config")
        .ok_or_else(|| input("command", format!("got '{command}', allowed: {}", names.join(", "))))?;
    let mut out = format!("# ridgesim {} {command}: defaults (ridgesim {command} --config FILE.toml)\n", crate::VERSION);
    for arg in sub.get_arguments() {
        let Some(long) = arg.get_long() else { continue };
        if matches!(long, "help" | "version" | "config") {
            continue;
        }
        let key = long.replace('-', "_");
        let help = arg.get_help().map(|h| h.to_string()).unwrap_or_default();
        let help = help.lines().next().unwrap_or("");
        let takes_value = arg.get_action().takes_values();
        let defaults: Vec<String> = arg.get_default_values().iter().map(|v| v.to_string_lossy().into_owned()).collect();
        out += &format!("# {help}\n");
        out += &if !takes_value {
            format!("{key} = false\n")
        } else if defaults.is_empty() {
            format!("# {key} =\n")
        } else {
            let toml_value = |v: &str| if v.parse::<f64>().is_ok() { v.to_string() } else { format!("{v:?}") };
            if defaults.len() == 1 && !defaults[0].contains(',') {
                format!("{key} = {}\n", toml_value(&defaults[0]))
            } else {
                let items: Vec<String> = defaults.iter().flat_map(|d| d.split(',')).map(toml_value).collect();
                format!("{key} = [{}]\n", items.join(", "))
            }
        };
    }
    Ok(out)
}

/// `ridgesim config --print COMMAND`.
#[derive(clap::Args, Debug)]
pub struct ConfigArgs {
    /// Print the defaults of COMMAND's options as a TOML config file.
    #[arg(long)]
    pub print: bool,
    /// The command (relax, buckle, modes, collapse, mesh, energy, theory, …).
    pub command: String,
}
