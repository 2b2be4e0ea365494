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

use crate::color::luminance;
use crate::cull;
use crate::lights::{self, Conversion, Intensity};
use crate::partition::{Domain, EnergyGrid, Method};
use crate::probe::read::{Decoded, LayoutChoice, ReadError, ReadOptions, read_probe_with};
use crate::probe::{Layout, NEGLIGIBLE_NEGATIVE_SHARE, Probe};
use glam::DVec3;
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
}

impl Default for Options {
    fn default() -> Self {
        Options {
            lights: 64,
            method: Method::default(),
            intensity: Intensity::default(),
            hemisphere: None,
            cull_below: None,
            min_energy: None,
            fold: false,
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
        probe.sanitize();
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
        probe.sanitize();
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

/// The energy grid of `probe` over `domain`, refused if it holds no light.
pub fn lit_grid(probe: &Probe, domain: Domain) -> Result<EnergyGrid<'_>, ConvertError> {
    let grid = EnergyGrid::new(probe, domain);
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
    pub fn run<'a>(&self, probe: &'a Probe) -> Result<Outcome<'a>, ConvertError> {
        let grid = lit_grid(probe, self.domain())?;
        let mut conversion = lights::convert_with(&grid, self.lights, self.intensity, self.method);
        let mut notes = Vec::new();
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
            notes.push(format!("made {} lights, not {}: {s}", conversion.partition.regions.len(), self.lights));
        }
        notes.extend(left_out_notes(&conversion));
        Ok(Outcome { grid, conversion, notes })
    }

    /// The part of the sphere that is partitioned.
    pub fn domain(&self) -> Domain {
        self.hemisphere.map_or(Domain::Sphere, Domain::Hemisphere)
    }

    /// The part of the sphere the lights stand in for: what the check compares them with.
    pub fn lit_domain(&self) -> Domain {
        self.hemisphere.or(self.cull_below).map_or(Domain::Sphere, Domain::Hemisphere)
    }

    /// `-<option>` suffixes for the options that change the lights, so that default
    /// output names of different runs do not overwrite each other.
    pub fn name_suffix(&self) -> String {
        let mut s = String::new();
        if self.method != Method::MedianCut {
            s.push('-');
            s.push_str(self.method.name());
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
        s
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
