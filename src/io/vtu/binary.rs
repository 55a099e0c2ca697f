//! The binary DataArray encodings of VTK XML files: inline `format="binary"` (base64), appended
//! data (`<AppendedData encoding="raw">` or `"base64"`), each either plain (one header word
//! holding the byte count) or zlib-compressed (`compressor="vtkZLibDataCompressor"`: a header
//! `[blocks, block size, last block size, compressed size of each block]`), header words
//! `UInt32` or `UInt64` (`header_type`), either byte order.
//!
//! Both the layout VTK writes (header and data base64-encoded separately) and the one some
//! writers use (header and data in one base64 stream) are read.

use base64::Engine as _;
use base64::engine::DecodePaddingMode;
use base64::engine::general_purpose::{GeneralPurpose, GeneralPurposeConfig, STANDARD};
use std::io::{Read as _, Write as _};

/// A lenient decoder: padding optional, trailing bits allowed (prefixes of longer streams).
const LENIENT: GeneralPurpose = GeneralPurpose::new(
    &base64::alphabet::STANDARD,
    GeneralPurposeConfig::new().with_decode_padding_mode(DecodePaddingMode::Indifferent).with_decode_allow_trailing_bits(true),
);

/// Block size of the compressed arrays written (VTK's default).
pub(super) const BLOCK_SIZE: usize = 1 << 15;

/// How the binary arrays of a file are laid out (from the `<VTKFile>` attributes).
#[derive(Clone, Copy, Debug)]
pub(super) struct Layout {
    /// Bytes per header word: 4 (`UInt32`, the default) or 8 (`UInt64`).
    pub header_bytes: usize,
    /// zlib-compressed blocks (`vtkZLibDataCompressor`).
    pub compressed: bool,
    /// `byte_order="LittleEndian"` (the default) or `"BigEndian"`.
    pub little_endian: bool,
}

impl Layout {
    fn word(&self, b: &[u8]) -> u64 {
        let mut buf = [0u8; 8];
        let n = self.header_bytes;
        if self.little_endian {
            buf[..n].copy_from_slice(&b[..n]);
            u64::from_le_bytes(buf)
        } else {
            buf[8 - n..].copy_from_slice(&b[..n]);
            u64::from_be_bytes(buf)
        }
    }

    fn words(&self, b: &[u8]) -> Vec<u64> {
        b.chunks_exact(self.header_bytes).map(|c| self.word(c)).collect()
    }

    /// Header length in bytes for an array whose first header word is `first`.
    fn header_len(&self, first: u64) -> Result<usize, String> {
        if !self.compressed {
            return Ok(self.header_bytes);
        }
        usize::try_from(first)
            .ok()
            .and_then(|nb| nb.checked_add(3))
            .and_then(|w| w.checked_mul(self.header_bytes))
            .ok_or_else(|| format!("compressed header claims {first} blocks"))
    }

    /// From the full header: the number of data bytes that follow (compressed or not) and
    /// the uncompressed size, checked against `max_bytes`.
    fn sizes(&self, header: &[u8], max_bytes: usize) -> Result<(usize, usize), String> {
        let w = self.words(header);
        let too_big = |n: u64| format!("binary header claims {n} bytes, more than the {max_bytes} expected");
        if !self.compressed {
            let n = w[0];
            return match usize::try_from(n) {
                Ok(n) if n <= max_bytes => Ok((n, n)),
                _ => Err(too_big(n)),
            };
        }
        let (nb, bs, lbs) = (w[0], w[1], w[2]);
        let full = if lbs == 0 { bs } else { lbs };
        let total = if nb == 0 { Some(0) } else { (nb - 1).checked_mul(bs).and_then(|t| t.checked_add(full)) };
        let total = match total.and_then(|t| usize::try_from(t).ok()) {
            Some(t) if t <= max_bytes => t,
            _ => return Err(too_big(total.unwrap_or(u64::MAX))),
        };
        if lbs > bs {
            return Err(format!("compressed header: last block size {lbs} exceeds block size {bs}"));
        }
        let mut compressed = 0usize;
        for &c in &w[3..] {
            compressed = usize::try_from(c).ok().and_then(|c| compressed.checked_add(c)).ok_or("compressed sizes overflow")?;
        }
        Ok((compressed, total))
    }

    /// The array's bytes from its header and its data bytes (decompressed when compressed).
    fn finish(&self, header: &[u8], data: &[u8], total: usize) -> Result<Vec<u8>, String> {
        if !self.compressed {
            return Ok(data.to_vec());
        }
        let w = self.words(header);
        let (nb, bs, lbs) = (w[0] as usize, w[1] as usize, w[2] as usize);
        let mut out = Vec::with_capacity(total);
        let mut at = 0usize;
        for (i, &c) in w[3..].iter().enumerate() {
            let c = c as usize;
            let block = data.get(at..at + c).ok_or("truncated compressed data")?;
            at += c;
            let size = if i + 1 == nb && lbs != 0 { lbs } else { bs };
            let before = out.len();
            flate2::read::ZlibDecoder::new(block)
                .take(size as u64 + 1)
                .read_to_end(&mut out)
                .map_err(|e| format!("compressed block {}: {e}", i + 1))?;
            if out.len() - before != size {
                return Err(format!("compressed block {} holds {} bytes, its header says {size}", i + 1, out.len() - before));
            }
        }
        Ok(out)
    }
}

fn b64_len(bytes: usize) -> usize {
    bytes.div_ceil(3) * 4
}

fn lenient(chars: &[u8]) -> Result<Vec<u8>, String> {
    LENIENT.decode(chars).map_err(|e| format!("invalid base64: {e}"))
}

/// Decode one base64-encoded array starting at `s` (whitespace removed; it may continue past
/// the array, as appended data does). `max_bytes`: the most data bytes accepted.
pub(super) fn decode_base64(s: &[u8], layout: &Layout, max_bytes: usize) -> Result<Vec<u8>, String> {
    let truncated = || "truncated binary data".to_string();
    let first = lenient(s.get(..b64_len(layout.header_bytes)).ok_or_else(truncated)?)?;
    let header_len = layout.header_len(layout.word(first.get(..layout.header_bytes).ok_or_else(truncated)?))?;
    if b64_len(header_len) > s.len() {
        return Err(truncated());
    }
    let header_chars = &s[..b64_len(header_len)];
    // Encoded apart, the header ends in padding (its length, 4 or 8 bytes a word, is never a
    // multiple of 3 when it needs it); encoded together with the data, it does not.
    let separate = header_len % 3 != 0 && header_chars.ends_with(b"=");
    let decoded = lenient(header_chars)?;
    let header = decoded.get(..header_len).ok_or_else(truncated)?;
    let (n, total) = layout.sizes(header, max_bytes)?;
    let data = if separate {
        let chars = s.get(header_chars.len()..header_chars.len() + b64_len(n)).ok_or_else(truncated)?;
        let mut d = lenient(chars)?;
        if d.len() < n {
            return Err(truncated());
        }
        d.truncate(n);
        d
    } else {
        let chars = s.get(..b64_len(header_len + n)).ok_or_else(truncated)?;
        let all = lenient(chars)?;
        all.get(header_len..header_len + n).ok_or_else(truncated)?.to_vec()
    };
    layout.finish(header, &data, total)
}

/// Decode one raw appended array starting at `s`.
pub(super) fn decode_raw(s: &[u8], layout: &Layout, max_bytes: usize) -> Result<Vec<u8>, String> {
    let truncated = || "truncated appended data".to_string();
    let first = s.get(..layout.header_bytes).ok_or_else(truncated)?;
    let header_len = layout.header_len(layout.word(first))?;
    let header = s.get(..header_len).ok_or_else(truncated)?;
    let (n, total) = layout.sizes(header, max_bytes)?;
    let data = s.get(header_len..header_len.checked_add(n).ok_or_else(truncated)?).ok_or_else(truncated)?;
    layout.finish(header, data, total)
}

/// Bytes per value of a VTK data type, and whether it is a float / signed.
pub(super) fn type_size(t: &str) -> Option<usize> {
    Some(match t {
        "Int8" | "UInt8" => 1,
        "Int16" | "UInt16" => 2,
        "Int32" | "UInt32" | "Float32" => 4,
        "Int64" | "UInt64" | "Float64" => 8,
        _ => return None,
    })
}

/// Numbers decoded from bytes of VTK type `t`.
pub(super) enum Numbers {
    /// `Float32` / `Float64`.
    Float(Vec<f64>),
    /// Any integer type.
    Int(Vec<i128>),
}

/// Interpret `bytes` as values of type `t` (byte order of `layout`).
pub(super) fn numbers(bytes: &[u8], t: &str, little: bool) -> Result<Numbers, String> {
    let size = type_size(t).ok_or_else(|| format!("unsupported type \"{t}\""))?;
    if !bytes.len().is_multiple_of(size) {
        return Err(format!("{} bytes is not a whole number of {t} values", bytes.len()));
    }
    let word = |c: &[u8]| -> [u8; 8] {
        let mut b = [0u8; 8];
        if little {
            b[..size].copy_from_slice(c);
        } else {
            for (i, &x) in c.iter().rev().enumerate() {
                b[i] = x;
            }
        }
        b
    };
    let chunks = bytes.chunks_exact(size).map(word);
    Ok(match t {
        "Float64" => Numbers::Float(chunks.map(f64::from_le_bytes).collect()),
        "Float32" => Numbers::Float(chunks.map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64).collect()),
        _ => {
            let signed = t.starts_with("Int");
            let bits = 8 * size as u32;
            Numbers::Int(
                chunks
                    .map(|b| {
                        let u = u64::from_le_bytes(b);
                        if signed && bits < 128 && (u >> (bits - 1)) & 1 == 1 { u as i128 - (1i128 << bits) } else { u as i128 }
                    })
                    .collect(),
            )
        }
    })
}

/// `bytes` as one inline zlib-compressed base64 array with a `UInt64` header: the header
/// `[blocks, block size, last block size, compressed sizes…]` encoded apart from the
/// compressed data, as VTK writes it.
pub(super) fn encode_zlib_base64(bytes: &[u8], out: &mut String) {
    let blocks: Vec<Vec<u8>> = bytes
        .chunks(BLOCK_SIZE)
        .map(|c| {
            let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
            // Writing into a Vec cannot fail.
            let _ = z.write_all(c);
            z.finish().unwrap_or_default()
        })
        .collect();
    let last = bytes.len() % BLOCK_SIZE;
    let mut header: Vec<u64> = vec![blocks.len() as u64, BLOCK_SIZE as u64, last as u64];
    header.extend(blocks.iter().map(|b| b.len() as u64));
    let header: Vec<u8> = header.iter().flat_map(|w| w.to_le_bytes()).collect();
    STANDARD.encode_string(&header, out);
    STANDARD.encode_string(blocks.concat(), out);
}
