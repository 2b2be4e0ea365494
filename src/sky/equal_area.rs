//! pbrt-v4's square equal-area (octahedral) environment map, and an exact-energy
//! resampler that writes one from any probe.
//!
//! The mapping is Clarberg's "Fast Equal-Area Mapping of the (Hemi)Sphere" as pbrt-v4
//! uses it (`EqualAreaSquareToSphere` / `EqualAreaSphereToSquare` in `util/math`),
//! with an `atan` as exact as the library's ([`atan_unit`]) in place of pbrt's polynomial. Its local frame is pbrt's
//! lat-long frame, so a probe-frame direction `d` is mapped as
//! `(d.z, -d.x, d.y)` (CONVENTIONS sections 4 and 8); pixel `(i, j)` of an N x N map
//! (column `i`, row `j` = the `j`-th row of the file) covers
//! `[i/N, (i+1)/N) x [j/N, (j+1)/N)` of the unit square, and every pixel covers
//! exactly `4 pi / N^2` sr.

use crate::angles::sin_cos_offset;
use crate::picture::HdrImage;
use crate::probe::{Layout, PixelGeometry, Probe};
use glam::{DVec2, DVec3};
use rayon::prelude::*;
use std::f64::consts::{FRAC_PI_4, PI};
use std::sync::OnceLock;

/// `EqualAreaSquareToSphere`: a point of `[0, 1]^2` to a unit direction in the map's
/// local (pbrt) frame. `+z` is the square's centre, `-z` its four corners.
pub fn equal_area_square_to_sphere(p: DVec2) -> DVec3 {
    let (u, v) = (2.0 * p.x - 1.0, 2.0 * p.y - 1.0);
    let (up, vp) = (u.abs(), v.abs());
    // Signed distance from the diagonal |u| + |v| = 1: positive in the +z half.
    let sd = 1.0 - (up + vp);
    let r = 1.0 - sd.abs();
    let phi = if r == 0.0 { 1.0 } else { (vp - up) / r + 1.0 } * FRAC_PI_4;
    let z = (1.0 - r * r).copysign(sd);
    let s = r * (2.0 - r * r).max(0.0).sqrt();
    let (sp, cp) = phi.sin_cos();
    DVec3::new(cp.copysign(u) * s, sp.copysign(v) * s, z)
}

/// `EqualAreaSphereToSquare`: the inverse of [`equal_area_square_to_sphere`] for a
/// unit direction `d` in the map's local frame; the result lies in `[0, 1]^2`.
pub fn equal_area_sphere_to_square(d: DVec3) -> DVec2 {
    let (x, y, z) = (d.x.abs(), d.y.abs(), d.z.abs());
    let r = (1.0 - z).max(0.0).sqrt();
    let (a, b) = (x.max(y), x.min(y));
    let b = if a == 0.0 { 0.0 } else { b / a };
    // phi in [0, 1] over the first octant's 0..45 degrees, extended to 90.
    let mut phi = atan_unit(b) * 2.0 / PI;
    if x < y {
        phi = 1.0 - phi;
    }
    let mut v = phi * r;
    let mut u = r - v;
    if d.z < 0.0 {
        // The -z hemisphere folds out over the square's corners.
        std::mem::swap(&mut u, &mut v);
        u = 1.0 - u;
        v = 1.0 - v;
    }
    let (u, v) = (u.copysign(d.x), v.copysign(d.y));
    DVec2::new(0.5 * (u + 1.0), 0.5 * (v + 1.0))
}

/// Probe frame -> pbrt's lat-long frame, `(d.z, -d.x, d.y)` (CONVENTIONS section 4).
#[inline]
pub fn probe_to_pbrt(d: DVec3) -> DVec3 {
    DVec3::new(d.z, -d.x, d.y)
}

/// pbrt's lat-long frame -> probe frame, the inverse of [`probe_to_pbrt`].
#[inline]
pub fn pbrt_to_probe(p: DVec3) -> DVec3 {
    DVec3::new(-p.y, p.z, p.x)
}

/// An N x N equal-area map of linear radiance, row-major, row 0 first in the file.
#[derive(Clone, Debug)]
pub struct EqualAreaMap {
    pub size: usize,
    pub pixels: Vec<[f32; 3]>,
}

impl EqualAreaMap {
    /// Solid angle of every pixel, `4 pi / N^2`.
    pub fn pixel_solid_angle(&self) -> f64 {
        4.0 * PI / (self.size * self.size) as f64
    }

    /// The pixel `(column, row)` that probe-frame direction `d` falls in.
    pub fn pixel_of(&self, d: DVec3) -> (usize, usize) {
        cell_of(d, self.size)
    }

    /// Probe-frame direction of pixel `(i, j)`'s centre.
    pub fn direction(&self, i: usize, j: usize) -> DVec3 {
        let n = self.size as f64;
        let p = DVec2::new((i as f64 + 0.5) / n, (j as f64 + 0.5) / n);
        pbrt_to_probe(equal_area_square_to_sphere(p))
    }

    /// `sum L dw` per channel (f64).
    pub fn power(&self) -> [f64; 3] {
        let dw = self.pixel_solid_angle();
        let mut t = [0.0; 3];
        for p in &self.pixels {
            (0..3).for_each(|c| t[c] += p[c] as f64 * dw);
        }
        t
    }

    /// The map as an [`HdrImage`] (its pixels moved, not copied), e.g. to write it
    /// with [`HdrImage::stage_exr`].
    pub fn into_image(self) -> HdrImage {
        HdrImage { width: self.size, height: self.size, data: self.pixels }
    }
}

/// The cell of an `n x n` equal-area map that probe-frame direction `d` falls in.
fn cell_of(d: DVec3, n: usize) -> (usize, usize) {
    let p = equal_area_sphere_to_square(probe_to_pbrt(d));
    // `as usize` truncates, which is the floor for v >= 0 and saturates below (NaN
    // gives 0): no call to the library's floor (x86-64's baseline has no rounding
    // instruction), which cost a tenth of the resampler.
    let clamp = |v: f64| ((v * n as f64) as usize).min(n - 1);
    (clamp(p.x), clamp(p.y))
}

/// The map size: the probe's width (a lat-long map's width, an angular map's
/// side). pbrt looks up the nearest pixel, so a direction is only as precise as a
/// cell: at this size a cell (`sqrt(4 pi) / N` across) is 0.7 of a lat-long pixel
/// at the equator, so the hot pixel of a lat-long map stays within half its pixel
/// (a 1024 x 512 map gives 1024 x 1024, twice its pixel count).
pub fn default_size(probe: &Probe) -> usize {
    probe.width.max(2)
}

/// Sub-pixels per axis for [`resample`]: enough that the largest source pixel's
/// sub-pixels cover at most an eighth of a map cell, so that a source pixel's
/// energy is spread over the cells it overlaps in proportion to the overlap (to
/// about a sub-pixel). A lat-long source at [`default_size`] gets 5 (its largest
/// pixels, at the equator, cover 3.1 cells); an angular map's centre pixels get 7.
/// At most 16.
pub fn default_supersampling(probe: &Probe, size: usize) -> usize {
    let cell = 4.0 * PI / (size * size) as f64;
    let (w, h) = (probe.width, probe.height);
    let largest = match probe.layout {
        Layout::LatLong => crate::probe::layout::latlong_row_solid_angle(h / 2, w, h),
        Layout::Angular => PI * PI * (2.0 / w as f64) * (2.0 / h as f64),
    };
    ((8.0 * largest / cell).sqrt().ceil() as usize).clamp(1, 16)
}

/// `probe` as an `size x size` equal-area map with exact energy.
///
/// Each source pixel is split into `k x k` sub-pixels, each carrying its exact share
/// of the pixel's `L dw` (lat-long: the exact band area of its sub-row; angular: the
/// pixel's midpoint `dw` shared in proportion to the layout's Jacobian at the
/// sub-pixel centres, so the shares add up to the probe's own `dw`). Each share goes
/// to the cell its centre's direction falls in, and each cell's sum is divided by
/// the cell's solid angle `4 pi / N^2`. The map's `sum L dw` is then the probe's,
/// to f32 rounding of the stored radiance (about 1e-7 relative).
pub fn resample(probe: &Probe, size: usize, k: usize) -> EqualAreaMap {
    let (n, k) = (size.max(1), k.max(1));
    let mut energy = vec![[0f64; 3]; n * n];
    let h = probe.height;
    // Once: an angular map's dw integrates over the pixel, too slow to redo per pixel.
    let geometry = PixelGeometry::new(probe);
    // The trigonometry of a band of rows runs in parallel, row by row; the sums then
    // take the rows' contributions in image order, so the map is the same bits on
    // any number of threads (and as one serial loop).
    for band in (0..h).step_by(RESAMPLE_BAND_ROWS) {
        let rows: Vec<Vec<(usize, [f64; 3])>> = (band..(band + RESAMPLE_BAND_ROWS).min(h))
            .into_par_iter()
            .map(|y| row_contributions(probe, &geometry, y, n, k))
            .collect();
        for (cell, add) in rows.into_iter().flatten() {
            let e = &mut energy[cell];
            (0..3).for_each(|c| e[c] += add[c]);
        }
    }
    let cell = 4.0 * PI / (n * n) as f64;
    let pixels = energy.iter().map(|e| e.map(|v| (v / cell) as f32)).collect();
    EqualAreaMap { size: n, pixels }
}

/// Rows whose sub-pixel contributions are computed at once by [`resample`].
const RESAMPLE_BAND_ROWS: usize = 8;

/// Row `y`'s contributions to an `n x n` map, in pixel order: for each pixel carrying
/// light, the cells its sub-points fall in (each once, in the order first met) and
/// the summed shares of its `L dw`. Merging a pixel's sub-points per cell keeps the
/// list a few entries per pixel rather than `k^2` (fewer fresh pages than the sums).
fn row_contributions(probe: &Probe, geometry: &PixelGeometry, y: usize, n: usize, k: usize) -> Vec<(usize, [f64; 3])> {
    let mut scratch = Scratch { points: Vec::with_capacity(k * k), rows: Vec::new(), cols: Vec::new() };
    let bands = if probe.layout == Layout::LatLong { latlong_band_shares(y, probe.height, k) } else { Vec::new() };
    let mut cells: Vec<(usize, f64)> = Vec::with_capacity(k * k);
    let mut out = Vec::with_capacity(4 * probe.width);
    for x in 0..probe.width {
        // dw and a direction for every pixel carrying light, rim slivers included
        // (whose centre, and maybe every sub-point, lies outside the circle).
        let Some((dw, centre)) = geometry.at(x, y) else { continue };
        let l = probe.pixel(x, y);
        if l == [0.0; 3] {
            continue;
        }
        sub_points(probe, x, y, k, centre, &bands, &mut scratch);
        cells.clear();
        for &(d, share) in &scratch.points {
            let cell = {
                let (i, j) = cell_of(d, n);
                j * n + i
            };
            match cells.iter_mut().find(|c| c.0 == cell) {
                Some(c) => c.1 += share,
                None => cells.push((cell, share)),
            }
        }
        out.extend(cells.iter().map(|&(cell, share)| (cell, [0, 1, 2].map(|c| l[c] as f64 * dw * share))));
    }
    out
}

/// A fixed pseudo-random offset in [0.1, 0.9) for sub-pixel `(i, j)` of pixel
/// `(x, y)` along one axis (`axis` 0 or 1): a hash, so the map is the same on every run.
fn jitter(x: usize, y: usize, i: usize, j: usize, axis: u64) -> f64 {
    let mut v = (x as u64) ^ ((y as u64) << 20) ^ ((i as u64) << 40) ^ ((j as u64) << 50) ^ (axis << 62);
    // SplitMix64's finaliser.
    v = (v ^ (v >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
    v = (v ^ (v >> 27)).wrapping_mul(0x94d049bb133111eb);
    v ^= v >> 31;
    0.1 + 0.8 * (v >> 11) as f64 / (1u64 << 53) as f64
}

/// What [`sub_points`] writes and works in, reused from pixel to pixel.
struct Scratch {
    /// The sub-points: direction and solid-angle fraction.
    points: Vec<(DVec3, f64)>,
    /// A lat-long pixel's `(sin, cos)` of theta at its sub-rows, and of phi at its sub-columns.
    rows: Vec<(f64, f64)>,
    cols: Vec<(f64, f64)>,
}

/// The fraction of a lat-long row's solid angle in each of its `k` sub-rows,
/// `(cos t0 - cos t1)` of the sub-row over the row's, each over `k` (one sub-point's
/// share): the same for every pixel of the row.
fn latlong_band_shares(y: usize, h: usize, k: usize) -> Vec<f64> {
    let inv_k = 1.0 / k as f64;
    let theta = |j: f64| PI / h as f64 * (y as f64 + j * inv_k);
    let row = theta(0.0).cos() - theta(k as f64).cos();
    (0..k)
        .map(|j| if row > 0.0 { (theta(j as f64).cos() - theta(j as f64 + 1.0).cos()) / row } else { inv_k } * inv_k)
        .collect()
}

/// Where sub-point `(i, j)` of pixel `(x, y)` sits, as offsets in pixels from the
/// pixel's corner, `[0, 1)` on each axis: in its sub-pixel, at a fixed pseudo-random
/// place (stratified jitter). A lat-long pixel's sub-points share their sub-row's and
/// their sub-column's offsets, a jittered tensor grid whose k polar and k azimuthal
/// angles each take one sine and cosine (not k^2); an angular pixel's each have
/// their own.
fn sub_offset(layout: Layout, x: usize, y: usize, i: usize, j: usize, k: usize) -> (f64, f64) {
    let (ji, jj) = match layout {
        Layout::LatLong => (jitter(x, y, i, 0, 0), jitter(x, y, 0, j, 1)),
        Layout::Angular => (jitter(x, y, i, j, 0), jitter(x, y, i, j, 1)),
    };
    ((i as f64 + ji) / k as f64, (j as f64 + jj) / k as f64)
}

/// Directions and solid-angle fractions (summing to 1) of the `k x k` sub-pixels of
/// pixel `(x, y)`, whose direction is `centre`, into `scratch.points`; `bands` is
/// [`latlong_band_shares`] of the pixel's row (a lat-long probe's). Each sub-pixel's
/// point sits where [`sub_offset`] puts it: on a regular grid the counts of points
/// per map cell beat against the cell grid into a visible moire; jittered, they are
/// noise. The shares are the sub-pixels' own, wherever their point sits.
///
/// The trigonometry is done once per pixel: a sub-point's angles differ from the
/// pixel's by less than a pixel, so their sines and cosines come from the pixel's by
/// the sum formulas ([`crate::angles`]), to within a few ulp of the library's.
fn sub_points(probe: &Probe, x: usize, y: usize, k: usize, centre: DVec3, bands: &[f64], scratch: &mut Scratch) {
    let out = &mut scratch.points;
    out.clear();
    let (w, h) = (probe.width, probe.height);
    let at = |i: usize, j: usize| sub_offset(probe.layout, x, y, i, j, k);
    match probe.layout {
        Layout::LatLong => {
            // theta = pi (y + a) / h and phi = 2 pi ((x + b) / w - 1/2) (Layout::direction_at),
            // from the pixel's corner angles.
            let (theta_step, phi_step) = (PI / h as f64, 2.0 * PI / w as f64);
            let corner_t = (y as f64 * theta_step).sin_cos();
            let corner_p = (x as f64 * phi_step - PI).sin_cos();
            scratch.rows.clear();
            scratch.rows.extend((0..k).map(|j| sin_cos_offset(corner_t, theta_step * at(0, j).1)));
            scratch.cols.clear();
            scratch.cols.extend((0..k).map(|i| sin_cos_offset(corner_p, phi_step * at(i, 0).0)));
            for (st, share) in scratch.rows.iter().zip(bands) {
                for sp in &scratch.cols {
                    out.push((crate::probe::layout::latlong_direction_from(*st, *sp), *share));
                }
            }
        }
        Layout::Angular => {
            use crate::probe::layout::{angular_ab, angular_direction_from, angular_jacobian_from};
            // alpha = pi r from -Z; the sub-points' alpha from the pixel centre's.
            let (ac, bc) = angular_ab(x as f64 + 0.5, y as f64 + 0.5, w, h);
            let rc = (ac * ac + bc * bc).sqrt();
            let base = (PI * rc).sin_cos();
            for j in 0..k {
                for i in 0..k {
                    let (dx, dy) = at(i, j);
                    let (a, b) = angular_ab(x as f64 + dx, y as f64 + dy, w, h);
                    let r = (a * a + b * b).sqrt();
                    if r > 1.0 {
                        // Outside the circle: no share (the layout's Jacobian is 0 there).
                        continue;
                    }
                    let alpha = sin_cos_offset(base, PI * (r - rc));
                    out.push((angular_direction_from(a, b, r, alpha), angular_jacobian_from(r, alpha.0)));
                }
            }
            let total: f64 = out.iter().map(|s| s.1).sum();
            if total > 0.0 {
                out.iter_mut().for_each(|s| s.1 /= total);
            } else {
                // Every sub-point is outside: the whole L dw goes to the pixel's own
                // direction, so none is dropped.
                out.clear();
                out.push((centre, 1.0));
            }
        }
    }
}

/// `atan b` for `b` in `[0, 1]`, as exact as the library's and about 3x faster: the
/// sum formula `atan b = atan c + atan((b - c) / (1 + b c))` around the nearest `c` of
/// 65 tabulated points, whose remainder `|t| <= 1/128` takes four terms of the Taylor
/// series (the first left out, `t^9 / 9`, is under 2e-20).
#[inline]
fn atan_unit(b: f64) -> f64 {
    const STEPS: usize = 64;
    static TABLE: OnceLock<[f64; STEPS + 1]> = OnceLock::new();
    let table = TABLE.get_or_init(|| std::array::from_fn(|i| (i as f64 / STEPS as f64).atan()));
    // Round to nearest by truncation (b >= 0), not the library's round.
    let i = ((b * STEPS as f64 + 0.5) as usize).min(STEPS);
    let c = i as f64 / STEPS as f64;
    let t = (b - c) / (1.0 + b * c);
    let t2 = t * t;
    table[i] + t * (1.0 - t2 * (1.0 / 3.0 - t2 * (1.0 / 5.0 - t2 * (1.0 / 7.0))))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Square -> sphere -> square is the identity, over the whole square.
    #[test]
    fn square_sphere_square_round_trips() {
        let m = 101;
        for j in 0..m {
            for i in 0..m {
                let p = DVec2::new(i as f64 / (m - 1) as f64, j as f64 / (m - 1) as f64);
                let d = equal_area_square_to_sphere(p);
                assert!((d.length() - 1.0).abs() < 1e-12, "{p:?}");
                let q = equal_area_sphere_to_square(d);
                // The square's boundary folds onto itself (u = 0 and u = 1 meet at -z):
                // compare the directions there.
                let back = equal_area_square_to_sphere(q);
                assert!((back - d).length() < 1e-9, "{p:?} -> {d:?} -> {q:?}");
                if (0.0..1.0).contains(&p.x) && p.x > 0.0 && p.y > 0.0 && p.y < 1.0 {
                    assert!((q - p).length() < 1e-9, "{p:?} -> {q:?}");
                }
            }
        }
    }

    /// The centre is +z, the corners -z, the edge midpoints the equator.
    #[test]
    fn landmarks_are_pbrt_v4s() {
        let at = |x: f64, y: f64| equal_area_square_to_sphere(DVec2::new(x, y));
        assert!((at(0.5, 0.5) - DVec3::Z).length() < 1e-12);
        for (x, y) in [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)] {
            assert!((at(x, y) - DVec3::NEG_Z).length() < 1e-12);
        }
        assert!((at(1.0, 0.5) - DVec3::X).length() < 1e-12);
        assert!((at(0.5, 1.0) - DVec3::Y).length() < 1e-12);
        assert!((at(0.0, 0.5) - DVec3::NEG_X).length() < 1e-12);
    }

    /// Area preservation: the Jacobian |dd/dp| of the square -> sphere map is 4 pi
    /// everywhere (central differences away from the folds).
    #[test]
    fn jacobian_is_four_pi() {
        let h = 1e-6;
        let mut state = 12345u64;
        let mut rnd = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..2000 {
            let p = DVec2::new(0.001 + 0.998 * rnd(), 0.001 + 0.998 * rnd());
            let (u, v) = (2.0 * p.x - 1.0, 2.0 * p.y - 1.0);
            // Skip the creases (|u| + |v| = 1 and the axes), where the map is not smooth.
            if (u.abs() + v.abs() - 1.0).abs() < 1e-4 || u.abs() < 1e-4 || v.abs() < 1e-4 {
                continue;
            }
            let f = |q: DVec2| equal_area_square_to_sphere(q);
            let dx = (f(p + DVec2::X * h) - f(p - DVec2::X * h)) / (2.0 * h);
            let dy = (f(p + DVec2::Y * h) - f(p - DVec2::Y * h)) / (2.0 * h);
            let jac = dx.cross(dy).length();
            assert!((jac - 4.0 * PI).abs() < 1e-4 * 4.0 * PI, "{p:?}: {jac}");
        }
    }

    /// Every pixel of a small map receives the same share of uniformly spread
    /// directions (Monte Carlo over a Fibonacci lattice): each covers 4 pi / N^2.
    #[test]
    fn every_pixel_covers_the_same_solid_angle() {
        let n = 8;
        let count = 2_000_000;
        let mut hits = vec![0usize; n * n];
        for d in crate::frame::fibonacci_sphere(count) {
            let (i, j) = cell_of(d, n);
            hits[j * n + i] += 1;
        }
        let mean = count as f64 / (n * n) as f64;
        for (c, &h) in hits.iter().enumerate() {
            assert!((h as f64 - mean).abs() < 2e-3 * mean, "cell {c}: {h} against {mean}");
        }
    }

    /// The probe frame and pbrt's agree with CONVENTIONS section 4, and invert.
    #[test]
    fn frames_invert() {
        let d = DVec3::new(0.3, -0.5, 0.8).normalize();
        assert!((pbrt_to_probe(probe_to_pbrt(d)) - d).length() < 1e-15);
        // The probe's forward (-Z) is pbrt's -x: the square's left edge midpoint.
        let p = equal_area_sphere_to_square(probe_to_pbrt(DVec3::NEG_Z));
        assert!((p - DVec2::new(0.0, 0.5)).length() < 1e-12);
        // The probe's up (+Y) is pbrt's +z: the centre.
        let p = equal_area_sphere_to_square(probe_to_pbrt(DVec3::Y));
        assert!((p - DVec2::new(0.5, 0.5)).length() < 1e-12);
    }

    /// A pixel's direction lies in that pixel.
    #[test]
    fn direction_and_pixel_of_agree() {
        let map = EqualAreaMap { size: 64, pixels: vec![[0.0; 3]; 64 * 64] };
        for j in 0..64 {
            for i in 0..64 {
                assert_eq!(map.pixel_of(map.direction(i, j)), (i, j));
            }
        }
    }

    /// The resampler's atan agrees with the library's to a few ulp.
    #[test]
    fn fast_atan_matches_the_library() {
        let worst =
            (0..=200_000).map(|i| i as f64 / 200_000.0).map(|b| (atan_unit(b) - b.atan()).abs()).fold(0.0, f64::max);
        assert!(worst < 4e-16, "{worst}");
    }

    /// Each sub-point's direction is the layout's at its jittered position (the sum
    /// formulas change no direction by more than rounding), and the shares add up to 1.
    #[test]
    fn sub_points_lie_where_the_layout_puts_them() {
        for (layout, w, h) in [(Layout::LatLong, 64, 32), (Layout::Angular, 64, 64)] {
            let probe = Probe { width: w, height: h, layout, pixels: vec![[1.0; 3]; w * h] };
            for (x, y) in [(0, 0), (5, 31), (31, 10), (32, 32), (63, 20)] {
                let Some(centre) = layout.pixel_direction(x, y, w, h) else { continue };
                let k = 3;
                let mut scratch = Scratch { points: Vec::new(), rows: Vec::new(), cols: Vec::new() };
                sub_points(&probe, x, y, k, centre, &latlong_band_shares(y, h, k), &mut scratch);
                let want: Vec<DVec3> = (0..k)
                    .flat_map(|j| (0..k).map(move |i| (i, j)))
                    .filter_map(|(i, j)| {
                        let (dx, dy) = sub_offset(layout, x, y, i, j, k);
                        layout.direction_at(x as f64 + dx, y as f64 + dy, w, h)
                    })
                    .collect();
                let got = &scratch.points;
                assert_eq!(got.len(), want.len(), "{layout:?} ({x},{y})");
                for (got, want) in got.iter().zip(&want) {
                    assert!((got.0 - *want).length() < 1e-14, "{layout:?} ({x},{y}): {:?} against {want:?}", got.0);
                }
                let total: f64 = got.iter().map(|s| s.1).sum();
                assert!((total - 1.0).abs() < 1e-12, "{layout:?} ({x},{y}): shares sum to {total}");
            }
        }
    }

    /// The offsets stay inside their sub-pixels, and a lat-long pixel's form a tensor
    /// grid (one offset per sub-row and per sub-column).
    #[test]
    fn sub_offsets_are_stratified() {
        let k = 4;
        for (x, y) in [(0, 0), (7, 3), (1000, 500)] {
            for j in 0..k {
                for i in 0..k {
                    for layout in [Layout::LatLong, Layout::Angular] {
                        let (dx, dy) = sub_offset(layout, x, y, i, j, k);
                        assert!(dx >= i as f64 / k as f64 && dx < (i + 1) as f64 / k as f64);
                        assert!(dy >= j as f64 / k as f64 && dy < (j + 1) as f64 / k as f64);
                    }
                    let (dx, dy) = sub_offset(Layout::LatLong, x, y, i, j, k);
                    assert_eq!(dx, sub_offset(Layout::LatLong, x, y, i, 0, k).0);
                    assert_eq!(dy, sub_offset(Layout::LatLong, x, y, 0, j, k).1);
                }
            }
        }
    }

    /// Every pixel carrying light keeps its L dw, rim slivers of an angular map
    /// included (whose jittered sub-points may all fall outside the circle).
    #[test]
    fn angular_energy_is_exact_at_the_rim() {
        for (n, k) in [(16, 1), (16, 2), (33, 3), (64, 2)] {
            let pixels = (0..n * n).map(|i| [1.0 + (i % 7) as f32, 2.0, 0.5]).collect();
            let probe = Probe { width: n, height: n, layout: Layout::Angular, pixels };
            let geometry = PixelGeometry::new(&probe);
            let mut want = [0f64; 3];
            for y in 0..n {
                for x in 0..n {
                    if let Some((dw, _)) = geometry.at(x, y) {
                        let l = probe.pixel(x, y);
                        (0..3).for_each(|c| want[c] += l[c] as f64 * dw);
                    }
                }
            }
            let got = resample(&probe, 16, k).power();
            for c in 0..3 {
                assert!((got[c] - want[c]).abs() < 1e-6 * want[c], "n {n} k {k}: {got:?} against {want:?}");
            }
        }
    }

    /// The map written as EXR reads back bit for bit through probecut's own reader;
    /// a non-finite pixel or a wrong size is refused, naming the pixel.
    #[test]
    fn writes_through_hdr_image() {
        let n = 19;
        let pixels: Vec<[f32; 3]> =
            (0..n * n).map(|i| [i as f32 * 0.25, 1e6 + i as f32, 1e-30 * (i + 1) as f32]).collect();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sky.exr");
        EqualAreaMap { size: n, pixels: pixels.clone() }.into_image().stage_exr(&path).unwrap().commit().unwrap();
        let back = crate::probe::read::read_image(&path).unwrap();
        assert_eq!((back.width, back.height), (n, n));
        assert_eq!(back.pixels, pixels);

        let mut bad = EqualAreaMap { size: 2, pixels: vec![[0.0; 3]; 4] }.into_image();
        bad.data[3][1] = f32::NAN;
        let Err(e) = bad.stage_exr(&dir.path().join("nan.exr")) else { panic!("a NaN was written") };
        assert!(e.to_string().contains("pixel (1, 1)"), "{e}");
        bad.data.pop();
        assert!(bad.stage_exr(&dir.path().join("short.exr")).is_err());
        assert!(HdrImage::new(0, 0).stage_exr(&dir.path().join("empty.exr")).is_err());
        assert!(!dir.path().join("nan.exr").exists());
    }
}
