//! Every light format read back by its own software: Mitsuba 3 (`mitsuba`,
//! `mitsuba-py`), Blender (`blender`, the `bpy` module), usd-core (`usd`), and
//! Khronos' glTF validator and the `gltf` crate (`gltf`). A hot pixel at six places of a lat-long probe (across the
//! u = 0/1 seam and by both poles) becomes one light; each client's reading of its
//! direction, in the client's own world axes, must match the probe direction
//! through that client's documented convention (CONVENTIONS sections 4 and 8,
//! written out here, not taken from the library) within 0.1 degree, and its
//! strength must match the JSON's within 0.1% after the format's units. Then
//! Mitsuba renders the sphere-on-plane preset from the written XML against
//! probecut's own render, and Cycles renders the Blender script's lights on a
//! diffuse sphere against the analytic shading (and, with `--sun`, the sun lamp and
//! the world of the residual sky against probecut's exact irradiance). Last, the
//! check's printed error is held against a converged reference and Mitsuba's.
//!
//! Needs `PROBECUT_CLIENTS_DIR` (the environments `.ci/clients` installs):
//! `.ci/clients cargo test --release --test clients`.

#[path = "common/clients.rs"]
mod clients;
mod common;
#[path = "common/mitsuba.rs"]
mod mitsuba;

use assert_cmd::Command;
use clients::*;
use common::*;
use glam::DVec3;
use mitsuba::*;
use probecut::color::luminance;
use probecut::picture::HdrImage;
use probecut::probe::Layout;
use probecut::render::check::image_error;
use serde_json::Value;
use std::path::{Path, PathBuf};

const W: usize = 64;
const H: usize = 32;
/// The hot pixel's radiance: not grey, so that a swapped channel shows.
const HOT: [f32; 3] = [400.0, 200.0, 50.0];
/// `--illuminance` for the photometric formats.
const LUX: f64 = 80_000.0;
const MAX_DEGREES: f64 = 0.1;
const MAX_STRENGTH: f64 = 1e-3;

/// The six places: the u = 0 and u = 1 columns (the seam), the top and bottom rows
/// (by the poles), and two ordinary ones.
const PLACES: [(usize, usize); 6] = [(0, 12), (63, 20), (20, 0), (45, 31), (16, 8), (40, 14)];

// The clients' documented conventions, from a probe direction d towards the light
// (Mitsuba's in common/mitsuba.rs).
fn blender_axes(d: DVec3) -> DVec3 {
    DVec3::new(-d.z, -d.x, d.y)
}

/// Node.js, once Khronos' validator is installed beside the Python clients.
fn node() -> PathBuf {
    let validator = clients_dir().join("gltf-validator/node_modules/gltf-validator");
    assert!(validator.exists(), "{} is missing: run .ci/clients to install the clients", validator.display());
    PathBuf::from("node")
}

/// Run a script of tests/clients/ with `program` and return the JSON it prints
/// after `PROBECUT-JSON `.
fn client(program: PathBuf, script: &str, args: &[&Path]) -> Value {
    client_with(program, script, args, &[])
}

/// [`client`] with variables added to the script's environment.
fn client_with(program: PathBuf, script: &str, args: &[&Path], env: &[(&str, &Path)]) -> Value {
    run_script(&program, &Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/clients").join(script), args, env)
}

fn vec3(v: &Value) -> DVec3 {
    DVec3::new(v[0].as_f64().unwrap(), v[1].as_f64().unwrap(), v[2].as_f64().unwrap())
}

fn rgb(v: &Value) -> [f64; 3] {
    vec3(v).to_array()
}

fn assert_direction(what: &str, got: DVec3, want: DVec3) {
    let deg = angle_deg(got.normalize(), want);
    assert!(deg < MAX_DEGREES, "{what}: direction {got} is {deg} degrees from {want}");
}

fn assert_strength(what: &str, got: [f64; 3], want: [f64; 3]) {
    for c in 0..3 {
        let r = rel(got[c], want[c]);
        assert!(r < MAX_STRENGTH, "{what}: channel {c} is {} against {} ({r:e} off)", got[c], want[c]);
    }
}

/// A probe black but for one pixel.
fn hot_pixel_probe(dir: &Path, (x, y): (usize, usize)) -> PathBuf {
    let mut pixels = vec![[0.0f32; 3]; W * H];
    pixels[y * W + x] = HOT;
    let path = dir.join(format!("hot-{x}-{y}.pfm"));
    write_pfm(&path, W, H, &pixels);
    path
}

/// One converted light, as the JSON says it, and the files of every format.
struct Case {
    /// Probe frame, towards the light.
    direction: DVec3,
    /// Irradiance at normal incidence, probe units.
    e: [f64; 3],
    /// Lux per probe unit in the photometric formats.
    lux_per_unit: f64,
    files: std::collections::HashMap<&'static str, PathBuf>,
}

fn convert(dir: &Path, place: (usize, usize)) -> Case {
    let probe = hot_pixel_probe(dir, place);
    let stem = probe.file_stem().unwrap().to_string_lossy().into_owned();
    let d = Layout::LatLong.pixel_direction(place.0, place.1, W, H).unwrap();
    let dw = Layout::LatLong.pixel_solid_angle(place.0, place.1, W, H);
    // The probe's illuminance on an upward plane, by the definition.
    let upward = luminance(HOT.map(f64::from)) * dw * d.y.max(0.0);
    let mut cmd = Command::cargo_bin("probecut").unwrap();
    cmd.args(["convert", probe.to_str().unwrap(), "-n", "1", "--frame", "probe", "--no-check", "--out-dir"]).arg(dir);
    for (name, _) in CLIENT_FORMATS {
        cmd.args(["--format", name]);
    }
    // Below the horizon there is nothing to scale (and --illuminance says so).
    if upward > 0.0 {
        cmd.args(["--illuminance", &LUX.to_string()]);
    }
    cmd.assert().success();
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join(format!("{stem}-1.json"))).unwrap()).unwrap();
    assert_eq!(json["frame"], "probe");
    let light = &json["lights"][0];
    let case = Case {
        direction: vec3(&light["direction"]),
        e: rgb(&light["rgb"]),
        lux_per_unit: if upward > 0.0 { LUX / upward } else { 1.0 },
        files: CLIENT_FORMATS.iter().map(|(name, ext)| (*name, dir.join(format!("{stem}-1.{ext}")))).collect(),
    };
    assert_eq!(json["lights"].as_array().unwrap().len(), 1);
    assert!(angle_deg(case.direction, d) < 1e-6, "the light of a hot pixel is at the pixel");
    assert_strength("json", case.e, HOT.map(|c| c as f64 * dw));
    case
}

fn cases(dir: &Path) -> Vec<Case> {
    PLACES.iter().map(|&p| convert(dir, p)).collect()
}

#[test]
fn mitsuba_reads_direction_and_irradiance() {
    let dir = tempfile::tempdir().unwrap();
    let cases = cases(dir.path());
    let files: Vec<&Path> =
        cases.iter().flat_map(|c| [c.files["mitsuba"].as_path(), c.files["mitsuba-py"].as_path()]).collect();
    let read = client(python("render"), "mitsuba_lights.py", &files);
    for c in &cases {
        for format in ["mitsuba", "mitsuba-py"] {
            let path = c.files[format].to_str().unwrap();
            let emitters = read[path].as_array().unwrap();
            assert_eq!(emitters.len(), 1, "{path}");
            let e = &emitters[0];
            assert_eq!(e["delta"], true, "{path}: a directional emitter is a delta light");
            assert_direction(path, vec3(&e["towards"]), mitsuba_axes(c.direction));
            assert_strength(path, rgb(&e["irradiance"]), c.e);
        }
    }
}

#[test]
fn blender_reads_direction_energy_and_colour_and_keeps_one_rig() {
    let dir = tempfile::tempdir().unwrap();
    let cases = cases(dir.path());
    let files: Vec<&Path> = cases.iter().map(|c| c.files["blender"].as_path()).collect();
    // One Blender session runs every script twice in turn: each run replaces the rig.
    let read = client(python("blender"), "blender_lights.py", &files);
    for c in &cases {
        let path = c.files["blender"].to_str().unwrap();
        let r = &read[path];
        assert_eq!(r["collections_named"], 1, "{path}: one collection");
        assert_eq!(r["lamps"], 1, "{path}: the earlier rigs' lamps are gone");
        assert_eq!(r["lamp_objects"], 1, "{path}");
        let sun = &r["suns"][0];
        assert_eq!(sun["type"], "SUN");
        assert_eq!(sun["angle"], 0.0);
        assert_direction(path, vec3(&sun["towards"]), blender_axes(c.direction));
        // energy = Y(E) in W/m^2, color = E / Y(E).
        let energy = sun["energy"].as_f64().unwrap();
        let colour = rgb(&sun["color"]);
        assert!(rel(energy, luminance(c.e)) < MAX_STRENGTH, "{path}: energy {energy} is not Y(E)");
        assert!((luminance(colour) - 1.0).abs() < MAX_STRENGTH, "{path}: colour {colour:?} has luminance 1");
        assert_strength(path, colour.map(|k| k * energy), c.e);
    }
}

#[test]
fn usd_core_validates_and_reads_back_the_distant_lights() {
    let dir = tempfile::tempdir().unwrap();
    let cases = cases(dir.path());
    let files: Vec<&Path> = cases.iter().map(|c| c.files["usd"].as_path()).collect();
    let read = client(python("render"), "usd_lights.py", &files);
    for c in &cases {
        let path = c.files["usd"].to_str().unwrap();
        let r = &read[path];
        assert!(r["validators"].as_u64().unwrap() > 10, "{path}: usd-core's validators ran");
        assert_eq!(r["problems"].as_array().unwrap().len(), 0, "{path}: {}", r["problems"]);
        assert_eq!(r["up_axis"], "Y");
        assert_eq!(r["default_prim"], "/ProbecutLights");
        assert_eq!(r["metadata"]["probecut_lights"], 1);
        assert_eq!(r["metadata"]["probecut_version"], env!("CARGO_PKG_VERSION"));
        let lights = r["lights"].as_array().unwrap();
        assert_eq!(lights.len(), 1);
        let l = &lights[0];
        assert_eq!(l["angle"], 0.0, "{path}: a point-like light");
        assert_eq!(l["normalize"], true);
        // USD's axes are the probe's.
        assert_direction(path, vec3(&l["towards"]), c.direction);
        let k = l["intensity"].as_f64().unwrap() * 2f64.powf(l["exposure"].as_f64().unwrap());
        let colour = rgb(&l["color"]);
        assert!(colour.iter().all(|v| (0.0..=1.0).contains(v)), "{path}: colour {colour:?}");
        assert_strength(path, colour.map(|v| v * k), c.e.map(|v| v * c.lux_per_unit));
    }
}

#[test]
fn gltf_validator_and_gltf_crate_load_the_lights_on_their_nodes() {
    let dir = tempfile::tempdir().unwrap();
    let cases = cases(dir.path());
    let files: Vec<&Path> = cases.iter().map(|c| c.files["gltf"].as_path()).collect();
    let reports = client(node(), "gltf_validate.js", &files);
    for c in &cases {
        let path = c.files["gltf"].to_str().unwrap();
        let issues = &reports[path]["issues"];
        assert_eq!(issues["numErrors"], 0, "{path}: {issues}");
        assert_eq!(issues["numWarnings"], 0, "{path}: {issues}");
        assert!(reports[path]["validator"].as_str().is_some_and(|v| !v.is_empty()));
    }
    for c in cases {
        let path = &c.files["gltf"];
        let bytes = std::fs::read(path).unwrap();
        // The gltf crate parses and validates the document (as Bevy and others load it).
        let gltf = gltf::Gltf::from_slice(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(gltf.extensions_used().any(|e| e == "KHR_lights_punctual"));
        let json: Value = serde_json::from_slice(&bytes).unwrap();
        assert_eq!(json["asset"]["version"], "2.0");
        assert_eq!(json["asset"]["extras"]["lights"], 1);
        let scene = gltf.default_scene().expect("a default scene");
        let mut found = Vec::new();
        for node in scene.nodes() {
            collect_lights(node, glam::Mat4::IDENTITY, &mut found);
        }
        assert_eq!(found.len(), 1, "{}", path.display());
        let (world, kind, intensity, colour) = found[0];
        assert!(kind, "a directional light");
        // A directional light shines along its node's -Z; glTF's axes are the probe's.
        let travel = world.transform_vector3(glam::Vec3::NEG_Z).as_dvec3();
        assert_direction(&path.display().to_string(), -travel, c.direction);
        assert!(colour.iter().all(|v| (0.0..=1.0).contains(v)));
        let got = colour.map(|v| v as f64 * intensity as f64);
        assert_strength(&path.display().to_string(), got, c.e.map(|v| v * c.lux_per_unit));
    }
}

/// Every light under `node`: world matrix, whether directional, intensity, colour.
fn collect_lights(node: gltf::Node, parent: glam::Mat4, found: &mut Vec<(glam::Mat4, bool, f32, [f32; 3])>) {
    let world = parent * glam::Mat4::from_cols_array_2d(&node.transform().matrix());
    if let Some(light) = node.light() {
        let directional = matches!(light.kind(), gltf::khr_lights_punctual::Kind::Directional);
        found.push((world, directional, light.intensity(), light.color()));
    }
    for child in node.children() {
        collect_lights(child, world, found);
    }
}

/// A light above and behind the preset cameras (which look down -Z), so that it
/// lights what they see and is not itself in view.
fn render_place() -> (usize, usize) {
    Layout::LatLong.pixel_of(DVec3::new(0.5, 0.7, 0.5).normalize(), W, H)
}

#[test]
fn mitsuba_renders_the_sphere_on_plane_as_probecut_does() {
    let dir = tempfile::tempdir().unwrap();
    let c = convert(dir.path(), render_place());
    let probe = dir.path().join(format!("hot-{}-{}.pfm", render_place().0, render_place().1));
    let reference = dir.path().join("probecut.exr");
    Command::cargo_bin("probecut")
        .unwrap()
        .args(["render", probe.to_str().unwrap(), "--estimator", "lights", "-n", "1", "--scene", "sphere-on-plane"])
        .arg("-o")
        .arg(&reference)
        .assert()
        .success();
    let scene = dir.path().join("scene.xml");
    let preset = probecut::render::Scene::preset("sphere-on-plane").unwrap();
    std::fs::write(&scene, mitsuba_scene(&preset, &c.files["mitsuba"])).unwrap();
    let out = dir.path().join("mitsuba.exr");
    let r = client(python("render"), "mitsuba_render.py", &[&scene, &out, &reference]);
    eprintln!("mitsuba against probecut: {r}");
    assert!(r["mean_reference"].as_f64().unwrap() > 0.0, "the light reaches what the camera sees");
    // The shading everywhere both see the light (or both do not), and visibility
    // everywhere but a few grazing shadow rays (a coin toss between f32 and f64).
    let rel_rmse = r["rel_rmse_agreeing"].as_f64().unwrap();
    assert!(rel_rmse < 0.005, "Mitsuba's render is {rel_rmse} (relative RMSE) from probecut's");
    let disagreeing = r["disagreeing_pixels"].as_u64().unwrap();
    assert!(disagreeing <= 3, "{disagreeing} pixels disagree on the shadows");
}

#[test]
fn blender_renders_the_sun_on_a_diffuse_sphere_analytically() {
    let dir = tempfile::tempdir().unwrap();
    let c = convert(dir.path(), render_place());
    let expected = dir.path().join("expected.json");
    let lights = serde_json::json!([{ "towards": blender_axes(c.direction).to_array(), "irradiance": c.e }]);
    std::fs::write(&expected, lights.to_string()).unwrap();
    let out = dir.path().join("blender.exr");
    let r = client(python("blender"), "blender_render.py", &[&c.files["blender"], &expected, &out]);
    eprintln!("blender against albedo/pi * E max(0, n.d): {r}");
    for (channel, ratio) in r["ratio"].as_array().unwrap().iter().enumerate() {
        let ratio = ratio.as_f64().unwrap();
        assert!((ratio - 1.0).abs() < 0.02, "channel {channel}: Cycles renders {ratio} times the analytic shading");
    }
    assert!(r["worst_pixel"].as_f64().unwrap() < 0.1, "{r}");
}

/// A smooth sky with a broad warm glow (30 degrees) and a one-pixel sun 10^4 times
/// the sky, as a 256 x 128 lat-long PFM; the glow and the sun are placed where the
/// Blender sphere test's camera sees them, in different quadrants.
fn sun_and_glow_probe(dir: &Path) -> (PathBuf, DVec3) {
    let (w, h) = (256, 128);
    let probe_axes = |b: DVec3| DVec3::new(-b.y, b.z, -b.x).normalize(); // inverse of blender_axes
    let glow = probe_axes(DVec3::new(0.6, -0.5, 0.4));
    let sun = probe_axes(DVec3::new(-0.5, -0.6, 0.6));
    let (sx, sy) = Layout::LatLong.pixel_of(sun, w, h);
    let cos_edge = 30f64.to_radians().cos();
    let mut pixels = vec![[0.0f32; 3]; w * h];
    for y in 0..h {
        for x in 0..w {
            let d = Layout::LatLong.pixel_direction(x, y, w, h).unwrap();
            let lobe = ((d.dot(glow) - cos_edge) / (1.0 - cos_edge)).max(0.0);
            let sky = [0.3, 0.4, 0.6].map(|c| c * (1.0 + 0.5 * d.y));
            let warm = [2.0, 1.2, 0.5].map(|c| c * lobe);
            pixels[y * w + x] = [0, 1, 2].map(|c| (sky[c] + warm[c]) as f32);
        }
    }
    pixels[sy * w + sx] = [1e4, 9e3, 8e3];
    let path = dir.join("sun-and-glow.pfm");
    write_pfm(&path, w, h, &pixels);
    (path, Layout::LatLong.pixel_direction(sx, sy, w, h).unwrap())
}

/// `convert --sun --format blender`: the script makes the sun lamp and a world of the
/// residual sky. Cycles renders a diffuse sphere under both; every quadrant of the
/// sphere must match albedo / pi * (E_sun max(0, n.w) + E_residual(n)), the second
/// from probecut's exact irradiance of the residual file at each pixel's normal
/// taken back to the probe frame through CONVENTIONS section 8, within 1%. The same sums with
/// the sky turned half a turn about the vertical must miss by more than 10%: the
/// quadrants can tell the world's orientation.
#[test]
fn blender_world_is_the_residual_sky_in_the_lights_frame() {
    let dir = tempfile::tempdir().unwrap();
    let (probe, sun_pixel) = sun_and_glow_probe(dir.path());
    Command::cargo_bin("probecut")
        .unwrap()
        .args(["convert", probe.to_str().unwrap(), "--sun", "--frame", "probe", "--no-check", "--format", "blender"])
        .arg("--out-dir")
        .arg(dir.path())
        .assert()
        .success();
    let stem = dir.path().join("sun-and-glow-64-sun");
    let json: Value = serde_json::from_str(&std::fs::read_to_string(stem.with_extension("json")).unwrap()).unwrap();
    let lights = json["lights"].as_array().unwrap();
    assert_eq!(lights.len(), 1, "one source: the sun");
    let (sun, e_sun) = (vec3(&lights[0]["direction"]), rgb(&lights[0]["rgb"]));
    assert!(angle_deg(sun, sun_pixel) < 1.0);
    let script = dir.path().join("sun-and-glow-64-sun.blender.py");
    let text = std::fs::read_to_string(&script).unwrap();
    assert!(text.contains("RESIDUAL_SKY = \"sun-and-glow-64-sun-residual-latlong.exr\""), "{text}");
    assert!(!text.contains("is not in this file"), "the script carries the sky");

    let expected = dir.path().join("expected.json");
    let sun_lamp = serde_json::json!([{ "towards": blender_axes(sun).to_array(), "irradiance": e_sun }]);
    std::fs::write(&expected, sun_lamp.to_string()).unwrap();
    let out = dir.path().join("world.exr");
    let r = client(python("blender"), "blender_render.py", &[&script, &expected, &out, Path::new("64")]);
    let albedo = r["albedo"].as_f64().unwrap();
    let pixels: Vec<(DVec3, [f64; 3])> = r["pixels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let v: Vec<f64> = p.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
            (DVec3::new(v[0], v[1], v[2]), [v[3], v[4], v[5]])
        })
        .collect();
    assert!(pixels.len() > 800, "{} inner pixels", pixels.len());

    let (residual, _) = probecut::probe::read::read_probe(
        &stem.with_file_name("sun-and-glow-64-sun-residual-latlong.exr"),
        probecut::probe::read::LayoutChoice::Auto,
    )
    .unwrap();
    let probe_axes = |b: DVec3| DVec3::new(-b.y, b.z, -b.x);
    // Luminance sums of rendered and expected per quadrant (signs of the normal's x and z).
    let sums = |turn: bool| {
        let normals: Vec<DVec3> = pixels
            .iter()
            .map(|(n, _)| {
                let d = probe_axes(*n);
                if turn { DVec3::new(-d.x, d.y, -d.z) } else { d }
            })
            .collect();
        let sky = probecut::sky::sh::exact_irradiance(&residual, &normals);
        let mut q = [[0.0f64; 2]; 4];
        for ((n, got), e_sky) in pixels.iter().zip(&sky) {
            let cos = n.dot(blender_axes(sun)).max(0.0);
            let want: [f64; 3] = [0, 1, 2].map(|c| albedo / std::f64::consts::PI * (e_sun[c] * cos + e_sky[c]));
            let k = usize::from(n.x > 0.0) + 2 * usize::from(n.z > 0.0);
            q[k][0] += luminance(*got);
            q[k][1] += luminance(want);
        }
        q.map(|[got, want]| got / want)
    };
    let ratios = sums(false);
    let turned = sums(true);
    eprintln!("Cycles / expected by quadrant: {ratios:?}; with the sky turned half a turn: {turned:?}");
    for (k, r) in ratios.iter().enumerate() {
        assert!((r - 1.0).abs() < 0.01, "quadrant {k}: Cycles renders {r} times the expected shading");
    }
    assert!(turned.iter().any(|r| (r - 1.0).abs() > 0.1), "the test cannot tell the orientation: {turned:?}");
}

/// An EXR as an image.
fn exr_image(path: &Path) -> HdrImage {
    let image = probecut::probe::read::read_image(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    HdrImage { width: image.width, height: image.height, data: image.pixels }
}

/// The mean of two renders and its noise image (half their difference), which
/// `image_error` takes as the reference and its noise.
fn mean_and_half(a: &HdrImage, b: &HdrImage) -> (HdrImage, HdrImage) {
    let map = |f: fn(f32, f32) -> f32| HdrImage {
        width: a.width,
        height: a.height,
        data: a.data.iter().zip(&b.data).map(|(x, y)| [0, 1, 2].map(|c| f(x[c], y[c]))).collect(),
    };
    (map(|x, y| 0.5 * (x + y)), map(|x, y| 0.5 * (x - y)))
}

/// The pixels a camera ray hits, the set the check measures over. Where one misses,
/// probecut's renders show the map, the same value in the lights render and the
/// reference: those pixels are set to 0 in every image, as Mitsuba's hidden emitters
/// leave them, so that an average over a pixel's area counts only its hit part.
fn hit_pixels(lights: &mut HdrImage, references: &mut [&mut HdrImage]) -> Vec<bool> {
    (0..lights.data.len())
        .map(|i| {
            let missed = lights.data[i] == references[0].data[i];
            if missed {
                lights.data[i] = [0.0; 3];
                references.iter_mut().for_each(|r| r.data[i] = [0.0; 3]);
            }
            !missed
        })
        .collect()
}

/// Box-average `k x k` blocks of an image, and the blocks with any hit pixel.
fn downsample(image: &HdrImage, hit: &[bool], k: usize) -> (HdrImage, Vec<bool>) {
    let (w, ow, oh) = (image.width, image.width / k, image.height / k);
    let block = |o: usize| (0..k * k).map(move |s| ((o / ow) * k + s / k) * w + (o % ow) * k + s % k);
    let data = (0..ow * oh)
        .map(|o| {
            let mut sum = [0.0f32; 3];
            block(o).for_each(|q| (0..3).for_each(|c| sum[c] += image.data[q][c] / (k * k) as f32));
            sum
        })
        .collect();
    (HdrImage { width: ow, height: oh, data }, (0..ow * oh).map(|o| block(o).any(|q| hit[q])).collect())
}

/// Issue 15's truth test, on grace, royal_esplanade and pisa (outdoor, trees) with
/// lights the quick check can judge (its reference stops by its own rule, on a
/// second or third run under load, resuming from its cache):
/// (a) Mitsuba 3 renders the quick check's scene under the full probe (a converged
/// reference: 256 pixel samples x 32 envmap and 32 BSDF samples, twice, the noise
/// of their mean taken out); the written lights' error against it is the error
/// against probecut's own reference rendered the same way (4 x 4 pixel-centre
/// samples a pixel, box-averaged, as Mitsuba's pixels are), within 10%.
/// (b) The check's printed error, its reference's noise taken out, is within 10% of
/// the error against probecut's converged reference at the pixel centres (2 x 16384
/// spp), the measure the check itself makes.
#[test]
fn the_checks_error_is_the_error_a_converged_reference_and_mitsuba_give() {
    let dir = tempfile::tempdir().unwrap();
    let mut preset = probecut::render::Scene::preset("sphere-on-plane").unwrap();
    (preset.camera.width, preset.camera.height) = (64, 48);
    let probecut = |args: &[&str]| {
        let run = Command::cargo_bin("probecut")
            .unwrap()
            .args(args)
            .env("PROBECUT_CACHE_DIR", dir.path().join("cache"))
            .output()
            .unwrap();
        assert!(run.status.success(), "{args:?}: {}", String::from_utf8_lossy(&run.stderr));
        String::from_utf8_lossy(&run.stdout).into_owned() + &String::from_utf8_lossy(&run.stderr)
    };
    for (probe, n) in
        [("grace_latlong.exr", "16"), ("royal_esplanade_latlong.hdr", "8"), ("pisa_latlong_256.hdr", "16")]
    {
        let path = shared_probes().join(probe);
        let p = path.to_str().unwrap();
        let at = |name: &str| dir.path().join(format!("{probe}-{name}"));
        let out = at("out");
        // Under load the quick check's 1 s budget can end its reference before its
        // noise rule does; a later check resumes from the cached rounds, as a user's
        // second run would. Three runs at most.
        let convert = || probecut(&["convert", p, "-n", n, "--format", "mitsuba", "--out-dir", out.to_str().unwrap()]);
        let judged = |said: &String| said.contains("samples added until its noise was under a third of the error");
        let mut said = convert();
        for _ in 0..2 {
            if !judged(&said) {
                said = convert();
            }
        }
        assert!(judged(&said), "the check never reached its noise rule: {said}");
        let line = said.lines().find(|l| l.starts_with("check (quick, sphere-on-plane, 64x48)")).expect(&said);
        let head = &line[..line.find("% with that noise taken out").expect(line)];
        let printed: f64 = head.rsplit(' ').next().unwrap().parse::<f64>().unwrap() / 100.0;

        // probecut's converged reference at the pixel centres, and 4 x 4 a pixel.
        let render = |name: &str, extra: &[&str]| {
            let o = at(name);
            let mut args = vec!["render", p, "-n", n, "--scene", "sphere-on-plane", "-o", o.to_str().unwrap()];
            args.extend_from_slice(extra);
            if !args.contains(&"--width") {
                args.extend_from_slice(&["--width", "64", "--height", "48"]);
            }
            probecut(&args);
            exr_image(&o)
        };
        let mut lights = render("lights.exr", &["--estimator", "lights"]);
        let mut ref_a = render("ref-a.exr", &["--estimator", "probe", "--spp", "16384", "--seed", "1"]);
        let mut ref_b = render("ref-b.exr", &["--estimator", "probe", "--spp", "16384", "--seed", "2"]);
        let hit = hit_pixels(&mut lights, &mut [&mut ref_a, &mut ref_b]);
        let (reference, half) = mean_and_half(&ref_a, &ref_b);
        let centre = image_error(&lights, &reference, &half, &hit);
        let fine = ["--width", "256", "--height", "192"];
        let mut lights4 = render("lights4.exr", &[&["--estimator", "lights"][..], &fine].concat());
        let mut ref4 =
            render("ref4.exr", &[&["--estimator", "probe", "--spp", "1024", "--seed", "3"][..], &fine].concat());
        let hit4 = hit_pixels(&mut lights4, &mut [&mut ref4]);
        let ((lights_fp, hit_fp), (ours_fp, _)) = (downsample(&lights4, &hit4, 4), downsample(&ref4, &hit4, 4));
        let no_noise = HdrImage::new(lights_fp.width, lights_fp.height);
        let ours_fp_error = image_error(&lights_fp, &ours_fp, &no_noise, &hit_fp).rel_rmse;

        // Mitsuba's reference, pixels sampled over their area. Mitsuba's envmap
        // interpolates its texels bilinearly, probecut's are constant: the probe goes
        // to Mitsuba with every pixel repeated 4 x 4 (a PFM), so that blending is
        // confined to an eighth of a pixel at each edge.
        let upsampled = at("x4.pfm");
        let (decoded, _) = probecut::probe::read::read_probe(&path, probecut::probe::read::LayoutChoice::Auto).unwrap();
        let (w, h) = (decoded.width, decoded.height);
        let big: Vec<[f32; 3]> =
            (0..16 * w * h).map(|i| decoded.pixels[(i / (4 * w)) / 4 * w + (i % (4 * w)) / 4]).collect();
        write_pfm(&upsampled, 4 * w, 4 * h, &big);
        let include = at("map.xml");
        std::fs::write(
            &include,
            format!(
                "<scene version=\"3.0.0\"><emitter type=\"envmap\"><string name=\"filename\" value=\"{}\"/></emitter></scene>\n",
                upsampled.display()
            ),
        )
        .unwrap();
        let scene = at("scene.xml");
        std::fs::write(&scene, mitsuba_sampled_scene(&preset, &include)).unwrap();
        let (a, b) = (at("mitsuba-a.exr"), at("mitsuba-b.exr"));
        // Mitsuba's LLVM backend where a libLLVM it can use is found, else its scalar
        // one (the same conclusions, twice as slow).
        let llvm = libllvm().inspect_err(|why| eprintln!("{why}: Mitsuba renders in scalar_rgb"));
        let variant = Path::new(if llvm.is_ok() { "llvm_ad_rgb" } else { "scalar_rgb" });
        let args: [&Path; 6] = [&scene, &a, &b, Path::new("256"), Path::new("32"), variant];
        let env: Vec<(&str, &Path)> = llvm.iter().map(|p| ("DRJIT_LIBLLVM_PATH", p.as_path())).collect();
        client_with(python("render"), "mitsuba_reference.py", &args, &env);
        let (mi_ref, mi_half) = mean_and_half(&exr_image(&a), &exr_image(&b));
        let mitsuba = image_error(&lights_fp, &mi_ref, &mi_half, &hit_fp);
        let (mi_error, mi_noise) = (mitsuba.denoised(), mitsuba.noise_rel_rmse);
        let centre_truth = centre.denoised();
        eprintln!(
            "{probe} at {n} lights: check {:.2}%, converged at the pixel centres {:.2}% (noise {:.2}%); over the pixels: probecut {:.2}%, Mitsuba {:.2}% (noise {:.2}%), the two references {:.2}% apart",
            100.0 * printed,
            100.0 * centre_truth,
            100.0 * centre.noise_rel_rmse,
            100.0 * ours_fp_error,
            100.0 * mi_error,
            100.0 * mi_noise,
            100.0 * image_error(&ours_fp, &mi_ref, &no_noise, &hit_fp).rel_rmse
        );
        assert!(mi_noise < 0.4 * mi_error, "{probe}: Mitsuba's reference is too noisy to judge");
        assert!(
            (ours_fp_error - mi_error).abs() <= 0.1 * mi_error,
            "{probe}: probecut {ours_fp_error}, Mitsuba {mi_error}"
        );
        assert!(
            (printed - centre_truth).abs() <= 0.1 * centre_truth,
            "{probe}: the check {printed}, converged {centre_truth}"
        );
    }
}
