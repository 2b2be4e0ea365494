//! The JSON light list. Directions are unit vectors towards each light in the
//! document's frame; `rgb` is what pbrt's `L` gets.

use super::{Document, Emitter, GridInfo, SourceInfo};
use crate::frame::Frame;
use crate::lights::Intensity;
use crate::output::Format;
use crate::partition::CellBox;
use std::io::{self, Write};

/// The JSON emitter.
#[derive(Clone, Copy, Debug, Default)]
pub struct Json;

#[derive(serde::Serialize)]
struct JsonDocument<'a> {
    probecut_version: &'static str,
    frame: &'static str,
    probe: JsonProbe<'a>,
    partition: JsonPartition<'a>,
    intensity: Intensity,
    settings: &'a super::Settings,
    lights_energy_rgb: [f64; 3],
    /// The sum of the lights' `rgb`: `lights_energy_rgb` for `--intensity sum`, less for `moment`.
    lights_intensity_rgb: [f64; 3],
    left_out: &'a [crate::lights::LeftOut],
    notes: &'a [String],
    #[serde(skip_serializing_if = "Option::is_none")]
    residual: Option<&'a super::residual::ResidualInfo>,
    lights: Vec<JsonLight>,
}

#[derive(serde::Serialize)]
struct JsonProbe<'a> {
    #[serde(flatten)]
    source: &'a SourceInfo,
    /// `sum L dw` per channel over the pixels that carry light.
    energy_rgb: [f64; 3],
}

#[derive(serde::Serialize)]
struct JsonPartition<'a> {
    method: &'static str,
    requested: usize,
    made: usize,
    shortfall: Option<String>,
    grid: &'a GridInfo,
}

#[derive(serde::Serialize)]
struct JsonLight {
    direction: [f64; 3],
    rgb: [f64; 3],
    solid_angle: f64,
    energy_fraction: f64,
    concentration: f64,
    /// Radians; only for a compact source (0, a point, is not written).
    #[serde(skip_serializing_if = "is_zero")]
    angular_diameter: f64,
    /// None for a compact source, which is no region of the grid.
    #[serde(skip_serializing_if = "Option::is_none")]
    region: Option<JsonRegion>,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

#[derive(serde::Serialize)]
struct JsonRegion {
    image: &'static str,
    #[serde(flatten)]
    cells: CellBox,
}

impl Emitter for Json {
    fn writes_residual_map(&self) -> bool {
        true
    }

    fn frame(&self, doc: &Document) -> Frame {
        doc.frame
    }

    fn units(&self) -> &'static str {
        "rgb = irradiance at normal incidence (the region's sum L dw), in the probe's units"
    }

    fn by_default(&self) -> bool {
        true
    }
}

impl Format<Document<'_>> for Json {
    fn name(&self) -> &'static str {
        "json"
    }

    fn extension(&self) -> &'static str {
        "json"
    }

    fn write(&self, doc: &Document, out: &mut dyn Write) -> io::Result<()> {
        let c = doc.conversion;
        let lights = c
            .lights
            .iter()
            .map(|l| JsonLight {
                direction: self.frame(doc).from_probe(l.direction).to_array(),
                rgb: l.rgb,
                solid_angle: l.solid_angle,
                energy_fraction: l.energy_fraction,
                concentration: l.concentration,
                angular_diameter: l.angular_diameter,
                region: (l.angular_diameter == 0.0).then_some(JsonRegion { image: doc.grid.image, cells: l.region }),
            })
            .collect();
        let json = JsonDocument {
            probecut_version: env!("CARGO_PKG_VERSION"),
            frame: self.frame(doc).name(),
            probe: JsonProbe { source: &doc.source, energy_rgb: c.probe_power },
            partition: JsonPartition {
                method: c.partition.method.name(),
                requested: c.partition.requested,
                made: c.lights.len(),
                shortfall: c.partition.shortfall.map(|s| s.to_string()),
                grid: &doc.grid,
            },
            intensity: doc.intensity,
            settings: &doc.settings,
            lights_energy_rgb: c.lights_power,
            lights_intensity_rgb: c.intensities(),
            left_out: &c.left_out,
            notes: &doc.notes,
            residual: doc.residual.as_ref(),
            lights,
        };
        serde_json::to_writer_pretty(&mut *out, &json).map_err(io::Error::other)?;
        writeln!(out)
    }
}
