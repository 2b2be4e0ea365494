//! Writing conversions out: one small module per format behind [`Emitter`]
//! (after hyperfine's `export/`), written through [`crate::output`]'s staging.

pub mod blender;
pub mod gltf;
mod header;
pub mod json;
pub mod mitsuba;
pub mod pbrt;
pub mod photometry;
pub mod residual;
pub mod usd;

use crate::convert::{Options, Outcome};
use crate::frame::Frame;
use crate::lights::{Conversion, Intensity};
use crate::output::{self, Format, Staged};
use crate::probe::Layout;
pub use pbrt::PbrtVersion;
use std::io;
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
    /// The axes of the formats that let the user choose them (the JSON's `--frame`);
    /// the others write in their own renderer's axes ([`Emitter::frame`]).
    pub frame: Frame,
    pub intensity: Intensity,
    pub pbrt_version: PbrtVersion,
    /// The options that shaped the lights, so that a result can be reproduced.
    pub settings: Settings,
    /// One-line remarks that belong in the file header (sanitised pixels, shortfall...).
    pub notes: Vec<String>,
    /// The residual sky of a conversion with compact sources (set by the caller that wrote it).
    pub residual: Option<residual::ResidualInfo>,
    /// `--illuminance`: how the photometric formats (glTF, USD) put the probe's units into lux.
    pub photometry: Option<photometry::Photometry>,
}

impl GridInfo {
    /// What the document says of `grid`.
    pub fn of(grid: &crate::partition::EnergyGrid) -> Self {
        GridInfo {
            image: if grid.is_resampled() { "latlong-resampled" } else { "probe" },
            width: grid.width,
            height: grid.height,
        }
    }
}

impl<'a> Document<'a> {
    /// The document of a finished conversion of `source` made with `options`.
    pub fn new(source: SourceInfo, outcome: &'a Outcome, options: &Options, style: Style, notes: Vec<String>) -> Self {
        Self::from_parts(source, GridInfo::of(&outcome.grid), &outcome.conversion, options, style, notes)
    }

    /// [`Document::new`] from an outcome's parts, for a caller that lets the grid go
    /// (its tables are the largest memory of a conversion) before writing.
    pub fn from_parts(
        source: SourceInfo,
        grid: GridInfo,
        conversion: &'a Conversion,
        options: &Options,
        style: Style,
        notes: Vec<String>,
    ) -> Self {
        Document {
            source,
            grid,
            conversion,
            frame: style.frame,
            intensity: options.intensity,
            pbrt_version: style.pbrt_version,
            settings: Settings {
                method: options.method.name(),
                intensity: options.intensity.name(),
                hemisphere: options.hemisphere.map(|v| v.to_array()),
                cull_below: options.cull_below.map(|v| v.to_array()),
                min_energy: options.min_energy,
                fold: options.fold,
                pbrt_transform: style.pbrt_transform,
                horizon: options.horizon,
                seam: options.seam,
                lloyd: options.lloyd,
                sun_threshold: options.sources.as_ref().map(|s| s.find.threshold),
                residual: options.sources.as_ref().map(|s| s.residual.name()),
            },
            notes,
            residual: None,
            photometry: None,
        }
    }
}

/// How the outputs are written, beyond what the lights are.
#[derive(Clone, Debug, Default)]
pub struct Style {
    /// Axes of the JSON list.
    pub frame: Frame,
    pub pbrt_version: PbrtVersion,
    /// pbrt transform statements (e.g. `Rotate -90 1 0 0`), as the user has them on
    /// their `LightSource "infinite"`, copied into the pbrt snippet's block.
    pub pbrt_transform: Option<String>,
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
    /// `--sun`: the compact sources' threshold (times the surrounding sky)...
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sun_threshold: Option<f64>,
    /// ...and what the residual sky became (`map` or `lights`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub residual: Option<&'static str>,
    /// `--horizon`, `--seam`, `--lloyd K` (`fit::Options`); left out of the JSON when off.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub horizon: bool,
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub seam: bool,
    #[serde(skip_serializing_if = "is_zero")]
    pub lloyd: u32,
}

fn is_zero(v: &u32) -> bool {
    *v == 0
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
        if let (Some(t), Some(r)) = (self.sun_threshold, self.residual) {
            flags.push(format!("--sun --sun-threshold {t} --residual {r}"));
        }
        if let Some(t) = &self.pbrt_transform {
            flags.push(format!("--pbrt-transform {:?}", t.split_whitespace().collect::<Vec<_>>().join(" ")));
        }
        // Stated either way: the horizon cut, the seam roll and Lloyd are on by default.
        flags.push(format!("--horizon {}", if self.horizon { "on" } else { "off" }));
        flags.push(format!("--seam {}", if self.seam { "on" } else { "off" }));
        flags.push(format!("--lloyd {}", self.lloyd));
        flags.join(" ")
    }
}

/// A light format: a [`Format`] of [`Document`]s that also says in which axes its
/// directions are and what its intensity numbers mean.
pub trait Emitter: for<'a> Format<Document<'a>> {
    /// The axes the written directions are in.
    fn frame(&self, doc: &Document) -> Frame;
    /// What the written intensity numbers mean, in a few words (for headers and `--help`).
    fn units(&self) -> &'static str;
    /// Whether `convert` writes this format when no format is named.
    fn by_default(&self) -> bool {
        false
    }
    /// Whether the file carries a residual sky given as a map (`convert --sun`); the
    /// header of one that does not says so, so the sky is never dropped silently.
    fn writes_residual_map(&self) -> bool {
        false
    }
}

/// Every light format, in the order `--help` lists them. A new format is a module
/// of this folder and one entry here; the command line and default names follow.
pub static FORMATS: &[&dyn Emitter] = &[
    &pbrt::Pbrt,
    &json::Json,
    &mitsuba::MitsubaXml,
    &mitsuba::MitsubaPython,
    &blender::Blender,
    &usd::Usd,
    &gltf::Gltf,
];

/// The format named `name`.
pub fn find(name: &str) -> Option<&'static dyn Emitter> {
    FORMATS.iter().copied().find(|f| f.name() == name)
}

/// Stage `doc` written by `emitter` for `path` (see [`crate::output::stage`]).
pub fn stage_document(emitter: &dyn Emitter, doc: &Document, path: &Path) -> io::Result<Staged> {
    output::stage(path, |out| emitter.write(doc, out))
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

/// A number with every digit an f64 holds (the shortest that reads back the same),
/// in a form Python, XML attributes and USD all parse (`1.0`, `2.5e-7`).
pub fn format_exact(v: f64) -> String {
    format!("{v:?}")
}

/// `s` as a quoted string literal that JSON, Python and USD read alike.
pub fn quoted(s: &str) -> String {
    serde_json::to_string(s).expect("a string always serialises")
}

/// Refuse a light whose written intensity (`rgb` times `scale`) does not fit in an
/// f32, which every renderer written for reads it into (an infinite light).
pub fn refuse_beyond_f32(doc: &Document, scale: f64, reader: &str) -> io::Result<()> {
    for (i, l) in doc.conversion.lights.iter().enumerate() {
        if let Some(v) = l.rgb.iter().map(|v| v * scale).find(|v| !(*v as f32).is_finite()) {
            return Err(io::Error::other(format!(
                "light {i}'s intensity {v:e} does not fit {reader}'s 32-bit floats (largest 3.4e38): scale the probe down"
            )));
        }
    }
    Ok(())
}
