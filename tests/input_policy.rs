//! What probecut does with real files' quirks: a lossy codec's tiny negatives are
//! clamped with a note, negatives with real energy (and NaN, Inf) refused, and
//! an EXR's `chromaticities` honoured by converting to Rec.709.

use exr::meta::attribute::Chromaticities;
use exr::prelude::*;
use probecut::probe::luminance;
use probecut::probe::read::read_image;
use std::path::Path;

/// A 256 x 128 half-float sky (about 0.5, with a brighter band) as Blender's
/// DWAB worlds decode: values from the lossy codec, `negatives` of them replaced.
fn write_sky(path: &Path, negatives: &[(usize, f32)]) {
    let (w, h) = (256usize, 128usize);
    let mut pixels: Vec<[f32; 3]> =
        (0..w * h).map(|i| [0.5 + (i % 7) as f32 * 0.01, 0.5, 0.45 + ((i / w) % 5) as f32 * 0.02]).collect();
    for &(i, v) in negatives {
        pixels[i][i % 3] = v;
    }
    let channels = SpecificChannels::rgb(|q: Vec2<usize>| {
        let p = pixels[q.y() * w + q.x()];
        (f16::from_f32(p[0]), f16::from_f32(p[1]), f16::from_f32(p[2]))
    });
    Image::from_channels((w, h), channels).write().to_file(path).unwrap();
}

/// `probecut convert PROBE --no-check --json OUT.json ARGS`: success, stderr, JSON.
fn convert(probe: &Path, dir: &Path, args: &[&str]) -> (bool, String, Option<serde_json::Value>) {
    let json = dir.join("out.json");
    let _ = std::fs::remove_file(&json);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_probecut"))
        .args(["convert", probe.to_str().unwrap(), "-n", "8", "--no-check", "--out-dir", dir.to_str().unwrap()])
        .args(["--json", json.to_str().unwrap()])
        .args(args)
        .output()
        .unwrap();
    let parsed = std::fs::read_to_string(&json).ok().map(|s| serde_json::from_str(&s).unwrap());
    (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned(), parsed)
}

fn notes(json: &serde_json::Value) -> Vec<String> {
    json["notes"].as_array().unwrap().iter().map(|n| n.as_str().unwrap().to_string()).collect()
}

/// 300 values near -0.002, as in Blender's DWAB worlds: clamped by default, and the
/// note (summary and JSON) gives the count and their tiny share of the energy.
#[test]
fn lossy_codec_ringing_is_clamped_with_a_note() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("dwab_like.exr");
    let negatives: Vec<(usize, f32)> = (0..300).map(|k| (k * 97 + 13, -0.002 - (k % 5) as f32 * 1e-4)).collect();
    write_sky(&p, &negatives);
    let (ok, err, json) = convert(&p, dir.path(), &[]);
    assert!(ok, "{err}");
    let json = json.unwrap();
    let note = notes(&json).into_iter().find(|n| n.starts_with("clamped 300 small negative")).expect("the note");
    assert!(note.contains("lossy compression ringing"), "{note}");
    // About 300 * 0.0022 against 32768 * 3 * 0.5 in equal-weight terms: of order 1e-5.
    let share: f64 = note.rsplit(": ").next().unwrap().split(' ').next().unwrap().parse().unwrap();
    assert!(share > 1e-6 && share < 1e-4, "{note}");
    assert!(err.contains("clamped 300 small negative channel values"), "{err}");
}

/// Negatives with real energy are not ringing: refused, with their share; --sanitize zeroes them.
#[test]
fn negatives_with_energy_and_nan_are_still_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("negative.exr");
    write_sky(&p, &[(5000, -40.0), (9000, -0.002)]);
    let (ok, err, json) = convert(&p, dir.path(), &[]);
    assert!(!ok && json.is_none(), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("2 negative channel values"), "{err}");
    assert!(err.contains("of the positive energy (lossy-codec ringing stays under 1e-4)"), "{err}");
    assert!(err.contains("pass --sanitize"), "{err}");
    let (ok, err, json) = convert(&p, dir.path(), &["--sanitize"]);
    assert!(ok, "{err}");
    assert!(notes(&json.unwrap()).iter().any(|n| n.starts_with("--sanitize replaced 0 NaN, 0 Inf and 2 negative")));

    let p = dir.path().join("nan.exr");
    write_sky(&p, &[(100, f32::NAN), (101, -0.002)]);
    let (ok, err, _) = convert(&p, dir.path(), &[]);
    assert!(!ok && err.contains("1 NaN, 0 Inf and 1 negative channel values"), "{err}");
}

/// A 16 x 8 float EXR of `pixels` carrying `chromaticities`.
fn write_with_primaries(path: &Path, pixels: &[[f32; 3]], c: [[f32; 2]; 4]) {
    let (w, h) = (16usize, 8usize);
    let channels = SpecificChannels::rgb(|q: Vec2<usize>| {
        let p = pixels[(q.y() * w + q.x()) % pixels.len()];
        (p[0], p[1], p[2])
    });
    let mut image = Image::from_channels((w, h), channels);
    let v = |[x, y]: [f32; 2]| Vec2(x, y);
    image.attributes.chromaticities =
        Some(Chromaticities { red: v(c[0]), green: v(c[1]), blue: v(c[2]), white: v(c[3]) });
    image.write().to_file(path).unwrap();
}

/// ProPhoto (ROMM) RGB, D50 white: the primaries of a D50-white EXR.
const PROPHOTO_D50: [[f32; 2]; 4] = [[0.7347, 0.2653], [0.1596, 0.8404], [0.0366, 0.0001], [0.3457, 0.3585]];

/// With the white adapted, R = G = B stays grey (and keeps its luminance), and the note says what was done.
#[test]
fn d50_white_primaries_keep_grey_grey() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("d50.exr");
    write_with_primaries(&p, &[[0.3; 3], [2.0; 3], [1.0, 0.2, 0.1]], PROPHOTO_D50);
    let d = read_image(&p).unwrap();
    for (px, grey) in [(d.pixels[0], 0.3f32), (d.pixels[1], 2.0)] {
        for c in px {
            assert!((c - grey).abs() <= 1e-5 * grey, "{px:?} is not grey {grey}");
        }
    }
    // ProPhoto -> linear sRGB with Bradford adaptation as Lindbloom's calculator and
    // colour-science publish it: [2.0341926 -0.7274198 -0.3067728; -0.2288108 1.2317248
    // -0.0029140; -0.0085649 -0.1532898 1.1618547], applied to (1, 0.2, 0.1).
    let published = [1.8580314, 0.0172428, 0.0769626];
    for (got, want) in d.pixels[2].iter().zip(published) {
        assert!((*got as f64 - want).abs() < 2e-4, "{:?} vs {published:?}", d.pixels[2]);
    }
    assert_eq!(d.notes.len(), 1, "{:?}", d.notes);
    assert!(
        d.notes[0].starts_with("converted from the file's chromaticities R(0.7347, 0.2653)")
            && d.notes[0].contains("white (0.3457, 0.3585) to linear Rec.709"),
        "{:?}",
        d.notes
    );
}

/// Rec.709's red and green primaries swapped in the file: the conversion swaps the
/// channels back, so the Rec.709 luminance weights used afterwards weigh the file's
/// green channel as red (0.2126) and its red as green (0.7152), as its primaries say.
#[test]
fn converted_pixels_carry_the_files_luminance() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("swapped.exr");
    let swapped = [[0.30, 0.60], [0.64, 0.33], [0.15, 0.06], [0.3127, 0.3290]];
    let file = [[1.0f32, 0.0, 0.0], [0.0, 1.0, 0.0], [0.2, 0.7, 1.5]];
    write_with_primaries(&p, &file, swapped);
    let d = read_image(&p).unwrap();
    for (got, f) in d.pixels.iter().zip(file) {
        let want = [f[1], f[0], f[2]];
        for c in 0..3 {
            assert!((got[c] - want[c]).abs() < 1e-5, "{got:?} vs {want:?}");
        }
        let y = luminance(got.map(f64::from));
        let file_y = 0.7152 * f[0] as f64 + 0.2126 * f[1] as f64 + 0.0722 * f[2] as f64;
        assert!((y - file_y).abs() < 1e-5, "{y} vs {file_y}");
    }
    // Rec.709 itself, as files round it, is left alone without a note.
    let p = dir.path().join("rec709.exr");
    write_with_primaries(&p, &file, [[0.64, 0.33], [0.3, 0.6], [0.15, 0.06], [0.31271, 0.32902]]);
    let d = read_image(&p).unwrap();
    assert!(d.notes.is_empty(), "{:?}", d.notes);
    assert_eq!(&d.pixels[..3], &file);
}

/// The conversion note reaches the JSON notes and the pbrt header.
#[test]
fn the_conversion_is_said_in_the_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("d50.exr");
    let pixels: Vec<[f32; 3]> = (0..128).map(|i| [0.2 + i as f32 * 0.01; 3]).collect();
    write_with_primaries(&p, &pixels, PROPHOTO_D50);
    let pbrt = dir.path().join("out.pbrt");
    let (ok, err, json) = convert(&p, dir.path(), &["--layout", "latlong", "--pbrt", pbrt.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(notes(&json.unwrap()).iter().any(|n| n.starts_with("converted from the file's chromaticities")));
    let header = std::fs::read_to_string(pbrt).unwrap();
    assert!(header.contains("# note: converted from the file's chromaticities"), "{header}");
}
