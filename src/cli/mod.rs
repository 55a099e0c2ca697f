//! The command-line interface: a thin layer over the library. Every subcommand validates its
//! options through the library's typed configs (one place), prints a human summary or JSON, and
//! commits each run's results together ([`crate::io::ResultSet`]).

mod bench;
mod buckle_cmd;
mod collapse_cmd;
mod collect_cmd;
mod config_file;
mod cylinder_cmd;
mod energy_cmd;
mod export_cmd;
mod mesh_cmd;
mod modes_cmd;
mod relax_cmd;
mod render_cmd;
mod reproduce_cmd;
mod sweep_cmd;
mod theory_cmd;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// The version (as in every result file).
pub const VERSION: &str = crate::VERSION;

#[derive(Parser, Debug)]
#[command(
    name = "ridgesim",
    version,
    about = "Stretching ridges in thin elastic sheets: rest, load, buckling",
    long_about = None,
    allow_negative_numbers = true
)]
/// The `ridgesim` command line.
pub struct Cli {
    #[command(subcommand)]
    /// The subcommand.
    pub command: Command,
}

#[derive(Subcommand, Debug)]
/// The subcommands.
pub enum Command {
    /// Relax the ridge from its sharp fold to a certified minimum (the main job).
    Relax(relax_cmd::RelaxArgs),
    /// Push on the ridge's vertices until it buckles; threshold, path and observables.
    Buckle(buckle_cmd::BuckleArgs),
    /// Build the graded ridge mesh, write it in its sharp-fold start as .vtu, print a summary.
    Mesh(mesh_cmd::MeshArgs),
    /// Evaluate each energy term of a configuration read from a .vtu file.
    Energy(energy_cmd::EnergyArgs),
    /// Export the ridge (mesh, mirror planes, energies, a state) as a Surface Evolver datafile.
    Export(export_cmd::ExportArgs),
    /// Lowest normal modes (Hessian eigenpairs) at an equilibrium under load: eigenvalues, mode
    /// shapes as .vtu fields, localisation and position along the ridge.
    Modes(modes_cmd::ModesArgs),
    /// Experiment: bisector curvature profiles of several λ at equal Δ·λ^(-2/3), rescaled, and
    /// the spread of their collapse (docs/model.md §7).
    Collapse(collapse_cmd::CollapseArgs),
    /// The cylinder theory of docs/model.md §8 as numbers: classical stress and strain,
    /// wavelengths, mode-stiffness estimates, the second-curvature correction.
    Theory(theory_cmd::TheoryArgs),
    /// A thin cylindrical shell compressed axially: its buckling strain by load stepping and the
    /// Hessian's inertia, against the classical h/(R√(3(1−ν²))) (docs/model.md "The cylinder").
    Cylinder(cylinder_cmd::CylinderArgs),
    /// Print a command's defaults as a TOML config (`ridgesim config --print relax`); every
    /// command takes `--config FILE.toml` with the same keys, command-line options overriding it.
    Config(config_file::ConfigArgs),
    /// Benchmarks: assembly (1 and 2 threads side by side), or with --solvers Newton vs CG / L-BFGS,
    /// or with --modes shift-invert normal modes vs LOBPCG.
    Bench(bench::BenchArgs),
    /// Draw a .vtu state as a 3-D picture (PNG or SVG) shaded by a cell field, optionally with
    /// its mirror images (the cube-edge view).
    Render(render_cmd::RenderArgs),
    /// Run a study plan (TOML) into a resumable results store: all cases, one shard, or print a
    /// SLURM job-array script with --slurm.
    Sweep(sweep_cmd::SweepArgs),
    /// Merge a results store into one table (CSV and JSON), one row per case.
    Collect(collect_cmd::CollectArgs),
    /// The paper's studies in one command: runs them into resumable stores, then writes
    /// REPORT.md (every claim against the paper, with bands and verdicts) and the figures.
    Reproduce(reproduce_cmd::ReproduceArgs),
}

/// What a command can fail with: the library's error, whose class decides the exit code.
pub type CliError = crate::Error;

/// The exit code of an error: the one place where failure classes become exit codes.
pub fn exit_code(e: &crate::Error) -> u8 {
    e.class().exit_code()
}

/// What the process does on a panic (issue 32 item 5): a failed write to stdout or stderr — the
/// standard library's print macros panic on one — is an I/O failure, exit 3, or 0 for a closed
/// pipe (`ridgesim theory | head`), whose reader wanted no more; any other panic is one line
/// naming it as a bug, exit 1. Nothing is rolled back: results are only ever committed whole
/// (`io::commit`), so the output directory holds the old or the new complete result.
fn install_panic_hook() {
    std::panic::set_hook(Box::new(|info| {
        let payload = info.payload();
        let message = payload.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| payload.downcast_ref::<String>().cloned());
        let message = message.unwrap_or_else(|| "(no message)".to_string());
        if message.starts_with("failed printing to std") {
            if message.contains("Broken pipe") || message.contains("os error 32") {
                std::process::exit(0);
            }
            use std::io::Write;
            let _ = writeln!(std::io::stderr(), "error: writing the output: {message}");
            std::process::exit(3);
        }
        let place = info.location().map_or(String::new(), |l| format!(" at {}:{}", l.file(), l.line()));
        use std::io::Write;
        let _ = writeln!(
            std::io::stderr(),
            "error: internal error (a bug in ridgesim; please report it): {}{place}",
            message.replace('\n', " ")
        );
        std::process::exit(1);
    }));
}

/// Parse the command line, run the command, turn its error into the exit code.
pub fn main() -> ExitCode {
    install_panic_hook();
    let args = match config_file::expand(std::env::args_os().collect()) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(exit_code(&e));
        }
    };
    let mut command = <Cli as clap::CommandFactory>::command().args_override_self(true);
    let names: Vec<String> = command.get_subcommands().map(|s| s.get_name().to_string()).collect();
    for name in names {
        command = command.mut_subcommand(name, |s| s.args_override_self(true));
    }
    let parsed = command.try_get_matches_from(args).and_then(|m| <Cli as clap::FromArgMatches>::from_arg_matches(&m));
    let cli = match parsed {
        Ok(cli) => cli,
        Err(e) if matches!(e.kind(), clap::error::ErrorKind::DisplayHelp | clap::error::ErrorKind::DisplayVersion) => e.exit(),
        Err(e) => {
            // Bad input is one line that names the option (exit 2), like the library's own errors.
            let text = e.render().to_string();
            let line: Vec<&str> = text.lines().map(str::trim).filter(|l| !l.is_empty() && !l.starts_with("For more information")).collect();
            eprintln!("{}", line.join(" "));
            return ExitCode::from(2);
        }
    };
    let result = match cli.command {
        Command::Relax(a) => relax_cmd::run(a),
        Command::Buckle(a) => buckle_cmd::run(a),
        Command::Mesh(a) => mesh_cmd::run(a),
        Command::Energy(a) => energy_cmd::run(a),
        Command::Export(a) => export_cmd::run(a),
        Command::Modes(a) => modes_cmd::run(a),
        Command::Collapse(a) => collapse_cmd::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Theory(a) => theory_cmd::run(a),
        Command::Cylinder(a) => cylinder_cmd::run(a),
        Command::Config(a) => {
            if !a.print {
                Err(input("print", "say what to do: ridgesim config --print COMMAND"))
            } else {
                config_file::defaults_toml(&<Cli as clap::CommandFactory>::command(), &a.command).map(|t| print!("{t}"))
            }
        }
        Command::Render(a) => render_cmd::run(a),
        Command::Sweep(a) => sweep_cmd::run(a),
        Command::Collect(a) => collect_cmd::run(a),
        Command::Reproduce(a) => reproduce_cmd::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(exit_code(&e))
        }
    }
}

/// Options shared by every command that builds the ridge (docs/model.md §1–3).
#[derive(clap::Args, Debug, Clone)]
pub struct RidgeArgs {
    /// Thickness aspect ratio λ = sqrt(κ/(Yh))/X, 1e-7 ≤ λ ≤ 0.1.
    #[arg(long, default_value_t = 1e-3, allow_hyphen_values = true)]
    pub lambda: f64,
    /// Dihedral angle of the ridge in degrees, 60 ≤ angle ≤ 170 (90 = cube edge).
    #[arg(long, default_value_t = 90.0, allow_hyphen_values = true)]
    pub dihedral: f64,
    /// Flank length: short (square sheet) or long (kite, paper §4.4.2).
    #[arg(long, value_enum, default_value_t = crate::geometry::Flanks::Short)]
    pub flanks: crate::geometry::Flanks,
    /// Mesh resolution knob N ≥ 1 (1 = coarsest usable mesh).
    /// Default: 4, finer below λ = 5e-6 (⌈4 (5e-6/λ)^0.18⌉, 6 at λ = 1e-6) so that one more
    /// refinement changes the energy by < 1% (about a 2–2.5% error at the measured N⁻² rate).
    #[arg(long, allow_hyphen_values = true)]
    pub resolution: Option<u32>,
    /// Poisson ratio of the stretching energy.
    #[arg(long, default_value_t = 1.0 / 3.0, allow_hyphen_values = true)]
    pub nu: f64,
    /// Poisson ratio of the bending energy (the paper's 0).
    #[arg(long = "nu-b", default_value_t = 0.0, allow_hyphen_values = true)]
    pub nu_b: f64,
    /// Finest mesh spacing at the vertices in units of the thickness h, 0.2 ≤ F ≤ 2 (docs/model.md
    /// §3): a refinement study of the vertex cores. Below ~0.3 corner triangles may collapse.
    #[arg(long = "vertex-floor", default_value_t = crate::mesh::DEFAULT_VERTEX_FLOOR, allow_hyphen_values = true)]
    pub vertex_floor: f64,
    /// Resolve the ridge: at most 2πλ^{2/3}/N along the ridge (N cells per critical buckling
    /// wavelength, 2 ≤ N ≤ 64) within 2 ridge widths λ^{1/3} of the ridge line, graded into the
    /// flanks, and no node at the ridge midpoint (docs/model.md §3). Without it the spacing along
    /// the ridge is 0.06/resolution at every λ.
    #[arg(long = "ridge-cells", allow_hyphen_values = true)]
    pub ridge_cells: Option<u32>,
}

impl RidgeArgs {
    /// The resolution at thickness λ: the one asked for, or the default for λ.
    pub fn resolution_for(&self, lambda: f64) -> u32 {
        self.resolution.unwrap_or_else(|| crate::default_resolution(lambda))
    }

    /// The validated ridge configuration.
    pub fn config(&self) -> Result<crate::config::RidgeConfig, CliError> {
        let c = crate::config::RidgeConfig {
            lambda: self.lambda,
            dihedral_deg: self.dihedral,
            flanks: self.flanks,
            resolution: self.resolution_for(self.lambda),
            nu: self.nu,
            nu_b: self.nu_b,
            vertex_floor: self.vertex_floor,
            ridge_cells: self.ridge_cells,
        };
        c.validate()?;
        Ok(c)
    }
}

/// Threads for every compute command. The numbers do not depend on it beyond round-off
/// (relax, modes and buckling thresholds: 1 vs 2 threads agree to 1e-12 relative; the buckled
/// state to ~1e-9, and it may be the mirror image), and are bit-identical from run to run at a fixed
/// count.
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct ThreadArgs {
    /// Threads for assembly and linear algebra, 1 ≤ threads ≤ 256 (default: one per core).
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=256), allow_hyphen_values = true)]
    pub threads: Option<u16>,
}

impl ThreadArgs {
    /// The thread count: the one asked for, or one per core.
    pub fn count(&self) -> usize {
        self.threads.map_or_else(rayon::current_num_threads, usize::from)
    }

    /// Run `f` with this many threads (rayon's pool, which the solvers' settings follow).
    pub fn run<R: Send>(&self, f: impl FnOnce() -> R + Send) -> Result<R, CliError> {
        crate::parallel::with_threads(self.count(), f).map_err(|e| crate::Error::Failed(e.to_string()))
    }
}

/// Print JSON to stdout.
pub fn print_json(v: &impl serde::Serialize) {
    println!("{}", serde_json::to_string_pretty(v).unwrap_or_default());
}

/// Write a result file atomically (temp file, then rename); a failure names the file.
pub fn write_file(path: &std::path::Path, text: &str) -> Result<(), CliError> {
    crate::io::write_atomic(path, text.as_bytes()).map_err(|e| crate::Error::io(path, e))
}

/// Write a typed result as pretty JSON, atomically.
pub fn write_json(path: &std::path::Path, value: &impl serde::Serialize) -> Result<(), CliError> {
    crate::io::write_json(path, value)
}

/// Check, before any computation, that the output directory can be created and written:
/// an unwritable `--out` is an I/O failure (exit 3) found up front, with nothing computed.
pub fn check_output_dir(dir: &std::path::Path) -> Result<(), CliError> {
    std::fs::create_dir_all(dir).map_err(|e| crate::Error::io(dir, e))?;
    let probe = dir.join(format!(".ridgesim-write-test.{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|e| crate::Error::io(dir, e))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// [`check_output_dir`], then [`crate::io::recover`]: finish or clean up what a killed run left
/// in `dir` (a half-done commit is rolled forward, abandoned staging and temp files removed),
/// so that this run starts from one complete result set. Every command that writes into an
/// output directory calls this before computing.
///
/// The returned lock (an advisory `flock` on DIR itself, [`crate::io::lock_directory`]) is held
/// for the whole run: a second command writing into the same directory meanwhile is refused
/// (exit 2) instead of racing it.
pub fn prepare_output_dir(dir: &std::path::Path) -> Result<crate::io::DirLock, CliError> {
    check_output_dir(dir)?;
    let lock = crate::io::lock_directory(dir).map_err(|e| crate::Error::io(dir, e))?.ok_or_else(|| {
        input("out", format!("{} is being written by another ridgesim run; wait for it to finish or choose another --out", dir.display()))
    })?;
    let r = crate::io::recover(dir).map_err(|e| crate::Error::io(dir, e))?;
    if r.rolled_forward > 0 {
        eprintln!("ridgesim: finished {} interrupted commit(s) of an earlier run in {}", r.rolled_forward, dir.display());
    }
    Ok(lock)
}

/// Start the result set of this run in `dir` ([`crate::io::ResultSet`]).
pub fn begin(dir: &std::path::Path) -> Result<crate::io::ResultSet, CliError> {
    crate::io::ResultSet::begin(dir).map_err(|e| crate::Error::io(dir, e))
}

/// Commit a result set: every file in place together, `summary.json` last.
pub fn commit(set: crate::io::ResultSet) -> Result<(), CliError> {
    let out = set.out().to_path_buf();
    set.commit().map_err(|e| crate::Error::io(out, e))
}

/// Before reading `file` of a result directory: roll forward a commit that a killed run left
/// there, so that the file belongs to one complete set (best effort: a directory this process
/// cannot write is read as it is).
pub(crate) fn settle_input(file: &std::path::Path) {
    if let Some(dir) = file.parent() {
        let dir = if dir.as_os_str().is_empty() { std::path::Path::new(".") } else { dir };
        let _ = crate::io::roll_forward(dir);
    }
}

/// An input error naming `field`.
pub(crate) fn input(field: &str, message: impl Into<String>) -> CliError {
    crate::Error::Input(crate::error::InputError::new(field, message))
}

/// Reject an option that would be ignored without another.
pub(crate) fn requires(given: bool, option: &str, needs: &str) -> Result<(), CliError> {
    if given { Err(input(option, format!("has no effect without {needs}"))) } else { Ok(()) }
}

/// Progress output on stderr: when asked for and stderr is a terminal.
pub(crate) fn show_progress(quiet: bool, json: bool) -> bool {
    !quiet && !json && std::io::IsTerminal::is_terminal(&std::io::stderr())
}

// --- Output formats (issue 14): .vtu encoding, .npy copies, CSV sidecars ----------------------

/// How result meshes are written, for every command that writes .vtu (relax, buckle, modes,
/// mesh).
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct OutputArgs {
    /// .vtu encoding: binary (zlib-compressed base64, UInt64 headers; ParaView, VTK, meshio and
    /// pyvista read it) or ascii (plain text).
    #[arg(long = "vtu", value_enum, default_value_t = crate::io::vtu::VtuFormat::Binary)]
    pub vtu: crate::io::vtu::VtuFormat,
    /// Also write each NAME.vtu's arrays for numpy, as NAME_npy/{positions,triangles,FIELD}.npy
    /// with an index.json (shapes, point/cell, the summary).
    #[arg(long)]
    pub npy: bool,
}

impl OutputArgs {
    /// Stage `mesh` as `name` (`NAME.vtu`) of `set` in the chosen encoding; with `--npy` also
    /// its arrays as the directory [`npy_name`] of `name`, and without, an old one of an
    /// earlier run is removed with the commit (it would describe another state).
    pub fn write_vtu(&self, set: &mut crate::io::ResultSet, name: &str, mesh: &crate::io::vtu::VtuMesh) -> Result<(), CliError> {
        set.write_vtu(name, mesh, self.vtu)?;
        let npy = npy_name(name);
        if self.npy {
            set.write_npy_dir(&npy, mesh)?;
        } else if !npy.contains('/') {
            set.remove(&npy).map_err(|e| crate::Error::io(set.final_path(&npy), e))?;
        }
        Ok(())
    }
}

/// The directory of the .npy copies of `NAME.vtu`: `NAME_npy`.
pub fn npy_name(vtu: &str) -> String {
    format!("{}_npy", vtu.strip_suffix(".vtu").unwrap_or(vtu))
}

/// A start state read from a ridgesim .vtu (`--from FILE`): the ridge its provenance records
/// (the summary's `config`) and the reduced state of its positions ([`crate::io::state`]).
/// Ridge options left at their defaults take the file's values; one set to a value other than
/// the file's is an error naming it. Any problem with the file is an error naming `field`.
pub(crate) fn read_start(field: &str, path: &std::path::Path, args: &RidgeArgs) -> Result<(crate::config::Ridge, Vec<f64>), CliError> {
    use crate::io::vtu::VtuError;
    let name = path.display().to_string();
    settle_input(path);
    let vtu = crate::io::vtu::read_vtu(path).map_err(|e| match &e {
        VtuError::Io { source, .. } if source.kind() != std::io::ErrorKind::NotFound => e.into(),
        _ => input(field, e.to_string()),
    })?;
    let bad = |m: String| input(field, format!("{name}: {m}"));
    let c = crate::io::state::provenance(&vtu).map_err(|e| bad(e.to_string()))?.ok_or_else(|| {
        bad("no ridgesim provenance (a summary with the ridge's config); only files ridgesim wrote can be a start".into())
    })?;
    let d = crate::config::RidgeConfig::default();
    let differs = |given: f64, default: f64, file: f64| given != default && given != file;
    for (opt, given, default, file) in [
        ("lambda", args.lambda, d.lambda, c.lambda),
        ("dihedral", args.dihedral, d.dihedral_deg, c.dihedral_deg),
        ("nu", args.nu, d.nu, c.nu),
        ("nu-b", args.nu_b, d.nu_b, c.nu_b),
    ] {
        if differs(given, default, file) {
            return Err(input(
                opt,
                format!("got {given}, but the --{field} file's ridge has {file}; drop --{opt} or pass the file's value"),
            ));
        }
    }
    if args.flanks != d.flanks && args.flanks != c.flanks {
        return Err(input("flanks", format!("got {}, but the --{field} file's ridge has {} flanks", args.flanks.name(), c.flanks.name())));
    }
    if let Some(r) = args.resolution
        && r != c.resolution
    {
        return Err(input("resolution", format!("got {r}, but the --{field} file's ridge has resolution {}", c.resolution)));
    }
    crate::io::state::ridge_state_from_vtu(&vtu, &c).map_err(|e| bad(e.to_string()))
}

/// A typed summary as JSON, with `start_file` (the `--from` file) added when there is one, so
/// that the result records where it started.
pub(crate) fn with_start(summary: &impl serde::Serialize, from: Option<&std::path::Path>) -> serde_json::Value {
    let mut v = serde_json::to_value(summary).unwrap_or_default();
    if let (Some(p), Some(map)) = (from, v.as_object_mut()) {
        map.insert("start_file".into(), serde_json::Value::String(p.display().to_string()));
    }
    v
}
