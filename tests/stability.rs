//! The stability suite (issue 5): generated extreme probes with their documented
//! behaviour (docs/stability.md), and the real stiff probes at 1 to 4096 lights.

mod common;

use common::*;
use glam::DVec3;
use probecut::lights::Conversion;
use probecut::partition::Shortfall;
use probecut::probe::Probe;
use probecut::synthetic::{Case, stability_cases};

fn case(name: &str) -> Probe {
    stability_cases().into_iter().find(|c| c.name == name).unwrap_or_else(|| panic!("no case {name}")).probe
}

/// The invariants every conversion keeps, whatever the map.
fn assert_sound(c: &Conversion, probe: &Probe, what: &str) {
    let naive = naive_power(probe);
    let lights = total_rgb(c);
    for ch in 0..3 {
        assert!(lights[ch].is_finite(), "{what}: non-finite energy");
        assert!(rel(lights[ch], naive[ch]) < 1e-9, "{what} ch{ch}: {} vs {}", lights[ch], naive[ch]);
    }
    for l in &c.lights {
        assert!(l.direction.is_finite() && (l.direction.length() - 1.0).abs() < 1e-12, "{what}: {:?}", l.direction);
        assert!(l.rgb.iter().all(|v| v.is_finite() && *v > 0.0 || *v == 0.0), "{what}: {:?}", l.rgb);
    }
}

fn pixel_dir(probe: &Probe, x: usize, y: usize) -> DVec3 {
    probe.direction(x, y).unwrap()
}

#[test]
fn every_case_is_sound_at_every_count() {
    for Case { name, probe, .. } in stability_cases() {
        for n in [1, 2, 3, 64, 256, 1000] {
            let c = convert(&probe, n);
            assert_sound(&c, &probe, &format!("{name} n={n}"));
            assert!(c.lights.len() <= n);
            if c.lights.len() < n {
                assert!(c.partition.shortfall.is_some(), "{name} n={n}: fewer lights without a reason");
            }
        }
    }
}

#[test]
fn one_pixel_suns_of_any_strength_get_their_own_light() {
    for name in ["sun-1e6", "sun-1e9", "sun-1e30"] {
        let probe = case(name);
        for n in [64, 256] {
            let c = convert(&probe, n);
            assert_eq!(c.lights.len(), n, "{name}");
            let sun = &c.lights[0];
            // The sun region may keep a little sky, but its direction is the sun's.
            assert!(angle_deg(sun.direction, pixel_dir(&probe, 300, 80)) < 0.05, "{name} n={n}");
        }
    }
    // At 1e3 the sun holds about 1% of the energy, less than a 64th: it shares a region
    // with sky, and that region's light leans towards it.
    let probe = case("sun-1e3");
    let c = convert(&probe, 64);
    let r =
        c.lights.iter().find(|l| (l.region.x0..l.region.x1).contains(&300) && (l.region.y0..l.region.y1).contains(&80));
    let sun_power = 1.0 * probe.solid_angle(300, 80);
    let l = r.expect("a region holds the sun");
    assert!(l.rgb[0] > sun_power);
    let centre = probecut::probe::Layout::LatLong
        .direction_at((l.region.x0 + l.region.x1) as f64 / 2.0, (l.region.y0 + l.region.y1) as f64 / 2.0, 512, 256)
        .unwrap();
    let sun = pixel_dir(&probe, 300, 80);
    assert!(angle_deg(l.direction, sun) < angle_deg(centre, sun), "the light leans towards the sun");
}

#[test]
fn suns_on_the_seam_and_at_the_poles() {
    let probe = case("sun-on-seam");
    let c = convert(&probe, 64);
    let seam = (pixel_dir(&probe, 0, 100) + pixel_dir(&probe, 511, 100)).normalize();
    // Either one light for the pair (in the middle) or one at each: never half way round the sphere.
    for l in c.lights.iter().take(2) {
        assert!(angle_deg(l.direction, seam) < 1.0, "{:?} vs {seam:?}", l.direction);
    }
    for (name, x, y) in [("sun-at-north-pole", 17, 0), ("sun-at-south-pole", 400, 255)] {
        let probe = case(name);
        let c = convert(&probe, 64);
        assert!(angle_deg(c.lights[0].direction, pixel_dir(&probe, x, y)) < 0.5, "{name}");
    }
}

#[test]
fn two_equal_suns_get_equal_lights() {
    let probe = case("two-equal-suns");
    let c = convert(&probe, 64);
    let (a, b) = (&c.lights[0], &c.lights[1]);
    assert!(rel(a.energy, b.energy) < 1e-3, "{} vs {}", a.energy, b.energy);
    let (s1, s2) = (pixel_dir(&probe, 128, 128), pixel_dir(&probe, 384, 128));
    assert!(angle_deg(a.direction, s1).min(angle_deg(a.direction, s2)) < 0.1);
    assert!(angle_deg(b.direction, s1).min(angle_deg(b.direction, s2)) < 0.1);
}

#[test]
fn black_and_outside_only_maps_have_no_energy() {
    for name in ["all-black", "angular-light-outside-circle"] {
        let c = convert(&case(name), 64);
        assert!(c.lights.is_empty(), "{name}");
        assert_eq!(c.partition.shortfall, Some(Shortfall::NoEnergy), "{name}");
    }
}

#[test]
fn ring_and_meridian_lights_stay_on_their_circles() {
    let probe = case("one-pixel-ring");
    let c = convert(&probe, 64);
    assert_eq!(c.lights.len(), 64);
    let y_row = pixel_dir(&probe, 0, 60).y;
    for l in &c.lights {
        // A region of the ring averages points of one latitude: the mean lies inside
        // the circle (lower |m|) but at the same height once normalised only if short.
        assert!((l.direction.y - y_row).abs() < 0.01, "{} vs {y_row}", l.direction.y);
    }
    let probe = case("one-pixel-meridian");
    let c = convert(&probe, 64);
    assert_eq!(c.lights.len(), 64);
    let plane = pixel_dir(&probe, 200, 10).cross(pixel_dir(&probe, 200, 200)).normalize();
    for l in &c.lights {
        assert!(l.direction.dot(plane).abs() < 1e-9, "off the meridian: {:?}", l.direction);
    }
}

#[test]
fn extreme_dynamic_range_is_summed_in_f64() {
    let probe = case("1e-30-beside-1e30");
    for n in [1, 64, 4096] {
        let c = convert(&probe, n);
        assert_eq!(c.lights.len(), n);
        assert_sound(&c, &probe, "1e-30 beside 1e30");
    }
}

#[test]
fn tiny_maps() {
    let c = convert(&case("1x1"), 64);
    assert_eq!(c.lights.len(), 1);
    assert!(angle_deg(c.lights[0].direction, DVec3::NEG_Z) < 1e-9);
    // A 1x1 angular map's one pixel covers the whole sphere: 4 pi exactly (the
    // midpoint rule gave it pi^2 (2/1)^2 = 39.5 sr).
    assert!(rel(c.lights[0].rgb[0], 4.0 * std::f64::consts::PI) < 1e-12);
    let c = convert(&case("2x1"), 64);
    assert_eq!(c.lights.len(), 2);
    assert_eq!(c.partition.shortfall, Some(Shortfall::TooFewNonZeroCells(2)));
    let c = convert(&case("1x2"), 64);
    assert_eq!(c.lights.len(), 2);
    assert!(angle_deg(c.lights[0].direction, DVec3::Y) < 60.0);
}

#[test]
fn more_lights_than_pixels_or_non_zero_pixels() {
    let c = convert(&case("tiny-4x2-many-lights"), 64);
    assert_eq!(c.lights.len(), 8);
    assert_eq!(c.partition.shortfall, Some(Shortfall::TooFewNonZeroCells(8)));
    let probe = case("five-nonzero-pixels");
    let c = convert(&probe, 64);
    assert_eq!(c.lights.len(), 5);
    // Each light is one pixel: exact direction, exact L dw.
    for (x, y, v) in [(1, 1, 1.0), (10, 5, 2.0), (20, 20, 3.0), (40, 30, 4.0), (63, 31, 5.0)] {
        let d = pixel_dir(&probe, x, y);
        let l = c.lights.iter().find(|l| angle_deg(l.direction, d) < 1e-9).expect("a light per pixel");
        assert!(rel(l.rgb[0], v * probe.solid_angle(x, y)) < 1e-12);
    }
}

#[test]
fn angular_sun_and_clipped_half_sun() {
    let probe = case("angular-sun");
    let c = convert(&probe, 64);
    assert!(angle_deg(c.lights[0].direction, pixel_dir(&probe, 140, 90)) < 0.05);
    assert_eq!(case("half-saturated-sun").scan_values().half_saturated, 2);
}

/// The same bytes on every run and every thread count, for both layouts and for
/// a hemisphere partition (each summing path).
#[test]
fn output_is_deterministic_across_thread_counts() {
    let dir = tempfile::tempdir().unwrap();
    for (name, extra) in [
        ("quarry_01_latlong.hdr", None),
        ("quarry_01_latlong.hdr", Some("+y")),
        ("quarry_01_angular_derived.hdr", None),
    ] {
        let probe = shipped(name);
        let mut outputs = Vec::new();
        for threads in ["1", "2", "3"] {
            let (pbrt, json) = (dir.path().join(format!("{threads}.pbrt")), dir.path().join(format!("{threads}.json")));
            let mut cmd = assert_cmd::Command::cargo_bin("probecut").unwrap();
            cmd.env("RAYON_NUM_THREADS", threads).args(["convert", probe.to_str().unwrap(), "-n", "256", "--no-check"]);
            if let Some(axis) = extra {
                cmd.args(["--hemisphere", axis]);
            }
            let out = cmd.arg("--pbrt").arg(&pbrt).arg("--json").arg(&json).output().unwrap();
            assert!(out.status.success());
            let json_text = std::fs::read_to_string(&json).unwrap().replace(&json.display().to_string(), "");
            outputs.push((std::fs::read(&pbrt).unwrap(), json_text));
        }
        assert!(outputs.windows(2).all(|w| w[0] == w[1]), "{name} {extra:?}: outputs differ between thread counts");
    }
}

/// A half-float EXR with a sun clipped at 65504 converts, with a warning.
#[test]
fn half_float_exr_with_clipped_sun_warns() {
    use exr::prelude::*;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("clipped.exr");
    let (w, h) = (64usize, 32usize);
    let channels = SpecificChannels::rgb(|p: Vec2<usize>| {
        let v = if p.x() == 20 && p.y() == 10 { f16::from_f32(65504.0) } else { f16::from_f32(0.5) };
        (v, v, v)
    });
    Image::from_channels((w, h), channels).write().to_file(&path).unwrap();
    let out = assert_cmd::Command::cargo_bin("probecut")
        .unwrap()
        .args(["convert", path.to_str().unwrap(), "-n", "8", "--no-check", "--out-dir"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("65504") && err.contains("clipped"), "{err}");
}

#[test]
fn real_stiff_probes_at_1_to_4096_lights() {
    let dir = shared_probes();
    for name in [
        "quarry_01_latlong.hdr",
        "spot1lux_synthetic_latlong.hdr",
        "royal_esplanade_latlong.hdr",
        "moonless_golf_latlong.hdr",
    ] {
        let (probe, _) = probecut::probe::read::read_probe(&dir.join(name), Default::default()).unwrap();
        for k in 0..=12 {
            let n = 1 << k;
            let c = convert(&probe, n);
            assert_sound(&c, &probe, &format!("{name} n={n}"));
            let expect = if name.starts_with("spot1lux") { 1 } else { n };
            assert_eq!(c.lights.len(), expect, "{name} n={n}");
        }
    }
}
