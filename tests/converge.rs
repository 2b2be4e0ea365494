//! The check tells the truth (issue 15, item 5): a reference whose samples are
//! added until its noise is under a third of the error gives, with the noise taken
//! out, the error a converged reference gives; a fixed 256-spp reference does not
//! where the lights are good. And the rounds resume from the cache.

mod common;

use probecut::lights::Light;
use probecut::probe::Probe;
use probecut::probe::read::{LayoutChoice, read_probe};
use probecut::render::check::{self, image_error};
use probecut::render::converge::{Budget, Stopped, converged_reference};
use probecut::render::environment::EnvironmentLight;
use probecut::render::{ProbeEstimator, Progress, Scene, render};

fn scene(w: usize, h: usize) -> Scene {
    let mut s = Scene::preset("sphere-on-plane").unwrap();
    (s.camera.width, s.camera.height) = (w, h);
    s
}

fn grace() -> Probe {
    read_probe(&common::shared_probes().join("grace_latlong.exr"), LayoutChoice::Auto).unwrap().0
}

fn lights(probe: &Probe, n: usize) -> Vec<Light> {
    common::convert(probe, n).lights
}

#[test]
fn converged_reference_measures_the_error_a_converged_one_does() {
    let probe = grace();
    let scene = scene(32, 24);
    let lights = lights(&probe, 256);
    let lit = check::render_lights(&probe, &lights, &scene, &Progress::hidden());

    // "Converged": 32768 samples per pixel, its noise far under the error.
    let truth_render = render(
        &scene,
        &probe,
        &ProbeEstimator { environment: EnvironmentLight::new(&probe), spp: 32768, seed: 77 },
        &Progress::hidden(),
    );
    let truth = image_error(&lit.image, &truth_render.image, &truth_render.noise, &truth_render.hit);
    assert!(truth.noise_rel_rmse < truth.denoised() / 6.0, "{truth:?}");
    let truth = truth.denoised();

    let budget = Budget { first_spp: 256, max_spp: 1 << 16, seconds: 60.0 };
    let mut notes = Vec::new();
    let r = converged_reference(&probe, &scene, 0, &lit.image, budget, None, &Progress::hidden(), &mut notes);
    assert_eq!(r.stopped, Some(Stopped::NoiseUnderAThird));
    assert!(r.spp > 256, "grace at 256 lights needs more than 256 spp: {}", r.spp);
    let adaptive = image_error(&lit.image, &r.render.image, &r.render.noise, &r.render.hit);
    let fixed = check::reference(&probe, &scene, 256, 0, None, &Progress::hidden(), &mut notes);
    let fixed = image_error(&lit.image, &fixed.render.image, &fixed.render.noise, &fixed.render.hit);
    assert!((adaptive.denoised() / truth - 1.0).abs() < 0.1, "adaptive {adaptive:?} against {truth}");
    // What the fixed count prints raw is far from the truth: the test can fail.
    assert!(fixed.rel_rmse / truth - 1.0 > 0.2, "fixed {fixed:?} against {truth}");
}

/// A sky with a sun: its 2 lights are far off, its 1024 close.
fn sunny() -> Probe {
    let mut p = common::constant(probecut::probe::Layout::LatLong, 64, 32, [0.3, 0.4, 0.6]);
    for (i, px) in p.pixels.iter_mut().enumerate() {
        // A sky with bright and dark patches, so that it is not all sampled for free.
        let patch = if (i % 64 / 8 + i / 64 / 8) % 2 == 0 { 6.0 } else { 0.2 };
        *px = px.map(|c| c * patch);
    }
    p.pixels[9 * 64 + 40] = [4000.0, 3500.0, 3000.0];
    p
}

#[test]
fn rounds_stop_on_the_noise_the_samples_or_the_time_and_resume_from_the_cache() {
    let probe = sunny();
    let scene = scene(24, 18);
    let run = |n: usize, budget: Budget, cache: Option<&std::path::Path>| {
        let lit = check::render_lights(&probe, &lights(&probe, n), &scene, &Progress::hidden());
        converged_reference(&probe, &scene, 0, &lit.image, budget, cache, &Progress::hidden(), &mut Vec::new())
    };
    let budget = Budget { first_spp: 16, max_spp: 4096, seconds: 60.0 };
    // Two lights of a sun and a sky are far off: a few rounds judge them; 1024
    // lights are close and need many more samples (64 against 256 spp).
    let (coarse, fine) = (run(2, budget, None), run(1024, budget, None));
    assert_eq!((coarse.stopped, fine.stopped), (Some(Stopped::NoiseUnderAThird), Some(Stopped::NoiseUnderAThird)));
    assert!(coarse.spp < fine.spp, "{} against {}", coarse.spp, fine.spp);
    // Its rounds continued one set of points: the render of all its samples at once.
    let at_once = check::reference(&probe, &scene, fine.spp, 0, None, &Progress::hidden(), &mut Vec::new());
    assert_close(&fine.render, &at_once.render);
    // Good lights need more samples; a small sample budget stops them.
    let capped = run(1024, Budget { max_spp: 32, ..budget }, None);
    assert_eq!(capped.stopped, Some(Stopped::SampleBudget(32)));
    assert!(capped.spp > 16 && capped.spp <= 32, "{}", capped.spp);
    let timed = run(1024, Budget { seconds: 0.0, ..budget }, None);
    assert_eq!((timed.stopped, timed.spp), (Some(Stopped::TimeBudget(0.0)), 16));

    // Every round is cached: the same check again renders nothing and gives the same
    // bits; cached rounds cost no time, so a check that may not render stops there.
    let dir = tempfile::tempdir().unwrap();
    let first = run(1024, Budget { max_spp: 32, ..budget }, Some(dir.path()));
    let again = run(1024, Budget { max_spp: 32, ..budget }, Some(dir.path()));
    assert!(!first.cached && again.cached);
    assert_eq!((first.spp, first.render.image.data.clone()), (again.spp, again.render.image.data.clone()));
    assert_eq!(first.render.image, capped.render.image, "the cache does not change the result");
    let more = run(1024, Budget { max_spp: 200, seconds: 0.0, ..budget }, Some(dir.path()));
    assert_eq!(more.spp, first.spp, "cached rounds cost no time, and the budget stops the next one");
    // A budget that allows more continues from the cached rounds to where the check
    // without a cache goes, with the same result within f32 rounding.
    let resumed = run(1024, budget, Some(dir.path()));
    assert_eq!((resumed.spp, resumed.stopped), (fine.spp, fine.stopped));
    assert_close(&resumed.render, &fine.render);
    // The fixed-count reference of a total the rounds grew to is still rendered at
    // once (grown totals are cached apart), so it is the cold render, bit for bit.
    let fixed = check::reference(&probe, &scene, first.spp, 0, Some(dir.path()), &Progress::hidden(), &mut Vec::new());
    let cold = check::reference(&probe, &scene, first.spp, 0, None, &Progress::hidden(), &mut Vec::new());
    assert!(!fixed.cached && fixed.render.image == cold.render.image);
}

/// Two renders of the same samples within f32 rounding: image and noise (a
/// difference of means, so within their absolute rounding).
fn assert_close(a: &probecut::render::Render, b: &probecut::render::Render) {
    let close = |x: &probecut::picture::HdrImage, y: &probecut::picture::HdrImage, tolerance: f32| {
        x.data
            .iter()
            .zip(&y.data)
            .zip(&b.image.data)
            .all(|((p, q), m)| (0..3).all(|c| (p[c] - q[c]).abs() <= tolerance * m[c].abs().max(1e-3)))
    };
    assert!(close(&a.image, &b.image, 1e-5), "images differ");
    assert!(close(&a.noise, &b.noise, 1e-4), "noise differs");
}

#[test]
fn sources_and_residual_gain_samples_together_until_their_noise_can_judge_them() {
    // `convert --sun`'s check: the test image is the sources' exact render plus the
    // residual sky's noisy one, so the reference and the residual's render both gain
    // samples, at the same counts, until their noise together is under a third.
    let probe = sunny();
    let split = probecut::convert::SourcesOptions::default().split(&probe).unwrap();
    let sources = split.source_lights(probecut::lights::Intensity::Sum);
    assert!(!sources.is_empty());
    let scene = scene(24, 18);
    let sources_render = check::render_lights(&probe, &sources, &scene, &Progress::hidden());
    let residual = &split.extraction.residual;
    let budget = Budget { first_spp: 16, max_spp: 1 << 14, seconds: 60.0 };
    let (reference, sky) = probecut::render::converge::converged_with_residual(
        &probe,
        residual,
        &sources_render,
        &scene,
        (0, check::RESIDUAL_SEED),
        budget,
        None,
        &Progress::hidden(),
        &mut Vec::new(),
    );
    assert_eq!(reference.stopped, Some(Stopped::NoiseUnderAThird));
    assert_eq!(reference.spp, sky.spp);
    assert!(reference.spp > 16, "16 spp cannot judge them: {}", reference.spp);
    let e = check::sources_and_sky_error(&sources_render, &sky.render, &reference.render);
    assert!(e.noise_rel_rmse <= e.denoised() / 3.0, "{e:?}");
}
