//! Reading `.vtu` files: a small XML parser and the VTK UnstructuredGrid structure on top.

use super::binary::{self, Layout, Numbers};
use super::{DataArray, FIELD_PREFIX, MAX_INPUT_BYTES, META_PREFIX, ReadLimits, VTK_TRIANGLE, VtuError, VtuMesh, io_error, parse_error};
use std::borrow::Cow;
use std::cell::Cell;
use std::fmt;
use std::path::Path;

/// Deepest element nesting accepted (VTK files use about 7 levels).
const MAX_DEPTH: usize = 64;
const INT_TYPES: &[&str] = &["Int8", "Int16", "Int32", "Int64", "UInt8", "UInt16", "UInt32", "UInt64"];
const FLOAT_TYPES: &[&str] = &["Float32", "Float64"];

/// Inverse of the writer's `escape_meta`.
fn unescape_meta(s: &str) -> Result<String, String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = b.get(i + 1..i + 3).filter(|h| h.iter().all(u8::is_ascii_hexdigit));
            let Some(hex) = hex else {
                return Err(format!("invalid %-escape in metadata comment near '{}'", shorten(&s[i..])));
            };
            // Two ASCII hex digits always form a valid u8.
            let hi = (hex[0] as char).to_digit(16).unwrap_or(0);
            let lo = (hex[1] as char).to_digit(16).unwrap_or(0);
            out.push((hi * 16 + lo) as u8);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| "metadata comment is not valid UTF-8 after unescaping".to_string())
}

/// Read and parse a `.vtu` file. A path that is not a regular file (a directory, a FIFO, a
/// device such as `/dev/zero`) or a file larger than [`MAX_INPUT_BYTES`] is refused from its
/// metadata, before anything is read (a [`VtuError::Parse`]: bad input).
pub fn read_vtu(path: &Path) -> Result<VtuMesh, VtuError> {
    let name = path.display().to_string();
    let meta = std::fs::metadata(path).map_err(|e| io_error(path, e))?;
    if !meta.is_file() {
        return Err(parse_error(&name, "not a regular file (a directory, FIFO or device cannot be read as a mesh)"));
    }
    if meta.len() > MAX_INPUT_BYTES {
        return Err(parse_error(&name, format!("file is {} bytes, larger than the {MAX_INPUT_BYTES} bytes accepted", meta.len())));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    std::io::Read::read_to_end(
        &mut std::io::Read::take(std::fs::File::open(path).map_err(|e| io_error(path, e))?, MAX_INPUT_BYTES + 1),
        &mut bytes,
    )
    .map_err(|e| io_error(path, e))?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(parse_error(&name, format!("file grew past the {MAX_INPUT_BYTES} bytes accepted while being read")));
    }
    parse_bytes(&bytes, &name)
}

/// Parse `.vtu` XML text. `path_for_messages` prefixes error messages.
pub fn parse(text: &str, path_for_messages: &str) -> Result<VtuMesh, VtuError> {
    parse_bytes(text.as_bytes(), path_for_messages)
}

/// Parse the bytes of a `.vtu` file: the XML, and raw binary `<AppendedData>` after it when
/// there is some. `path_for_messages` prefixes error messages.
pub fn parse_bytes(bytes: &[u8], path_for_messages: &str) -> Result<VtuMesh, VtuError> {
    parse_bytes_with(bytes, path_for_messages, ReadLimits::default())
}

/// [`parse_bytes`] within these [`ReadLimits`].
pub fn parse_bytes_with(bytes: &[u8], path_for_messages: &str, limits: ReadLimits) -> Result<VtuMesh, VtuError> {
    let name = path_for_messages;
    // Appended data may be raw binary: the XML before it is parsed (closed by `</VTKFile>`),
    // and the data after its `_` marker is addressed by the arrays' offsets.
    let (head, appended) = match find_bytes(bytes, b"<AppendedData") {
        None => (bytes, None),
        Some(at) => {
            let close = find_bytes(&bytes[at..], b">")
                .map(|i| at + i)
                .ok_or_else(|| parse_error(name, "truncated file: unterminated <AppendedData> tag"))?;
            let tag = String::from_utf8_lossy(&bytes[at..close]);
            let raw = if tag.contains("encoding=\"base64\"") || tag.contains("encoding='base64'") {
                false
            } else if tag.contains("encoding=\"raw\"") || tag.contains("encoding='raw'") {
                true
            } else {
                return Err(parse_error(name, "<AppendedData> has no encoding=\"raw\" or \"base64\""));
            };
            let marker = bytes[close + 1..]
                .iter()
                .position(|b| !b.is_ascii_whitespace())
                .map(|i| close + 1 + i)
                .filter(|&i| bytes[i] == b'_')
                .ok_or_else(|| parse_error(name, "<AppendedData> does not start with the '_' marker"))?;
            (&bytes[..at], Some((raw, &bytes[marker + 1..])))
        }
    };
    let text: Cow<'_, str> = match std::str::from_utf8(head) {
        Ok(t) if appended.is_none() => Cow::Borrowed(t),
        Ok(t) => Cow::Owned(format!("{t}</VTKFile>")),
        Err(utf8) => return Err(parse_error(name, format!("file is not valid UTF-8 (at byte {})", utf8.valid_up_to()))),
    };
    let cx = Ctx {
        text: &text,
        path: name,
        layout: Layout { header_bytes: 4, compressed: false, little_endian: true },
        appended: None,
        limits,
        decoded: Cell::new(0),
    };
    let doc = parse_xml(&cx)?;
    let root = &doc.root;
    let layout = layout_of(&cx, root)?;
    let appended = appended.map(|(raw, data)| {
        if raw {
            (true, Cow::Borrowed(data))
        } else {
            (false, Cow::Owned(data.iter().copied().take_while(|&b| b != b'<').filter(|b| !b.is_ascii_whitespace()).collect()))
        }
    });
    let cx =
        Ctx { text: &text, path: name, layout, appended: appended.as_ref().map(|(r, d)| (*r, d.as_ref())), limits, decoded: Cell::new(0) };
    parse_doc(&cx, &doc)
}

fn find_bytes(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

/// The binary layout from the `<VTKFile>` attributes.
fn layout_of(cx: &Ctx<'_>, root: &Element<'_>) -> Result<Layout, VtuError> {
    let header_bytes = match root.attr("header_type") {
        None | Some("UInt32") => 4,
        Some("UInt64") => 8,
        Some(t) => return Err(cx.err_at(root.offset, format!("unsupported header_type=\"{}\" (UInt32 or UInt64)", shorten(t)))),
    };
    let little_endian = match root.attr("byte_order") {
        None | Some("LittleEndian") => true,
        Some("BigEndian") => false,
        Some(b) => return Err(cx.err_at(root.offset, format!("unknown byte_order=\"{}\"", shorten(b)))),
    };
    let compressed = match root.attr("compressor") {
        None | Some("") => false,
        Some("vtkZLibDataCompressor") => true,
        Some(c) => {
            return Err(cx.err_at(root.offset, format!("compressor=\"{}\" is not supported (only vtkZLibDataCompressor)", shorten(c))));
        }
    };
    Ok(Layout { header_bytes, compressed, little_endian })
}

fn parse_doc(cx: &Ctx<'_>, doc: &Document<'_>) -> Result<VtuMesh, VtuError> {
    let root = &doc.root;
    if root.name != "VTKFile" {
        return Err(cx.err_at(root.offset, format!("root element is <{}>, expected <VTKFile>", root.name)));
    }
    if let Some(t) = root.attr("type")
        && t != "UnstructuredGrid"
    {
        return Err(cx.err_at(root.offset, format!("VTKFile type is '{t}'; only UnstructuredGrid is supported")));
    }
    let grid = root.child("UnstructuredGrid").ok_or_else(|| cx.err_at(root.offset, "<VTKFile> has no <UnstructuredGrid> element"))?;
    let mut pieces = grid.children_named("Piece");
    let piece = pieces.next().ok_or_else(|| cx.err_at(grid.offset, "<UnstructuredGrid> has no <Piece> element"))?;
    if let Some(extra) = pieces.next() {
        return Err(cx.err_at(extra.offset, "multiple <Piece> elements are not supported"));
    }

    let n_points = count_attr(cx, piece, "NumberOfPoints", cx.limits.max_points)?;
    let n_cells = count_attr(cx, piece, "NumberOfCells", cx.limits.max_cells)?;
    let points = read_points(cx, piece, n_points)?;
    let triangles = read_cells(cx, piece, n_points, n_cells)?;
    let point_data = read_data_arrays(cx, piece.child("PointData"), "point", n_points, "points")?;
    let cell_data = read_data_arrays(cx, piece.child("CellData"), "cell", n_cells, "cells")?;
    let mut metadata = read_metadata(cx, &doc.comments)?;
    if metadata.is_empty() {
        metadata = read_field_metadata(cx, grid.child("FieldData"))?;
    }
    Ok(VtuMesh { points, triangles, point_data, cell_data, metadata })
}

/// Parsing context: the whole input (for line numbers) and the file name.
struct Ctx<'a> {
    text: &'a str,
    path: &'a str,
    /// How binary arrays are laid out.
    layout: Layout,
    /// The appended data after its `_` marker, and whether it is raw (else base64, whitespace
    /// removed).
    appended: Option<(bool, &'a [u8])>,
    /// The bounds of this read.
    limits: ReadLimits,
    /// Bytes the binary arrays have decoded to so far (against `limits.max_decoded_bytes`).
    decoded: Cell<usize>,
}

impl<'a> Ctx<'a> {
    fn line(&self, offset: usize) -> usize {
        let end = offset.min(self.text.len());
        1 + self.text.as_bytes()[..end].iter().filter(|&&b| b == b'\n').count()
    }

    fn err_at(&self, offset: usize, msg: impl fmt::Display) -> VtuError {
        parse_error(self.path, format!("line {}: {msg}", self.line(offset)))
    }

    fn truncated(&self, msg: impl fmt::Display) -> VtuError {
        parse_error(self.path, format!("truncated file: {msg}"))
    }

    /// Byte offset of a slice of the input (for error locations).
    fn offset_of(&self, s: &str) -> usize {
        (s.as_ptr() as usize).saturating_sub(self.text.as_ptr() as usize)
    }
}

/// Shorten user text quoted in error messages.
fn shorten(s: &str) -> String {
    let mut out: String = s.chars().take(40).filter(|c| !c.is_control()).collect();
    if s.chars().nth(40).is_some() {
        out.push_str("...");
    }
    out
}

// --- Minimal XML tree -------------------------------------------------------

/// An XML element; `text` holds its own character data (not its children's)
/// as slices of the input.
struct Element<'a> {
    name: &'a str,
    attrs: Vec<(&'a str, Cow<'a, str>)>,
    children: Vec<Element<'a>>,
    text: Vec<&'a str>,
    /// Byte offset of the opening `<`.
    offset: usize,
}

impl<'a> Element<'a> {
    fn attr(&self, name: &str) -> Option<&str> {
        self.attrs.iter().find(|(k, _)| *k == name).map(|(_, v)| v.as_ref())
    }

    fn child(&self, name: &str) -> Option<&Element<'a>> {
        self.children.iter().find(|c| c.name == name)
    }

    fn children_named<'s>(&'s self, name: &'s str) -> impl Iterator<Item = &'s Element<'a>> + 's {
        self.children.iter().filter(move |c| c.name == name)
    }
}

struct Document<'a> {
    root: Element<'a>,
    /// Every comment body before the root closes, with its offset.
    comments: Vec<(usize, &'a str)>,
}

fn find_from(text: &str, from: usize, pat: &str) -> Option<usize> {
    text.get(from..)?.find(pat).map(|i| from + i)
}

/// Parse the XML structure. Stops at the end of the root element; rejects
/// `<AppendedData>` and non-ASCII DataArrays as soon as they are opened.
fn parse_xml<'a>(cx: &Ctx<'a>) -> Result<Document<'a>, VtuError> {
    let cx = &Ctx { text: cx.text, path: cx.path, layout: cx.layout, appended: None, limits: cx.limits, decoded: Cell::new(0) };
    let text = cx.text;
    let mut pos = if text.starts_with('\u{feff}') { 3 } else { 0 };
    let mut stack: Vec<Element<'a>> = Vec::new();
    let mut comments = Vec::new();
    let mut root = None;

    while root.is_none() {
        let lt = find_from(text, pos, "<").unwrap_or(text.len());
        if lt > pos {
            add_text(cx, &mut stack, pos, &text[pos..lt])?;
        }
        if lt == text.len() {
            break;
        }
        let rest = &text[lt..];
        if rest.starts_with("<!--") {
            let end = find_from(text, lt + 4, "-->").ok_or_else(|| cx.truncated(format!("unterminated comment (line {})", cx.line(lt))))?;
            comments.push((lt, &text[lt + 4..end]));
            pos = end + 3;
        } else if rest.starts_with("<![CDATA[") {
            let end =
                find_from(text, lt + 9, "]]>").ok_or_else(|| cx.truncated(format!("unterminated CDATA section (line {})", cx.line(lt))))?;
            add_text(cx, &mut stack, lt, &text[lt + 9..end])?;
            pos = end + 3;
        } else if rest.starts_with("<?") {
            let end = find_from(text, lt + 2, "?>")
                .ok_or_else(|| cx.truncated(format!("unterminated processing instruction (line {})", cx.line(lt))))?;
            pos = end + 2;
        } else if rest.starts_with("<!") {
            // DOCTYPE or similar declaration: skipped.
            let end =
                find_from(text, lt + 2, ">").ok_or_else(|| cx.truncated(format!("unterminated declaration (line {})", cx.line(lt))))?;
            pos = end + 1;
        } else if rest.starts_with("</") {
            let end =
                find_from(text, lt + 2, ">").ok_or_else(|| cx.truncated(format!("unterminated closing tag (line {})", cx.line(lt))))?;
            let name = text[lt + 2..end].trim();
            let Some(el) = stack.pop() else {
                return Err(cx.err_at(lt, format!("unexpected closing tag </{}>", shorten(name))));
            };
            if el.name != name {
                return Err(cx.err_at(
                    lt,
                    format!("closing tag </{}> does not match <{}> opened at line {}", shorten(name), el.name, cx.line(el.offset)),
                ));
            }
            match stack.last_mut() {
                Some(parent) => parent.children.push(el),
                None => root = Some(el),
            }
            pos = end + 1;
        } else {
            let (el, self_closing, end) = parse_start_tag(cx, lt)?;
            check_supported(cx, &el)?;
            if stack.len() >= MAX_DEPTH {
                return Err(cx.err_at(lt, "elements are nested too deeply"));
            }
            if self_closing {
                match stack.last_mut() {
                    Some(parent) => parent.children.push(el),
                    None => root = Some(el),
                }
            } else {
                stack.push(el);
            }
            pos = end;
        }
    }

    if let Some(open) = stack.last() {
        return Err(cx.truncated(format!("<{}> has no closing tag (opened at line {})", open.name, cx.line(open.offset))));
    }
    let root = root.ok_or_else(|| parse_error(cx.path, "no XML root element (empty or not a VTK XML file)"))?;
    Ok(Document { root, comments })
}

/// Append character data to the open element; outside the root only
/// whitespace is allowed.
fn add_text<'a>(cx: &Ctx<'a>, stack: &mut [Element<'a>], offset: usize, s: &'a str) -> Result<(), VtuError> {
    match stack.last_mut() {
        Some(el) => el.text.push(s),
        None if s.trim().is_empty() => {}
        None => {
            return Err(cx.err_at(offset, format!("unexpected text outside the root element: '{}'", shorten(s.trim()))));
        }
    }
    Ok(())
}

/// Parse `<name attr="v" ...>` or `<name .../>` starting at `lt`.
/// Returns the element, whether it is self-closing, and the offset after `>`.
fn parse_start_tag<'a>(cx: &Ctx<'a>, lt: usize) -> Result<(Element<'a>, bool, usize), VtuError> {
    let text = cx.text;
    let b = text.as_bytes();
    let len = b.len();
    let is_space = |c: u8| c.is_ascii_whitespace();
    // Only ASCII bytes are used as delimiters, so every slice below lies on
    // UTF-8 character boundaries.
    let mut i = lt + 1;
    while i < len && !is_space(b[i]) && b[i] != b'/' && b[i] != b'>' {
        i += 1;
    }
    let name = &text[lt + 1..i];
    if name.is_empty() {
        return Err(if i >= len {
            cx.truncated(format!("unterminated tag (line {})", cx.line(lt)))
        } else {
            cx.err_at(lt, "malformed XML: expected a tag name after '<'")
        });
    }
    let truncated = || cx.truncated(format!("unterminated tag <{}> (line {})", shorten(name), cx.line(lt)));
    let mut el = Element { name, attrs: Vec::new(), children: Vec::new(), text: Vec::new(), offset: lt };
    loop {
        while i < len && is_space(b[i]) {
            i += 1;
        }
        if i >= len {
            return Err(truncated());
        }
        match b[i] {
            b'>' => return Ok((el, false, i + 1)),
            b'/' => {
                return match b.get(i + 1) {
                    None => Err(truncated()),
                    Some(b'>') => Ok((el, true, i + 2)),
                    Some(_) => Err(cx.err_at(i, format!("malformed XML: unexpected '/' in <{name}>"))),
                };
            }
            _ => {
                let start = i;
                while i < len && !is_space(b[i]) && !matches!(b[i], b'=' | b'>' | b'/') {
                    i += 1;
                }
                let attr = &text[start..i];
                while i < len && is_space(b[i]) {
                    i += 1;
                }
                if i >= len {
                    return Err(truncated());
                }
                if attr.is_empty() || b[i] != b'=' {
                    return Err(cx.err_at(start, format!("malformed XML: expected attribute=\"value\" in <{name}>")));
                }
                i += 1;
                while i < len && is_space(b[i]) {
                    i += 1;
                }
                if i >= len {
                    return Err(truncated());
                }
                let quote = b[i];
                if quote != b'"' && quote != b'\'' {
                    return Err(cx.err_at(i, format!("malformed XML: value of {attr} in <{name}> is not quoted")));
                }
                let value_start = i + 1;
                let value_end = b[value_start..].iter().position(|&c| c == quote).map(|p| value_start + p).ok_or_else(truncated)?;
                let value = unescape_attr(&text[value_start..value_end])
                    .map_err(|m| cx.err_at(value_start, format!("attribute {attr} in <{name}>: {m}")))?;
                el.attrs.push((attr, value));
                i = value_end + 1;
            }
        }
    }
}

/// Reject DataArray formats this reader does not know as soon as their tag opens.
fn check_supported(cx: &Ctx<'_>, el: &Element<'_>) -> Result<(), VtuError> {
    if el.name == "DataArray"
        && let Some(format) = el.attr("format")
        && !matches!(format, "ascii" | "binary" | "appended")
    {
        let name = el.attr("Name").unwrap_or("(unnamed)");
        return Err(cx.err_at(
            el.offset,
            format!("DataArray '{}' has format=\"{}\"; only ascii, binary and appended are supported", shorten(name), shorten(format)),
        ));
    }
    Ok(())
}

/// The numbers of a binary (`format="binary"`) or appended array; `None` for an ASCII one.
/// At most `max_values` values are accepted (checked from the header before allocating).
fn binary_numbers(cx: &Ctx<'_>, el: &Element<'_>, what: &str, max_values: usize) -> Result<Option<Numbers>, VtuError> {
    let format = el.attr("format").unwrap_or("ascii");
    if format == "ascii" {
        return Ok(None);
    }
    let ty = el.attr("type").ok_or_else(|| cx.err_at(el.offset, format!("{what}: a {format} DataArray needs a type")))?;
    let size = binary::type_size(ty).ok_or_else(|| cx.err_at(el.offset, format!("{what} has unsupported type \"{}\"", shorten(ty))))?;
    let budget = cx.limits.max_decoded_bytes.saturating_sub(cx.decoded.get());
    let claimed_max = max_values.saturating_mul(size);
    let max_bytes = claimed_max.min(budget);
    let bytes = if format == "binary" {
        let chars: Vec<u8> = el.text.iter().flat_map(|s| s.bytes()).filter(|b| !b.is_ascii_whitespace()).collect();
        binary::decode_base64(&chars, &cx.layout, max_bytes)
    } else {
        let (raw, data) =
            cx.appended.ok_or_else(|| cx.err_at(el.offset, format!("{what} is appended, but the file has no <AppendedData>")))?;
        let offset = el.attr("offset").and_then(|o| o.trim().parse::<usize>().ok());
        let offset = offset.ok_or_else(|| cx.err_at(el.offset, format!("{what}: appended DataArray without a valid offset")))?;
        let at = data.get(offset..).ok_or_else(|| cx.err_at(el.offset, format!("{what}: offset {offset} is past the appended data")))?;
        if raw { binary::decode_raw(at, &cx.layout, max_bytes) } else { binary::decode_base64(at, &cx.layout, max_bytes) }
    };
    let bytes = bytes.map_err(|m| {
        let limit = if max_bytes < claimed_max {
            format!(" (all binary arrays of a file decode to at most {} bytes together)", cx.limits.max_decoded_bytes)
        } else {
            String::new()
        };
        cx.err_at(el.offset, format!("{what}: {m}{limit}"))
    })?;
    cx.decoded.set(cx.decoded.get() + bytes.len());
    binary::numbers(&bytes, ty, cx.layout.little_endian).map(Some).map_err(|m| cx.err_at(el.offset, format!("{what}: {m}")))
}

/// Resolve entity and character references; literal whitespace controls
/// become spaces (XML attribute-value normalisation).
fn unescape_attr(raw: &str) -> Result<Cow<'_, str>, String> {
    if !raw.contains(['&', '\t', '\n', '\r']) {
        return Ok(Cow::Borrowed(raw));
    }
    let mut out = String::with_capacity(raw.len());
    let mut rest = raw;
    while let Some(c) = rest.chars().next() {
        match c {
            '\t' | '\n' | '\r' => {
                out.push(' ');
                rest = &rest[1..];
            }
            '&' => {
                let semi =
                    rest.find(';').filter(|&p| p <= 12).ok_or_else(|| format!("unterminated entity reference '{}'", shorten(rest)))?;
                let entity = &rest[1..semi];
                let ch = match entity {
                    "lt" => Some('<'),
                    "gt" => Some('>'),
                    "amp" => Some('&'),
                    "quot" => Some('"'),
                    "apos" => Some('\''),
                    _ => entity
                        .strip_prefix("#x")
                        .map(|h| u32::from_str_radix(h, 16))
                        .or_else(|| entity.strip_prefix('#').map(str::parse::<u32>))
                        .and_then(Result::ok)
                        .and_then(char::from_u32),
                };
                out.push(ch.ok_or_else(|| format!("unknown entity reference '&{entity};'"))?);
                rest = &rest[semi + 1..];
            }
            _ => {
                out.push(c);
                rest = &rest[c.len_utf8()..];
            }
        }
    }
    Ok(Cow::Owned(out))
}

// --- VTK structure ----------------------------------------------------------

/// A required non-negative integer attribute of `<Piece>`.
fn count_attr(cx: &Ctx<'_>, piece: &Element<'_>, name: &str, max: usize) -> Result<usize, VtuError> {
    let value = piece.attr(name).ok_or_else(|| cx.err_at(piece.offset, format!("<Piece> has no {name} attribute")))?;
    match value.trim().parse::<u64>() {
        Ok(n) if n <= max as u64 => Ok(n as usize),
        Ok(n) => Err(cx.err_at(piece.offset, format!("<Piece> declares {name}=\"{n}\", allowed at most {max}"))),
        Err(_) => Err(cx.err_at(piece.offset, format!("<Piece> has invalid {name}=\"{}\"", shorten(value)))),
    }
}

/// NumberOfComponents (at least 1), or `default` when absent.
fn components(cx: &Ctx<'_>, el: &Element<'_>, what: &str, default: usize) -> Result<usize, VtuError> {
    match el.attr("NumberOfComponents") {
        None => Ok(default),
        Some(v) => match v.trim().parse::<usize>() {
            Ok(n) if n > 0 && n <= cx.limits.max_components => Ok(n),
            Ok(n) if n > 0 => {
                Err(cx.err_at(el.offset, format!("{what} declares NumberOfComponents=\"{n}\", allowed 1 … {}", cx.limits.max_components)))
            }
            _ => Err(cx.err_at(el.offset, format!("{what} has invalid NumberOfComponents=\"{}\"", shorten(v)))),
        },
    }
}

/// Check the DataArray `type` attribute (if present) against `allowed`.
fn check_type(cx: &Ctx<'_>, el: &Element<'_>, what: &str, allowed: &[&[&str]]) -> Result<(), VtuError> {
    match el.attr("type") {
        Some(t) if !allowed.iter().any(|set| set.contains(&t)) => {
            Err(cx.err_at(el.offset, format!("{what} has unsupported type \"{}\"", shorten(t))))
        }
        _ => Ok(()),
    }
}

/// Upper bound on the number of whitespace-separated tokens, used to cap
/// preallocation (counts in the file are untrusted).
fn token_bound(el: &Element<'_>) -> usize {
    el.text.iter().map(|s| s.len()).sum::<usize>() / 2 + 1
}

fn f64_values(cx: &Ctx<'_>, el: &Element<'_>, what: &str, expected: usize) -> Result<Vec<f64>, VtuError> {
    match binary_numbers(cx, el, what, expected.saturating_add(1))? {
        Some(Numbers::Float(v)) => return Ok(v),
        Some(Numbers::Int(v)) => return Ok(v.into_iter().map(|x| x as f64).collect()),
        None => {}
    }
    let mut out = Vec::with_capacity(expected.min(token_bound(el)));
    for seg in &el.text {
        for tok in seg.split_ascii_whitespace() {
            let v = tok.parse::<f64>().map_err(|_| cx.err_at(cx.offset_of(tok), format!("{what}: invalid number '{}'", shorten(tok))))?;
            out.push(v);
        }
    }
    Ok(out)
}

fn int_values(cx: &Ctx<'_>, el: &Element<'_>, what: &str, expected: usize) -> Result<Vec<usize>, VtuError> {
    match binary_numbers(cx, el, what, expected.saturating_add(1))? {
        Some(Numbers::Int(v)) => {
            return v
                .into_iter()
                .map(|x| usize::try_from(x).map_err(|_| cx.err_at(el.offset, format!("{what}: negative or too large value {x}"))))
                .collect();
        }
        Some(Numbers::Float(_)) => return Err(cx.err_at(el.offset, format!("{what}: floating-point values where integers are needed"))),
        None => {}
    }
    let mut out = Vec::with_capacity(expected.min(token_bound(el)));
    for seg in &el.text {
        for tok in seg.split_ascii_whitespace() {
            let v = tok.parse::<usize>().map_err(|_| {
                let problem = if tok.parse::<i64>().is_ok() { "negative value" } else { "invalid integer" };
                cx.err_at(cx.offset_of(tok), format!("{what}: {problem} '{}'", shorten(tok)))
            })?;
            out.push(v);
        }
    }
    Ok(out)
}

fn read_points(cx: &Ctx<'_>, piece: &Element<'_>, n_points: usize) -> Result<Vec<[f64; 3]>, VtuError> {
    let points = piece.child("Points").ok_or_else(|| cx.err_at(piece.offset, "<Piece> has no <Points> element"))?;
    let arr = points.child("DataArray").ok_or_else(|| cx.err_at(points.offset, "<Points> has no <DataArray>"))?;
    check_type(cx, arr, "Points", &[FLOAT_TYPES, INT_TYPES])?;
    let comps = components(cx, arr, "Points", 3)?;
    if comps != 3 {
        return Err(cx.err_at(arr.offset, format!("Points has {comps} components, expected 3")));
    }
    let expected = n_points.checked_mul(3).ok_or_else(|| cx.err_at(piece.offset, "NumberOfPoints is too large"))?;
    let values = f64_values(cx, arr, "Points", expected)?;
    if values.len() != expected {
        return Err(
            cx.err_at(arr.offset, format!("Points has {} values, expected {expected} (NumberOfPoints={n_points} x 3)", values.len()))
        );
    }
    let mut out = Vec::with_capacity(n_points);
    for (i, c) in values.chunks_exact(3).enumerate() {
        if let Some(bad) = c.iter().find(|v| !v.is_finite()) {
            return Err(cx.err_at(arr.offset, format!("point {i} has a non-finite coordinate ({bad})")));
        }
        out.push([c[0], c[1], c[2]]);
    }
    Ok(out)
}

fn cell_type_name(t: usize) -> &'static str {
    match t {
        1 => "vertex",
        2 => "poly-vertex",
        3 => "line",
        4 => "poly-line",
        5 => "triangle",
        6 => "triangle strip",
        7 => "polygon",
        8 => "pixel",
        9 => "quad",
        10 => "tetra",
        11 => "voxel",
        12 => "hexahedron",
        13 => "wedge",
        14 => "pyramid",
        21 => "quadratic edge",
        22 => "quadratic triangle",
        23 => "quadratic quad",
        24 => "quadratic tetra",
        25 => "quadratic hexahedron",
        42 => "polyhedron",
        _ => "unknown",
    }
}

fn read_cells(cx: &Ctx<'_>, piece: &Element<'_>, n_points: usize, n_cells: usize) -> Result<Vec<[usize; 3]>, VtuError> {
    let Some(cells) = piece.child("Cells") else {
        if n_cells == 0 {
            return Ok(Vec::new());
        }
        return Err(cx.err_at(piece.offset, "<Piece> has no <Cells> element"));
    };
    let array = |name: &str| {
        let arr = cells
            .children_named("DataArray")
            .find(|a| a.attr("Name") == Some(name))
            .ok_or_else(|| cx.err_at(cells.offset, format!("<Cells> has no '{name}' DataArray")))?;
        check_type(cx, arr, &format!("Cells '{name}'"), &[INT_TYPES])?;
        Ok::<_, VtuError>(arr)
    };
    let conn_el = array("connectivity")?;
    let offsets_el = array("offsets")?;
    let types_el = array("types")?;
    let conn = int_values(cx, conn_el, "connectivity", n_cells.saturating_mul(3))?;
    let mut offsets = int_values(cx, offsets_el, "offsets", n_cells)?;
    let types = int_values(cx, types_el, "types", n_cells)?;

    if types.len() != n_cells {
        return Err(cx.err_at(types_el.offset, format!("'types' has {} values, expected {n_cells} (NumberOfCells)", types.len())));
    }
    // Tolerate a leading 0 (offsets given as n+1 fence posts).
    if offsets.len() == n_cells + 1 && offsets.first() == Some(&0) {
        offsets.remove(0);
    }
    if offsets.len() != n_cells {
        return Err(cx.err_at(offsets_el.offset, format!("'offsets' has {} values, expected {n_cells} (NumberOfCells)", offsets.len())));
    }
    if let Some((i, &t)) = types.iter().enumerate().find(|&(_, &t)| t != VTK_TRIANGLE) {
        return Err(cx.err_at(
            types_el.offset,
            format!("cell {i} has VTK cell type {t} ({}); only triangles (type {VTK_TRIANGLE}) are supported", cell_type_name(t)),
        ));
    }

    let mut triangles = Vec::with_capacity(n_cells);
    let mut start = 0usize;
    for (i, &end) in offsets.iter().enumerate() {
        if end < start || end - start != 3 {
            return Err(cx.err_at(offsets_el.offset, format!("cell {i}: offsets {start}..{end} do not describe 3 vertices")));
        }
        let Some(ids) = conn.get(start..end) else {
            return Err(cx.err_at(conn_el.offset, format!("cell {i}: offset {end} exceeds connectivity length {}", conn.len())));
        };
        if let Some(&v) = ids.iter().find(|&&v| v >= n_points) {
            return Err(cx.err_at(conn_el.offset, format!("cell {i} references point {v}, but NumberOfPoints is {n_points}")));
        }
        triangles.push([ids[0], ids[1], ids[2]]);
        start = end;
    }
    if start != conn.len() {
        return Err(cx.err_at(conn_el.offset, format!("'connectivity' has {} values, but offsets end at {start}", conn.len())));
    }
    Ok(triangles)
}

/// The DataArrays of a `<PointData>` or `<CellData>` section.
fn read_data_arrays(cx: &Ctx<'_>, section: Option<&Element<'_>>, kind: &str, count: usize, unit: &str) -> Result<Vec<DataArray>, VtuError> {
    let Some(section) = section else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for arr in section.children_named("DataArray") {
        let name = arr.attr("Name").ok_or_else(|| cx.err_at(arr.offset, format!("{kind} data array has no Name attribute")))?;
        let what = format!("{kind} data '{}'", shorten(name));
        check_type(cx, arr, &what, &[FLOAT_TYPES, INT_TYPES])?;
        let comps = components(cx, arr, &what, 1)?;
        let expected = count.checked_mul(comps).ok_or_else(|| cx.err_at(arr.offset, format!("{what} is too large")))?;
        let values = f64_values(cx, arr, &what, expected)?;
        if values.len() != expected {
            return Err(cx.err_at(
                arr.offset,
                format!("{what} has {} values, expected {expected} ({count} {unit} x {comps} components)", values.len()),
            ));
        }
        out.push(DataArray { name: name.to_string(), components: comps, values });
    }
    Ok(out)
}

/// Metadata from `<!-- ridgesim:key=value -->` comments, in file order.
fn read_metadata(cx: &Ctx<'_>, comments: &[(usize, &str)]) -> Result<Vec<(String, String)>, VtuError> {
    let mut out = Vec::new();
    for &(offset, body) in comments {
        let body = body.trim_matches(|c: char| c.is_ascii_whitespace());
        let Some(entry) = body.strip_prefix(META_PREFIX) else {
            continue;
        };
        let (key, value) =
            entry.split_once('=').ok_or_else(|| cx.err_at(offset, "malformed metadata comment (expected 'ridgesim:key=value')"))?;
        let key = unescape_meta(key).map_err(|m| cx.err_at(offset, m))?;
        let value = unescape_meta(value).map_err(|m| cx.err_at(offset, m))?;
        out.push((key, value));
    }
    Ok(out)
}

/// Metadata from the `UInt8` arrays `ridgesim_KEY` of `<FieldData>` (other arrays ignored).
fn read_field_metadata(cx: &Ctx<'_>, section: Option<&Element<'_>>) -> Result<Vec<(String, String)>, VtuError> {
    let Some(section) = section else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for arr in section.children_named("DataArray") {
        let Some(key) = arr.attr("Name").and_then(|n| n.strip_prefix(FIELD_PREFIX)) else {
            continue;
        };
        if !matches!(arr.attr("type"), Some("UInt8" | "Int8")) {
            continue;
        }
        let what = format!("field data '{}'", shorten(arr.attr("Name").unwrap_or_default()));
        let n = arr.attr("NumberOfTuples").and_then(|n| n.trim().parse::<usize>().ok()).unwrap_or(token_bound(arr));
        let values = f64_values(cx, arr, &what, n)?;
        let bytes: Option<Vec<u8>> =
            values.iter().map(|&v| if v.fract() == 0.0 && (-128.0..=255.0).contains(&v) { Some(v as i64 as u8) } else { None }).collect();
        let text =
            bytes.and_then(|b| String::from_utf8(b).ok()).ok_or_else(|| cx.err_at(arr.offset, format!("{what} is not UTF-8 text")))?;
        out.push((key.to_string(), text));
    }
    Ok(out)
}
