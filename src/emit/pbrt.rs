//! pbrt scene snippets: one `LightSource "distant"` per light in an
//! `AttributeBegin`/`AttributeEnd` block (CONVENTIONS section 5).
//!
//! A distant light's `from - to` is the direction the light arrives from, so
//! `from` is the direction towards the light and `to` is the origin. pbrt-v3 names
//! the parameters `point from`/`point to`; pbrt-v4 requires `point3`.

use super::{Document, Emitter, format_number};
use crate::frame::Frame;
use crate::output::Format;
use std::io::{self, Write};

/// Which pbrt's syntax to write.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PbrtVersion {
    V3,
    #[default]
    V4,
}

/// The pbrt emitter: `doc.pbrt_version`'s syntax, with the document's transform
/// (if any) copied into the block.
#[derive(Clone, Copy, Debug, Default)]
pub struct Pbrt;

impl Emitter for Pbrt {
    fn frame(&self, _: &Document) -> Frame {
        Frame::Pbrt
    }

    fn units(&self) -> &'static str {
        "\"rgb L\" = irradiance at normal incidence (the region's sum L dw), in the probe's units"
    }

    fn by_default(&self) -> bool {
        true
    }
}

impl Format<Document<'_>> for Pbrt {
    fn name(&self) -> &'static str {
        "pbrt"
    }

    fn extension(&self) -> &'static str {
        "pbrt"
    }

    fn write(&self, doc: &Document, out: &mut dyn Write) -> io::Result<()> {
        let c = doc.conversion;
        let (v, point) = match doc.pbrt_version {
            PbrtVersion::V3 => ("pbrt-v3", "point"),
            PbrtVersion::V4 => ("pbrt-v4", "point3"),
        };
        // pbrt reads pbrt's axes whatever --frame says (that option is for the JSON).
        for line in super::header::lines(doc, self, &format!("distant lights for {v}")) {
            writeln!(out, "# {line}")?;
        }
        match doc.pbrt_version {
            PbrtVersion::V4 => writeln!(
                out,
                "# Include this file inside the world block (after WorldBegin): pbrt-v4 rejects lights before it."
            )?,
            PbrtVersion::V3 => writeln!(out, "# Include this file between WorldBegin and WorldEnd.")?,
        }
        writeln!(out, "AttributeBegin")?;
        if let Some(t) = &doc.settings.pbrt_transform {
            for line in t.lines() {
                writeln!(out, "  {}", line.trim())?;
            }
        }
        for l in &c.lights {
            let d = self.frame(doc).from_probe(l.direction);
            writeln!(
                out,
                "  LightSource \"distant\" \"{point} from\" [{} {} {}] \"{point} to\" [0 0 0] \"rgb L\" [{} {} {}]",
                format_number(d.x),
                format_number(d.y),
                format_number(d.z),
                format_number(l.rgb[0]),
                format_number(l.rgb[1]),
                format_number(l.rgb[2]),
            )?;
        }
        writeln!(out, "AttributeEnd")
    }
}
