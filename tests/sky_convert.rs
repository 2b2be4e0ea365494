//! `convert --sun` through the binary (issue 11): a synthetic sun probe gives one
//! source light with the sun's direction and power, the residual written as EXR
//! maps that read back with the residual's energy, the pbrt snippet's infinite
//! light, exact books, and `-n` counting sources and residual lights together.

mod common;

use assert_cmd::Command;
use common::*;
use glam::DVec3;
use probecut::probe::read::{LayoutChoice, read_image, read_probe};
use probecut::probe::{Layout, Probe};
use serde_json::Value;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

const W: usize = 256;
const H: usize = 128;
/// The sun: a 2 x 2 pixel block of this radiance over a sky of about 1.
const SUN: f32 = 2.0e5;
const SUN_PIXELS: [(usize, usize); 4] = [(90, 40), (91, 40), (90, 41), (91, 41)];

/// A smooth sky (brighter up) with the sun block, and the sun's true power and
/// energy-centroid direction: `sum (L - sky) dw` and `sum (L - sky) dw w`.
fn sun_probe() -> (Probe, [f64; 3], DVec3) {
    let mut probe = Probe { width: W, height: H, layout: Layout::LatLong, pixels: vec![[0.0; 3]; W * H] };
    for y in 0..H {
        let up = 1.0 - (y as f32 + 0.5) / H as f32;
        for x in 0..W {
            probe.pixels[y * W + x] = [0.5 + 0.3 * up, 0.6 + 0.3 * up, 0.8 + 0.3 * up];
        }
    }
    let (mut power, mut moment) = ([0.0; 3], DVec3::ZERO);
    for &(x, y) in &SUN_PIXELS {
        let sky = probe.pixels[y * W + x];
        let sun = [SUN, SUN * 0.9, SUN * 0.8];
        let dw = probe.solid_angle(x, y);
        for c in 0..3 {
            power[c] += (sun[c] as f64 - sky[c] as f64) * dw;
        }
        moment += (sun[1] as f64 - sky[1] as f64) * dw * probe.direction(x, y).unwrap();
        probe.pixels[y * W + x] = sun;
    }
    (probe, power, moment.normalize())
}

/// Convert the sun probe with `flags`; returns the output folder and the run's stderr.
fn convert(dir: &Path, flags: &[&str]) -> (PathBuf, String) {
    let input = dir.join("sun.pfm");
    if !input.exists() {
        let (probe, _, _) = sun_probe();
        write_pfm(&input, W, H, &probe.pixels);
    }
    let out = dir.join("out");
    let run = Command::cargo_bin("probecut")
        .unwrap()
        .arg("convert")
        .arg(&input)
        .args(["--layout", "latlong", "--frame", "probe", "--no-check", "--sun"])
        .args(flags)
        .arg("--out-dir")
        .arg(&out)
        .assert()
        .success();
    (out, String::from_utf8_lossy(&run.get_output().stderr).into_owned())
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn rgb(v: &Value) -> [f64; 3] {
    [v[0].as_f64().unwrap(), v[1].as_f64().unwrap(), v[2].as_f64().unwrap()]
}

/// `sum L dw` of an N x N equal-area image: every pixel covers 4 pi / N^2.
fn equal_area_power(path: &Path) -> [f64; 3] {
    let image = read_image(path).unwrap();
    assert_eq!(image.width, image.height, "the equal-area map is square");
    let dw = 4.0 * PI / (image.width * image.height) as f64;
    let mut t = [0.0; 3];
    for p in &image.pixels {
        (0..3).for_each(|c| t[c] += p[c] as f64 * dw);
    }
    t
}

/// Books: the lights' power plus every left-out share is the probe's, per channel.
fn assert_books(doc: &Value) {
    let probe = rgb(&doc["probe"]["energy_rgb"]);
    let mut total = rgb(&doc["lights_energy_rgb"]);
    for l in doc["left_out"].as_array().unwrap() {
        let p = rgb(&l["power"]);
        (0..3).for_each(|c| total[c] += p[c]);
    }
    for c in 0..3 {
        assert!(rel(total[c], probe[c]) < 1e-9, "channel {c}: {} vs {}", total[c], probe[c]);
    }
    let summed = doc["lights"].as_array().unwrap().iter().fold([0.0; 3], |a, l| {
        let p = rgb(&l["rgb"]);
        [a[0] + p[0], a[1] + p[1], a[2] + p[2]]
    });
    for (s, l) in summed.iter().zip(rgb(&doc["lights_energy_rgb"])) {
        assert!(rel(*s, l) < 1e-9);
    }
}

#[test]
fn the_sun_becomes_one_light_and_the_sky_a_map() {
    let dir = tempfile::tempdir().unwrap();
    let (out, stderr) = convert(dir.path(), &["-n", "8"]);
    assert!(stderr.contains("1 compact source"), "{stderr}");
    // The summary says what was written: -n counts lights only with --residual lights.
    assert!(stderr.contains(": 1 source light + the residual sky map, energy"), "{stderr}");
    // Issue 11: the residual's SH9 error printed beside the whole probe's. The synthetic
    // sky is linear in direction, which SH9 holds, and the sun is what it cannot.
    let sh9 = stderr.lines().find(|l| l.starts_with("note: SH9 of the residual")).expect(&stderr);
    let percents: Vec<f64> = sh9.split('%').filter_map(|s| s.rsplit(' ').next().and_then(|v| v.parse().ok())).collect();
    assert!(percents.len() == 2 && percents[0] < 0.1 && percents[1] > 1.0, "{sh9}");
    let doc = json(&out.join("sun-8-sun.json"));
    let lights = doc["lights"].as_array().unwrap();
    assert_eq!(lights.len(), 1, "the residual is a map: the lights are the sources");
    let (probe, power, centroid) = sun_probe();
    let sun = &lights[0];
    let d = rgb(&sun["direction"]);
    assert!(angle_deg(DVec3::from_array(d), centroid) < 0.05, "{d:?} vs {centroid:?}");
    let got = rgb(&sun["rgb"]);
    for c in 0..3 {
        assert!(rel(got[c], power[c]) < 5e-3, "channel {c}: {} vs {}", got[c], power[c]);
    }
    let diameter = sun["angular_diameter"].as_f64().unwrap();
    assert!(diameter > 0.0 && diameter < 5f64.to_radians(), "{diameter}");
    assert_books(&doc);

    // The residual files read back with the residual's energy.
    let residual = &doc["residual"];
    assert_eq!(residual["given_as"], "map");
    let energy = rgb(&residual["energy_rgb"]);
    let latlong = out.join(residual["latlong_file"].as_str().unwrap());
    let (back, _) = read_probe(&latlong, LayoutChoice::Fixed(Layout::LatLong)).unwrap();
    let ea = equal_area_power(&out.join(residual["equal_area_file"].as_str().unwrap()));
    let probe_power = naive_power(&probe);
    for c in 0..3 {
        assert!(rel(naive_power(&back)[c], energy[c]) < 1e-6, "lat-long channel {c}");
        assert!(rel(ea[c], energy[c]) < 1e-6, "equal-area channel {c}: {} vs {}", ea[c], energy[c]);
        // Sources + residual = probe.
        assert!(rel(energy[c] + got[c], probe_power[c]) < 1e-6, "channel {c}");
    }
    assert_eq!(residual["sh9"]["coefficients"].as_array().unwrap().len(), 9);
    assert_eq!(doc["left_out"][0]["reason"], "the residual sky, written as an environment map");

    // The pbrt-v4 snippet lights with the equal-area map inside the block.
    let pbrt = std::fs::read_to_string(out.join("sun-8-sun.pbrt")).unwrap();
    let infinite =
        format!("  LightSource \"infinite\" \"string filename\" \"{}\"", residual["equal_area_file"].as_str().unwrap());
    let at = pbrt.find(&infinite).unwrap_or_else(|| panic!("{pbrt}"));
    assert!(pbrt.find("AttributeBegin").unwrap() < at && at < pbrt.find("AttributeEnd").unwrap());
    assert_eq!(pbrt.matches("LightSource \"distant\"").count(), 1);
}

#[test]
fn pbrt_v3_takes_the_lat_long_residual_under_the_transform() {
    let dir = tempfile::tempdir().unwrap();
    let (out, _) = convert(dir.path(), &["--pbrt-version", "3", "--pbrt-transform", "Rotate -90 1 0 0"]);
    let pbrt = std::fs::read_to_string(out.join("sun-64-sun.pbrt")).unwrap();
    let block: Vec<&str> = pbrt.lines().skip_while(|l| *l != "AttributeBegin").collect();
    assert_eq!(block[1], "  Rotate -90 1 0 0");
    assert_eq!(block[2], "  LightSource \"infinite\" \"string mapname\" \"sun-64-sun-residual-latlong.exr\"");
}

#[test]
fn n_counts_the_sources_and_the_residual_lights() {
    let dir = tempfile::tempdir().unwrap();
    for n in [2usize, 8, 33] {
        let (out, stderr) = convert(dir.path(), &["--residual", "lights", "-n", &n.to_string()]);
        let made =
            format!(": 1 source light + {} residual light{} (asked {n} in all)", n - 1, if n == 2 { "" } else { "s" });
        assert!(stderr.contains(&made), "{stderr}");
        let doc = json(&out.join(format!("sun-{n}-sun-lights.json")));
        let lights = doc["lights"].as_array().unwrap();
        assert_eq!(lights.len(), n, "-n {n}");
        assert!(lights[0]["angular_diameter"].as_f64().unwrap() > 0.0, "the source comes first");
        assert!(lights[1..].iter().all(|l| l.get("angular_diameter").is_none()), "median-cut lights are points");
        assert!(doc["left_out"].as_array().unwrap().is_empty());
        assert_books(&doc);
        let pbrt = std::fs::read_to_string(out.join(format!("sun-{n}-sun-lights.pbrt"))).unwrap();
        assert!(!pbrt.contains("  LightSource \"infinite\""), "the residual is in the lights, not a map too");
        assert_eq!(pbrt.matches("LightSource \"distant\"").count(), n);
    }
    // One light asked: the source and one for the residual, said so.
    let (_, stderr) = convert(dir.path(), &["--residual", "lights", "-n", "1"]);
    assert!(stderr.contains("made 2 lights, not 1"), "{stderr}");
}

#[test]
fn a_sky_without_a_source_says_so_and_keeps_it_all_in_the_map() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("overcast.pfm");
    let probe = constant(Layout::LatLong, 128, 64, [1.0, 1.0, 1.0]);
    write_pfm(&input, 128, 64, &probe.pixels);
    let out = dir.path().join("out");
    let run = Command::cargo_bin("probecut")
        .unwrap()
        .args(["convert", "--no-check", "--sun", "--out-dir"])
        .arg(&out)
        .arg(&input)
        .assert()
        .success();
    let stderr = String::from_utf8_lossy(&run.get_output().stderr).into_owned();
    assert!(stderr.contains("no compact source"), "{stderr}");
    assert!(stderr.contains(": 0 source lights + the residual sky map"), "{stderr}");
    let doc = json(&out.join("overcast-64-sun.json"));
    assert!(doc["lights"].as_array().unwrap().is_empty());
    assert_books(&doc);
}

#[test]
fn without_sun_the_json_has_no_new_fields() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("plain.pfm");
    let (probe, _, _) = sun_probe();
    write_pfm(&input, W, H, &probe.pixels);
    let out = dir.path().join("out");
    Command::cargo_bin("probecut")
        .unwrap()
        .args(["convert", "--no-check", "-n", "4", "--out-dir"])
        .arg(&out)
        .arg(&input)
        .assert()
        .success();
    let text = std::fs::read_to_string(out.join("plain-4.json")).unwrap();
    assert!(!text.contains("angular_diameter") && !text.contains("residual") && !text.contains("sun_threshold"));
}

#[test]
fn sun_disc_writes_the_source_as_k_lights_with_its_power() {
    let dir = tempfile::tempdir().unwrap();
    let (out, _) = convert(dir.path(), &["--sun-disc", "8"]);
    let doc = json(&out.join("sun-64-sun.json"));
    assert_eq!(doc["lights"].as_array().unwrap().len(), 1, "the JSON keeps one light with its size");
    let want = rgb(&doc["lights"][0]["rgb"]);
    let pbrt = std::fs::read_to_string(out.join("sun-64-sun.pbrt")).unwrap();
    let lights: Vec<[f64; 3]> = pbrt
        .lines()
        .filter(|l| l.contains("LightSource \"distant\""))
        .map(|l| {
            let rgb = l.split("\"rgb L\" [").nth(1).unwrap().trim_end_matches(']');
            let v: Vec<f64> = rgb.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    assert_eq!(lights.len(), 8, "{pbrt}");
    assert!(pbrt.contains("as 8 distant lights over its disc"));
    for c in 0..3 {
        let sum: f64 = lights.iter().map(|l| l[c]).sum();
        // pbrt's numbers are written with f32 precision.
        assert!(rel(sum, want[c]) < 1e-6, "channel {c}: {sum} vs {}", want[c]);
    }
}

/// The check of sources + residual map renders both: its error against the full
/// probe is within a few times the noise, where the sources alone would miss the
/// sky (here, with the sun dimmed 50 times, about half the light).
#[test]
fn the_check_renders_the_sources_and_the_residual_map() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("sun.pfm");
    let (mut probe, _, _) = sun_probe();
    for &(x, y) in &SUN_PIXELS {
        probe.pixels[y * W + x] = probe.pixels[y * W + x].map(|v| v / 50.0);
    }
    write_pfm(&input, W, H, &probe.pixels);
    let run = Command::cargo_bin("probecut")
        .unwrap()
        .args(["convert", "--layout", "latlong", "--sun", "--check-spp", "64", "--check-scene", "sphere-on-plane"])
        .arg("--check-dir")
        .arg(dir.path())
        .arg("--out-dir")
        .arg(dir.path().join("out"))
        .arg(&input)
        .env("XDG_CACHE_HOME", dir.path().join("cache"))
        .assert()
        .success();
    let stderr = String::from_utf8_lossy(&run.get_output().stderr).into_owned();
    // The residual at the reference's samples; the source as the disc the JSON gives it.
    assert!(
        stderr.contains("the test image is the sources (64 lights) plus the residual sky map at 64 spp"),
        "{stderr}"
    );
    assert!(stderr.contains("as a uniform disc (64 points)"), "{stderr}");
    // "rel RMSE a% (reference noise b%; c% with that noise taken out)"
    let line = stderr.lines().find(|l| l.starts_with("check (")).unwrap();
    let number = |after: &str| -> f64 {
        let rest = &line[line.find(after).unwrap() + after.len()..];
        rest[..rest.find('%').unwrap()].trim().parse().unwrap()
    };
    let (error, noise) = (number("rel RMSE "), number("reference noise "));
    assert!(error < 3.0 * noise.max(0.5), "{line}");
    // Sources + the residual's exact irradiance are the probe's: no sampling there.
    let costs = stderr.lines().find(|l| l.contains("irradiance on 300 normals")).unwrap();
    let rms = &costs[costs.find("rel RMS ").unwrap() + 8..];
    let rms: f64 = rms[..rms.find('%').unwrap()].parse().unwrap();
    assert!(rms < 1.0, "{costs}");
}

/// A clipped sun (a 3 x 3 plateau only 50 times its sky) is reported, and
/// `--sun-illuminance` gives it that power, with the books growing by what was added.
#[test]
fn a_clipped_sun_is_restored_on_request() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("clipped.pfm");
    let mut probe = constant(Layout::LatLong, W, H, [1.0, 1.0, 1.0]);
    for y in 40..43 {
        for x in 90..93 {
            probe.pixels[y * W + x] = [50.0; 3];
        }
    }
    write_pfm(&input, W, H, &probe.pixels);
    let out = dir.path().join("out");
    let run = |extra: &[&str]| {
        let run = Command::cargo_bin("probecut")
            .unwrap()
            .args(["convert", "--layout", "latlong", "--no-check", "--sun", "--out-dir"])
            .arg(&out)
            .args(extra)
            .arg(&input)
            .assert()
            .success();
        String::from_utf8_lossy(&run.get_output().stderr).into_owned()
    };
    let plain = run(&[]);
    assert!(plain.contains("clipped"), "{plain}");
    let restored = run(&["--sun-illuminance", "1000"]);
    assert!(restored.contains("restored the clipped sun"), "{restored}");
    let doc = json(&out.join("clipped-64-sun-restored.json"));
    let sun = rgb(&doc["lights"][0]["rgb"]);
    let energy = probecut::probe::luminance(sun);
    assert!(rel(energy, 1000.0) < 1e-9, "{energy}");
    assert_books(&doc);
    let added = rel(rgb(&doc["probe"]["energy_rgb"])[1], naive_power(&probe)[1]);
    assert!(added > 0.5, "the probe's books include the restored power");
}

/// Mitsuba's XML gets the residual as an envmap of the lat-long file beside the sources.
#[test]
fn mitsuba_takes_the_residual_as_an_envmap() {
    let dir = tempfile::tempdir().unwrap();
    let (out, _) = convert(dir.path(), &["--format", "mitsuba"]);
    let xml = std::fs::read_to_string(out.join("sun-64-sun.xml")).unwrap();
    assert!(xml.contains("<string name=\"filename\" value=\"sun-64-sun-residual-latlong.exr\"/>"), "{xml}");
    assert_eq!(xml.matches("<emitter type=\"directional\"").count(), 1);
}

/// USD gets the source's angle (its diameter, degrees) and the residual as a DomeLight.
#[test]
fn usd_takes_the_source_angle_and_the_residual_dome() {
    let dir = tempfile::tempdir().unwrap();
    let (out, _) = convert(dir.path(), &["--format", "usd"]);
    let usda = std::fs::read_to_string(out.join("sun-64-sun.usda")).unwrap();
    let doc = json(&out.join("sun-64-sun.json"));
    let degrees = doc["lights"][0]["angular_diameter"].as_f64().unwrap().to_degrees();
    let angle: f64 =
        usda.lines().find_map(|l| l.trim().strip_prefix("float inputs:angle = ")).unwrap().parse().unwrap();
    assert!(rel(angle, degrees) < 1e-6, "{angle} vs {degrees}");
    assert!(usda.contains("asset inputs:texture:file = @sun-64-sun-residual-latlong.exr@"), "{usda}");
    assert!(usda.contains("def DomeLight"));
}
