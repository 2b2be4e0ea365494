//! A light probe: a linear-radiance RGB image plus the layout that maps it onto
//! the sphere. Reading files lives in [`read`]; the geometry in [`layout`].

pub mod angular_solid_angle;
pub mod latlong_cells;
pub mod layout;
pub mod read;

pub use layout::Layout;

use glam::DVec3;

// Luminance lives with the colour type; re-exported here where probes are read.
pub use crate::color::{LUMINANCE_WEIGHTS, luminance, pixel_luminance};

/// A decoded environment map in the probe frame.
#[derive(Clone, Debug)]
pub struct Probe {
    pub width: usize,
    pub height: usize,
    pub layout: Layout,
    /// Linear radiance, row-major, `y = 0` the top row.
    pub pixels: Vec<[f32; 3]>,
}

/// Negative channel values are taken for a lossy codec's ringing, and clamped to 0
/// without being asked, while their energy is at most this share of the positive
/// energy in every channel (see [`Probe::negative_energy_share`]).
///
/// Why 1e-4: DWA and other lossy EXR codecs leave small undershoots beside edges
/// (Blender's bundled DWAB worlds hold a few hundred near -0.002, about 1e-6 of
/// their energy), and clamping them changes the lights' total energy by at most
/// this share, under the 2^-11 = 4.9e-4 relative precision of the half floats
/// those files store. Negatives with more energy than that are not rounding
/// noise: a file made by subtraction, a wrong offset, a decoder bug. They are
/// refused unless `--sanitize`, as are NaN and Inf. A rule on single values (say,
/// below -k times the mean) would refuse ringing beside a bright sun, where the
/// undershoot scales with the sun, while its energy share stays tiny.
pub const NEGLIGIBLE_NEGATIVE_SHARE: f64 = 1e-4;

/// Counts of pixel values that are not finite non-negative radiance.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BadValues {
    pub nan: usize,
    pub inf: usize,
    pub negative: usize,
    /// The first offending pixel, in reading order.
    pub first: Option<(usize, usize)>,
}

/// What one pass over the pixel values found.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ValueScan {
    pub bad: BadValues,
    /// Pixels with a channel at 65504, the largest finite half float: the mark of a
    /// sun clipped when the map was stored as half.
    pub half_saturated: usize,
}

impl BadValues {
    pub fn total(&self) -> usize {
        self.nan + self.inf + self.negative
    }

    /// Every bad value is a (finite) negative one.
    pub fn only_negative(&self) -> bool {
        self.nan == 0 && self.inf == 0 && self.negative > 0
    }
}

impl Probe {
    /// Radiance of pixel `(x, y)`.
    #[inline]
    pub fn pixel(&self, x: usize, y: usize) -> [f32; 3] {
        self.pixels[y * self.width + x]
    }

    /// Direction of pixel `(x, y)`'s centre, `None` outside an angular map's circle.
    #[inline]
    pub fn direction(&self, x: usize, y: usize) -> Option<DVec3> {
        self.layout.pixel_direction(x, y, self.width, self.height)
    }

    /// Solid angle (sr) of pixel `(x, y)`, 0 where the pixel carries no light.
    #[inline]
    pub fn solid_angle(&self, x: usize, y: usize) -> f64 {
        self.layout.pixel_solid_angle(x, y, self.width, self.height)
    }

    /// Radiance seen looking along `d` (nearest pixel).
    pub fn radiance_towards(&self, d: DVec3) -> [f32; 3] {
        let (x, y) = self.layout.pixel_of(d, self.width, self.height);
        if self.layout.carries_light(x, y, self.width, self.height) { self.pixel(x, y) } else { [0.0; 3] }
    }

    /// NaN, Inf and negative channel values among the pixels that carry light.
    pub fn bad_values(&self) -> BadValues {
        self.scan_values().bad
    }

    /// One pass over the pixels that carry light (rows in parallel, merged in row
    /// order): the bad values and the half-float-saturated pixels.
    pub fn scan_values(&self) -> ValueScan {
        use rayon::prelude::*;
        let rows: Vec<ValueScan> = (0..self.height).into_par_iter().map(|y| self.scan_row(y)).collect();
        rows.into_iter().fold(ValueScan::default(), |mut acc, r| {
            acc.bad.nan += r.bad.nan;
            acc.bad.inf += r.bad.inf;
            acc.bad.negative += r.bad.negative;
            acc.bad.first = acc.bad.first.or(r.bad.first);
            acc.half_saturated += r.half_saturated;
            acc
        })
    }

    fn scan_row(&self, y: usize) -> ValueScan {
        let row = &self.pixels[y * self.width..(y + 1) * self.width];
        let valid = |x: usize| self.layout.carries_light(x, y, self.width, self.height);
        let mut scan = ValueScan::default();
        // Fast path, the common case: no value bad or at the half-float maximum.
        let (clean, saturated) = row_is_clean(row.as_flattened());
        if clean && !saturated {
            return scan;
        }
        for (x, p) in row.iter().enumerate() {
            if !valid(x) {
                continue;
            }
            scan.half_saturated += p.contains(&HALF_MAX) as usize;
            if clean {
                continue;
            }
            let mut any = false;
            for &v in p {
                if v.is_nan() {
                    scan.bad.nan += 1;
                } else if v.is_infinite() {
                    scan.bad.inf += 1;
                } else if v < 0.0 {
                    scan.bad.negative += 1;
                } else {
                    continue;
                }
                any = true;
            }
            if any && scan.bad.first.is_none() {
                scan.bad.first = Some((x, y));
            }
        }
        scan
    }

    /// Per channel, `sum |L| dw` over the negative values divided by `sum L dw`
    /// over the positive ones, among the pixels that carry light; the largest of
    /// the three (infinite if a channel has negatives and no positive energy, 0
    /// with no negatives). Assumes finite values. One pass, rows in parallel.
    pub fn negative_energy_share(&self) -> f64 {
        use rayon::prelude::*;
        let geometry = PixelGeometry::new(self);
        let sums = (0..self.height)
            .into_par_iter()
            .map(|y| {
                let mut s = [[0f64; 3]; 2]; // [negative, positive] per channel
                for x in 0..self.width {
                    let Some((dw, _)) = geometry.at(x, y) else { continue };
                    for (c, &v) in self.pixel(x, y).iter().enumerate() {
                        s[(v > 0.0) as usize][c] += (v as f64).abs() * dw;
                    }
                }
                s
            })
            .reduce(|| [[0.0; 3]; 2], |a, b| std::array::from_fn(|i| std::array::from_fn(|c| a[i][c] + b[i][c])));
        let share = |c: usize| if sums[0][c] == 0.0 { 0.0 } else { sums[0][c] / sums[1][c] };
        share(0).max(share(1)).max(share(2))
    }

    /// Replace every NaN, Inf or negative channel value with 0; returns what was replaced.
    pub fn sanitize(&mut self) -> BadValues {
        let bad = self.bad_values();
        self.clamp_bad_values();
        bad
    }

    /// Replace NaN, Inf and negative channel values with 0 without counting them
    /// first: for callers that already hold the counts from [`Probe::scan_values`].
    pub fn clamp_bad_values(&mut self) {
        for p in &mut self.pixels {
            for v in p.iter_mut() {
                if !v.is_finite() || *v < 0.0 {
                    *v = 0.0;
                }
            }
        }
    }
}

/// Per-pixel solid angle and direction, with the trigonometry tabulated (the hot
/// loops visit millions of pixels): per row and column for lat-long; for an
/// angular map, the exact solid angles ([`angular_solid_angle`]) and
/// `sin(pi r) / r, cos(pi r)` over one quadrant folded on its diagonal, and the
/// disc coordinates per column.
///
/// The angular table rests on exact symmetries: `r = sqrt(a^2 + b^2)` is the same
/// float for `(x, y)` and `(y, x)` (IEEE squares and sums are symmetric), and where
/// the column coordinates are mirror images (`|a(N-1-x)| = |a(x)|`, exact for even
/// N such as every power of two) so are the quadrants. The trigonometry then runs
/// for an eighth of the pixels; every other step is the direct formula's, so
/// [`PixelGeometry::at`] returns the same bits with or without the table. The
/// solid angles fold by the integer corners of the pixels, exact at every size.
#[derive(Clone, Debug)]
pub struct PixelGeometry {
    layout: Layout,
    width: usize,
    /// Lat-long: `(sin phi, cos phi)` per column.
    cols: Vec<(f64, f64)>,
    /// Lat-long: `(sin theta, cos theta, dw)` per row.
    rows: Vec<(f64, f64, f64)>,
    /// Angular: `(sin(pi r) / r, cos(pi r))` at folded `(i, j)` (`j * fold + i`), or
    /// empty where the map is not square with mirror-exact coordinates.
    trig: Vec<(f64, f64)>,
    fold: usize,
    /// Angular: the disc coordinate `2 (v + 0.5) / N - 1` of every column `v` (row
    /// `v`'s, `1 - t`, is `0 - ` it to the bit: `1 - t` rounds as `-(t - 1)`, and is
    /// `+0` where that is 0).
    coords: Vec<f64>,
    /// Angular: the solid angle of folded pixel `(i, j)` at `j * ceil(N / 2) + i`.
    solid: Vec<f64>,
}

impl PixelGeometry {
    pub fn new(probe: &Probe) -> Self {
        let (w, h) = (probe.width, probe.height);
        match probe.layout {
            Layout::LatLong => PixelGeometry::latlong(w, h),
            Layout::Angular => {
                assert_eq!(w, h, "angular maps are square (read::resolve_layout)");
                let ((trig, fold), solid) =
                    rayon::join(|| angular_trig_table(w, h), || angular_solid_angle::folded_table(w));
                PixelGeometry {
                    layout: Layout::Angular,
                    width: w,
                    cols: Vec::new(),
                    rows: Vec::new(),
                    trig,
                    fold,
                    coords: (0..w).map(|v| angular_coord(v, w)).collect(),
                    solid,
                }
            }
        }
    }

    /// The geometry of a `w x h` lat-long grid (a probe's, or the grid an angular
    /// probe is splatted onto).
    pub fn latlong(w: usize, h: usize) -> Self {
        let pi = std::f64::consts::PI;
        let cols = (0..w).map(|x| (2.0 * pi * ((x as f64 + 0.5) / w as f64 - 0.5)).sin_cos()).collect();
        let rows = (0..h)
            .map(|y| {
                let (s, c) = (pi * (y as f64 + 0.5) / h as f64).sin_cos();
                (s, c, layout::latlong_row_solid_angle(y, w, h))
            })
            .collect();
        PixelGeometry {
            layout: Layout::LatLong,
            width: w,
            cols,
            rows,
            trig: Vec::new(),
            fold: 0,
            coords: Vec::new(),
            solid: Vec::new(),
        }
    }

    /// Lat-long: `(sin phi, cos phi)` of every column.
    pub fn latlong_columns(&self) -> &[(f64, f64)] {
        &self.cols
    }

    /// Lat-long: `(sin theta, cos theta, dw)` of row `y`.
    #[inline]
    pub fn latlong_row(&self, y: usize) -> (f64, f64, f64) {
        self.rows[y]
    }

    /// The solid angle of pixel `(x, y)`, 0 where it carries no light: [`PixelGeometry::at`]'s
    /// first part, without the direction.
    #[inline(always)]
    pub fn solid_angle_at(&self, x: usize, y: usize) -> f64 {
        match self.layout {
            Layout::LatLong => self.rows[y].2,
            Layout::Angular => {
                let n = self.width;
                let folded = |v: usize| v.min(n - 1 - v);
                let dw = self.solid[folded(y) * n.div_ceil(2) + folded(x)];
                if dw > 0.0 { dw } else { 0.0 }
            }
        }
    }

    /// `(solid angle, direction)` of pixel `(x, y)`, or `None` if it carries no light.
    #[inline(always)]
    pub fn at(&self, x: usize, y: usize) -> Option<(f64, DVec3)> {
        match self.layout {
            Layout::LatLong => {
                let (sp, cp) = self.cols[x];
                let (st, ct, dw) = self.rows[y];
                Some((dw, DVec3::new(st * sp, ct, -st * cp)))
            }
            Layout::Angular => {
                // CONVENTIONS section 1: disc coordinates (a, b) at radius r, the
                // direction (a k, b k, -cos(pi r)) with k = sin(pi r) / r; the
                // coordinates and k from tables (no division), one square root.
                let dw = self.solid_angle_at(x, y);
                if dw <= 0.0 {
                    return None;
                }
                let n = self.width;
                let folded = |v: usize| v.min(n - 1 - v);
                // 0 - c, not -c: where t - 1 is 0, 1 - t is +0, not -0.
                let (a, b) = (self.coords[x], 0.0 - self.coords[y]);
                let r = (a * a + b * b).sqrt();
                if r > 1.0 {
                    // A pixel whose centre is past the circle but whose corner is on
                    // it: its sliver of the map lies at the rim, which looks at +Z.
                    return Some((dw, DVec3::Z));
                }
                if r == 0.0 {
                    // The centre pixel of an odd-sized map looks at -Z.
                    return Some((dw, DVec3::NEG_Z));
                }
                let (k, cos) =
                    if self.trig.is_empty() { angular_k_cos(r) } else { self.trig[folded(y) * self.fold + folded(x)] };
                Some((dw, DVec3::new(a * k, b * k, -cos)))
            }
        }
    }
}

/// Disc coordinate `2 (v + 0.5) / n - 1` of column `v` of an `n`-pixel angular map
/// (and, negated, of row `v`: CONVENTIONS section 1's `1 - 2 (y + 0.5) / n`).
fn angular_coord(v: usize, n: usize) -> f64 {
    2.0 * (v as f64 + 0.5) / n as f64 - 1.0
}

/// `(sin(pi r) / r, cos(pi r))` for a disc radius `0 < r <= 1`.
#[inline]
fn angular_k_cos(r: f64) -> (f64, f64) {
    let (sin, cos) = (std::f64::consts::PI * r).sin_cos();
    (sin / r, cos)
}

/// The folded `(sin(pi r) / r, cos(pi r))` table of an N x N angular map and its
/// side, or nothing where the symmetries do not hold exactly (see [`PixelGeometry`]).
fn angular_trig_table(w: usize, h: usize) -> (Vec<(f64, f64)>, usize) {
    use rayon::prelude::*;
    let n = w;
    let coord = |x: usize| angular_coord(x, n);
    if w != h || n < 2 || !(0..n).all(|x| coord(n - 1 - x).abs() == coord(x).abs()) {
        return (Vec::new(), 0);
    }
    let m = n.div_ceil(2);
    let mut table = vec![(0f64, 0f64); m * m];
    // Row j, columns i <= j computed (in parallel over rows); the rest mirrored after.
    table.par_chunks_mut(m).enumerate().for_each(|(j, row)| {
        let b = coord(j);
        for (i, slot) in row.iter_mut().enumerate().take(j + 1) {
            let a = coord(i);
            let r = (a * a + b * b).sqrt();
            if r > 0.0 && r <= 1.0 {
                *slot = angular_k_cos(r);
            }
        }
    });
    for j in 0..m {
        for i in j + 1..m {
            table[j * m + i] = table[i * m + j];
        }
    }
    (table, m)
}

/// The largest half float: a pixel holding it was probably clipped.
const HALF_MAX: f32 = 65504.0;

/// Whether every value of `values` is finite and non-negative (`-0.0` included,
/// as `v >= 0.0` has it), and whether any is the half-float maximum 65504. On the
/// bits, as integer compares: a finite non-negative f32 is below `+Inf`'s pattern
/// `0x7F80_0000`, and every other pattern but `-0.0`'s is NaN, infinite or
/// negative. The compiler vectorises this loop and not the float compares (which
/// took 25 ms on the 3000x1500 studio map on one core, this 4).
fn row_is_clean(values: &[f32]) -> (bool, bool) {
    const INFINITY: u32 = 0x7F80_0000;
    const NEGATIVE_ZERO: u32 = 0x8000_0000;
    let saturated = HALF_MAX.to_bits();
    let (mut bad, mut half) = (0u32, 0u32);
    for &v in values {
        let b = v.to_bits();
        bad |= ((b >= INFINITY) & (b != NEGATIVE_ZERO)) as u32;
        half |= (b == saturated) as u32;
    }
    (bad == 0, half != 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bit test agrees with the float one (`0 <= v < inf`, and `v == 65504`) on
    /// every pattern at and beside the edges, and on a sweep over all exponents.
    #[test]
    fn row_is_clean_is_the_float_test_on_the_bits() {
        let mut patterns: Vec<u32> = vec![0, 1, 0x7F7F_FFFF, 0x7F80_0000, 0x7F80_0001, 0x7FC0_0000, 0x7FFF_FFFF];
        patterns.extend([0x8000_0000, 0x8000_0001, 0xFF80_0000, 0xFFC0_0000, 0xFFFF_FFFF, 0xBF80_0000]);
        let half = HALF_MAX.to_bits();
        patterns.extend([half - 1, half, half + 1, half | 0x8000_0000]);
        patterns.extend((0..=0x1FFu32).map(|e| (e << 23) | 0x2A_AAAA));
        for &b in &patterns {
            let v = f32::from_bits(b);
            let expected = ((0.0..f32::INFINITY).contains(&v), v == HALF_MAX);
            assert_eq!(row_is_clean(&[1.0, v, 2.0]), expected, "{b:#010x} ({v})");
        }
        assert_eq!(row_is_clean(&[]), (true, false));
    }

    /// The angular tables give the direct formula's bits, on sizes with and without
    /// the trigonometry table: CONVENTIONS section 1 written out, a division for each
    /// coordinate and for `sin(pi r) / r`, `sin_cos` at every pixel.
    #[test]
    fn angular_table_is_the_direct_formula_bit_for_bit() {
        let formula = |x: usize, y: usize, n: usize, dw: f64| {
            let a = 2.0 * (x as f64 + 0.5) / n as f64 - 1.0;
            let b = 1.0 - 2.0 * (y as f64 + 0.5) / n as f64;
            let r = (a * a + b * b).sqrt();
            if r > 1.0 {
                return (dw, DVec3::Z);
            }
            if r == 0.0 {
                return (dw, DVec3::NEG_Z);
            }
            let (s, c) = (std::f64::consts::PI * r).sin_cos();
            let k = s / r;
            (dw, DVec3::new(a * k, b * k, -c))
        };
        for n in [1, 2, 3, 64, 65, 100, 256, 1023] {
            let probe = Probe { width: n, height: n, layout: Layout::Angular, pixels: vec![[1.0; 3]; n * n] };
            let tabled = PixelGeometry::new(&probe);
            let direct = PixelGeometry { trig: Vec::new(), fold: 0, ..tabled.clone() };
            if n.is_power_of_two() && n > 1 {
                assert!(!tabled.trig.is_empty(), "{n}: powers of two get the table");
            }
            let bits = |g: Option<(f64, DVec3)>| g.map(|(dw, d)| [dw, d.x, d.y, d.z].map(f64::to_bits));
            for y in 0..n {
                for x in 0..n {
                    let got = tabled.at(x, y);
                    assert_eq!(bits(got), bits(direct.at(x, y)), "n={n} ({x}, {y})");
                    assert_eq!(bits(got), bits(got.map(|(dw, _)| formula(x, y, n, dw))), "n={n} ({x}, {y})");
                }
            }
        }
    }

    /// The share weighs values by solid angle, channel by channel, and ignores
    /// pixels outside an angular map's circle.
    #[test]
    fn negative_energy_share_per_channel_and_weighted() {
        let mut p = Probe { width: 4, height: 2, layout: Layout::LatLong, pixels: vec![[1.0, 1.0, 0.0]; 8] };
        assert_eq!(p.negative_energy_share(), 0.0);
        p.pixels[0] = [-0.5, 1.0, 0.0];
        // Equal rows' solid angles: red has 7 positive pixels, one at -0.5; blue has no light.
        assert!((p.negative_energy_share() - 0.5 / 7.0).abs() < 1e-12);
        p.pixels[1][2] = -1e-9;
        assert_eq!(p.negative_energy_share(), f64::INFINITY);
        // An 8x8 map's corner pixel lies wholly outside the circle (a 4x4 map's corner
        // pixel overlaps it, and carries the light of its part inside).
        let mut a = Probe { width: 8, height: 8, layout: Layout::Angular, pixels: vec![[1.0; 3]; 64] };
        a.pixels[0] = [-100.0; 3];
        assert_eq!(a.negative_energy_share(), 0.0);
    }

    /// The tabulated geometry is the layout's own formulas, pixel for pixel (the
    /// solid angles to the rounding of their corner differences; pixels past the
    /// circle's edge with a corner on it look at the rim, +Z).
    #[test]
    fn pixel_geometry_matches_layout() {
        for (layout, w, h) in [(Layout::LatLong, 64, 32), (Layout::Angular, 33, 33), (Layout::Angular, 1, 1)] {
            let probe = Probe { width: w, height: h, layout, pixels: vec![[0.0; 3]; w * h] };
            let g = PixelGeometry::new(&probe);
            let mut total = 0.0;
            for y in 0..h {
                for x in 0..w {
                    let dw = probe.solid_angle(x, y);
                    match g.at(x, y) {
                        Some((gdw, d)) => {
                            assert!((gdw - dw).abs() <= 1e-12 * dw.max(1e-3), "{layout:?} ({x},{y})");
                            assert!((d - probe.direction(x, y).unwrap_or(DVec3::Z)).length() < 1e-12);
                            assert!(probe.layout.carries_light(x, y, w, h));
                            total += gdw;
                        }
                        None => assert_eq!(dw, 0.0),
                    }
                }
            }
            assert!((total - 4.0 * std::f64::consts::PI).abs() < 1e-12, "{layout:?} {w}x{h}: {total}");
        }
    }
}
