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
use super::sampling::{OwenSobol2D, Pcg32, power_heuristic};
use super::scene::{Hit, Scene};
use crate::color::Rgb;
use crate::lights::Light;
use crate::picture::HdrImage;
use crate::probe::Probe;
use glam::DVec3;
use rayon::prelude::*;

/// What shading one camera hit returns: radiance, and for the probe estimator the
/// two half-sample means (for the noise estimate).
#[derive(Clone, Copy, Debug, Default)]
pub struct PixelValue {
    pub radiance: Rgb,
    /// Mean of the first half of the samples minus mean of the second half.
    pub half_difference: Rgb,
    /// The same of the first half of each half's samples: beside `half_difference`,
    /// how fast the noise falls with the samples (`render::converge` predicts by it).
    pub early_difference: Rgb,
    pub shadow_rays: u64,
}

/// A direct-lighting estimator at a camera hit.
pub trait Estimator: Sync {
    fn shade(&self, scene: &Scene, hit: &Hit, wo: DVec3, pixel: u64) -> PixelValue;
}

/// A rendered image with what it cost.
#[derive(Clone, Debug)]
pub struct Render {
    pub image: HdrImage,
    /// `(first half - second half) / 2` per pixel for sampled estimators, zero
    /// otherwise: its magnitude is the standard error of the mean, from one pair of
    /// halves (only squares and magnitudes of it are read as noise); its sign lets a
    /// render be continued (`render::converge`), which needs each half's mean.
    pub noise: HdrImage,
    /// The same for a render of half the samples (from the first half of each half),
    /// zero where not measured (other estimators, continued renders).
    pub noise_at_half: HdrImage,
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
    let rows: Vec<Vec<(PixelValue, bool)>> = (0..h)
        .into_par_iter()
        .map(|y| {
            let row = (0..w)
                .map(|x| {
                    let ray = rays.ray(x, y);
                    match scene.intersect(&ray) {
                        Some(hit) => (estimator.shade(scene, &hit, -ray.d, (y * w + x) as u64), true),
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
    let mut noise = HdrImage::new(w, h);
    let mut noise_at_half = HdrImage::new(w, h);
    let mut hit = Vec::with_capacity(w * h);
    let mut shadow_rays = 0;
    for (i, (v, is_hit)) in rows.into_iter().flatten().enumerate() {
        image.data[i] = v.radiance.map(|c| c as f32);
        noise.data[i] = v.half_difference.map(|c| (c * 0.5) as f32);
        noise_at_half.data[i] = v.early_difference.map(|c| (c * 0.5) as f32);
        hit.push(is_hit);
        shadow_rays += v.shadow_rays;
    }
    Render { image, noise, noise_at_half, hit, shadow_rays, seconds: t0.elapsed().as_secs_f64() }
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
    fn shade(&self, scene: &Scene, h: &Hit, wo: DVec3, _pixel: u64) -> PixelValue {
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

    /// Samples `from..spp` of the pixel's sequence: their mean, and the difference of
    /// the two halves' means over them (half A holds samples `0..ceil(spp / 2)` of its
    /// points, half B `0..floor(spp / 2)` of its own; sample `k` of the whole is point
    /// `k / 2` of half `k % 2`, so samples `from..spp` are points
    /// `ceil(from / 2)..ceil(spp / 2)` of A and `floor(from / 2)..floor(spp / 2)` of B).
    /// The points of `0..spp` are the prefix of every longer render's: a render of
    /// `0..from` and one of `from..spp` together are the render of `0..spp`.
    fn shade_samples(&self, scene: &Scene, h: &Hit, wo: DVec3, pixel: u64, from: u32) -> PixelValue {
        let frame = ShadingFrame::from_z(h.n);
        let wo = frame.to_local(wo);
        // Each half of the samples takes two scrambled Sobol' sets (light, BSDF) seeded
        // from the pixel's PCG32 stream: unbiased, far less noisy than independent
        // points, and two independent halves.
        let mut rng = Pcg32::new(pixel, self.seed);
        let spp = self.spp.max(1);
        let from = from.min(spp);
        let halves = [(from.div_ceil(2), spp.div_ceil(2)), (from / 2, spp / 2)];
        let (mut sums, mut early) = ([[0.0; 3]; 2], [[0.0; 3]; 2]);
        let mut rays = 0;
        for (half, &(start, end)) in halves.iter().enumerate() {
            let (light, bsdf) = (OwenSobol2D::new(&mut rng), OwenSobol2D::new(&mut rng));
            for i in start..end {
                // Each half's sums after its first n / 2 points (a prefix of its
                // Sobol' sets): measured only on a render from the first sample.
                if i == end / 2 {
                    early[half] = sums[half];
                }
                let (ld, r) = self.estimate_direct(scene, h, &frame, wo, (light.point(i), bsdf.point(i)));
                rays += r;
                for c in 0..3 {
                    sums[half][c] += ld[c];
                }
            }
        }
        let [(a_start, a_end), (b_start, b_end)] = halves;
        let ([a, b], [early_a, early_b]) = (sums, early);
        let radiance = [0, 1, 2].map(|c| (a[c] + b[c]) / (spp - from).max(1) as f64);
        let difference = |a: Rgb, na: u32, b: Rgb, nb: u32| {
            if na == 0 || nb == 0 { [0.0; 3] } else { [0, 1, 2].map(|c| a[c] / na as f64 - b[c] / nb as f64) }
        };
        let early_difference = if from == 0 { difference(early_a, a_end / 2, early_b, b_end / 2) } else { [0.0; 3] };
        PixelValue {
            radiance,
            half_difference: difference(a, a_end - a_start, b, b_end - b_start),
            early_difference,
            shadow_rays: rays,
        }
    }
}

impl Estimator for ProbeEstimator<'_> {
    fn shade(&self, scene: &Scene, h: &Hit, wo: DVec3, pixel: u64) -> PixelValue {
        self.shade_samples(scene, h, wo, pixel, 0)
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
    fn shade(&self, scene: &Scene, h: &Hit, wo: DVec3, pixel: u64) -> PixelValue {
        self.estimator.shade_samples(scene, h, wo, pixel, self.from_spp)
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
    fn shade(&self, scene: &Scene, h: &Hit, wo: DVec3, pixel: u64) -> PixelValue {
        let sources = self.sources.shade(scene, h, wo, pixel);
        let sky = self.residual.shade(scene, h, wo, pixel);
        PixelValue {
            radiance: crate::color::add(sources.radiance, sky.radiance),
            half_difference: sky.half_difference,
            early_difference: sky.early_difference,
            shadow_rays: sources.shadow_rays + sky.shadow_rays,
        }
    }
}
