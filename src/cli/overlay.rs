//! Debug overlays from the command line: `convert --overlay out.png` and the
//! `overlay` subcommand, which recomputes the same (deterministic) conversion
//! without writing the light files, so its numbers match a JSON made by
//! `convert` with the same `-n`.

use super::load;
use anyhow::{Context, bail};
use clap::ValueEnum;
use probecut::convert::Loaded;
use probecut::lights::Conversion;
use probecut::overlay::{self, OverlayOptions, View};
use probecut::partition::EnergyGrid;
use probecut::probe::Probe;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The picture the overlay is drawn on.
#[derive(Clone, Copy, Debug, Default, ValueEnum)]
pub enum ViewArg {
    /// The probe's own image (an angular probe stays angular; region boxes become curves).
    #[default]
    Probe,
    /// Lat-long, the layout median cut works in (an angular probe is resampled).
    Latlong,
}

/// How the overlay looks (shared by `convert --overlay` and `overlay`).
#[derive(clap::Args, Debug)]
pub struct StyleArgs {
    /// Overlay width in pixels (height follows); large probes are box-filtered down. Default: the probe's width.
    #[arg(long = "overlay-width", value_name = "PX", value_parser = clap::value_parser!(u32).range(16..=16384))]
    pub width: Option<u32>,
    /// Overlay exposure in stops (radiance x 2^stops). Default: automatic (log-average luminance).
    #[arg(long = "overlay-exposure", visible_alias = "exposure", value_name = "STOPS", allow_negative_numbers = true)]
    pub exposure: Option<f64>,
    /// Number the lights on the overlay as in the JSON list (0 = brightest).
    #[arg(long = "overlay-labels")]
    pub labels: bool,
    /// Image to draw on.
    #[arg(long = "overlay-view", value_enum, default_value_t)]
    pub view: ViewArg,
}

/// `convert`'s overlay flags.
#[derive(clap::Args, Debug)]
pub struct OverlayArgs {
    /// Also write a PNG of the probe with every region's box and every light's centroid drawn on it.
    #[arg(long, value_name = "PNG")]
    pub overlay: Option<PathBuf>,
    #[command(flatten)]
    pub style: StyleArgs,
}

/// `probecut overlay`.
#[derive(clap::Args, Debug)]
pub struct OverlayCommand {
    /// The probe: OpenEXR, Radiance .hdr or PFM.
    pub probe: PathBuf,
    /// Number of lights, as given to `convert`.
    #[arg(short = 'n', long = "lights", default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub n: u32,
    #[arg(long, value_enum, default_value_t)]
    pub layout: probecut::probe::read::LayoutChoice,
    /// The PNG to write.
    #[arg(short = 'o', long = "output", value_name = "PNG")]
    pub output: PathBuf,
    #[command(flatten)]
    pub read: super::ReadArgs,
    #[command(flatten)]
    pub style: StyleArgs,
}

impl StyleArgs {
    fn options(&self) -> OverlayOptions {
        OverlayOptions {
            width: self.width.map(|w| w as usize),
            exposure: self.exposure,
            labels: self.labels,
            view: match self.view {
                ViewArg::Probe => View::Probe,
                ViewArg::Latlong => View::LatLong,
            },
        }
    }
}

/// For `convert`: the overlay drawn, to be written with the other outputs, if
/// `--overlay` was given (drawn early, so that the grid can go before the check).
pub fn draw_if_asked(
    args: &OverlayArgs,
    probe: &Probe,
    grid: &EnergyGrid,
    conversion: &Conversion,
) -> anyhow::Result<Option<(probecut::picture::Picture, PathBuf)>> {
    let Some(path) = &args.overlay else { return Ok(None) };
    if path.as_os_str() == "-" {
        bail!("the overlay is a PNG file: give it a path, not `-`");
    }
    let drawn = overlay::render_overlay(probe, grid, conversion, &args.style.options());
    Ok(Some((drawn.image, path.clone())))
}

/// A drawn overlay ([`draw_if_asked`]), staged (not yet in place).
pub fn stage_drawn(
    drawn: &Option<(probecut::picture::Picture, PathBuf)>,
) -> anyhow::Result<Option<(probecut::output::Staged, String)>> {
    let Some((image, path)) = drawn else { return Ok(None) };
    let staged = image.stage_png(path).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(Some((staged, path.display().to_string())))
}

fn write(
    path: &Path,
    style: &StyleArgs,
    probe: &Probe,
    grid: &EnergyGrid,
    conversion: &Conversion,
) -> anyhow::Result<overlay::Overlay> {
    if path.as_os_str() == "-" {
        bail!("the overlay is a PNG file: give it a path, not `-`");
    }
    overlay::write_overlay(path, probe, grid, conversion, &style.options())
        .with_context(|| format!("cannot write {}", path.display()))
}

pub fn run(args: OverlayCommand) -> anyhow::Result<()> {
    let t0 = Instant::now();
    // `convert` refuses bad pixel values unless given --sanitize; a picture is
    // still useful, so sanitize and say so.
    let Loaded { probe, notes, .. } = load(&args.probe, args.layout, true, args.read)?;
    for note in &notes {
        eprintln!("note: {note}");
    }
    // `convert`'s default partition; the intensity rule changes only the lights'
    // RGB, which the overlay does not draw.
    let options = probecut::convert::Options { lights: args.n as usize, ..Default::default() };
    let outcome = options.run(&probe).map_err(|e| super::convert::at(&args.probe, e))?;
    let (grid, conversion) = (&outcome.grid, &outcome.conversion);
    let t1 = Instant::now();
    let drawn = write(&args.output, &args.style, &probe, grid, conversion)?;
    eprintln!(
        "{}: {} lights, {}x{} overlay at {:+.2} stops, {:.1} ms (overlay {:.1} ms) -> {}",
        args.probe.display(),
        conversion.lights.len(),
        drawn.image.width,
        drawn.image.height,
        drawn.exposure.stops,
        t0.elapsed().as_secs_f64() * 1e3,
        t1.elapsed().as_secs_f64() * 1e3,
        args.output.display()
    );
    Ok(())
}
