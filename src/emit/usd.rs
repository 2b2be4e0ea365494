//! USD: a `.usda` layer of UsdLux `DistantLight` prims under one `Xform`
//! (CONVENTIONS section 8). The stage is Y-up in the probe's axes. A distant light
//! emits along its local -Z: `xformOp:orient` is the rotation turning -Z onto the
//! way the light travels (a quaternion, so USD's row-vector matrices need no
//! transposing here). Its light is `intensity * 2^exposure * color`, which with
//! `normalize` on (and with `angle` 0, a point-like light) is the illuminance: here
//! E in lux (see [`super::photometry`]), `color` = E over its largest channel.
//! With `convert --sun` a source's `angle` is its angular diameter (degrees), and the
//! residual sky is a `DomeLight` child of the same Xform, with `xformOp:rotateY = 180`
//! to put USD's lat-long texture in the probe's axes.

use super::photometry::{self, max_channel_split};
use super::{Document, Emitter, format_exact, header, quoted};
use crate::color::scale;
use crate::frame::{Frame, light_rotation};
use crate::output::Format;
use std::io::{self, Write};

/// The USD (`.usda`) emitter.
#[derive(Clone, Copy, Debug, Default)]
pub struct Usd;

/// The default prim that holds the lights.
pub const ROOT: &str = "ProbecutLights";

impl Emitter for Usd {
    fn writes_residual_map(&self) -> bool {
        true
    }

    fn frame(&self, _: &Document) -> Frame {
        Frame::Usd
    }

    fn units(&self) -> &'static str {
        "inputs:intensity * inputs:color = E, illuminance at normal incidence in lux (color = E / its largest \
         channel), exposure 0, normalize on, angle 0"
    }
}

impl Format<Document<'_>> for Usd {
    fn name(&self) -> &'static str {
        "usd"
    }

    fn extension(&self) -> &'static str {
        "usda"
    }

    fn write(&self, doc: &Document, out: &mut dyn Write) -> io::Result<()> {
        super::refuse_beyond_f32(doc, photometry::lux_per_unit(doc), "USD")?;
        let mut lines = header::lines(doc, self, "UsdLux DistantLights");
        lines.push(photometry::describe(doc));
        writeln!(out, "#usda 1.0")?;
        writeln!(out, "(")?;
        writeln!(out, "    defaultPrim = \"{ROOT}\"")?;
        writeln!(out, "    doc = {}", quoted(&lines.join("\n")))?;
        writeln!(out, "    metersPerUnit = 1")?;
        writeln!(out, "    upAxis = \"Y\"")?;
        writeln!(out, "    customLayerData = {{")?;
        writeln!(out, "        string probecut_version = {}", quoted(env!("CARGO_PKG_VERSION")))?;
        writeln!(out, "        string probecut_probe = {}", quoted(&doc.source.path))?;
        writeln!(out, "        int probecut_lights = {}", doc.conversion.lights.len())?;
        writeln!(out, "        string probecut_frame = {}", quoted(self.frame(doc).description()))?;
        writeln!(out, "        string probecut_units = {}", quoted(self.units()))?;
        writeln!(out, "        double probecut_lux_per_unit = {}", format_exact(photometry::lux_per_unit(doc)))?;
        writeln!(out, "    }}")?;
        writeln!(out, ")\n")?;
        writeln!(out, "def Xform \"{ROOT}\"\n{{")?;
        let k = photometry::lux_per_unit(doc);
        for (i, l) in doc.conversion.lights.iter().enumerate() {
            let (intensity, colour) = max_channel_split(scale(l.rgb, k));
            let q = light_rotation(self.frame(doc).from_probe(l.direction));
            writeln!(out, "    def DistantLight \"Light_{i}\"\n    {{")?;
            // A compact source's full angular diameter (degrees); normalize keeps E whatever it is.
            writeln!(out, "        float inputs:angle = {}", format_exact(l.angular_diameter.to_degrees()))?;
            writeln!(out, "        color3f inputs:color = ({})", colour.map(format_exact).join(", "))?;
            writeln!(out, "        float inputs:exposure = 0")?;
            writeln!(out, "        float inputs:intensity = {}", format_exact(intensity))?;
            writeln!(out, "        bool inputs:normalize = 1")?;
            writeln!(out, "        quatd xformOp:orient = ({})", [q.w, q.x, q.y, q.z].map(format_exact).join(", "))?;
            writeln!(out, "        uniform token[] xformOpOrder = [\"xformOp:orient\"]")?;
            writeln!(out, "    }}")?;
        }
        if let Some(r) = doc.residual.as_ref().filter(|r| r.given_as == "map") {
            // The residual sky (`convert --sun`): its lat-long file, turned into the probe's
            // axes (module header), its radiance in the lights' photometric scale.
            writeln!(out, "    def DomeLight \"ResidualSky\"\n    {{")?;
            writeln!(out, "        float inputs:intensity = {}", format_exact(k))?;
            writeln!(out, "        asset inputs:texture:file = @{}@", r.latlong_file.replace('@', "_"))?;
            writeln!(out, "        token inputs:texture:format = \"latlong\"")?;
            writeln!(out, "        float xformOp:rotateY = 180")?;
            writeln!(out, "        uniform token[] xformOpOrder = [\"xformOp:rotateY\"]")?;
            writeln!(out, "    }}")?;
        }
        writeln!(out, "}}")
    }
}
