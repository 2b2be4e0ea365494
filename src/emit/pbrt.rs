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
    fn writes_residual_map(&self) -> bool {
        true
    }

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
        if let Some(r) = &doc.residual {
            let rgb = |v: [f64; 3]| v.map(format_number).join(" ");
            writeln!(
                out,
                "# compact sources: the first {} light(s); residual sky (sum L dw [{}]) {}",
                r.sources,
                rgb(r.energy_rgb),
                match r.given_as {
                    "map" => "as the infinite light below",
                    _ => "among the distant lights",
                }
            )?;
        }
        match doc.pbrt_version {
            PbrtVersion::V4 => writeln!(
                out,
                "# Include this file inside the world block (after WorldBegin): pbrt-v4 rejects lights before it."
            )?,
            PbrtVersion::V3 => {
                writeln!(out, "# Include this file between WorldBegin and WorldEnd.")?;
                if c.lights.len() > 1 {
                    // pbrt-v3's DirectLightingIntegrator with strategy "all" asks the sampler
                    // for 2D sample arrays per light; some samplers cannot supply that many.
                    writeln!(
                        out,
                        "# Many lights: use Integrator \"path\", or \"directlighting\" \"string strategy\" \"one\"; \"directlighting\" with its default strategy \"all\" requests sample arrays for every light, which some samplers cannot supply beyond about 50 lights."
                    )?;
                }
            }
        }
        super::refuse_beyond_f32(doc, 1.0, "pbrt")?;
        writeln!(out, "AttributeBegin")?;
        if let Some(t) = &doc.settings.pbrt_transform {
            // One statement per line: a pbrt-v3 reader has been seen to take only the
            // first statement of a line.
            for statement in statements(t) {
                writeln!(out, "  {statement}")?;
            }
        }
        if let Some(r) = doc.residual.as_ref().filter(|r| r.given_as == "map") {
            // The residual sky under the same transform as the lights (CONVENTIONS
            // section 5): pbrt-v3 takes the lat-long map, pbrt-v4 only its square
            // equal-area one. Both are radiance as the probe holds it, scale 1.
            let (parameter, file) = match doc.pbrt_version {
                PbrtVersion::V3 => ("mapname", &r.latlong_file),
                PbrtVersion::V4 => ("filename", &r.equal_area_file),
            };
            writeln!(out, "  LightSource \"infinite\" \"string {parameter}\" \"{}\"", file.replace('"', "\\\""))?;
        }
        let disc = doc.residual.as_ref().map_or(1, |r| r.pbrt_disc_lights);
        for source in &c.lights {
            if source.angular_diameter > 0.0 {
                writeln!(
                    out,
                    "  # a compact source {:.4} degrees across{}",
                    source.angular_diameter.to_degrees(),
                    if disc > 1 { format!(", as {disc} distant lights over its disc") } else { String::new() }
                )?;
            }
            for l in crate::convert::disc_lights(source, disc) {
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
        }
        writeln!(out, "AttributeEnd")
    }
}

/// pbrt statements in `text`, one string each: a statement starts at every bare
/// word (`Rotate`, `Translate`, ...; parameter names are quoted), and runs to the next.
pub fn statements(text: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut quoted = false;
    let mut token_start = true;
    for ch in text.chars() {
        let starts_word = !quoted && token_start && ch.is_ascii_alphabetic();
        if starts_word || out.is_empty() && !ch.is_whitespace() {
            out.push(String::new());
        }
        if let Some(current) = out.last_mut() {
            current.push(if ch.is_whitespace() { ' ' } else { ch });
        }
        if ch == '"' {
            quoted = !quoted;
        }
        token_start = ch.is_whitespace() || ch == ']' || ch == '[';
    }
    out.into_iter().map(|s| s.split_whitespace().collect::<Vec<_>>().join(" ")).filter(|s| !s.is_empty()).collect()
}

#[cfg(test)]
mod tests {
    use super::statements;

    #[test]
    fn transforms_are_split_one_statement_per_line() {
        assert_eq!(statements("Rotate -90 1 0 0 Scale -1 1 1"), ["Rotate -90 1 0 0", "Scale -1 1 1"]);
        assert_eq!(statements("Rotate -90 1 0 0\n  Translate 0 1e-3 2"), ["Rotate -90 1 0 0", "Translate 0 1e-3 2"]);
        assert_eq!(
            statements(
                "Transform [1 0 0 0  0 1 0 0  0 0 1 0  0 0 0 1] ConcatTransform [2 0 0 0 0 2 0 0 0 0 2 0 0 0 0 1]"
            ),
            ["Transform [1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1]", "ConcatTransform [2 0 0 0 0 2 0 0 0 0 2 0 0 0 0 1]"]
        );
        assert_eq!(statements("CoordSysTransform \"camera\""), ["CoordSysTransform \"camera\""]);
        assert!(statements("   ").is_empty());
    }
}
