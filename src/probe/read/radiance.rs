//! Radiance RGBE (.hdr) through the `image` crate's decoder, which reads
//! new-style RLE, old-style RLE and flat scanlines, and decodes RGBE as
//! `byte * 2^(e - 136)` (no +0.5, as the probe MANIFEST's figures).

use super::{DecodeError, Decoded, Format, check_dimensions};
use image::ImageDecoder;
use image::codecs::hdr::HdrDecoder;

pub(super) fn decode(bytes: &[u8]) -> Result<Decoded, DecodeError> {
    // Non-strict: accept any `#?` signature (#?RADIANCE, #?RGBE); we sniffed `#?` already.
    let decoder = HdrDecoder::new_nonstrict(bytes).map_err(|e| DecodeError::Corrupt(e.to_string()))?;
    let meta = decoder.metadata();
    let (width, height) = (meta.width as usize, meta.height as usize);
    check_dimensions(width, height)?;
    let mut pixels = super::zeroed([0f32; 3], width * height);
    decoder.read_image(bytemuck::cast_slice_mut(&mut pixels)).map_err(|e| DecodeError::Corrupt(e.to_string()))?;

    let mut notes = Vec::new();
    // EXPOSURE says the stored values were multiplied by it; divide to get radiance.
    // A zero (seen in a FreeImage-written file) or non-finite value means "unset".
    match meta.exposure {
        Some(e) if e.is_finite() && e > 0.0 && e != 1.0 => {
            let k = 1.0 / e;
            pixels.iter_mut().flatten().for_each(|v| *v *= k);
            notes.push(format!("EXPOSURE={e} in the header: values divided by it"));
        }
        Some(e) if !(e.is_finite() && e > 0.0) => {
            notes.push(format!("EXPOSURE={e} in the header is not a usable exposure; treated as 1"));
        }
        _ => {}
    }
    Ok(Decoded { width, height, pixels, format: Format::Radiance, notes })
}
