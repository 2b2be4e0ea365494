//! The built-in direct-lighting renderer that checks a conversion: render a scene
//! under the N lights and under the full probe, and say how far apart they are.
//!
//! - [`scene`]: scenes (JSON, presets) in the probe frame; [`camera`], [`geometry`];
//! - [`bsdf`]: Lambertian and GGX microfacet materials (pbrt-v4 names);
//! - [`sampling`], [`environment`]: PCG32, piecewise-constant distributions, and
//!   importance sampling of the probe for any layout;
//! - [`estimate`]: the lights and probe estimators and the pixel loop;
//! - [`image`]: EXR/PNG output, tone mapping, false-colour error maps;
//! - [`mod@check`]: errors, the noise-free irradiance check, the reference cache;
//! - [`noise`]: the noise of a render of one low-discrepancy sequence, from the render itself;
//! - [`converge`]: a reference with samples added until its noise is under a third of the error.

pub mod bsdf;
pub mod camera;
pub mod check;
pub mod converge;
pub mod environment;
pub mod estimate;
pub mod geometry;
pub mod image;
pub mod noise;
pub mod sampling;
pub mod scene;

pub use check::{CheckReport, check};
pub use estimate::{LightsEstimator, ProbeEstimator, Render, render};
pub use scene::{Scene, SceneError};

/// A scene, camera or material that breaks a rule, in one line.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Invalid(pub String);

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// A progress bar over image rows that appears only once the work has taken more
/// than a second (short renders print nothing), and only on a terminal.
pub struct Progress {
    bar: ProgressBar,
    start: Instant,
    visible: bool,
    shown: AtomicBool,
}

impl Progress {
    /// A bar labelled `label` for `total` steps; `visible = false` never draws.
    pub fn new(label: &str, total: u64, visible: bool) -> Self {
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden());
        bar.set_style(
            ProgressStyle::with_template("{msg} [{bar:30}] {percent}% {elapsed_precise} eta {eta}")
                .expect("a valid template")
                .progress_chars("=> "),
        );
        bar.set_message(label.to_string());
        Progress { bar, start: Instant::now(), visible, shown: AtomicBool::new(false) }
    }

    /// Never drawn (tests, library use).
    pub fn hidden() -> Self {
        Progress::new("", 0, false)
    }

    /// Start over for a new piece of work.
    pub fn reset(&self, label: &str, total: u64) {
        self.bar.set_length(total);
        self.bar.set_position(0);
        self.bar.set_message(label.to_string());
    }

    /// Change the label without starting over (one bar across many pieces of work).
    pub fn message(&self, label: &str) {
        self.bar.set_message(label.to_string());
    }

    pub fn inc(&self, n: u64) {
        self.bar.inc(n);
        if self.visible && self.start.elapsed() > Duration::from_secs(1) && !self.shown.swap(true, Ordering::Relaxed) {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
        }
    }

    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
