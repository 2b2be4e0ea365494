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
//! error ([`predicted_batch`]), so that most checks take one more round, not a
//! ladder of small ones: a reference of one large low-discrepancy round is less
//! noisy than the same samples in many small independent rounds (on quarry, 1024 spp
//! in one round gave 0.31% noise where 1944 spp in six rounds gave 0.42%).
//!
//! Each round renders an independent batch (its own seed) and either replaces the
//! rounds before it, where that is predicted to cost fewer samples
//! ([`predicted_alone`]), or folds into the running mean, weighted by samples:
//! `m = (S m_old + n m_b) / (S + n)`, with the standard errors combined as
//! `s = sqrt(S^2 s_old^2 + n^2 s_b^2) / (S + n)`. Every
//! running result is cached under the totals it passed through, so a later check of
//! the same probe, scene and lights takes the same rounds from the cache; a check with
//! other lights takes a cached round only where it goes at least as far as its own
//! next one (so that the cache never costs it samples: it can only give more). The first
//! round is the fixed-count reference of the same spp, bit for bit.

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

/// The noise after folding a batch of `n` samples into `s` samples of noise `noise`:
/// the batch alone predicted at `noise (s / n)^beta`, the fold's noise
/// `sqrt(s^2 noise^2 + n^2 noise_n^2) / (s + n)`.
fn folded_noise(s: u32, noise: f64, beta: f64, n: u32) -> f64 {
    let (s, n) = (s as f64, n as f64);
    noise * (s * s + s.powf(2.0 * beta) * n.powf(2.0 - 2.0 * beta)).sqrt() / (s + n)
}

/// A round aims this far below the noise the rule asks for: the noise it predicts
/// from is itself an estimate.
const AIM: f64 = 0.95;

/// A round aims to cut the noise by at most this factor. Where the first round's
/// noise swamps the error, `sqrt(e^2 - s^2)` is not yet a measure of it (it can be
/// 0), and a prediction from it would spend the whole budget at once.
const MAX_NOISE_CUT: f64 = 8.0;

/// In a reference's path of totals, the mark of a round that replaced the ones
/// before it (no total is 0).
const REPLACED: u32 = 0;

/// Rounds smaller than this fraction of the samples so far are not worth a render.
const SMALLEST_ROUND: f64 = 0.25;

/// The batch `n` that brings a reference of `s` samples per pixel and noise `noise`
/// (relative RMS) to at most `target` once folded in ([`folded_noise`], which falls as
/// `n` grows). `None` if no batch up to `limit` reaches it.
fn predicted_batch(s: u32, noise: f64, beta: f64, target: f64, limit: u32) -> Option<u32> {
    // A target of 0 (or NaN) is out of reach.
    if target.is_nan() || target <= 0.0 || folded_noise(s, noise, beta, limit) > target {
        return None;
    }
    // Bisection on the monotone fold: the smallest n.
    let (mut lo, mut hi) = (0, limit);
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if folded_noise(s, noise, beta, mid) <= target { hi = mid } else { lo = mid }
    }
    Some(hi)
}

/// The samples `n` of a round that alone (the rounds before it set aside) brings the
/// noise `noise` of `s` samples per pixel to `target`: `noise (s / n)^beta <= target`.
/// Where the noise falls faster than `1 / sqrt(n)` (`beta > 0.5`) a large round
/// alone beats the same round folded with a small noisy one (quarry's quick check:
/// 697 spp alone against 798 folded with the first round's 64), and being rendered
/// from its own seed it is independent of the rounds it replaces.
fn predicted_alone(s: u32, noise: f64, beta: f64, target: f64) -> Option<u32> {
    (target > 0.0 && noise > target)
        .then(|| (s as f64 * (noise / target).powf(1.0 / beta)).ceil().min(u32::MAX as f64) as u32)
}

/// The seed of round `k`'s batch: round 0 is the fixed reference's `seed`; later
/// rounds get streams far from it (SplitMix64's increment, Steele et al. 2014).
fn round_seed(seed: u64, k: u64) -> u64 {
    seed.wrapping_add(k.wrapping_mul(0x9e37_79b9_7f4a_7c15))
}

/// `(S a + n b) / (S + n)` per pixel and the standard errors combined as independent.
fn fold(total: &Render, s: u32, batch: &Render, n: u32) -> Render {
    let (s, n) = (s as f64, n as f64);
    let mean = |a: f32, b: f32| ((s * a as f64 + n * b as f64) / (s + n)) as f32;
    let error = |a: f32, b: f32| (((s * a as f64).powi(2) + (n * b as f64).powi(2)).sqrt() / (s + n)) as f32;
    let zip = |x: &HdrImage, y: &HdrImage, f: &dyn Fn(f32, f32) -> f32| HdrImage {
        width: x.width,
        height: x.height,
        data: x.data.iter().zip(&y.data).map(|(p, q)| [0, 1, 2].map(|c| f(p[c], q[c]))).collect(),
    };
    Render {
        image: zip(&total.image, &batch.image, &mean),
        noise: zip(&total.noise, &batch.noise, &error),
        // Not measured for a fold (it is not one set of points).
        noise_at_half: HdrImage::new(total.image.width, total.image.height),
        hit: total.hit.clone(),
        shadow_rays: total.shadow_rays + batch.shadow_rays,
        seconds: total.seconds + batch.seconds,
    }
}

/// One render whose samples the rounds grow: the probe's reference, and for
/// `convert --sun` also the residual sky's render beside the sources.
struct Track<'a> {
    probe: &'a Probe,
    seed: u64,
    keys: ReferenceKeys,
    estimator: Option<ProbeEstimator<'a>>,
    /// The totals its rounds brought it to (its cache key); [`REPLACED`] before a
    /// total marks a round that replaced the ones before it.
    path: Vec<u32>,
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
        let current =
            reference_keyed(probe, scene, first, seed, keys.of(&[first]), &mut estimator, cache, progress, notes);
        let per_spp = current.render.seconds / first as f64;
        Track { probe, seed, keys, estimator, path: vec![first], current, per_spp }
    }

    /// The path after a round to `total` (folded in, or replacing the rounds before).
    fn path_to(&self, total: u32, replace: bool) -> Vec<u32> {
        let step: &[u32] = if replace { &[REPLACED, total] } else { &[total] };
        [self.path.as_slice(), step].concat()
    }

    /// The round to `total` from the cache, if it holds it.
    fn cached(&self, total: u32, replace: bool, scene: &Scene, dir: &Path) -> Option<Render> {
        let key = self.keys.of(&self.path_to(total, replace));
        load_reference(&cache_path(dir, key), key, scene, total)
    }

    fn take(&mut self, total: u32, replace: bool, render: Render, cache: Option<PathBuf>, cached: bool) {
        self.path = self.path_to(total, replace);
        self.current = Reference { render, spp: total, cached, cache, stopped: None };
    }

    /// Render round `path.len()` (its own seed): up to `total` folded in, or with
    /// `replace` `total` samples on its own.
    fn advance(
        &mut self,
        scene: &Scene,
        (total, replace): (u32, bool),
        cache_dir: Option<&Path>,
        progress: &Progress,
        notes: &mut Vec<String>,
    ) {
        let batch = if replace { total } else { total - self.current.spp };
        progress.reset(&format!("reference ({total} spp)"), scene.camera.height as u64);
        let seed = round_seed(self.seed, self.path.len() as u64);
        let part = render_probe(&mut self.estimator, self.probe, scene, batch, seed, progress);
        self.per_spp = part.seconds / batch as f64;
        // A replacing round's time counts what the rounds it replaced cost too.
        let render = if replace {
            Render { seconds: part.seconds + self.current.render.seconds, ..part }
        } else {
            fold(&self.current.render, self.current.spp, &part, batch)
        };
        let key = self.keys.of(&self.path_to(total, replace));
        let cache = cache_dir.and_then(|dir| cache_reference(dir, key, &render, total, notes));
        self.take(total, replace, render, cache, false);
    }
}

/// The next round from `spp` samples per pixel whose error is `error`: its total (a rung
/// of `open`) and whether it replaces the rounds so far. Each way (folded in, or on its
/// own) aims at the rung its prediction reaches (the largest if none does), cut to what
/// the time left allows at `per_spp` seconds a sample; of the two, the cheaper one that
/// reaches the goal, else the one predicted less noisy (folding on a tie: it keeps the
/// samples). `None` if no round is allowed.
fn next_round(
    open: &[u32],
    spp: u32,
    error: &ImageError,
    beta: f64,
    rendered_seconds: f64,
    per_spp: f64,
    budget: &Budget,
) -> Option<(u32, bool)> {
    let &largest = open.last()?;
    let target = (AIM * error.denoised() / 3.0).max(error.noise_rel_rmse / MAX_NOISE_CUT);
    let noise = error.noise_rel_rmse;
    let smallest = spp + (SMALLEST_ROUND * spp as f64).ceil() as u32;
    let way = |replace: bool| {
        let needed = if replace {
            predicted_alone(spp, noise, beta, target)
        } else {
            predicted_batch(spp, noise, beta, target, largest - spp).map(|n| spp + n)
        };
        let wanted = needed.map_or(largest, |n| open.iter().copied().find(|&r| r >= n).unwrap_or(largest));
        let cost = |r: u32| if replace { r } else { r - spp };
        let total = open
            .iter()
            .copied()
            .filter(|&r| r <= wanted && r >= smallest.min(wanted))
            .rfind(|&r| rendered_seconds + per_spp * cost(r) as f64 <= budget.seconds)?;
        let predicted = if replace {
            noise * (spp as f64 / total as f64).powf(beta)
        } else {
            folded_noise(spp, noise, beta, total - spp)
        };
        Some((total, replace, cost(total), predicted))
    };
    let ways = [way(false), way(true)];
    let reaching = ways.iter().flatten().filter(|w| w.3 <= target).min_by_key(|w| w.2);
    let best = reaching.or_else(|| ways.iter().flatten().min_by(|a, b| a.3.total_cmp(&b.3)))?;
    Some((best.0, best.1))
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
        // A cached round is free: the furthest one every track holds, if it goes at
        // least as far as the round this check would render (so that what an earlier
        // check with other lights left never costs samples), or any where the budget
        // allows no round.
        let at_least = step.map_or(0, |(total, _)| total);
        if let Some(dir) = cache_dir
            && let Some((step, found)) = open
                .iter()
                .rev()
                .take_while(|&&total| total >= at_least)
                .flat_map(|&total| [(total, false), (total, true)])
                .find_map(|(total, replace)| {
                    let found: Option<Vec<Render>> =
                        tracks.iter().map(|t| t.cached(total, replace, scene, dir)).collect();
                    found.map(|f| ((total, replace), f))
                })
        {
            for (t, render) in tracks.iter_mut().zip(found) {
                t.take(step.0, step.1, render, Some(dir.to_path_buf()), true);
            }
            continue;
        }
        let Some((total, replace)) = step else {
            return if open.is_empty() {
                Stopped::SampleBudget(budget.max_spp)
            } else {
                Stopped::TimeBudget(budget.seconds)
            };
        };
        let t0 = clock.elapsed().as_secs_f64();
        for t in tracks.iter_mut() {
            t.advance(scene, (total, replace), cache_dir, progress, notes);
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
    fn the_predicted_batch_brings_the_fold_to_the_target() {
        // 64 spp at 3% noise, aiming at 0.5%: the fold of 64 + n samples, the batch
        // predicted at 3% (64 / n)^BETA, is at the target within one sample.
        let fold =
            |n: f64| 3.0 * (64f64.powi(2) + 64f64.powf(2.0 * BETA) * n.powf(2.0 - 2.0 * BETA)).sqrt() / (64.0 + n);
        let n = predicted_batch(64, 3.0, BETA, 0.5, 100_000).unwrap();
        assert!(
            fold(n as f64) <= 0.5 && fold(n as f64 - 2.0) > 0.5,
            "{n}: {} {}",
            fold(n as f64),
            fold(n as f64 - 2.0)
        );
        // More noise needs more samples; out of reach within the limit is None, as
        // is a target of 0 (lights that match the reference within its noise).
        assert!(predicted_batch(64, 4.0, BETA, 0.5, 100_000).unwrap() > n);
        // Noise that falls faster needs fewer.
        assert!(predicted_batch(64, 3.0, 0.85, 0.5, 100_000).unwrap() < n);
        assert_eq!(predicted_batch(64, 3.0, BETA, 0.5, n - 2), None);
        assert_eq!(predicted_batch(64, 3.0, BETA, 0.0, 100_000), None);
    }

    #[test]
    fn a_round_replaces_the_ones_before_only_where_that_costs_fewer_samples() {
        // At noise falling as 1 / sqrt(n) folding is always cheaper (by the samples
        // kept); where it falls faster, a large round on its own beats one folded
        // with a small noisy one, and a small step still folds.
        let alone = |beta: f64, cut: f64| {
            (
                predicted_alone(64, 3.0, beta, 3.0 / cut).unwrap(),
                predicted_batch(64, 3.0, beta, 3.0 / cut, 1 << 20).unwrap(),
            )
        };
        let (a, f) = alone(0.5, 6.0);
        assert!(a >= f, "{a} {f}");
        let (a, f) = alone(0.8, 6.0);
        assert!(a < f, "{a} {f}");
        // noise (64 / a)^0.8 reaches the target.
        assert!(3.0 * (64.0 / a as f64).powf(0.8) <= 0.5 + 1e-12);
        let (a, f) = alone(0.8, 1.2);
        assert!(a >= f, "{a} {f}");
        assert_eq!(predicted_alone(64, 3.0, 0.8, 4.0), None, "already under the target");
        assert_eq!(predicted_alone(64, 3.0, 0.8, 0.0), None);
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
        // Kept within the range; not measured (a cached round) is None.
        assert_eq!(measured_beta(&render(0.01, 0.01), 64), Some(BETA_RANGE.0));
        assert_eq!(measured_beta(&render(0.01, 0.04), 64), Some(BETA_RANGE.1));
        assert_eq!(measured_beta(&render(0.01, 0.0), 64), None);
        // At 6 spp the early sums hold 1 + 1 of the 3 + 3 samples: the ratio is 3, not 2.
        let beta = measured_beta(&render(0.01, 0.01 * 3f32.powf(0.7)), 6).unwrap();
        assert!((beta - 0.7).abs() < 1e-6, "{beta}");
    }

    #[test]
    fn folding_two_batches_is_their_sample_weighted_mean() {
        let img = |v: f32| HdrImage { width: 1, height: 1, data: vec![[v; 3]] };
        let r = |m: f32, s: f32| Render {
            image: img(m),
            noise: img(s),
            noise_at_half: img(0.0),
            hit: vec![true],
            shadow_rays: 1,
            seconds: 1.0,
        };
        let f = fold(&r(1.0, 0.3), 100, &r(4.0, 0.4), 300);
        assert!((f.image.data[0][0] - 3.25).abs() < 1e-6);
        // sqrt((100 * 0.3)^2 + (300 * 0.4)^2) / 400
        assert!((f.noise.data[0][0] - (900.0f32 + 14400.0).sqrt() / 400.0).abs() < 1e-6);
        assert_eq!((f.shadow_rays, f.seconds), (2, 2.0));
    }
}
