//! Our Radiance decoder against the `image` crate's (the decoder it replaced) on
//! every shared .hdr probe: the same bits, pixel for pixel, EXPOSURE included.

mod common;

use image::ImageDecoder;
use image::codecs::hdr::HdrDecoder;
use probecut::probe::read::read_image;

/// `image`'s decode with the EXPOSURE handling probecut applied on top of it.
fn image_decode(bytes: &[u8]) -> (usize, usize, Vec<[f32; 3]>) {
    let decoder = HdrDecoder::new_nonstrict(bytes).unwrap();
    let meta = decoder.metadata();
    let mut pixels = vec![[0f32; 3]; meta.width as usize * meta.height as usize];
    decoder.read_image(bytemuck::cast_slice_mut(&mut pixels)).unwrap();
    if let Some(e) = meta.exposure.filter(|e| e.is_finite() && *e > 0.0 && *e != 1.0) {
        let k = 1.0 / e;
        pixels.iter_mut().flatten().for_each(|v| *v *= k);
    }
    (meta.width as usize, meta.height as usize, pixels)
}

#[test]
fn same_bits_as_image_on_every_shared_hdr() {
    let dir = common::shared_probes();
    let mut checked = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "hdr") {
            continue;
        }
        let ours = read_image(&path).unwrap();
        let (w, h, theirs) = image_decode(&std::fs::read(&path).unwrap());
        assert_eq!((ours.width, ours.height), (w, h), "{}", path.display());
        let bits = |p: &[[f32; 3]]| p.iter().flatten().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert!(bits(&ours.pixels) == bits(&theirs), "{}: pixels differ", path.display());
        checked += 1;
    }
    assert!(checked >= 18, "only {checked} .hdr probes in {}", dir.display());
}

/// beach_angular.hdr ends with one byte after its last scanline: a note, not an error.
#[test]
fn a_trailing_byte_is_a_note() {
    let dir = common::shared_probes();
    let d = read_image(&dir.join("beach_angular.hdr")).unwrap();
    assert!(d.notes.iter().any(|n| n == "1 byte after the pixel data ignored"), "{:?}", d.notes);
}

/// Lying or unusual headers, each one line naming the file (issue 10, items 1, 4 and 5).
#[test]
fn lying_headers_are_named_errors() {
    let dir = tempfile::tempdir().unwrap();
    let message = |name: &str, bytes: &[u8]| {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        let e = read_image(&path).map(|d| d.width).unwrap_err().to_string();
        assert!(e.starts_with(&path.display().to_string()), "{e}");
        assert!(!e.contains('\n') && !e.chars().any(|c| c.is_control()), "{e:?}");
        e
    };
    // An 82-byte file claiming 16384 x 16384: refused before any allocation.
    let mut small = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 16384 +X 16384\n".to_vec();
    small.resize(82, 0);
    let e = message("claim.hdr", &small);
    assert!(e.contains("claims 16384x16384 pixels") && e.contains("only 29 bytes follow"), "{e}");
    let e = message("exposure.hdr", b"#?RADIANCE\nEXPOSURE=1e-40\n\n-Y 1 +X 1\n\x80\x80\x80\x80");
    assert!(e.contains("EXPOSURE=1e-40 in the header is not a plausible exposure"), "{e}");
    // Two rows declared, three stored.
    let mut rows = b"#?RADIANCE\n\n-Y 2 +X 2\n".to_vec();
    rows.extend([[128u8, 128, 128, 128]; 6].concat());
    assert!(message("rows.hdr", &rows).contains("declares 2 scanlines but the file holds more"));
    let e = message("format.hdr", b"#?RADIANCE\nFORMAT=32-bit_rle_\x07rgbe\n\n-Y 1 +X 1\n\x80\x80\x80\x80");
    assert!(e.contains("unsupported Radiance HDR file: FORMAT=32-bit_rle_\\x07rgbe"), "{e}");
}

/// A transposed orientation and XYZE, read rather than called corrupt.
#[test]
fn transposed_and_xyze_files_are_read() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.hdr");
    let mut bytes = b"#?RADIANCE\nFORMAT=32-bit_rle_xyze\n\n+X 2 -Y 1\n".to_vec();
    bytes.extend([[128u8, 128, 128, 129], [0, 0, 0, 0]].concat());
    std::fs::write(&path, bytes).unwrap();
    let d = read_image(&path).unwrap();
    assert_eq!((d.width, d.height), (2, 1));
    assert!(d.pixels[0][1] > 0.5 && d.pixels[1] == [0.0; 3], "{:?}", d.pixels);
}
