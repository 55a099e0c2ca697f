//! VTK XML UnstructuredGrid (`.vtu`) reading and writing for triangle meshes.
//!
//! The writer emits `Float64` points and data arrays, `Int64` connectivity/offsets and `UInt8`
//! cell types, either as zlib-compressed base64 (`format="binary"`, `header_type="UInt64"`,
//! `compressor="vtkZLibDataCompressor"`: [`VtuFormat::Binary`], the default) or as text with
//! every float printed in shortest round-trip form ([`VtuFormat::Ascii`]); either way
//! `read_vtu(write_vtu(m))` reproduces `m` bit for bit.
//!
//! The reader is a small hand-written XML parser that accepts what ParaView/VTK, pyvista and
//! meshio write: `format="ascii"`, `"binary"` (base64) and `"appended"` arrays (`<AppendedData
//! encoding="raw">` or `"base64"`), plain or zlib-compressed, `header_type` `UInt32` or
//! `UInt64`, either byte order; either quote style, attributes in any order, `Float32`/integer
//! data arrays, `Int32`/`UInt32`/... cell arrays, `<InformationKey>` children, comments. It
//! refuses files that are not regular files or are larger than [`MAX_INPUT_BYTES`] before
//! reading them, and checks every size a binary header claims before allocating.
//!
//! Metadata is stored as XML comments `<!-- ridgesim:KEY=VALUE -->` right
//! after the `<VTKFile>` opening tag, with key and value percent-escaped so
//! the comment contains no `--`, no line breaks and no characters XML forbids, and again as
//! `UInt8` arrays `ridgesim_KEY` (the value's UTF-8 bytes) in the grid's `<FieldData>`, which
//! VTK tools show and keep; the reader takes the comments, or the field data when a file has no
//! metadata comments (a file saved again by ParaView).
//!
//! The writer lives in `writer.rs` ([`write_vtu`], [`to_string`]), the reader in `reader.rs`
//! ([`read_vtu`], [`parse`]), the binary encodings in `binary.rs`.

mod binary;
mod reader;
mod writer;

pub use reader::{parse, parse_bytes, parse_bytes_with, read_vtu};
pub use writer::{to_string, to_string_as, write_vtu, write_vtu_as};

/// The largest input file read (2 GiB); larger ones are refused before reading.
pub const MAX_INPUT_BYTES: u64 = 2 << 30;

/// The most points a `.vtu` may declare (`NumberOfPoints`): ten times the largest mesh ridgesim
/// can solve in 24 GB (6.4e5 nodes, BENCHMARKS.md "Scale"). A larger claim is refused from the
/// attribute, before any array is decoded (a 654-byte file claiming 10¹² points aborted on
/// allocation).
pub const MAX_POINTS: usize = 10_000_000;

/// The most cells a `.vtu` may declare (`NumberOfCells`): two triangles per point.
pub const MAX_CELLS: usize = 2 * MAX_POINTS;

/// The most components a `DataArray` may declare (ridgesim writes at most 3; VTK tensors have 9).
pub const MAX_COMPONENTS: usize = 64;

/// The most bytes all the binary arrays of one file may decode to together (1 GiB, about six
/// times what a 10⁶-node state needs), checked from each array's header before it is
/// decompressed: a zlib bomb (1032:1 at most) stops there with a clear error instead of
/// growing to what its headers claim.
pub const MAX_DECODED_BYTES: usize = 1 << 30;

/// The bounds one `.vtu` read enforces; [`ReadLimits::default`] is the constants above, which
/// [`read_vtu`], [`parse`] and [`parse_bytes`] use ([`parse_bytes_with`] takes others).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReadLimits {
    /// [`MAX_POINTS`].
    pub max_points: usize,
    /// [`MAX_CELLS`].
    pub max_cells: usize,
    /// [`MAX_COMPONENTS`].
    pub max_components: usize,
    /// [`MAX_DECODED_BYTES`].
    pub max_decoded_bytes: usize,
}

impl Default for ReadLimits {
    fn default() -> Self {
        ReadLimits { max_points: MAX_POINTS, max_cells: MAX_CELLS, max_components: MAX_COMPONENTS, max_decoded_bytes: MAX_DECODED_BYTES }
    }
}

/// How a `.vtu` is written.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum VtuFormat {
    /// zlib-compressed binary, base64 inline (`format="binary"`, `UInt64` headers): small, exact.
    #[default]
    Binary,
    /// Plain text, shortest round-trip floats: readable and diffable, exact, ~4× larger.
    Ascii,
}

use std::path::{Path, PathBuf};

/// A named data array attached to points or cells; `components` values per entry, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct DataArray {
    /// The array's `Name` attribute.
    pub name: String,
    /// Values per entry (`NumberOfComponents`), at least 1.
    pub components: usize,
    /// `components` values per point or cell, entry after entry.
    pub values: Vec<f64>,
}

/// A triangle mesh with optional point/cell data and string metadata.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VtuMesh {
    /// Point positions.
    pub points: Vec<[f64; 3]>,
    /// Triangles as indices into `points`.
    pub triangles: Vec<[usize; 3]>,
    /// Arrays with one entry per point.
    pub point_data: Vec<DataArray>,
    /// Arrays with one entry per triangle.
    pub cell_data: Vec<DataArray>,
    /// Free-form key/value metadata, stored as `<!-- ridgesim:key=value -->`
    /// comments (escaped); round-trips exactly through [`read_vtu`]. Used to
    /// record config and version.
    pub metadata: Vec<(String, String)>,
}

impl VtuMesh {
    /// The first point data array called `name`.
    pub fn point_array(&self, name: &str) -> Option<&DataArray> {
        self.point_data.iter().find(|a| a.name == name)
    }

    /// The first cell data array called `name`.
    pub fn cell_array(&self, name: &str) -> Option<&DataArray> {
        self.cell_data.iter().find(|a| a.name == name)
    }
}

/// Error from reading or writing a `.vtu` file.
#[derive(Debug, thiserror::Error)]
pub enum VtuError {
    /// The file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// Invalid or unsupported content (or an invalid mesh passed to the writer).
    #[error("{path}: {message}")]
    Parse {
        /// The file (or the name given to [`parse`]).
        path: String,
        /// What is wrong, with its line where known.
        message: String,
    },
}

impl VtuError {
    /// A file that cannot be read or written is an I/O failure; unusable content is bad input.
    pub fn class(&self) -> crate::error::ErrorClass {
        match self {
            VtuError::Io { .. } => crate::error::ErrorClass::Io,
            VtuError::Parse { .. } => crate::error::ErrorClass::Input,
        }
    }
}

/// VTK cell type id of a linear triangle.
const VTK_TRIANGLE: usize = 5;
/// Prefix of metadata comments.
const META_PREFIX: &str = "ridgesim:";
/// Prefix of the `<FieldData>` arrays holding the metadata.
pub const FIELD_PREFIX: &str = "ridgesim_";

fn parse_error(path: &str, message: impl Into<String>) -> VtuError {
    VtuError::Parse { path: path.to_string(), message: message.into() }
}

/// An I/O error on `path`.
fn io_error(path: &Path, source: std::io::Error) -> VtuError {
    VtuError::Io { path: path.to_path_buf(), source }
}
