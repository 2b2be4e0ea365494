//! Issue 10's silent losses and misleading outputs, one test each: every case
//! below exited 0 with a lost or wrong output (or said the wrong thing) before.

mod common;

use assert_cmd::Command;
use common::{shipped, write_pfm};
use std::path::Path;

fn probecut() -> Command {
    Command::cargo_bin("probecut").unwrap()
}

fn quarry() -> String {
    shipped("quarry_01_latlong.hdr").display().to_string()
}

/// Runs in `dir`; returns (status code, stderr).
fn run_in(dir: &Path, args: &[&str]) -> (i32, String) {
    let out = probecut().current_dir(dir).args(args).output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// Files in `dir` and below, as sorted relative paths.
fn files(dir: &Path) -> Vec<String> {
    let mut found = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            if e.path().is_dir() {
                stack.push(e.path());
            } else {
                found.push(e.path().strip_prefix(dir).unwrap().display().to_string());
            }
        }
    }
    found.sort();
    found
}

/// Fails with one line containing `needle` and leaves `dir` empty.
fn refused(dir: &Path, args: &[&str], needle: &str) {
    let (code, err) = run_in(dir, args);
    assert_eq!(code, 1, "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: one line, got {err}");
    assert!(err.contains(needle), "{args:?}: {err}");
    assert!(files(dir).is_empty(), "{args:?} left {:?}", files(dir));
}

#[test]
fn two_outputs_to_one_file_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let q = quarry();
    refused(
        dir.path(),
        &["convert", &q, "--no-check", "--pbrt", "x", "--json", "x"],
        "two outputs would be written to x",
    );
    refused(
        dir.path(),
        &["convert", &q, "--no-check", "--json", "x.png", "--overlay", "x.png"],
        "two outputs would be written",
    );
}

#[test]
fn an_overlay_to_stdout_is_refused_before_anything_is_rendered_or_written() {
    // The overlay is drawn before the check (so that the grid can go): a PNG to `-`
    // is refused there, with the quick check on, and nothing is left behind.
    let dir = tempfile::tempdir().unwrap();
    let q = quarry();
    refused(dir.path(), &["convert", &q, "--overlay", "-"], "give it a path, not `-`");
}

#[test]
fn intensities_beyond_f32_are_refused_not_written_as_inf() {
    let dir = tempfile::tempdir().unwrap();
    let probe = dir.path().join("hot.pfm");
    write_pfm(&probe, 8, 4, &[[1e38; 3]; 32]);
    let (code, err) =
        run_in(dir.path(), &["convert", probe.to_str().unwrap(), "-n", "1", "--no-check", "--out-dir", "o"]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("does not fit pbrt's 32-bit floats"), "{err}");
    assert_eq!(files(dir.path()), ["hot.pfm"]);
}

#[test]
fn no_light_left_is_an_error_not_an_empty_snippet() {
    let dir = tempfile::tempdir().unwrap();
    let q = quarry();
    refused(dir.path(), &["convert", &q, "--no-check", "--min-energy", "0.999999"], "no light is left");
    refused(dir.path(), &["convert", &q, "--no-check", "--min-energy", "0.9", "--fold"], "no light is left");
    refused(dir.path(), &["convert", &q, "--no-check", "--cull-below", "+y", "--hemisphere", "-y"], "no light is left");
    // An even sky in 256 lights: each holds 1/256 of the energy, under 1%.
    let even = tempfile::tempdir().unwrap();
    let probe = even.path().join("even.pfm");
    write_pfm(&probe, 64, 32, &[[1.0; 3]; 64 * 32]);
    let probe = probe.display().to_string();
    refused(
        dir.path(),
        &["convert", &probe, "--no-check", "-n", "256", "--min-energy", "0.01"],
        "drops all 256 lights",
    );
}

#[test]
fn closed_stdout_and_full_devices_lose_nothing_silently() {
    let dir = tempfile::tempdir().unwrap();
    let bin = assert_cmd::cargo::cargo_bin("probecut");
    let q = quarry();
    let closed = std::process::Command::new("bash")
        .current_dir(dir.path())
        .arg("-c")
        .arg(format!("exec '{}' convert '{q}' --no-check --json - >&-", bin.display()))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&closed.stderr);
    assert_eq!(closed.status.code(), Some(1), "{err}");
    assert!(err.contains("standard output is closed"), "{err}");
    assert!(files(dir.path()).is_empty(), "the .pbrt of the set is not left: {:?}", files(dir.path()));
    // Linux always has /dev/full (every write fails with ENOSPC).
    #[cfg(target_os = "linux")]
    refused(dir.path(), &["convert", &q, "--no-check", "--json", "/dev/full"], "cannot write /dev/full");
    // A reader that stops early (`| head`) ends the command quietly, with SIGPIPE's status.
    let piped = std::process::Command::new("bash")
        .current_dir(dir.path())
        .arg("-c")
        .arg(format!(
            "'{}' convert '{q}' -n 4096 --no-check --json - --pbrt p.pbrt | head -c 10 >/dev/null; echo ${{PIPESTATUS[0]}}",
            bin.display()
        ))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&piped.stderr);
    assert_eq!(String::from_utf8_lossy(&piped.stdout).trim(), "141", "{err}");
    assert!(!err.contains("error"), "{err}");
}

#[test]
fn misleading_messages_say_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("afile"), b"x").unwrap();
    let q = quarry();
    let (code, err) = run_in(dir.path(), &["convert", &q, "--no-check", "--out-dir", "afile"]);
    assert!(code == 1 && err.contains("afile is a file, not a directory"), "{err}");
    let (code, err) = run_in(dir.path(), &["convert", &q, "-n", "-1"]);
    assert!(code == 1 && err.contains("-1 is not in 1..="), "{err}");
}

#[test]
fn check_pictures_go_beside_the_named_outputs_in_the_same_set() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("lights")).unwrap();
    let cache = dir.path().join("cache");
    let out = probecut()
        .current_dir(dir.path())
        .env("PROBECUT_CACHE_DIR", &cache)
        .args(["convert", &quarry(), "-n", "8", "--pbrt", "lights/a.pbrt", "--json", "lights/a.json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!dir.path().join("probecut-out").exists(), "nothing in ./probecut-out");
    let written = files(&dir.path().join("lights"));
    assert!(written.contains(&"quarry_01_latlong-8-check.png".to_string()), "{written:?}");
    assert_eq!(written.len(), 5, "{written:?}");
}

#[test]
fn pbrt_headers_say_what_was_written() {
    let dir = tempfile::tempdir().unwrap();
    let q = quarry();
    let (code, err) = run_in(
        dir.path(),
        &["convert", &q, "-n", "4", "--no-check", "--intensity", "moment", "--pbrt-version", "3"]
            .into_iter()
            .chain(["--pbrt-transform", "Rotate -90 1 0 0 Scale -1 1 1", "--hemisphere", "+y", "--pbrt", "a.pbrt"])
            .collect::<Vec<_>>(),
    );
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("intensities/probe "), "the summary gives the written intensities too: {err}");
    let text = std::fs::read_to_string(dir.path().join("a.pbrt")).unwrap();
    // The intensities written, summed, are what the header says was written.
    let written: Vec<[f64; 3]> = text
        .lines()
        .filter_map(|l| l.split("\"rgb L\" [").nth(1))
        .map(|v| {
            let n: Vec<f64> = v.trim_end_matches(']').split_whitespace().map(|x| x.parse().unwrap()).collect();
            [n[0], n[1], n[2]]
        })
        .collect();
    let sum = written.iter().fold([0.0; 3], |a, l| [a[0] + l[0], a[1] + l[1], a[2] + l[2]]);
    let header = text.lines().find(|l| l.starts_with("# intensities written (--intensity moment)")).expect("{text}");
    let said: Vec<f64> = header
        .split("sum of L [")
        .nth(1)
        .unwrap()
        .split(']')
        .next()
        .unwrap()
        .split(' ')
        .map(|x| x.parse().unwrap())
        .collect();
    for c in 0..3 {
        assert!((said[c] - sum[c]).abs() <= 1e-5 * sum[c], "{header} vs {sum:?}");
    }
    assert!(text.contains("\n  Rotate -90 1 0 0\n  Scale -1 1 1\n"), "one statement per line:\n{text}");
    assert!(text.contains("--pbrt-transform \"Rotate -90 1 0 0 Scale -1 1 1\""), "in the settings line:\n{text}");
    assert!(text.contains("Integrator \"path\""), "the many-lights note for pbrt-v3:\n{text}");
    assert!(text.contains("in the probe frame"), "the horizon's frame is named:\n{text}");
    let angular = shipped("quarry_01_angular_derived.hdr").display().to_string();
    let (code, err) =
        run_in(dir.path(), &["convert", &angular, "-n", "4", "--no-check", "--pbrt", "b.pbrt", "--json", "b.json"]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(dir.path().join("b.pbrt")).unwrap();
    assert!(!text.contains("the lat-long map") && !text.contains("0.000000%"), "{text}");
}

/// A format that cannot carry the residual sky says so in its header instead of
/// dropping it silently; one that carries it does not.
#[test]
fn formats_without_a_sky_map_say_the_residual_is_elsewhere() {
    let dir = tempfile::tempdir().unwrap();
    let (code, err) = run_in(
        dir.path(),
        &["convert", &quarry(), "--sun", "--no-check", "--out-dir", "o", "--format", "blender", "--format", "gltf"],
    );
    assert_eq!(code, 0, "{err}");
    let read =
        |ext: &str| std::fs::read_to_string(dir.path().join(format!("o/quarry_01_latlong-64-sun.{ext}"))).unwrap();
    assert!(read("gltf").contains("the residual sky ("), "glTF does not name the missing sky");
    assert!(!read("pbrt").contains("the residual sky ("), "pbrt carries the sky as an infinite light");
    let blender = read("blender.py");
    assert!(!blender.contains("the residual sky ("), "Blender carries the sky as its world");
    assert!(blender.contains("RESIDUAL_SKY = \"quarry_01_latlong-64-sun-residual-latlong.exr\""), "{blender}");
}
