//! Leaving out what a scene does not need (issue 7): the bookkeeping is exact and
//! nothing left in lies below the horizon.

mod common;

use common::*;
use glam::DVec3;
use probecut::cull;
use probecut::lights::{self, Conversion, Intensity};
use probecut::partition::{Domain, EnergyGrid};
use probecut::probe::read::{LayoutChoice, read_probe};
use probecut::probe::{Probe, luminance};

fn kept_plus_left_out(c: &Conversion) -> [f64; 3] {
    c.left_out.iter().fold(c.lights_power, |a, l| [a[0] + l.power[0], a[1] + l.power[1], a[2] + l.power[2]])
}

fn assert_books_balance(c: &Conversion, probe: &Probe, what: &str) {
    let naive = naive_power(probe);
    let sum = kept_plus_left_out(c);
    let lights = total_power_of_lights(c);
    for ch in 0..3 {
        assert!(rel(sum[ch], naive[ch]) < 1e-9, "{what} ch{ch}: kept + left out {} vs probe {}", sum[ch], naive[ch]);
        assert!(rel(lights[ch], c.lights_power[ch]) < 1e-12, "{what}: lights_power is the lights' sum");
    }
}

fn total_power_of_lights(c: &Conversion) -> [f64; 3] {
    c.lights.iter().fold([0.0; 3], |a, l| [a[0] + l.power[0], a[1] + l.power[1], a[2] + l.power[2]])
}

fn quarry_pair() -> Vec<Probe> {
    ["quarry_01_latlong.hdr", "quarry_01_angular_derived.hdr"]
        .iter()
        .map(|n| read_probe(&shipped(n), LayoutChoice::Auto).unwrap().0)
        .collect()
}

#[test]
fn hemisphere_partition_puts_every_light_above_and_spends_the_whole_budget() {
    for probe in quarry_pair() {
        for normal in [DVec3::Y, DVec3::new(0.3, 1.0, -0.2).normalize(), DVec3::NEG_X] {
            let grid = EnergyGrid::new(&probe, Domain::Hemisphere(normal));
            let c = lights::convert(&grid, 64, Intensity::Sum);
            assert_eq!(c.lights.len(), 64, "{:?} {normal:?}", probe.layout);
            assert!(c.lights.iter().all(|l| normal.dot(l.direction) > 0.0));
            assert_books_balance(&c, &probe, "hemisphere");
            assert_eq!(c.left_out.len(), 1);
        }
    }
}

#[test]
fn cull_below_drops_only_sub_horizon_lights_with_exact_books() {
    for probe in quarry_pair() {
        let grid = EnergyGrid::new(&probe, Domain::Sphere);
        let mut c = lights::convert(&grid, 64, Intensity::Sum);
        let above_before: Vec<_> = c.lights.iter().filter(|l| l.direction.y > 0.0).cloned().collect();
        cull::cull_below(&mut c, DVec3::Y);
        assert!(c.lights.len() < 64);
        assert_eq!(c.lights.len(), above_before.len());
        // The kept lights are untouched apart from their bookkeeping.
        for (a, b) in c.lights.iter().zip(&above_before) {
            assert_eq!((a.direction, a.rgb), (b.direction, b.rgb));
        }
        assert_books_balance(&c, &probe, "cull-below");
    }
}

#[test]
fn min_energy_drops_or_folds_with_exact_books() {
    let probe = quarry_pair().remove(0);
    let grid = EnergyGrid::new(&probe, Domain::Sphere);
    let all = lights::convert(&grid, 256, Intensity::Sum);
    let threshold = 0.002;
    let dim = all.lights.iter().filter(|l| l.energy_fraction < threshold).count();
    assert!(dim > 0, "the quarry probe has dim regions at 256 lights");

    let mut dropped = all.clone();
    cull::drop_dim(&mut dropped, threshold, false);
    assert_eq!(dropped.lights.len(), 256 - dim);
    assert_eq!(dropped.left_out[0].lights, dim);
    assert_books_balance(&dropped, &probe, "min-energy");

    let mut folded = all.clone();
    cull::drop_dim(&mut folded, threshold, true);
    assert_eq!(folded.lights.len(), 256 - dim);
    assert!(folded.left_out.is_empty());
    assert!(rel(luminance(folded.lights_power), luminance(all.lights_power)) < 1e-12);
    assert_books_balance(&folded, &probe, "fold");
    assert!(folded.lights.iter().all(|l| (l.direction.length() - 1.0).abs() < 1e-12));
}

/// Dropping only lights below the horizon cannot change what a surface facing up
/// receives: the irradiance on every upward normal that sees none of them is unchanged.
#[test]
fn culling_below_leaves_upper_irradiance_unchanged() {
    let probe = quarry_pair().remove(0);
    let grid = EnergyGrid::new(&probe, Domain::Sphere);
    let full = lights::convert(&grid, 64, Intensity::Sum);
    let mut culled = full.clone();
    cull::cull_below(&mut culled, DVec3::Y);
    let up = DVec3::Y;
    assert!(rel(lights_irradiance(&full, up), lights_irradiance(&culled, up)) < 1e-12);
}

/// The check shows the effect (issue 7): on the sphere-on-plane preset, 64 lights
/// over the upper hemisphere render closer to the reference than 64 lights over
/// the whole sphere, for every probe of ../shared/probes; and dropping only the
/// sub-horizon lights leaves the lights image unchanged.
#[test]
fn hemisphere_lights_render_better_on_the_ground_plane_scene() {
    use probecut::render::check::{compare, default_cache_dir, reference};
    use probecut::render::estimate::{LightsEstimator, render};
    use probecut::render::{Progress, scene::Scene};
    let dir = shared_probes();
    let mut scene = Scene::preset("sphere-on-plane").unwrap();
    (scene.camera.width, scene.camera.height) = (64, 48);
    let progress = Progress::hidden();
    let up = Domain::Hemisphere(DVec3::Y);
    for name in shared_probe_names() {
        let (probe, _) = read_probe(&dir.join(&name), LayoutChoice::Auto).unwrap();
        let mut notes = Vec::new();
        let reference = reference(&probe, &scene, 256, 0, default_cache_dir().as_deref(), &progress, &mut notes);
        let sphere = lights::convert(&EnergyGrid::new(&probe, Domain::Sphere), 64, Intensity::Sum);
        let upper = lights::convert(&EnergyGrid::new(&probe, up), 64, Intensity::Sum);
        let e_sphere = compare(&probe, &sphere.lights, &scene, reference.clone(), Domain::Sphere, &progress, vec![]);
        let e_upper = compare(&probe, &upper.lights, &scene, reference, up, &progress, vec![]);
        let (a, b) = (e_sphere.image.rel_rmse, e_upper.image.rel_rmse);
        eprintln!("{name:?}: whole sphere {:.2}%, upper hemisphere {:.2}%", a * 100.0, b * 100.0);
        if sphere.lights.len() == 1 {
            assert!((a - b).abs() < 1e-9, "{name:?}: one light either way");
        } else {
            assert!(b < a, "{name:?}: hemisphere {b} not better than sphere {a}");
        }

        // Sub-horizon lights light nothing in this scene: the image is unchanged without them.
        let mut culled = sphere.clone();
        cull::cull_below(&mut culled, DVec3::Y);
        let full = render(&scene, &probe, &LightsEstimator { lights: &sphere.lights }, &progress);
        let kept = render(&scene, &probe, &LightsEstimator { lights: &culled.lights }, &progress);
        for (p, q) in full.image.data.iter().zip(&kept.image.data) {
            for c in 0..3 {
                assert!((p[c] - q[c]).abs() <= 1e-6 * p[c].abs().max(1e-12), "{name:?}: {p:?} vs {q:?}");
            }
        }
    }
}
