//! An OpenEXR file's header checked before any pixel buffer exists.
//!
//! The `exr` crate allocates every channel of the chosen layer as soon as it has
//! read the header, so a lying `dataWindow` (one changed byte makes it 2^24 rows)
//! asks for tens of gigabytes before the first block shows the file is short.
//! Here the crate's own metadata reader ([`exr::meta::MetaData`], which allocates
//! nothing per pixel) gives the channels and chunk counts, and a walk over the raw
//! attribute list gives what the crate hides: the `dataWindow` as stored (the crate
//! swaps an inverted one into order) and where the headers end, which places the
//! offset tables. Layout from the OpenEXR file-layout document: magic, version
//! word, then per header `name\0 type\0 size:i32 value[size]` attributes ending in
//! a 0 byte; multi-part files end their header list with one more 0 byte.

use super::{DECODED_PIXEL_BYTES, DecodeError, check_budget, printable};
use exr::meta::MetaData;
use exr::meta::attribute::{Chromaticities, SampleType};
use std::io::Cursor;

/// Version-word flags (OpenEXR file layout, "Version Field").
const MULTIPART: u32 = 0x1000;

/// Bytes each chunk takes at the least: its offset-table entry (u64) and, in the
/// chunk, a scan line's y (i32) and data size (i32); tiles and parts need more.
const MIN_CHUNK_BYTES: u64 = 16;

/// What decoding the first layer involves, all checked against the file.
pub(super) struct Plan {
    pub width: usize,
    pub height: usize,
    pub chromaticities: Option<Chromaticities>,
}

/// Check the header of `bytes` (a whole EXR file): every part's stored data
/// window in order and within the pixel budget, the first part's channels
/// usable, and the offset tables with one minimal chunk per entry inside the file.
pub(super) fn inspect(bytes: &[u8]) -> Result<Plan, DecodeError> {
    let raw = walk(bytes)?;
    let meta = MetaData::read_from_buffered(Cursor::new(bytes), false).map_err(super::exr::describe)?;
    let first = meta.headers.first().ok_or_else(|| DecodeError::Corrupt("the file has no header".into()))?;
    if raw.windows.len() != meta.headers.len() {
        return Err(DecodeError::Corrupt(format!(
            "{} headers, but {} dataWindow attributes",
            meta.headers.len(),
            raw.windows.len()
        )));
    }
    let sizes = raw.windows.iter().map(Window::size).collect::<Result<Vec<_>, _>>()?;
    // A file that cannot hold its chunk table is corrupt whatever the limit.
    let chunks: u64 = meta.headers.iter().map(|h| h.chunk_count as u64).sum();
    let needed = raw.headers_end as u64 + chunks * MIN_CHUNK_BYTES;
    if needed > bytes.len() as u64 {
        return Err(DecodeError::Corrupt(format!(
            "the header declares {chunks} chunks, which need at least {needed} bytes, but the file has {} (truncated, or a corrupt dataWindow)",
            bytes.len()
        )));
    }
    for (header, &(width, height)) in meta.headers.iter().zip(&sizes) {
        // The crate holds each channel as f32 or f16 samples beside our [f32; 3].
        let own: u64 = header.channels.list.iter().map(|c| sample_bytes(c.sample_type)).sum();
        check_budget(width, height, DECODED_PIXEL_BYTES + own)?;
    }
    check_channels(first)?;
    let (width, height) = sizes[0];
    Ok(Plan { width: width as usize, height: height as usize, chromaticities: first.shared_attributes.chromaticities })
}

fn sample_bytes(t: SampleType) -> u64 {
    match t {
        SampleType::F16 => 2,
        SampleType::F32 | SampleType::U32 => 4,
    }
}

/// The channels the decoder uses must exist and hold one sample per pixel.
fn check_channels(header: &exr::meta::header::Header) -> Result<(), DecodeError> {
    let list = &header.channels.list;
    let names: Vec<String> = list.iter().map(|c| printable(c.name.to_string().as_bytes())).collect();
    let has = |n: &str| names.iter().any(|full| full.rsplit('.').next() == Some(n));
    let usable = (has("R") && has("G") && has("B")) || has("Y");
    if !usable {
        return Err(DecodeError::Unsupported(format!(
            "needs R, G and B channels or a Y channel; the file has [{}]",
            names.join(", ")
        )));
    }
    if let Some((c, name)) = list.iter().zip(&names).find(|(c, _)| c.sampling.x() != 1 || c.sampling.y() != 1) {
        return Err(DecodeError::Unsupported(format!(
            "channel {name} is subsampled ({}x{}); only full-resolution channels are read",
            c.sampling.x(),
            c.sampling.y()
        )));
    }
    Ok(())
}

/// A `box2i` as stored: inclusive corners.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Window {
    min: [i32; 2],
    max: [i32; 2],
}

impl Window {
    /// Width and height, refusing an inverted window (the crate would swap it).
    fn size(&self) -> Result<(u64, u64), DecodeError> {
        let [x0, y0] = self.min;
        let [x1, y1] = self.max;
        if x1 < x0 || y1 < y0 {
            return Err(DecodeError::Corrupt(format!("inverted dataWindow: min ({x0}, {y0}), max ({x1}, {y1})")));
        }
        Ok(((x1 as i64 - x0 as i64 + 1) as u64, (y1 as i64 - y0 as i64 + 1) as u64))
    }
}

/// What the raw walk over the headers found.
struct RawHeaders {
    /// Each header's `dataWindow`, in file order.
    windows: Vec<Window>,
    /// Offset of the first byte after the header list (the first offset table).
    headers_end: usize,
}

fn walk(bytes: &[u8]) -> Result<RawHeaders, DecodeError> {
    let mut at = At { bytes, pos: 4 };
    let version = u32::from_le_bytes(at.take(4)?.try_into().expect("4 bytes"));
    let multipart = version & MULTIPART != 0;
    let mut windows = Vec::new();
    loop {
        if let Some(w) = walk_one(&mut at)? {
            windows.push(w);
        }
        // A single-part file has one header; a multi-part list ends in an empty one.
        if !multipart || at.peek()? == 0 {
            if multipart {
                at.pos += 1;
            }
            break;
        }
    }
    Ok(RawHeaders { windows, headers_end: at.pos })
}

/// One header's attributes up to its terminating 0 byte; its `dataWindow` if present.
fn walk_one(at: &mut At) -> Result<Option<Window>, DecodeError> {
    let mut window = None;
    while at.peek()? != 0 {
        let name = at.until_nul()?;
        let kind = at.until_nul()?;
        let size = i32::from_le_bytes(at.take(4)?.try_into().expect("4 bytes"));
        let size = usize::try_from(size)
            .map_err(|_| DecodeError::Corrupt(format!("attribute {} has size {size}", printable(name))))?;
        let value = at.take(size)?;
        if name == b"dataWindow" && kind == b"box2i" && size == 16 {
            let v: Vec<i32> = value.chunks_exact(4).map(|b| i32::from_le_bytes(b.try_into().expect("4"))).collect();
            window = Some(Window { min: [v[0], v[1]], max: [v[2], v[3]] });
        }
    }
    at.pos += 1;
    Ok(window)
}

/// A read position in the file's bytes; running off the end is a truncated header.
struct At<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> At<'a> {
    fn ended() -> DecodeError {
        DecodeError::Corrupt("the header ends early".into())
    }

    fn peek(&self) -> Result<u8, DecodeError> {
        self.bytes.get(self.pos).copied().ok_or_else(Self::ended)
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], DecodeError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.bytes.len()).ok_or_else(Self::ended)?;
        let slice = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(slice)
    }

    /// An attribute's name or type: bytes up to a 0 byte, which is consumed; at
    /// most 255 of them (the long-names limit of the file layout).
    fn until_nul(&mut self) -> Result<&'a [u8], DecodeError> {
        const MAX_NAME: usize = 255;
        let rest = &self.bytes[self.pos.min(self.bytes.len())..];
        let n = rest.iter().take(MAX_NAME + 1).position(|&b| b == 0).ok_or_else(|| {
            if rest.len() > MAX_NAME {
                DecodeError::Corrupt("an attribute name or type is longer than 255 bytes".into())
            } else {
                Self::ended()
            }
        })?;
        self.pos += n + 1;
        Ok(&rest[..n])
    }
}
