//! Decoding probe files: OpenEXR, Radiance RGBE (.hdr) and PFM, recognised by
//! their first bytes, not their names. Every decoder returns linear RGB radiance,
//! top row first.

mod exr;
mod exr_header;
mod pfm;
mod primaries;
mod radiance;

use crate::alloc::zeroed;

use super::{Layout, Probe};
use std::cell::Cell;
use std::fmt;
use std::io::{BufReader, Read};
use std::path::Path;

/// Default limit on the image size (pixels): 2^28, 16k x 16k. Larger headers are
/// far more likely corrupt than real, and the decoded image alone would need 3.2 GB.
pub const MAX_PIXELS: usize = 1 << 28;

/// Bytes a decoded pixel takes ([f32; 3]), before any decoder's own buffers.
pub(crate) const DECODED_PIXEL_BYTES: u64 = 12;

/// What a reader agrees to allocate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReadOptions {
    /// Refuse images with more pixels than this, before any pixel buffer exists.
    pub max_pixels: usize,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions { max_pixels: MAX_PIXELS }
    }
}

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
    #[error(
        "{path}: the {format} header declares {width}x{height} pixels, more than the limit of {max_pixels}; decoding it would need {}; if the file is real, raise --max-pixels",
        human_bytes(*.bytes)
    )]
    TooLarge { path: String, format: Format, width: u64, height: u64, max_pixels: usize, bytes: u64 },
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
    read_image_with(path, &ReadOptions::default())
}

/// [`read_image`] within the limits of `options`.
pub fn read_image_with(path: &Path, options: &ReadOptions) -> Result<Decoded, ReadError> {
    let _budget = BudgetScope::enter(options.max_pixels);
    let shown = path.display().to_string();
    let io = |error| ReadError::Io { path: shown.clone(), error };
    let mut file = std::fs::File::open(path).map_err(io)?;
    let mut head = Vec::with_capacity(4);
    (&mut file).take(4).read_to_end(&mut head).map_err(io)?;
    let format = sniff(&head).ok_or_else(|| ReadError::UnknownFormat { path: shown.clone() })?;
    // A regular file's length lets PFM check its size before allocating (a pipe's is unknown).
    let length = file.metadata().ok().filter(|m| m.is_file()).map(|m| m.len());
    let result = match format {
        Format::Pfm => pfm::decode(BufReader::new(std::io::Cursor::new(head).chain(file)), length),
        _ => {
            let mut bytes = head;
            if let Some(length) = length {
                bytes.reserve_exact(length as usize);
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
    read_probe_with(path, layout, &ReadOptions::default())
}

/// [`read_probe`] within the limits of `options`.
pub fn read_probe_with(
    path: &Path,
    layout: LayoutChoice,
    options: &ReadOptions,
) -> Result<(Probe, Decoded), ReadError> {
    let mut decoded = read_image_with(path, options)?;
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
    /// More pixels than the budget; `bytes` is what decoding would have allocated.
    TooLarge {
        width: u64,
        height: u64,
        max_pixels: usize,
        bytes: u64,
    },
}

impl DecodeError {
    fn into_read_error(self, path: String, format: Format) -> ReadError {
        match self {
            DecodeError::Corrupt(detail) => ReadError::Corrupt { path, format, detail },
            DecodeError::Unsupported(detail) => ReadError::Unsupported { path, format, detail },
            DecodeError::TooLarge { width, height, max_pixels, bytes } => {
                ReadError::TooLarge { path, format, width, height, max_pixels, bytes }
            }
        }
    }
}

thread_local! {
    /// The pixel limit of the read in progress on this thread (see [`BudgetScope`]).
    static BUDGET: Cell<usize> = const { Cell::new(MAX_PIXELS) };
}

/// Sets the pixel limit for the decoders called inside one [`read_image_with`]
/// and restores the previous one on drop, so that [`check_dimensions`] keeps its
/// two-argument form for every decoder.
struct BudgetScope(usize);

impl BudgetScope {
    fn enter(max_pixels: usize) -> Self {
        BudgetScope(BUDGET.with(|b| b.replace(max_pixels)))
    }
}

impl Drop for BudgetScope {
    fn drop(&mut self) {
        BUDGET.with(|b| b.set(self.0));
    }
}

/// Reject zero or absurd dimensions before allocating: more pixels than the
/// limit of the read in progress ([`ReadOptions::max_pixels`]) is refused with
/// what the decoded image would need.
pub(crate) fn check_dimensions(width: usize, height: usize) -> Result<(), DecodeError> {
    check_budget(width as u64, height as u64, DECODED_PIXEL_BYTES)
}

/// [`check_dimensions`] for a decoder that also holds `bytes_per_pixel` of its
/// own per pixel (the decoded image's 12 included).
pub(crate) fn check_budget(width: u64, height: u64, bytes_per_pixel: u64) -> Result<(), DecodeError> {
    if width == 0 || height == 0 {
        return Err(DecodeError::Corrupt(format!("image has no pixels ({width}x{height})")));
    }
    let max_pixels = BUDGET.with(Cell::get);
    let pixels = width as u128 * height as u128;
    if pixels <= max_pixels as u128 {
        return Ok(());
    }
    let bytes = u64::try_from(pixels * bytes_per_pixel as u128).unwrap_or(u64::MAX);
    Err(DecodeError::TooLarge { width, height, max_pixels, bytes })
}

/// `3.2 GB`, `750 MB`: a byte count for a message.
fn human_bytes(bytes: u64) -> String {
    const UNITS: [&str; 6] = ["bytes", "kB", "MB", "GB", "TB", "PB"];
    let mut value = bytes as f64;
    let mut unit = 0;
    while value >= 1000.0 && unit + 1 < UNITS.len() {
        value /= 1000.0;
        unit += 1;
    }
    if unit == 0 { format!("{bytes} bytes") } else { format!("{value:.1} {}", UNITS[unit]) }
}

/// Bytes from a file made safe to print in a one-line message: control
/// characters (C0, DEL, C1, so also newlines and terminal escapes) and bytes that
/// are not UTF-8 become `\xNN` (`\u{..}` beyond U+00FF), and anything past 200
/// characters is cut to `...`. Every reader passes file-derived text through this.
pub fn printable(bytes: &[u8]) -> String {
    const MAX_CHARS: usize = 200;
    let mut out = String::new();
    let mut shown = 0;
    let mut push = |out: &mut String, piece: &str| {
        shown += 1;
        if shown <= MAX_CHARS {
            out.push_str(piece);
        }
    };
    for chunk in bytes.utf8_chunks() {
        for c in chunk.valid().chars() {
            match c {
                c if !c.is_control() => push(&mut out, c.encode_utf8(&mut [0; 4])),
                c if (c as u32) < 0x100 => push(&mut out, &format!("\\x{:02x}", c as u32)),
                c => push(&mut out, &format!("\\u{{{:x}}}", c as u32)),
            }
        }
        for b in chunk.invalid() {
            push(&mut out, &format!("\\x{b:02x}"));
        }
    }
    if shown > MAX_CHARS {
        out.push_str("...");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn printable_escapes_control_bytes() {
        assert_eq!(printable(b"R\x1b[31m\n\x7f"), "R\\x1b[31m\\x0a\\x7f");
        assert_eq!(printable("a\u{85}é".as_bytes()), "a\\x85é");
        assert_eq!(printable(&[0xff, b'x', 0xc3]), "\\xffx\\xc3");
        assert_eq!(printable(&[b'a'; 300]).len(), 203);
    }

    #[test]
    fn the_budget_is_scoped_and_says_what_it_would_need() {
        assert!(check_dimensions(1 << 14, 1 << 14).is_ok());
        {
            let _scope = BudgetScope::enter(100);
            match check_dimensions(20, 10) {
                Err(DecodeError::TooLarge { width: 20, height: 10, max_pixels: 100, bytes: 2400 }) => {}
                other => panic!("{other:?}"),
            }
            assert!(check_dimensions(10, 10).is_ok());
        }
        assert!(check_dimensions(20, 10).is_ok());
        assert_eq!(human_bytes(120_000_000_000), "120.0 GB");
        assert_eq!(human_bytes(999), "999 bytes");
    }
}
