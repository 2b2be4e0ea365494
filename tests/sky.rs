//! Sun and sky (issue 11): compact sources, the residual, the equal-area map and
//! SH9 irradiance, on synthetic suns with known answers and on the shared probes.

mod common;

use common::*;
use glam::DVec3;
use probecut::probe::read::{LayoutChoice, read_probe};
use probecut::probe::{Layout, Probe, luminance};
use probecut::sky::equal_area::{self, EqualAreaMap};
use probecut::sky::sh::Irradiance;
use probecut::sky::sources::{self, Extraction, Options};
use std::f64::consts::PI;

/// The sun's angular diameter (degrees).
const SUN: f64 = 0.53;

/// A smooth, coloured sky: brighter up, a gentle azimuthal gradient, never zero.
fn smooth_sky(d: DVec3) -> [f64; 3] {
    let base = 1.0 + 0.5 * d.y + 0.2 * d.x;
    [0.6 * base, 0.8 * base, 1.0 * base]
}

/// A disc on the sky: centre, angular diameter (degrees), radiance.
struct Disc {
    centre: DVec3,
    diameter: f64,
    radiance: [f64; 3],
}

/// `probe`'s pixel-exact answer for one disc: the power it added over the sky.
struct Truth {
    power: [f64; 3],
}

/// The fraction of pixel `(x, y)`'s solid angle inside `disc` (64 x 64 sub-samples
/// weighted by the layout's Jacobian), 0 or 1 where the pixel is clearly outside
/// or inside.
fn coverage(layout: Layout, w: usize, h: usize, x: usize, y: usize, disc: &Disc, pitch: f64) -> f64 {
    let Some(d) = layout.pixel_direction(x, y, w, h) else { return 0.0 };
    let rho = 0.5 * disc.diameter.to_radians();
    let a = angle(d, disc.centre);
    if a > rho + 1.5 * pitch {
        return 0.0;
    }
    if a < rho - 1.5 * pitch {
        return 1.0;
    }
    let k = 64;
    let (mut inside, mut total) = (0.0, 0.0);
    for j in 0..k {
        for i in 0..k {
            let px = x as f64 + (i as f64 + 0.5) / k as f64;
            let py = y as f64 + (j as f64 + 0.5) / k as f64;
            let Some(s) = layout.direction_at(px, py, w, h) else { continue };
            let jac = layout.jacobian_at(px, py, w, h);
            total += jac;
            if angle(s, disc.centre) < rho {
                inside += jac;
            }
        }
    }
    if total > 0.0 { inside / total } else { 0.0 }
}

fn angle(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

/// A `w x h` probe of the smooth sky with `discs` painted on it (each pixel: sky
/// where uncovered, the disc's radiance where covered), and each disc's true power.
fn sky_with_discs(layout: Layout, w: usize, h: usize, discs: &[Disc]) -> (Probe, Vec<Truth>) {
    let mut probe = Probe { width: w, height: h, layout, pixels: vec![[0.0; 3]; w * h] };
    let pitch = match layout {
        Layout::LatLong => PI / h as f64,
        Layout::Angular => 2.0 * PI / w as f64,
    };
    let mut truths: Vec<Truth> = discs.iter().map(|_| Truth { power: [0.0; 3] }).collect();
    for y in 0..h {
        for x in 0..w {
            let Some(d) = layout.pixel_direction(x, y, w, h) else { continue };
            let sky = smooth_sky(d);
            let mut l = sky;
            let dw = layout.pixel_solid_angle(x, y, w, h);
            for (disc, truth) in discs.iter().zip(&mut truths) {
                let c = coverage(layout, w, h, x, y, disc, pitch);
                if c > 0.0 {
                    for ch in 0..3 {
                        let v = sky[ch] * (1.0 - c) + disc.radiance[ch] * c;
                        // The power the disc adds, from the stored f32 value.
                        truth.power[ch] += (v as f32 as f64 - sky[ch] as f32 as f64) * dw;
                        l[ch] = v;
                    }
                }
            }
            probe.pixels[y * w + x] = l.map(|v| v as f32);
        }
    }
    (probe, truths)
}

/// Direction of polar angle `theta` from +Y and azimuth `phi` from -Z towards +X (degrees).
fn dir(theta: f64, phi: f64) -> DVec3 {
    probecut::probe::layout::latlong_direction(phi.to_radians(), theta.to_radians())
}

/// A sun of `ratio` times the sky at its centre.
fn sun_at(centre: DVec3, ratio: f64) -> Disc {
    let s = smooth_sky(centre);
    let y = luminance(s);
    Disc { centre, diameter: SUN, radiance: [ratio * y * 1.05, ratio * y, ratio * y * 0.9] }
}

/// The twelve places of the issue: the centre, the seam (twice), 2 degrees from each
/// pole, the angular rim (2 and 10 degrees from +Z), and five in between.
fn places() -> Vec<(&'static str, DVec3)> {
    vec![
        ("centre", dir(90.0, 0.0)),
        ("seam", dir(90.0, 180.0)),
        ("seam-40", dir(40.0, -180.0)),
        ("north-2", dir(2.0, 30.0)),
        ("south-2", dir(178.0, -100.0)),
        ("rim-2", dir(90.0, 178.0)),
        ("rim-10", dir(80.0, -175.0)),
        ("t60-p37", dir(60.0, 37.0)),
        ("t120-p90", dir(120.0, 90.0)),
        ("t30-m120", dir(30.0, -120.0)),
        ("t85-m60", dir(85.0, -60.0)),
        ("t150-p170", dir(150.0, 170.0)),
    ]
}

/// The books: residual + sources = probe per channel, to 1e-9 of the probe's power,
/// with every sum a plain loop.
fn assert_books_balance(probe: &Probe, split: &Extraction, what: &str) {
    let whole = naive_power(probe);
    let residual = naive_power(&split.residual);
    let sources = split.sources_power();
    for c in 0..3 {
        let err = (residual[c] + sources[c] + 0.0 - whole[c] - split.added[c]).abs() / whole[c].abs().max(1e-300);
        assert!(
            err < 1e-9,
            "{what}: channel {c}: residual {} + sources {} against {}",
            residual[c],
            sources[c],
            whole[c]
        );
    }
}

/// One sun: exactly one source, direction within 0.05 degree, power within 0.5%,
/// diameter within 10%, books balanced. Returns (direction error deg, power error, diameter error).
fn check_one_sun(layout: Layout, w: usize, h: usize, place: &str, centre: DVec3, ratio: f64) -> (f64, f64, f64) {
    let what = format!("{layout:?} {w}x{h} {place} ratio {ratio:e}");
    let sun = sun_at(centre, ratio);
    let (probe, truth) = sky_with_discs(layout, w, h, &[sun]);
    let split = sources::extract(&probe, &Options::default());
    assert_eq!(split.sources.len(), 1, "{what}: {:#?}", split.summary());
    let s = &split.sources[0];
    let dir_err = angle(s.direction, centre).to_degrees();
    let power_err = rel(luminance(s.power), luminance(truth[0].power));
    let diameter_err = rel(s.angular_diameter.to_degrees(), SUN);
    assert!(dir_err < 0.05, "{what}: direction off by {dir_err} degrees");
    assert!(power_err < 5e-3, "{what}: power off by {power_err}");
    assert!(diameter_err < 0.1, "{what}: diameter {} degrees", s.angular_diameter.to_degrees());
    assert_books_balance(&probe, &split, &what);
    eprintln!(
        "{what}: direction {dir_err:.4} deg, power {power_err:.2e}, diameter {:.4} deg (range {:.3}..{:.3}, {} px)",
        s.angular_diameter.to_degrees(),
        s.disc.range.0.to_degrees(),
        s.disc.range.1.to_degrees(),
        s.pixels.len()
    );
    (dir_err, power_err, diameter_err)
}

/// The largest errors of a set of cases, for `docs/sky.md`.
fn print_worst(what: &str, errors: &[(f64, f64, f64)]) {
    let worst = |f: fn(&(f64, f64, f64)) -> f64| errors.iter().map(f).fold(0.0, f64::max);
    eprintln!(
        "{what}: worst direction {:.4} deg, power {:.2e}, diameter {:.3}",
        worst(|e| e.0),
        worst(|e| e.1),
        worst(|e| e.2)
    );
}

/// Both ratios at the twelve places on one map size.
fn twelve_places(layout: Layout, w: usize, h: usize) {
    let mut errors = Vec::new();
    for (place, centre) in places() {
        for ratio in [1e4, 1e6] {
            errors.push(check_one_sun(layout, w, h, place, centre, ratio));
        }
    }
    print_worst(&format!("{layout:?} {w}x{h}"), &errors);
}

#[test]
fn one_sun_at_twelve_places_latlong_1k() {
    twelve_places(Layout::LatLong, 1024, 512);
}

#[test]
fn one_sun_at_twelve_places_angular_1k() {
    twelve_places(Layout::Angular, 1024, 1024);
}

#[test]
fn one_sun_latlong_2k_and_4k() {
    let mut errors = Vec::new();
    for (w, h) in [(2048, 1024), (4096, 2048)] {
        for (place, centre) in places().into_iter().step_by(3) {
            errors.push(check_one_sun(Layout::LatLong, w, h, place, centre, 1e4));
        }
    }
    print_worst("lat-long 2k and 4k", &errors);
}

#[test]
fn one_sun_latlong_8k() {
    check_one_sun(Layout::LatLong, 8192, 4096, "seam", dir(90.0, 180.0), 1e6);
}

#[test]
fn two_suns_give_two_sources() {
    let (a, b) = (dir(50.0, 20.0), dir(70.0, -140.0));
    let (probe, truth) = sky_with_discs(Layout::LatLong, 1024, 512, &[sun_at(a, 1e5), sun_at(b, 1e4)]);
    let split = sources::extract(&probe, &Options::default());
    assert_eq!(split.sources.len(), 2, "{:#?}", split.summary());
    // Brightest first.
    assert!(angle(split.sources[0].direction, a).to_degrees() < 0.05);
    assert!(angle(split.sources[1].direction, b).to_degrees() < 0.05);
    assert!(rel(luminance(split.sources[0].power), luminance(truth[0].power)) < 5e-3);
    assert!(rel(luminance(split.sources[1].power), luminance(truth[1].power)) < 5e-3);
    assert_books_balance(&probe, &split, "two suns");
}

#[test]
fn a_sun_and_three_lamps_give_four_sources() {
    let lamp = |centre: DVec3, diameter: f64| Disc { centre, diameter, radiance: [2000.0, 1800.0, 1500.0] };
    let discs = [
        sun_at(dir(40.0, 60.0), 1e5),
        lamp(dir(10.0, -30.0), 2.0),
        lamp(dir(15.0, 150.0), 3.0),
        lamp(dir(100.0, -90.0), 1.5),
    ];
    let (probe, truth) = sky_with_discs(Layout::LatLong, 1024, 512, &discs);
    let split = sources::extract(&probe, &Options::default());
    assert_eq!(split.sources.len(), 4, "{:#?}", split.summary());
    for (disc, t) in discs.iter().zip(&truth) {
        let s = split
            .sources
            .iter()
            .min_by(|a, b| angle(a.direction, disc.centre).total_cmp(&angle(b.direction, disc.centre)))
            .unwrap();
        assert!(angle(s.direction, disc.centre).to_degrees() < 0.05, "{:?}", disc.centre);
        assert!(rel(luminance(s.power), luminance(t.power)) < 5e-3);
        assert!(rel(s.angular_diameter.to_degrees(), disc.diameter) < 0.1, "{}", s.angular_diameter.to_degrees());
    }
    assert_books_balance(&probe, &split, "sun and lamps");
}

#[test]
fn an_overcast_sky_has_no_source() {
    let (probe, _) = sky_with_discs(Layout::LatLong, 1024, 512, &[]);
    let split = sources::extract(&probe, &Options::default());
    assert!(split.sources.is_empty());
    assert!(split.none_reason.as_deref().is_some_and(|r| r.contains("no compact source")));
    assert!(split.clipped.is_none());
    assert_eq!(split.residual.pixels, probe.pixels);
}

/// A large bright region (a 30-degree window, 1.7% of the sphere) is never a
/// source, nor are pieces of its edge.
#[test]
fn a_large_bright_region_is_not_a_source() {
    let window = Disc { centre: dir(80.0, 30.0), diameter: 30.0, radiance: [500.0; 3] };
    let (probe, _) = sky_with_discs(Layout::LatLong, 1024, 512, &[window]);
    let split = sources::extract(&probe, &Options::default());
    assert!(split.sources.is_empty(), "{:#?}", split.summary());
}

/// A sun clipped to a flat plateau is flagged; restoring it to a given illuminance
/// makes it exactly that bright and books the added power.
#[test]
fn a_clipped_sun_is_flagged_and_restored() {
    let centre = dir(60.0, 20.0);
    let sun = Disc { centre, diameter: 2.0, radiance: [20.0; 3] };
    let (mut probe, _) = sky_with_discs(Layout::LatLong, 1024, 512, &[sun]);
    // Clip at 20: the disc becomes a plateau only ~15 times its sky.
    probe.pixels.iter_mut().for_each(|p| p.iter_mut().for_each(|v| *v = v.min(20.0)));
    let mut split = sources::extract(&probe, &Options::default());
    let clipped = split.clipped.clone().expect("flagged");
    assert!(angle(clipped.direction, centre).to_degrees() < 1.0);
    assert!(clipped.plateau_pixels >= 4, "{clipped:?}");
    let said = sources::restore_clipped_sun(&mut split, sources::Restore::Illuminance(1000.0)).unwrap();
    assert!(said.contains("restored"), "{said}");
    // The flag names its source after the re-sort (brightest first).
    let s = &split.sources[split.clipped.as_ref().and_then(|c| c.source).expect("the clipped sun's source")];
    assert!(angle(s.direction, centre).to_degrees() < 1.0);
    assert!(rel(s.energy, 1000.0) < 1e-12);
    assert_books_balance(&probe, &split, "restored");
}

/// A hot pixel lands in the same direction in the lat-long map and in the equal-area
/// map (energy centroid of the map within half a lat-long pixel), and the map holds
/// the same energy within 1e-6.
#[test]
fn equal_area_map_keeps_direction_and_energy() {
    for (layout, w, h) in [(Layout::LatLong, 1024, 512), (Layout::Angular, 512, 512)] {
        for (x, y) in [(614, 227), (0, 100), (1023, 3), (300, 500), (250, 255), (100, 250)] {
            if x >= w || y >= h || layout.pixel_solid_angle(x, y, w, h) == 0.0 {
                continue;
            }
            let mut probe = constant(layout, w, h, [0.0; 3]);
            probe.pixels[y * w + x] = [1e4, 2e4, 3e4];
            let n = equal_area::default_size(&probe);
            let map = equal_area::resample(&probe, n, equal_area::default_supersampling(&probe, n));
            let want = layout.pixel_direction(x, y, w, h).unwrap();
            let got = energy_centroid(&map);
            let half_pixel = 0.5 * PI / h as f64 * if layout == Layout::Angular { 2.0 } else { 1.0 };
            assert!(angle(got, want) < half_pixel, "{layout:?} ({x},{y}): {} deg", angle(got, want).to_degrees());
            let (a, b) = (naive_power(&probe), map.power());
            (0..3).for_each(|c| assert!(rel(a[c], b[c]) < 1e-6, "{layout:?} ({x},{y})"));
        }
    }
}

fn energy_centroid(map: &EqualAreaMap) -> DVec3 {
    let mut m = DVec3::ZERO;
    for j in 0..map.size {
        for i in 0..map.size {
            m += map.direction(i, j) * luminance(map.pixels[j * map.size + i].map(f64::from));
        }
    }
    m.normalize()
}

/// SH9 against the exact irradiance on 1000 normals: (mean relative error of the
/// luminance irradiance, min SH value of any channel). Normals that receive less
/// than 1% of the mean irradiance (the dark side of the spot probe) are left out
/// of the mean: there is no light there to err on.
fn sh_error(probe: &Probe) -> (f64, f64) {
    let (relative, _, lowest) = sh_errors(probe);
    (relative, lowest)
}

/// [`sh_error`]'s figures and the mean absolute error over the mean irradiance
/// (which dark normals do not dominate): (relative, normalised, lowest).
fn sh_errors(probe: &Probe) -> (f64, f64, f64) {
    Irradiance::of(probe).luminance_errors(probe, &sphere_directions(1000))
}

#[test]
fn sh9_of_a_smooth_sky_is_within_one_percent() {
    let (probe, _) = sky_with_discs(Layout::LatLong, 512, 256, &[]);
    let (mean, lowest) = sh_error(&probe);
    assert!(mean < 0.01, "{mean}");
    assert!(lowest >= 0.0);
}

/// The residual of a sunny sky is smooth again: SH9 within 1% once the sun is cut
/// out, and far from it with the sun in.
#[test]
fn sh9_needs_the_sun_removed() {
    let (probe, _) = sky_with_discs(Layout::LatLong, 512, 256, &[sun_at(dir(45.0, 30.0), 1e5)]);
    let split = sources::extract(&probe, &Options::default());
    assert_eq!(split.sources.len(), 1);
    let (with_sun, low_full) = sh_error(&probe);
    let (residual, low_res) = sh_error(&split.residual);
    eprintln!("synthetic sun: SH9 mean error {with_sun:.4} with the sun, {residual:.5} without");
    assert!(residual < 0.01, "{residual}");
    assert!(with_sun > 5.0 * residual);
    assert!(low_full >= 0.0 && low_res >= 0.0);
}

/// The stability suite's extreme maps (single pixels, 1e30 beside 1e-30, black,
/// half-float-clipped, tiny): no panic, every number finite, the books balanced.
#[test]
fn extreme_maps_split_cleanly() {
    for case in probecut::synthetic::stability_cases() {
        let probe = &case.probe;
        let split = sources::extract(probe, &Options::default());
        for s in &split.sources {
            let numbers = [s.power[0], s.power[1], s.power[2], s.energy, s.share, s.solid_angle, s.angular_diameter];
            assert!(numbers.iter().all(|v| v.is_finite()), "{}: {s:?}", case.name);
            assert!(s.direction.is_finite(), "{}", case.name);
        }
        assert!(split.residual.pixels.iter().flatten().all(|v| v.is_finite()), "{}", case.name);
        if naive_power(probe).iter().all(|&p| p > 0.0 && p < 1e300) {
            assert_books_balance(probe, &split, case.name);
        }
        let sh = Irradiance::of(&split.residual);
        assert!(sh.coefficients.iter().flatten().all(|v| v.is_finite()), "{}", case.name);
        let n = equal_area::default_size(probe).min(64);
        let map = equal_area::resample(probe, n, 2);
        assert!(map.pixels.iter().flatten().all(|v| v.is_finite()), "{}", case.name);
    }
}

fn load(name: &str) -> Probe {
    let dir = shared_probes();
    read_probe(&dir.join(name), LayoutChoice::Auto).unwrap_or_else(|e| panic!("{name}: {e}")).0
}

/// The MANIFEST's brightest pixel of each sun probe.
const SUN_PROBES: &[(&str, usize, usize)] = &[
    ("quarry_01_latlong.hdr", 614, 227),
    ("quarry_01_angular_derived.hdr", 613, 481),
    ("pedestrian_overpass_latlong.hdr", 657, 248),
    ("venice_sunset_latlong.hdr", 614, 246),
    ("cedar_city_latlong.hdr", 608, 371),
    ("spruit_sunrise_latlong.hdr", 613, 233),
];

/// Every sun probe: one source where the MANIFEST has the brightest pixel, or a
/// clipped sun flagged there.
#[test]
fn sun_probes_give_their_sun_or_a_clipped_flag() {
    for &(name, x, y) in SUN_PROBES {
        let probe = load(name);
        let want = probe.direction(x, y).unwrap();
        let split = sources::extract(&probe, &Options::default());
        assert_books_balance(&probe, &split, name);
        let near = |d: DVec3| angle(d, want).to_degrees() < 1.0;
        let found = split.sources.iter().filter(|s| near(s.direction)).count();
        let flagged = split.clipped.as_ref().is_some_and(|c| near(c.direction));
        eprintln!("{name}: {:#?}", split.summary());
        assert!(found == 1 || flagged, "{name}: {:#?}", split.summary());
        if found == 1 && !flagged {
            // An unclipped sun is the only source of its sky.
            assert_eq!(split.sources.iter().filter(|s| s.share > 0.01).count(), 1, "{name}");
        }
    }
}

/// Interiors give lamps or nothing: every source compact (under 0.1% of the
/// sphere in pixels, a few degrees across), never a window or a large dim region.
#[test]
fn interiors_give_lamps_or_nothing() {
    for name in
        ["office_piz_latlong.exr", "royal_esplanade_latlong.hdr", "newport_loft_latlong.hdr", "grace_latlong.exr"]
    {
        let probe = load(name);
        let split = sources::extract(&probe, &Options::default());
        assert_books_balance(&probe, &split, name);
        eprintln!("{name}: {:#?}", split.summary());
        for s in &split.sources {
            assert!(s.pixel_solid_angle <= 0.001 * 4.0 * PI, "{name}");
            assert!(s.angular_diameter.to_degrees() < 7.5, "{name}");
            assert!(s.peak > 20.0 * luminance(s.sky.map(f64::from)), "{name}");
        }
    }
}
