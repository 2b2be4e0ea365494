//! Float images and their output: OpenEXR (linear, for the numbers), PNG (sRGB,
//! for people), and the pictures of a check: false-colour error maps with a scale.

use crate::glyphs::srgb_encode;
use std::io;
use std::path::Path;

/// A linear RGB image, row-major, y = 0 the top row.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub data: Vec<[f32; 3]>,
}

/// 8-bit sRGB pixels.
#[derive(Clone, Debug)]
pub struct Picture {
    pub width: usize,
    pub height: usize,
    pub data: Vec<[u8; 3]>,
}

impl Image {
    pub fn new(width: usize, height: usize) -> Self {
        Image { width, height, data: vec![[0.0; 3]; width * height] }
    }

    /// Write as OpenEXR (32-bit float RGB, ZIP), atomically.
    pub fn write_exr(&self, path: &Path) -> io::Result<()> {
        self.stage_exr(path)?.commit()
    }

    /// Stage as OpenEXR (see [`crate::output::stage`]).
    pub fn stage_exr(&self, path: &Path) -> io::Result<crate::output::Staged> {
        use exr::prelude::*;
        let (w, h) = (self.width, self.height);
        let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
            let p = self.data[y * w + x];
            (p[0], p[1], p[2])
        });
        let image = exr::image::Image::from_channels((w, h), channels);
        let mut buf = io::Cursor::new(Vec::new());
        image.write().to_buffered(&mut buf).map_err(|e| io::Error::other(format!("encoding EXR: {e}")))?;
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
                sum += crate::probe::pixel_luminance(*p);
                n += 1;
            }
        }
        let mean = if n > 0 { sum / n as f64 } else { 0.0 };
        if mean > 0.0 && mean.is_finite() { (0.18 / mean).log2() } else { 0.0 }
    }
}

impl Picture {
    pub fn new(width: usize, height: usize, fill: [u8; 3]) -> Self {
        Picture { width, height, data: vec![fill; width * height] }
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

    pub fn write_png(&self, path: &Path) -> io::Result<()> {
        self.stage_png(path)?.commit()
    }

    /// Stage as PNG (see [`crate::output::stage`]).
    pub fn stage_png(&self, path: &Path) -> io::Result<crate::output::Staged> {
        crate::output::stage_png(path, self.width as u32, self.height as u32, self.data.as_flattened())
    }

    /// Draw `text` (digits, `.`, `%`, `-`, `x`, space) with its top-left at `(x0, y0)`,
    /// each font pixel `scale` image pixels.
    pub fn draw_text(&mut self, text: &str, x0: usize, y0: usize, scale: usize, colour: [u8; 3]) {
        for (gx, gy) in crate::glyphs::lit_pixels(text) {
            for sy in 0..scale {
                for sx in 0..scale {
                    let (px, py) = (x0 + gx * scale + sx, y0 + gy * scale + sy);
                    if px < self.width && py < self.height {
                        self.data[py * self.width + px] = colour;
                    }
                }
            }
        }
    }
}

/// Viridis (van der Walt and Smith, matplotlib 2015) through five of its
/// published control colours, linearly interpolated: perceptually ordered and
/// readable by colour-blind viewers.
pub fn viridis(t: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 5] =
        [[68.0, 1.0, 84.0], [59.0, 82.0, 139.0], [33.0, 145.0, 140.0], [94.0, 201.0, 98.0], [253.0, 231.0, 37.0]];
    let t = if t.is_nan() { 1.0 } else { t.clamp(0.0, 1.0) } * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f64;
    [0, 1, 2].map(|c| (STOPS[i][c] * (1.0 - f) + STOPS[i + 1][c] * f).round() as u8)
}

/// Colour for pixels with no value (missed geometry).
pub const NO_DATA: [u8; 3] = [24, 24, 24];

/// A false-colour map of per-pixel values in `[0, scale_max]` (`None`: no data),
/// each value `zoom x zoom` pixels, with a vertical colour bar on the right
/// labelled `0` and `scale_max` in percent.
pub fn heat_map(width: usize, height: usize, values: &[Option<f64>], scale_max: f64, zoom: usize) -> Picture {
    let bar = 14usize;
    let label_w = 4 * 2 * percent_label(scale_max).len() + 4;
    let (w, h) = (width * zoom, height * zoom);
    let mut pic = Picture::new(w + 6 + bar + 4 + label_w, h.max(40), [0, 0, 0]);
    for y in 0..h {
        for x in 0..w {
            pic.data[y * pic.width + x] = match values[(y / zoom) * width + x / zoom] {
                Some(v) => viridis(v / scale_max),
                None => NO_DATA,
            };
        }
    }
    let width = w;
    let (bx, top, bottom) = (width + 6, 5usize, pic.height - 6);
    for y in top..=bottom {
        let c = viridis((bottom - y) as f64 / (bottom - top) as f64);
        for x in bx..bx + bar {
            pic.data[y * pic.width + x] = c;
        }
    }
    let white = [235, 235, 235];
    pic.draw_text(&percent_label(scale_max), bx + bar + 4, top, 2, white);
    pic.draw_text("0", bx + bar + 4, bottom - 9, 2, white);
    pic
}

/// `0.05` -> `"5%"`, `0.005` -> `"0.5%"`.
pub fn percent_label(v: f64) -> String {
    let p = v * 100.0;
    if p >= 1.0 { format!("{:.0}%", p) } else { format!("{}%", (p * 1000.0).round() / 1000.0) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exr_round_trips_through_the_reader() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.exr");
        let mut img = Image::new(4, 2);
        img.data[5] = [1.5, 2.0, 1e-3];
        img.write_exr(&path).unwrap();
        let (probe, _) = crate::probe::read::read_probe(&path, crate::probe::read::LayoutChoice::Auto).unwrap();
        assert_eq!(probe.pixels, img.data);
    }
}
