//! Reading a probe, as every subcommand does: decode within the pixel limit,
//! clamp a lossy codec's tiny negatives, refuse (or with `--sanitize` zero) NaN,
//! Inf and negatives with real energy, warn about clipped half floats, and make
//! sure there is light to partition.

use super::LayoutArg;
use anyhow::bail;
use probecut::partition::{Domain, EnergyGrid};
use probecut::probe::read::{Decoded, MAX_PIXELS, ReadOptions, read_probe_with};
use probecut::probe::{NEGLIGIBLE_NEGATIVE_SHARE, Probe};
use std::path::Path;

/// What a subcommand agrees to read.
#[derive(clap::Args, Clone, Copy, Debug)]
pub struct ReadArgs {
    /// Refuse probes with more pixels than this (a decoded pixel takes 12 bytes), before decoding.
    #[arg(long, value_name = "PIXELS", default_value_t = MAX_PIXELS, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub max_pixels: usize,
}

/// A decoded probe and the remarks that belong in the outputs.
pub struct Loaded {
    pub probe: Probe,
    pub decoded: Decoded,
    pub notes: Vec<String>,
}

/// Decode `path`. Negatives whose energy is negligible (a lossy codec's ringing,
/// see [`NEGLIGIBLE_NEGATIVE_SHARE`]) become 0 with a note; other bad values
/// become 0 with `sanitize` (and a note says how many), otherwise they are
/// refused in one line naming the first.
pub fn load(path: &Path, layout: LayoutArg, sanitize: bool, read: ReadArgs) -> anyhow::Result<Loaded> {
    let options = ReadOptions { max_pixels: read.max_pixels };
    let (mut probe, decoded) = read_probe_with(path, layout.into(), &options)?;
    let mut notes = decoded.notes.clone();
    let scan = probe.scan_values();
    let bad = scan.bad;
    let share = if bad.only_negative() { probe.negative_energy_share() } else { f64::INFINITY };
    if share <= NEGLIGIBLE_NEGATIVE_SHARE {
        probe.sanitize();
        notes.push(format!(
            "clamped {} small negative channel values to 0 (lossy compression ringing): {:.1e} of the energy",
            bad.negative, share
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
            bail!(
                "{}: the probe has {counts} (first at pixel x={x}, y={y}){energy}; pass --sanitize to replace them with 0",
                path.display()
            );
        }
        probe.sanitize();
        notes.push(format!("--sanitize replaced {counts} with 0 (first at pixel x={x}, y={y})"));
    }
    let clipped = scan.half_saturated;
    if clipped > 0 {
        notes.push(format!(
            "{clipped} pixels hold 65504, the largest half float: a sun stored as half is probably clipped and its energy is missing"
        ));
    }
    Ok(Loaded { probe, decoded, notes })
}

/// The energy grid of `probe` over `domain`, refused if it holds no light.
pub fn lit_grid<'a>(probe: &'a Probe, domain: Domain, path: &Path) -> anyhow::Result<EnergyGrid<'a>> {
    let grid = EnergyGrid::new(probe, domain);
    if grid.total() <= 0.0 {
        match domain {
            Domain::Sphere => {
                bail!("{}: the probe holds no light (every pixel that carries light is zero)", path.display())
            }
            Domain::Hemisphere(_) => bail!("{}: no light above the --hemisphere horizon", path.display()),
        }
    }
    Ok(grid)
}
