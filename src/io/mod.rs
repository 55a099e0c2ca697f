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

pub use commit::{DirLock, Recovery, ResultSet, lock_dir, lock_directory, recover, roll_forward};

use std::fs::{self, File};
use std::io::{self, Write};
use std::path::Path;

/// Why [`read_text_capped`] gave no text.
#[derive(Debug)]
pub enum CappedReadError {
    /// There is no such file.
    NotFound(io::Error),
    /// Not a regular file (a directory, FIFO, socket or device — refused before it is opened,
    /// so a FIFO cannot block and /dev/zero cannot fill memory), larger than the cap, or not
    /// UTF-8: bad input.
    Refused(String),
    /// The file system failed.
    Io(io::Error),
}

impl CappedReadError {
    /// The crate's error for a read of `path` given as the option `field`: bad input (exit 2)
    /// naming it, or an I/O failure (exit 3) naming the file.
    pub fn into_error(self, path: &Path, field: &str) -> crate::Error {
        match self {
            CappedReadError::NotFound(e) | CappedReadError::Io(e) => crate::Error::io(path, e),
            CappedReadError::Refused(why) => crate::error::InputError::new(field, format!("{}: {why}", path.display())).into(),
        }
    }
}

/// Read a text file of at most `max_bytes` (issue 32 item 1: every reader bounded): a path
/// that is not a regular file is refused from its metadata, before it is opened; a file larger
/// than the cap is refused before it is read, and one that grows past it while being read is
/// refused too.
pub fn read_text_capped(path: &Path, max_bytes: u64) -> Result<String, CappedReadError> {
    let meta = fs::metadata(path)
        .map_err(|e| if e.kind() == io::ErrorKind::NotFound { CappedReadError::NotFound(e) } else { CappedReadError::Io(e) })?;
    if !meta.is_file() {
        return Err(CappedReadError::Refused("not a regular file (a directory, FIFO or device is not read)".into()));
    }
    if meta.len() > max_bytes {
        return Err(CappedReadError::Refused(format!("{} bytes, larger than the {max_bytes} bytes accepted here", meta.len())));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    let file = File::open(path).map_err(CappedReadError::Io)?;
    io::Read::read_to_end(&mut io::Read::take(file, max_bytes + 1), &mut bytes).map_err(CappedReadError::Io)?;
    if bytes.len() as u64 > max_bytes {
        return Err(CappedReadError::Refused(format!("grew past the {max_bytes} bytes accepted here while being read")));
    }
    String::from_utf8(bytes).map_err(|_| CappedReadError::Refused("not UTF-8 text".into()))
}

/// Write a typed result as pretty JSON, atomically ([`write_atomic`]); a failure names the file.
pub fn write_json(path: &Path, value: &impl serde::Serialize) -> Result<(), crate::Error> {
    let text = serde_json::to_string_pretty(value).map_err(|e| crate::Error::Failed(format!("{}: {e}", path.display())))?;
    write_atomic(path, text.as_bytes()).map_err(|e| crate::Error::io(path, e))
}

/// The tag of [`write_atomic`]'s temp files, `.NAME.ridgesim-tmp.<pid>`: hidden, and named so
/// that recovery removes only what ridgesim made (a user's `data.tmp.123` is never touched).
pub const TEMP_TAG: &str = ".ridgesim-tmp.";

/// The temp file [`write_atomic`] writes `file_name` through, for this process.
pub fn temp_name(file_name: &std::ffi::OsStr) -> std::ffi::OsString {
    let mut tmp = std::ffi::OsString::from(".");
    tmp.push(file_name);
    tmp.push(format!("{TEMP_TAG}{}", std::process::id()));
    tmp
}

/// Write bytes atomically: write to a temp file in the same directory
/// (`.name.ridgesim-tmp.<pid>`, [`temp_name`]), fsync, then rename over the target. Creates the
/// parent directory if missing. The temp file is created new (a leftover of the same name, of
/// a dead process that had this pid, is removed first), so a symlink planted there is never
/// written through.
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

    let tmp = dir.join(temp_name(file_name));

    let result = (|| {
        if fs::symlink_metadata(&tmp).is_ok() {
            fs::remove_file(&tmp)?;
        }
        let mut file = fs::OpenOptions::new().write(true).create_new(true).open(&tmp)?;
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
