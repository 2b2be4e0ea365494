//! OpenEXR through the `exr` crate: the first layer's R, G, B channels (or a
//! single Y channel), half, float or uint samples, any compression the crate
//! decodes. The header is checked first ([`super::exr_header`]), and pixels
//! stored with other primaries are converted to Rec.709 ([`super::primaries`]).

use super::primaries::{self, Conversion};
use super::{DecodeError, Decoded, Format, exr_header, printable};
use exr::prelude::*;
use std::io::Cursor;

pub(super) fn decode(bytes: &[u8]) -> std::result::Result<Decoded, DecodeError> {
    let plan = exr_header::inspect(bytes)?;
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
    if (width, height) != (plan.width, plan.height) {
        return Err(DecodeError::Corrupt(format!(
            "decoded {width}x{height} pixels, but the first dataWindow is {}x{}",
            plan.width, plan.height
        )));
    }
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
        // Not reached for the files we have seen, but not impossible, so an error
        // rather than unreachable!(): exr_header::inspect checks the channels of the
        // first part only, while `first_valid_layer` decodes the first part whose
        // channel reader the crate can create, and silently skips any it cannot. A
        // multi-part file whose first part is skipped can thus hand us a later part
        // of the same size without R, G, B or Y.
        _ => return Err(DecodeError::Unsupported("needs R, G and B channels or a Y channel".into())),
    }
    let mut notes = Vec::new();
    if let Some(c) = plan.chromaticities {
        notes.extend(to_rec709(&mut pixels, &primaries::from_exr(&c)));
    }
    Ok(Decoded { width, height, pixels, format: Format::OpenExr, notes })
}

/// Convert `pixels` from the file's primaries to Rec.709; the note saying so.
fn to_rec709(pixels: &mut [[f32; 3]], file: &primaries::Xy) -> Option<String> {
    match primaries::to_rec709(file) {
        Conversion::None => None,
        Conversion::Matrix(m) => {
            primaries::convert(pixels, m);
            Some(format!(
                "converted from the file's chromaticities {} to linear Rec.709 primaries (white adapted to D65, Bradford)",
                primaries::describe(file)
            ))
        }
        Conversion::Degenerate => Some(format!(
            "the chromaticities attribute {} describes no RGB space; pixels read as Rec.709",
            primaries::describe(file)
        )),
    }
}

/// One line for the user: unsupported features are named, everything else is
/// corruption; text from the file in the crate's message is escaped.
pub(super) fn describe(e: exr::error::Error) -> DecodeError {
    match e {
        exr::error::Error::NotSupported(what) => DecodeError::Unsupported(printable(what.as_bytes())),
        exr::error::Error::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            DecodeError::Corrupt("unexpected end of file".into())
        }
        other => DecodeError::Corrupt(printable(other.to_string().replace('\n', " ").as_bytes())),
    }
}
