//! OpenEXR through the `exr` crate: the first layer's R, G, B channels (or a
//! single Y channel), half, float or uint samples, any compression the crate decodes.

use super::{DecodeError, Decoded, Format, check_dimensions};
use exr::prelude::*;
use std::io::Cursor;

pub(super) fn decode(bytes: &[u8]) -> std::result::Result<Decoded, DecodeError> {
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(Cursor::new(bytes))
        .map_err(describe)?;
    let layer = image.layer_data;
    let (width, height) = (layer.size.width(), layer.size.height());
    check_dimensions(width, height)?;
    let channels = &layer.channel_data.list;
    // Channel names may carry a layer prefix ("diffuse.R"): match on the last part.
    let find = |name: &str| {
        channels.iter().find(|c| {
            let full = c.name.to_string();
            full.rsplit('.').next() == Some(name)
        })
    };
    let mut pixels = super::zeroed([0f32; 3], width * height);
    match (find("R"), find("G"), find("B"), find("Y")) {
        (Some(r), Some(g), Some(b), _) => {
            for (c, ch) in [r, g, b].into_iter().enumerate() {
                for (p, v) in pixels.iter_mut().zip(ch.sample_data.values_as_f32()) {
                    p[c] = v;
                }
            }
        }
        (_, _, _, Some(y)) => {
            for (p, v) in pixels.iter_mut().zip(y.sample_data.values_as_f32()) {
                *p = [v; 3];
            }
        }
        _ => {
            let names: Vec<String> = channels.iter().map(|c| c.name.to_string()).collect();
            return Err(DecodeError::Unsupported(format!(
                "needs R, G and B channels or a Y channel; the file has [{}]",
                names.join(", ")
            )));
        }
    }
    Ok(Decoded { width, height, pixels, format: Format::OpenExr, notes: Vec::new() })
}

/// One line for the user: unsupported features are named, everything else is corruption.
fn describe(e: exr::error::Error) -> DecodeError {
    match e {
        exr::error::Error::NotSupported(what) => DecodeError::Unsupported(what.to_string()),
        exr::error::Error::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            DecodeError::Corrupt("unexpected end of file".into())
        }
        other => DecodeError::Corrupt(other.to_string().replace('\n', " ")),
    }
}
