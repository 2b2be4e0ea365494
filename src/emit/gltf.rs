//! glTF 2.0: `KHR_lights_punctual` directional lights on nodes (CONVENTIONS
//! section 8). glTF's axes are the probe's (+Y up, right-handed); a directional
//! light shines along its node's local -Z, so each node's `rotation` turns -Z onto
//! the way the light travels. `intensity` is in lux and `color` linear RGB in
//! [0, 1]: `color` = E over its largest channel, `intensity` = that channel in lux
//! (see [`super::photometry`]). The header goes into `asset.extras`. An image-based
//! light of a residual sky would need another extension (e.g. `EXT_lights_image_based`).

use super::photometry::{self, max_channel_split};
use super::{Document, Emitter, header};
use crate::color::scale;
use crate::frame::{Frame, light_rotation};
use crate::output::Format;
use serde_json::json;
use std::io::{self, Write};

/// The glTF (`.gltf`, JSON) emitter.
#[derive(Clone, Copy, Debug, Default)]
pub struct Gltf;

const EXTENSION: &str = "KHR_lights_punctual";

impl Emitter for Gltf {
    fn frame(&self, _: &Document) -> Frame {
        Frame::Gltf
    }

    fn units(&self) -> &'static str {
        "intensity * color = E, illuminance at normal incidence in lux (color = E / its largest channel)"
    }
}

impl Format<Document<'_>> for Gltf {
    fn name(&self) -> &'static str {
        "gltf"
    }

    fn extension(&self) -> &'static str {
        "gltf"
    }

    fn write(&self, doc: &Document, out: &mut dyn Write) -> io::Result<()> {
        super::refuse_beyond_f32(doc, photometry::lux_per_unit(doc), "glTF readers")?;
        let k = photometry::lux_per_unit(doc);
        let lights = &doc.conversion.lights;
        let mut header = header::lines(doc, self, "KHR_lights_punctual directional lights");
        header.push(photometry::describe(doc));
        let punctual: Vec<_> = lights
            .iter()
            .enumerate()
            .map(|(i, l)| {
                let (intensity, colour) = max_channel_split(scale(l.rgb, k));
                json!({ "name": format!("probecut light {i}"), "type": "directional", "color": colour, "intensity": intensity })
            })
            .collect();
        // Node 0 groups the lights; node i + 1 carries light i.
        let mut nodes = vec![json!({ "name": "probecut lights", "children": (1..=lights.len()).collect::<Vec<_>>() })];
        nodes.extend(lights.iter().enumerate().map(|(i, l)| {
            let q = light_rotation(self.frame(doc).from_probe(l.direction));
            json!({
                "name": format!("probecut light {i}"),
                "rotation": [q.x, q.y, q.z, q.w],
                "extensions": { EXTENSION: { "light": i } },
            })
        }));
        let gltf = json!({
            "asset": {
                "version": "2.0",
                "generator": format!("probecut {}", env!("CARGO_PKG_VERSION")),
                "extras": {
                    "probecut_version": env!("CARGO_PKG_VERSION"),
                    "probe": doc.source.path,
                    "lights": lights.len(),
                    "frame": self.frame(doc).description(),
                    "units": self.units(),
                    "lux_per_unit": k,
                    "header": header,
                },
            },
            "extensionsUsed": [EXTENSION],
            "extensions": { EXTENSION: { "lights": punctual } },
            "scene": 0,
            "scenes": [{ "name": "probecut lights", "nodes": [0] }],
            "nodes": nodes,
        });
        serde_json::to_writer_pretty(&mut *out, &gltf).map_err(io::Error::other)?;
        writeln!(out)
    }
}
