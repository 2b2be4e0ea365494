//! `convert --sun`: the compact sources as lights of their own, the residual sky
//! written beside them (issue 11). The flags become [`SourcesOptions`]; the residual
//! is staged with the other outputs, all or none.

use anyhow::Context;
use probecut::convert::{Residual, SourcesOptions, Split};
use probecut::emit::residual::{ResidualInfo, Sh9};
use probecut::output::Staged;
use probecut::picture::HdrImage;
use probecut::probe::{Layout, Probe};
use probecut::sky::{equal_area, sh, sources};
use std::path::{Path, PathBuf};

#[derive(clap::Args, Debug)]
pub struct SunArgs {
    /// Cut the compact sources (the sun, a few lamps) out first, one light each with its
    /// exact power and angular size; the rest of the sky is written as EXR maps (lat-long,
    /// and pbrt-v4's equal-area square) beside the other outputs. A probe without a
    /// compact source gets none and says so.
    #[arg(long)]
    pub sun: bool,
    /// A source stands this many times above the sky around it.
    #[arg(long, value_name = "RATIO", default_value_t = sources::Options::default().threshold,
          value_parser = parse_ratio, requires = "sun")]
    pub sun_threshold: f64,
    /// What the residual sky becomes: `map`, pbrt's `infinite` light beside the sources;
    /// `lights`, median cut of the residual so that -n counts the sources and these together.
    #[arg(long, value_enum, default_value_t, requires = "sun")]
    pub residual: Residual,
    /// Give a detected clipped sun this illuminance at normal incidence (lux when the map
    /// is in cd/m^2, e.g. 100000 for a clear midday sun).
    #[arg(long, value_name = "LUX", value_parser = parse_positive, requires = "sun", conflicts_with = "sun_sky_ratio")]
    pub sun_illuminance: Option<f64>,
    /// Give a detected clipped sun this multiple of the residual sky's energy (3 to 10 at midday).
    #[arg(long, value_name = "RATIO", value_parser = parse_positive, requires = "sun")]
    pub sun_sky_ratio: Option<f64>,
    /// Write each source of visible size into the pbrt snippet as K distant lights spread
    /// over its disc (equal shares of its power), so that pbrt's hard shadow gets the
    /// source's penumbra; the JSON keeps one light with its angular_diameter. The check
    /// renders the same K lights.
    #[arg(long, value_name = "K", default_value_t = 1, requires = "sun",
          value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub sun_disc: u32,
}

impl SunArgs {
    /// The library's source options, when `--sun` is given.
    pub fn options(&self) -> Option<SourcesOptions> {
        self.sun.then(|| SourcesOptions {
            find: sources::Options { threshold: self.sun_threshold, ..sources::Options::default() },
            residual: self.residual,
            restore: self
                .sun_illuminance
                .map(sources::Restore::Illuminance)
                .or(self.sun_sky_ratio.map(sources::Restore::SkyRatio)),
        })
    }
}

/// A finite number above 0 (lux, ratios).
pub fn parse_positive(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("expected a positive number, not {s}")),
    }
}

fn parse_ratio(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 1.0 => Ok(v),
        _ => Err(format!("expected a ratio above 1, not {s}")),
    }
}

/// The residual sky ready to stage: its two images and what the outputs say of it.
pub struct ResidualFiles {
    pub info: ResidualInfo,
    /// How the SH9 written in `info` was made, and its mean relative error against
    /// the residual's own irradiance.
    sh9_method: sh::Method,
    sh9_error: f64,
    latlong: (PathBuf, HdrImage),
    equal_area: (PathBuf, HdrImage),
}

impl ResidualFiles {
    /// The residual of `split` as `<stem>-residual-latlong.exr` and
    /// `<stem>-residual-equal-area.exr` in `dir`, named in the outputs relative to
    /// `snippet`'s folder when they are beside it.
    pub fn new(split: &Split, residual: Residual, disc: usize, dir: &Path, stem: &str, snippet: Option<&Path>) -> Self {
        let probe = &split.extraction.residual;
        let latlong_path = dir.join(format!("{stem}-residual-latlong.exr"));
        let equal_area_path = dir.join(format!("{stem}-residual-equal-area.exr"));
        let size = equal_area::default_size(probe);
        let map = equal_area::resample(probe, size, equal_area::default_supersampling(probe, size));
        let latlong = latlong_image(probe);
        let (irradiance, sh9_error) = sh::Irradiance::measured(probe);
        let info = ResidualInfo {
            given_as: residual.name(),
            sources: split.extraction.sources.len(),
            threshold: split.extraction.threshold,
            pbrt_disc_lights: disc,
            latlong_file: named_from(&latlong_path, snippet),
            equal_area_file: named_from(&equal_area_path, snippet),
            equal_area_size: size,
            energy_rgb: split.extraction.residual_power(),
            sh9: Sh9::of(&irradiance),
        };
        ResidualFiles {
            info,
            sh9_method: irradiance.method,
            sh9_error,
            latlong: (latlong_path, latlong),
            equal_area: (equal_area_path, map.into_image()),
        }
    }

    /// Stage both images.
    pub fn stage(&self) -> anyhow::Result<Vec<(Staged, String)>> {
        let (path, image) = &self.latlong;
        let latlong = image.stage_exr(path).with_context(|| format!("cannot write {}", path.display()))?;
        let (path_ea, square) = &self.equal_area;
        // Every cell is a sum of f64 shares: its f32 mantissa is noise to ZIP, which
        // saved 3% of quarry's 12 MB map for 80% of the time spent writing it.
        let square = square
            .stage_exr_with(path_ea, probecut::picture::ExrCompression::Uncompressed)
            .with_context(|| format!("cannot write {}", path_ea.display()))?;
        Ok(vec![(latlong, path.display().to_string()), (square, path_ea.display().to_string())])
    }

    /// How well the written SH9 holds the residual's irradiance, beside what SH9 of
    /// the whole probe (sources included) would miss: why the split matters to an
    /// engine that takes one main light and SH9.
    pub fn sh9_note(&self, whole: &Probe) -> String {
        let method = match self.sh9_method {
            sh::Method::Projection => "projected",
            sh::Method::Window => "projected and windowed",
            sh::Method::Fit => "fitted",
        };
        let (_, whole_error) = sh::Irradiance::measured(whole);
        format!(
            "SH9 of the residual (the JSON's residual.sh9, {method}): mean irradiance error {:.2}% on 4096 normals; SH9 of the whole probe would be off by {:.2}%",
            100.0 * self.sh9_error,
            100.0 * whole_error
        )
    }
}

/// The residual as a lat-long image: its own pixels for a lat-long probe; for an
/// angular one, a 2N x N lat-long of directional lookups (the overlay's resampler),
/// whose energy is the angular map's to the resampling's accuracy (the equal-area
/// map is exact in both cases).
fn latlong_image(probe: &Probe) -> HdrImage {
    match probe.layout {
        // The one copy: the residual stays the split's, the image is staged later.
        Layout::LatLong => HdrImage { width: probe.width, height: probe.height, data: probe.pixels.clone() },
        Layout::Angular => {
            probecut::overlay::resample::resample(probe, Layout::LatLong, 2 * probe.height, probe.height)
        }
    }
}

/// `path` as a pbrt snippet at `snippet` names it: the file name alone when both
/// are in one folder (pbrt resolves names against the scene's folder), else the path.
fn named_from(path: &Path, snippet: Option<&Path>) -> String {
    let same_dir = snippet.is_some_and(|s| s.as_os_str() != "-" && s.parent() == path.parent());
    match path.file_name() {
        Some(name) if same_dir => name.to_string_lossy().into_owned(),
        _ => path.display().to_string(),
    }
}
