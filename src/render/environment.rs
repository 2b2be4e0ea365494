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
use crate::probe::{PixelGeometry, Probe, pixel_luminance};
use glam::DVec3;

pub struct EnvironmentLight<'a> {
    probe: &'a Probe,
    distribution: PiecewiseConstant2D,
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
    pub fn new(probe: &'a Probe) -> Self {
        let geometry = PixelGeometry::new(probe);
        let (w, h) = (probe.width, probe.height);
        // Row by row: the whole map's luminance x solid angle in f64 would be a second
        // full-resolution image beside the distribution's rows (issue 10, item 9).
        let row = |y: usize| -> Vec<f64> {
            (0..w).map(|x| geometry.at(x, y).map_or(0.0, |(dw, _)| pixel_luminance(probe.pixel(x, y)) * dw)).collect()
        };
        EnvironmentLight { probe, distribution: PiecewiseConstant2D::from_rows(h, row) }
    }

    /// Radiance arriving from direction `wi` (the nearest pixel, as
    /// [`Probe::radiance_towards`]) and the density over solid angle with which
    /// [`EnvironmentLight::sample_li`] picks `wi`, from one pixel lookup: a BSDF
    /// sample needs both.
    #[inline]
    pub fn radiance_and_pdf(&self, wi: DVec3) -> ([f64; 3], f64) {
        let (w, h) = (self.probe.width, self.probe.height);
        let layout = self.probe.layout;
        let (ix, iy) = layout.pixel_of(wi, w, h);
        let pdf_cell = self.distribution.pdf_cell(ix, iy);
        // func = luminance x solid angle is 0 exactly where the pixel carries no
        // light (all channels 0, or outside an angular map's circle).
        if pdf_cell <= 0.0 {
            return ([0.0; 3], 0.0);
        }
        let (px, py) = layout.position_of(wi, w, h);
        let p = self.probe.pixel(ix, iy);
        ([p[0] as f64, p[1] as f64, p[2] as f64], self.pdf_at(pdf_cell, px, py).unwrap_or(0.0))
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
        let wi = self.probe.layout.direction_at(px, py, w, h)?;
        let pdf = self.pdf_at(pdf_uv, px, py)?;
        let p = self.probe.pixel(ix, iy);
        Some(LightSample { wi, radiance: [p[0] as f64, p[1] as f64, p[2] as f64], pdf })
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
        let jacobian = self.probe.layout.jacobian_at(px, py, w, h);
        (jacobian > 0.0 && pdf_uv > 0.0).then(|| pdf_uv / (w * h) as f64 / jacobian)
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
        // E[L / pdf] over light samples is the map's sum L dw (CONVENTIONS section 3).
        for (layout, w, h) in [(Layout::LatLong, 32, 16), (Layout::Angular, 32, 32)] {
            let probe = gradient_probe(layout, w, h);
            let env = EnvironmentLight::new(&probe);
            let power = crate::partition::EnergyGrid::new(&probe, crate::partition::Domain::Sphere).domain_power();
            let mut rng = Pcg32::new(3, 4);
            let n = 200_000;
            let mut est = [0.0; 3];
            for _ in 0..n {
                let Some(s) = env.sample_li(rng.uniform2()) else { continue };
                let pdf = env.pdf(s.wi);
                assert!((pdf - s.pdf).abs() <= 1e-6 * s.pdf, "{layout:?}: {pdf} vs {}", s.pdf);
                for (e, l) in est.iter_mut().zip(s.radiance) {
                    *e += l / s.pdf / n as f64;
                }
            }
            for c in 0..3 {
                // Lat-long rows are exact; the angular midpoint solid angles are within ~1%.
                let tol = if layout == Layout::LatLong { 0.01 } else { 0.03 };
                assert!((est[c] / power[c] - 1.0).abs() < tol, "{layout:?} channel {c}: {} vs {}", est[c], power[c]);
            }
        }
    }
}
