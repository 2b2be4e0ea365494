//! The binary as a user meets it: outputs, one-line errors, no partial files.

mod common;

use assert_cmd::Command;
use common::*;
use std::path::Path;

fn probecut() -> Command {
    Command::cargo_bin("probecut").unwrap()
}

/// Runs and expects failure with exactly one line on stderr containing `needle`.
fn fails_with(args: &[&str], needle: &str) {
    let out = probecut().args(args).output().unwrap();
    assert!(!out.status.success(), "{args:?} should fail");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: not one line: {err}");
    assert!(err.contains(needle), "{args:?}: {err:?} lacks {needle:?}");
    assert!(!err.contains("panicked") && !err.contains("RUST_BACKTRACE"), "{err}");
}

fn no_temp_files(dir: &Path) {
    for e in std::fs::read_dir(dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.ends_with(".tmp"), "left a temporary file {name}");
    }
}

#[test]
fn convert_shipped_probe_writes_pbrt_and_json() {
    let dir = tempfile::tempdir().unwrap();
    let probe = shipped("quarry_01_latlong.hdr");
    let out = probecut()
        .args(["convert", probe.to_str().unwrap(), "-n", "64", "--no-check", "--out-dir"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("64 lights (asked 64)"), "{err}");
    let pbrt = std::fs::read_to_string(dir.path().join("quarry_01_latlong-64.pbrt")).unwrap();
    assert_eq!(pbrt.matches("LightSource \"distant\"").count(), 64);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("quarry_01_latlong-64.json")).unwrap()).unwrap();
    assert_eq!(json["frame"], "pbrt");
    assert_eq!(json["probe"]["layout"], "latlong");
    assert_eq!(json["probe"]["width"], 1024);
    assert_eq!(json["probe"]["height"], 512);
    assert_eq!(json["probe"]["energy_rgb"].as_array().unwrap().len(), 3);
    let lights = json["lights"].as_array().unwrap();
    assert_eq!(lights.len(), 64);
    for l in lights {
        let d: Vec<f64> = l["direction"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        assert!((d.iter().map(|v| v * v).sum::<f64>().sqrt() - 1.0).abs() < 1e-9);
        assert!(l["rgb"].as_array().unwrap().len() == 3);
        assert!(l["solid_angle"].as_f64().unwrap() > 0.0);
        assert!(l["energy_fraction"].as_f64().unwrap() > 0.0);
        assert_eq!(l["region"]["image"], "probe");
        assert!(l["region"]["x1"].as_u64().unwrap() > l["region"]["x0"].as_u64().unwrap());
    }
    no_temp_files(dir.path());
}

#[test]
fn pbrt_to_stdout_and_frames_and_transform() {
    let probe = shipped("quarry_01_latlong.hdr");
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("l.json");
    let out = probecut()
        .args(["convert", probe.to_str().unwrap(), "-n", "4", "--no-check", "--pbrt", "-", "--pbrt-version", "3"])
        .args(["--pbrt-transform", "Rotate -90 1 0 0", "--frame", "mitsuba", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("  Rotate -90 1 0 0\n"));
    assert!(text.contains("\"point from\""));
    assert!(!text.contains("point3"));
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(j["frame"], "mitsuba");
}

#[test]
fn missing_file() {
    fails_with(&["convert", "/nonexistent/probe.hdr"], "cannot read /nonexistent/probe.hdr");
}

#[test]
fn unknown_format() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x.hdr");
    std::fs::write(&p, b"hello world").unwrap();
    fails_with(&["convert", p.to_str().unwrap()], "not an OpenEXR, Radiance .hdr or PFM file");
}

#[test]
fn truncated_files_of_every_format() {
    let dir = tempfile::tempdir().unwrap();
    let hdr = std::fs::read(shipped("quarry_01_latlong.hdr")).unwrap();
    let p = dir.path().join("cut.hdr");
    std::fs::write(&p, &hdr[..hdr.len() / 2]).unwrap();
    fails_with(&["convert", p.to_str().unwrap(), "--out-dir", dir.path().to_str().unwrap()], "truncated or corrupt");
    let pfm = dir.path().join("cut.pfm");
    write_pfm(&pfm, 8, 4, &[[1.0; 3]; 32]);
    let bytes = std::fs::read(&pfm).unwrap();
    std::fs::write(&pfm, &bytes[..bytes.len() - 10]).unwrap();
    fails_with(&["convert", pfm.to_str().unwrap()], "truncated or corrupt");
    {
        let shared = shared_probes();
        let exr = std::fs::read(shared.join("grace_latlong.exr")).unwrap();
        let p = dir.path().join("cut.exr");
        std::fs::write(&p, &exr[..exr.len() / 3]).unwrap();
        fails_with(&["convert", p.to_str().unwrap()], "OpenEXR file is truncated or corrupt");
    }
    no_temp_files(dir.path());
    // Nothing was written for a failed conversion.
    assert!(!dir.path().join("cut-64.pbrt").exists());
}

#[test]
fn layout_that_does_not_fit() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("odd.pfm");
    write_pfm(&p, 6, 4, &[[1.0; 3]; 24]);
    fails_with(&["convert", p.to_str().unwrap()], "pass --layout latlong or --layout angular");
    fails_with(&["convert", p.to_str().unwrap(), "--layout", "angular"], "must be square");
}

#[test]
fn zero_lights_is_refused() {
    let p = shipped("quarry_01_latlong.hdr");
    let out = probecut().args(["convert", p.to_str().unwrap(), "-n", "0"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("0 is not in 1..=1000000"));
}

#[test]
fn all_black_probe_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("black.pfm");
    write_pfm(&p, 8, 4, &[[0.0; 3]; 32]);
    fails_with(&["convert", p.to_str().unwrap()], "holds no light");
}

#[test]
fn nan_inf_negative_refused_then_sanitized() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.pfm");
    let mut px = vec![[1.0f32; 3]; 32];
    px[5] = [f32::NAN, 1.0, 1.0];
    px[9] = [f32::INFINITY, 1.0, -2.0];
    write_pfm(&p, 8, 4, &px);
    fails_with(
        &["convert", p.to_str().unwrap()],
        "1 NaN, 1 Inf and 1 negative channel values (first at pixel x=5, y=0)",
    );
    let out = probecut()
        .args(["convert", p.to_str().unwrap(), "--no-check", "--sanitize", "-n", "4", "--out-dir"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(dir.path().join("bad-4.json")).unwrap();
    assert!(text.contains("--sanitize replaced"));
    // serde_json writes a non-finite f64 as null: every light number must be a real number.
    let json: serde_json::Value = serde_json::from_str(&text).unwrap();
    for l in json["lights"].as_array().unwrap() {
        for key in ["direction", "rgb"] {
            assert!(l[key].as_array().unwrap().iter().all(|v| v.as_f64().is_some_and(f64::is_finite)));
        }
    }
}

#[test]
fn unwritable_output_fails_cleanly() {
    let p = shipped("quarry_01_latlong.hdr");
    fails_with(
        &["convert", p.to_str().unwrap(), "--pbrt", "/nonexistent-dir/x.pbrt", "--json", "-"],
        "cannot write /nonexistent-dir/x.pbrt",
    );
}

#[test]
fn one_pixel_probe_reports_its_shortfall() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("one.pfm");
    let mut px = vec![[0.0f32; 3]; 32 * 16];
    px[100] = [5.0; 3];
    write_pfm(&p, 32, 16, &px);
    let out = probecut()
        .args(["convert", p.to_str().unwrap(), "--no-check", "-n", "64", "--out-dir"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("1 light (asked 64)") && err.contains("only 1 non-zero cell"), "{err}");
}

/// Writing to a device must write to it, not rename a file over it.
#[cfg(unix)]
#[test]
fn writing_to_dev_null_keeps_it_a_device() {
    use std::os::unix::fs::FileTypeExt;
    let p = shipped("quarry_01_latlong.hdr");
    let out = probecut()
        .args(["convert", p.to_str().unwrap(), "--no-check", "-n", "4", "--pbrt", "/dev/null", "--json", "/dev/null"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());
}

#[test]
fn culling_flags_report_what_was_left_out() {
    let dir = tempfile::tempdir().unwrap();
    let p = shipped("quarry_01_latlong.hdr");
    let json = dir.path().join("c.json");
    let out = probecut()
        .args(["convert", p.to_str().unwrap(), "--no-check", "-n", "64", "--hemisphere", "+y", "--pbrt", "-", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("64 lights (asked 64)") && err.contains("left out 13."), "{err}");
    assert!(String::from_utf8_lossy(&out.stdout).contains("# note: left out"));
    let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(j["left_out"].as_array().unwrap().len(), 1);
    fails_with(&["convert", p.to_str().unwrap(), "--hemisphere", "0,0,0"], "is not an axis");
    fails_with(&["convert", p.to_str().unwrap(), "--min-energy", "2"], "--min-energy takes a fraction");
}

#[test]
fn bad_check_scene_fails_before_writing_anything() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("bad.json");
    std::fs::write(&scene, "{\"camera\": 1}").unwrap();
    let out_dir = dir.path().join("out");
    let p = shipped("quarry_01_latlong.hdr");
    fails_with(
        &[
            "convert",
            p.to_str().unwrap(),
            "--check-scene",
            scene.to_str().unwrap(),
            "--out-dir",
            out_dir.to_str().unwrap(),
        ],
        "scene",
    );
    assert!(!out_dir.exists(), "a failed run wrote its outputs");
}

#[test]
fn hemisphere_from_a_scene_takes_its_ground_plane() {
    let dir = tempfile::tempdir().unwrap();
    let p = shipped("quarry_01_latlong.hdr");
    let json = |spec: &str| {
        let path = dir.path().join(format!("{}.json", spec.replace(':', "_")));
        let out = probecut()
            .args([
                "convert",
                p.to_str().unwrap(),
                "--no-check",
                "-n",
                "16",
                "--hemisphere",
                spec,
                "--pbrt",
                "/dev/null",
            ])
            .arg("--json")
            .arg(&path)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        std::fs::read_to_string(&path).unwrap()
    };
    // The preset's ground plane is y = 0 facing +y: the same lights as --hemisphere +y.
    let strip = |s: String| s.lines().filter(|l| !l.contains("\"path\"")).collect::<Vec<_>>().join("\n");
    assert_eq!(strip(json("scene:sphere-on-plane")), strip(json("+y")));
    fails_with(&["convert", p.to_str().unwrap(), "--hemisphere", "scene:sphere"], "no single unbounded ground plane");
}

/// All outputs or none: a JSON path that cannot be written leaves no pbrt snippet.
#[test]
fn a_failed_output_writes_none_of_the_others() {
    let dir = tempfile::tempdir().unwrap();
    let p = shipped("quarry_01_latlong.hdr");
    let pbrt = dir.path().join("x.pbrt");
    fails_with(
        &[
            "convert",
            p.to_str().unwrap(),
            "--no-check",
            "--pbrt",
            pbrt.to_str().unwrap(),
            "--json",
            dir.path().to_str().unwrap(),
        ],
        "it is a directory",
    );
    assert!(!pbrt.exists());
    let out_dir = dir.path().join("fresh");
    fails_with(
        &[
            "convert",
            p.to_str().unwrap(),
            "--no-check",
            "--out-dir",
            out_dir.to_str().unwrap(),
            "--overlay",
            "/nonexistent/o.png",
        ],
        "cannot write /nonexistent/o.png",
    );
    assert!(!out_dir.exists(), "no outputs, no empty output directory");
    no_temp_files(dir.path());
    fails_with(&["convert", p.to_str().unwrap(), "--pbrt", "-", "--json", "-"], "standard output");
}

/// Options that change the lights (from the default: variance cuts since issue 12,
/// so `--method median-cut` is the change) change the default names, and are written down.
#[test]
fn settings_name_and_describe_the_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let p = shipped("quarry_01_latlong.hdr");
    let out = probecut()
        .args([
            "convert",
            p.to_str().unwrap(),
            "--no-check",
            "-n",
            "64",
            "--method",
            "median-cut",
            "--min-energy",
            "0.01",
        ])
        .args(["--fold", "--frame", "mitsuba", "--out-dir"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("folded into their nearest kept light"));
    let stem = dir.path().join("quarry_01_latlong-64-median-cut-folded");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(stem.with_extension("json")).unwrap()).unwrap();
    assert_eq!(json["settings"]["method"], "median-cut");
    assert_eq!(json["settings"]["min_energy"], 0.01);
    assert_eq!(json["settings"]["fold"], true);
    assert_eq!(json["frame"], "mitsuba");
    // The pbrt snippet stays in pbrt's frame whatever --frame says.
    let pbrt = std::fs::read_to_string(stem.with_extension("pbrt")).unwrap();
    assert!(pbrt.contains("# frame: pbrt") && pbrt.contains("# settings: --method median-cut"));
    assert!(!pbrt.contains("Sum"));
}
