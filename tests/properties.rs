//! Property tests over random and adversarial maps: energy conserved, no NaN,
//! unit directions, the light count honoured or explained, determinism.

mod common;

use common::*;
use probecut::lights::{self, Intensity};
use probecut::partition::{CellBox, Domain, EnergyGrid, Method, Shortfall};
use probecut::probe::{Layout, Probe};
use proptest::prelude::*;

/// A random map: a sky spanning up to 60 orders of magnitude, some exact zeros,
/// and a few hot spots up to 1e30.
fn arb_probe() -> impl Strategy<Value = Probe> {
    (any::<bool>(), 1usize..40, 1usize..24, any::<u64>(), 0.0f64..60.0, 0.0f64..0.9, 0usize..4).prop_map(
        |(angular, w, h, seed, decades, zero_share, hot)| {
            let (layout, w, h) = if angular { (Layout::Angular, w, w) } else { (Layout::LatLong, w, h) };
            let mut rng = Lcg(seed);
            let mut pixels: Vec<[f32; 3]> = (0..w * h)
                .map(|_| {
                    if rng.next_f64() < zero_share {
                        [0.0; 3]
                    } else {
                        let v = 10f64.powf(-30.0 + decades * rng.next_f64()) as f32;
                        [v, v * rng.next_f64() as f32, v * 0.5]
                    }
                })
                .collect();
            for _ in 0..hot {
                let i = (rng.next_f64() * (w * h) as f64) as usize % (w * h);
                pixels[i] = [1e30, 1e29, 1e28];
            }
            Probe { width: w, height: h, layout, pixels }
        },
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn conversion_invariants(probe in arb_probe(), n in 1usize..3000, variance in any::<bool>()) {
        let method = if variance { Method::Variance } else { Method::MedianCut };
        let grid = EnergyGrid::new(&probe, Domain::Sphere);
        let c = lights::convert_with(&grid, n, Intensity::Sum, method);
        let nonzero = grid.nonzero_cells(&CellBox { x0: 0, y0: 0, x1: grid.width, y1: grid.height }) as usize;

        // Count: exactly n, or every non-zero cell has its own light and the shortfall says so.
        prop_assert_eq!(c.lights.len(), n.min(nonzero));
        match c.partition.shortfall {
            None => prop_assert_eq!(c.lights.len(), n),
            Some(Shortfall::NoEnergy) => prop_assert_eq!(nonzero, 0),
            Some(Shortfall::TooFewNonZeroCells(k)) => prop_assert!(k == nonzero && k < n),
        }

        // Energy: the lights hold the probe's, per channel. `naive_power` takes each
        // angular pixel's solid angle from its own quadrature, the conversion from the
        // corner table; the two agree to about an ulp of a steradian, which is a large
        // relative error for a pixel that only grazes the disc: so the slack is 1e-9
        // relative plus 1e-15 sr of every pixel's radiance (an angular 33x33 map whose
        // 1e30 pixel was such a sliver differed by 2.2e-16 sr, 1.3e-9 relative).
        let naive = naive_power(&probe);
        let lights_rgb = total_rgb(&c);
        for ch in 0..3 {
            let radiance: f64 = probe.pixels.iter().map(|p| p[ch] as f64).sum();
            let slack = 1e-9 * naive[ch].abs() + 1e-15 * radiance;
            prop_assert!((lights_rgb[ch] - naive[ch]).abs() <= slack, "ch{} {} vs {}", ch, lights_rgb[ch], naive[ch]);
        }

        // Every number finite, every direction unit.
        for l in &c.lights {
            prop_assert!(l.direction.is_finite() && (l.direction.length() - 1.0).abs() < 1e-9);
            prop_assert!(l.rgb.iter().all(|v| v.is_finite() && *v >= 0.0));
            prop_assert!(l.energy > 0.0 && l.energy_fraction.is_finite() && l.solid_angle.is_finite());
        }

        // Deterministic: the same lights, bit for bit.
        let again = lights::convert_with(&EnergyGrid::new(&probe, Domain::Sphere), n, Intensity::Sum, method);
        prop_assert_eq!(&c.lights, &again.lights);
    }
}
