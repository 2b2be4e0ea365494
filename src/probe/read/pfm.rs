//! Portable Float Map: `PF` (RGB) or `Pf` (grey), then width, height and a scale
//! whose sign gives the byte order (negative: little-endian), then raw f32 rows
//! from the bottom of the image to the top. Simple enough that no crate is needed.
//!
//! The file is streamed: rows are read straight into the decoded image (a PFM is
//! as large as the image itself, 400 MB at 8192x4096, so reading the whole file
//! first would double the peak memory).

use super::{DecodeError, Decoded, Format, check_dimensions, printable};
use std::io::{BufRead, ErrorKind, Read};

/// Longest run of whitespace between header fields, and longest field, we accept
/// (magic, dimensions and scale are a few dozen bytes in every writer).
const MAX_HEADER: usize = 4096;
const MAX_FIELD: usize = 64;

/// The header's four fields, in file order.
const FIELDS: [&str; 4] = ["magic", "width", "height", "scale"];

/// Decode a PFM from `input`, whose total length is `length` when known (a
/// regular file). With the length, every size check happens before the pixel
/// buffer is allocated; without it (a pipe), a short file is found on reading.
pub(super) fn decode(mut input: impl BufRead, length: Option<u64>) -> Result<Decoded, DecodeError> {
    let corrupt = |s: String| DecodeError::Corrupt(s);
    let mut header = read_header(&mut input)?;
    let channels = match header.fields[0].as_slice() {
        b"PF" => 3,
        b"Pf" => 1,
        _ => return Err(corrupt("missing PF/Pf magic".into())),
    };
    let width: usize = header.parse(1)?;
    let height: usize = header.parse(2)?;
    let scale: f64 = header.parse(3)?;
    if scale == 0.0 || !scale.is_finite() {
        return Err(corrupt("scale in header must be a non-zero number".into()));
    }
    let shape = Shape { width: width as u128, height: height as u128, channels };
    let needed = shape.data_bytes();

    // Exactly one whitespace byte ends the header. A CR LF pair (a file written
    // in text mode on Windows) puts the LF first in the data: the length says
    // which it is, and without a length a CR LF is far likelier than a bare CR.
    if header.terminator == b'\r' {
        let lf_next = input.fill_buf().map_err(|e| corrupt(e.to_string()))?.first() == Some(&b'\n');
        if lf_next && length.is_none_or(|len| len.saturating_sub(header.length) as u128 != needed) {
            input.consume(1);
            header.length += 1;
        }
    }
    // A file too short for its header is truncated whatever the limit: say so first.
    let mut notes = Vec::new();
    if let Some(length) = length {
        notes.extend(shape.check_data_length(length.saturating_sub(header.length) as u128)?);
    }
    check_dimensions(width, height)?;

    let little_endian = scale < 0.0;
    let mut pixels = super::zeroed([0f32; 3], width * height);
    let mut mono = vec![0f32; if channels == 1 { width } else { 0 }];
    let mut found = 0u128;
    // File rows run bottom to top.
    for y in (0..height).rev() {
        let row = &mut pixels[y * width..(y + 1) * width];
        let bytes: &mut [u8] =
            if channels == 3 { bytemuck::cast_slice_mut(row) } else { bytemuck::cast_slice_mut(&mut mono) };
        let got = read_full(&mut input, bytes).map_err(|e| corrupt(e.to_string()))?;
        found += got as u128;
        if got < bytes.len() {
            // Short of `needed` is always an error there; it may be the other channel count's size.
            return Err(shape.check_data_length(found).err().unwrap_or_else(|| corrupt(shape.short_message(found))));
        }
        // The bytes were copied as they are: put them in this machine's order.
        if little_endian != cfg!(target_endian = "little") {
            let values: &mut [f32] = if channels == 3 { bytemuck::cast_slice_mut(row) } else { &mut mono };
            values.iter_mut().for_each(|v| *v = f32::from_bits(v.to_bits().swap_bytes()));
        }
        if channels == 1 {
            row.iter_mut().zip(&mono).for_each(|(p, &v)| *p = [v; 3]);
        }
    }
    if length.is_none() {
        // Count what follows, as far as it takes to tell a note from an error.
        let limit = u64::try_from(shape.telling_extra()).unwrap_or(u64::MAX);
        let extra = std::io::copy(&mut input.take(limit), &mut std::io::sink()).map_err(|e| corrupt(e.to_string()))?;
        notes.extend(shape.check_data_length(needed + extra as u128)?);
    }
    // The |scale| is a unit hint, not a multiplier, in most writers; we leave values as stored.
    Ok(Decoded { width, height, pixels, format: Format::Pfm, notes })
}

/// What the header declares.
/// (In u128: a header may claim any usize, and the byte count must not wrap.)
struct Shape {
    width: u128,
    height: u128,
    channels: u128,
}

impl Shape {
    fn row_bytes(&self) -> u128 {
        self.width * self.channels * 4
    }

    fn data_bytes(&self) -> u128 {
        self.row_bytes() * self.height
    }

    /// Bytes after the data that tell every case of [`Shape::check_data_length`]
    /// apart: one more than the other channel count's size, or than a row.
    fn telling_extra(&self) -> u128 {
        let other = Shape { channels: 4 - self.channels, ..*self };
        other.data_bytes().saturating_sub(self.data_bytes()).max(self.row_bytes()) + 1
    }

    fn describe(&self) -> String {
        format!("{}x{} {}", self.width, self.height, if self.channels == 3 { "RGB" } else { "grey" })
    }

    fn short_message(&self, found: u128) -> String {
        format!("expected {} bytes of pixel data ({}), found {found}", self.data_bytes(), self.describe())
    }

    /// Compare the pixel data the file holds with what the header declares.
    ///
    /// Too little is a truncated file. The other channel count's exact size is a
    /// header with the wrong magic (named as such). Bytes after the data are a
    /// note while they are less than one row: writers append a newline or pad,
    /// and no different size claim can be made of them. A whole row or more
    /// could be pixels the header does not declare, so it is an error.
    fn check_data_length(&self, data: u128) -> Result<Option<String>, DecodeError> {
        let needed = self.data_bytes();
        let other = Shape { channels: 4 - self.channels, ..*self };
        if data == needed {
            Ok(None)
        } else if data == other.data_bytes() {
            let (magic, other_magic) = if self.channels == 3 { ("PF", "Pf") } else { ("Pf", "PF") };
            Err(DecodeError::Corrupt(format!(
                "the {magic} header declares {} ({needed} bytes), but the data is the size of a {} image ({data} bytes): should the magic be {other_magic}?",
                self.describe(),
                other.describe()
            )))
        } else if data < needed {
            Err(DecodeError::Corrupt(self.short_message(data)))
        } else if data - needed >= self.row_bytes() {
            Err(DecodeError::Corrupt(format!(
                "the file holds {} bytes after the {} pixel data, a row or more: the header's size does not describe the data",
                data - needed,
                self.describe()
            )))
        } else {
            let extra = data - needed;
            Ok(Some(format!(
                "{extra} trailing byte{} after the PFM pixel data ignored",
                if extra == 1 { "" } else { "s" }
            )))
        }
    }
}

/// The header as read: its four fields, the single whitespace byte that ended
/// it, and its length in bytes.
struct Header {
    fields: [Vec<u8>; 4],
    terminator: u8,
    length: u64,
}

impl Header {
    /// Field `i` as a number; binary bytes there mean the field is missing (the
    /// pixel data begins where it should be), anything else is a bad value.
    fn parse<T: std::str::FromStr>(&self, i: usize) -> Result<T, DecodeError> {
        let text = &self.fields[i];
        std::str::from_utf8(text).ok().and_then(|t| t.parse().ok()).ok_or_else(|| {
            DecodeError::Corrupt(if text.iter().all(u8::is_ascii_graphic) {
                format!("bad {} in header: \"{}\"", FIELDS[i], printable(text))
            } else {
                missing(i, text)
            })
        })
    }
}

fn read_header(input: &mut impl BufRead) -> Result<Header, DecodeError> {
    let mut fields: [Vec<u8>; 4] = Default::default();
    let (mut length, mut space_run, mut field) = (0u64, 0usize, 0usize);
    loop {
        let Some(byte) = next_byte(input)? else {
            return Err(DecodeError::Corrupt(missing(field, &fields[field])));
        };
        length += 1;
        if !byte.is_ascii_whitespace() {
            space_run = 0;
            fields[field].push(byte);
            if fields[field].len() > MAX_FIELD {
                return Err(DecodeError::Corrupt(missing(field, &fields[field])));
            }
        } else if !fields[field].is_empty() {
            field += 1;
            if field == 4 {
                return Ok(Header { fields, terminator: byte, length });
            }
        } else {
            space_run += 1;
            if space_run > MAX_HEADER {
                return Err(DecodeError::Corrupt("header is too long".into()));
            }
        }
    }
}

/// Field `field` is not there: the file ends, or `found` (binary data, or a
/// runaway field) stands where it should be.
fn missing(field: usize, found: &[u8]) -> String {
    let after = if field == 0 { "the start of the file".to_string() } else { format!("the {}", FIELDS[field - 1]) };
    if found.is_empty() {
        format!("missing {} in header (the file ends after {after})", FIELDS[field])
    } else {
        format!("missing {} in header: \"{}\" follows {after}", FIELDS[field], printable(found))
    }
}

fn next_byte(input: &mut impl Read) -> Result<Option<u8>, DecodeError> {
    let mut byte = [0u8];
    loop {
        match input.read(&mut byte) {
            Ok(0) => return Ok(None),
            Ok(_) => return Ok(Some(byte[0])),
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            Err(e) => return Err(DecodeError::Corrupt(e.to_string())),
        }
    }
}

/// Fill `buf` as far as the input allows; returns how many bytes were read.
fn read_full(input: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut done = 0;
    while done < buf.len() {
        match input.read(&mut buf[done..]) {
            Ok(0) => break,
            Ok(n) => done += n,
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(done)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pfm(magic: &str, w: usize, h: usize, scale: &str, values: &[f32], big_endian: bool) -> Vec<u8> {
        let mut bytes = format!("{magic}\n{w} {h}\n{scale}\n").into_bytes();
        for v in values {
            bytes.extend_from_slice(&if big_endian { v.to_be_bytes() } else { v.to_le_bytes() });
        }
        bytes
    }

    /// Decode as a file (length known) and as a pipe (unknown): both must agree.
    fn both(bytes: &[u8]) -> Result<Decoded, DecodeError> {
        let file = decode(bytes, Some(bytes.len() as u64));
        let pipe = decode(bytes, None);
        match (&file, &pipe) {
            (Ok(a), Ok(b)) => assert_eq!((&a.pixels, &a.notes), (&b.pixels, &b.notes)),
            (Err(a), Err(b)) => assert_eq!(format!("{a:?}"), format!("{b:?}")),
            _ => panic!("file {:?} vs pipe {:?}", file.map(|d| d.notes), pipe.map(|d| d.notes)),
        }
        file
    }

    fn err(bytes: &[u8]) -> String {
        match both(bytes) {
            Err(DecodeError::Corrupt(m)) => m,
            other => panic!("{:?}", other.map(|d| d.width)),
        }
    }

    /// Rows bottom to top, both byte orders, grey expanded to RGB; a trailing byte is a note.
    #[test]
    fn streams_rows_in_either_order() {
        let values: Vec<f32> = (0..2 * 3 * 3).map(|i| i as f32 * 0.5).collect();
        for (scale, big) in [("-1.0", false), ("1.0", true)] {
            let mut bytes = pfm("PF", 3, 2, scale, &values, big);
            assert!(both(&bytes).unwrap().notes.is_empty());
            bytes.push(b'\n');
            let d = both(&bytes).unwrap();
            // File row 0 (values 0..9) is the bottom image row.
            assert_eq!(d.pixels[3], [0.0, 0.5, 1.0]);
            assert_eq!(d.pixels[0], [4.5, 5.0, 5.5]);
            assert_eq!(d.notes, ["1 trailing byte after the PFM pixel data ignored"]);
        }
        let d = both(&pfm("Pf", 2, 1, "-1", &[1.5, 2.5], false)).unwrap();
        assert_eq!(d.pixels, vec![[1.5; 3], [2.5; 3]]);
    }

    /// A missing row, a missing header field and a runaway header are corrupt files.
    #[test]
    fn short_files_are_corrupt() {
        let bytes = pfm("PF", 3, 2, "-1.0", &[1.0; 15], false);
        assert_eq!(err(&bytes), "expected 72 bytes of pixel data (3x2 RGB), found 60");
        assert_eq!(err(b"PF\n3 2\n"), "missing scale in header (the file ends after the height)");
        assert_eq!(err(b"PF\n3 x\n-1\n"), "bad height in header: \"x\"");
        assert_eq!(err(&[b' '; 5000]), "header is too long");
        assert_eq!(err(b"PF\n3 2\n-1\n"), "expected 72 bytes of pixel data (3x2 RGB), found 0");
    }

    /// Pixel data where the scale should be is a missing scale, with the bytes escaped.
    #[test]
    fn a_missing_scale_says_so() {
        let mut bytes = b"PF\n3 2\n".to_vec();
        bytes.extend(std::iter::repeat_n([0x1b, 0x00, 0x80, 0x3f], 18).flatten());
        let m = err(&bytes);
        assert!(m.starts_with("missing scale in header: \"\\x1b\\x00\\x80?\\x1b"), "{m}");
        assert!(m.ends_with("\" follows the height") && !m.contains('\u{1b}'), "{m}");
    }

    /// The other channel count's exact size names both; a row or more extra is an error.
    #[test]
    fn sizes_that_do_not_match_the_header() {
        let grey_on_rgb = pfm("Pf", 3, 2, "-1", &[0.5; 18], false);
        assert_eq!(
            err(&grey_on_rgb),
            "the Pf header declares 3x2 grey (24 bytes), but the data is the size of a 3x2 RGB image (72 bytes): should the magic be PF?"
        );
        let rgb_on_grey = pfm("PF", 3, 2, "-1", &[0.5; 6], false);
        assert!(
            err(&rgb_on_grey)
                .starts_with("the PF header declares 3x2 RGB (72 bytes), but the data is the size of a 3x2 grey")
        );
        let extra_row = pfm("PF", 3, 2, "-1", &[0.5; 27], false);
        assert_eq!(
            err(&extra_row),
            "the file holds 36 bytes after the 3x2 RGB pixel data, a row or more: the header's size does not describe the data"
        );
        let mut almost = pfm("PF", 3, 2, "-1", &[0.5; 18], false);
        almost.extend([0u8; 35]);
        assert_eq!(both(&almost).unwrap().notes, ["35 trailing bytes after the PFM pixel data ignored"]);
    }

    /// CR LF line ends: the data starts after the LF, not one byte early. A bare CR
    /// ending the header before data whose first byte is 0x0a is told apart by the length.
    #[test]
    fn cr_lf_headers_are_not_shifted() {
        let values: Vec<f32> = (0..6).map(|i| 1.0 + i as f32).collect();
        let mut crlf = b"Pf\r\n3 2\r\n-1.0\r\n".to_vec();
        values.iter().for_each(|v| crlf.extend(v.to_le_bytes()));
        let d = both(&crlf).unwrap();
        assert_eq!(d.pixels[3], [1.0; 3]);
        assert_eq!(d.pixels[0], [4.0; 3]);
        assert!(d.notes.is_empty());

        let first = f32::from_le_bytes([0x0a, 0, 0x80, 0x3f]);
        let mut bare_cr = b"Pf 1 1 -1\r".to_vec();
        bare_cr.extend(first.to_le_bytes());
        let d = decode(&bare_cr[..], Some(bare_cr.len() as u64)).unwrap();
        assert_eq!(d.pixels, [[first; 3]]);
    }
}
