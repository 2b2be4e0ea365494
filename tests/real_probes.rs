//! Every real probe in ../shared/probes converts with exact counts and exact energy;
//! the same probe in two layouts gives the same lighting.

mod common;

use common::*;
use probecut::probe::read::{LayoutChoice, read_probe};

const ALL: &[&str] = &[
    "beach_angular.hdr",
    "beach_angular_320_derived.pfm",
    "blouberg_sunrise_2_latlong.hdr",
    "cedar_city_latlong.hdr",
    "ennis_latlong_256.hdr",
    "grace_angular_derived.exr",
    "grace_latlong.exr",
    "grace_latlong_256.hdr",
    "grace_latlong_256_derived.pfm",
    "moonless_golf_latlong.hdr",
    "newport_loft_latlong.hdr",
    "nv_default_studio_latlong.hdr",
    "office_piz_latlong.exr",
    "pedestrian_overpass_latlong.hdr",
    "pisa_latlong_256.hdr",
    "quarry_01_angular_derived.hdr",
    "quarry_01_latlong.hdr",
    "royal_esplanade_latlong.hdr",
    "spot1lux_synthetic_latlong.hdr",
    "spruit_sunrise_latlong.hdr",
    "uffizi_latlong_256.hdr",
    "venice_sunset_latlong.hdr",
    "wells_latlong_256.hdr",
];

#[test]
fn every_shared_probe_converts_with_exact_energy_and_count() {
    let dir = shared_probes();
    for name in ALL {
        let (probe, _) = read_probe(&dir.join(name), LayoutChoice::Auto).unwrap_or_else(|e| panic!("{name}: {e}"));
        let naive = naive_power(&probe);
        for n in [64, 256] {
            let c = convert(&probe, n);
            if name.starts_with("spot1lux") {
                assert_eq!(c.lights.len(), 1, "{name}: one non-zero pixel, one light");
                assert!(c.partition.shortfall.is_some());
            } else {
                assert_eq!(c.lights.len(), n, "{name} n={n}: {:?}", c.partition.shortfall);
            }
            let lights = total_rgb(&c);
            for ch in 0..3 {
                assert!(rel(lights[ch], naive[ch]) < 1e-6, "{name} n={n} ch{ch}: {} vs {}", lights[ch], naive[ch]);
                assert!(rel(c.probe_power[ch], naive[ch]) < 1e-9, "{name}: grid's probe power");
            }
            for l in &c.lights {
                assert!((l.direction.length() - 1.0).abs() < 1e-12, "{name}: direction not unit");
                assert!(l.rgb.iter().all(|v| v.is_finite() && *v >= 0.0), "{name}: {:?}", l.rgb);
            }
        }
    }
}

/// The manifest's figures: the solid-angle-weighted mean luminance of each probe.
#[test]
fn probe_energy_matches_the_manifest() {
    let dir = shared_probes();
    // (file, mean(Ω) from MANIFEST.md, rounded there to 3 significant digits)
    let cases = [
        ("quarry_01_latlong.hdr", 0.668),
        ("grace_latlong.exr", 0.0147),
        ("beach_angular.hdr", 0.488),
        ("nv_default_studio_latlong.hdr", 0.61),
        ("office_piz_latlong.exr", 0.205),
        ("grace_angular_derived.exr", 0.0147),
    ];
    for (name, mean) in cases {
        let (probe, _) = read_probe(&dir.join(name), LayoutChoice::Auto).unwrap();
        let y = probecut::probe::luminance(naive_power(&probe)) / (4.0 * std::f64::consts::PI);
        assert!(rel(y, mean) < 0.01, "{name}: mean luminance {y} vs manifest {mean}");
    }
}

/// grace_latlong.exr and grace_angular_derived.exr are one probe in two layouts:
/// their light sets must light every normal alike.
#[test]
fn latlong_and_angular_grace_give_the_same_irradiance() {
    let dir = shared_probes();
    let (ll, _) = read_probe(&dir.join("grace_latlong.exr"), LayoutChoice::Auto).unwrap();
    let (ang, _) = read_probe(&dir.join("grace_angular_derived.exr"), LayoutChoice::Auto).unwrap();
    for n in [64, 256] {
        let (a, b) = (convert(&ll, n), convert(&ang, n));
        let mut worst = 0f64;
        for normal in sphere_directions(300) {
            let (ea, eb) = (lights_irradiance(&a, normal), lights_irradiance(&b, normal));
            worst = worst.max(rel(ea, eb));
        }
        eprintln!("grace latlong vs angular, n={n}: worst irradiance difference {:.2}%", worst * 100.0);
        assert!(worst < 0.05, "n={n}: {worst}");
    }
}

/// The shipped pair (the README's probe) agrees the same way, without ../shared.
#[test]
fn shipped_quarry_pair_gives_the_same_irradiance() {
    let (ll, _) = read_probe(&shipped("quarry_01_latlong.hdr"), LayoutChoice::Auto).unwrap();
    let (ang, _) = read_probe(&shipped("quarry_01_angular_derived.hdr"), LayoutChoice::Auto).unwrap();
    let (a, b) = (convert(&ll, 64), convert(&ang, 64));
    let sun_a = a.lights[0].direction;
    let sun_b = b.lights[0].direction;
    assert!(angle_deg(sun_a, sun_b) < 0.5, "suns {sun_a:?} vs {sun_b:?}");
    let worst = sphere_directions(300)
        .into_iter()
        .map(|n| rel(lights_irradiance(&a, n), lights_irradiance(&b, n)))
        .fold(0f64, f64::max);
    eprintln!("quarry latlong vs angular, n=64: worst irradiance difference {:.2}%", worst * 100.0);
    assert!(worst < 0.05, "{worst}");
}
