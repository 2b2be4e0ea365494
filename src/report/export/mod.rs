//! The report's data in several formats, one small module each behind [`Format`]
//! (after hyperfine's `export/`): an aligned text table for the terminal, CSV and
//! JSON with every point, and Markdown for `docs/report.md`.

mod csv;
mod json;
mod markdown;
mod table;

pub use csv::Csv;
pub use json::Json;
pub use markdown::Markdown;
pub use table::Table;

use super::Report;

pub use crate::output::{Format, to_string};

/// The formats written beside the plot, in this order.
pub static FILE_FORMATS: &[&dyn Format<Report>] = &[&Csv, &Json, &Markdown];

/// A time for people: `850 us`, `12.3 ms`, `1.20 s`.
pub fn seconds_label(s: f64) -> String {
    if s < 1e-3 {
        format!("{:.0} us", s * 1e6)
    } else if s < 1.0 {
        format!("{:.1} ms", s * 1e3)
    } else {
        format!("{s:.2} s")
    }
}

/// The rows the table and the Markdown share: one per point, already formatted.
pub(crate) fn rows(report: &Report) -> (Vec<&'static str>, Vec<Vec<String>>) {
    let header = vec!["curve", "n / spp", "lights", "rel RMSE", "max rel", "setup", "render", "total", "runs"];
    let pct = |v: f64| format!("{:.2}%", 100.0 * v);
    let rows = report
        .curves()
        .into_iter()
        .flat_map(|(name, points)| {
            points.into_iter().map(move |p| {
                vec![
                    name.clone(),
                    p.parameter().to_string(),
                    p.lights.map_or("-".into(), |n| n.to_string()),
                    pct(p.rel_rmse),
                    pct(p.max_rel),
                    seconds_label(p.setup_seconds),
                    seconds_label(p.render_seconds),
                    seconds_label(p.seconds),
                    p.runs.to_string(),
                ]
            })
        })
        .collect();
    (header, rows)
}

/// The lines above the table: what was measured against what.
pub(crate) fn summary(report: &Report) -> Vec<String> {
    let r = &report.reference;
    let mut lines = vec![
        format!(
            "{} on {} ({}x{}), {} threads",
            report.probe, report.scene, report.width, report.height, report.threads
        ),
        format!(
            "reference: {} spp (seed {}), {}{}; its noise floor: rel RMSE {:.3}%",
            r.spp,
            r.seed,
            seconds_label(r.seconds),
            if r.cached { " (cached)" } else { "" },
            100.0 * r.noise_rel_rmse
        ),
        format!(
            "times: median of up to {} runs; setup = conversion (energy grid + cut + lights) for lights, the map's sampling distribution for the probe",
            report.repeats
        ),
    ];
    lines.extend(report.crossovers.iter().map(|c| format!("crossover: {}", c.describe())));
    lines.extend(report.notes.iter().map(|n| format!("note: {n}")));
    lines
}
