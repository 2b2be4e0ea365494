//! Analytic cases with known answers (issue 2, "How it will be checked").

mod common;

use common::*;
use glam::DVec3;
use probecut::frame::Frame;
use probecut::probe::{Layout, Probe};
use std::f64::consts::PI;

#[test]
fn constant_white_latlong_integrates_to_four_pi() {
    for &(w, h) in &[(2, 1), (64, 32), (256, 128), (1000, 500)] {
        for n in [1, 4, 64, 256] {
            let c = convert(&constant(Layout::LatLong, w, h, [1.0; 3]), n);
            for v in total_rgb(&c) {
                assert!(rel(v, 4.0 * PI) < 1e-9, "{w}x{h} n={n}: {v}");
            }
        }
    }
}

#[test]
fn constant_white_angular_conserves_energy_and_is_near_four_pi() {
    let probe = constant(Layout::Angular, 256, 256, [1.0; 3]);
    let c = convert(&probe, 64);
    assert_eq!(c.lights.len(), 64);
    let naive = naive_power(&probe);
    for (v, t) in total_rgb(&c).into_iter().zip(naive) {
        assert!(rel(v, t) < 1e-9, "{v} vs {t}");
        // The midpoint rule of CONVENTIONS section 2 gives 4 pi within 1e-3.
        assert!((v - 4.0 * PI).abs() < 1e-3, "{v}");
    }
}

/// One light in exactly the pixel's direction with exactly its `L dw`.
#[test]
fn single_hot_pixel_is_one_exact_light() {
    for layout in [Layout::LatLong, Layout::Angular] {
        let (w, h) = if layout == Layout::LatLong { (128, 64) } else { (96, 96) };
        let spots: &[(usize, usize)] = if layout == Layout::LatLong {
            &[(37, 20), (5, 0), (127, 63), (64, 32)]
        } else {
            &[(37, 20), (90, 50), (48, 48), (47, 47)]
        };
        for &(x, y) in spots {
            let mut probe = black(layout, w, h);
            probe.pixels[y * w + x] = [3.0, 2.0, 0.5];
            let dw = layout.pixel_solid_angle(x, y, w, h);
            let d = layout.pixel_direction(x, y, w, h).unwrap();
            for n in [1, 2, 64, 257] {
                let c = convert(&probe, n);
                assert_eq!(c.lights.len(), 1, "{layout:?} ({x},{y}) n={n}");
                assert!(c.partition.shortfall.is_some() || n == 1);
                let l = &c.lights[0];
                assert!((l.direction - d).length() < 1e-12, "{layout:?}: {:?} vs {d:?}", l.direction);
                for (got, want) in l.rgb.iter().zip([3.0 * dw, 2.0 * dw, 0.5 * dw]) {
                    assert!(rel(*got, want) < 1e-12, "{got} vs {want}");
                }
                assert!((l.energy_fraction - 1.0).abs() < 1e-12);
            }
        }
    }
}

/// A hot pixel at a known position: the light's direction in each output frame
/// matches CONVENTIONS sections 1 and 4, written out here independently.
#[test]
fn hot_pixel_direction_in_every_frame() {
    let cases: [(Layout, usize, usize, usize, usize); 3] = [
        (Layout::LatLong, 512, 256, 300, 70),
        (Layout::LatLong, 512, 256, 10, 200),
        (Layout::Angular, 300, 300, 200, 90),
    ];
    for (layout, w, h, x, y) in cases {
        let mut probe = black(layout, w, h);
        // A dim sky so that the light is a real region, not a lone pixel.
        probe.pixels.iter_mut().for_each(|p| *p = [1e-6; 3]);
        probe.pixels[y * w + x] = [1e6; 3];
        let c = convert(&probe, 64);
        let sun = &c.lights[0];
        let d_probe = match layout {
            Layout::LatLong => {
                let (u, v) = ((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
                let (phi, theta) = (2.0 * PI * (u - 0.5), PI * v);
                DVec3::new(theta.sin() * phi.sin(), theta.cos(), -theta.sin() * phi.cos())
            }
            Layout::Angular => {
                let a = 2.0 * (x as f64 + 0.5) / w as f64 - 1.0;
                let b = 1.0 - 2.0 * (y as f64 + 0.5) / h as f64;
                let r = (a * a + b * b).sqrt();
                let alpha = PI * r;
                DVec3::new(a / r * alpha.sin(), b / r * alpha.sin(), -alpha.cos())
            }
        };
        let d_pbrt = DVec3::new(d_probe.z, -d_probe.x, d_probe.y);
        let d_mitsuba = DVec3::new(-d_probe.x, d_probe.y, -d_probe.z);
        for (frame, want) in [(Frame::Probe, d_probe), (Frame::Pbrt, d_pbrt), (Frame::Mitsuba, d_mitsuba)] {
            let got = frame.from_probe(sun.direction);
            assert!(angle_deg(got, want) < 0.1, "{layout:?} {frame:?}: {got:?} vs {want:?}");
        }
    }
}

/// pbrt's own lat-long lookup of the pixel must agree with our pbrt direction:
/// u -> phi = 2 pi u from +X towards +Y, v -> theta = pi v from +Z.
#[test]
fn pbrt_direction_matches_pbrt_latlong_convention() {
    let (w, h, x, y) = (400, 200, 123, 45);
    let mut probe = black(Layout::LatLong, w, h);
    probe.pixels[y * w + x] = [1.0; 3];
    let d = Frame::Pbrt.from_probe(convert(&probe, 1).lights[0].direction);
    let (u, v) = ((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
    let (p, t) = (2.0 * PI * u, PI * v);
    let want = DVec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos());
    assert!(angle_deg(d, want) < 1e-6);
}

#[test]
fn power_of_two_counts_are_exact_and_other_counts_too() {
    let mut rng = Lcg(7);
    let pixels: Vec<[f32; 3]> = (0..128 * 64).map(|_| [rng.next_f64() as f32 + 0.01; 3]).collect();
    let probe = Probe { width: 128, height: 64, layout: Layout::LatLong, pixels };
    for n in [1, 2, 3, 5, 7, 64, 100, 256, 1000, 4096] {
        let c = convert(&probe, n);
        assert_eq!(c.lights.len(), n);
        assert!(c.partition.shortfall.is_none());
    }
}

/// Debevec's tree: with n a power of two on a uniform map, the regions hold equal
/// energy, and the brightest and dimmest differ by little.
#[test]
fn uniform_map_regions_hold_equal_energy() {
    let c = convert(&constant(Layout::LatLong, 512, 256, [1.0; 3]), 64);
    let (lo, hi) = c.lights.iter().fold((f64::MAX, 0f64), |(lo, hi), l| (lo.min(l.energy), hi.max(l.energy)));
    assert!(hi / lo < 1.1, "energy spread {lo}..{hi}");
}

/// Mean directions live on the sphere: regions across the pole point up, not sideways.
#[test]
fn polar_cap_points_at_the_pole() {
    let (w, h) = (256, 128);
    let mut probe = black(Layout::LatLong, w, h);
    for x in 0..w {
        probe.pixels[x] = [1.0; 3];
    }
    let c = convert(&probe, 1);
    assert!(angle_deg(c.lights[0].direction, DVec3::Y) < 1e-6);
}

#[test]
fn moment_intensity_is_never_more_than_sum() {
    let probe = constant(Layout::LatLong, 64, 32, [1.0, 0.5, 0.25]);
    let grid = probecut::partition::EnergyGrid::new(&probe, probecut::partition::Domain::Sphere);
    let sum = probecut::lights::convert(&grid, 16, probecut::lights::Intensity::Sum);
    let moment = probecut::lights::convert(&grid, 16, probecut::lights::Intensity::Moment);
    for (s, m) in sum.lights.iter().zip(&moment.lights) {
        for c in 0..3 {
            assert!(m.rgb[c] <= s.rgb[c] * (1.0 + 1e-12));
            assert!(rel(m.rgb[c], s.rgb[c] * s.concentration) < 1e-9);
        }
    }
}

#[test]
fn all_black_map_gives_no_lights_and_says_why() {
    let c = convert(&black(Layout::LatLong, 32, 16), 8);
    assert!(c.lights.is_empty());
    assert_eq!(c.partition.shortfall, Some(probecut::partition::Shortfall::NoEnergy));
}
