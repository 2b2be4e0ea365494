//! Issue 11's rendering criterion on the diffuse preset, at test size: on a probe
//! with a sun, the sun as its own light plus 64 lights of the residual render closer
//! to the full-probe reference than 64 plain median-cut lights of the whole probe
//! (the baseline), with the residual partitioned either way: by median cut,
//! and by `convert::Options`' default (variance + horizon + Lloyd, issue 12). The
//! reference's noise is taken out. docs/sky.md has the table at 160 x 120 for every
//! sun probe.

mod common;

use probecut::convert::{Options, Residual, SourcesOptions, as_rendered};
use probecut::lights::Light;
use probecut::partition::Domain;
use probecut::partition::Method;
use probecut::probe::read::{LayoutChoice, read_probe};
use probecut::render::check::{compare, default_cache_dir, reference};
use probecut::render::{Progress, scene::Scene};

/// Noise-free relative RMSE of `lights` on the sphere-on-plane preset at 80 x 60
/// against a 256-spp reference (cached as the check's).
fn error(probe: &probecut::probe::Probe, lights: &[Light]) -> f64 {
    let mut scene = Scene::preset("sphere-on-plane").unwrap();
    (scene.camera.width, scene.camera.height) = (80, 60);
    let progress = Progress::hidden();
    let mut notes = Vec::new();
    let reference = reference(probe, &scene, 256, 0, default_cache_dir().as_deref(), &progress, &mut notes);
    let e = compare(probe, lights, &scene, reference, Domain::Sphere, &progress, notes).image;
    e.denoised()
}

#[test]
fn sources_and_64_residual_lights_beat_64_lights_on_the_sun_probes() {
    let dir = common::shared_probes();
    for name in ["quarry_01_latlong.hdr", "quarry_01_angular_derived.hdr"] {
        let (probe, _) = read_probe(&dir.join(name), LayoutChoice::Auto).unwrap();
        let median_cut =
            Options { method: Method::MedianCut, horizon: false, seam: false, lloyd: 0, ..Options::default() };
        let plain = median_cut.run(&probe).unwrap().conversion.lights;
        let base = error(&probe, &plain);
        for partition in [median_cut.clone(), Options::default()] {
            let with = Options {
                lights: 65,
                sources: Some(SourcesOptions { residual: Residual::Lights, ..SourcesOptions::default() }),
                ..partition
            };
            let split = with.sources.as_ref().unwrap().split(&probe).unwrap();
            assert_eq!(split.extraction.sources.len(), 1, "{name}: the sun");
            let lights = with.run_split(&split).unwrap().conversion.lights;
            assert_eq!((lights.len(), plain.len()), (65, 64), "{name}");
            // The sun as pbrt gets it by default (one point) and as the check renders it (a disc).
            let (point, disc) = (error(&probe, &lights), error(&probe, &as_rendered(&lights, 1)));
            eprintln!(
                "{name}: 64 median-cut lights {:.2}%, sun + 64 residual lights ({:?}, lloyd {}) {:.2}% (the sun as a disc {:.2}%)",
                100.0 * base,
                with.method,
                with.lloyd,
                100.0 * point,
                100.0 * disc
            );
            assert!(point < base && disc < base, "{name}: {point} and {disc} vs {base}");
        }
    }
}

/// The glossy preset's criterion (docs/sky.md): the check's largest pixel error with
/// the sun rendered as the disc the outputs describe, plus the residual map, is
/// within 3x what noise alone gives the same statistic (an independent reference
/// against the reference). And the sun alone against its own pixels (the probe less
/// the residual, by MIS) is closer as that disc than as one point, whose hard
/// penumbra on the gold sphere was the largest error at 256 x 144 (87% against 13%;
/// here 64% against 48%, where the photographed sun's pixels reach past the fitted
/// disc). Three-spheres at 128 x 72, 128 spp.
#[test]
fn glossy_largest_pixel_error_is_within_three_times_noise_alone() {
    use probecut::render::check::{image_error, relative_errors};
    use probecut::render::environment::EnvironmentLight;
    use probecut::render::{LightsEstimator, ProbeEstimator, render};
    let dir = common::shared_probes();
    let (probe, _) = read_probe(&dir.join("quarry_01_latlong.hdr"), LayoutChoice::Auto).unwrap();
    let mut scene = Scene::preset("three-spheres").unwrap();
    (scene.camera.width, scene.camera.height) = (128, 72);
    let (progress, cache) = (Progress::hidden(), default_cache_dir());
    let spp = 128;
    let reference = |seed| reference(&probe, &scene, spp, seed, cache.as_deref(), &progress, &mut Vec::new());
    let (first, second) = (reference(0), reference(1));
    let r = &first.render;
    let noise_alone = image_error(&second.render.image, &r.image, &r.noise, &r.hit).max_rel;
    let split = SourcesOptions::default().split(&probe).unwrap();
    let x = &split.extraction;
    let check = split.check_sources(&probe, &scene, first.clone(), 1, cache.as_deref(), &progress);
    let sources = split.source_lights(probecut::lights::Intensity::Sum);
    let disc = as_rendered(&sources, 1);
    let largest = check.image.max_rel;

    // The sun alone: its pixels by MIS against the sun as lights, relative to the full reference.
    let mut sun = probe.clone();
    for (s, q) in sun.pixels.iter_mut().zip(&x.residual.pixels) {
        *s = [0, 1, 2].map(|c| (s[c] - q[c]).max(0.0));
    }
    let pixels = render(
        &scene,
        &sun,
        &ProbeEstimator { environment: EnvironmentLight::new(&sun), spp: 256, seed: 7 },
        &progress,
    );
    let (_, floor) = relative_errors(&r.image, &r.image, &r.hit);
    // (largest, RMS) of |lights - pixels| over the hit pixels, relative as the check's error is.
    let shape = |lights: &[Light]| {
        let lit = render(&scene, &sun, &LightsEstimator { lights }, &progress);
        let norm = |p: [f32; 3]| p.iter().map(|&c| (c as f64).powi(2)).sum::<f64>().sqrt();
        let (mut largest, mut e2, mut r2) = (0.0f64, 0.0, 0.0);
        for i in (0..r.hit.len()).filter(|&i| r.hit[i]) {
            let (a, b) = (lit.image.data[i], pixels.image.data[i]);
            let e = norm([a[0] - b[0], a[1] - b[1], a[2] - b[2]]);
            largest = largest.max(e / norm(r.image.data[i]).max(floor));
            e2 += e * e;
            r2 += norm(r.image.data[i]).powi(2);
        }
        (largest, (e2 / r2).sqrt())
    };
    let (as_disc, as_point) = (shape(&disc), shape(&sources));
    eprintln!(
        "largest pixel error: noise alone {:.1}%, sun as a disc + residual map {:.1}%; the sun alone against its pixels, largest and RMS: {:.1}% and {:.2}% as a disc, {:.1}% and {:.2}% as a point",
        100.0 * noise_alone,
        100.0 * largest,
        100.0 * as_disc.0,
        100.0 * as_disc.1,
        100.0 * as_point.0,
        100.0 * as_point.1
    );
    assert!(largest <= 3.0 * noise_alone, "{largest} vs {noise_alone}");
    assert!(as_disc.0 < as_point.0 && as_disc.1 < as_point.1, "{as_disc:?} vs {as_point:?}");
}
