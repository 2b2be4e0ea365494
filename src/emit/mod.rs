//! Writing conversions out: one small module per format behind [`Emitter`]
//! (after hyperfine's `export/`), written through [`crate::output`]'s staging.

pub mod json;
pub mod pbrt;

use crate::frame::Frame;
use crate::lights::{Conversion, Intensity};
use crate::output::{Staged, stage};
use crate::probe::Layout;
use std::io::{self, Write};
use std::path::Path;

/// Where the lights came from.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SourceInfo {
    pub path: String,
    pub format: String,
    pub layout: Layout,
    pub width: usize,
    pub height: usize,
}

/// The image that median cut partitioned (region boxes refer to it).
#[derive(Clone, Debug, serde::Serialize)]
pub struct GridInfo {
    /// `"probe"` when the probe itself was partitioned, `"latlong-resampled"` for
    /// the lat-long splat of an angular probe.
    pub image: &'static str,
    pub width: usize,
    pub height: usize,
}

/// Everything an emitter needs to describe one conversion.
#[derive(Clone, Debug)]
pub struct Document<'a> {
    pub source: SourceInfo,
    pub grid: GridInfo,
    pub conversion: &'a Conversion,
    pub frame: Frame,
    pub intensity: Intensity,
    /// The options that shaped the lights, so that a result can be reproduced.
    pub settings: Settings,
    /// One-line remarks that belong in the file header (sanitised pixels, shortfall...).
    pub notes: Vec<String>,
}

/// The conversion options beyond the count, as written into the outputs.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Settings {
    pub method: &'static str,
    pub intensity: &'static str,
    /// `--hemisphere` normal (probe frame).
    pub hemisphere: Option<[f64; 3]>,
    /// `--cull-below` normal (probe frame).
    pub cull_below: Option<[f64; 3]>,
    pub min_energy: Option<f64>,
    pub fold: bool,
    pub pbrt_transform: Option<String>,
}

impl Settings {
    /// The settings as `--flag value` words, for a comment line.
    pub fn as_flags(&self) -> String {
        let axis = |v: [f64; 3]| format!("{:.6},{:.6},{:.6}", v[0], v[1], v[2]);
        let mut flags = vec![format!("--method {}", self.method), format!("--intensity {}", self.intensity)];
        flags.extend(self.hemisphere.map(|v| format!("--hemisphere {}", axis(v))));
        flags.extend(self.cull_below.map(|v| format!("--cull-below {}", axis(v))));
        flags.extend(self.min_energy.map(|f| format!("--min-energy {f}")));
        if self.fold {
            flags.push("--fold".into());
        }
        flags.join(" ")
    }
}

/// An output format.
pub trait Emitter {
    /// Write `doc` to `out`.
    fn write(&self, doc: &Document, out: &mut dyn Write) -> io::Result<()>;
}

/// Stage `doc` written by `emitter` for `path` (see [`stage`]).
pub fn stage_document(emitter: &dyn Emitter, doc: &Document, path: &Path) -> io::Result<Staged> {
    stage(path, |out| emitter.write(doc, out))
}

/// A number as pbrt and people both read it: plain for ordinary magnitudes,
/// exponent form for extreme ones, with f32 precision (what pbrt parses into).
pub fn format_number(v: f64) -> String {
    let f = v as f32;
    if f == 0.0 {
        "0".to_string()
    } else if (1e-4..1e7).contains(&f.abs()) {
        format!("{f}")
    } else {
        format!("{f:e}")
    }
}
