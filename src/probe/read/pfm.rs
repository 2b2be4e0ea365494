//! Portable Float Map: `PF` (RGB) or `Pf` (grey), then width, height and a scale
//! whose sign gives the byte order (negative: little-endian), then raw f32 rows
//! from the bottom of the image to the top. Simple enough that no crate is needed.
//!
//! The file is streamed: rows are read straight into the decoded image (a PFM is
//! as large as the image itself, 400 MB at 8192x4096, so reading the whole file
//! first would double the peak memory).

use super::{DecodeError, Decoded, Format, check_dimensions};
use std::io::{BufRead, ErrorKind, Read};

/// Longest header we accept (magic, dimensions and scale are a few dozen bytes).
const MAX_HEADER: usize = 4096;

pub(super) fn decode(mut input: impl BufRead) -> Result<Decoded, DecodeError> {
    let corrupt = |s: &str| DecodeError::Corrupt(s.to_string());
    let header = read_header(&mut input)?;
    let mut pos = 0usize;
    let magic = next_token(&header, &mut pos).ok_or_else(|| corrupt("missing PF/Pf magic"))?;
    let channels = match magic {
        b"PF" => 3,
        b"Pf" => 1,
        _ => return Err(corrupt("missing PF/Pf magic")),
    };
    let width = parse_token::<usize>(&header, &mut pos).ok_or_else(|| corrupt("bad width in header"))?;
    let height = parse_token::<usize>(&header, &mut pos).ok_or_else(|| corrupt("bad height in header"))?;
    let scale = parse_token::<f64>(&header, &mut pos).ok_or_else(|| corrupt("bad scale in header"))?;
    if scale == 0.0 || !scale.is_finite() {
        return Err(corrupt("scale in header must be a non-zero number"));
    }
    check_dimensions(width, height)?;
    let little_endian = scale < 0.0;
    let needed = width * channels * height * 4;
    let mut pixels = super::zeroed([0f32; 3], width * height);
    let mut mono = vec![0f32; if channels == 1 { width } else { 0 }];
    let mut found = 0usize;
    // File rows run bottom to top.
    for y in (0..height).rev() {
        let row = &mut pixels[y * width..(y + 1) * width];
        let bytes: &mut [u8] =
            if channels == 3 { bytemuck::cast_slice_mut(row) } else { bytemuck::cast_slice_mut(&mut mono) };
        let got = read_full(&mut input, bytes).map_err(|e| DecodeError::Corrupt(e.to_string()))?;
        found += got;
        if got < bytes.len() {
            return Err(DecodeError::Corrupt(format!("expected {needed} bytes of pixel data, found {found}")));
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
    // The |scale| is a unit hint, not a multiplier, in most writers; we leave values as stored.
    Ok(Decoded { width, height, pixels, format: Format::Pfm, notes: Vec::new() })
}

/// The header up to and including the single whitespace byte that follows the
/// scale (the fourth token): exactly one separates the header from the data.
fn read_header(input: &mut impl BufRead) -> Result<Vec<u8>, DecodeError> {
    let mut header = Vec::new();
    let (mut tokens, mut in_token) = (0, false);
    loop {
        let mut byte = [0u8];
        match input.read(&mut byte) {
            Ok(0) => return Ok(header), // the token parser names what is missing
            Ok(_) => {}
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            Err(e) => return Err(DecodeError::Corrupt(e.to_string())),
        }
        header.push(byte[0]);
        let space = byte[0].is_ascii_whitespace();
        if space && in_token {
            tokens += 1;
            if tokens == 4 {
                return Ok(header);
            }
        }
        in_token = !space;
        if header.len() > MAX_HEADER {
            return Err(DecodeError::Corrupt("header is too long".into()));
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

fn next_token<'a>(bytes: &'a [u8], pos: &mut usize) -> Option<&'a [u8]> {
    while *pos < bytes.len() && bytes[*pos].is_ascii_whitespace() {
        *pos += 1;
    }
    let start = *pos;
    while *pos < bytes.len() && !bytes[*pos].is_ascii_whitespace() {
        *pos += 1;
    }
    (*pos > start).then(|| &bytes[start..*pos])
}

fn parse_token<T: std::str::FromStr>(bytes: &[u8], pos: &mut usize) -> Option<T> {
    std::str::from_utf8(next_token(bytes, pos)?).ok()?.parse().ok()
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

    /// Rows bottom to top, both byte orders, grey expanded to RGB; a trailing byte is ignored.
    #[test]
    fn streams_rows_in_either_order() {
        let values: Vec<f32> = (0..2 * 3 * 3).map(|i| i as f32 * 0.5).collect();
        for (scale, big) in [("-1.0", false), ("1.0", true)] {
            let mut bytes = pfm("PF", 3, 2, scale, &values, big);
            bytes.push(b'\n');
            let d = decode(&bytes[..]).unwrap();
            // File row 0 (values 0..9) is the bottom image row.
            assert_eq!(d.pixels[3], [0.0, 0.5, 1.0]);
            assert_eq!(d.pixels[0], [4.5, 5.0, 5.5]);
        }
        let d = decode(&pfm("Pf", 2, 1, "-1", &[1.5, 2.5], false)[..]).unwrap();
        assert_eq!(d.pixels, vec![[1.5; 3], [2.5; 3]]);
    }

    /// A missing row, a missing header token and a runaway header are corrupt files.
    #[test]
    fn short_files_are_corrupt() {
        let bytes = pfm("PF", 3, 2, "-1.0", &[1.0; 15], false);
        let err = |b: &[u8]| match decode(b) {
            Err(DecodeError::Corrupt(m)) => m,
            other => panic!("{:?}", other.map(|d| d.width)),
        };
        assert_eq!(err(&bytes), "expected 72 bytes of pixel data, found 60");
        assert_eq!(err(b"PF\n3 2\n"), "bad scale in header");
        assert_eq!(err(&[b' '; 5000]), "header is too long");
        assert_eq!(err(b"PF\n3 2\n-1\n"), "expected 72 bytes of pixel data, found 0");
    }
}
