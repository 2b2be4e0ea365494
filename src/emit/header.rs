//! The lines every light file opens with (as comments, or as metadata where the
//! format has no comments): probecut's version, the probe, the count, the frame,
//! the units, the settings, the energy books and the notes.

use super::{Document, Emitter, format_number};
use crate::probe::luminance;

/// The header of `doc` written by `emitter`; `what` names the lights, e.g.
/// "distant lights for pbrt-v4".
pub fn lines(doc: &Document, emitter: &dyn Emitter, what: &str) -> Vec<String> {
    let c = doc.conversion;
    let mut lines = vec![
        format!("probecut {}: {} {what}", env!("CARGO_PKG_VERSION"), c.lights.len()),
        format!(
            "probe: {} ({} {} {}x{})",
            doc.source.path.replace('\n', " "),
            doc.source.format,
            doc.source.layout.name(),
            doc.source.width,
            doc.source.height
        ),
        format!(
            "{}: {} regions asked, {} lights made; intensity {}",
            c.partition.method.name(),
            c.partition.requested,
            c.lights.len(),
            doc.intensity.name()
        ),
        format!("settings: {}", doc.settings.as_flags()),
        format!("frame: {}", emitter.frame(doc).description()),
        format!("units: {}", emitter.units()),
    ];
    let rgb = |v: [f64; 3]| v.map(format_number).join(" ");
    let moment = doc.intensity != crate::lights::Intensity::Sum;
    let regions = if moment { "lights' regions" } else { "lights" };
    lines.push(format!(
        "energy (sum L dw, RGB): probe [{}], {regions} [{}]; luminance ratio {:.9}",
        rgb(c.probe_power),
        rgb(c.lights_power),
        ratio(luminance(c.lights_power), luminance(c.probe_power)),
    ));
    if moment {
        lines.push(format!(
            "intensities written (--intensity {}): sum of L [{}]; luminance ratio to the probe {:.9}",
            doc.intensity.name(),
            rgb(c.intensities()),
            ratio(luminance(c.intensities()), luminance(c.probe_power)),
        ));
    }
    lines.extend(doc.notes.iter().map(|n| format!("note: {}", n.replace('\n', " "))));
    if let Some(r) = doc.residual.as_ref().filter(|r| r.given_as == "map" && !emitter.writes_residual_map()) {
        lines.push(format!(
            "note: the residual sky ({} of the probe's luminance energy) is not in this file: this format carries only the sources here; light the scene with {} as well",
            percent_of(luminance(r.energy_rgb), luminance(c.probe_power)),
            r.latlong_file
        ));
    }
    lines
}

fn percent_of(a: f64, b: f64) -> String {
    format!("{:.3}%", 100.0 * ratio(a, b))
}

fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 { a / b } else { 0.0 }
}
