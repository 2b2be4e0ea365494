//! A reference rendered until it is good enough to judge a given test image
//! (issue 15, item 5): samples are added in rounds until the reference's own noise
//! is under a third of the error measured against it, or a sample or time budget
//! runs out.
//!
//! Why a third: the error `e` measured against a noisy reference is, for
//! independent noise, `sqrt(t^2 + s^2)` with `t` the true error and `s` the noise;
//! with `s <= t / 3` the noise adds at most 5% to `e`, and the printed
//! `sqrt(e^2 - s^2)` is then close to `t` even where the estimate of `s` is rough.
//!
//! After the first round the samples the rule needs are predicted from its noise and
//! error ([`predicted_total`]), so that most checks take one more round, not a
//! ladder of small ones.
//!
//! A round continues the same points: the reference at `T` samples per pixel is the
//! render of samples `0..T` of one seed's scrambled Sobol' sequences, whichever
//! rounds brought it there, a round from `S` to `T` rendering samples `S..T` only
//! ([`super::estimate::ProbeContinuation`]). So no sample is spent twice or set
//! aside, and the reference keeps the stratification of one long low-discrepancy
//! set (independent rounds folded by sample count were noisier: on quarry, 1944 spp
//! in six such rounds gave 0.42% noise where 1024 spp of one set gave 0.31%). Every
//! round is cached under its total, so a later check of the same probe and scene
//! takes it from the cache, and a check with other lights takes a cached total only
//! where it goes at least as far as its own next round (so that the cache never costs
//! it samples: it can only give more), or one short of its next round to continue
//! from. The first round is the fixed-count reference of the same spp, bit for bit;
//! a grown total equals the render of its samples at once within f32 rounding, and
//! is cached apart from it ([`ReferenceKeys::grown`]).

use super::Progress;
use super::check::{
    ImageError, Reference, ReferenceKeys, cache_path, cache_reference, image_error, load_reference, reference_keyed,
    render_probe,
};
use super::estimate::{ProbeEstimator, Render};
use super::scene::Scene;
use crate::picture::HdrImage;
use crate::probe::Probe;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How far the samples may go.
#[derive(Clone, Copy, Debug)]
pub struct Budget {
    /// Samples per pixel of the first round (the fixed-count reference's).
    pub first_spp: u32,
    /// No round goes beyond this many samples per pixel in all.
    pub max_spp: u32,
    /// No round starts that would end after this many seconds of rendering.
    pub seconds: f64,
}

impl Budget {
    /// The first round's samples: at least 2 (two halves for the noise), a multiple of
    /// 4 (so that each half's first half is exactly half of it, for the exponent
    /// [`measured_beta`] takes), and within `max_spp` where that allows.
    fn first(&self) -> u32 {
        self.first_spp.max(2).next_multiple_of(4).min(self.max_spp.max(2))
    }
}

/// Why the rounds stopped.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum Stopped {
    /// The reference's noise is at most a third of the error (noise taken out).
    NoiseUnderAThird,
    /// The next round would pass this many samples per pixel ([`Budget::max_spp`]).
    SampleBudget(u32),
    /// The next round would end after this many seconds ([`Budget::seconds`]).
    TimeBudget(f64),
}

impl Stopped {
    /// How the samples ended, for the check's report.
    pub fn describe(self) -> String {
        match self {
            Stopped::NoiseUnderAThird => "samples added until its noise was under a third of the error".to_string(),
            Stopped::SampleBudget(spp) => {
                format!("stopped at the {spp} spp limit, its noise not yet under a third of the error")
            }
            Stopped::TimeBudget(s) => {
                format!("stopped at the {s} s budget, its noise not yet under a third of the error")
            }
        }
    }
}

/// Whether the noise `s` is at most a third of the error with the noise taken out,
/// `sqrt(max(0, e^2 - s^2))`, for the error `e` of `test` against `reference`.
pub fn noise_under_a_third(error: &ImageError) -> bool {
    error.noise_rel_rmse <= error.denoised() / 3.0
}

/// The totals a round may bring the samples to: `first` times `2^(j/8)`, rounded up
/// to even (so that the two halves behind the noise estimate stay equal), each above
/// the last. A fixed ladder lets checks with other lights or budgets find each
/// other's cached rounds; its step of 9% is what a prediction may overshoot by.
fn rungs(budget: &Budget) -> impl Iterator<Item = u32> {
    let first = budget.first();
    let rung = move |j: u32| ((first as f64 * 2f64.powf(j as f64 / 8.0)).ceil() as u32).next_multiple_of(2);
    let above = |r: u32, last: u32| r.max(last + 1).next_multiple_of(2);
    std::iter::successors(Some((1, above(rung(1), first))), move |&(j, r)| Some((j + 1, above(rung(j + 1), r))))
        .map(|(_, r)| r)
}

/// How a low-discrepancy reference's noise falls with its samples, `n^-beta`: 0.5 for
/// independent samples, 0.58-0.85 measured for the probe estimator's scrambled Sobol'
/// points on the check scenes (quarry, grace, royal_esplanade; 64 to 4096 spp). The
/// first round measures it ([`measured_beta`]); this is for a first round without
/// that measurement.
const BETA: f64 = 0.75;

/// The range a measured exponent is kept in: independent samples' 0.5 at the least,
/// and no faster than the check scenes' fastest, so that a lucky first round does
/// not promise too much.
const BETA_RANGE: (f64, f64) = (0.5, 0.85);

/// The exponent `beta` of `noise ~ n^-beta` from one render of `spp` samples, its
/// noise at all of them and at the first half of each half's (`Render::noise_at_half`):
/// `ln(noise_half / noise) / ln(spp / early)` over the hit pixels, `early` being the
/// samples behind the latter (half of `spp` when it is a multiple of 4), kept in
/// [`BETA_RANGE`]; `None` where the half's noise was not measured.
fn measured_beta(r: &Render, spp: u32) -> Option<f64> {
    let sum2 = |img: &HdrImage| -> f64 {
        img.data
            .iter()
            .zip(&r.hit)
            .filter(|(_, h)| **h)
            .map(|(p, _)| p.iter().map(|&c| (c as f64).powi(2)).sum::<f64>())
            .sum()
    };
    let (full, half) = (sum2(&r.noise), sum2(&r.noise_at_half));
    let early = spp.div_ceil(2) / 2 + spp / 2 / 2;
    (full > 0.0 && half > 0.0 && early > 0 && early < spp)
        .then(|| (0.5 * (half / full).ln() / (spp as f64 / early as f64).ln()).clamp(BETA_RANGE.0, BETA_RANGE.1))
}

/// A round aims this far below the noise the rule asks for: the noise it predicts
/// from is itself an estimate.
const AIM: f64 = 0.95;

/// A round aims to cut the noise by at most this factor. Where the first round's
/// noise swamps the error, `sqrt(e^2 - s^2)` is not yet a measure of it (it can be
/// 0), and a prediction from it would spend the whole budget at once.
const MAX_NOISE_CUT: f64 = 8.0;

/// Rounds smaller than this fraction of the samples so far are not worth a render.
const SMALLEST_ROUND: f64 = 0.25;

/// The samples per pixel `t` that bring the noise `noise` of `s` samples per pixel
/// to `target` where it falls as `n^-beta`: `noise (s / t)^beta <= target`. `None`
/// if the noise is at the target already (or the target is 0).
fn predicted_total(s: u32, noise: f64, beta: f64, target: f64) -> Option<u32> {
    (target > 0.0 && noise > target)
        .then(|| (s as f64 * (noise / target).powf(1.0 / beta)).ceil().min(u32::MAX as f64) as u32)
}

/// The render of samples `0..t` from the render `prev` of `0..s` and `part` of `s..t`
/// (one seed): each half's mean over its points of both, from each render's mean and
/// signed half difference ([`Render::noise`]), half A holding `ceil(n / 2)` of `n`
/// samples and half B `floor(n / 2)`. Not measured for it: the noise at half the samples.
fn extend(prev: &Render, s: u32, part: &Render, t: u32) -> Render {
    let halves = |n: u32| (n.div_ceil(2) as f64, (n / 2) as f64);
    let ((pa, pb), (ta, tb)) = (halves(s), halves(t));
    let (qa, qb) = (ta - pa, tb - pb);
    // A render of n = na + nb samples, mean m and half difference d = 2 h: the
    // halves' means are m + (nb / n) d and m - (na / n) d.
    let means = |m: f32, h: f32, na: f64, nb: f64| {
        let (m, d) = (m as f64, 2.0 * h as f64);
        if na + nb == 0.0 { (0.0, 0.0) } else { (m + nb / (na + nb) * d, m - na / (na + nb) * d) }
    };
    let (w, h) = (prev.image.width, prev.image.height);
    let (mut image, mut noise) = (HdrImage::new(w, h), HdrImage::new(w, h));
    for i in 0..image.data.len() {
        for c in 0..3 {
            let (a0, b0) = means(prev.image.data[i][c], prev.noise.data[i][c], pa, pb);
            let (a1, b1) = means(part.image.data[i][c], part.noise.data[i][c], qa, qb);
            let (sum_a, sum_b) = (pa * a0 + qa * a1, pb * b0 + qb * b1);
            image.data[i][c] = ((sum_a + sum_b) / (ta + tb)) as f32;
            noise.data[i][c] = if ta > 0.0 && tb > 0.0 { (0.5 * (sum_a / ta - sum_b / tb)) as f32 } else { 0.0 };
        }
    }
    Render {
        image,
        noise,
        noise_at_half: HdrImage::new(w, h),
        hit: prev.hit.clone(),
        shadow_rays: prev.shadow_rays + part.shadow_rays,
        seconds: prev.seconds + part.seconds,
    }
}

/// One render whose samples the rounds grow: the probe's reference, and for
/// `convert --sun` also the residual sky's render beside the sources.
struct Track<'a> {
    probe: &'a Probe,
    seed: u64,
    keys: ReferenceKeys,
    estimator: Option<ProbeEstimator<'a>>,
    current: Reference,
    /// Seconds a sample per pixel took in its latest render (what the next will take).
    per_spp: f64,
}

impl<'a> Track<'a> {
    /// The first round (the fixed-count reference of `first` spp, from the cache when there).
    fn first(
        probe: &'a Probe,
        scene: &Scene,
        seed: u64,
        first: u32,
        cache: Option<&Path>,
        progress: &Progress,
        notes: &mut Vec<String>,
    ) -> Self {
        let keys = ReferenceKeys::new(probe, scene, seed);
        let mut estimator = None;
        let current = reference_keyed(probe, scene, first, &keys, &mut estimator, cache, progress, notes);
        let per_spp = current.render.seconds / first as f64;
        Track { probe, seed, keys, estimator, current, per_spp }
    }

    /// The reference at `total` from the cache, if it holds it (rendered at once or
    /// grown: the same within f32 rounding).
    fn cached(&self, total: u32, scene: &Scene, dir: &Path) -> Option<Render> {
        [self.keys.of(total), self.keys.grown(total)]
            .into_iter()
            .find_map(|key| load_reference(&cache_path(dir, key), key, scene, total))
    }

    fn take(&mut self, total: u32, render: Render, cache: Option<PathBuf>, cached: bool) {
        self.current = Reference { render, spp: total, cached, cache, stopped: None };
    }

    /// Render the samples from the current total to `total` and add them.
    fn advance(
        &mut self,
        scene: &Scene,
        total: u32,
        cache_dir: Option<&Path>,
        progress: &Progress,
        notes: &mut Vec<String>,
    ) {
        let from = self.current.spp;
        progress.reset(&format!("reference ({total} spp)"), scene.camera.height as u64);
        let part = render_probe(&mut self.estimator, self.probe, scene, from..total, self.seed, progress);
        self.per_spp = part.seconds / (total - from) as f64;
        let render = extend(&self.current.render, from, &part, total);
        let key = self.keys.grown(total);
        let cache = cache_dir.and_then(|dir| cache_reference(dir, key, &render, total, notes));
        self.take(total, render, cache, false);
    }
}

/// The total the next round brings `spp` samples per pixel to, whose error is `error`:
/// the first rung of `open` at or past the prediction (the largest if none is), cut to
/// what the time left allows at `per_spp` seconds a sample. `None` if no round is allowed.
fn next_round(
    open: &[u32],
    spp: u32,
    error: &ImageError,
    beta: f64,
    rendered_seconds: f64,
    per_spp: f64,
    budget: &Budget,
) -> Option<u32> {
    let &largest = open.last()?;
    let target = (AIM * error.denoised() / 3.0).max(error.noise_rel_rmse / MAX_NOISE_CUT);
    let needed = predicted_total(spp, error.noise_rel_rmse, beta, target);
    let wanted = needed.map_or(largest, |n| open.iter().copied().find(|&r| r >= n).unwrap_or(largest));
    let smallest = spp + (SMALLEST_ROUND * spp as f64).ceil() as u32;
    open.iter()
        .copied()
        .filter(|&r| r <= wanted && r >= smallest.min(wanted))
        .rfind(|&r| rendered_seconds + per_spp * (r - spp) as f64 <= budget.seconds)
}

/// Rounds over `tracks` (all at the same samples per pixel) until `judge`'s error of
/// their current renders has its noise under a third of the error, or `budget` ends.
fn converge(
    tracks: &mut [Track],
    judge: &dyn Fn(&[&Render]) -> ImageError,
    scene: &Scene,
    budget: Budget,
    cache_dir: Option<&Path>,
    progress: &Progress,
    notes: &mut Vec<String>,
) -> Stopped {
    // How fast the noise falls: the slowest of the tracks'.
    let beta = tracks
        .iter()
        .map(|t| measured_beta(&t.current.render, t.current.spp).unwrap_or(BETA))
        .fold(f64::INFINITY, f64::min);
    let clock = Instant::now();
    let mut rendered_seconds: f64 = tracks.iter().filter(|t| !t.current.cached).map(|t| t.current.render.seconds).sum();
    loop {
        let renders: Vec<&Render> = tracks.iter().map(|t| &t.current.render).collect();
        let error = judge(&renders);
        if noise_under_a_third(&error) {
            return Stopped::NoiseUnderAThird;
        }
        let spp = tracks[0].current.spp;
        let open: Vec<u32> = rungs(&budget).skip_while(|&r| r <= spp).take_while(|&r| r <= budget.max_spp).collect();
        let step =
            next_round(&open, spp, &error, beta, rendered_seconds, tracks.iter().map(|t| t.per_spp).sum(), &budget);
        // The furthest cached total every track holds is free. If it goes at least as
        // far as the round this check would render (or no round is allowed), it is
        // taken instead, so that what an earlier check with other lights left never
        // costs samples; if it falls short, the round continues from it to the same
        // total (the same points, so the same result within f32 rounding), not
        // re-planned from there.
        let cached = cache_dir.and_then(|dir| {
            open.iter().rev().find_map(|&total| {
                let found: Option<Vec<Render>> = tracks.iter().map(|t| t.cached(total, scene, dir)).collect();
                found.map(|renders| (total, renders, dir))
            })
        });
        if let Some((total, renders, dir)) = cached {
            let replaces_the_round = step.is_none_or(|step| total >= step);
            for (t, render) in tracks.iter_mut().zip(renders) {
                t.take(total, render, Some(dir.to_path_buf()), true);
            }
            if replaces_the_round {
                continue;
            }
        }
        let Some(total) = step else {
            return if open.is_empty() {
                Stopped::SampleBudget(budget.max_spp)
            } else {
                Stopped::TimeBudget(budget.seconds)
            };
        };
        let t0 = clock.elapsed().as_secs_f64();
        for t in tracks.iter_mut() {
            t.advance(scene, total, cache_dir, progress, notes);
        }
        rendered_seconds += clock.elapsed().as_secs_f64() - t0;
    }
}

/// The reference for judging `test` (a render of `scene` under lights made from
/// `probe`): rounds of samples until [`noise_under_a_third`] holds or `budget` ends
/// ([`Reference::stopped`] says which). Rounds found in `cache_dir` cost nothing and
/// are not counted against the time.
#[allow(clippy::too_many_arguments)]
pub fn converged_reference(
    probe: &Probe,
    scene: &Scene,
    seed: u64,
    test: &HdrImage,
    budget: Budget,
    cache_dir: Option<&Path>,
    progress: &Progress,
    notes: &mut Vec<String>,
) -> Reference {
    let first = budget.first();
    let mut tracks = [Track::first(probe, scene, seed, first, cache_dir, progress, notes)];
    let judge = |r: &[&Render]| image_error(test, &r[0].image, &r[0].noise, &r[0].hit);
    let stopped = converge(&mut tracks, &judge, scene, budget, cache_dir, progress, notes);
    let [track] = tracks;
    Reference { stopped: Some(stopped), ..track.current }
}

/// `convert --sun`'s two renders, grown together: the reference of `probe`, and the
/// residual sky's render (seed `residual_seed`) that with the sources' exact render
/// `sources` makes the test image. Its noise adds to the reference's in quadrature
/// ([`super::check::sources_and_sky_error`]), so both gain samples until the two
/// together are under a third of the error. Returns `(reference, sky)`.
#[allow(clippy::too_many_arguments)]
pub fn converged_with_residual(
    probe: &Probe,
    residual: &Probe,
    sources: &Render,
    scene: &Scene,
    (seed, residual_seed): (u64, u64),
    budget: Budget,
    cache_dir: Option<&Path>,
    progress: &Progress,
    notes: &mut Vec<String>,
) -> (Reference, Reference) {
    let first = budget.first();
    let mut tracks = [
        Track::first(probe, scene, seed, first, cache_dir, progress, notes),
        Track::first(residual, scene, residual_seed, first, cache_dir, progress, notes),
    ];
    let judge = |r: &[&Render]| super::check::sources_and_sky_error(sources, r[1], r[0]);
    let stopped = converge(&mut tracks, &judge, scene, budget, cache_dir, progress, notes);
    let [reference, sky] = tracks;
    (Reference { stopped: Some(stopped), ..reference.current }, sky.current)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rungs_grow_by_an_eighth_octave_and_stay_even() {
        let b = Budget { first_spp: 64, max_spp: 1000, seconds: 1.0 };
        let totals: Vec<u32> = rungs(&b).take(9).collect();
        assert_eq!(totals, [70, 78, 84, 92, 100, 108, 118, 128, 140]);
        let b = Budget { first_spp: 3, ..b };
        let small: Vec<u32> = rungs(&b).take(10).collect();
        assert!(small.windows(2).all(|w| w[1] > w[0]) && small.iter().all(|s| s % 2 == 0), "{small:?}");
    }

    #[test]
    fn the_predicted_total_brings_the_noise_to_the_target() {
        // 64 spp at 3% noise falling as n^-0.8, aiming at 0.5%: 3% (64 / t)^0.8 is at
        // the target within one sample.
        let noise = |t: u32| 3.0 * (64.0 / t as f64).powf(0.8);
        let t = predicted_total(64, 3.0, 0.8, 0.5).unwrap();
        assert!(noise(t) <= 0.5 + 1e-12 && noise(t - 1) > 0.5, "{t}");
        // Noise falling as 1 / sqrt(n) needs more; more noise needs more.
        assert!(predicted_total(64, 3.0, 0.5, 0.5).unwrap() > t);
        assert!(predicted_total(64, 4.0, 0.8, 0.5).unwrap() > t);
        assert_eq!(predicted_total(64, 3.0, 0.8, 4.0), None, "already under the target");
        assert_eq!(predicted_total(64, 3.0, 0.8, 0.0), None, "lights within the noise: no target");
    }

    fn error(rel_rmse: f64, noise_rel_rmse: f64) -> ImageError {
        ImageError { rel_rmse, noise_rel_rmse, max_rel: 0.0, max_at: (0, 0), noise_at_max: 0.0, pixels: 1 }
    }

    #[test]
    fn the_next_round_is_the_first_rung_past_the_prediction_that_the_time_allows() {
        let budget = Budget { first_spp: 64, max_spp: 1 << 16, seconds: 1.0 };
        let open: Vec<u32> = rungs(&budget).take_while(|&r| r <= 1 << 16).collect();
        // 3% noise against a 5.3% error (5% without the noise): aim at 0.95 x 5/3 %.
        let e = error((5.0f64.powi(2) + 9.0).sqrt(), 3.0);
        let target = AIM * e.denoised() / 3.0;
        let needed = predicted_total(64, 3.0, 0.8, target).unwrap();
        let rung = open.iter().copied().find(|&r| r >= needed).unwrap();
        assert_eq!(next_round(&open, 64, &e, 0.8, 0.0, 1e-6, &budget), Some(rung));
        // The time left cuts it to the rung it allows; none allowed, no round.
        let per_spp = 0.5 / (rung - 64) as f64;
        let cut = next_round(&open, 64, &e, 0.8, 0.6, per_spp, &budget).unwrap();
        assert!(cut < rung && 0.6 + per_spp * (cut - 64) as f64 <= 1.0, "{cut} {rung}");
        assert_eq!(next_round(&open, 64, &e, 0.8, 1.0, per_spp, &budget), None);
        // Noise that swamps the error is cut by at most MAX_NOISE_CUT in one round.
        let swamped = error(3.0, 3.0);
        let capped = next_round(&open, 64, &swamped, 0.8, 0.0, 1e-6, &budget).unwrap();
        let at_most = predicted_total(64, 3.0, 0.8, 3.0 / MAX_NOISE_CUT).unwrap();
        assert_eq!(capped, open.iter().copied().find(|&r| r >= at_most).unwrap());
    }

    #[test]
    fn beta_is_measured_from_the_noise_at_half_the_samples() {
        let img = |v: f32| HdrImage { width: 2, height: 1, data: vec![[v; 3], [v * 3.0; 3]] };
        let render = |noise: f32, at_half: f32| Render {
            image: img(1.0),
            noise: img(noise),
            noise_at_half: img(at_half),
            hit: vec![true, true],
            shadow_rays: 0,
            seconds: 0.0,
        };
        // Noise 2^0.7 times higher at half the samples: beta 0.7.
        let beta = measured_beta(&render(0.01, 0.01 * 2f32.powf(0.7)), 64).unwrap();
        assert!((beta - 0.7).abs() < 1e-6, "{beta}");
        // Kept within the range; not measured (a continued render) is None.
        assert_eq!(measured_beta(&render(0.01, 0.01), 64), Some(BETA_RANGE.0));
        assert_eq!(measured_beta(&render(0.01, 0.04), 64), Some(BETA_RANGE.1));
        assert_eq!(measured_beta(&render(0.01, 0.0), 64), None);
        // At 6 spp the early sums hold 1 + 1 of the 3 + 3 samples: the ratio is 3, not 2.
        let beta = measured_beta(&render(0.01, 0.01 * 3f32.powf(0.7)), 6).unwrap();
        assert!((beta - 0.7).abs() < 1e-6, "{beta}");
    }

    #[test]
    fn a_continued_render_is_the_render_of_all_its_samples() {
        // Samples 0..44 and 44..130 of one seed, put together, are the render of
        // 0..130 within f32 rounding, its half difference included (odd halves: 22 + 22
        // then 65 + 65, and 43 against 22 + 21 below).
        let mut probe = crate::probe::Probe {
            width: 32,
            height: 16,
            layout: crate::probe::Layout::LatLong,
            pixels: vec![[0.4, 0.5, 0.7]; 32 * 16],
        };
        probe.pixels[5 * 32 + 9] = [900.0, 800.0, 700.0];
        let mut scene = Scene::preset("sphere-on-plane").unwrap();
        (scene.camera.width, scene.camera.height) = (16, 12);
        let p = Progress::hidden();
        let mut estimator = None;
        for (s, t) in [(44, 130), (43, 130), (44, 131)] {
            let prev = render_probe(&mut estimator, &probe, &scene, 0..s, 3, &p);
            let part = render_probe(&mut estimator, &probe, &scene, s..t, 3, &p);
            let whole = render_probe(&mut estimator, &probe, &scene, 0..t, 3, &p);
            let joined = extend(&prev, s, &part, t);
            let close = |a: &HdrImage, b: &HdrImage, scale: &HdrImage| {
                a.data
                    .iter()
                    .zip(&b.data)
                    .zip(&scale.data)
                    .all(|((x, y), m)| (0..3).all(|c| (x[c] - y[c]).abs() <= 1e-5 * m[c].abs().max(1e-3)))
            };
            assert!(close(&joined.image, &whole.image, &whole.image), "{s}..{t}: image");
            assert!(close(&joined.noise, &whole.noise, &whole.image), "{s}..{t}: half difference");
            assert!(whole.noise.data.iter().flatten().any(|&c| c != 0.0), "the test can fail");
            assert_eq!(joined.shadow_rays, whole.shadow_rays);
        }
    }
}
