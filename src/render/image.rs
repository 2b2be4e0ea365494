//! The pictures of a check: false-colour error maps with a scale (the image types
//! themselves, their files and the font are [`crate::picture`]'s).

use crate::picture::Picture;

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
    let x = (bx + bar + 4) as i64;
    pic.draw_text(&percent_label(scale_max), (x, top as i64), 2, white, None);
    pic.draw_text("0", (x, bottom as i64 - 9), 2, white, None);
    pic
}

/// `0.05` -> `"5%"`, `0.005` -> `"0.5%"`.
pub fn percent_label(v: f64) -> String {
    let p = v * 100.0;
    if p >= 1.0 { format!("{:.0}%", p) } else { format!("{}%", (p * 1000.0).round() / 1000.0) }
}

#[cfg(test)]
mod tests {
    use crate::picture::HdrImage;

    #[test]
    fn exr_round_trips_through_the_reader() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.exr");
        let mut img = HdrImage::new(4, 2);
        img.data[5] = [1.5, 2.0, 1e-3];
        img.write_exr(&path).unwrap();
        let (probe, _) = crate::probe::read::read_probe(&path, crate::probe::read::LayoutChoice::Auto).unwrap();
        assert_eq!(probe.pixels, img.data);
    }
}
