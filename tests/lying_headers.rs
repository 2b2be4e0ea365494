//! Files whose headers claim more than they hold: each is refused in one line
//! naming the file, before any large allocation. The binary runs under a 1 GB
//! address-space limit, where an allocation of the claimed size aborts
//! (`memory allocation of N bytes failed`, exit 134).

mod common;

use common::*;
use std::path::Path;

/// `probecut convert PROBE --no-check` under `ulimit -v 1000000`: exit code and stderr.
fn convert_limited(probe: &Path, out_dir: &Path, extra: &[&str]) -> (Option<i32>, String) {
    let out = std::process::Command::new("bash")
        .arg("-c")
        .arg("ulimit -v 1000000 && exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_probecut"))
        .args(["convert", probe.to_str().unwrap(), "--no-check", "--out-dir", out_dir.to_str().unwrap()])
        .args(extra)
        .output()
        .unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// Refused with exit 1 and one line naming the file and containing every needle; nothing written.
fn refused(probe: &Path, needles: &[&str]) {
    let out = tempfile::tempdir().unwrap();
    let (code, err) = convert_limited(probe, out.path(), &[]);
    let name = probe.display().to_string();
    assert_eq!(code, Some(1), "{name}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{name}: not one line: {err}");
    assert!(err.contains(&name), "{err}");
    for needle in needles {
        assert!(err.contains(needle), "{err:?} lacks {needle:?}");
    }
    assert_eq!(std::fs::read_dir(out.path()).unwrap().count(), 0, "{name}: wrote something");
}

/// Offset of the 16 value bytes of the `dataWindow` attribute in an EXR file.
fn data_window_at(bytes: &[u8]) -> usize {
    let key = b"dataWindow\0box2i\0\x10\0\0\0";
    bytes.windows(key.len()).position(|w| w == key).expect("a dataWindow attribute") + key.len()
}

fn with_data_window(bytes: &[u8], window: [i32; 4]) -> Vec<u8> {
    let mut b = bytes.to_vec();
    let at = data_window_at(&b);
    for (i, v) in window.iter().enumerate() {
        b[at + 4 * i..at + 4 * i + 4].copy_from_slice(&v.to_le_bytes());
    }
    b
}

/// A small float RGB EXR: ZIP scan lines (16 to a chunk) as most probes are, or
/// the exr crate's default 64 x 64 RLE tiles.
fn small_exr(w: usize, h: usize, tiled: bool) -> Vec<u8> {
    use exr::prelude::*;
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("small.exr");
    let encoding = if tiled { Encoding::FAST_LOSSLESS } else { Encoding::SMALL_LOSSLESS };
    let channels = SpecificChannels::rgb(|_: Vec2<usize>| (0.5f32, 0.5f32, 0.5f32));
    Image::from_encoded_channels((w, h), encoding, channels).write().to_file(&p).unwrap();
    std::fs::read(p).unwrap()
}

/// 100000000 x 100000000 from a 64 x 32 file: its millions of chunks cannot be in the file.
#[test]
fn exr_data_window_of_1e8_squared_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("huge.exr");
    for (tiled, chunks) in [(false, "6250000"), (true, "2441406250000")] {
        std::fs::write(&p, with_data_window(&small_exr(64, 32, tiled), [0, 0, 99_999_999, 99_999_999])).unwrap();
        refused(&p, &[&format!("the header declares {chunks} chunks"), "truncated, or a corrupt dataWindow"]);
    }
}

/// 2^24 x 32 keeps the file's chunk count but is 2^29 pixels: over the default limit,
/// refused with the memory it would need.
#[test]
fn exr_wider_than_the_pixel_limit_is_refused_with_its_memory() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("wide.exr");
    std::fs::write(&p, with_data_window(&small_exr(64, 32, false), [0, 0, (1 << 24) - 1, 31])).unwrap();
    refused(&p, &["16777216x32 pixels, more than the limit of 268435456", "would need 12.9 GB", "--max-pixels"]);
}

/// 64 x 2^22 is within the pixel limit (2^28), but 2^18 chunks cannot fit in a 1 kB file:
/// refused before the decoder allocates the 3 GB those pixels need.
#[test]
fn exr_chunk_table_must_fit_in_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("tall.exr");
    std::fs::write(&p, with_data_window(&small_exr(64, 32, false), [0, 0, 63, (1 << 22) - 1])).unwrap();
    refused(&p, &["chunks, which need at least", "truncated, or a corrupt dataWindow"]);
}

#[test]
fn exr_inverted_data_window_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("inverted.exr");
    std::fs::write(&p, with_data_window(&small_exr(64, 32, false), [0, 31, 63, 0])).unwrap();
    refused(&p, &["inverted dataWindow: min (0, 31), max (63, 0)"]);
}

/// One changed byte of a real file's dataWindow: ymin = 2^24 (inverted), ymin = 1024 > ymax,
/// and ymax + 2^24 (17 million rows), in the PIZ and the ZIP probe.
#[test]
fn real_exr_with_one_data_window_byte_changed() {
    let shared = shared_probes();
    let dir = tempfile::tempdir().unwrap();
    for name in ["office_piz_latlong.exr", "grace_latlong.exr"] {
        let bytes = std::fs::read(shared.join(name)).unwrap();
        let at = data_window_at(&bytes);
        for (byte, value, needle) in [
            (7, 1, "inverted dataWindow"),          // ymin's high byte: 2^24
            (5, 0x10, "inverted dataWindow"),       // ymin = 4096, past ymax
            (15, 1, "chunks, which need at least"), // ymax's high byte: 2^24 more rows
        ] {
            let mut b = bytes.clone();
            b[at + byte] = value;
            let p = dir.path().join(format!("{byte}-{name}"));
            std::fs::write(&p, b).unwrap();
            refused(&p, &[needle]);
        }
    }
}

/// 82 bytes claiming 16384 x 16384 RGB (3.2 GB): the file length is checked first.
#[test]
fn pfm_header_claiming_more_than_the_file_holds() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("claim.pfm");
    let mut bytes = b"PF\n16384 16384\n-1.0\n".to_vec();
    bytes.resize(82, 0);
    std::fs::write(&p, bytes).unwrap();
    refused(&p, &["expected 3221225472 bytes of pixel data (16384x16384 RGB), found 62"]);
}

/// The limit is the user's: a lower --max-pixels refuses what the default reads,
/// in every subcommand that reads a probe.
#[test]
fn max_pixels_is_honoured_by_every_reader() {
    let probe = shipped("quarry_01_latlong.hdr");
    let dir = tempfile::tempdir().unwrap();
    let (code, err) = convert_limited(&probe, dir.path(), &["--max-pixels", "1000"]);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("more than the limit of 1000") && err.contains("raise --max-pixels"), "{err}");
    let out = dir.path().join("x.png");
    let p = probe.to_str().unwrap();
    let o = out.to_str().unwrap();
    for args in [
        vec!["overlay", p, "-o", o, "--max-pixels", "1000"],
        vec!["render", p, "-o", o, "--max-pixels", "1000"],
        vec!["report", p, "--out-dir", dir.path().to_str().unwrap(), "--max-pixels", "1000"],
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_probecut")).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains("more than the limit of 1000"), "{args:?}: {err}");
    }
    let (code, err) = convert_limited(&probe, dir.path(), &["--max-pixels", "100000000"]);
    assert_eq!(code, Some(0), "{err}");
}
