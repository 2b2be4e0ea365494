//! Pictures, the one pair of image types every picture of probecut is made in:
//! [`HdrImage`] holds linear radiance (renders, a probe resampled for an overlay),
//! [`Picture`] the 8-bit sRGB pixels people look at (check pictures, overlays,
//! plots). Both are row-major with `y = 0` the top row. Text is drawn by one
//! rasteriser ([`draw_text`]) in a 3x5 bitmap font for numbers (no font file
//! needed, so nothing depends on the machine's fonts).
//!
//! Files are written through [`crate::output`]: OpenEXR for linear images, PNG for
//! pictures.

use crate::output::{self, Staged};
use std::io;
use std::path::Path;

/// The sRGB opto-electronic transfer function (IEC 61966-2-1) of a linear value,
/// clamped to [0, 1] (NaN as 0), to 8 bits.
///
/// The formula's code for `linear` is the number of its 255 thresholds (the least
/// value that reaches each code, found once from the formula itself) at or below
/// `linear`, counted up from the code at the start of `linear`'s 1/4096 of the
/// range (the curve's steepest stretch climbs less than one code in that), instead
/// of a `powf`, which was 15% of a 3000x1500 overlay's time. The same byte as
/// [`srgb_formula`] for every value (tested at and beside every threshold), as the
/// formula never decreases.
pub fn srgb_encode(linear: f64) -> u8 {
    if linear.is_nan() || linear <= 0.0 {
        return 0;
    }
    if linear >= 1.0 {
        return 255;
    }
    let (thresholds, starts) = srgb_tables();
    // Exact: `linear * 4096` only shifts the exponent, so its floor is the bucket.
    let mut code = starts[(linear * SRGB_BUCKETS as f64) as usize] as usize;
    while code < 255 && thresholds[code] <= linear {
        code += 1;
    }
    code as u8
}

/// Buckets of [`srgb_encode`]'s start table over `[0, 1]`.
const SRGB_BUCKETS: usize = 4096;

/// The formula [`srgb_encode`] tabulates.
fn srgb_formula(linear: f64) -> u8 {
    let v = if linear.is_nan() { 0.0 } else { linear.clamp(0.0, 1.0) };
    let e = if v <= 0.003_130_8 { 12.92 * v } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 };
    (e * 255.0 + 0.5) as u8
}

/// `t[k - 1]`, the least f64 in `(0, 1]` whose [`srgb_formula`] code is at least
/// `k`, for `k = 1..=255` (by bisection on the bits: non-negative f64s order like
/// their bit patterns, 62 steps a threshold), and the code at the start of each
/// bucket `b / 4096`; made once per process.
#[allow(clippy::type_complexity)]
fn srgb_tables() -> &'static ([f64; 255], [u8; SRGB_BUCKETS + 1]) {
    static TABLES: std::sync::OnceLock<([f64; 255], [u8; SRGB_BUCKETS + 1])> = std::sync::OnceLock::new();
    TABLES.get_or_init(|| {
        let thresholds: [f64; 255] = std::array::from_fn(|i| {
            let code = i as u8 + 1;
            // Invariant: the code at `lo` is below `code`, at `hi` it is not.
            let (mut lo, mut hi) = (0f64.to_bits(), 1f64.to_bits());
            while hi - lo > 1 {
                let mid = lo + (hi - lo) / 2;
                if srgb_formula(f64::from_bits(mid)) >= code {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            f64::from_bits(hi)
        });
        let starts = std::array::from_fn(|b| {
            let v = b as f64 / SRGB_BUCKETS as f64;
            thresholds.partition_point(|&t| t <= v) as u8
        });
        (thresholds, starts)
    })
}

/// A linear RGB image, row-major, `y = 0` the top row.
#[derive(Clone, Debug, PartialEq)]
pub struct HdrImage {
    pub width: usize,
    pub height: usize,
    pub data: Vec<[f32; 3]>,
}

/// How [`HdrImage::stage_exr_with`] compresses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExrCompression {
    /// ZIP in blocks of 16 scan lines: lossless, for images with structure.
    Zip,
    /// None: for pixels whose f32 mantissas are all significant (a resampled map),
    /// which ZIP shrinks by a few percent at the cost of most of the write.
    Uncompressed,
}

/// Images from this many pixels up are compressed on exr's threads.
const PARALLEL_EXR_PIXELS: usize = 1 << 18;

impl HdrImage {
    /// A black image.
    pub fn new(width: usize, height: usize) -> Self {
        HdrImage { width, height, data: vec![[0.0; 3]; width * height] }
    }

    /// Write as OpenEXR (32-bit float RGB, ZIP), atomically.
    pub fn write_exr(&self, path: &Path) -> io::Result<()> {
        self.stage_exr(path)?.commit()
    }

    /// Stage as OpenEXR (32-bit float RGB, ZIP in scan lines; see
    /// [`crate::output::stage`]). A size that does not match the pixels, or a
    /// non-finite value (named by its pixel), is refused: no NaN/Inf reaches a file.
    pub fn stage_exr(&self, path: &Path) -> io::Result<Staged> {
        self.stage_exr_with(path, ExrCompression::Zip)
    }

    /// [`HdrImage::stage_exr`] with a choice of compression.
    pub fn stage_exr_with(&self, path: &Path, compression: ExrCompression) -> io::Result<Staged> {
        use exr::prelude::*;
        let (w, h) = (self.width, self.height);
        if w == 0 || h == 0 || self.data.len() != w * h {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("{} pixels cannot make a {w}x{h} image", self.data.len()),
            ));
        }
        if let Some(i) = self.data.iter().position(|p| p.iter().any(|v| !v.is_finite())) {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                format!("pixel ({}, {}) is not finite", i % w, i / w),
            ));
        }
        let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
            let p = self.data[y * w + x];
            (p[0], p[1], p[2])
        });
        let encoding = match compression {
            ExrCompression::Zip => Encoding::SMALL_LOSSLESS,
            ExrCompression::Uncompressed => Encoding::UNCOMPRESSED,
        };
        let image = exr::image::Image::from_encoded_channels((w, h), encoding, channels);
        let mut buf = io::Cursor::new(Vec::new());
        // exr's parallel writer starts a thread pool per image: worth it for a map-sized
        // image (the residual sky), not for a check's 64x48 pictures (docs/performance.md).
        let written = if w * h >= PARALLEL_EXR_PIXELS {
            image.write().to_buffered(&mut buf)
        } else {
            image.write().non_parallel().to_buffered(&mut buf)
        };
        written.map_err(|e| io::Error::other(format!("encoding EXR: {e}")))?;
        crate::output::stage(path, |out| out.write_all(buf.get_ref()))
    }

    /// Tone map: scale by `2^exposure`, clamp, sRGB transfer function.
    pub fn to_picture(&self, exposure: f64) -> Picture {
        let k = 2f64.powf(exposure);
        let data = self.data.iter().map(|p| p.map(|c| srgb_encode(c as f64 * k))).collect();
        Picture { width: self.width, height: self.height, data }
    }

    /// An exposure (in stops) that maps the mean luminance of the `mask`ed pixels
    /// (all pixels if none) to 0.18, mid grey.
    pub fn auto_exposure(&self, mask: Option<&[bool]>) -> f64 {
        let (mut sum, mut n) = (0.0, 0usize);
        for (i, p) in self.data.iter().enumerate() {
            if mask.is_none_or(|m| m[i]) {
                sum += crate::color::pixel_luminance(*p);
                n += 1;
            }
        }
        let mean = if n > 0 { sum / n as f64 } else { 0.0 };
        if mean > 0.0 && mean.is_finite() { (0.18 / mean).log2() } else { 0.0 }
    }
}

/// 8-bit sRGB pixels, row-major, `y = 0` the top row.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Picture {
    pub width: usize,
    pub height: usize,
    pub data: Vec<[u8; 3]>,
}

impl Picture {
    /// A picture of one colour.
    pub fn new(width: usize, height: usize, fill: [u8; 3]) -> Self {
        Picture { width, height, data: vec![fill; width * height] }
    }

    /// The pixel at column `x`, row `y` (both in range).
    pub fn pixel(&self, x: usize, y: usize) -> [u8; 3] {
        self.data[y * self.width + x]
    }

    /// Paint the pixel at `(x, y)`; outside the picture, nothing.
    pub fn put(&mut self, x: i64, y: i64, colour: [u8; 3]) {
        if self.contains(x, y) {
            self.data[y as usize * self.width + x as usize] = colour;
        }
    }

    /// Whether `(x, y)` is a pixel of the picture.
    pub fn contains(&self, x: i64, y: i64) -> bool {
        x >= 0 && y >= 0 && (x as u64) < self.width as u64 && (y as u64) < self.height as u64
    }

    /// Copy `other` with its top-left corner at `(x0, y0)` (clipped).
    pub fn blit(&mut self, other: &Picture, x0: usize, y0: usize) {
        for y in 0..other.height.min(self.height.saturating_sub(y0)) {
            for x in 0..other.width.min(self.width.saturating_sub(x0)) {
                self.data[(y0 + y) * self.width + x0 + x] = other.data[y * other.width + x];
            }
        }
    }

    /// Each pixel as a `k x k` block (nearest neighbour: the pixels stay visible).
    pub fn upscale(&self, k: usize) -> Picture {
        let (w, h) = (self.width * k, self.height * k);
        let data = (0..w * h).map(|i| self.data[(i / w / k) * self.width + (i % w) / k]).collect();
        Picture { width: w, height: h, data }
    }

    /// Write as PNG, atomically.
    pub fn write_png(&self, path: &Path) -> io::Result<()> {
        self.stage_png(path)?.commit()
    }

    /// Stage as PNG for `path` (see [`crate::output::stage`]): nothing is in place
    /// until the caller commits it.
    pub fn stage_png(&self, path: &Path) -> io::Result<Staged> {
        output::stage_png(path, self.width as u32, self.height as u32, self.data.as_flattened())
    }

    /// Draw `text` with its top-left at `(x, y)` (see [`draw_text`]), clipped to the picture.
    pub fn draw_text(&mut self, text: &str, (x, y): (i64, i64), scale: i64, colour: [u8; 3], outline: Option<[u8; 3]>) {
        draw_text(text, (x, y), scale, colour, outline, |px, py, c| self.put(px, py, c));
    }
}

/// Glyph size in font pixels.
pub const GLYPH_W: usize = 3;
pub const GLYPH_H: usize = 5;

/// The 3x5 glyph of `c` (digits, `.`, `%`, `-`, `x`; anything else is blank): one
/// row per entry, the most significant of 3 bits leftmost.
pub fn glyph(c: char) -> [u8; GLYPH_H] {
    match c {
        '0' => [0b111, 0b101, 0b101, 0b101, 0b111],
        '1' => [0b010, 0b110, 0b010, 0b010, 0b111],
        '2' => [0b111, 0b001, 0b111, 0b100, 0b111],
        '3' => [0b111, 0b001, 0b111, 0b001, 0b111],
        '4' => [0b101, 0b101, 0b111, 0b001, 0b001],
        '5' => [0b111, 0b100, 0b111, 0b001, 0b111],
        '6' => [0b111, 0b100, 0b111, 0b101, 0b111],
        '7' => [0b111, 0b001, 0b001, 0b001, 0b001],
        '8' => [0b111, 0b101, 0b111, 0b101, 0b111],
        '9' => [0b111, 0b101, 0b111, 0b001, 0b111],
        '.' => [0b000, 0b000, 0b000, 0b000, 0b010],
        '%' => [0b101, 0b001, 0b010, 0b100, 0b101],
        '-' => [0b000, 0b000, 0b111, 0b000, 0b000],
        'x' => [0b000, 0b101, 0b010, 0b101, 0b000],
        _ => [0; GLYPH_H],
    }
}

/// The font pixels `(column, row)` lit by `text`, glyphs one blank column apart.
pub fn lit_pixels(text: &str) -> impl Iterator<Item = (usize, usize)> + '_ {
    text.chars().enumerate().flat_map(|(i, ch)| {
        let rows = glyph(ch);
        (0..GLYPH_H).flat_map(move |r| {
            (0..GLYPH_W).filter(move |c| rows[r] >> (GLYPH_W - 1 - c) & 1 == 1).map(move |c| (i * (GLYPH_W + 1) + c, r))
        })
    })
}

/// Width in image pixels of `chars` glyphs drawn at `scale` (without an outline).
pub fn text_width(chars: usize, scale: i64) -> i64 {
    (chars as i64 * (GLYPH_W as i64 + 1) - 1) * scale
}

/// The text rasteriser: `text` with its top-left corner at `(x, y)`, each font
/// pixel a `scale x scale` square of `colour`, handed to `paint` pixel by pixel
/// (which clips: to the picture, to an angular map's circle, ...). With an
/// `outline`, every lit square is first painted grown by `scale` on each side in
/// that colour, so that the text reads on any background.
pub fn draw_text(
    text: &str,
    (x, y): (i64, i64),
    scale: i64,
    colour: [u8; 3],
    outline: Option<[u8; 3]>,
    mut paint: impl FnMut(i64, i64, [u8; 3]),
) {
    let lit: Vec<(i64, i64)> = lit_pixels(text).map(|(c, r)| (c as i64, r as i64)).collect();
    // All of the outline before any of the text, so no outline covers a neighbour's stroke.
    for (c, grow) in outline.map(|o| (o, scale)).into_iter().chain([(colour, 0)]) {
        for &(gx, gy) in &lit {
            let (px, py) = (x + gx * scale, y + gy * scale);
            for yy in py - grow..py + scale + grow {
                for xx in px - grow..px + scale + grow {
                    paint(xx, yy, c);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The table gives the formula's byte at, just below and just above every
    /// threshold (where a non-monotone step would show), and on a dense sweep.
    #[test]
    fn srgb_table_is_the_formula() {
        let (thresholds, starts) = srgb_tables();
        // Within a bucket the code climbs by at most one: the start is never far.
        assert!(starts.windows(2).all(|w| w[1] - w[0] <= 1), "buckets narrower than a code");
        assert!(thresholds.windows(2).all(|w| w[0] < w[1]), "one threshold per code, ascending");
        for &t in thresholds {
            let bits = t.to_bits();
            for v in (bits - 3..=bits + 3).map(f64::from_bits) {
                assert_eq!(srgb_encode(v), srgb_formula(v), "{v:e}");
            }
        }
        for i in 0..=2_000_000u32 {
            let v = i as f64 / 1_500_000.0 - 0.1;
            assert_eq!(srgb_encode(v), srgb_formula(v), "{v:e}");
        }
    }

    #[test]
    fn srgb_end_points_and_mid_grey() {
        assert_eq!(srgb_encode(0.0), 0);
        assert_eq!(srgb_encode(-0.0), 0);
        assert_eq!(srgb_encode(-1.0), 0);
        assert_eq!(srgb_encode(f64::INFINITY), 255);
        assert_eq!(srgb_encode(f64::NEG_INFINITY), 0);
        assert_eq!(srgb_encode(1.0), 255);
        assert_eq!(srgb_encode(2.0), 255);
        assert_eq!(srgb_encode(f64::NAN), 0);
        // 18% grey encodes to about 118.
        assert!((117..=119).contains(&srgb_encode(0.18)));
    }

    #[test]
    fn one_is_three_wide_and_five_tall() {
        let px: Vec<_> = lit_pixels("1").collect();
        assert_eq!(px.len(), 8);
        assert!(px.iter().all(|&(c, r)| c < GLYPH_W && r < GLYPH_H));
        assert!(lit_pixels("11").any(|(c, _)| c > GLYPH_W));
    }

    const RED: [u8; 3] = [255, 0, 0];
    const DARK: [u8; 3] = [1, 1, 1];

    #[test]
    fn text_renders_with_an_outline_and_clips_at_the_edges() {
        let mut p = Picture::new(20, 10, [0; 3]);
        p.draw_text("10", (2, 2), 1, RED, Some(DARK));
        // "1" has its stem at font column 1; "0" starts at image column 2 + 4.
        assert_eq!(p.pixel(3, 2), RED);
        assert_eq!(p.pixel(6, 4), RED);
        assert_eq!(p.pixel(7, 4), DARK, "inside the 0 is outline");
        assert_eq!(p.pixel(3, 1), DARK, "the outline grows by a font pixel above the 1");
        assert_eq!(p.pixel(0, 0), [0; 3]);
        assert_eq!(text_width(2, 1), 7);
        // Half off the top-left corner: the rest is drawn, nothing wraps round.
        let mut q = Picture::new(8, 8, [0; 3]);
        q.draw_text("8", (-1, -2), 2, RED, None);
        assert_eq!(q.pixel(0, 0), RED);
        // Rows 1-4 of the 8 (row 0 is above the picture), its column 0 one pixel
        // wide: (3 + 5 + 3 + 5) pixels a row, two rows each.
        assert_eq!(q.data.iter().filter(|&&c| c == RED).count(), (3 + 5 + 3 + 5) * 2);
    }

    #[test]
    fn a_tone_mapped_image_is_srgb_of_the_scaled_radiance() {
        let mut img = HdrImage::new(2, 1);
        img.data[1] = [0.09, 0.18, 0.5];
        let p = img.to_picture(1.0);
        assert_eq!(p.pixel(0, 0), [0; 3]);
        assert_eq!(p.pixel(1, 0), [srgb_encode(0.18), srgb_encode(0.36), 255]);
        let mean = crate::color::pixel_luminance(img.data[1]);
        assert_eq!(img.auto_exposure(Some(&[false, true])), (0.18 / mean).log2());
        assert_eq!(img.auto_exposure(None), (0.18 / (0.5 * mean)).log2());
    }

    #[test]
    fn blit_clips_and_upscale_repeats() {
        let mut big = Picture::new(3, 2, [0; 3]);
        let small = Picture { width: 2, height: 1, data: vec![RED, DARK] };
        big.blit(&small, 2, 1);
        assert_eq!(big.data, vec![[0; 3], [0; 3], [0; 3], [0; 3], [0; 3], RED]);
        let up = small.upscale(2);
        assert_eq!((up.width, up.height), (4, 2));
        assert_eq!(up.data, vec![RED, RED, DARK, DARK, RED, RED, DARK, DARK]);
    }
}
