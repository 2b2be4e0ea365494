//! Issue 12: the options around the cut (`fit::Options`: horizon first,
//! seam rolled away, Lloyd after the cut), the variance tables, and choosing the
//! count by `--max-error`. docs/fidelity.md has the measured tables.

mod common;

use common::*;
use glam::DVec3;
use probecut::budget::{CHECK_NORMALS, fewest_lights};
use probecut::fit::{self, Options};
use probecut::lights::{self, Conversion, Intensity};
use probecut::partition::{self, Domain, EnergyGrid, Method};
use probecut::probe::Probe;
use probecut::probe::read::{LayoutChoice, read_probe};
use probecut::synthetic::stability_cases;

fn case(name: &str) -> Probe {
    stability_cases().into_iter().find(|c| c.name == name).unwrap().probe
}

/// The default options (docs/fidelity.md).
const BEST: Options = Options::DEFAULT;

/// Every combination of the options (Lloyd with few iterations, to keep it quick).
fn every_option() -> Vec<Options> {
    let mut all = Vec::new();
    for method in [Method::MedianCut, Method::Variance] {
        for horizon in [false, true] {
            for seam in [false, true] {
                for lloyd in [0, 3] {
                    all.push(Options { method, horizon, seam, lloyd });
                }
            }
        }
    }
    all
}

fn quarry_pair() -> Vec<Probe> {
    ["quarry_01_latlong.hdr", "quarry_01_angular_derived.hdr"]
        .iter()
        .map(|n| read_probe(&shipped(n), LayoutChoice::Auto).unwrap().0)
        .collect()
}

fn shared() -> Vec<(String, Probe)> {
    let dir = shared_probes();
    shared_probe_names()
        .into_iter()
        .map(|n| (n.clone(), read_probe(&dir.join(&n), LayoutChoice::Auto).unwrap().0))
        .collect()
}

/// The lights plus what was left out equal a plain pixel sum of the probe.
fn assert_books(c: &Conversion, probe: &Probe, what: &str) {
    let naive = naive_power(probe);
    let kept = c.lights.iter().fold([0.0; 3], |a, l| probecut::color::add(a, l.power));
    let sum = c.left_out.iter().fold(kept, |a, l| probecut::color::add(a, l.power));
    for ch in 0..3 {
        assert!(rel(sum[ch], naive[ch]) < 1e-9, "{what} ch{ch}: {} vs {}", sum[ch], naive[ch]);
        assert!(rel(kept[ch], c.lights_power[ch]) < 1e-12, "{what}: lights_power is the lights' sum");
    }
    assert!(c.lights.iter().all(|l| l.direction.is_finite() && (l.direction.length() - 1.0).abs() < 1e-9));
    assert!(c.lights.iter().all(|l| l.rgb.iter().all(|v| v.is_finite()) && l.solid_angle.is_finite()));
}

/// With nothing on, `fit::convert` is today's median cut, bit for bit.
#[test]
fn no_options_is_todays_median_cut() {
    for probe in quarry_pair() {
        let grid = EnergyGrid::new(&probe, Domain::Sphere);
        for n in [1, 16, 64, 100] {
            let a = lights::convert(&grid, n, Intensity::Sum);
            let b = fit::convert(&grid, n, Intensity::Sum, &Options::MEDIAN_CUT);
            assert_eq!(a.lights, b.lights);
            assert_eq!(a.partition.regions, b.partition.regions);
            assert_eq!(a.lights_power.map(f64::to_bits), b.lights_power.map(f64::to_bits));
        }
    }
}

/// Every option keeps exact books (1e-9 against a plain pixel sum), on both
/// layouts, over the sphere and a hemisphere, and on the extreme maps.
#[test]
fn every_option_keeps_exact_books() {
    let mut probes: Vec<(String, Probe)> =
        quarry_pair().into_iter().enumerate().map(|(i, p)| (format!("quarry {i}"), p)).collect();
    for name in ["sun-on-seam", "sun-1e9", "two-equal-suns", "five-nonzero-pixels", "angular-sun"] {
        probes.push((name.to_string(), case(name)));
    }
    for (name, probe) in &probes {
        for domain in [Domain::Sphere, Domain::Hemisphere(DVec3::new(0.1, 1.0, -0.2).normalize())] {
            let grid = EnergyGrid::new(probe, domain);
            for o in every_option() {
                for n in [1, 7, 64] {
                    let c = fit::convert(&grid, n, Intensity::Sum, &o);
                    assert!(c.lights.len() <= n);
                    assert_books(&c, probe, &format!("{name} {domain:?} {} n={n}", o.label()));
                }
            }
        }
    }
}

/// The same lights on any number of threads.
#[test]
fn options_are_deterministic_on_any_thread_count() {
    let probe = &quarry_pair()[0];
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let grid = EnergyGrid::new(probe, Domain::Sphere);
            let mut all = Vec::new();
            for o in [BEST, Options { seam: true, lloyd: 4, ..Options::MEDIAN_CUT }] {
                all.extend(fit::convert(&grid, 37, Intensity::Sum, &o).lights);
            }
            all
        })
    };
    assert_eq!(run(1), run(3));
}

/// With the horizon cut first, no light sits on the other side of the horizon
/// from its region (and, after Lloyd, from its cell), on every shared probe.
#[test]
fn horizon_keeps_every_light_on_its_side() {
    let mut probes = shared();
    probes.extend(quarry_pair().into_iter().map(|p| ("quarry".to_string(), p)));
    for (name, probe) in &probes {
        let grid = EnergyGrid::new(probe, Domain::Sphere);
        let row = partition::horizon::horizon_row(&grid);
        for o in [Options { horizon: true, ..Options::MEDIAN_CUT }, BEST] {
            for n in [16, 64] {
                let c = fit::convert(&grid, n, Intensity::Sum, &o);
                for l in &c.lights {
                    let upper = l.region.y1 <= row;
                    assert!(upper || l.region.y0 >= row, "{name} {}: {:?} straddles", o.label(), l.region);
                    assert_eq!(l.direction.y > 0.0, upper, "{name} {} n={n}: {:?}", o.label(), l.direction);
                }
            }
        }
    }
}

/// `sun-on-seam`: rolled, the sun is one region's until a cut goes through it:
/// with variance cuts one light holds it at n = 1 and 2 (median cut halves any
/// two-pixel sun by energy from n = 2 on, seam or not: docs/fidelity.md), and the
/// boxes come back in the probe's columns, wrapping over the seam.
#[test]
fn the_seam_is_rolled_away() {
    let probe = case("sun-on-seam");
    let grid = EnergyGrid::new(&probe, Domain::Sphere);
    assert_eq!(fit::seam::darkest_column(&grid), Some(1));
    let sun = (probe.layout.direction_at(0.5, 100.5, 512, 256).unwrap()
        + probe.layout.direction_at(511.5, 100.5, 512, 256).unwrap())
    .normalize();
    let o = Options { method: Method::Variance, seam: true, ..Options::MEDIAN_CUT };
    for n in [1, 2] {
        let c = fit::convert(&grid, n, Intensity::Sum, &o);
        assert!(c.lights[0].energy_fraction > 0.999, "n={n}: {}", c.lights[0].energy_fraction);
        assert!(angle_deg(c.lights[0].direction, sun) < 0.5, "n={n}");
        let r = c.lights[0].region;
        assert!(r.x1 > grid.width && r.x0 < grid.width, "n={n}: {r:?} should wrap over the seam");
        let parts = r.wrapped_parts(grid.width);
        assert_eq!(parts.iter().map(|p| p.width()).sum::<usize>(), r.width());
    }
    // Without the roll the seam is a cut from the start: two half lights.
    let c = fit::convert(&grid, 2, Intensity::Sum, &Options { method: Method::Variance, ..Options::MEDIAN_CUT });
    assert!(c.lights[0].energy_fraction < 0.51);
}

/// Lloyd's cells keep their starting box for the outputs and carry their own
/// solid angle, which sums to the sphere's.
#[test]
fn lloyd_cells_carry_their_solid_angle() {
    for probe in quarry_pair() {
        let grid = EnergyGrid::new(&probe, Domain::Sphere);
        let cut = fit::convert(&grid, 32, Intensity::Sum, &Options::MEDIAN_CUT);
        let relaxed = fit::convert(&grid, 32, Intensity::Sum, &Options { lloyd: 8, ..Options::MEDIAN_CUT });
        let total: f64 = relaxed.lights.iter().map(|l| l.solid_angle).sum();
        let sphere: f64 = cut.lights.iter().map(|l| l.solid_angle).sum();
        assert!(rel(total, sphere) < 1e-9 || probe.layout == probecut::probe::Layout::Angular);
        assert!((total - 4.0 * std::f64::consts::PI).abs() < 1e-6, "{total}");
        let boxes: Vec<_> = cut.lights.iter().map(|l| l.region).collect();
        assert!(relaxed.lights.iter().all(|l| boxes.contains(&l.region)));
        assert_ne!(cut.lights, relaxed.lights);
    }
}

/// `--max-error` with the default options: on every shared probe the error
/// reached is under the bound and the count is at most 1.5 times the smallest
/// count of a full sweep (with the same options) that meets it.
#[test]
fn max_error_finds_a_count_near_the_smallest() {
    use probecut::render::check::IrradianceTarget;
    let bound = 0.03;
    let mut probes = shared();
    probes.extend(quarry_pair().into_iter().map(|p| ("quarry".to_string(), p)));
    for (name, probe) in &probes {
        let grid = EnergyGrid::new(probe, Domain::Sphere);
        let chosen = fewest_lights(&grid, 256, Intensity::Sum, &Options::DEFAULT, bound, CHECK_NORMALS);
        assert!(chosen.met && chosen.error.rel_rms < bound, "{name}: {:?}", chosen.error);
        assert_eq!(chosen.conversion.partition.requested, chosen.n);
        let target = IrradianceTarget::new(probe, CHECK_NORMALS, Domain::Sphere);
        let smallest = (1..=chosen.n)
            .find(|&n| target.error(&fit::convert(&grid, n, Intensity::Sum, &Options::DEFAULT).lights).rel_rms < bound)
            .unwrap();
        eprintln!(
            "{name}: chose {} ({:.3}%), smallest {smallest}, {} tried",
            chosen.n,
            100.0 * chosen.error.rel_rms,
            chosen.tried
        );
        assert!(chosen.n as f64 <= 1.5 * smallest as f64, "{name}: {} vs smallest {smallest}", chosen.n);
    }
    // A bound no count within the budget meets: the budget, marked as not met.
    let quarry = quarry_pair().remove(0);
    let grid = EnergyGrid::new(&quarry, Domain::Sphere);
    let chosen = fewest_lights(&grid, 4, Intensity::Sum, &Options::DEFAULT, 1e-6, CHECK_NORMALS);
    assert!(!chosen.met);
    assert_eq!(chosen.n, 4);
}

/// The point of the issue, on the check's scene at test size (64x48, 256 spp):
/// the recommended options render no worse than median cut at 16 and 64 lights
/// on any shared probe, the reference's noise removed.
#[test]
fn recommended_options_render_no_worse_than_median_cut() {
    use probecut::render::check::{compare, default_cache_dir, reference};
    use probecut::render::{Progress, scene::Scene};
    let mut scene = Scene::preset("sphere-on-plane").unwrap();
    (scene.camera.width, scene.camera.height) = (64, 48);
    let progress = Progress::hidden();
    for (name, probe) in shared() {
        let mut notes = Vec::new();
        let reference = reference(&probe, &scene, 256, 0, default_cache_dir().as_deref(), &progress, &mut notes);
        let grid = EnergyGrid::new(&probe, Domain::Sphere);
        for n in [16, 64] {
            let error = |o: &Options| {
                let c = fit::convert(&grid, n, Intensity::Sum, o);
                let e = compare(&probe, &c.lights, &scene, reference.clone(), Domain::Sphere, &progress, vec![]).image;
                e.denoised()
            };
            let (today, best) = (error(&Options::MEDIAN_CUT), error(&BEST));
            eprintln!("{name} n={n}: median cut {:.2}%, {} {:.2}%", 100.0 * today, BEST.label(), 100.0 * best);
            assert!(best <= today + 1e-3, "{name} n={n}: {best} vs {today}");
        }
    }
}

/// The flags: `--lloyd K --max-error E` make the lights, name the outputs (by
/// what differs from the default), record the settings and say what count was
/// chosen; without flags the settings record the default (variance, horizon,
/// Lloyd 16), and `--method median-cut --horizon off --lloyd 0` is today's
/// median cut, named and recorded as such.
#[test]
fn convert_flags_reach_the_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let p = shipped("quarry_01_latlong.hdr");
    let run = |extra: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_probecut"))
            .args(["convert", p.to_str().unwrap(), "--no-check", "-n", "64", "--out-dir"])
            .arg(dir.path())
            .args(extra)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let json = |stem: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.path().join(format!("{stem}.json"))).unwrap()).unwrap()
    };
    let stderr = run(&["--method", "variance", "--horizon", "--seam", "off", "--lloyd", "8", "--max-error", "0.05"]);
    assert!(stderr.contains("--max-error 0.05: "), "{stderr}");
    let j = json("quarry_01_latlong-64-no-seam-lloyd8-max-error");
    assert_eq!(j["settings"]["horizon"], true);
    assert_eq!(j["settings"]["lloyd"], 8);
    assert!(j["settings"].get("seam").is_none());
    let n = j["lights"].as_array().unwrap().len();
    assert!((1..64).contains(&n), "{n} lights");
    let pbrt = std::fs::read_to_string(dir.path().join("quarry_01_latlong-64-no-seam-lloyd8-max-error.pbrt")).unwrap();
    assert!(pbrt.contains("# settings: --method variance --intensity sum --horizon on --seam off --lloyd 8"), "{pbrt}");
    // A bare --seam is the default's on.
    run(&["--seam"]);
    assert_eq!(json("quarry_01_latlong-64")["settings"]["seam"], true);
    run(&[]);
    let default = json("quarry_01_latlong-64");
    assert_eq!(default["settings"]["method"], "variance");
    assert_eq!(default["settings"]["horizon"], true);
    assert_eq!(default["settings"]["lloyd"], 16);
    assert_eq!(default["settings"]["seam"], true);
    // Each refinement off by its own flag; all off is Debevec's median cut.
    run(&["--method", "median", "--horizon", "off", "--seam", "off", "--lloyd", "0"]);
    let median = json("quarry_01_latlong-64-median-cut-no-horizon-cut-no-seam-lloyd0");
    assert_eq!(median["settings"]["method"], "median-cut");
    for key in ["horizon", "seam", "lloyd"] {
        assert!(median["settings"].get(key).is_none(), "{key} in median cut's settings");
    }
    let pbrt =
        std::fs::read_to_string(dir.path().join("quarry_01_latlong-64-median-cut-no-horizon-cut-no-seam-lloyd0.pbrt"))
            .unwrap();
    assert!(
        pbrt.contains("# settings: --method median-cut --intensity sum --horizon off --seam off --lloyd 0"),
        "{pbrt}"
    );
    let probe = read_probe(&p, LayoutChoice::Auto).unwrap().0;
    let today = lights::convert(&EnergyGrid::new(&probe, Domain::Sphere), 64, Intensity::Sum);
    let written = median["lights"].as_array().unwrap();
    assert_eq!(written.len(), today.lights.len());
    for (w, l) in written.iter().zip(&today.lights) {
        // The flags reach Options::MEDIAN_CUT (bit for bit against lights::convert: no_options_is_todays_median_cut).
        assert_eq!(w["region"]["x0"], l.region.x0);
        assert_eq!(w["region"]["y1"], l.region.y1);
        for (got, want) in w["rgb"].as_array().unwrap().iter().zip(l.rgb) {
            assert!(rel(got.as_f64().unwrap(), want) < 1e-12, "median cut's lights");
        }
    }
}

/// `sun-on-seam` with the default, which rolls the seam away (issue 12: one light
/// holds the sun from n = 1 on): the roll keeps the two-pixel sun in one region, and
/// Lloyd's cells, which know no seam, keep it in one cell at every count. Without
/// the roll (`--seam off`) the seam is a cut from n = 3 on (the horizon cut comes
/// first): two half lights.
#[test]
fn sun_on_seam_is_one_light_with_the_default_and_the_seam_roll() {
    let probe = case("sun-on-seam");
    let grid = EnergyGrid::new(&probe, Domain::Sphere);
    let sun = (probe.layout.direction_at(0.5, 100.5, 512, 256).unwrap()
        + probe.layout.direction_at(511.5, 100.5, 512, 256).unwrap())
    .normalize();
    let rolled = Options::DEFAULT;
    assert!(rolled.seam, "the default rolls the seam away");
    for n in [1, 2, 3, 4, 5, 7, 8, 16, 33, 64] {
        let c = fit::convert(&grid, n, Intensity::Sum, &rolled);
        assert!(c.lights[0].energy_fraction > 0.999, "n={n}: {}", c.lights[0].energy_fraction);
        assert!(angle_deg(c.lights[0].direction, sun) < 0.5, "n={n}");
        assert_books(&c, &probe, &format!("sun-on-seam n={n}"));
    }
    let c = fit::convert(&grid, 3, Intensity::Sum, &Options { seam: false, ..Options::DEFAULT });
    assert!(c.lights[0].energy_fraction < 0.51, "{}", c.lights[0].energy_fraction);
}
