//! File input/output: mesh formats, sheet states as meshes, and crash-safe file writing:
//! single files atomically ([`write_atomic`]), one run's result files together
//! ([`ResultSet`], [`recover`]; see [`commit`]).

pub mod commit;
pub mod evolver;
pub mod npy;
pub mod pvd;
pub mod state;
pub mod table;
pub mod vtu;

pub use commit::{DirLock, Recovery, ResultSet, lock_dir, recover, roll_forward};

use std::fs::{self, File};
use std::io::{self, Write};
use std::path::Path;

/// Write a typed result as pretty JSON, atomically ([`write_atomic`]); a failure names the file.
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<(), crate::Error> {
    let text = serde_json::to_string_pretty(value).map_err(|e| crate::Error::Failed(format!("{}: {e}", path.display())))?;
    write_atomic(path, text.as_bytes()).map_err(|e| crate::Error::io(path, e))
}

/// Write bytes atomically: write to a temp file in the same directory
/// (`name.tmp.<pid>`), fsync, then rename over the target. Creates the parent
/// directory if missing.
///
/// Readers of `path` see either the old contents or the complete new contents,
/// never a partial file. On failure the temp file is removed (best effort).
/// Note that two threads of one process writing the *same* target at the same
/// time share the temp name and must be serialised by the caller.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let file_name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, format!("{}: path has no file name", path.display())))?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    fs::create_dir_all(dir)?;

    let mut tmp_name = file_name.to_os_string();
    tmp_name.push(format!(".tmp.{}", std::process::id()));
    let tmp = dir.join(tmp_name);

    let result = (|| {
        let mut file = File::create(&tmp)?;
        file.write_all(bytes)?;
        file.sync_all()?;
        drop(file);
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
        return result;
    }
    // Make the rename itself durable. Not every platform can open or fsync a
    // directory, and the data is already safely in place, so ignore errors.
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}
