//! Generated probes: the extreme and adversarial maps of the stability suite
//! (`tests/stability.rs`, `docs/stability.md`) and the benchmarks. Made in code,
//! never stored.

use crate::probe::{Layout, Probe};

/// One generated probe and what it exercises.
pub struct Case {
    pub name: &'static str,
    pub what: &'static str,
    pub probe: Probe,
}

/// A dim sky (radiance `sky`) with single bright pixels at `(x, y, value)`.
pub fn sky_with_suns(layout: Layout, w: usize, h: usize, sky: f32, suns: &[(usize, usize, f32)]) -> Probe {
    let mut probe = Probe { width: w, height: h, layout, pixels: vec![[sky; 3]; w * h] };
    for &(x, y, v) in suns {
        probe.pixels[y * w + x] = [v; 3];
    }
    probe
}

/// Every case of the stability suite.
pub fn stability_cases() -> Vec<Case> {
    use Layout::{Angular, LatLong};
    let (w, h) = (512, 256);
    let mut cases = Vec::new();
    for (name, ratio) in [("sun-1e3", 1e3f32), ("sun-1e6", 1e6), ("sun-1e9", 1e9), ("sun-1e30", 1e30)] {
        cases.push(Case {
            name,
            what: "one-pixel sun this many times a dim sky (1e-3)",
            probe: sky_with_suns(LatLong, w, h, 1e-3, &[(300, 80, 1e-3 * ratio)]),
        });
    }
    cases.push(Case {
        name: "sun-on-seam",
        what: "a 2-pixel sun straddling the lat-long seam (x = 0 and x = W-1)",
        probe: sky_with_suns(LatLong, w, h, 1e-3, &[(0, 100, 1e6), (w - 1, 100, 1e6)]),
    });
    cases.push(Case {
        name: "sun-at-north-pole",
        what: "a sun in the top row",
        probe: sky_with_suns(LatLong, w, h, 1e-3, &[(17, 0, 1e6)]),
    });
    cases.push(Case {
        name: "sun-at-south-pole",
        what: "a sun in the bottom row",
        probe: sky_with_suns(LatLong, w, h, 1e-3, &[(400, h - 1, 1e6)]),
    });
    cases.push(Case {
        name: "two-equal-suns",
        what: "two suns of equal power on opposite sides",
        probe: sky_with_suns(LatLong, w, h, 1e-3, &[(128, 128, 1e5), (384, 128, 1e5)]),
    });
    cases.push(Case { name: "all-black", what: "every pixel 0", probe: sky_with_suns(LatLong, w, h, 0.0, &[]) });
    cases.push(Case { name: "constant", what: "every pixel 1", probe: sky_with_suns(LatLong, w, h, 1.0, &[]) });
    let mut ring = sky_with_suns(LatLong, w, h, 0.0, &[]);
    (0..w).for_each(|x| ring.pixels[60 * w + x] = [2.0; 3]);
    cases.push(Case { name: "one-pixel-ring", what: "zeros but one full row (a ring of latitude)", probe: ring });
    let mut meridian = sky_with_suns(LatLong, w, h, 0.0, &[]);
    (0..h).for_each(|y| meridian.pixels[y * w + 200] = [2.0; 3]);
    cases.push(Case {
        name: "one-pixel-meridian",
        what: "zeros but one column (half a great circle)",
        probe: meridian,
    });
    let mut wide = sky_with_suns(LatLong, w, h, 1e-30, &[]);
    (0..w * h).step_by(7).for_each(|i| wide.pixels[i] = [1e30; 3]);
    cases.push(Case {
        name: "1e-30-beside-1e30",
        what: "values of 1e-30 and 1e30 interleaved (f32 sums overflow)",
        probe: wide,
    });
    cases.push(Case {
        name: "1x1",
        what: "a single pixel (2:1 rule fails: 1:1 is angular)",
        probe: sky_with_suns(Angular, 1, 1, 1.0, &[]),
    });
    cases.push(Case {
        name: "2x1",
        what: "two pixels, lat-long",
        probe: sky_with_suns(LatLong, 2, 1, 1.0, &[(0, 0, 3.0)]),
    });
    cases.push(Case {
        name: "1x2",
        what: "one column of two pixels, lat-long by --layout",
        probe: sky_with_suns(LatLong, 1, 2, 1.0, &[]),
    });
    cases.push(Case {
        name: "tiny-4x2-many-lights",
        what: "8 pixels, more lights asked than pixels",
        probe: sky_with_suns(LatLong, 4, 2, 1.0, &[(1, 1, 5.0)]),
    });
    cases.push(Case {
        name: "five-nonzero-pixels",
        what: "zeros but 5 pixels: more lights asked than non-zero pixels",
        probe: sky_with_suns(
            LatLong,
            64,
            32,
            0.0,
            &[(1, 1, 1.0), (10, 5, 2.0), (20, 20, 3.0), (40, 30, 4.0), (63, 31, 5.0)],
        ),
    });
    let mut outside = sky_with_suns(Angular, 64, 64, 0.0, &[]);
    outside.pixels[0] = [100.0; 3];
    outside.pixels[63] = [100.0; 3];
    cases.push(Case {
        name: "angular-light-outside-circle",
        what: "an angular map lit only outside its circle",
        probe: outside,
    });
    cases.push(Case {
        name: "angular-sun",
        what: "an angular map with a 1e6 sun",
        probe: sky_with_suns(Angular, 256, 256, 1e-3, &[(140, 90, 1e3)]),
    });
    cases.push(Case {
        name: "half-saturated-sun",
        what: "a sun clipped at 65504, the largest half float",
        probe: sky_with_suns(LatLong, w, h, 0.5, &[(300, 80, 65504.0), (301, 80, 65504.0)]),
    });
    cases
}
