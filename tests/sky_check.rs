//! Issue 11's rendering criterion on the diffuse preset, at test size: on a probe
//! with a sun, the sun as its own light plus 64 median-cut lights of the residual
//! render closer to the full-probe reference than 64 median-cut lights of the whole
//! probe (both cut with `convert::Options`' defaults, the reference's noise taken
//! out). docs/sky.md has the table at 160 x 120 for every sun probe.

mod common;

use probecut::convert::{Options, Residual, SourcesOptions, as_rendered};
use probecut::lights::Light;
use probecut::partition::Domain;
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
    (e.rel_rmse.powi(2) - e.noise_rel_rmse.powi(2)).max(0.0).sqrt()
}

#[test]
fn sources_and_64_residual_lights_beat_64_lights_on_the_sun_probes() {
    let dir = common::shared_probes();
    for name in ["quarry_01_latlong.hdr", "quarry_01_angular_derived.hdr"] {
        let (probe, _) = read_probe(&dir.join(name), LayoutChoice::Auto).unwrap();
        let plain = Options::default().run(&probe).unwrap().conversion.lights;
        let with = Options {
            lights: 65,
            sources: Some(SourcesOptions { residual: Residual::Lights, ..SourcesOptions::default() }),
            ..Options::default()
        };
        let split = with.sources.as_ref().unwrap().split(&probe).unwrap();
        assert_eq!(split.extraction.sources.len(), 1, "{name}: the sun");
        let lights = with.run_split(&split).unwrap().conversion.lights;
        assert_eq!((lights.len(), plain.len()), (65, 64), "{name}");
        let base = error(&probe, &plain);
        // The sun as pbrt gets it by default (one point) and as the check renders it (a disc).
        let (point, disc) = (error(&probe, &lights), error(&probe, &as_rendered(&lights, 1)));
        eprintln!(
            "{name}: 64 lights {:.2}%, sun + 64 residual lights {:.2}% (the sun as a disc {:.2}%)",
            100.0 * base,
            100.0 * point,
            100.0 * disc
        );
        assert!(point < base && disc < base, "{name}: {point} and {disc} vs {base}");
    }
}
