//! The light formats as `convert` writes them, without their clients (those are in
//! tests/clients.rs): every format's header names probecut's version, the probe,
//! the count, the frame and the units; `--illuminance` scales the photometric
//! formats to the lux asked for, and is refused where there is nothing to scale.

mod common;

use assert_cmd::Command;
use common::*;
use glam::DVec3;
use probecut::probe::read::{LayoutChoice, read_probe};
use probecut::render::check::map_irradiance;

fn probecut() -> Command {
    Command::cargo_bin("probecut").unwrap()
}

#[test]
fn every_format_names_version_probe_count_frame_and_units() {
    let dir = tempfile::tempdir().unwrap();
    let probe = shipped("quarry_01_latlong.hdr");
    let mut cmd = probecut();
    cmd.args(["convert", probe.to_str().unwrap(), "-n", "8", "--no-check", "--out-dir"]).arg(dir.path());
    for (name, _) in CLIENT_FORMATS {
        cmd.args(["--format", name]);
    }
    cmd.assert().success();
    for (name, ext) in CLIENT_FORMATS {
        let text = std::fs::read_to_string(dir.path().join(format!("quarry_01_latlong-8.{ext}"))).unwrap();
        for needle in [
            format!("probecut {}: 8 ", env!("CARGO_PKG_VERSION")),
            "quarry_01_latlong.hdr (Radiance HDR latlong 1024x512)".to_string(),
            "frame: ".into(),
            "units: ".into(),
            "energy (sum L dw, RGB)".into(),
        ] {
            assert!(text.contains(&needle), "{name}: no {needle:?} in its header");
        }
    }
    let gltf: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("quarry_01_latlong-8.gltf")).unwrap()).unwrap();
    assert_eq!(gltf["asset"]["version"], "2.0");
    assert_eq!(gltf["extensionsUsed"][0], "KHR_lights_punctual");
    assert_eq!(gltf["extensions"]["KHR_lights_punctual"]["lights"].as_array().unwrap().len(), 8);
    // XML comments may not hold "--" (the settings' flags do).
    let xml = std::fs::read_to_string(dir.path().join("quarry_01_latlong-8.xml")).unwrap();
    let comment = &xml[xml.find("<!--").unwrap() + 4..xml.find("-->").unwrap()];
    assert!(!comment.contains("--"), "{comment}");
    assert_eq!(xml.matches("<emitter type=\"directional\"").count(), 8);
}

#[test]
fn illuminance_puts_the_upward_plane_at_the_lux_asked() {
    let dir = tempfile::tempdir().unwrap();
    let probe = shipped("quarry_01_latlong.hdr");
    let out = dir.path().join("lights.gltf");
    let json = dir.path().join("lights.json");
    probecut()
        .args(["convert", probe.to_str().unwrap(), "-n", "16", "--no-check", "--illuminance", "100000", "--out-dir"])
        .arg(dir.path())
        .arg("--format")
        .arg(format!("gltf={}", out.display()))
        .arg("--json")
        .arg(&json)
        .assert()
        .success();
    let gltf: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let (decoded, _) = read_probe(&probe, LayoutChoice::Auto).unwrap();
    let upward = map_irradiance(&decoded, DVec3::Y);
    let k = gltf["asset"]["extras"]["lux_per_unit"].as_f64().unwrap();
    assert!(rel(k * upward, 1e5) < 1e-9, "{k} lux per unit, probe {upward} upwards");
    // The lights themselves. With the default's horizon cut every region lies on
    // one side of the horizon: a region above it has `sum Y dw max(0, w.y) = M.y`
    // (`M = sum Y dw w`), and its light, of luminance `Y = |M| / c` (`c` the JSON's
    // concentration) in the direction `M / |M|`, gives `Y d.y = M.y / c`; a region
    // below gives 0 both ways. So `sum c Y max(0, d.y)` is the probe's upward
    // illuminance, and `sum Y max(0, d.y)` exceeds it by the regions' `1 / c`.
    let lights = gltf["extensions"]["KHR_lights_punctual"]["lights"].as_array().unwrap();
    let listed = serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let listed = listed["lights"].as_array().unwrap();
    assert_eq!(lights.len(), listed.len());
    let nodes = gltf["nodes"].as_array().unwrap();
    let (mut lux, mut kept) = (0.0, 0.0);
    for (i, (l, j)) in lights.iter().zip(listed).enumerate() {
        let c: Vec<f64> = l["color"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        let y = probecut::color::luminance([c[0], c[1], c[2]]) * l["intensity"].as_f64().unwrap();
        let q: Vec<f64> = nodes[i + 1]["rotation"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        let towards = -(glam::DQuat::from_xyzw(q[0], q[1], q[2], q[3]) * DVec3::NEG_Z);
        lux += y * towards.y.max(0.0);
        kept += j["concentration"].as_f64().unwrap() * y * towards.y.max(0.0);
    }
    assert!(rel(kept, 1e5) < 1e-6, "the lights' regions give {kept} lux on an upward plane");
    assert!(lux > kept && rel(lux, 1e5) < 0.05, "the lights give {lux} lux on an upward plane");
    assert!(std::fs::read_to_string(&out).unwrap().contains("--illuminance 100000 lux"));
}

#[test]
fn illuminance_without_light_above_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("below.pfm");
    let mut px = vec![[0.0f32; 3]; 32 * 16];
    px[15 * 32 + 3] = [5.0; 3]; // the bottom row: below every upward plane
    write_pfm(&p, 32, 16, &px);
    let out = probecut()
        .args(["convert", p.to_str().unwrap(), "-n", "1", "--no-check", "--illuminance", "1000", "--out-dir"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no light on an upward plane"), "{err}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "nothing written");
    for bad in ["0", "-5", "nan", "inf"] {
        probecut().args(["convert", p.to_str().unwrap(), "--illuminance", bad]).assert().failure();
    }
}

#[test]
fn intensities_beyond_f32_are_refused_not_written_as_infinity() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("dim.pfm");
    let mut px = vec![[0.0f32; 3]; 32 * 16];
    px[4 * 32 + 3] = [1.0; 3];
    write_pfm(&p, 32, 16, &px);
    for format in ["usd", "gltf"] {
        let out = probecut()
            .args(["convert", p.to_str().unwrap(), "-n", "1", "--no-check", "--illuminance", "1e300", "--format"])
            .arg(format)
            .arg("--out-dir")
            .arg(dir.path())
            .output()
            .unwrap();
        assert!(!out.status.success(), "{format}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("does not fit") && err.contains("32-bit floats"), "{format}: {err}");
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "nothing written");
}
