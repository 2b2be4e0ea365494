//! Decoding probe files: OpenEXR, Radiance RGBE (.hdr) and PFM, recognised by
//! their first bytes, not their names. Every decoder returns linear RGB radiance,
//! top row first.

mod exr;
mod pfm;
mod radiance;

use crate::alloc::zeroed;

use super::{Layout, Probe};
use std::fmt;
use std::io::{BufReader, Read};
use std::path::Path;

/// Largest image we agree to decode (pixels): 16k x 8k and a little more.
/// Larger headers are far more likely corrupt than real, and would need > 1.6 GB.
pub const MAX_PIXELS: usize = 1 << 28;

/// The file formats probecut reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    OpenExr,
    Radiance,
    Pfm,
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Format::OpenExr => "OpenEXR",
            Format::Radiance => "Radiance HDR",
            Format::Pfm => "PFM",
        })
    }
}

/// A decoded RGB image with what the decoder noticed on the way.
#[derive(Clone, Debug)]
pub struct Decoded {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<[f32; 3]>,
    pub format: Format,
    /// One-line remarks for the user (an EXPOSURE=0 header treated as 1, say).
    pub notes: Vec<String>,
}

/// Why a probe file could not be read. Each message is one line for the user.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("cannot read {path}: {error}")]
    Io { path: String, error: std::io::Error },
    #[error("{path}: not an OpenEXR, Radiance .hdr or PFM file (unrecognised first bytes)")]
    UnknownFormat { path: String },
    #[error("{path}: {format} file is truncated or corrupt: {detail}")]
    Corrupt { path: String, format: Format, detail: String },
    #[error("{path}: unsupported {format} file: {detail}")]
    Unsupported { path: String, format: Format, detail: String },
    #[error(
        "{path}: the image is {width}x{height}, which fits no layout; pass --layout latlong or --layout angular{hint}"
    )]
    LayoutUnknown { path: String, width: usize, height: usize, hint: &'static str },
    #[error("{path}: an {layout} map must be {shape}, but the image is {width}x{height}")]
    LayoutMismatch { path: String, layout: &'static str, shape: &'static str, width: usize, height: usize },
}

/// Which layout to assume: a fixed one, or from the aspect ratio.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LayoutChoice {
    #[default]
    Auto,
    Fixed(Layout),
}

/// Identify the format from the first bytes of a file.
pub fn sniff(head: &[u8]) -> Option<Format> {
    if head.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
        Some(Format::OpenExr)
    } else if head.starts_with(b"#?") {
        Some(Format::Radiance)
    } else if head.len() >= 3 && (head.starts_with(b"PF") || head.starts_with(b"Pf")) && head[2].is_ascii_whitespace() {
        Some(Format::Pfm)
    } else {
        None
    }
}

/// Decode an image file of any supported format.
///
/// PFM is streamed from the file (it is as large as the decoded image); the
/// compressed formats are read whole and decoded from memory.
pub fn read_image(path: &Path) -> Result<Decoded, ReadError> {
    let shown = path.display().to_string();
    let io = |error| ReadError::Io { path: shown.clone(), error };
    let mut file = std::fs::File::open(path).map_err(io)?;
    let mut head = Vec::with_capacity(4);
    (&mut file).take(4).read_to_end(&mut head).map_err(io)?;
    let format = sniff(&head).ok_or_else(|| ReadError::UnknownFormat { path: shown.clone() })?;
    let result = match format {
        Format::Pfm => pfm::decode(BufReader::new(std::io::Cursor::new(head).chain(file))),
        _ => {
            let mut bytes = head;
            if let Ok(meta) = file.metadata() {
                bytes.reserve_exact(meta.len() as usize);
            }
            file.read_to_end(&mut bytes).map_err(io)?;
            match format {
                Format::OpenExr => exr::decode(&bytes),
                _ => radiance::decode(&bytes),
            }
        }
    };
    result.map_err(|e| e.into_read_error(shown, format))
}

/// Decode a probe file and give it a layout.
pub fn read_probe(path: &Path, layout: LayoutChoice) -> Result<(Probe, Decoded), ReadError> {
    let mut decoded = read_image(path)?;
    let shown = path.display().to_string();
    let layout = resolve_layout(&shown, decoded.width, decoded.height, layout)?;
    let pixels = std::mem::take(&mut decoded.pixels);
    let probe = Probe { width: decoded.width, height: decoded.height, layout, pixels };
    Ok((probe, decoded))
}

/// `--layout auto|latlong|angular`.
impl clap::ValueEnum for LayoutChoice {
    fn value_variants<'a>() -> &'a [Self] {
        &[LayoutChoice::Auto, LayoutChoice::Fixed(Layout::LatLong), LayoutChoice::Fixed(Layout::Angular)]
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        let (name, help) = match self {
            LayoutChoice::Auto => ("auto", "2:1 is lat-long, 1:1 is angular, anything else is an error"),
            LayoutChoice::Fixed(layout) => (layout.name(), ""),
        };
        Some(clap::builder::PossibleValue::new(name).help(help))
    }
}

/// Decide the layout: 2:1 is lat-long, 1:1 is angular, anything else must be named.
pub fn resolve_layout(path: &str, width: usize, height: usize, choice: LayoutChoice) -> Result<Layout, ReadError> {
    match choice {
        LayoutChoice::Auto if width == 2 * height => Ok(Layout::LatLong),
        LayoutChoice::Auto if width == height => Ok(Layout::Angular),
        LayoutChoice::Auto => Err(ReadError::LayoutUnknown {
            path: path.to_string(),
            width,
            height,
            hint: if width > height { " (lat-long maps are usually 2:1)" } else { "" },
        }),
        // Any lat-long grid is usable (it is the partition grid itself); an angular map must be square.
        LayoutChoice::Fixed(Layout::LatLong) => Ok(Layout::LatLong),
        LayoutChoice::Fixed(Layout::Angular) if width == height => Ok(Layout::Angular),
        LayoutChoice::Fixed(Layout::Angular) => {
            Err(ReadError::LayoutMismatch { path: path.to_string(), layout: "angular", shape: "square", width, height })
        }
    }
}

/// A decoder's failure before the path and format are attached.
#[derive(Debug)]
pub(crate) enum DecodeError {
    Corrupt(String),
    Unsupported(String),
}

impl DecodeError {
    fn into_read_error(self, path: String, format: Format) -> ReadError {
        match self {
            DecodeError::Corrupt(detail) => ReadError::Corrupt { path, format, detail },
            DecodeError::Unsupported(detail) => ReadError::Unsupported { path, format, detail },
        }
    }
}

/// Reject zero or absurd dimensions before allocating.
pub(crate) fn check_dimensions(width: usize, height: usize) -> Result<(), DecodeError> {
    if width == 0 || height == 0 {
        return Err(DecodeError::Corrupt(format!("image has no pixels ({width}x{height})")));
    }
    match width.checked_mul(height) {
        Some(n) if n <= MAX_PIXELS => Ok(()),
        _ => Err(DecodeError::Unsupported(format!("{width}x{height} is larger than the {MAX_PIXELS}-pixel limit"))),
    }
}
