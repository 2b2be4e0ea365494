//! Float RGB OpenEXR output through the `exr` crate: the residual sky as a lat-long
//! map (pbrt-v3 `infinite` `mapname`, Mitsuba 3 `envmap`, Blender's world) or as
//! pbrt-v4's equal-area square (`infinite` `filename`).
//!
//! 32-bit float channels (a sun of 1e6 overflows half floats), ZIP compression in
//! scan lines (what every reader here decodes, tinyexr included), written through
//! [`crate::output::stage`]: a temporary file beside the target, renamed into place on
//! [`Staged::commit`], so a failure leaves nothing half written.

use crate::output::{Staged, stage};
use exr::prelude::*;
use std::io::{self, Cursor};
use std::path::Path;

/// Stage `pixels` (`width x height`, row-major, row 0 first) as a float RGB EXR for `path`.
pub fn stage_exr(path: &Path, width: usize, height: usize, pixels: &[[f32; 3]]) -> io::Result<Staged> {
    let bytes = exr_bytes(width, height, pixels)?;
    stage(path, |out| out.write_all(&bytes))
}

/// The EXR file's bytes (the crate needs a seekable writer: the file is built in memory).
pub fn exr_bytes(width: usize, height: usize, pixels: &[[f32; 3]]) -> io::Result<Vec<u8>> {
    if width == 0 || height == 0 || pixels.len() != width * height {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{} pixels cannot make a {width}x{height} image", pixels.len()),
        ));
    }
    // Non-finite values never reach a file (CONVENTIONS: no NaN/Inf in an output).
    if let Some(i) = pixels.iter().position(|p| p.iter().any(|v| !v.is_finite())) {
        return Err(io::Error::new(
            io::ErrorKind::InvalidData,
            format!("pixel ({}, {}) is not finite", i % width, i / width),
        ));
    }
    let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
        let p = pixels[y * width + x];
        (p[0], p[1], p[2])
    });
    let image = Image::from_encoded_channels((width, height), Encoding::SMALL_LOSSLESS, channels);
    let mut bytes = Vec::new();
    image.write().to_buffered(Cursor::new(&mut bytes)).map_err(|e| io::Error::other(e.to_string()))?;
    Ok(bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What is written reads back bit for bit through probecut's own reader.
    #[test]
    fn round_trips_through_the_reader() {
        let (w, h) = (37, 19);
        let pixels: Vec<[f32; 3]> =
            (0..w * h).map(|i| [i as f32 * 0.25, 1e6 + i as f32, 1e-30 * (i + 1) as f32]).collect();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sky.exr");
        stage_exr(&path, w, h, &pixels).unwrap().commit().unwrap();
        let back = crate::probe::read::read_image(&path).unwrap();
        assert_eq!((back.width, back.height), (w, h));
        assert_eq!(back.pixels, pixels);
    }

    #[test]
    fn refuses_bad_input() {
        assert!(exr_bytes(2, 2, &[[0.0; 3]; 3]).is_err());
        assert!(exr_bytes(1, 1, &[[f32::NAN, 0.0, 0.0]]).is_err());
        assert!(exr_bytes(0, 0, &[]).is_err());
    }
}
