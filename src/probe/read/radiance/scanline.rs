//! Radiance scanlines: locating them without decoding, and decoding one into
//! RGBE quadruples. The encodings are those of Radiance's `color.c`
//! (`freadcolrs` / `oldreadcolrs`):
//!
//! - new-style RLE (scanline length 8..=32767): the four bytes `2 2 hi lo` with
//!   `hi << 8 | lo` the length and `hi < 128`, then each of the four channels in
//!   turn as runs: a count byte `> 128` repeats the next byte `count - 128` times,
//!   a count `<= 128` is followed by that many literal bytes;
//! - flat or old-style RLE: four bytes a pixel, where a pixel `1 1 1 n` repeats the
//!   previous one `n << shift` times, `shift` growing by 8 over consecutive markers.

/// Shortest and longest scanlines that can be new-style RLE.
const RLE_MIN: usize = 8;
const RLE_MAX: usize = 0x7fff;

/// Fewest bytes any scanline can take: a flat or old-style one is at least its
/// first pixel, a new-style one is longer. Used to check a header's claimed size
/// against the file before allocating.
pub(super) const MIN_BYTES: usize = 4;

/// Why a scanline could not be read (the caller adds which one).
#[derive(Debug, PartialEq, Eq)]
pub(super) enum ScanlineError {
    Truncated,
    /// A run or a new-style header that says more pixels than the scanline has.
    Overrun,
    /// A new-style header for another length.
    Length(usize),
    /// An old-style repeat marker with no pixel before it.
    LeadingMarker,
}

impl std::fmt::Display for ScanlineError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ScanlineError::Truncated => f.write_str("the file ends inside it"),
            ScanlineError::Overrun => f.write_str("a run goes past its end"),
            ScanlineError::Length(n) => write!(f, "its run-length header says {n} pixels"),
            ScanlineError::LeadingMarker => f.write_str("it starts with a repeat marker"),
        }
    }
}

/// Whether the scanline at `at` (of `len` pixels) is new-style RLE.
#[inline]
pub(super) fn is_rle(bytes: &[u8], at: usize, len: usize) -> bool {
    (RLE_MIN..=RLE_MAX).contains(&len) && matches!(bytes.get(at..at + 3), Some(&[2, 2, hi]) if hi < 128)
}

/// The end of the new-style RLE scanline at `at`, reading only the run headers.
pub(super) fn skip_rle(bytes: &[u8], at: usize, len: usize) -> Result<usize, ScanlineError> {
    let mut pos = check_rle_header(bytes, at, len)?;
    for _ in 0..4 {
        let mut filled = 0;
        while filled < len {
            let &count = bytes.get(pos).ok_or(ScanlineError::Truncated)?;
            let (n, stored) = if count > 128 { (count as usize - 128, 1) } else { (count as usize, count as usize) };
            filled += n;
            pos += 1 + stored;
        }
        if filled > len {
            return Err(ScanlineError::Overrun);
        }
    }
    if pos > bytes.len() { Err(ScanlineError::Truncated) } else { Ok(pos) }
}

fn check_rle_header(bytes: &[u8], at: usize, len: usize) -> Result<usize, ScanlineError> {
    let h = bytes.get(at..at + 4).ok_or(ScanlineError::Truncated)?;
    match (h[2] as usize) << 8 | h[3] as usize {
        n if n == len => Ok(at + 4),
        n => Err(ScanlineError::Length(n)),
    }
}

/// Decode the scanline at `at` into `out` (one RGBE quadruple per pixel, the
/// scanline's length); returns where the next scanline starts.
pub(super) fn decode(bytes: &[u8], at: usize, out: &mut [[u8; 4]]) -> Result<usize, ScanlineError> {
    if is_rle(bytes, at, out.len()) { decode_rle(bytes, at, out) } else { decode_old(bytes, at, out) }
}

fn decode_rle(bytes: &[u8], at: usize, out: &mut [[u8; 4]]) -> Result<usize, ScanlineError> {
    let len = out.len();
    let mut pos = check_rle_header(bytes, at, len)?;
    for channel in 0..4 {
        let mut x = 0;
        while x < len {
            let &count = bytes.get(pos).ok_or(ScanlineError::Truncated)?;
            pos += 1;
            if count > 128 {
                let n = count as usize - 128;
                let &value = bytes.get(pos).ok_or(ScanlineError::Truncated)?;
                let run = out.get_mut(x..x + n).ok_or(ScanlineError::Overrun)?;
                run.iter_mut().for_each(|p| p[channel] = value);
                pos += 1;
                x += n;
            } else {
                let n = count as usize;
                let values = bytes.get(pos..pos + n).ok_or(ScanlineError::Truncated)?;
                let run = out.get_mut(x..x + n).ok_or(ScanlineError::Overrun)?;
                run.iter_mut().zip(values).for_each(|(p, &v)| p[channel] = v);
                pos += n;
                x += n;
            }
        }
    }
    Ok(pos)
}

fn decode_old(bytes: &[u8], at: usize, out: &mut [[u8; 4]]) -> Result<usize, ScanlineError> {
    let mut pos = at;
    let mut next = || -> Result<[u8; 4], ScanlineError> {
        let p = bytes.get(pos..pos + 4).ok_or(ScanlineError::Truncated)?;
        pos += 4;
        Ok([p[0], p[1], p[2], p[3]])
    };
    let is_marker = |p: &[u8; 4]| p[..3] == [1, 1, 1];
    let first = next()?;
    if is_marker(&first) {
        return Err(ScanlineError::LeadingMarker);
    }
    out[0] = first;
    let (mut x, mut shift) = (1usize, 0u32);
    while x < out.len() {
        let p = next()?;
        if is_marker(&p) {
            let n = (p[3] as usize).checked_shl(shift).filter(|_| shift < 32).ok_or(ScanlineError::Overrun)?;
            let prev = out[x - 1];
            out.get_mut(x..x + n).ok_or(ScanlineError::Overrun)?.fill(prev);
            x += n;
            shift += 8;
        } else {
            out[x] = p;
            x += 1;
            shift = 0;
        }
    }
    Ok(pos)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One 10-pixel new-style scanline: channel 0 a run, the others literals.
    fn rle_line() -> Vec<u8> {
        let mut b = vec![2, 2, 0, 10, 128 + 10, 7];
        for c in 1..4u8 {
            b.push(10);
            b.extend((0..10).map(|i| i * c));
        }
        b
    }

    #[test]
    fn new_style_runs_and_literals() {
        let line = rle_line();
        let mut out = [[0u8; 4]; 10];
        assert!(is_rle(&line, 0, 10));
        assert_eq!(decode(&line, 0, &mut out), Ok(line.len()));
        assert_eq!(skip_rle(&line, 0, 10), Ok(line.len()));
        assert_eq!(out[3], [7, 3, 6, 9]);
        // Wrong length in the header, a run too long, a cut file.
        assert_eq!(decode(&line, 0, &mut [[0; 4]; 9]), Err(ScanlineError::Length(10)));
        let mut long = line.clone();
        long[4] = 128 + 11;
        assert_eq!(decode(&long, 0, &mut out), Err(ScanlineError::Overrun));
        assert_eq!(skip_rle(&long, 0, 10), Err(ScanlineError::Overrun));
        assert_eq!(decode(&line[..line.len() - 1], 0, &mut out), Err(ScanlineError::Truncated));
        assert_eq!(skip_rle(&line[..line.len() - 1], 0, 10), Err(ScanlineError::Truncated));
    }

    #[test]
    fn old_style_markers_repeat_with_growing_shift() {
        // Pixel A, then 1 1 1 2 (two more A), then 1 1 1 1 (1 << 8 = 256 more A).
        let bytes = [9, 8, 7, 130, 1, 1, 1, 2, 1, 1, 1, 1];
        let mut out = vec![[0u8; 4]; 259];
        assert_eq!(decode(&bytes, 0, &mut out), Ok(12));
        assert!(out.iter().all(|&p| p == [9, 8, 7, 130]));
        assert_eq!(decode(&bytes, 0, &mut [[0; 4]; 4]), Err(ScanlineError::Overrun));
        assert_eq!(decode(&[1, 1, 1, 3], 0, &mut [[0; 4]; 4]), Err(ScanlineError::LeadingMarker));
        // Short scanlines are never new-style, whatever their first bytes.
        let flat = [2, 2, 0, 4, 2, 2, 0, 4];
        assert_eq!(decode(&flat, 0, &mut [[0; 4]; 2]), Ok(8));
    }
}
