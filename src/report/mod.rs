//! The error-against-run-time report (issue 6): for one probe and one scene, how
//! far the lights estimator is from a converged reference at each light count, and
//! the probe estimator at each sample count, against what each costs; and where
//! lights stop beating importance sampling.
//!
//! - [`sweep`]: runs the renders, times them, measures every error with
//!   [`crate::render::check::image_error`] (the check's own metric);
//! - [`crossover`]: where a lights curve meets the sampling curve;
//! - [`export`]: the table, CSV, JSON and Markdown behind the one [`crate::output::Format`]
//!   trait (after hyperfine's `export/`);
//! - [`plot`]: the log-log plot of error against time, SVG and PNG.

pub mod crossover;
pub mod export;
pub mod plot;
pub mod sweep;

use crate::lights::Intensity;
use crate::partition::Method;

pub use crossover::{Crossover, CrossoverKind};
pub use sweep::{Cancelled, Subject, SweepConfig, run_sweep};

/// Which estimator a sweep point measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EstimatorKind {
    /// The N lights, summed exactly (deterministic, biased).
    Lights,
    /// Importance sampling of the full map with MIS (unbiased, noisy).
    Probe,
    /// The compact sources summed exactly plus the residual sky by MIS (issue 11).
    #[serde(rename = "sources-map")]
    SourcesMap,
    /// The compact sources plus N - sources median-cut lights of the residual, summed exactly (issue 11).
    #[serde(rename = "sources-lights")]
    SourcesLights,
}

impl EstimatorKind {
    /// The name in curve names, CSV and JSON.
    pub fn name(self) -> &'static str {
        match self {
            EstimatorKind::Lights => "lights",
            EstimatorKind::Probe => "probe",
            EstimatorKind::SourcesMap => "sources-map",
            EstimatorKind::SourcesLights => "sources-lights",
        }
    }
}

/// One render of the sweep, with its settings, its error and its cost.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Point {
    pub estimator: EstimatorKind,
    /// Partitioning method (lights only).
    pub method: Option<Method>,
    /// Light intensity rule (lights only).
    pub intensity: Option<Intensity>,
    /// Lights asked for and made (fewer when the map has fewer non-zero cells).
    pub lights_asked: Option<usize>,
    pub lights: Option<usize>,
    /// Samples per pixel (probe only).
    pub spp: Option<u32>,
    /// Relative RMSE against the reference over the pixels that hit geometry.
    pub rel_rmse: f64,
    /// Largest relative pixel error (as the check defines it).
    pub max_rel: f64,
    /// What the estimator needs before rendering: the conversion (energy grid,
    /// partition, lights) for lights, the map's sampling distribution for the probe.
    pub setup_seconds: f64,
    pub render_seconds: f64,
    /// `setup_seconds + render_seconds`: the time axis of the plot.
    pub seconds: f64,
    /// How many timed runs the medians are of.
    pub runs: usize,
    pub shadow_rays: u64,
}

impl Point {
    /// The curve this point belongs to, e.g. `lights median-cut sum` or `probe`.
    pub fn curve(&self) -> String {
        let settings = self.method.map(|m| m.name()).into_iter().chain(self.intensity.map(|i| i.name()));
        std::iter::once(self.estimator.name()).chain(settings).collect::<Vec<_>>().join(" ")
    }

    /// The sweep parameter: light count (asked) or samples per pixel.
    pub fn parameter(&self) -> u64 {
        self.lights_asked.map(|n| n as u64).or(self.spp.map(u64::from)).unwrap_or(0)
    }
}

/// The reference every point is measured against.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ReferenceInfo {
    pub spp: u32,
    pub seed: u64,
    /// The time of the render (also when it came from the cache: then the original one's).
    pub seconds: f64,
    pub cached: bool,
    /// The reference's own noise, relative RMSE: the floor under which no error can be read.
    pub noise_rel_rmse: f64,
}

/// A whole report: settings, the reference, every point, the crossovers.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Report {
    pub probecut_version: &'static str,
    pub probe: String,
    pub scene: String,
    pub width: usize,
    pub height: usize,
    pub reference: ReferenceInfo,
    /// Seed of the swept probe renders: not the reference's, or they would share its samples.
    pub seed: u64,
    pub repeats: usize,
    pub threads: usize,
    pub points: Vec<Point>,
    pub crossovers: Vec<Crossover>,
    pub notes: Vec<String>,
}

impl Report {
    /// The curves in the order they were swept, each with its points sorted by parameter.
    pub fn curves(&self) -> Vec<(String, Vec<&Point>)> {
        let mut curves: Vec<(String, Vec<&Point>)> = Vec::new();
        for p in &self.points {
            let name = p.curve();
            match curves.iter_mut().find(|(n, _)| *n == name) {
                Some((_, v)) => v.push(p),
                None => curves.push((name, vec![p])),
            }
        }
        for (_, v) in &mut curves {
            v.sort_by_key(|p| p.parameter());
        }
        curves
    }
}
