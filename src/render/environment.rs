//! The probe as a light: radiance lookup, and importance sampling of directions
//! proportional to luminance x solid angle (pbrt-v3's `InfiniteAreaLight`, pbrt-v4's
//! `ImageInfiniteLight`, generalised to any [`Layout`](crate::probe::Layout) through its Jacobian).
//!
//! A piecewise-constant 2D density over the image picks a continuous image position
//! `(px, py)` (pixel units) with density `p_img = func(pixel) / sum(func)` per square
//! pixel; the direction seen there then has density over solid angle
//! `p_img / |d omega / d(px, py)|` ([`crate::probe::Layout::jacobian_at`]). This is exact for
//! lat-long and angular maps alike: no assumption about how rows map to angles.

use super::sampling::PiecewiseConstant2D;
use crate::angles::sin_cos_offset;
use crate::probe::latlong_cells::LatLongCells;
use crate::probe::layout::{latlong_direction_from, latlong_jacobian};
use crate::probe::{Layout, PixelGeometry, Probe, pixel_luminance};
use glam::DVec3;
use rayon::prelude::*;
use std::f64::consts::PI;

pub struct EnvironmentLight<'a> {
    probe: &'a Probe,
    distribution: PiecewiseConstant2D,
    /// Each pixel's density over the unit square (`pdf_cell`), which a BSDF sample's
    /// lookup needs beside the pixel's radiance.
    densities: Densities,
    /// A lat-long map's trigonometry once: `None` for an angular map.
    latlong: Option<LatLongTables>,
}

/// A lat-long map's `(sin, cos)` of the polar angle at every row's top edge and of
/// the azimuth at every column's left edge, and its cells by direction. A sample's
/// direction is then its pixel corner's turned by a fraction of a pixel
/// ([`crate::angles::sin_cos_offset`]), and a direction's pixel and `sin theta` come
/// without `acos` and `atan2` ([`LatLongCells`]): the library's trigonometry was a
/// third of a reference render's time.
struct LatLongTables {
    rows: Vec<(f64, f64)>,
    cols: Vec<(f64, f64)>,
    cells: LatLongCells,
}

impl LatLongTables {
    fn new(w: usize, h: usize) -> Self {
        LatLongTables {
            rows: (0..h).map(|y| (PI * y as f64 / h as f64).sin_cos()).collect(),
            cols: (0..w).map(|x| (2.0 * PI * x as f64 / w as f64 - PI).sin_cos()).collect(),
            cells: LatLongCells::new(w, h),
        }
    }
}

/// The smallest share of the map's `sum Y dw` that the compensated distribution
/// must hold to be used: less is rounding around a constant map's mean.
const COMPENSATED_MIN: f64 = 1e-6;

/// The map's `(sum Y dw, sum dw)` over the pixels that see a direction (an angular
/// map's circle): its luminance power and solid angle. Rows are summed in parallel
/// and then in order, so the sums are the same bits on any number of threads.
fn luminance_power(probe: &Probe, geometry: &PixelGeometry) -> (f64, f64) {
    let rows: Vec<(f64, f64)> = (0..probe.height)
        .into_par_iter()
        .map(|y| {
            let (mut power, mut solid_angle) = (0.0, 0.0);
            for x in 0..probe.width {
                if let Some((dw, _)) = geometry.at(x, y) {
                    power += pixel_luminance(probe.pixel(x, y)) * dw;
                    solid_angle += dw;
                }
            }
            (power, solid_angle)
        })
        .collect();
    rows.iter().fold((0.0, 0.0), |(p, s), &(rp, rs)| (p + rp, s + rs))
}

/// Density over solid angle from density `pdf_uv` over the unit square, where the
/// map's Jacobian (steradians per square pixel) is `jacobian`; `None` where either is 0.
#[inline]
fn solid_angle_pdf(pdf_uv: f64, jacobian: f64, w: usize, h: usize) -> Option<f64> {
    (jacobian > 0.0 && pdf_uv > 0.0).then(|| pdf_uv / (w * h) as f64 / jacobian)
}

/// Where a direction reads the map ([`EnvironmentLight::look_up`]): its texel and,
/// for a layout other than lat-long, its image position (for the density).
#[derive(Clone, Copy, Debug)]
pub struct MapLookup {
    pixel: (usize, usize),
    position: Option<(f64, f64)>,
}

/// Asks for the cache line holding `value` without waiting for it (a hint: no effect
/// on results, and none at all off x86-64).
#[inline]
fn prefetch<T>(value: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch never faults and changes no memory; the pointer comes from a
    // live reference.
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        _mm_prefetch::<_MM_HINT_T0>((value as *const T).cast::<i8>());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = value;
}

/// Where [`EnvironmentLight`] finds a pixel's density. (Read from a table apart from
/// the pixel, the two misses one after the other were 45% of a reference render's
/// time on quarry, whose sky is read at random; a 16-byte texel of both was a
/// second copy of the map.)
enum Densities {
    /// A lat-long map: made again from the pixel's radiance, which the lookup reads
    /// anyway, and its row's solid angle (`dw` of each row, the weights' `floor`), so
    /// that no table per pixel sits beside the map.
    FromRadiance { row_solid_angles: Vec<f64>, floor: f64 },
    /// An angular map: a table of them in f32 (4 bytes a pixel), because there the
    /// solid angle is a second table read at random (made again, the lookups were
    /// 5-10% slower).
    Table(Vec<f32>),
}

/// A pixel's sampling weight, `max(0, Y - floor) dw`: what the distribution is made
/// of, and what a lookup makes again for the pixel's density.
#[inline]
fn weight(pixel: [f32; 3], dw: f64, floor: f64) -> f64 {
    (pixel_luminance(pixel) - floor).max(0.0) * dw
}

/// A direction chosen by [`EnvironmentLight::sample_li`].
#[derive(Clone, Copy, Debug)]
pub struct LightSample {
    pub wi: DVec3,
    pub radiance: [f64; 3],
    /// Density over solid angle.
    pub pdf: f64,
}

impl<'a> EnvironmentLight<'a> {
    /// The light with pbrt-v4's compensated sampling distribution
    /// (`ImageInfiniteLight`'s `compensatedDistribution`, after Karlík et al., "MIS
    /// compensation", 2019): directions are drawn in proportion to
    /// `max(0, Y - Y_mean) dw`, the light above the map's mean radiance, because in
    /// MIS with the BSDF the BSDF's samples already cover the even part of the map
    /// well; light samples spent there only add noise. Where that leaves nothing (a
    /// constant map) it falls back to `Y dw`. Both estimates stay unbiased: every
    /// direction the light never picks is one the BSDF can.
    pub fn new(probe: &'a Probe) -> Self {
        let geometry = PixelGeometry::new(probe);
        let (power, solid_angle) = luminance_power(probe, &geometry);
        let mean = if solid_angle > 0.0 { power / solid_angle } else { 0.0 };
        let compensated = Self::with_floor(probe, &geometry, mean);
        // A map within rounding of constant leaves only rounding above its mean. The
        // plain distribution's integral is `sum Y dw / (w h)` (PiecewiseConstant2D
        // averages over its cells), so it is only built when it is used.
        let plain_integral = power / (probe.width * probe.height) as f64;
        if compensated.distribution.integral() > COMPENSATED_MIN * plain_integral {
            compensated
        } else {
            Self::with_floor(probe, &geometry, 0.0)
        }
    }

    /// Sampling in proportion to `max(0, Y - floor) dw` per pixel, row by row: the
    /// whole map's function in f64 would be a second full-resolution image beside the
    /// distribution's rows (issue 10, item 9).
    fn with_floor(probe: &'a Probe, geometry: &PixelGeometry, floor: f64) -> Self {
        let row = |y: usize| -> Vec<f64> {
            (0..probe.width).map(|x| weight(probe.pixel(x, y), geometry.solid_angle_at(x, y), floor)).collect()
        };
        let latlong = (probe.layout == Layout::LatLong).then(|| LatLongTables::new(probe.width, probe.height));
        let distribution = PiecewiseConstant2D::from_rows(probe.height, row);
        let densities = match probe.layout {
            Layout::LatLong => {
                let row_solid_angles = (0..probe.height).map(|y| geometry.latlong_row(y).2).collect();
                Densities::FromRadiance { row_solid_angles, floor }
            }
            Layout::Angular => {
                let mut table = crate::alloc::zeroed(0f32, probe.width * probe.height);
                // Each pixel's density from the row's weights made again: the
                // distribution keeps only the pixels it can pick.
                table.par_chunks_mut(probe.width.max(1)).enumerate().for_each(|(y, densities)| {
                    for (density, func) in densities.iter_mut().zip(row(y)) {
                        *density = distribution.pdf_of_weight(func) as f32;
                    }
                });
                Densities::Table(table)
            }
        };
        EnvironmentLight { probe, distribution, densities, latlong }
    }

    /// Radiance arriving from direction `wi` (the nearest pixel, as
    /// [`Probe::radiance_towards`]) and the density over solid angle with which
    /// [`EnvironmentLight::sample_li`] picks `wi`, from one pixel lookup: a BSDF
    /// sample needs both.
    #[inline]
    pub fn radiance_and_pdf(&self, wi: DVec3) -> ([f64; 3], f64) {
        self.radiance_and_pdf_at(wi, self.look_up(wi))
    }

    /// Where `wi` reads the map, with its texel already requested from memory: a BSDF
    /// sample's direction falls anywhere in the sky, so its texel is a cache miss
    /// (a quarter of a reference render's time on quarry, `perf annotate`). Asked for
    /// before the light sample's work, it arrives while that work is done.
    #[inline]
    pub fn look_up(&self, wi: DVec3) -> MapLookup {
        let (w, h) = (self.probe.width, self.probe.height);
        let lookup = match &self.latlong {
            Some(t) => MapLookup { pixel: t.cells.cell(wi), position: None },
            None => {
                // One position for the pixel and the density (its acos and atan2 once).
                let (px, py) = self.probe.layout.position_of(wi, w, h);
                MapLookup { pixel: self.probe.layout.pixel_at(px, py, w, h), position: Some((px, py)) }
            }
        };
        let (ix, iy) = lookup.pixel;
        prefetch(&self.probe.pixels[iy * w + ix]);
        if let Densities::Table(table) = &self.densities {
            prefetch(&table[iy * w + ix]);
        }
        lookup
    }

    /// [`EnvironmentLight::radiance_and_pdf`] for `wi` where `lookup` is `look_up(wi)`.
    #[inline]
    pub fn radiance_and_pdf_at(&self, wi: DVec3, lookup: MapLookup) -> ([f64; 3], f64) {
        let (w, h) = (self.probe.width, self.probe.height);
        let (radiance, pdf_cell) = self.texel(lookup.pixel);
        match lookup.position {
            // sin theta of a unit direction gives the lat-long Jacobian.
            None => {
                let sin_theta = (wi.x * wi.x + wi.z * wi.z).sqrt();
                (radiance, solid_angle_pdf(pdf_cell, latlong_jacobian(sin_theta, w, h), w, h).unwrap_or(0.0))
            }
            // The compensated distribution never picks pixels at or below the mean: they
            // still shine, with density 0 (the BSDF's samples carry them).
            Some(_) if pdf_cell <= 0.0 => (radiance, 0.0),
            Some((px, py)) => (radiance, self.pdf_at(pdf_cell, px, py).unwrap_or(0.0)),
        }
    }

    /// Pixel `(x, y)`'s radiance and density over the unit square, in f64. The
    /// density is the f64 one rounded to f32 (relative 6e-8), as a table of them in f32
    /// held it: the light sample's weight, from the exact density, and the BSDF
    /// sample's then sum to 1 within that, far below any render's noise.
    #[inline]
    fn texel(&self, (x, y): (usize, usize)) -> ([f64; 3], f64) {
        let p = self.probe.pixel(x, y);
        let density = match &self.densities {
            Densities::FromRadiance { row_solid_angles, floor } => {
                self.distribution.pdf_of_weight(weight(p, row_solid_angles[y], *floor)) as f32
            }
            Densities::Table(table) => table[y * self.probe.width + x],
        };
        (p.map(f64::from), density as f64)
    }

    /// pbrt's `Sample_Li`: a direction with density over solid angle, or `None` when
    /// the map holds no light or the position falls outside an angular map's circle.
    #[inline]
    pub fn sample_li(&self, u: [f64; 2]) -> Option<LightSample> {
        if self.distribution.integral() <= 0.0 {
            return None;
        }
        let (uv, pdf_uv, (ix, iy)) = self.distribution.sample(u);
        let (w, h) = (self.probe.width, self.probe.height);
        let (px, py) = (uv[0] * w as f64, uv[1] * h as f64);
        let (wi, pdf) = match &self.latlong {
            Some(t) => {
                // theta = pi py / h and phi = 2 pi px / w - pi (Layout::direction_at),
                // from the sampled pixel's corner.
                let st = sin_cos_offset(t.rows[iy], PI / h as f64 * (py - iy as f64));
                let sp = sin_cos_offset(t.cols[ix], 2.0 * PI / w as f64 * (px - ix as f64));
                (latlong_direction_from(st, sp), solid_angle_pdf(pdf_uv, latlong_jacobian(st.0, w, h), w, h)?)
            }
            None => (self.probe.layout.direction_at(px, py, w, h)?, self.pdf_at(pdf_uv, px, py)?),
        };
        Some(LightSample { wi, radiance: self.probe.pixel(ix, iy).map(f64::from), pdf })
    }

    /// Density over solid angle with which [`EnvironmentLight::sample_li`] picks `wi`.
    #[inline]
    pub fn pdf(&self, wi: DVec3) -> f64 {
        self.radiance_and_pdf(wi).1
    }

    /// `p_uv` is a density over the unit square; over square pixels it is `p_uv / (w h)`.
    #[inline]
    fn pdf_at(&self, pdf_uv: f64, px: f64, py: f64) -> Option<f64> {
        let (w, h) = (self.probe.width, self.probe.height);
        solid_angle_pdf(pdf_uv, self.probe.layout.jacobian_at(px, py, w, h), w, h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::probe::Layout;
    use crate::render::sampling::Pcg32;

    fn gradient_probe(layout: Layout, w: usize, h: usize) -> Probe {
        let pixels = (0..w * h).map(|i| [1.0 + (i % w) as f32, 0.5, 2.0 + (i / w) as f32 * 0.1]).collect();
        Probe { width: w, height: h, layout, pixels }
    }

    /// A lat-long map's densities, made again from the radiance at each lookup, are
    /// the bits a table of them would hold (the angular maps' way), with and without
    /// the compensating floor.
    #[test]
    fn densities_made_again_are_the_tables() {
        let probe = gradient_probe(Layout::LatLong, 48, 24);
        let geometry = PixelGeometry::new(&probe);
        for floor in [0.0, 2.5] {
            let light = EnvironmentLight::with_floor(&probe, &geometry, floor);
            assert!(matches!(light.densities, Densities::FromRadiance { .. }));
            for y in 0..probe.height {
                for x in 0..probe.width {
                    let func = weight(probe.pixel(x, y), geometry.solid_angle_at(x, y), floor);
                    let table = light.distribution.pdf_of_weight(func) as f32;
                    assert_eq!(light.texel((x, y)).1.to_bits(), (table as f64).to_bits(), "({x}, {y}) floor {floor}");
                }
            }
        }
    }

    #[test]
    fn radiance_is_the_nearest_pixel_like_the_background() {
        for (layout, w, h) in [(Layout::LatLong, 32, 16), (Layout::Angular, 32, 32)] {
            let probe = gradient_probe(layout, w, h);
            let env = EnvironmentLight::new(&probe);
            let mut rng = Pcg32::new(5, 6);
            for _ in 0..2000 {
                let u = rng.uniform2();
                let z = 1.0 - 2.0 * u[0];
                let r = (1.0 - z * z).sqrt();
                let (s, c) = (2.0 * std::f64::consts::PI * u[1]).sin_cos();
                let d = DVec3::new(r * c, r * s, z);
                let expect = probe.radiance_towards(d).map(|v| v as f64);
                assert_eq!(env.radiance_and_pdf(d).0, expect, "{layout:?} {d}");
            }
        }
    }

    #[test]
    fn sampled_pdf_matches_pdf_of_direction_and_estimates_power() {
        // E[f / pdf] over light samples is sum f dw wherever the light samples
        // (CONVENTIONS section 3): L itself for the plain distribution, the light
        // above the mean, max(0, Y - mean), for the compensated one.
        for (layout, w, h) in [(Layout::LatLong, 32, 16), (Layout::Angular, 32, 32)] {
            let probe = gradient_probe(layout, w, h);
            let geometry = PixelGeometry::new(&probe);
            let (power_y, solid_angle) = luminance_power(&probe, &geometry);
            let mean = power_y / solid_angle;
            let above = |p: [f32; 3]| (pixel_luminance(p) - mean).max(0.0);
            let mut exact_above = 0.0;
            for y in 0..h {
                for x in 0..w {
                    exact_above += geometry.at(x, y).map_or(0.0, |(dw, _)| above(probe.pixel(x, y)) * dw);
                }
            }
            let power = crate::partition::EnergyGrid::new(&probe, crate::partition::Domain::Sphere).domain_power();
            let plain = EnvironmentLight::with_floor(&probe, &geometry, 0.0);
            let compensated = EnvironmentLight::new(&probe);
            let mut rng = Pcg32::new(3, 4);
            let n = 200_000;
            let (mut est, mut est_above) = ([0.0; 3], 0.0);
            for _ in 0..n {
                for (env, is_plain) in [(&plain, true), (&compensated, false)] {
                    let Some(s) = env.sample_li(rng.uniform2()) else { continue };
                    let pdf = env.pdf(s.wi);
                    assert!((pdf - s.pdf).abs() <= 1e-6 * s.pdf, "{layout:?}: {pdf} vs {}", s.pdf);
                    if is_plain {
                        for (e, l) in est.iter_mut().zip(s.radiance) {
                            *e += l / s.pdf / n as f64;
                        }
                    } else {
                        let p = s.radiance.map(|c| c as f32);
                        assert!(above(p) > 0.0, "the compensated light only picks pixels above the mean");
                        est_above += above(p) / s.pdf / n as f64;
                    }
                }
            }
            for c in 0..3 {
                assert!((est[c] / power[c] - 1.0).abs() < 0.01, "{layout:?} channel {c}: {} vs {}", est[c], power[c]);
            }
            assert!((est_above / exact_above - 1.0).abs() < 0.01, "{layout:?}: {est_above} vs {exact_above}");
        }
    }

    /// The lat-long tables give the generic path's directions, densities and pixels:
    /// `direction_at` and `jacobian_at` at the sampled position, `pixel_of` and
    /// `position_of` for a direction.
    #[test]
    fn latlong_tables_agree_with_the_layouts_trigonometry() {
        let (w, h) = (64, 32);
        let pixels = (0..w * h).map(|i| [(1 + i % 13) as f32, 1.0, (i % 5) as f32]).collect();
        let probe = Probe { width: w, height: h, layout: Layout::LatLong, pixels };
        let env = EnvironmentLight::new(&probe);
        let mut generic = EnvironmentLight::new(&probe);
        generic.latlong = None;
        let mut rng = Pcg32::new(5, 6);
        for _ in 0..20_000 {
            let u = rng.uniform2();
            let (a, b) = (env.sample_li(u).unwrap(), generic.sample_li(u).unwrap());
            assert!((a.wi - b.wi).length() < 1e-14, "{:?} vs {:?}", a.wi, b.wi);
            assert!((a.pdf - b.pdf).abs() <= 1e-12 * b.pdf, "{} vs {}", a.pdf, b.pdf);
            assert_eq!(a.radiance, b.radiance);
            let d = DVec3::new(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5).normalize();
            let ((ra, pa), (rb, pb)) = (env.radiance_and_pdf(d), generic.radiance_and_pdf(d));
            assert_eq!(ra, rb, "{d:?}");
            assert!((pa - pb).abs() <= 1e-12 * pb.max(1e-300), "{d:?}: {pa} vs {pb}");
        }
    }

    #[test]
    fn a_constant_map_falls_back_to_the_plain_distribution() {
        let probe = Probe { width: 16, height: 8, layout: Layout::LatLong, pixels: vec![[0.5; 3]; 128] };
        let env = EnvironmentLight::new(&probe);
        let geometry = PixelGeometry::new(&probe);
        let plain = EnvironmentLight::with_floor(&probe, &geometry, 0.0);
        assert!(env.distribution.integral() > 0.0);
        // What new() compares the compensated integral with, without building `plain`.
        let (power, _) = luminance_power(&probe, &geometry);
        let expected = power / (probe.width * probe.height) as f64;
        assert!((plain.distribution.integral() / expected - 1.0).abs() < 1e-12);
        for u in [[0.3, 0.7], [0.01, 0.99], [0.5, 0.5]] {
            let (a, b) = (env.sample_li(u).unwrap(), plain.sample_li(u).unwrap());
            assert_eq!((a.wi, a.pdf), (b.wi, b.pdf));
        }
    }
}
