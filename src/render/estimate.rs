//! The two estimators of direct lighting at the first hit, and the pixel loop
//! they share. Camera rays that miss see the probe; there are no indirect bounces.
//!
//! - [`LightsEstimator`]: `sum_i f(wo, w_i) L_i max(0, n . w_i) V(w_i)` over the
//!   directional lights, one shadow ray each: deterministic.
//! - [`ProbeEstimator`]: the full map, by one light sample and one BSDF sample per
//!   sample, combined with the power heuristic (Veach 1997; pbrt's `EstimateDirect`
//!   in `shared/seed/`), on Owen-scrambled Sobol' points seeded per pixel (one 2D set
//!   for the light samples, one for the BSDF's), so that the image is the same bits
//!   whatever the number of threads.
//! - [`SourcesAndMapEstimator`]: compact sources as the lights estimator sums them,
//!   plus the residual sky as the probe estimator samples it (issue 11).

use super::Progress;
use super::environment::EnvironmentLight;
use super::geometry::ShadingFrame;
use super::noise;
use super::sampling::{OwenSobol2D, Pcg32, power_heuristic};
use super::scene::{Hit, Scene};
use crate::color::Rgb;
use crate::lights::Light;
use crate::picture::HdrImage;
use crate::probe::Probe;
use glam::DVec3;
use rayon::prelude::*;
use std::ops::Range;

/// What shading one camera hit returns: radiance, and for a sampled estimator the
/// sums of its samples up to each of its marks (for the noise estimate).
#[derive(Clone, Debug, Default)]
pub struct PixelValue {
    pub radiance: Rgb,
    /// For an estimator of samples `from..to` ([`Estimator::samples`]): the sum of
    /// samples `from..m` for each `m` of the marks it was given, in order.
    pub marks: Vec<Rgb>,
    pub shadow_rays: u64,
}

/// A direct-lighting estimator at a camera hit.
pub trait Estimator: Sync {
    /// `marks`: where a sampled estimator sums its samples, [`noise::marks`] of its
    /// [`Estimator::samples`] (made once a render by [`render`]); exact ones ignore it.
    fn shade(&self, scene: &Scene, hit: &Hit, wo: DVec3, pixel: u64, marks: &[u32]) -> PixelValue;

    /// For a sampled estimator, the samples of each pixel's sequence it shades
    /// (`0..spp`, or a later range that continues a render); `None` for an exact one.
    fn samples(&self) -> Option<Range<u32>> {
        None
    }
}

/// The mean of a render's samples `from..samples` at each pixel, `from` being the
/// first sample it rendered: for a render from sample 0, the prefix means from which
/// [`noise::estimate`] takes its noise and a later round continues it.
#[derive(Clone, Debug, PartialEq)]
pub struct Mark {
    pub samples: u32,
    pub mean: HdrImage,
}

/// A rendered image with what it cost.
#[derive(Clone, Debug)]
pub struct Render {
    pub image: HdrImage,
    /// The standard error of each pixel's mean, estimated from the render itself
    /// ([`noise::estimate`]); zero for exact estimators and for a render that only
    /// continues another (`render::converge` estimates the whole's).
    pub noise: HdrImage,
    /// The means at [`noise::marks`] of a sampled render ([`Mark`]): prefix means
    /// for a render from sample 0, means of samples `from..m` for one that continues
    /// another from sample `from` (`render::converge::extend` makes them prefix means).
    pub marks: Vec<Mark>,
    /// The exponent of `noise ~ n^-beta` that the render measured, where it could.
    pub beta: Option<f64>,
    /// Pixels whose camera ray hit geometry.
    pub hit: Vec<bool>,
    pub shadow_rays: u64,
    pub seconds: f64,
}

/// Render `scene` under `probe` with `estimator`, in parallel over rows.
pub fn render(scene: &Scene, probe: &Probe, estimator: &dyn Estimator, progress: &Progress) -> Render {
    let t0 = std::time::Instant::now();
    let (w, h) = (scene.camera.width, scene.camera.height);
    let rays = scene.camera.rays();
    let samples = estimator.samples();
    let at = samples.as_ref().map_or_else(Vec::new, |s| noise::marks(s.start, s.end));
    let from = samples.as_ref().map_or(0, |s| s.start);
    let rows: Vec<Vec<(PixelValue, bool)>> = (0..h)
        .into_par_iter()
        .map(|y| {
            let row = (0..w)
                .map(|x| {
                    let ray = rays.ray(x, y);
                    match scene.intersect(&ray) {
                        Some(hit) => (estimator.shade(scene, &hit, -ray.d, (y * w + x) as u64, &at), true),
                        None => {
                            let p = probe.radiance_towards(ray.d);
                            let radiance = [p[0] as f64, p[1] as f64, p[2] as f64];
                            (PixelValue { radiance, ..Default::default() }, false)
                        }
                    }
                })
                .collect();
            progress.inc(1);
            row
        })
        .collect();
    let mut image = HdrImage::new(w, h);
    let mut marks: Vec<Mark> = at.iter().map(|&samples| Mark { samples, mean: HdrImage::new(w, h) }).collect();
    let mut hit = Vec::with_capacity(w * h);
    let mut shadow_rays = 0;
    for (i, (v, is_hit)) in rows.into_iter().flatten().enumerate() {
        image.data[i] = v.radiance.map(|c| c as f32);
        // A hit's sampled estimator summed at every mark (`noise::marks` of its
        // samples); pixels that miss see the probe, and every prefix of their samples
        // is the image.
        debug_assert!(!is_hit || v.marks.len() == marks.len() || samples.is_none());
        for (j, mark) in marks.iter_mut().enumerate() {
            let n = (mark.samples - from) as f64;
            mark.mean.data[i] = v.marks.get(j).map_or(image.data[i], |sum| sum.map(|c| (c / n) as f32));
        }
        hit.push(is_hit);
        shadow_rays += v.shadow_rays;
    }
    // A render of one sample has no estimate (its noise image stays zero: no check
    // takes one, references have at least 2); a continuation's is its whole's
    // (`render::converge::extend`).
    let (noise, beta) = match samples {
        Some(s) if s.start == 0 => noise::estimate(&image, &marks, s.end, &hit),
        _ => None,
    }
    .unwrap_or_else(|| (HdrImage::new(w, h), None));
    Render { image, noise, marks, beta, hit, shadow_rays, seconds: t0.elapsed().as_secs_f64() }
}

/// `f(wo, wi)` for world-space directions at hit `h`, with the frame built only
/// when the material needs one.
#[inline]
fn bsdf_f(scene: &Scene, h: &Hit, frame: &Option<ShadingFrame>, wo: DVec3, wi: DVec3) -> Rgb {
    let m = &scene.objects[h.object].material;
    match frame {
        Some(f) => m.f(f.to_local(wo), f.to_local(wi)),
        None => m.f(DVec3::new(0.0, 0.0, h.n.dot(wo)), DVec3::new(0.0, 0.0, h.n.dot(wi))),
    }
}

fn frame_for(scene: &Scene, h: &Hit) -> Option<ShadingFrame> {
    (!scene.objects[h.object].material.is_diffuse()).then(|| ShadingFrame::from_z(h.n))
}

/// Directional lights, summed exactly.
pub struct LightsEstimator<'a> {
    pub lights: &'a [Light],
}

impl Estimator for LightsEstimator<'_> {
    #[inline]
    fn shade(&self, scene: &Scene, h: &Hit, wo: DVec3, _pixel: u64, _marks: &[u32]) -> PixelValue {
        let frame = frame_for(scene, h);
        let origin = Scene::spawn_origin(h);
        let mut sum = [0.0; 3];
        let mut rays = 0;
        for light in self.lights {
            let cos = h.n.dot(light.direction);
            if cos <= 0.0 {
                continue;
            }
            let f = bsdf_f(scene, h, &frame, wo, light.direction);
            if f == [0.0; 3] {
                continue;
            }
            rays += 1;
            if scene.occluded(origin, light.direction) {
                continue;
            }
            for c in 0..3 {
                sum[c] += f[c] * light.rgb[c] * cos;
            }
        }
        PixelValue { radiance: sum, shadow_rays: rays, ..Default::default() }
    }
}

/// The full probe, by multiple importance sampling of the map and the BSDF.
pub struct ProbeEstimator<'a> {
    pub environment: EnvironmentLight<'a>,
    /// Samples per pixel; each takes one light and one BSDF sample (two shadow rays).
    pub spp: u32,
    pub seed: u64,
}

impl ProbeEstimator<'_> {
    /// pbrt's `EstimateDirect` for one environment light (shared/seed/), one sample.
    /// `wo` is local to `frame`.
    #[inline]
    fn estimate_direct(
        &self,
        scene: &Scene,
        h: &Hit,
        frame: &ShadingFrame,
        wo: DVec3,
        (u_light, u_bsdf): ([f64; 2], [f64; 2]),
    ) -> (Rgb, u64) {
        let material = &scene.objects[h.object].material;
        let origin = Scene::spawn_origin(h);
        let mut ld = [0.0; 3];
        let mut rays = 0;

        // The BSDF's direction first, so that its map texel is on its way from memory
        // while the light is sampled ([`EnvironmentLight::look_up`]).
        let bsdf_sample = material.sample_f(wo, u_bsdf).map(|bs| {
            let wi = frame.from_local(bs.wi);
            (bs, wi, self.environment.look_up(wi))
        });

        // Sample the light, weight against the BSDF's density for the same direction.
        if let Some(ls) = self.environment.sample_li(u_light) {
            let wi = frame.to_local(ls.wi);
            let f = material.f(wo, wi);
            if f != [0.0; 3] {
                rays += 1;
                if !scene.occluded(origin, ls.wi) {
                    let weight = power_heuristic(ls.pdf, material.pdf(wo, wi)) / ls.pdf;
                    for c in 0..3 {
                        ld[c] += f[c] * ls.radiance[c] * wi.z * weight;
                    }
                }
            }
        }

        // Sample the BSDF, weight against the light's density for the same direction.
        if let Some((bs, wi, lookup)) = bsdf_sample {
            rays += 1;
            if !scene.occluded(origin, wi) {
                let (li, light_pdf) = self.environment.radiance_and_pdf_at(wi, lookup);
                if li != [0.0; 3] {
                    let weight = power_heuristic(bs.pdf, light_pdf) / bs.pdf;
                    for c in 0..3 {
                        ld[c] += bs.f[c] * li[c] * bs.wi.z * weight;
                    }
                }
            }
        }
        (ld, rays)
    }

    /// Samples `from..spp` of the pixel's sequence: their mean, and their sums up to
    /// each of `marks` (ascending, within `from..spp`). Sample `k` is point `k` of one pair of
    /// scrambled Sobol' sets (light, BSDF), so the samples of `0..spp` are the prefix
    /// of every longer render's: a render of `0..from` and one of `from..spp` together
    /// are the render of `0..spp`.
    fn shade_samples(&self, scene: &Scene, h: &Hit, wo: DVec3, pixel: u64, from: u32, marks: &[u32]) -> PixelValue {
        let frame = ShadingFrame::from_z(h.n);
        let wo = frame.to_local(wo);
        // The two sets are seeded from the pixel's PCG32 stream: unbiased, far less
        // noisy than independent points, and the same whatever the thread count. The
        // light's and the BSDF's terms of a sample add, each a function of its own
        // set alone, so the shared index pairs them without a correlation.
        let mut rng = Pcg32::new(pixel, self.seed);
        let (light, bsdf) = (OwenSobol2D::new(&mut rng), OwenSobol2D::new(&mut rng));
        let spp = self.spp.max(1);
        let from = from.min(spp);
        let mut sums = Vec::with_capacity(marks.len());
        let mut next = marks.iter().copied().peekable();
        let mut sum = [0.0; 3];
        let mut rays = 0;
        for i in from..spp {
            if next.next_if_eq(&i).is_some() {
                sums.push(sum);
            }
            let (ld, r) = self.estimate_direct(scene, h, &frame, wo, (light.point(i), bsdf.point(i)));
            rays += r;
            for c in 0..3 {
                sum[c] += ld[c];
            }
        }
        let radiance = sum.map(|c| c / (spp - from).max(1) as f64);
        PixelValue { radiance, marks: sums, shadow_rays: rays }
    }
}

impl Estimator for ProbeEstimator<'_> {
    fn shade(&self, scene: &Scene, h: &Hit, wo: DVec3, pixel: u64, marks: &[u32]) -> PixelValue {
        self.shade_samples(scene, h, wo, pixel, 0, marks)
    }

    fn samples(&self) -> Option<Range<u32>> {
        Some(0..self.spp.max(1))
    }
}

/// Samples `from_spp..spp` of `estimator`'s sequence ([`ProbeEstimator`]'s `spp`):
/// what a render of `from_spp` samples lacks to be the render of `spp`. A reference
/// grows by it without a sample rendered twice or set aside
/// (`render::converge`).
pub struct ProbeContinuation<'e, 'a> {
    pub estimator: &'e ProbeEstimator<'a>,
    pub from_spp: u32,
}

impl Estimator for ProbeContinuation<'_, '_> {
    fn shade(&self, scene: &Scene, h: &Hit, wo: DVec3, pixel: u64, marks: &[u32]) -> PixelValue {
        self.estimator.shade_samples(scene, h, wo, pixel, self.from_spp, marks)
    }

    fn samples(&self) -> Option<Range<u32>> {
        let spp = self.estimator.spp.max(1);
        Some(self.from_spp.min(spp)..spp)
    }
}

/// Compact sources summed exactly plus the residual sky (the probe less its sources)
/// by importance sampling and MIS: what a renderer given the sources as distant
/// lights and the residual as an environment map computes. The noise estimate is
/// the residual's (the sources add none).
pub struct SourcesAndMapEstimator<'a> {
    pub sources: LightsEstimator<'a>,
    pub residual: ProbeEstimator<'a>,
}

impl Estimator for SourcesAndMapEstimator<'_> {
    fn shade(&self, scene: &Scene, h: &Hit, wo: DVec3, pixel: u64, marks: &[u32]) -> PixelValue {
        let sources = self.sources.shade(scene, h, wo, pixel, marks);
        let sky = self.residual.shade(scene, h, wo, pixel, marks);
        // The sources add the same to every sample: to a sum of n samples, n times.
        let sums = sky.marks.iter().zip(marks).map(|(s, &n)| [0, 1, 2].map(|c| s[c] + n as f64 * sources.radiance[c]));
        PixelValue {
            radiance: crate::color::add(sources.radiance, sky.radiance),
            marks: sums.collect(),
            shadow_rays: sources.shadow_rays + sky.shadow_rays,
        }
    }

    fn samples(&self) -> Option<Range<u32>> {
        self.residual.samples()
    }
}
