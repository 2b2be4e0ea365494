//! The Radiance picture header: the `#?` signature line, `KEY=value` lines up to a
//! blank line, then the resolution line. What is read follows Radiance's own
//! header rules (`src/common/header.c`, `resolu.c` of the Radiance sources): `EXPOSURE`
//! lines multiply, `FORMAT` names the pixel encoding, and the resolution line gives
//! the scanline order as two signed axes, the first the slow one.

use super::super::{DecodeError, printable};

/// Exposures outside this range are taken for corruption (a flipped digit in an
/// exponent): dividing by 1e-40 would turn every pixel into Inf.
const EXPOSURE_RANGE: (f64, f64) = (1e-10, 1e10);

/// What the pixels encode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Primaries {
    /// `32-bit_rle_rgbe`: RGB with a shared exponent.
    Rgb,
    /// `32-bit_rle_xyze`: CIE XYZ with a shared exponent.
    Xyz,
}

/// One axis of the resolution line: which image axis and which way it runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Axis {
    /// `true` for X (columns), `false` for Y (rows).
    pub x: bool,
    /// `true` for `+`: +X runs left to right, +Y bottom to top (Radiance's Y is up).
    pub plus: bool,
    pub len: usize,
}

/// The parsed header.
#[derive(Clone, Debug)]
pub(super) struct Header {
    pub primaries: Primaries,
    /// The product of the `EXPOSURE` lines as the values to divide by (f32, as
    /// `image`'s decoder multiplied them), `None` when there is none or it is 1.
    pub exposure: Option<f32>,
    /// The scanline axis (slow) then the pixel axis (fast).
    pub major: Axis,
    pub minor: Axis,
    /// Where the first scanline starts.
    pub data_start: usize,
    pub notes: Vec<String>,
}

impl Header {
    pub fn width(&self) -> usize {
        if self.major.x { self.major.len } else { self.minor.len }
    }
    pub fn height(&self) -> usize {
        if self.major.x { self.minor.len } else { self.major.len }
    }
}

/// Parse the header at the start of `bytes`.
pub(super) fn parse(bytes: &[u8]) -> Result<Header, DecodeError> {
    let corrupt = |s: String| DecodeError::Corrupt(s);
    let mut pos = 0;
    let mut primaries = Primaries::Rgb;
    let mut exposure: Option<(f32, f64)> = None;
    let mut exposure_text = Vec::new();
    let mut notes = Vec::new();
    // The first line is the `#?RADIANCE` (or `#?RGBE`...) signature, skipped with the comments.
    loop {
        let line = next_line(bytes, &mut pos).ok_or_else(|| corrupt("the header never ends (no blank line)".into()))?;
        let line = line.strip_suffix(b"\r").unwrap_or(line);
        if line.is_empty() {
            break;
        }
        if line[0] == b'#' {
            continue;
        }
        let Some(eq) = line.iter().position(|&c| c == b'=') else { continue };
        let key = String::from_utf8_lossy(&line[..eq]);
        let raw = line[eq + 1..].trim_ascii();
        let value = String::from_utf8_lossy(&line[eq + 1..]);
        match key.trim() {
            "FORMAT" => {
                primaries = match value.trim() {
                    "32-bit_rle_rgbe" => Primaries::Rgb,
                    "32-bit_rle_xyze" => Primaries::Xyz,
                    _ => {
                        return Err(DecodeError::Unsupported(format!(
                            "FORMAT={} (only 32-bit_rle_rgbe and 32-bit_rle_xyze are Radiance pixel formats)",
                            printable(raw)
                        )));
                    }
                }
            }
            "EXPOSURE" => match value.trim().parse::<f32>() {
                // Parsed as f32 and multiplied in f32, as `image`'s decoder did, so
                // that the values stay the same bits; the f64 product judges range.
                Ok(v) => {
                    let (e32, e64) = exposure.unwrap_or((1.0, 1.0));
                    let v64 = value.trim().parse::<f64>().unwrap_or(v as f64);
                    exposure = Some((e32 * v, e64 * v64));
                    exposure_text.push(printable(raw));
                }
                Err(_) => notes.push(format!("EXPOSURE={} in the header is not a number; ignored", printable(raw))),
            },
            _ => {}
        }
    }
    let resolution =
        next_line(bytes, &mut pos).ok_or_else(|| corrupt("the file ends before the resolution line".into()))?;
    let (major, minor) = parse_resolution(resolution)?;
    let exposure = match exposure {
        None => None,
        Some((e, 0.0)) => {
            // Seen in a FreeImage-written file: zero means "unset".
            notes.push(format!("EXPOSURE={e} in the header is not a usable exposure; treated as 1"));
            None
        }
        Some((e, e64)) => {
            let stated = exposure_text.join(" x ");
            if !e64.is_finite() || !(EXPOSURE_RANGE.0..=EXPOSURE_RANGE.1).contains(&e64) || !e.is_normal() {
                return Err(corrupt(format!(
                    "EXPOSURE={stated} in the header is not a plausible exposure (a positive number between \
                     {:e} and {:e}); the pixel values would be divided by it",
                    EXPOSURE_RANGE.0, EXPOSURE_RANGE.1
                )));
            }
            if e == 1.0 {
                None
            } else {
                notes.push(format!("EXPOSURE={e} in the header: values divided by it"));
                Some(e)
            }
        }
    };
    if primaries == Primaries::Xyz {
        notes.push("FORMAT=32-bit_rle_xyze: CIE XYZ converted to linear Rec.709 RGB".into());
    }
    Ok(Header { primaries, exposure, major, minor, data_start: pos, notes })
}

/// The line starting at `*pos` without its `\n`; `None` at the end of the bytes.
fn next_line<'a>(bytes: &'a [u8], pos: &mut usize) -> Option<&'a [u8]> {
    let rest = bytes.get(*pos..).filter(|r| !r.is_empty())?;
    let end = rest.iter().position(|&c| c == b'\n')?;
    *pos += end + 1;
    Some(&rest[..end])
}

/// `-Y 512 +X 1024` and the seven other orientations.
fn parse_resolution(line: &[u8]) -> Result<(Axis, Axis), DecodeError> {
    let text = String::from_utf8_lossy(line);
    let bad = || DecodeError::Corrupt(format!("bad resolution line \"{}\"", printable(line)));
    let tokens: Vec<&str> = text.split_whitespace().collect();
    let [s1, n1, s2, n2] = tokens[..] else { return Err(bad()) };
    let axis = |sign: &str, n: &str| -> Option<Axis> {
        let (plus, x) = match sign {
            "+X" => (true, true),
            "-X" => (false, true),
            "+Y" => (true, false),
            "-Y" => (false, false),
            _ => return None,
        };
        Some(Axis { x, plus, len: n.parse().ok()? })
    };
    let (major, minor) = (axis(s1, n1).ok_or_else(bad)?, axis(s2, n2).ok_or_else(bad)?);
    if major.x == minor.x {
        return Err(bad());
    }
    Ok((major, minor))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(lines: &str, resolution: &str) -> Result<Header, DecodeError> {
        let lines = if lines.is_empty() { String::new() } else { format!("{lines}\n") };
        parse(format!("#?RADIANCE\n{lines}\n{resolution}\n").as_bytes())
    }

    fn message(r: Result<Header, DecodeError>) -> String {
        match r {
            Err(DecodeError::Corrupt(m) | DecodeError::Unsupported(m)) => m,
            Err(e) => panic!("{e:?}"),
            Ok(h) => panic!("accepted: {h:?}"),
        }
    }

    #[test]
    fn exposures_multiply_and_zero_means_unset() {
        let h = header("FORMAT=32-bit_rle_rgbe\nEXPOSURE=2\nEXPOSURE= 1.5", "-Y 2 +X 3").unwrap();
        assert_eq!(h.exposure, Some(3.0));
        assert_eq!((h.width(), h.height()), (3, 2));
        let h = header("EXPOSURE=0", "-Y 2 +X 3").unwrap();
        assert_eq!(h.exposure, None);
        assert!(h.notes[0].contains("treated as 1"), "{:?}", h.notes);
        assert_eq!(header("EXPOSURE=  1.000", "-Y 2 +X 3").unwrap().exposure, None);
    }

    #[test]
    fn absurd_exposures_are_refused_by_name() {
        for e in ["1e-40", "1e40", "-2", "inf", "NaN"] {
            let m = message(header(&format!("EXPOSURE={e}"), "-Y 2 +X 3"));
            assert!(m.starts_with(&format!("EXPOSURE={e} in the header is not a plausible exposure")), "{m}");
        }
        // Each line is plausible, the product is not.
        let m = message(header("EXPOSURE=1e-6\nEXPOSURE=1e-6", "-Y 2 +X 3"));
        assert!(m.contains("EXPOSURE=1e-6 x 1e-6"), "{m}");
    }

    #[test]
    fn eight_orientations_and_bad_resolution_lines() {
        let h = header("", "+X 5 -Y 7").unwrap();
        assert!(h.major.x && h.major.plus && !h.minor.x && !h.minor.plus);
        assert_eq!((h.width(), h.height()), (5, 7));
        for bad in ["-Y 2 -Y 3", "-Y 2 +X", "-Z 2 +X 3", "-Y two +X 3", "-Y 2 +X 3 4"] {
            assert!(message(header("", bad)).starts_with("bad resolution line"), "{bad}");
        }
    }

    #[test]
    fn xyze_is_read_and_other_formats_named_without_control_bytes() {
        assert_eq!(header("FORMAT=32-bit_rle_xyze", "-Y 1 +X 1").unwrap().primaries, Primaries::Xyz);
        let m = message(header("FORMAT=bogus\x1b[31m", "-Y 1 +X 1"));
        assert!(m.starts_with("FORMAT=bogus\\x1b[31m (only"), "{m}");
        assert!(!m.chars().any(|c| c.is_control()));
    }

    #[test]
    fn unterminated_headers_are_corrupt() {
        assert!(message(parse(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n")).contains("never ends"));
        assert!(message(parse(b"#?RADIANCE\n\n")).contains("before the resolution line"));
    }
}
