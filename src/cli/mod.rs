//! Command-line definitions (clap) and dispatch to one module per subcommand.

mod check;
mod convert;
mod overlay;
mod render;
#[cfg(feature = "report")]
mod report;
mod sun;

use clap::{Parser, Subcommand};

#[derive(Parser, Debug)]
#[command(name = "probecut", version, about = "Turn an HDR light probe into directional lights (median cut)")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Convert a probe into N directional lights (pbrt snippet + JSON light list).
    Convert(Box<convert::ConvertArgs>),
    /// Draw a conversion's region boxes and light centroids on the probe (PNG).
    Overlay(overlay::OverlayCommand),
    /// Render a scene under the probe (reference) or under its N lights.
    Render(render::RenderArgs),
    /// Error against run time: sweep light counts and samples per pixel against one reference.
    #[cfg(feature = "report")]
    Report(report::ReportArgs),
}

/// An error and its causes in one line, as every failure is reported. A control byte
/// a reader's message let through (the image crate quotes Radiance header text) is
/// escaped, never sent to the terminal.
pub fn one_line(e: &anyhow::Error) -> String {
    let mut line = format!("probecut: error: {e}");
    for cause in e.chain().skip(1) {
        line.push_str(&format!(": {cause}"));
    }
    line.chars()
        .map(|c| match c {
            '\n' => " ".into(),
            c if c.is_control() => c.escape_default().to_string(),
            c => c.into(),
        })
        .collect()
}

/// The library's [`probecut::convert::load_with`], its errors naming the file.
pub fn load(
    path: &std::path::Path,
    layout: probecut::probe::read::LayoutChoice,
    sanitize: bool,
    read: ReadArgs,
) -> anyhow::Result<probecut::convert::Loaded> {
    probecut::convert::load_with(path, layout, sanitize, &read.options()).map_err(|e| convert::at(path, e))
}

/// A path as messages name it: `-` is standard output.
pub fn shown(p: &std::path::Path) -> String {
    if p.as_os_str() == "-" { "stdout".into() } else { p.display().to_string() }
}

/// Put a set of staged outputs in place, all or none (see `output::commit_all`).
pub fn commit(staged: Vec<probecut::output::Staged>) -> anyhow::Result<()> {
    probecut::output::commit_all(staged)
        .map_err(|(path, e)| anyhow::Error::new(e).context(format!("cannot write {}", shown(&path))))
}

/// What a subcommand agrees to read.
#[derive(clap::Args, Clone, Copy, Debug)]
pub struct ReadArgs {
    /// Refuse probes with more pixels than this (a decoded pixel takes 12 bytes), before decoding.
    #[arg(long, value_name = "PIXELS", default_value_t = probecut::probe::read::MAX_PIXELS,
          value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub max_pixels: usize,
}

impl ReadArgs {
    pub fn options(&self) -> probecut::probe::read::ReadOptions {
        probecut::probe::read::ReadOptions { max_pixels: self.max_pixels }
    }
}

/// The library's [`probecut::convert::lit_grid`], its errors naming the file.
pub fn lit_grid<'a>(
    probe: &'a probecut::probe::Probe,
    domain: probecut::partition::Domain,
    method: probecut::partition::Method,
    path: &std::path::Path,
) -> anyhow::Result<probecut::partition::EnergyGrid<'a>> {
    probecut::convert::lit_grid(probe, domain, method).map_err(|e| convert::at(path, e))
}

/// An axis or normal: `+y`, `-x`, `z`, three numbers `x,y,z` (normalised), or
/// `scene:NAME` for the ground plane's normal of a preset or JSON scene.
pub fn parse_axis(s: &str) -> Result<glam::DVec3, String> {
    use glam::DVec3;
    if let Some(spec) = s.strip_prefix("scene:") {
        let scene = probecut::render::Scene::from_name_or_file(spec).map_err(|e| format!("{e:#}"))?;
        return scene
            .ground_normal()
            .ok_or_else(|| format!("scene {spec} has no single unbounded ground plane to take a horizon from"));
    }
    let named = match s.trim().to_ascii_lowercase().as_str() {
        "x" | "+x" => Some(DVec3::X),
        "-x" => Some(DVec3::NEG_X),
        "y" | "+y" => Some(DVec3::Y),
        "-y" => Some(DVec3::NEG_Y),
        "z" | "+z" => Some(DVec3::Z),
        "-z" => Some(DVec3::NEG_Z),
        _ => None,
    };
    if let Some(v) = named {
        return Ok(v);
    }
    let parts: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("{s:?} is not an axis: use +x, -y, z... or three numbers x,y,z"))?;
    match parts[..] {
        [x, y, z] if DVec3::new(x, y, z).length() > 0.0 && DVec3::new(x, y, z).is_finite() => {
            Ok(DVec3::new(x, y, z).normalize())
        }
        _ => Err(format!("{s:?} is not an axis: use +x, -y, z... or three non-zero numbers x,y,z")),
    }
}

pub fn run() -> anyhow::Result<()> {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // Usage errors in one line, like every other error; --help and --version as clap prints them.
        Err(e) if e.use_stderr() => {
            let text = e.to_string();
            let message: Vec<&str> = text.lines().take_while(|l| !l.trim().is_empty()).map(str::trim).collect();
            anyhow::bail!("{} (see --help)", message.join(" ").trim_start_matches("error: "));
        }
        Err(e) => e.exit(),
    };
    match cli.command {
        Command::Convert(args) => convert::run(*args),
        Command::Overlay(args) => overlay::run(args),
        Command::Render(args) => render::run(args),
        #[cfg(feature = "report")]
        Command::Report(args) => report::run(args),
    }
}

/// SIGINT (Ctrl-C), SIGTERM and SIGHUP for every subcommand: remove the temporary
/// files being written (a signal skips destructors; a set being put in place is
/// finished first) and exit with 128 + the signal's number, as a shell reports a
/// process killed by it. A command that can stop cleanly by itself (`report`) asks
/// to [`interrupts::cooperate`] instead: the first signal only raises its flag, a
/// second one exits.
pub mod interrupts {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

    static INTERRUPTED: AtomicBool = AtomicBool::new(false);
    /// The signal that raised the flag, for the exit status of a cooperative stop.
    static SIGNAL: AtomicI32 = AtomicI32::new(0);
    static COOPERATIVE: AtomicBool = AtomicBool::new(false);

    pub fn install() {
        // Failing to install (no signal support) leaves the default behaviour.
        let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else { return };
        std::thread::spawn(move || {
            for signal in signals.forever() {
                SIGNAL.store(signal, Ordering::SeqCst);
                let again = INTERRUPTED.swap(true, Ordering::SeqCst);
                if COOPERATIVE.load(Ordering::SeqCst) && !again {
                    eprintln!(
                        "interrupted: stopping after the current render (once more to stop now); nothing is written"
                    );
                    continue;
                }
                probecut::output::remove_temporary_files();
                eprintln!("probecut: interrupted");
                std::process::exit(128 + signal);
            }
        });
    }

    /// A cooperative command that stopped on its flag: `main` exits with 128 + the signal,
    /// the status of a command stopped at once.
    #[derive(Debug, thiserror::Error)]
    #[error("interrupted: {0}")]
    pub struct Stopped(pub &'static str);

    impl Stopped {
        pub fn status(&self) -> u8 {
            (128 + SIGNAL.load(Ordering::SeqCst)).clamp(1, 255) as u8
        }
    }

    /// The flag a cooperative command polls.
    #[cfg_attr(not(feature = "report"), allow(dead_code))]
    pub fn cooperate() -> &'static AtomicBool {
        COOPERATIVE.store(true, Ordering::SeqCst);
        &INTERRUPTED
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
