//! `probecut convert a b c ...` and directories: each probe as a run of its own would
//! convert it, in parallel, one failure stopping none of the others.

mod common;

use assert_cmd::Command;
use common::shipped;
use std::path::Path;

fn probecut() -> Command {
    Command::cargo_bin("probecut").unwrap()
}

fn read_dir_sorted(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap()))
        .collect();
    v.sort();
    v
}

#[test]
fn a_batch_writes_what_separate_runs_write_and_reports_failures() {
    let dir = tempfile::tempdir().unwrap();
    let probes = dir.path().join("probes");
    std::fs::create_dir(&probes).unwrap();
    for name in ["quarry_01_latlong.hdr", "quarry_01_angular_derived.hdr"] {
        std::fs::copy(shipped(name), probes.join(name)).unwrap();
    }
    std::fs::write(probes.join("broken.hdr"), b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 4 +X 8\n").unwrap();
    std::fs::write(probes.join("notes.txt"), b"not a probe").unwrap();
    let (one, batch) = (dir.path().join("one"), dir.path().join("batch"));
    for name in ["quarry_01_latlong.hdr", "quarry_01_angular_derived.hdr"] {
        let p = probes.join(name);
        let args = ["convert", p.to_str().unwrap(), "-n", "16", "--no-check", "--out-dir", one.to_str().unwrap()];
        assert!(probecut().args(args).output().unwrap().status.success());
    }
    let out = probecut()
        .args(["convert", probes.to_str().unwrap(), "-n", "16", "--no-check", "--out-dir", batch.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "a failed file fails the batch: {err}");
    assert!(err.contains("3 probes: 2 converted, 1 failed"), "{err}");
    assert!(err.lines().any(|l| l.starts_with("probecut: error:") && l.contains("broken.hdr")), "{err}");
    assert_eq!(read_dir_sorted(&one), read_dir_sorted(&batch), "the same files, byte for byte");

    // Files named one by one work too, and named outputs are refused with several probes.
    let (a, b) = (probes.join("quarry_01_latlong.hdr"), probes.join("quarry_01_angular_derived.hdr"));
    let named = probecut()
        .args(["convert", a.to_str().unwrap(), b.to_str().unwrap(), "--no-check", "--json", "x.json"])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&named.stderr).contains("use --out-dir"), "{named:?}");
}
