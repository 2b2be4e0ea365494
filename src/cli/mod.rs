//! Command-line definitions (clap) and dispatch to one module per subcommand.

mod check;
mod convert;
mod render;

use clap::{Parser, Subcommand, ValueEnum};
use probecut::frame::Frame;
use probecut::lights::Intensity;
use probecut::probe::Layout;
use probecut::probe::read::LayoutChoice;

#[derive(Parser, Debug)]
#[command(name = "probecut", version, about = "Turn an HDR light probe into directional lights (median cut)")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Convert a probe into N directional lights (pbrt snippet + JSON light list).
    Convert(convert::ConvertArgs),
    /// Render a scene under the probe (reference) or under its N lights.
    Render(render::RenderArgs),
}

/// Probe layout on the command line.
#[derive(Clone, Copy, Debug, Default, ValueEnum)]
pub enum LayoutArg {
    /// 2:1 is lat-long, 1:1 is angular, anything else is an error.
    #[default]
    Auto,
    Latlong,
    Angular,
}

impl From<LayoutArg> for LayoutChoice {
    fn from(l: LayoutArg) -> Self {
        match l {
            LayoutArg::Auto => LayoutChoice::Auto,
            LayoutArg::Latlong => LayoutChoice::Fixed(Layout::LatLong),
            LayoutArg::Angular => LayoutChoice::Fixed(Layout::Angular),
        }
    }
}

#[derive(Clone, Copy, Debug, Default, ValueEnum)]
pub enum FrameArg {
    #[default]
    Pbrt,
    Mitsuba,
    Probe,
}

impl From<FrameArg> for Frame {
    fn from(f: FrameArg) -> Self {
        match f {
            FrameArg::Pbrt => Frame::Pbrt,
            FrameArg::Mitsuba => Frame::Mitsuba,
            FrameArg::Probe => Frame::Probe,
        }
    }
}

#[derive(Clone, Copy, Debug, Default, ValueEnum)]
pub enum IntensityArg {
    /// sum L dw over the region (keeps the probe's energy).
    #[default]
    Sum,
    /// |sum L dw w| per channel (keeps the first moment).
    Moment,
}

impl From<IntensityArg> for Intensity {
    fn from(i: IntensityArg) -> Self {
        match i {
            IntensityArg::Sum => Intensity::Sum,
            IntensityArg::Moment => Intensity::Moment,
        }
    }
}

pub fn run() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Convert(args) => convert::run(args),
        Command::Render(args) => render::run(args),
    }
}

/// A panic is a bug; report it in one line rather than a backtrace.
pub fn install_panic_hook() {
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        let at = info.location().map(|l| format!(" at {}:{}", l.file(), l.line())).unwrap_or_default();
        eprintln!("probecut: internal error (please report): {msg}{at}");
    }));
}
