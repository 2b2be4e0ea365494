//! Mitsuba 3: an XML scene fragment (`mitsuba`) and a Python file of `load_dict`
//! entries (`mitsuba-py`), one `directional` emitter per light (CONVENTIONS section 4):
//! `direction` is the way the light travels, `-d_mi` with `d_mi = (-d.x, d.y, -d.z)`
//! the direction towards it in Mitsuba's `envmap` axes, and `irradiance` is our rgb
//! (irradiance at normal incidence). An `envmap` of a residual sky would join the
//! same list of emitters, with the `to_world` that puts it in these axes.

use super::{Document, Emitter, format_exact, header, quoted};
use crate::frame::Frame;
use crate::output::Format;
use std::io::{self, Write};

/// The XML fragment: `<include filename="..."/>` it in a scene, or `mi.load_file` it.
#[derive(Clone, Copy, Debug, Default)]
pub struct MitsubaXml;

/// The Python file: `emitters()` to merge into a `load_dict` scene, `scene()` to load alone.
#[derive(Clone, Copy, Debug, Default)]
pub struct MitsubaPython;

const UNITS: &str = "irradiance = E, irradiance at normal incidence (the region's sum L dw), in the probe's units; \
                     direction = the way the light travels";

/// One `directional` emitter as Mitsuba takes it.
struct Directional {
    id: String,
    /// The way the light travels, in Mitsuba's axes.
    travel: [f64; 3],
    irradiance: [f64; 3],
}

fn directionals(doc: &Document) -> Vec<Directional> {
    doc.conversion
        .lights
        .iter()
        .enumerate()
        .map(|(i, l)| Directional {
            id: format!("probecut_light_{i}"),
            travel: (-Frame::Mitsuba.from_probe(l.direction)).to_array(),
            irradiance: l.rgb,
        })
        .collect()
}

fn joined(v: [f64; 3], separator: &str) -> String {
    v.map(format_exact).join(separator)
}

/// Both Mitsuba formats: Mitsuba's frame and units, the residual sky as an `envmap`.
macro_rules! mitsuba_emitter {
    ($($format:ty),*) => {$(
        impl Emitter for $format {
            fn writes_residual_map(&self) -> bool {
                true
            }

            fn frame(&self, _: &Document) -> Frame {
                Frame::Mitsuba
            }

            fn units(&self) -> &'static str {
                UNITS
            }
        }
    )*};
}

mitsuba_emitter!(MitsubaXml, MitsubaPython);

impl Format<Document<'_>> for MitsubaXml {
    fn name(&self) -> &'static str {
        "mitsuba"
    }

    fn extension(&self) -> &'static str {
        "xml"
    }

    fn write(&self, doc: &Document, out: &mut dyn Write) -> io::Result<()> {
        super::refuse_beyond_f32(doc, 1.0, "Mitsuba")?;
        writeln!(out, "<?xml version=\"1.0\" encoding=\"utf-8\"?>")?;
        writeln!(out, "<!--")?;
        let usage = "use: <include filename=\"this file\"/> inside a Mitsuba 3 <scene>, or mi.load_file it";
        for line in
            header::lines(doc, self, "directional emitters for Mitsuba 3").iter().map(String::as_str).chain([usage])
        {
            writeln!(out, "  {}", xml_comment_text(line))?;
        }
        writeln!(out, "-->")?;
        writeln!(out, "<scene version=\"3.0.0\">")?;
        if let Some(r) = doc.residual.as_ref().filter(|r| r.given_as == "map") {
            // The residual sky beside the sources (`convert --sun`): Mitsuba's envmap takes
            // the lat-long file in its own axes, the frame the directions are written in
            // (CONVENTIONS section 4), named as for the pbrt snippet beside this file.
            writeln!(out, "    <emitter type=\"envmap\" id=\"probecut_residual_sky\">")?;
            writeln!(out, "        <string name=\"filename\" value=\"{}\"/>", xml_attribute(&r.latlong_file))?;
            writeln!(out, "    </emitter>")?;
        }
        for e in directionals(doc) {
            let [x, y, z] = e.travel.map(format_exact);
            writeln!(out, "    <emitter type=\"directional\" id=\"{}\">", e.id)?;
            writeln!(out, "        <vector name=\"direction\" x=\"{x}\" y=\"{y}\" z=\"{z}\"/>")?;
            writeln!(out, "        <rgb name=\"irradiance\" value=\"{}\"/>", joined(e.irradiance, ", "))?;
            writeln!(out, "    </emitter>")?;
        }
        writeln!(out, "</scene>")
    }
}

/// `s` inside a double-quoted XML attribute.
fn xml_attribute(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('"', "&quot;")
}

/// `s` as the text of an XML comment, which may not hold `--` (the settings' flags
/// do) and must not end in `-`; `&` and `<` are plain text there.
fn xml_comment_text(s: &str) -> String {
    let mut t = s.to_string();
    while t.contains("--") {
        t = t.replace("--", "- -");
    }
    if t.ends_with('-') {
        t.push(' ');
    }
    t
}

impl Format<Document<'_>> for MitsubaPython {
    fn name(&self) -> &'static str {
        "mitsuba-py"
    }

    /// `.py` alone would clash with the Blender script's default name.
    fn extension(&self) -> &'static str {
        "mitsuba.py"
    }

    fn write(&self, doc: &Document, out: &mut dyn Write) -> io::Result<()> {
        super::refuse_beyond_f32(doc, 1.0, "Mitsuba")?;
        let header = header::lines(doc, self, "directional emitters for Mitsuba 3 (load_dict)");
        for line in &header {
            writeln!(out, "# {line}")?;
        }
        writeln!(
            out,
            "\"\"\"probecut's lights as Mitsuba 3 load_dict entries: mi.load_dict(scene()), or\nscene_dict.update(emitters()) to add them to a scene of your own.\"\"\"\n"
        )?;
        writeln!(out, "PROBECUT = {{")?;
        writeln!(out, "    \"version\": {},", quoted(env!("CARGO_PKG_VERSION")))?;
        writeln!(out, "    \"probe\": {},", quoted(&doc.source.path))?;
        writeln!(out, "    \"lights\": {},", doc.conversion.lights.len())?;
        writeln!(out, "    \"frame\": {},", quoted(self.frame(doc).description()))?;
        writeln!(out, "    \"units\": {},", quoted(self.units()))?;
        writeln!(out, "}}\n\n")?;
        writeln!(out, "def emitters():")?;
        writeln!(out, "    \"\"\"The lights, keyed by id, as load_dict takes them.\"\"\"")?;
        writeln!(out, "    return {{")?;
        if let Some(r) = doc.residual.as_ref().filter(|r| r.given_as == "map") {
            // The residual sky (`convert --sun`), as in the XML; a relative name is
            // resolved by Mitsuba's file resolver (the working directory by default).
            writeln!(out, "        \"probecut_residual_sky\": {{")?;
            writeln!(out, "            \"type\": \"envmap\",")?;
            writeln!(out, "            \"filename\": {},", quoted(&r.latlong_file))?;
            writeln!(out, "        }},")?;
        }
        for e in directionals(doc) {
            writeln!(out, "        {}: {{", quoted(&e.id))?;
            writeln!(out, "            \"type\": \"directional\",")?;
            writeln!(out, "            \"direction\": [{}],", joined(e.travel, ", "))?;
            writeln!(
                out,
                "            \"irradiance\": {{\"type\": \"rgb\", \"value\": [{}]}},",
                joined(e.irradiance, ", ")
            )?;
            writeln!(out, "        }},")?;
        }
        writeln!(out, "    }}\n\n")?;
        writeln!(out, "def scene():")?;
        writeln!(out, "    \"\"\"A scene dictionary holding only the lights.\"\"\"")?;
        writeln!(out, "    return {{\"type\": \"scene\", **emitters()}}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn comment_text_never_holds_a_double_dash() {
        for s in ["--method median-cut --fold", "a---b", "ends-", "-----"] {
            let t = xml_comment_text(s);
            assert!(!t.contains("--") && !t.ends_with('-'), "{s:?} -> {t:?}");
        }
    }
}
