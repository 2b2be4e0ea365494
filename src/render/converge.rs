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
//! render of samples `0..T` of one seed's scrambled Sobol' sequence a pixel,
//! whichever rounds brought it there, a round from `S` to `T` rendering samples
//! `S..T` only ([`super::estimate::ProbeContinuation`]); [`super::noise`] estimates
//! its noise from the render itself. So no sample is spent twice or set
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
use super::estimate::{Mark, ProbeEstimator, Render};
use super::noise;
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
    /// The first round's samples: on the ladder and a multiple of 4 (so that its half
    /// and quarter, where [`noise::estimate`] splits it, are whole, and the rounds after
    /// it find theirs: [`rungs`]), at least 4, and within `max_spp` where that allows.
    fn first(&self) -> u32 {
        rungs_from(self.first_spp.max(4)).next().unwrap_or(3 << 30).min(self.max_spp.max(4))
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

/// The totals a round may bring the samples to: the ladder's counts past the first
/// round's ([`noise::on_ladder`]: powers of two and three times them) that are
/// multiples of 4, so that each total's half and quarter are on the ladder and kept
/// by the render before it ([`noise::marks`]). Only there is the noise estimate of
/// one sequence close, and the sequence converges best there (on quarry's quick
/// scene 144 samples were noisier than 128). A fixed ladder also lets checks with
/// other lights or budgets find each other's cached rounds.
fn rungs(budget: &Budget) -> impl Iterator<Item = u32> {
    rungs_from(budget.first() + 1)
}

/// The ladder's multiples of 4 from `lo` up: the counts a round may stop at.
fn rungs_from(lo: u32) -> impl Iterator<Item = u32> {
    noise::ladder(lo, u32::MAX).filter(|r| r % 4 == 0)
}

/// How a low-discrepancy reference's noise falls with its samples, `n^-beta`, for a
/// prediction where the render did not measure it ([`Render::beta`]; the noise
/// estimate itself then assumes [`noise::BETA_UNMEASURED`], the cautious end): 0.58-0.85 were
/// measured for the probe estimator's scrambled Sobol' points on the check scenes
/// (quarry, grace, royal_esplanade; 64 to 4096 spp).
const BETA: f64 = 0.75;

/// A round aims this far below the noise the rule asks for: the noise it predicts
/// from is itself an estimate.
const AIM: f64 = 0.95;

/// A round aims to cut the noise by at most this factor. Where the first round's
/// noise swamps the error, `sqrt(e^2 - s^2)` is not yet a measure of it (it can be
/// 0), and a prediction from it would spend the whole budget at once. (8 took
/// quarry's quick check from 64 to 1024 spp where 512 were enough.)
const MAX_NOISE_CUT: f64 = 4.0;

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
/// (one seed): the mean by sample count, the prefix means at [`noise::marks`]`(0, t)`
/// from `prev`'s (below `s`), its own mean (at `s`) and `part`'s (past `s`), and the
/// noise [`noise::estimate`] takes from them. `t` is a rung ([`rungs`]), so that its
/// half and quarter are there.
fn extend(prev: &Render, s: u32, part: &Render, t: u32) -> Render {
    let weighted = |a: &HdrImage, na: u32, b: &HdrImage, nb: u32| {
        let (na, nb) = (na as f64, nb as f64);
        let data = a
            .data
            .iter()
            .zip(&b.data)
            .map(|(a, b)| [0, 1, 2].map(|c| ((na * a[c] as f64 + nb * b[c] as f64) / (na + nb)) as f32));
        HdrImage { width: a.width, height: a.height, data: data.collect() }
    };
    let marks: Vec<Mark> = noise::marks(0, t)
        .into_iter()
        .filter_map(|m| {
            let mean = match m.cmp(&s) {
                std::cmp::Ordering::Less => noise::mean_at(&prev.marks, m)?.clone(),
                std::cmp::Ordering::Equal => prev.image.clone(),
                std::cmp::Ordering::Greater => weighted(&prev.image, s, noise::mean_at(&part.marks, m)?, m - s),
            };
            Some(Mark { samples: m, mean })
        })
        .collect();
    let image = weighted(&prev.image, s, &part.image, t - s);
    // Every render keeps its marks from a quarter of its total up (the cache loads
    // only those that do), so a rung's half is here: an invariant of this module.
    let (noise, beta) = noise::estimate(&image, &marks, t, &prev.hit).expect("a rung's half is among the marks");
    Render {
        image,
        noise,
        marks,
        beta,
        hit: prev.hit.clone(),
        shadow_rays: prev.shadow_rays.saturating_add(part.shadow_rays),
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
/// the power of two among `open` nearest the prediction on a log scale (the largest
/// rung if none is at or past it), cut to the largest rung the time left allows at
/// `per_spp` seconds a sample. `None` if no round is allowed. Nearest, not the first
/// past it: a round that falls short is continued by the next without a sample lost,
/// so rounding down costs more rounds, not samples, where rounding up cost pisa's quick
/// check 1.5x the samples it needed.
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
    let smallest = spp + (SMALLEST_ROUND * spp as f64).ceil() as u32;
    // The prediction's own rung is a power of two (where the noise estimate is closest:
    // at three times one it runs high, and a round planned from it overshoots); the
    // rungs between serve where the time cuts a round short, and where a prediction
    // rounds down to the current total itself (from 512, 520 renders 768, not 1024).
    let powers: Vec<u32> = open.iter().copied().filter(|r| r.is_power_of_two()).collect();
    let nearest = |n: u32| {
        let above = powers.iter().position(|&r| r >= n)?;
        let below = above.checked_sub(1).map_or(spp, |i| powers[i]);
        let at_or_above = powers[above];
        Some(if (n as u64).pow(2) < below as u64 * at_or_above as u64 {
            if below > spp { below } else { open[0] }
        } else {
            at_or_above
        })
    };
    let wanted = needed.and_then(nearest).unwrap_or(largest);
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
    let clock = Instant::now();
    let mut rendered_seconds: f64 = tracks.iter().filter(|t| !t.current.cached).map(|t| t.current.render.seconds).sum();
    loop {
        let renders: Vec<&Render> = tracks.iter().map(|t| &t.current.render).collect();
        let error = judge(&renders);
        if noise_under_a_third(&error) {
            return Stopped::NoiseUnderAThird;
        }
        let spp = tracks[0].current.spp;
        // How fast the noise falls, as the latest renders measured it: the slowest track's.
        let beta = tracks.iter().map(|t| t.current.render.beta.unwrap_or(BETA)).fold(f64::INFINITY, f64::min);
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
    fn rungs_are_the_ladder_past_the_first_round_in_multiples_of_four() {
        let b = Budget { first_spp: 64, max_spp: 1000, seconds: 1.0 };
        assert_eq!(rungs(&b).take(5).collect::<Vec<_>>(), [96, 128, 192, 256, 384]);
        let b = Budget { first_spp: 3, ..b };
        assert_eq!(b.first(), 4);
        assert_eq!(rungs(&b).take(4).collect::<Vec<_>>(), [8, 12, 16, 24]);
        assert_eq!(Budget { first_spp: 100, ..b }.first(), 128);
        assert_eq!(Budget { first_spp: 5000, max_spp: 1 << 20, ..b }.first(), 6144);
        // Every rung's half and quarter are on the ladder, so a render keeps them.
        assert!(rungs(&b).all(|r| noise::on_ladder(r / 2) && noise::on_ladder(r / 4)));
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
    fn the_next_round_is_the_rung_nearest_the_prediction_that_the_time_allows() {
        let budget = Budget { first_spp: 64, max_spp: 1 << 16, seconds: 1.0 };
        let open: Vec<u32> = rungs(&budget).take_while(|&r| r <= 1 << 16).collect();
        // The power of two nearest the prediction on a log scale: below it where the
        // prediction is under the geometric mean of its two powers, else above.
        let powers: Vec<u32> = open.iter().copied().filter(|r| r.is_power_of_two()).collect();
        let nearest = |n: u32| {
            let above = powers.iter().copied().find(|&r| r >= n).unwrap();
            let below = powers.iter().copied().rfind(|&r| r < n).unwrap();
            if ((below as f64) * (above as f64)).sqrt() > n as f64 { below } else { above }
        };
        // 3% noise against a 5.3% error (5% without the noise): aim at 0.95 x 5/3 %.
        let e = error((5.0f64.powi(2) + 9.0).sqrt(), 3.0);
        let target = AIM * e.denoised() / 3.0;
        let needed = predicted_total(64, 3.0, 0.8, target).unwrap();
        let rung = nearest(needed);
        assert_eq!(next_round(&open, 64, &e, 0.8, 0.0, 1e-6, &budget), Some(rung));
        // Another error, so that both ways of rounding are seen.
        let roundings: std::collections::BTreeSet<bool> = (21..60)
            .filter_map(|tenths| {
                let e = error(tenths as f64 / 10.0, 2.0);
                let target = (AIM * e.denoised() / 3.0).max(2.0 / MAX_NOISE_CUT);
                let needed = predicted_total(64, 2.0, 0.8, target).filter(|&n| n > 150)?;
                let got = next_round(&open, 64, &e, 0.8, 0.0, 1e-6, &budget).unwrap();
                assert_eq!(got, nearest(needed), "{tenths}");
                Some(got < needed)
            })
            .collect();
        assert_eq!(roundings.len(), 2, "rounded down and up");
        // Just past the current total: the smallest rung, not the next power of two.
        let just_past = error(2.955, 1.0);
        let needed = predicted_total(512, 1.0, 0.8, AIM * just_past.denoised() / 3.0).unwrap();
        let from_512: Vec<u32> = open.iter().copied().filter(|&r| r > 512).collect();
        assert!(needed > 512 && needed < 724, "{needed}");
        assert_eq!(next_round(&from_512, 512, &just_past, 0.8, 0.0, 1e-6, &budget), Some(768));
        // The time left cuts a round to the largest rung it allows, a power of two or not:
        // wanting 4096 from 512 (a noise cut of 4 at beta 0.6: 5161, nearest 4096) with
        // time for 2800 samples more gives 3072.
        let wants_4096 = error(1.0, 4.0);
        assert_eq!(next_round(&from_512, 512, &wants_4096, 0.6, 0.0, 1e-6, &budget), Some(4096));
        let per_spp = 1.0 / 2800.0;
        assert_eq!(next_round(&from_512, 512, &wants_4096, 0.6, 0.0, per_spp, &budget), Some(3072));
        // The time left cuts it to the rung it allows; none allowed, no round.
        let per_spp = 0.5 / (rung - 64) as f64;
        let cut = next_round(&open, 64, &e, 0.8, 0.6, per_spp, &budget).unwrap();
        assert!(cut < rung && 0.6 + per_spp * (cut - 64) as f64 <= 1.0, "{cut} {rung}");
        assert_eq!(next_round(&open, 64, &e, 0.8, 1.0, per_spp, &budget), None);
        // Noise that swamps the error is cut by at most MAX_NOISE_CUT in one round.
        let swamped = error(3.0, 3.0);
        let capped = next_round(&open, 64, &swamped, 0.8, 0.0, 1e-6, &budget).unwrap();
        let at_most = predicted_total(64, 3.0, 0.8, 3.0 / MAX_NOISE_CUT).unwrap();
        assert_eq!(capped, nearest(at_most));
    }

    #[test]
    fn a_continued_render_is_the_render_of_all_its_samples() {
        // A first round of 32 samples grown to 48, 64 and then 192 is, at each
        // total, the render of all its samples at once within f32 rounding: image,
        // prefix means, noise and the exponent it measured.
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
        let close = |a: &HdrImage, b: &HdrImage, scale: &HdrImage, tolerance: f32| {
            a.data
                .iter()
                .zip(&b.data)
                .zip(&scale.data)
                .all(|((x, y), m)| (0..3).all(|c| (x[c] - y[c]).abs() <= tolerance * m[c].abs().max(1e-3)))
        };
        let mut grown = render_probe(&mut estimator, &probe, &scene, 0..32, 3, &p);
        let mut s = 32;
        for t in [48, 64, 192] {
            let part = render_probe(&mut estimator, &probe, &scene, s..t, 3, &p);
            grown = extend(&grown, s, &part, t);
            let whole = render_probe(&mut estimator, &probe, &scene, 0..t, 3, &p);
            assert!(close(&grown.image, &whole.image, &whole.image, 1e-5), "{s}..{t}: image");
            let at: Vec<u32> = whole.marks.iter().map(|m| m.samples).collect();
            assert_eq!(grown.marks.iter().map(|m| m.samples).collect::<Vec<_>>(), at);
            for (g, w) in grown.marks.iter().zip(&whole.marks) {
                assert!(close(&g.mean, &w.mean, &whole.image, 1e-5), "{s}..{t}: mean at {}", w.samples);
            }
            // The noise is a difference of means, so it keeps their absolute rounding.
            assert!(close(&grown.noise, &whole.noise, &whole.image, 1e-4), "{s}..{t}: noise");
            assert!((grown.beta.unwrap() - whole.beta.unwrap()).abs() < 1e-3, "{:?} {:?}", grown.beta, whole.beta);
            assert!(whole.noise.data.iter().flatten().any(|&c| c != 0.0), "the test can fail");
            assert_eq!(grown.shadow_rays, whole.shadow_rays);
            s = t;
        }
    }
}
