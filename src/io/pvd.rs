//! ParaView collection files (`.pvd`): a time series of `.vtu` datasets that ParaView opens
//! as one source with a time slider.

use std::fmt::Write as _;
use std::path::Path;

/// One dataset of a series: its time value and its file, relative to the `.pvd`.
#[derive(Clone, Debug, PartialEq)]
pub struct PvdEntry {
    /// The `timestep` attribute (ParaView sorts and labels the series by it).
    pub timestep: f64,
    /// The dataset's file, relative to the directory of the `.pvd` (`/` separators).
    pub file: String,
}

/// The XML of a collection of `entries`.
pub fn pvd_string(entries: &[PvdEntry]) -> String {
    let mut out = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for e in entries {
        let file = e.file.replace('&', "&amp;").replace('"', "&quot;").replace('<', "&lt;");
        // `{:e}` round-trips and is what ParaView shows.
        let _ = writeln!(out, "    <DataSet timestep=\"{:e}\" group=\"\" part=\"0\" file=\"{file}\"/>", e.timestep);
    }
    out.push_str("  </Collection>\n</VTKFile>\n");
    out
}

/// Write the collection atomically.
pub fn write_pvd(path: &Path, entries: &[PvdEntry]) -> std::io::Result<()> {
    super::write_atomic(path, pvd_string(entries).as_bytes())
}
