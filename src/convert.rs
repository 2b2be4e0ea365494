//! A conversion in one call: a probe file, or a decoded probe, and [`Options`] in;
//! lights with their books (energy kept and left out, per reason) and the notes a
//! user should read out. The command line only parses flags into [`Options`],
//! calls [`load`] and [`Options::run`], and prints; a library user does the same.
//!
//! ```no_run
//! use probecut::convert::{Options, load};
//! use probecut::probe::read::LayoutChoice;
//!
//! let loaded = load("probes/quarry_01_latlong.hdr".as_ref(), LayoutChoice::Auto, false)?;
//! let outcome = Options { lights: 64, ..Options::default() }.run(&loaded.probe)?;
//! println!("{} lights", outcome.conversion.lights.len());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::budget::{CHECK_NORMALS, fewest_lights};
use crate::color::{self, luminance};
use crate::cull;
use crate::fit;
use crate::lights::{self, Conversion, Intensity, LeftOut, Light};
use crate::partition::{CellBox, Domain, EnergyGrid, Method};
use crate::probe::read::{Decoded, LayoutChoice, ReadError, ReadOptions, read_probe_with};
use crate::probe::{Layout, NEGLIGIBLE_NEGATIVE_SHARE, Probe};
use crate::sky::sources::{self, Extraction, Restore, Source};
use glam::DVec3;
use std::f64::consts::PI;
use std::path::Path;

/// Everything that shapes the lights, beyond the probe itself.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Number of lights asked for (>= 1).
    pub lights: usize,
    pub method: Method,
    pub intensity: Intensity,
    /// Partition only the hemisphere above this normal (probe frame).
    pub hemisphere: Option<DVec3>,
    /// Partition the whole sphere, then drop the lights below the plane with this normal.
    pub cull_below: Option<DVec3>,
    /// Drop lights whose share of the probe's energy is below this fraction...
    pub min_energy: Option<f64>,
    /// ...folding their energy into the nearest kept light instead of leaving it out.
    pub fold: bool,
    /// Cut the sphere at the horizon first (`fit::Options::horizon`; on by default).
    pub horizon: bool,
    /// Partition with the lat-long seam rolled onto the darkest column (`fit::Options::seam`).
    pub seam: bool,
    /// Lloyd iterations after the cut, 0 for none (`fit::Options::lloyd`; 16 by default).
    pub lloyd: u32,
    /// Choose the count: the fewest lights up to `lights` whose irradiance error is below this.
    pub max_error: Option<f64>,
    /// Cut the compact sources (the sun, lamps) out first, each as one light, and
    /// give the rest of the sky as [`SourcesOptions::residual`] says.
    pub sources: Option<SourcesOptions>,
}

/// How compact sources are found and what becomes of the sky they leave.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SourcesOptions {
    pub find: sources::Options,
    pub residual: Residual,
    /// Give a clipped sun (detected by [`sources::extract`]) this power.
    pub restore: Option<Restore>,
}

/// What the residual sky (the probe less its sources) becomes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Residual {
    /// An environment map (pbrt `infinite`, Mitsuba `envmap`): the lights are the sources only.
    #[default]
    Map,
    /// Median-cut lights: `lights` in all, the sources first and the residual's cut for the rest.
    Lights,
}

impl Residual {
    pub fn name(self) -> &'static str {
        match self {
            Residual::Map => "map",
            Residual::Lights => "lights",
        }
    }
}

/// A probe split into sources and residual sky: the first step of a conversion
/// with sources; [`Options::run_split`] is the second and borrows the residual.
pub struct Split {
    pub extraction: Extraction,
    /// What the extraction found and did (sources, clipped sun, restoration), one line each.
    pub notes: Vec<String>,
}

impl Split {
    /// The sources as lights ([`source_light`]), in the extraction's order, their energy
    /// fractions of the probe's energy plus what a restored sun added.
    pub fn source_lights(&self, intensity: Intensity) -> Vec<Light> {
        let x = &self.extraction;
        let total = luminance(color::add(x.probe_power, x.added));
        x.sources.iter().map(|s| source_light(s, intensity, total)).collect()
    }

    /// The check of the sources (as [`as_rendered`] gives them with `disc`) plus the
    /// residual sky rendered as a map at the reference's samples, against `reference` of the whole
    /// `probe` over the sphere, in one call: what `convert --sun --check-spp N` checks.
    /// (Without `--check-spp`, `convert` grows both renders until their noise can judge
    /// the sources: `render::converge::converged_with_residual`.)
    #[allow(clippy::too_many_arguments)]
    pub fn check_sources(
        &self,
        probe: &Probe,
        scene: &crate::render::Scene,
        reference: crate::render::check::Reference,
        disc: usize,
        cache_dir: Option<&Path>,
        progress: &crate::render::Progress,
    ) -> crate::render::check::CheckReport {
        let lights = as_rendered(&self.source_lights(Intensity::Sum), disc);
        let residual = &self.extraction.residual;
        crate::render::check::compare_with_residual(
            probe,
            &lights,
            residual,
            scene,
            reference,
            Domain::Sphere,
            cache_dir,
            progress,
            Vec::new(),
        )
    }
}

impl SourcesOptions {
    /// Find `probe`'s compact sources, restore a clipped sun if asked.
    pub fn split(&self, probe: &Probe) -> Result<Split, ConvertError> {
        let mut extraction = sources::extract(probe, &self.find);
        let mut notes = extraction.summary();
        match (self.restore, &extraction.clipped) {
            (Some(how), _) => {
                notes.push(sources::restore_clipped_sun(&mut extraction, how).map_err(ConvertError::Restore)?)
            }
            // Say where the flagged spot is and how to give it a sun's power: a clipped
            // sun left as it is lights the scene with a fraction of its light.
            (None, Some(c)) => notes.push(format!(
                "the flagged spot is towards ({:.4}, {:.4}, {:.4}); to give it a sun's power: --sun-illuminance LUX (e.g. 100000 for a clear midday sun) or --sun-sky-ratio R",
                c.direction.x, c.direction.y, c.direction.z
            )),
            (None, None) => {}
        }
        Ok(Split { extraction, notes })
    }
}

impl Default for Options {
    /// 64 lights, partitioned as [`fit::Options::DEFAULT`] says.
    fn default() -> Self {
        let fit = fit::Options::DEFAULT;
        Options {
            lights: 64,
            method: fit.method,
            intensity: Intensity::default(),
            hemisphere: None,
            cull_below: None,
            min_energy: None,
            fold: false,
            horizon: fit.horizon,
            seam: fit.seam,
            lloyd: fit.lloyd,
            max_error: None,
            sources: None,
        }
    }
}

/// Why a conversion could not be made. Messages are one line, without the file name:
/// the caller knows which file it was and adds it.
#[derive(Debug, thiserror::Error)]
pub enum ConvertError {
    #[error(transparent)]
    Read(#[from] ReadError),
    /// `energy` says, for negatives only, what share of the energy they carry.
    #[error("the probe has {counts} (first at pixel x={x}, y={y}){energy}; pass --sanitize to replace them with 0")]
    BadValues { counts: String, x: usize, y: usize, energy: String },
    #[error("the probe holds no light (every pixel that carries light is zero)")]
    NoLight,
    #[error("no light above the --hemisphere horizon")]
    NoLightAboveHorizon,
    /// Culling left no light at all: writing an empty light set would lose the probe silently.
    #[error("no light is left: {0}")]
    NothingLeft(String),
    /// A clipped sun's power could not be restored (none was found, or the power is not positive).
    #[error("cannot restore the sun: {0}")]
    Restore(String),
}

/// A decoded probe and the remarks that belong in the outputs.
pub struct Loaded {
    pub probe: Probe,
    pub decoded: Decoded,
    pub notes: Vec<String>,
}

/// Decode `path` as every subcommand does: negatives whose energy is negligible (a
/// lossy codec's ringing, see [`NEGLIGIBLE_NEGATIVE_SHARE`]) become 0 with a note;
/// other bad pixel values (NaN, Inf, negatives with energy) are refused, or with
/// `sanitize` replaced by 0 with a note saying how many; clipped half floats and a
/// lat-long read of a non-2:1 image are noted.
pub fn load(path: &Path, layout: LayoutChoice, sanitize: bool) -> Result<Loaded, ConvertError> {
    load_with(path, layout, sanitize, &ReadOptions::default())
}

/// [`load`] within the limits of `read` (the pixel budget).
pub fn load_with(
    path: &Path,
    layout: LayoutChoice,
    sanitize: bool,
    read: &ReadOptions,
) -> Result<Loaded, ConvertError> {
    let (mut probe, decoded) = read_probe_with(path, layout, read)?;
    let mut notes = decoded.notes.clone();
    let scan = probe.scan_values();
    let bad = scan.bad;
    let share = if bad.only_negative() { probe.negative_energy_share() } else { f64::INFINITY };
    if share <= NEGLIGIBLE_NEGATIVE_SHARE {
        probe.clamp_bad_values();
        notes.push(format!(
            "clamped {} small negative channel values to 0 (lossy compression ringing): {share:.1e} of the energy",
            bad.negative
        ));
    } else if bad.total() > 0 {
        let (x, y) = bad.first.unwrap_or((0, 0));
        let counts = format!("{} NaN, {} Inf and {} negative channel values", bad.nan, bad.inf, bad.negative);
        if !sanitize {
            let energy = match bad.only_negative() {
                true if share.is_finite() => format!(
                    ", whose energy is {share:.1e} of the positive energy (lossy-codec ringing stays under {NEGLIGIBLE_NEGATIVE_SHARE:.0e})"
                ),
                true => ", in a channel with no positive energy".to_string(),
                false => String::new(),
            };
            return Err(ConvertError::BadValues { counts, x, y, energy });
        }
        probe.clamp_bad_values();
        notes.push(format!("--sanitize replaced {counts} with 0 (first at pixel x={x}, y={y})"));
    }
    if scan.half_saturated > 0 {
        notes.push(format!(
            "{} pixels hold 65504, the largest half float: a sun stored as half is probably clipped and its energy is missing",
            scan.half_saturated
        ));
    }
    if probe.layout == Layout::LatLong && probe.width != 2 * probe.height {
        notes.push(format!(
            "a {}x{} image read as lat-long: not 2:1, so its pixels are not square on the sphere",
            probe.width, probe.height
        ));
    }
    Ok(Loaded { probe, decoded, notes })
}

/// The energy grid of `probe` over `domain` with the tables `method` cuts with
/// ([`EnergyGrid::for_method`]), refused if it holds no light.
pub fn lit_grid(probe: &Probe, domain: Domain, method: Method) -> Result<EnergyGrid<'_>, ConvertError> {
    let grid = EnergyGrid::for_method(probe, domain, method);
    if grid.total() <= 0.0 {
        return Err(match domain {
            Domain::Sphere => ConvertError::NoLight,
            Domain::Hemisphere(_) => ConvertError::NoLightAboveHorizon,
        });
    }
    Ok(grid)
}

/// A finished conversion.
pub struct Outcome<'a> {
    /// The grid that was partitioned (the overlay draws on it).
    pub grid: EnergyGrid<'a>,
    /// The lights, with the books: `lights_power + left_out = probe_power`.
    pub conversion: Conversion,
    /// One-line remarks for the user and the file headers (shortfall, left-out energy, folds).
    pub notes: Vec<String>,
}

impl Options {
    /// Partition `probe`, make its lights, leave out what the options say, and keep the books.
    /// With [`Options::sources`], call [`SourcesOptions::split`] and [`Options::run_split`] instead.
    pub fn run<'a>(&self, probe: &'a Probe) -> Result<Outcome<'a>, ConvertError> {
        let grid = lit_grid(probe, self.domain(), self.method)?;
        let mut notes = Vec::new();
        let conversion = self.cut(&grid, self.lights, &mut notes);
        self.finish(grid, conversion, notes)
    }

    /// The lights of `grid`: `n` of them, or with `max_error` the fewest up to `n`
    /// that meet it (noted), cut as the fit options say.
    fn cut(&self, grid: &EnergyGrid, n: usize, notes: &mut Vec<String>) -> Conversion {
        let fit = self.fit();
        match self.max_error {
            None => fit::convert(grid, n, self.intensity, &fit),
            Some(bound) => {
                let chosen = fewest_lights(grid, n, self.intensity, &fit, bound, CHECK_NORMALS);
                notes.push(format!(
                    "--max-error {bound}: {} light{} give an irradiance error of {:.4}%{} ({} conversions tried)",
                    chosen.n,
                    plural(chosen.n),
                    100.0 * chosen.error.rel_rms,
                    if chosen.met { "" } else { ", over the bound: -n is not enough" },
                    chosen.tried
                ));
                chosen.conversion
            }
        }
    }

    /// The conversion of a split probe: its sources first (one light each), then the
    /// residual as [`SourcesOptions::residual`] says. With [`Residual::Lights`], the
    /// residual is cut into `lights - sources` lights (at least one); with
    /// [`Residual::Map`] the lights are the sources only and the residual is booked
    /// as left out (written as a map beside them). The books are exact against the
    /// probe (plus what a restored sun added): `lights + left out = probe`.
    pub fn run_split<'a>(&self, split: &'a Split) -> Result<Outcome<'a>, ConvertError> {
        let x = &split.extraction;
        let mut notes = split.notes.clone();
        let residual = self.sources.as_ref().map_or(Residual::Map, |s| s.residual);
        let (grid, mut conversion) = match residual {
            Residual::Lights => {
                let grid = lit_grid(&x.residual, self.domain(), self.method)?;
                // The residual keeps at least one light: its energy must go somewhere.
                let n = self.lights.saturating_sub(x.sources.len()).max(1);
                if x.sources.len() + n > self.lights {
                    notes.push(format!(
                        "made {} lights, not {}: {} compact source(s) and one light for the residual sky",
                        x.sources.len() + n,
                        self.lights,
                        x.sources.len()
                    ));
                }
                let c = self.cut(&grid, n, &mut notes);
                (grid, c)
            }
            Residual::Map => {
                // No light for the residual: its power, from the extraction's books, is
                // booked as left out. The grid is the overlay's (and the Outcome's).
                let grid = EnergyGrid::for_method(&x.residual, Domain::Sphere, self.method);
                let c = lights::Conversion {
                    partition: crate::partition::Partition {
                        method: self.method,
                        regions: Vec::new(),
                        requested: 0,
                        shortfall: None,
                    },
                    lights: Vec::new(),
                    probe_power: color::add(x.probe_power, x.added),
                    lights_power: [0.0; 3],
                    left_out: vec![LeftOut {
                        reason: "the residual sky, written as an environment map".into(),
                        lights: 0,
                        power: x.residual_power(),
                    }],
                    cells: None,
                };
                (grid, c)
            }
        };
        let probe_power = color::add(x.probe_power, x.added);
        let mut sources = split.source_lights(self.intensity);
        // A hemisphere's partition sees only what is above it: so do the sources.
        if let Domain::Hemisphere(n) = self.domain() {
            let (above, below): (Vec<Light>, Vec<Light>) = sources.drain(..).partition(|l| n.dot(l.direction) > 0.0);
            sources = above;
            if !below.is_empty() {
                conversion.left_out.push(LeftOut {
                    reason: format!("compact sources below the horizon of ({:.4}, {:.4}, {:.4})", n.x, n.y, n.z),
                    lights: below.len(),
                    power: color::sum(below.iter().map(|l| l.power)),
                });
            }
        }
        sources.append(&mut conversion.lights);
        conversion.lights = sources;
        conversion.probe_power = probe_power;
        conversion.refresh_totals();
        // With the residual as a map, no source means no light at all: the map holds
        // the whole probe, so that is no loss.
        self.finish(grid, conversion, notes)
    }

    /// Leave out what the options say, keep the books, and note what happened.
    fn finish<'a>(
        &self,
        grid: EnergyGrid<'a>,
        mut conversion: Conversion,
        mut notes: Vec<String>,
    ) -> Result<Outcome<'a>, ConvertError> {
        if let Some(normal) = self.cull_below {
            cull::cull_below(&mut conversion, normal);
            if conversion.lights.is_empty() {
                return Err(ConvertError::NothingLeft(format!(
                    "every light is below the --cull-below horizon ({})",
                    left_out_notes(&conversion).join("; ")
                )));
            }
        }
        if let Some(fraction) = self.min_energy {
            let before = conversion.lights.len();
            if conversion.lights.iter().all(|l| l.energy_fraction < fraction) {
                let brightest = conversion.lights.iter().map(|l| l.energy_fraction).fold(0.0, f64::max);
                return Err(ConvertError::NothingLeft(format!(
                    "--min-energy {fraction} drops all {before} lights (the brightest holds {brightest:.6} of the energy): ask for fewer lights or a smaller share"
                )));
            }
            cull::drop_dim(&mut conversion, fraction, self.fold);
            let folded = before - conversion.lights.len();
            if self.fold && folded > 0 {
                notes.push(format!(
                    "--min-energy {fraction} --fold: {folded} light{} below that share folded into their nearest kept light",
                    plural(folded)
                ));
            }
        }
        if let Some(s) = conversion.partition.shortfall {
            notes.push(format!(
                "made {} lights, not {}: {s}",
                conversion.partition.regions.len(),
                conversion.partition.requested
            ));
        }
        notes.extend(left_out_notes(&conversion));
        Ok(Outcome { grid, conversion, notes })
    }

    /// What is done around the cut.
    pub fn fit(&self) -> fit::Options {
        fit::Options { method: self.method, horizon: self.horizon, seam: self.seam, lloyd: self.lloyd }
    }

    /// The part of the sphere that is partitioned.
    pub fn domain(&self) -> Domain {
        self.hemisphere.map_or(Domain::Sphere, Domain::Hemisphere)
    }

    /// The part of the sphere the lights stand in for: what the check compares them with.
    pub fn lit_domain(&self) -> Domain {
        self.hemisphere.or(self.cull_below).map_or(Domain::Sphere, Domain::Hemisphere)
    }

    /// `-<option>` suffixes for the options that change the lights (those that
    /// differ from the default), so that default output names of different runs do
    /// not overwrite each other.
    pub fn name_suffix(&self) -> String {
        let mut s = String::new();
        let default = fit::Options::DEFAULT;
        if self.method != default.method {
            s.push('-');
            s.push_str(self.method.name());
        }
        if self.horizon != default.horizon {
            s.push_str(if self.horizon { "-horizon-cut" } else { "-no-horizon-cut" });
        }
        if self.seam != default.seam {
            s.push_str(if self.seam { "-seam" } else { "-no-seam" });
        }
        if self.lloyd != default.lloyd {
            s.push_str(&format!("-lloyd{}", self.lloyd));
        }
        if self.max_error.is_some() {
            s.push_str("-max-error");
        }
        if self.intensity != Intensity::Sum {
            s.push('-');
            s.push_str(self.intensity.name());
        }
        if self.hemisphere.is_some() {
            s.push_str("-hemisphere");
        }
        if self.cull_below.is_some() {
            s.push_str("-culled");
        }
        if self.min_energy.is_some() {
            s.push_str(if self.fold { "-folded" } else { "-min-energy" });
        }
        if let Some(src) = &self.sources {
            s.push_str(match src.residual {
                Residual::Map => "-sun",
                Residual::Lights => "-sun-lights",
            });
            if src.restore.is_some() {
                s.push_str("-restored");
            }
        }
        s
    }
}

/// A light of visible size (`angular_diameter > 0`) as `k` distant lights spread
/// over its disc, so that a renderer's hard delta shadow becomes a penumbra; a
/// point light, or `k <= 1`, stays one light. The directions are a Fibonacci
/// spiral on the spherical cap of the disc, uniform in solid angle (light `i` at
/// `cos t = 1 - (i + 1/2)/k (1 - cos a)`, `a` the half-angle, turned by the golden
/// angle each step), moved together so that their mean is the light's direction
/// (for small k a point may then lie slightly outside the disc). Each gets `1/k` of the power and the last what is left, so
/// their sum is the light's power to rounding; the parts are points.
pub fn disc_lights(light: &Light, k: usize) -> Vec<Light> {
    if k <= 1 || light.angular_diameter <= 0.0 {
        return vec![light.clone()];
    }
    let (cos_a, golden) = ((light.angular_diameter / 2.0).cos(), PI * (3.0 - 5f64.sqrt()));
    let (t, b) = light.direction.any_orthonormal_pair();
    let last = |i: usize| i + 1 == k;
    // Equal parts; the last takes what the others leave, so the sum is exact to rounding.
    let share =
        |v: [f64; 3], i: usize| v.map(|c| if last(i) { c - (k - 1) as f64 * (c / k as f64) } else { c / k as f64 });
    // The spiral's points, then moved together so that their mean is the centre:
    // the parts keep the light's first moment (its direction), whatever k.
    let points: Vec<(f64, f64, f64)> = (0..k)
        .map(|i| {
            let cos_t = 1.0 - (i as f64 + 0.5) / k as f64 * (1.0 - cos_a);
            let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
            let (sp, cp) = (golden * i as f64).sin_cos();
            (cos_t, sin_t * cp, sin_t * sp)
        })
        .collect();
    let (mx, my) = points.iter().fold((0.0, 0.0), |(x, y), p| (x + p.1 / k as f64, y + p.2 / k as f64));
    points
        .iter()
        .enumerate()
        .map(|(i, &(z, x, y))| {
            let mut l = light.clone();
            l.direction = (z * light.direction + (x - mx) * t + (y - my) * b).normalize();
            l.rgb = share(light.rgb, i);
            l.power = share(light.power, i);
            l.energy = light.energy / k as f64;
            l.energy_fraction = light.energy_fraction / k as f64;
            l.solid_angle = light.solid_angle / k as f64;
            l.concentration = 1.0;
            l.angular_diameter = 0.0;
            l
        })
        .collect()
}

/// Every light of `lights`, those of visible size as [`disc_lights`] of `k`.
pub fn with_discs(lights: &[Light], k: usize) -> Vec<Light> {
    lights.iter().flat_map(|l| disc_lights(l, k)).collect()
}

/// Points per source when a renderer of ours stands in for the uniform disc that the
/// JSON (`angular_diameter`), USD (`inputs:angle`) and Blender (`angle`) give a source:
/// on quarry_01's glossy check the sources' own error against their pixels is 87% at
/// the worst pixel as one point, 24% as 16, 13% as 64 and 12.5% as 256 (docs/sky.md),
/// so 64 is where the disc stops improving against the map's pixel-shaped sun.
pub const RENDERED_DISC_LIGHTS: usize = 64;

/// The lights as the check renders them: with `k > 1` (`--sun-disc K`) the K lights per
/// source the pbrt snippet holds; otherwise each source of visible size as the uniform
/// disc the other outputs describe ([`RENDERED_DISC_LIGHTS`] points).
pub fn as_rendered(lights: &[Light], k: usize) -> Vec<Light> {
    with_discs(lights, if k > 1 { k } else { RENDERED_DISC_LIGHTS })
}

/// A compact source as a distant light: its exact power, its direction, its size.
/// For a uniform disc of half-angle `a`, `|sum L dw w| / sum L dw = (1 + cos a) / 2`:
/// the concentration, and the factor `--intensity moment` applies.
pub fn source_light(s: &Source, intensity: Intensity, total_energy: f64) -> Light {
    let concentration = (1.0 + (s.angular_diameter / 2.0).cos()) / 2.0;
    Light {
        direction: s.direction,
        rgb: match intensity {
            Intensity::Sum => s.power,
            Intensity::Moment => s.power.map(|p| p * concentration),
        },
        power: s.power,
        solid_angle: s.solid_angle,
        energy: s.energy,
        energy_fraction: if total_energy > 0.0 { s.energy / total_energy } else { 0.0 },
        concentration,
        region: CellBox { x0: 0, y0: 0, x1: 0, y1: 0 },
        angular_diameter: s.angular_diameter,
    }
}

/// A note for each share of the energy that the lights leave out.
fn left_out_notes(c: &Conversion) -> Vec<String> {
    let probe_energy = luminance(c.probe_power);
    c.left_out
        .iter()
        .map(|l| {
            let share = percent(luminance(l.power) / probe_energy);
            match l.lights {
                0 => format!("left out {share} of the probe's energy: {}", l.reason),
                k => format!("left out {k} light{} holding {share} of the probe's energy: {}", plural(k), l.reason),
            }
        })
        .collect()
}

/// A share as a percentage with six significant digits (`0.00123457%`), never a
/// misleading `0.000000%` for a small but non-zero share.
fn percent(share: f64) -> String {
    let p = 100.0 * share;
    if p == 0.0 || p.abs() >= 1e-3 { format!("{p:.6}%") } else { format!("{p:.5e}%") }
}

fn plural(k: usize) -> &'static str {
    if k == 1 { "" } else { "s" }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The disc's parts keep the power exactly, lie inside the disc, and their mean
    /// direction is the light's.
    #[test]
    fn a_disc_of_lights_splits_the_power_over_the_disc() {
        let light = Light {
            direction: DVec3::new(0.3, 0.8, -0.5).normalize(),
            rgb: [3.0, 2.0, 1.0],
            power: [3.0, 2.0, 1.0],
            solid_angle: 7e-5,
            energy: 2.1,
            energy_fraction: 0.4,
            concentration: 1.0,
            region: CellBox { x0: 0, y0: 0, x1: 0, y1: 0 },
            angular_diameter: 0.53f64.to_radians(),
        };
        for k in [2, 7, 16] {
            let parts = disc_lights(&light, k);
            assert_eq!(parts.len(), k);
            let power = color::sum(parts.iter().map(|l| l.power));
            (0..3).for_each(|c| assert!((power[c] - light.power[c]).abs() <= 1e-15 * light.power[c]));
            let mean: DVec3 = parts.iter().map(|l| l.direction).sum();
            assert!(mean.normalize().angle_between(light.direction) < 1e-6 * light.angular_diameter, "{k}");
            for p in &parts {
                assert!(p.direction.angle_between(light.direction) <= 0.75 * light.angular_diameter, "{k}");
                assert_eq!(p.angular_diameter, 0.0);
            }
        }
        let point = Light { angular_diameter: 0.0, ..light.clone() };
        assert_eq!(disc_lights(&point, 16), vec![point.clone()]);
        assert_eq!(disc_lights(&light, 1), vec![light.clone()]);

        // The check renders a source as the disc the JSON describes, or as pbrt's K lights.
        let both = [light.clone(), point.clone()];
        assert_eq!(as_rendered(&both, 1).len(), RENDERED_DISC_LIGHTS + 1);
        assert_eq!(as_rendered(&both, 8).len(), 8 + 1);
        assert_eq!(as_rendered(&both, 1).last(), Some(&point), "a median-cut light stays a point");
    }
}
