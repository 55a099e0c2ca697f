//! A mesh's arrays as numpy `.npy` files, for `numpy.load` without any VTK reader.
//!
//! [`write_npy_dir`] writes, into one directory: `positions.npy` (`float64`, n × 3),
//! `triangles.npy` (`int64`, m × 3, indices into the positions), one file per point field
//! and per cell field (`NAME.npy`, `float64`, n or n × k; a cell field whose name a point field
//! already took is `cell_NAME.npy`), and `index.json`, which lists each file with its shape
//! and whether it is per point or per cell, and holds the mesh's metadata (the ridgesim
//! summary, parsed as JSON where it is JSON).

use super::vtu::{VtuError, VtuMesh};
use npyz::WriterBuilder as _;
use std::path::{Path, PathBuf};

/// One file of the directory, as listed in `index.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct NpyEntry {
    /// File name inside the directory.
    pub file: String,
    /// The field's name in the .vtu (`positions`, `triangles` for those two).
    pub name: String,
    /// `point`, `cell`, `positions` or `triangles`.
    pub kind: &'static str,
    /// The array's shape.
    pub shape: Vec<u64>,
    /// numpy dtype.
    pub dtype: &'static str,
}

fn npy_bytes<T: npyz::AutoSerialize + Copy>(shape: &[u64], values: &[T]) -> std::io::Result<Vec<u8>> {
    let mut buf = Vec::new();
    let mut w = npyz::WriteOptions::<T>::new().default_dtype().shape(shape).writer(&mut buf).begin_nd()?;
    w.extend(values.iter().copied())?;
    w.finish()?;
    Ok(buf)
}

/// A field name as a file name: ASCII letters, digits, `-` and `_` kept, anything else `_`.
fn file_stem(name: &str) -> String {
    let s: String = name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
    if s.is_empty() { "_".into() } else { s }
}

/// Write the arrays of `mesh` into `dir` (created if missing), each file atomically,
/// `index.json` last. Returns the entries written.
pub fn write_npy_dir(dir: &Path, mesh: &VtuMesh) -> Result<Vec<NpyEntry>, VtuError> {
    let io = |p: &Path, e: std::io::Error| VtuError::Io { path: p.to_path_buf(), source: e };
    let write = |name: &str, bytes: std::io::Result<Vec<u8>>| -> Result<PathBuf, VtuError> {
        let path = dir.join(name);
        let bytes = bytes.map_err(|e| io(&path, e))?;
        super::write_atomic(&path, &bytes).map_err(|e| io(&path, e))?;
        Ok(path)
    };
    let mut entries = Vec::new();
    let n = mesh.points.len() as u64;
    let coords: Vec<f64> = mesh.points.iter().flatten().copied().collect();
    write("positions.npy", npy_bytes(&[n, 3], &coords))?;
    entries.push(NpyEntry {
        file: "positions.npy".into(),
        name: "positions".into(),
        kind: "positions",
        shape: vec![n, 3],
        dtype: "float64",
    });
    let m = mesh.triangles.len() as u64;
    let tris: Vec<i64> = mesh.triangles.iter().flatten().map(|&v| v as i64).collect();
    write("triangles.npy", npy_bytes(&[m, 3], &tris))?;
    entries.push(NpyEntry { file: "triangles.npy".into(), name: "triangles".into(), kind: "triangles", shape: vec![m, 3], dtype: "int64" });
    let mut taken: Vec<String> = vec!["positions".into(), "triangles".into(), "index".into()];
    for (kind, arrays, count) in [("point", &mesh.point_data, n), ("cell", &mesh.cell_data, m)] {
        for a in arrays {
            let mut stem = file_stem(&a.name);
            if taken.contains(&stem) {
                stem = format!("{kind}_{stem}");
            }
            while taken.contains(&stem) {
                stem.push('_');
            }
            taken.push(stem.clone());
            let shape = if a.components == 1 { vec![count] } else { vec![count, a.components as u64] };
            let file = format!("{stem}.npy");
            write(&file, npy_bytes(&shape, &a.values))?;
            entries.push(NpyEntry { file, name: a.name.clone(), kind, shape, dtype: "float64" });
        }
    }
    let metadata: serde_json::Map<String, serde_json::Value> = mesh
        .metadata
        .iter()
        .map(|(k, v)| (k.clone(), serde_json::from_str(v).unwrap_or_else(|_| serde_json::Value::String(v.clone()))))
        .collect();
    let index = serde_json::json!({ "ridgesim_version": crate::VERSION, "arrays": entries, "metadata": metadata });
    write("index.json", Ok(serde_json::to_string_pretty(&index).unwrap_or_default().into_bytes()))?;
    Ok(entries)
}
