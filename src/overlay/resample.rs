//! The probe's radiance at the overlay's resolution and layout, before tone mapping.
//!
//! Averaging happens on linear radiance: tone mapping first and averaging 8-bit
//! values after would darken a small sun into the sky (and shift the exposure).

use crate::picture::HdrImage;
use crate::probe::{Layout, Probe};
use glam::DVec3;
use rayon::prelude::*;
use std::borrow::Cow;
use std::f64::consts::PI;

/// Supersamples per axis when the view's layout differs from the probe's.
const SUPERSAMPLES: usize = 3;

/// `probe` resampled to `width x height` in `layout`.
///
/// In the probe's own layout this is a box filter (each output pixel averages the
/// source pixels whose centres fall in its footprint, or the one under its centre
/// when enlarging). Outside an angular map's circle the source pixels are kept as
/// they are (text and all); they carry no light and only the overlay leaves them plain.
/// In another layout each output pixel averages `SUPERSAMPLES^2` directional lookups.
pub fn resample(probe: &Probe, layout: Layout, width: usize, height: usize) -> HdrImage {
    HdrImage { width, height, data: radiance(probe, layout, width, height).into_owned() }
}

/// [`resample`]'s pixels, the probe's own (not a copy) where the picture is the
/// probe in its own layout at its own size.
pub fn radiance(probe: &Probe, layout: Layout, width: usize, height: usize) -> Cow<'_, [[f32; 3]]> {
    if layout == probe.layout && (width, height) == (probe.width, probe.height) {
        return Cow::Borrowed(&probe.pixels);
    }
    Cow::Owned(if layout == probe.layout {
        box_filter(probe, width, height)
    } else {
        let n = SUPERSAMPLES;
        let sub = |v: usize, i: usize| v as f64 + (i as f64 + 0.5) / n as f64;
        // A lat-long view's sub-sample directions are separable: theta by sub-row, phi
        // by sub-column, their sines and cosines tabulated once (the same values
        // `Layout::direction_at` computes; two sin_cos a lookup were half the work).
        let latlong_tables = (layout == Layout::LatLong).then(|| {
            let rows: Vec<(f64, f64)> =
                (0..height * n).map(|r| (PI * (sub(r / n, r % n) / height as f64)).sin_cos()).collect();
            let cols: Vec<(f64, f64)> =
                (0..width * n).map(|c| (2.0 * PI * (sub(c / n, c % n) / width as f64 - 0.5)).sin_cos()).collect();
            (rows, cols)
        });
        let direction = |x: usize, y: usize, i: usize, j: usize| match &latlong_tables {
            Some((rows, cols)) => Some(crate::probe::layout::latlong_direction_from(rows[y * n + j], cols[x * n + i])),
            None => layout.direction_at(sub(x, i), sub(y, j), width, height),
        };
        // Every output pixel is its own lookups: rows in parallel, the same bits.
        let pixel = |x: usize, y: usize| {
            let mut sum = [0f64; 3];
            for j in 0..n {
                for i in 0..n {
                    if let Some(d) = direction(x, y, i, j) {
                        let p = lookup(probe, d);
                        (0..3).for_each(|c| sum[c] += p[c] as f64);
                    }
                }
            }
            sum.map(|s| (s / (n * n) as f64) as f32)
        };
        (0..height).into_par_iter().flat_map_iter(|y| (0..width).map(move |x| pixel(x, y))).collect()
    })
}

/// Radiance of the probe pixel seen along `d`. On an angular map a direction near
/// +Z falls on the rim, where the pixel containing it may have its centre outside
/// the circle (and carry no light, or text): pull it inwards by a pixel's
/// half-diagonal so that it reads the nearest pixel inside.
fn lookup(probe: &Probe, d: DVec3) -> [f32; 3] {
    let (w, h) = (probe.width, probe.height);
    let (x, y) = match probe.layout {
        Layout::LatLong => probe.layout.pixel_of(d, w, h),
        Layout::Angular => {
            let (px, py) = probe.layout.position_of(d, w, h);
            let (cx, cy) = (0.5 * w as f64, 0.5 * h as f64);
            let (dx, dy) = (px - cx, py - cy);
            let limit = (cx.min(cy) - std::f64::consts::FRAC_1_SQRT_2).max(0.0);
            let r = dx.hypot(dy);
            let k = if r > limit { limit / r } else { 1.0 };
            let clamp = |v: f64, n: usize| (v.floor().max(0.0) as usize).min(n - 1);
            (clamp(cx + dx * k, w), clamp(cy + dy * k, h))
        }
    };
    probe.pixel(x, y)
}

fn box_filter(probe: &Probe, width: usize, height: usize) -> Vec<[f32; 3]> {
    // Source index range [lo, hi) of output index `i` along an axis of `n` -> `m` pixels.
    let span = |i: usize, n: usize, m: usize| {
        let s = n as f64 / m as f64;
        let lo = (i as f64 * s).round() as usize;
        let hi = (((i + 1) as f64 * s).round() as usize).min(n);
        if hi > lo {
            (lo, hi)
        } else {
            let c = (((i as f64 + 0.5) * s) as usize).min(n - 1);
            (c, c + 1)
        }
    };
    let cols: Vec<(usize, usize)> = (0..width).map(|x| span(x, probe.width, width)).collect();
    let mut out = Vec::with_capacity(width * height);
    for y in 0..height {
        let (y0, y1) = span(y, probe.height, height);
        for &(x0, x1) in &cols {
            let mut sum = [0f64; 3];
            for sy in y0..y1 {
                for p in &probe.pixels[sy * probe.width + x0..sy * probe.width + x1] {
                    (0..3).for_each(|c| sum[c] += p[c] as f64);
                }
            }
            let count = ((y1 - y0) * (x1 - x0)) as f64;
            out.push(sum.map(|s| (s / count) as f32));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn probe(width: usize, height: usize, layout: Layout) -> Probe {
        let pixels = (0..width * height).map(|i| [i as f32, 1.0, 0.0]).collect();
        Probe { width, height, layout, pixels }
    }

    /// The tabulated lat-long directions are `Layout::direction_at`'s, bit for bit:
    /// an angular map resampled to lat-long equals the lookups done one by one.
    #[test]
    fn latlong_tables_give_the_layouts_directions() {
        let p = probe(33, 33, Layout::Angular);
        let (w, h) = (64, 32);
        let img = resample(&p, Layout::LatLong, w, h);
        let n = SUPERSAMPLES;
        for y in 0..h {
            for x in 0..w {
                let mut sum = [0f64; 3];
                for j in 0..n {
                    for i in 0..n {
                        let px = x as f64 + (i as f64 + 0.5) / n as f64;
                        let py = y as f64 + (j as f64 + 0.5) / n as f64;
                        let l = lookup(&p, Layout::LatLong.direction_at(px, py, w, h).unwrap());
                        (0..3).for_each(|c| sum[c] += l[c] as f64);
                    }
                }
                assert_eq!(img.data[y * w + x], sum.map(|s| (s / (n * n) as f64) as f32), "({x}, {y})");
            }
        }
    }

    #[test]
    fn box_filter_averages_and_keeps_the_mean() {
        let p = probe(8, 4, Layout::LatLong);
        let img = resample(&p, Layout::LatLong, 4, 2);
        assert_eq!(img.data.len(), 8);
        // Output (0, 0) covers source x 0..2, y 0..2: indices 0, 1, 8, 9.
        assert_eq!(img.data[0], [4.5, 1.0, 0.0]);
        let mean = |v: &[[f32; 3]]| v.iter().map(|p| p[0] as f64).sum::<f64>() / v.len() as f64;
        assert!((mean(&img.data) - mean(&p.pixels)).abs() < 1e-9);
    }

    #[test]
    fn enlarging_repeats_pixels() {
        let p = probe(4, 2, Layout::LatLong);
        let img = resample(&p, Layout::LatLong, 8, 4);
        assert_eq!(img.data[0], p.pixels[0]);
        assert_eq!(img.data[1], p.pixels[0]);
        assert_eq!(img.data[2], p.pixels[1]);
    }

    #[test]
    fn an_angular_probe_seen_in_latlong_is_looked_up_by_direction() {
        // A uniform angular probe looks uniform from every direction.
        let p = Probe { width: 16, height: 16, layout: Layout::Angular, pixels: vec![[2.0, 1.0, 0.5]; 256] };
        let img = resample(&p, Layout::LatLong, 16, 8);
        assert!(img.data.iter().all(|&q| q == [2.0, 1.0, 0.5]));
    }
}
