//! CSV: one row per sweep point with its settings, error and times; the report's
//! settings repeated on every row so that files from many runs can be concatenated.

use super::Format;
use crate::report::Report;
use std::io::{self, Write};

#[derive(Clone, Copy, Debug, Default)]
pub struct Csv;

pub const COLUMNS: [&str; 20] = [
    "probe",
    "scene",
    "width",
    "height",
    "curve",
    "estimator",
    "method",
    "intensity",
    "lights_asked",
    "lights",
    "spp",
    "rel_rmse",
    "max_rel",
    "noise_rel_rmse",
    "setup_seconds",
    "render_seconds",
    "seconds",
    "runs",
    "shadow_rays",
    "reference_spp",
];

/// A field quoted if it needs to be (RFC 4180).
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

impl Format<Report> for Csv {
    fn name(&self) -> &'static str {
        "csv"
    }

    fn extension(&self) -> &'static str {
        "csv"
    }

    fn write(&self, report: &Report, out: &mut dyn Write) -> io::Result<()> {
        writeln!(out, "{}", COLUMNS.join(","))?;
        let opt = |v: Option<String>| v.unwrap_or_default();
        for p in &report.points {
            let row = [
                field(&report.probe),
                field(&report.scene),
                report.width.to_string(),
                report.height.to_string(),
                p.curve(),
                p.estimator.name().to_string(),
                opt(p.method.map(|m| m.name().to_string())),
                opt(p.intensity.map(|i| i.name().to_string())),
                opt(p.lights_asked.map(|n| n.to_string())),
                opt(p.lights.map(|n| n.to_string())),
                opt(p.spp.map(|n| n.to_string())),
                // Full precision: `{}` prints the shortest string that reads back as the same f64.
                p.rel_rmse.to_string(),
                p.max_rel.to_string(),
                report.reference.noise_rel_rmse.to_string(),
                p.setup_seconds.to_string(),
                p.render_seconds.to_string(),
                p.seconds.to_string(),
                p.runs.to_string(),
                p.shadow_rays.to_string(),
                report.reference.spp.to_string(),
            ];
            writeln!(out, "{}", row.join(","))?;
        }
        Ok(())
    }
}
