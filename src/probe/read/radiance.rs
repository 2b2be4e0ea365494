//! Radiance RGBE / XYZE (.hdr) pictures.
//!
//! The header is read and checked against the file length before any pixel
//! buffer exists. New-style RLE scanlines are then located in one serial pass
//! that reads only their run headers, and decoded in parallel straight into the
//! image; files with flat or old-style scanlines (which can only be found by
//! decoding the ones before) are decoded in order. Every orientation of the
//! resolution line is turned into top row first, left to right.
//!
//! RGBE decodes as `byte * 2^(e - 136)` (no +0.5, as the probe MANIFEST's figures
//! and the `image` crate's decoder, whose bits we keep).

mod header;
mod scanline;

use super::{DecodeError, Decoded, Format, check_dimensions};
use header::{Header, Primaries};
use rayon::prelude::*;
use scanline::ScanlineError;

/// `2^(e - 136)` for each exponent byte, built as `image`'s decoder builds it
/// (`e = 1` needs the subnormal `2^-127`; `e = 0` is zero), so values are the same bits.
static EXPONENT: [f32; 256] = exponent_table();

const fn exponent_table() -> [f32; 256] {
    let mut t = [0f32; 256];
    let mut e = 0;
    while e < 256 {
        let bits = if e > 1 { ((e - 1) as u32) << 23 } else { (e as u32) << 22 };
        t[e] = f32::from_bits(bits) * 0.00390625;
        e += 1;
    }
    t
}

pub(super) fn decode(bytes: &[u8]) -> Result<Decoded, DecodeError> {
    let header = header::parse(bytes)?;
    let (width, height) = (header.width(), header.height());
    // A file too short for its header is refused as such, before the pixel limit.
    check_claim(bytes.len() - header.data_start, &header)?;
    check_dimensions(width, height)?;
    let (mut pixels, end) = match locate_rle(bytes, &header)? {
        Some((starts, end)) => (decode_parallel(bytes, &header, &starts)?, end),
        None => decode_serial(bytes, &header)?,
    };
    if header.primaries == Primaries::Xyz {
        // One pass after decoding: CIE XYZ (Radiance's equal-energy white) to Rec.709.
        super::primaries::convert(&mut pixels, super::primaries::xyz_e_to_rec709());
    }
    let mut notes = header.notes.clone();
    if let Some(note) = trailing(bytes, end, &header)? {
        notes.push(note);
    }
    Ok(Decoded { width, height, pixels, format: Format::Radiance, notes })
}

/// Refuse a header whose scanlines could not fit in the bytes that follow it
/// (each takes at least [`scanline::MIN_BYTES`]), before anything is allocated.
fn check_claim(available: usize, header: &Header) -> Result<(), DecodeError> {
    let lines = header.major.len;
    match lines.checked_mul(scanline::MIN_BYTES) {
        Some(needed) if needed <= available => Ok(()),
        needed => Err(DecodeError::Corrupt(format!(
            "the header claims {}x{} pixels in {lines} scanlines, which take at least {} bytes, but only \
             {available} bytes follow the header",
            header.width(),
            header.height(),
            needed.map_or_else(|| "more than 2^64".to_string(), |n| n.to_string()),
        ))),
    }
}

/// Where each scanline starts and where the last one ends, if every scanline is
/// new-style RLE (found by reading run headers only); `None` if one is not.
fn locate_rle(bytes: &[u8], header: &Header) -> Result<Option<(Vec<usize>, usize)>, DecodeError> {
    let (lines, len) = (header.major.len, header.minor.len);
    if !scanline::is_rle(bytes, header.data_start, len) {
        return Ok(None);
    }
    let mut starts = Vec::with_capacity(lines);
    let mut pos = header.data_start;
    for s in 0..lines {
        if !scanline::is_rle(bytes, pos, len) {
            // A file that mixes encodings (legal, never seen): decode it in order.
            return Ok(None);
        }
        starts.push(pos);
        pos = scanline::skip_rle(bytes, pos, len).map_err(|e| scanline_error(e, s, header))?;
    }
    Ok(Some((starts, pos)))
}

fn scanline_error(e: ScanlineError, s: usize, header: &Header) -> DecodeError {
    DecodeError::Corrupt(format!("scanline {} of {}: {e}", s + 1, header.major.len))
}

/// How decoded bytes become linear RGB.
#[derive(Clone, Copy)]
struct Conversion {
    /// Multiply by this (`1 / EXPOSURE`), if not 1.
    scale: Option<f32>,
}

impl Conversion {
    fn of(header: &Header) -> Self {
        Conversion { scale: header.exposure.map(|e| 1.0 / e) }
    }

    #[inline]
    fn pixel(&self, [r, g, b, e]: [u8; 4]) -> [f32; 3] {
        let x = EXPONENT[e as usize];
        let mut v = [x * r as f32, x * g as f32, x * b as f32];
        if let Some(k) = self.scale {
            v = v.map(|c| c * k);
        }
        v
    }

    /// One scanline into one image row, right to left if `reversed`.
    fn row(&self, rgbe: &[[u8; 4]], out: &mut [[f32; 3]], reversed: bool) {
        if reversed {
            out.iter_mut().rev().zip(rgbe).for_each(|(o, &p)| *o = self.pixel(p));
        } else if self.scale.is_none() {
            // The common case, without the per-pixel tests.
            out.iter_mut().zip(rgbe).for_each(|(o, &[r, g, b, e])| {
                let x = EXPONENT[e as usize];
                *o = [x * r as f32, x * g as f32, x * b as f32];
            });
        } else {
            out.iter_mut().zip(rgbe).for_each(|(o, &p)| *o = self.pixel(p));
        }
    }
}

/// Scanline-ordered rows: for a Y-major file, row `r` of the image holds
/// scanline `line_of(r)`; for an X-major one the rows are the scanlines, and
/// [`transpose`] makes the image.
fn line_of(row: usize, header: &Header) -> usize {
    if !header.major.x && header.major.plus { header.major.len - 1 - row } else { row }
}

/// Whether a scanline runs right to left in its image row.
fn reversed(header: &Header) -> bool {
    !header.major.x && !header.minor.plus
}

fn decode_parallel(bytes: &[u8], header: &Header, starts: &[usize]) -> Result<Vec<[f32; 3]>, DecodeError> {
    let len = header.minor.len;
    let conversion = Conversion::of(header);
    let mut rows = super::zeroed([0f32; 3], header.major.len * len);
    rows.par_chunks_mut(len).enumerate().try_for_each_init(
        || vec![[0u8; 4]; len],
        |rgbe, (r, row)| {
            let s = line_of(r, header);
            scanline::decode(bytes, starts[s], rgbe).map_err(|e| scanline_error(e, s, header))?;
            conversion.row(rgbe, row, reversed(header));
            Ok(())
        },
    )?;
    Ok(if header.major.x { transpose(&rows, header) } else { rows })
}

/// Decode the scanlines in order (flat or old-style RLE). The image grows with
/// the rows actually decoded, so a lying header costs no more memory than the
/// file's own data.
fn decode_serial(bytes: &[u8], header: &Header) -> Result<(Vec<[f32; 3]>, usize), DecodeError> {
    let (lines, len) = (header.major.len, header.minor.len);
    let conversion = Conversion::of(header);
    let mut rgbe = vec![[0u8; 4]; len];
    let mut scanlines: Vec<[f32; 3]> = Vec::new();
    let mut pos = header.data_start;
    for s in 0..lines {
        pos = scanline::decode(bytes, pos, &mut rgbe).map_err(|e| scanline_error(e, s, header))?;
        let at = scanlines.len();
        scanlines.resize(at + len, [0.0; 3]);
        conversion.row(&rgbe, &mut scanlines[at..], reversed(header));
    }
    let image = if header.major.x {
        transpose(&scanlines, header)
    } else if header.major.plus {
        // Bottom row first in the file.
        scanlines.chunks_exact(len).rev().flatten().copied().collect()
    } else {
        scanlines
    };
    Ok((image, pos))
}

/// The image of an X-major file from its scanlines (image columns): `+X` runs
/// left to right, `+Y` bottom to top.
fn transpose(scanlines: &[[f32; 3]], header: &Header) -> Vec<[f32; 3]> {
    let (w, h) = (header.width(), header.height());
    let mut image = super::zeroed([0f32; 3], w * h);
    image.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let j = if header.minor.plus { h - 1 - y } else { y };
        for (x, out) in row.iter_mut().enumerate() {
            let s = if header.major.plus { x } else { w - 1 - x };
            *out = scanlines[s * h + j];
        }
    });
    image
}

/// Bytes after the last scanline: a note if they are too few to be another
/// scanline, an error if they hold more pixel data than the header declares.
fn trailing(bytes: &[u8], end: usize, header: &Header) -> Result<Option<String>, DecodeError> {
    let extra = bytes.len() - end;
    if extra == 0 {
        return Ok(None);
    }
    if scanline::decode(bytes, end, &mut vec![[0u8; 4]; header.minor.len]).is_ok() {
        return Err(DecodeError::Corrupt(format!(
            "the header declares {} scanlines but the file holds more pixel data after them ({extra} bytes)",
            header.major.len
        )));
    }
    let plural = if extra == 1 { "" } else { "s" };
    Ok(Some(format!("{extra} byte{plural} after the pixel data ignored")))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat file of `w x h` pixels under resolution line `res`, pixel `i` = RGBE (i, 0, 0, 136).
    fn flat(res: &str, n: usize) -> Vec<u8> {
        let mut b = format!("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n{res}\n").into_bytes();
        (0..n).for_each(|i| b.extend_from_slice(&[i as u8, 0, 0, 136]));
        b
    }

    #[test]
    fn exponent_table_is_the_rgbe_rule() {
        assert_eq!(EXPONENT[0], 0.0);
        assert_eq!(EXPONENT[136], 1.0);
        assert_eq!(EXPONENT[1], 2f32.powi(-135));
        assert_eq!(EXPONENT[255], 2f32.powi(119));
    }

    /// The eight orientations of a 3 x 2 image whose scanlines hold 0, 1, 2, ...:
    /// each decodes to the image a viewer shows (top row first, left to right).
    #[test]
    fn eight_orientations_decode_top_row_first() {
        let cases = [
            ("-Y 2 +X 3", [0, 1, 2, 3, 4, 5]),
            ("-Y 2 -X 3", [2, 1, 0, 5, 4, 3]),
            ("+Y 2 +X 3", [3, 4, 5, 0, 1, 2]),
            ("+Y 2 -X 3", [5, 4, 3, 2, 1, 0]),
            ("+X 3 -Y 2", [0, 2, 4, 1, 3, 5]),
            ("+X 3 +Y 2", [1, 3, 5, 0, 2, 4]),
            ("-X 3 -Y 2", [4, 2, 0, 5, 3, 1]),
            ("-X 3 +Y 2", [5, 3, 1, 4, 2, 0]),
        ];
        for (res, want) in cases {
            let d = decode(&flat(res, 6)).unwrap();
            assert_eq!((d.width, d.height), (3, 2), "{res}");
            let got: Vec<usize> = d.pixels.iter().map(|p| p[0] as usize).collect();
            assert_eq!(got, want, "{res}");
        }
    }

    /// New-style RLE scanlines (decoded in parallel) give the flat file's image in
    /// every orientation.
    #[test]
    fn rle_and_flat_agree_in_every_orientation() {
        for res in ["-Y 3 +X 8", "+Y 3 -X 8", "+X 3 -Y 8", "-X 3 +Y 8"] {
            let flat_file = flat(res, 24);
            let len = res.split_whitespace().nth(3).unwrap().parse::<usize>().unwrap();
            let data_start = flat_file.len() - 4 * 24;
            let mut rle = flat_file[..data_start].to_vec();
            for line in flat_file[data_start..].chunks(4 * len) {
                rle.extend_from_slice(&[2, 2, 0, len as u8]);
                for c in 0..4 {
                    rle.push(len as u8);
                    rle.extend(line.chunks(4).map(|p| p[c]));
                }
            }
            assert!(locate_rle(&rle, &header::parse(&rle).unwrap()).unwrap().is_some());
            assert_eq!(decode(&rle).unwrap().pixels, decode(&flat_file).unwrap().pixels, "{res}");
        }
    }

    #[test]
    fn claims_larger_than_the_file_are_refused_before_allocating() {
        let b = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 16384 +X 16384\n\x02\x02\x40\x00";
        let Err(DecodeError::Corrupt(m)) = decode(b) else { panic!("accepted") };
        assert!(m.starts_with("the header claims 16384x16384 pixels in 16384 scanlines"), "{m}");
        assert!(m.ends_with("but only 4 bytes follow the header"), "{m}");
    }

    #[test]
    fn trailing_bytes_are_a_note_and_extra_rows_an_error() {
        let mut b = flat("-Y 2 +X 3", 6);
        b.push(0);
        assert_eq!(decode(&b).unwrap().notes, ["1 byte after the pixel data ignored"]);
        let b = flat("-Y 2 +X 3", 9);
        let Err(DecodeError::Corrupt(m)) = decode(&b) else { panic!("accepted") };
        assert_eq!(m, "the header declares 2 scanlines but the file holds more pixel data after them (12 bytes)");
        let Err(DecodeError::Corrupt(m)) = decode(&flat("-Y 2 +X 3", 5)) else { panic!("accepted") };
        assert_eq!(m, "scanline 2 of 2: the file ends inside it");
    }

    /// Grey XYZ (Radiance's XYZ white is equal-energy, x = y = 1/3) decodes to
    /// equal R = G = B: the E white is adapted to D65 (Bradford), not left warm.
    #[test]
    fn xyze_grey_decodes_to_equal_rgb() {
        let mut b = b"#?RADIANCE\nFORMAT=32-bit_rle_xyze\n\n-Y 1 +X 1\n".to_vec();
        // X = Y = Z = 128 * 2^(129 - 136) = 1.
        b.extend_from_slice(&[128, 128, 128, 129]);
        let d = decode(&b).unwrap();
        let [r, g, bl] = d.pixels[0];
        assert!((r - g).abs() < 1e-3 && (g - bl).abs() < 1e-3 && (r - bl).abs() < 1e-3, "{:?}", d.pixels[0]);
        assert!((g - 1.0).abs() < 1e-3, "{:?}", d.pixels[0]);
        assert!(d.notes[0].contains("XYZ"), "{:?}", d.notes);
    }
}
