//! The three decoders against hand-made files and against each other.

mod common;

use common::*;
use probecut::probe::Layout;
use probecut::probe::read::{Format, LayoutChoice, read_image, read_probe};

fn flat_hdr(header_extra: &str, w: usize, h: usize, rgbe: [u8; 4]) -> Vec<u8> {
    let extra = if header_extra.is_empty() { String::new() } else { format!("{header_extra}\n") };
    let mut bytes = format!("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n{extra}\n-Y {h} +X {w}\n").into_bytes();
    for _ in 0..w * h {
        bytes.extend_from_slice(&rgbe);
    }
    bytes
}

#[test]
fn radiance_flat_scanlines_and_exposure() {
    let dir = tempfile::tempdir().unwrap();
    // RGBE (128, 64, 32, e=129): 128 * 2^(129 - 136) = 1, then 0.5 and 0.25.
    for (extra, scale, noted) in
        [("", 1.0, false), ("EXPOSURE=2", 0.5, true), ("EXPOSURE=0", 1.0, true), ("EXPOSURE=  1.000", 1.0, false)]
    {
        let p = dir.path().join("flat.hdr");
        std::fs::write(&p, flat_hdr(extra, 4, 2, [128, 64, 32, 129])).unwrap();
        let d = read_image(&p).unwrap();
        assert_eq!((d.width, d.height, d.format), (4, 2, Format::Radiance));
        assert!(d.pixels.iter().all(|px| *px == [scale, 0.5 * scale, 0.25 * scale]), "{extra}: {:?}", d.pixels[0]);
        assert_eq!(!d.notes.is_empty(), noted, "{extra}: {:?}", d.notes);
    }
}

#[test]
fn radiance_rle_round_trip_through_image_encoder() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (64u32, 32u32);
    let pixels: Vec<image::Rgb<f32>> = (0..w * h)
        .map(|i| image::Rgb([(i % 13) as f32 * 0.25, (i % 7) as f32, 2f32.powi((i % 20) as i32 - 10)]))
        .collect();
    let p = dir.path().join("rle.hdr");
    image::codecs::hdr::HdrEncoder::new(std::fs::File::create(&p).unwrap())
        .encode(&pixels, w as usize, h as usize)
        .unwrap();
    let d = read_image(&p).unwrap();
    for (got, want) in d.pixels.iter().zip(&pixels) {
        // RGBE keeps 8 bits of mantissa under an exponent shared by the three channels.
        let max = want.0.iter().fold(0f32, |a, &v| a.max(v));
        for c in 0..3 {
            assert!((got[c] - want.0[c]).abs() <= max / 128.0, "{got:?} vs {want:?}");
        }
    }
}

#[test]
fn pfm_colour_grey_and_both_byte_orders() {
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (3usize, 2usize);
    // Top row first in memory; the file stores the bottom row first.
    let top_first: Vec<[f32; 3]> = (0..w * h).map(|i| [i as f32, i as f32 + 0.5, -(i as f32)]).collect();
    let p = dir.path().join("le.pfm");
    write_pfm(&p, w, h, &top_first);
    assert_eq!(read_image(&p).unwrap().pixels, top_first);

    // Big-endian colour: positive scale.
    let mut be = format!("PF\n{w} {h}\n1.0\n").into_bytes();
    for y in (0..h).rev() {
        for px in &top_first[y * w..(y + 1) * w] {
            px.iter().for_each(|v| be.extend_from_slice(&v.to_be_bytes()));
        }
    }
    std::fs::write(&p, be).unwrap();
    assert_eq!(read_image(&p).unwrap().pixels, top_first);

    // Grey: one channel, copied to R, G and B.
    let mut grey = format!("Pf\n{w} {h}\n-1.0\n").into_bytes();
    for y in (0..h).rev() {
        for x in 0..w {
            grey.extend_from_slice(&((y * w + x) as f32).to_le_bytes());
        }
    }
    std::fs::write(&p, grey).unwrap();
    let d = read_image(&p).unwrap();
    assert!(d.pixels.iter().enumerate().all(|(i, px)| *px == [i as f32; 3]));
}

#[test]
fn exr_float_rgb_and_single_y_channel() {
    use exr::prelude::*;
    let dir = tempfile::tempdir().unwrap();
    let (w, h) = (16usize, 8usize);
    let p = dir.path().join("rgb.exr");
    let rgb = SpecificChannels::rgb(|q: Vec2<usize>| (q.x() as f32, q.y() as f32, 0.25f32));
    Image::from_channels((w, h), rgb).write().to_file(&p).unwrap();
    let d = read_image(&p).unwrap();
    assert_eq!((d.width, d.height, d.format), (w, h, Format::OpenExr));
    assert_eq!(d.pixels[3 * w + 5], [5.0, 3.0, 0.25]);

    let p = dir.path().join("y.exr");
    let y_only = AnyChannels::sort(smallvec::smallvec![AnyChannel::new(
        "Y",
        FlatSamples::F16((0..w * h).map(|i| f16::from_f32(i as f32)).collect())
    )]);
    Image::from_channels((w, h), y_only).write().to_file(&p).unwrap();
    let d = read_image(&p).unwrap();
    assert_eq!(d.pixels[21], [21.0; 3]);

    let p = dir.path().join("uv.exr");
    let uv = AnyChannels::sort(smallvec::smallvec![AnyChannel::new("U", FlatSamples::F32(vec![0.0; w * h]))]);
    Image::from_channels((w, h), uv).write().to_file(&p).unwrap();
    let e = read_image(&p).unwrap_err().to_string();
    assert!(e.contains("needs R, G and B channels or a Y channel") && e.contains("[U]"), "{e}");
}

/// The manifest: grace_latlong_256_derived.pfm is an exact float copy of the RGBE decode.
#[test]
fn radiance_and_pfm_copies_of_grace_are_identical() {
    let dir = shared_probes();
    let a = read_image(&dir.join("grace_latlong_256.hdr")).unwrap();
    let b = read_image(&dir.join("grace_latlong_256_derived.pfm")).unwrap();
    assert_eq!(a.pixels, b.pixels);
}

#[test]
fn every_shared_format_and_compression_decodes() {
    let dir = shared_probes();
    for (name, layout) in [
        ("office_piz_latlong.exr", Layout::LatLong),    // half, PIZ
        ("grace_latlong.exr", Layout::LatLong),         // half, ZIP
        ("grace_angular_derived.exr", Layout::Angular), // float, ZIP
        ("beach_angular.hdr", Layout::Angular),         // trailing byte after the last scanline
        ("newport_loft_latlong.hdr", Layout::LatLong),  // EXPOSURE=0
        ("beach_angular_320_derived.pfm", Layout::Angular),
    ] {
        let (probe, _) = read_probe(&dir.join(name), LayoutChoice::Auto).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(probe.layout, layout, "{name}");
        assert_eq!(probe.bad_values().total(), 0, "{name}");
    }
}

/// Through a file (its length known): a CR LF header is not shifted, a trailing
/// newline is a note, a `Pf` header on RGB-sized data names both sizes.
#[test]
fn pfm_files_whose_bytes_disagree_with_their_header() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("t.pfm");
    let top_first: Vec<[f32; 3]> = (0..6).map(|i| [i as f32 + 1.0, 0.5, 0.25]).collect();
    write_pfm(&p, 3, 2, &top_first);
    let lf = std::fs::read(&p).unwrap();
    let data = &lf[lf.len() - 72..];

    let mut crlf = b"PF\r\n3 2\r\n-1.0\r\n".to_vec();
    crlf.extend_from_slice(data);
    std::fs::write(&p, &crlf).unwrap();
    let d = read_image(&p).unwrap();
    assert_eq!((d.pixels, d.notes), (top_first.clone(), vec![]));

    let mut trailing = lf.clone();
    trailing.push(b'\n');
    std::fs::write(&p, &trailing).unwrap();
    assert_eq!(read_image(&p).unwrap().notes, ["1 trailing byte after the PFM pixel data ignored"]);

    let mut grey = b"Pf\n3 2\n-1.0\n".to_vec();
    grey.extend_from_slice(data);
    std::fs::write(&p, &grey).unwrap();
    let e = read_image(&p).unwrap_err().to_string();
    assert!(
        e.contains("the Pf header declares 3x2 grey (24 bytes), but the data is the size of a 3x2 RGB image"),
        "{e}"
    );
}

/// Text from a file reaches a message escaped: no terminal control sequence gets through.
#[test]
fn control_bytes_from_files_are_escaped() {
    use exr::prelude::*;
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("esc.exr");
    let name = "\u{1b}]0;owned\u{7}";
    let ch = AnyChannels::sort(smallvec::smallvec![AnyChannel::new(name, FlatSamples::F32(vec![0.0; 8]))]);
    Image::from_channels((4, 2), ch).write().to_file(&p).unwrap();
    let e = read_image(&p).unwrap_err().to_string();
    assert!(e.contains(r"[\x1b]0;owned\x07]") && !e.contains('\u{1b}') && !e.contains('\u{7}'), "{e:?}");

    let p = dir.path().join("esc.pfm");
    std::fs::write(&p, b"PF\n3 \x1b[2J\n-1\n").unwrap();
    let e = read_image(&p).unwrap_err().to_string();
    assert!(e.ends_with(r#"missing height in header: "\x1b[2J" follows the width"#), "{e:?}");
}

/// A multi-part file (two layers): the header walk finds both parts' windows, the
/// first layer is read, and the chunk tables of both are accounted for.
#[test]
fn exr_multi_part_files_read_their_first_layer() {
    use exr::prelude::*;
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("two.exr");
    let layer = |name: &str, v: f32| {
        Layer::new(
            (8, 4),
            LayerAttributes::named(name),
            Encoding::SMALL_LOSSLESS,
            SpecificChannels::rgb(move |_: Vec2<usize>| (v, v, v)),
        )
    };
    Image::empty(ImageAttributes::new(IntegerBounds::from_dimensions((8, 4))))
        .with_layer(layer("a", 1.5))
        .with_layer(layer("b", 2.5))
        .write()
        .to_file(&p)
        .unwrap();
    let bytes = std::fs::read(&p).unwrap();
    assert_ne!(bytes[5] & 0x10, 0, "the multi-part flag (0x1000) of the version word");
    let d = read_image(&p).unwrap();
    assert_eq!((d.width, d.height), (8, 4));
    assert!(d.pixels.iter().all(|px| *px == [1.5; 3]), "{:?}", d.pixels[0]);
}
