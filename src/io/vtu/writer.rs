//! Writing `.vtu` text: validation, the XML (ASCII or zlib-compressed binary), shortest
//! round-trip floats, metadata as comments and as `<FieldData>`.

use super::{DataArray, FIELD_PREFIX, META_PREFIX, VTK_TRIANGLE, VtuError, VtuFormat, VtuMesh, io_error, parse_error};
use std::fmt::Write as _;
use std::path::Path;

/// Validate `mesh` and write it atomically (see [`crate::io::write_atomic`]) in the default
/// format, [`VtuFormat::Binary`] (zlib-compressed, base64, `UInt64` headers).
pub fn write_vtu(path: &Path, mesh: &VtuMesh) -> Result<(), VtuError> {
    write_vtu_as(path, mesh, VtuFormat::default())
}

/// Validate `mesh` and write it atomically in `format`.
pub fn write_vtu_as(path: &Path, mesh: &VtuMesh, format: VtuFormat) -> Result<(), VtuError> {
    validate(mesh, &path.display().to_string())?;
    crate::io::write_atomic(path, to_string_as(mesh, format).as_bytes()).map_err(|e| io_error(path, e))
}

/// Check everything the reader would reject, so that whatever is written
/// can be read back.
fn validate(mesh: &VtuMesh, path: &str) -> Result<(), VtuError> {
    for (i, p) in mesh.points.iter().enumerate() {
        if let Some(c) = p.iter().find(|c| !c.is_finite()) {
            return Err(parse_error(path, format!("point {i} has a non-finite coordinate ({c})")));
        }
    }
    let n = mesh.points.len();
    for (i, t) in mesh.triangles.iter().enumerate() {
        if let Some(v) = t.iter().find(|&&v| v >= n) {
            return Err(parse_error(path, format!("triangle {i} references point {v}, but there are only {n} points")));
        }
    }
    validate_arrays(&mesh.point_data, "point", n, "points", path)?;
    validate_arrays(&mesh.cell_data, "cell", mesh.triangles.len(), "cells", path)
}

fn validate_arrays(arrays: &[DataArray], kind: &str, count: usize, unit: &str, path: &str) -> Result<(), VtuError> {
    for a in arrays {
        if !a.name.chars().all(is_xml_char) {
            return Err(parse_error(path, format!("{kind} data name {:?} contains a character XML cannot store", a.name)));
        }
        let what = format!("{kind} data '{}'", a.name);
        if a.components == 0 {
            return Err(parse_error(path, format!("{what} has 0 components")));
        }
        let expected = count.checked_mul(a.components).ok_or_else(|| parse_error(path, format!("{what} is too large")))?;
        if a.values.len() != expected {
            return Err(parse_error(
                path,
                format!("{what} has {} values, expected {expected} ({count} {unit} x {} components)", a.values.len(), a.components),
            ));
        }
    }
    Ok(())
}

/// The ASCII XML text of `mesh` ([`VtuFormat::Ascii`]). Does not validate; [`write_vtu`] does.
pub fn to_string(mesh: &VtuMesh) -> String {
    to_string_as(mesh, VtuFormat::Ascii)
}

/// The XML text of `mesh` in `format`. Does not validate; [`write_vtu_as`] does.
///
/// Every metadata entry is written twice: as the comment `<!-- ridgesim:KEY=VALUE -->` and as
/// a `UInt8` array `ridgesim_KEY` of the value's UTF-8 bytes in the grid's `<FieldData>`, which
/// ParaView and pyvista show (`field_data`) and keep when they save the file again.
pub fn to_string_as(mesh: &VtuMesh, format: VtuFormat) -> String {
    let fmt = format;
    let data_len: usize = mesh.point_data.iter().chain(&mesh.cell_data).map(|a| a.values.len()).sum();
    let mut out = String::with_capacity(1024 + 24 * (3 * mesh.points.len() + data_len) + 32 * mesh.triangles.len());

    out.push_str("<?xml version=\"1.0\"?>\n");
    out.push_str("<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\"");
    if fmt == VtuFormat::Binary {
        out.push_str(" compressor=\"vtkZLibDataCompressor\"");
    }
    out.push_str(">\n");
    for (key, value) in &mesh.metadata {
        out.push_str("<!-- ");
        out.push_str(META_PREFIX);
        escape_meta(key, true, &mut out);
        out.push('=');
        escape_meta(value, false, &mut out);
        out.push_str(" -->\n");
    }
    out.push_str("  <UnstructuredGrid>\n");
    if !mesh.metadata.is_empty() {
        out.push_str("    <FieldData>\n");
        for (key, value) in &mesh.metadata {
            let name = format!("{FIELD_PREFIX}{key}");
            write_array(&mut out, fmt, "UInt8", Some(&name), 1, Some(value.len()), Values::U8(value.as_bytes()));
        }
        out.push_str("    </FieldData>\n");
    }
    // Writing into a String cannot fail, so fmt results are ignored below.
    let _ = writeln!(out, "    <Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">", mesh.points.len(), mesh.triangles.len());

    for (section, arrays) in [("PointData", &mesh.point_data), ("CellData", &mesh.cell_data)] {
        let _ = writeln!(out, "      <{section}>");
        for a in arrays {
            write_array(&mut out, fmt, "Float64", Some(&a.name), a.components, None, Values::F64(&a.values));
        }
        let _ = writeln!(out, "      </{section}>");
    }

    out.push_str("      <Points>\n");
    let coords: Vec<f64> = mesh.points.iter().flatten().copied().collect();
    write_array(&mut out, fmt, "Float64", None, 3, None, Values::F64(&coords));
    out.push_str("      </Points>\n");

    out.push_str("      <Cells>\n");
    let conn: Vec<i64> = mesh.triangles.iter().flatten().map(|&v| v as i64).collect();
    let offsets: Vec<i64> = (1..=mesh.triangles.len()).map(|i| 3 * i as i64).collect();
    let types = vec![VTK_TRIANGLE as u8; mesh.triangles.len()];
    write_array(&mut out, fmt, "Int64", Some("connectivity"), 1, None, Values::Triangles(&conn));
    write_array(&mut out, fmt, "Int64", Some("offsets"), 1, None, Values::I64(&offsets));
    write_array(&mut out, fmt, "UInt8", Some("types"), 1, None, Values::U8(&types));
    out.push_str("      </Cells>\n");

    out.push_str("    </Piece>\n  </UnstructuredGrid>\n</VTKFile>\n");
    out
}

/// The values of one DataArray.
enum Values<'a> {
    F64(&'a [f64]),
    I64(&'a [i64]),
    /// Connectivity: three to a line in ASCII.
    Triangles(&'a [i64]),
    U8(&'a [u8]),
}

/// A DataArray element of VTK type `ty`, ASCII or compressed binary.
fn write_array(
    out: &mut String,
    fmt: VtuFormat,
    ty: &str,
    name: Option<&str>,
    components: usize,
    tuples: Option<usize>,
    values: Values<'_>,
) {
    let _ = write!(out, "        <DataArray type=\"{ty}\"");
    if let Some(name) = name {
        out.push_str(" Name=\"");
        escape_attr(name, out);
        out.push('"');
    }
    if matches!(values, Values::F64(_)) {
        let _ = write!(out, " NumberOfComponents=\"{components}\"");
    }
    if let Some(n) = tuples {
        let _ = write!(out, " NumberOfTuples=\"{n}\"");
    }
    let _ = writeln!(out, " format=\"{}\">", if fmt == VtuFormat::Binary { "binary" } else { "ascii" });
    if fmt == VtuFormat::Binary {
        let bytes: Vec<u8> = match values {
            Values::F64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::I64(v) | Values::Triangles(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::U8(v) => v.to_vec(),
        };
        out.push_str("          ");
        super::binary::encode_zlib_base64(&bytes, out);
        out.push('\n');
    } else {
        match values {
            Values::F64(v) => write_f64_rows(out, components, v),
            Values::Triangles(v) => {
                for t in v.chunks(3) {
                    let _ = writeln!(out, "          {} {} {}", t[0], t[1], t[2]);
                }
            }
            Values::I64(v) => write_rows(out, 12, v.iter().map(|&x| x as usize)),
            Values::U8(v) => write_rows(out, 32, v.iter().map(|&x| x as usize)),
        }
    }
    out.push_str("        </DataArray>\n");
}

/// Float64 ASCII values; one tuple per line (several scalars per line).
fn write_f64_rows(out: &mut String, components: usize, values: &[f64]) {
    let per_line = if components == 1 { 8 } else { components };
    for row in values.chunks(per_line.max(1)) {
        out.push_str("          ");
        for (i, &v) in row.iter().enumerate() {
            if i > 0 {
                out.push(' ');
            }
            push_f64(out, v);
        }
        out.push('\n');
    }
}

/// Integers, `per_line` to a line.
fn write_rows(out: &mut String, per_line: usize, values: impl Iterator<Item = usize>) {
    for (i, v) in values.enumerate() {
        if i % per_line == 0 {
            if i > 0 {
                out.push('\n');
            }
            out.push_str("          ");
        } else {
            out.push(' ');
        }
        let _ = write!(out, "{v}");
    }
    if !out.ends_with('\n') {
        out.push('\n');
    }
}

/// Shortest representation that parses back to exactly `v` (both `{}` and
/// `{:e}` round-trip); plain notation for moderate magnitudes, else exponent.
fn push_f64(out: &mut String, v: f64) {
    let a = v.abs();
    if a == 0.0 || !a.is_finite() || (1e-5..1e16).contains(&a) {
        let _ = write!(out, "{v}");
    } else {
        let _ = write!(out, "{v:e}");
    }
}

/// Characters allowed in an XML 1.0 document.
fn is_xml_char(c: char) -> bool {
    matches!(c, '\t' | '\n' | '\r' | '\u{20}'..='\u{D7FF}' | '\u{E000}'..='\u{FFFD}' | '\u{10000}'..)
}

/// Escape an attribute value (double-quoted); whitespace controls become
/// character references so attribute normalisation keeps them.
fn escape_attr(s: &str, out: &mut String) {
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\t' => out.push_str("&#9;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            _ => out.push(c),
        }
    }
}

/// Percent-escape metadata for a comment: `%`, `-`, ASCII controls and
/// non-XML characters always; in keys also `=` and spaces; in values spaces
/// at either end (the reader trims the comment body).
fn escape_meta(s: &str, is_key: bool, out: &mut String) {
    for (i, c) in s.char_indices() {
        let at_edge = i == 0 || i + c.len_utf8() == s.len();
        let escape =
            c == '%' || c == '-' || c.is_ascii_control() || !is_xml_char(c) || (is_key && (c == '=' || c == ' ')) || (c == ' ' && at_edge);
        if escape {
            let mut buf = [0u8; 4];
            for b in c.encode_utf8(&mut buf).bytes() {
                let _ = write!(out, "%{b:02X}");
            }
        } else {
            out.push(c);
        }
    }
}
