//! Portable Float Map: `PF` (RGB) or `Pf` (grey), then width, height and a scale
//! whose sign gives the byte order (negative: little-endian), then raw f32 rows
//! from the bottom of the image to the top. Simple enough that no crate is needed.

use super::{DecodeError, Decoded, Format, check_dimensions};

pub(super) fn decode(bytes: &[u8]) -> Result<Decoded, DecodeError> {
    let corrupt = |s: &str| DecodeError::Corrupt(s.to_string());
    let mut pos = 0usize;
    let magic = next_token(bytes, &mut pos).ok_or_else(|| corrupt("missing PF/Pf magic"))?;
    let channels = match magic {
        b"PF" => 3,
        b"Pf" => 1,
        _ => return Err(corrupt("missing PF/Pf magic")),
    };
    let width = parse_token::<usize>(bytes, &mut pos).ok_or_else(|| corrupt("bad width in header"))?;
    let height = parse_token::<usize>(bytes, &mut pos).ok_or_else(|| corrupt("bad height in header"))?;
    let scale = parse_token::<f64>(bytes, &mut pos).ok_or_else(|| corrupt("bad scale in header"))?;
    if scale == 0.0 || !scale.is_finite() {
        return Err(corrupt("scale in header must be a non-zero number"));
    }
    // Exactly one whitespace byte separates the header from the data.
    pos += 1;
    check_dimensions(width, height)?;
    let row_len = width * channels;
    let needed = row_len * height * 4;
    let data = bytes.get(pos..).unwrap_or(&[]);
    if data.len() < needed {
        return Err(DecodeError::Corrupt(format!("expected {needed} bytes of pixel data, found {}", data.len())));
    }
    let little_endian = scale < 0.0;
    let value = |i: usize| {
        let b = [data[4 * i], data[4 * i + 1], data[4 * i + 2], data[4 * i + 3]];
        if little_endian { f32::from_le_bytes(b) } else { f32::from_be_bytes(b) }
    };
    let mut pixels = super::zeroed([0f32; 3], width * height);
    for y in 0..height {
        // File rows run bottom to top.
        let src_row = (height - 1 - y) * row_len;
        for x in 0..width {
            let i = src_row + x * channels;
            pixels[y * width + x] = if channels == 3 { [value(i), value(i + 1), value(i + 2)] } else { [value(i); 3] };
        }
    }
    // The |scale| is a unit hint, not a multiplier, in most writers; we leave values as stored.
    Ok(Decoded { width, height, pixels, format: Format::Pfm, notes: Vec::new() })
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
