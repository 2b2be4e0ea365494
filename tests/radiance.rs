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
    let Some(dir) = common::shared_probes() else { return };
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
    let Some(dir) = common::shared_probes() else { return };
    let d = read_image(&dir.join("beach_angular.hdr")).unwrap();
    assert!(d.notes.iter().any(|n| n == "1 byte after the pixel data ignored"), "{:?}", d.notes);
}
