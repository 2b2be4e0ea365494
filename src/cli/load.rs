//! Reading a probe, as every subcommand does: decode, refuse (or with `--sanitize`
//! zero) NaN, Inf and negative pixels, warn about clipped half floats, and make
//! sure there is light to partition.

use super::LayoutArg;
use anyhow::bail;
use probecut::partition::{Domain, EnergyGrid};
use probecut::probe::Probe;
use probecut::probe::read::{Decoded, read_probe};
use std::path::Path;

/// A decoded probe and the remarks that belong in the outputs.
pub struct Loaded {
    pub probe: Probe,
    pub decoded: Decoded,
    pub notes: Vec<String>,
}

/// Decode `path`; with `sanitize`, bad pixel values become 0 (and a note says how
/// many), otherwise they are refused in one line naming the first.
pub fn load(path: &Path, layout: LayoutArg, sanitize: bool) -> anyhow::Result<Loaded> {
    let (mut probe, decoded) = read_probe(path, layout.into())?;
    let mut notes = decoded.notes.clone();
    let scan = probe.scan_values();
    let bad = scan.bad;
    if bad.total() > 0 {
        let (x, y) = bad.first.unwrap_or((0, 0));
        let counts = format!("{} NaN, {} Inf and {} negative channel values", bad.nan, bad.inf, bad.negative);
        if !sanitize {
            bail!(
                "{}: the probe has {counts} (first at pixel x={x}, y={y}); pass --sanitize to replace them with 0",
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
