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
//! Each round renders an independent batch (its own seed) and folds it into the
//! running mean, weighted by samples: `m = (S m_old + n m_b) / (S + n)`, with the
//! standard errors combined as `s = sqrt(S^2 s_old^2 + n^2 s_b^2) / (S + n)`. Every
//! running result is cached under its round, so a later check of the same probe and
//! scene resumes where an earlier one stopped; the first round is the fixed-count
//! reference of the same spp, bit for bit.

use super::Progress;
use super::check::{Reference, cache_path, cache_reference, image_error, load_reference, reference};
use super::environment::EnvironmentLight;
use super::estimate::{ProbeEstimator, Render, render};
use super::scene::Scene;
use crate::picture::HdrImage;
use crate::probe::Probe;
use std::path::Path;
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

/// Each round brings the total to this multiple of the last (rounded up to even,
/// so that the two halves behind the noise estimate stay equal).
const GROWTH: f64 = 1.5;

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
pub fn noise_under_a_third(test: &HdrImage, reference: &Render) -> bool {
    let error = image_error(test, &reference.image, &reference.noise, &reference.hit);
    error.noise_rel_rmse <= error.denoised() / 3.0
}

/// The total samples per pixel after each round: `first`, then growing by [`GROWTH`].
fn round_totals(budget: &Budget) -> impl Iterator<Item = u32> {
    let first = budget.first_spp.max(2);
    std::iter::successors(Some(first), |&s| {
        let next = ((s as f64 * GROWTH).ceil() as u32).next_multiple_of(2);
        Some(next.max(s + 2))
    })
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
        hit: total.hit.clone(),
        shadow_rays: total.shadow_rays + batch.shadow_rays,
        seconds: total.seconds + batch.seconds,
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
    let mut current = reference(probe, scene, budget.first_spp.max(2), seed, cache_dir, progress, notes);
    let clock = Instant::now();
    let mut rendered_seconds = if current.cached { 0.0 } else { current.render.seconds };
    let mut estimator: Option<ProbeEstimator> = None;
    for (k, total) in round_totals(&budget).enumerate().skip(1) {
        if noise_under_a_third(test, &current.render) {
            return Reference { stopped: Some(Stopped::NoiseUnderAThird), ..current };
        }
        if total > budget.max_spp {
            return Reference { stopped: Some(Stopped::SampleBudget(budget.max_spp)), ..current };
        }
        let batch = total - current.spp;
        let key = super::check::reference_key_of_round(probe, scene, total, seed, k as u32);
        if let Some(dir) = cache_dir
            && let Some(render) = load_reference(&cache_path(dir, key), key, scene, total)
        {
            current = Reference { render, spp: total, cached: true, cache: Some(dir.to_path_buf()), stopped: None };
            continue;
        }
        // Seconds per sample so far predict the batch's time.
        let per_spp = if current.render.seconds > 0.0 { current.render.seconds / current.spp as f64 } else { 0.0 };
        if rendered_seconds + per_spp * batch as f64 > budget.seconds {
            return Reference { stopped: Some(Stopped::TimeBudget(budget.seconds)), ..current };
        }
        progress.reset(&format!("reference ({total} spp)"), scene.camera.height as u64);
        let estimator = estimator.get_or_insert_with(|| ProbeEstimator {
            environment: EnvironmentLight::new(probe),
            spp: batch,
            seed,
        });
        (estimator.spp, estimator.seed) = (batch, round_seed(seed, k as u64));
        let t0 = clock.elapsed().as_secs_f64();
        let part = render(scene, probe, &*estimator, progress);
        rendered_seconds += clock.elapsed().as_secs_f64() - t0;
        let render = fold(&current.render, current.spp, &part, batch);
        let cache = cache_dir.and_then(|dir| cache_reference(dir, key, &render, total, notes));
        current = Reference { render, spp: total, cached: false, cache, stopped: None };
    }
    unreachable!("round_totals never ends")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounds_grow_by_half_and_stay_even() {
        let b = Budget { first_spp: 64, max_spp: 1000, seconds: 1.0 };
        let totals: Vec<u32> = round_totals(&b).take(5).collect();
        assert_eq!(totals, [64, 96, 144, 216, 324]);
        let b = Budget { first_spp: 3, ..b };
        assert!(round_totals(&b).take(10).all(|s| s % 2 == 0 || s == 3));
    }

    #[test]
    fn folding_two_batches_is_their_sample_weighted_mean() {
        let img = |v: f32| HdrImage { width: 1, height: 1, data: vec![[v; 3]] };
        let r = |m: f32, s: f32| Render { image: img(m), noise: img(s), hit: vec![true], shadow_rays: 1, seconds: 1.0 };
        let f = fold(&r(1.0, 0.3), 100, &r(4.0, 0.4), 300);
        assert!((f.image.data[0][0] - 3.25).abs() < 1e-6);
        // sqrt((100 * 0.3)^2 + (300 * 0.4)^2) / 400
        assert!((f.noise.data[0][0] - (900.0f32 + 14400.0).sqrt() / 400.0).abs() < 1e-6);
        assert_eq!((f.shadow_rays, f.seconds), (2, 2.0));
    }
}
