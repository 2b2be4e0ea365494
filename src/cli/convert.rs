//! `probecut convert`: probe -> median cut -> pbrt snippet + JSON.

use super::load::{Loaded, lit_grid, load};
use super::{FrameArg, IntensityArg, LayoutArg};
use anyhow::{Context, bail};
use glam::DVec3;
use probecut::cull;
use probecut::emit::{self, Document, GridInfo, Settings, SourceInfo};
use probecut::lights::Conversion;
use probecut::lights::Intensity;
use probecut::partition::{Domain, EnergyGrid};
use probecut::probe::read::Decoded;
use probecut::probe::{Probe, luminance};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct ConvertArgs {
    /// The probe: OpenEXR, Radiance .hdr or PFM.
    pub probe: PathBuf,
    /// Number of lights (any count >= 1; powers of two give Debevec's full tree).
    #[arg(short = 'n', long = "lights", default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub n: u32,
    #[arg(long, value_enum, default_value_t)]
    pub layout: LayoutArg,
    /// How a light's intensity is derived from its region.
    #[arg(long, value_enum, default_value_t)]
    pub intensity: IntensityArg,
    /// How regions are cut: Debevec's median cut, or variance minimisation (Viriyothai & Debevec 2009).
    #[arg(long, value_enum, default_value_t)]
    pub method: super::MethodArg,
    /// Axes of the output directions.
    #[arg(long, value_enum, default_value_t)]
    pub frame: FrameArg,
    /// pbrt snippet to write (`-` for stdout). Default: OUT_DIR/<probe>-<n>.pbrt
    #[arg(long)]
    pub pbrt: Option<PathBuf>,
    /// pbrt syntax version.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u8).range(3..=4))]
    pub pbrt_version: u8,
    /// Transform statements copied into the snippet's AttributeBegin block, e.g. "Rotate -90 1 0 0".
    #[arg(long)]
    pub pbrt_transform: Option<String>,
    /// JSON light list to write (`-` for stdout). Default: OUT_DIR/<probe>-<n>.json
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Directory for the outputs not named explicitly.
    #[arg(long, default_value = "probecut-out")]
    pub out_dir: PathBuf,
    /// Replace NaN, Inf and negative pixel values with 0 instead of refusing the probe.
    #[arg(long)]
    pub sanitize: bool,
    /// Partition only the hemisphere above this normal (probe frame: +y is up), so that
    /// all N lights land where a scene on a ground plane can see them. `+y`, `-x`, `0,1,0.2`,
    /// or `scene:FILE|PRESET` for that scene's ground plane.
    #[arg(long, value_name = "AXIS", value_parser = super::parse_axis, allow_hyphen_values = true)]
    pub hemisphere: Option<DVec3>,
    /// Partition the whole sphere (Debevec's regions unchanged), then drop the lights below
    /// the plane with this normal.
    #[arg(long, value_name = "AXIS", value_parser = super::parse_axis, allow_hyphen_values = true)]
    pub cull_below: Option<DVec3>,
    /// Drop lights whose share of the probe's energy is below FRACTION (e.g. 0.001).
    #[arg(long, value_name = "FRACTION", value_parser = parse_fraction)]
    pub min_energy: Option<f64>,
    /// With --min-energy: fold each dropped light's energy into its nearest kept light.
    #[arg(long, requires = "min_energy")]
    pub fold: bool,
    /// Cut the sphere at the horizon (y = 0, probe frame) first, so that no light sits on the
    /// other side of it from its energy; the budget is shared by energy^(2/3).
    #[arg(long)]
    pub horizon: bool,
    /// Partition a lat-long map rolled so that its seam falls on its darkest column.
    #[arg(long)]
    pub seam: bool,
    /// After the cut, K Lloyd iterations (16 in docs/fidelity.md): each pixel joins its nearest
    /// light, each light moves to its cell's energy-weighted mean direction (Kollig & Keller 2003).
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub lloyd: Option<u32>,
    /// Choose the count: the fewest lights (up to -n) whose noise-free irradiance error on the
    /// check's 300 normals is below E (a fraction, e.g. 0.01).
    #[arg(long, value_name = "E", value_parser = parse_max_error)]
    pub max_error: Option<f64>,
    #[command(flatten)]
    pub overlay: super::overlay::OverlayArgs,
    #[command(flatten)]
    pub check: super::check::CheckArgs,
}

pub fn run(args: ConvertArgs) -> anyhow::Result<()> {
    if args.pbrt.as_deref() == Some(Path::new("-")) && args.json.as_deref() == Some(Path::new("-")) {
        bail!("--pbrt - and --json - would mix two formats on standard output: send one of them to a file");
    }
    // A bad --check-scene must fail before anything is written.
    let check = super::check::plan(&args.check)?;
    let t0 = Instant::now();
    let Loaded { probe, decoded, mut notes } = load(&args.probe, args.layout, args.sanitize)?;
    if probe.layout == probecut::probe::Layout::LatLong && probe.width != 2 * probe.height {
        notes.push(format!(
            "a {}x{} image read as lat-long: not 2:1, so its pixels are not square on the sphere",
            probe.width, probe.height
        ));
    }
    let t_decode = t0.elapsed();

    let t1 = Instant::now();
    let domain = args.hemisphere.map_or(Domain::Sphere, Domain::Hemisphere);
    let grid = lit_grid(&probe, domain, &args.probe)?;
    let options = partition_options(&args);
    let mut conversion = match args.max_error {
        None => probecut::partition::convert(&grid, args.n as usize, args.intensity.into(), &options),
        Some(bound) => {
            use probecut::partition::budget::{CHECK_NORMALS, fewest_lights};
            let chosen = fewest_lights(&grid, args.n as usize, args.intensity.into(), &options, bound, CHECK_NORMALS);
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
    };
    if let Some(normal) = args.cull_below {
        cull::cull_below(&mut conversion, normal);
    }
    if let Some(fraction) = args.min_energy {
        let before = conversion.lights.len();
        cull::drop_dim(&mut conversion, fraction, args.fold);
        let folded = before - conversion.lights.len();
        if args.fold && folded > 0 {
            notes.push(format!(
                "--min-energy {fraction} --fold: {folded} light{} below that share folded into their nearest kept light",
                plural(folded)
            ));
        }
    }
    let t_cut = t1.elapsed();
    if let Some(s) = conversion.partition.shortfall {
        notes.push(format!(
            "made {} lights, not {}: {s}",
            conversion.partition.regions.len(),
            conversion.partition.requested
        ));
    }
    let probe_energy = luminance(conversion.probe_power);
    for l in &conversion.left_out {
        let share = 100.0 * luminance(l.power) / probe_energy;
        notes.push(match l.lights {
            0 => format!("left out {share:.6}% of the probe's energy: {}", l.reason),
            k => format!("left out {k} light{} holding {share:.6}% of the probe's energy: {}", plural(k), l.reason),
        });
    }
    let doc = document(&args, &probe, &decoded, &grid, &conversion, notes);
    let overlay = || super::overlay::stage_if_asked(&args.overlay, &probe, &grid, &conversion);
    let written = write_outputs(&args, &doc, overlay)?;

    let ratio = conversion.energy_ratio();
    eprintln!(
        "{}: {} light{} (asked {}), energy lights/probe {:.9}, {:.1} ms (decode {:.1} ms, cut {:.1} ms) -> {}",
        args.probe.display(),
        conversion.lights.len(),
        plural(conversion.lights.len()),
        args.n,
        ratio,
        t0.elapsed().as_secs_f64() * 1e3,
        t_decode.as_secs_f64() * 1e3,
        t_cut.as_secs_f64() * 1e3,
        written.join(", ")
    );
    for note in &doc.notes {
        eprintln!("note: {note}");
    }
    let name = output_stem(&args);
    // Lights made for a hemisphere are checked against the light that hemisphere receives.
    let check_domain = args.hemisphere.or(args.cull_below).map_or(Domain::Sphere, Domain::Hemisphere);
    super::check::run(check, &probe, &conversion.lights, check_domain, &args.out_dir, &name)
}

/// The partition options the flags ask for.
fn partition_options(args: &ConvertArgs) -> probecut::partition::Options {
    probecut::partition::Options {
        method: args.method.into(),
        horizon: args.horizon,
        seam: args.seam,
        lloyd: args.lloyd.unwrap_or(0),
    }
}

/// A relative error bound in (0, 1].
fn parse_max_error(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(e) if e > 0.0 && e <= 1.0 => Ok(e),
        _ => Err(format!("--max-error takes a relative error in (0, 1], e.g. 0.01, not {s}")),
    }
}

/// A share of the energy in [0, 1).
fn parse_fraction(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(f) if (0.0..1.0).contains(&f) => Ok(f),
        _ => Err(format!("--min-energy takes a fraction in [0, 1), not {s}")),
    }
}

fn document<'a>(
    args: &ConvertArgs,
    probe: &Probe,
    decoded: &Decoded,
    grid: &EnergyGrid,
    conversion: &'a Conversion,
    notes: Vec<String>,
) -> Document<'a> {
    Document {
        source: SourceInfo {
            path: args.probe.display().to_string(),
            format: decoded.format.to_string(),
            layout: probe.layout,
            width: probe.width,
            height: probe.height,
        },
        grid: GridInfo {
            image: if grid.is_resampled() { "latlong-resampled" } else { "probe" },
            width: grid.width,
            height: grid.height,
        },
        conversion,
        frame: args.frame.into(),
        intensity: args.intensity.into(),
        settings: Settings {
            method: probecut::partition::Method::from(args.method).name(),
            intensity: Intensity::from(args.intensity).name(),
            hemisphere: args.hemisphere.map(|v| v.to_array()),
            cull_below: args.cull_below.map(|v| v.to_array()),
            min_energy: args.min_energy,
            fold: args.fold,
            pbrt_transform: args.pbrt_transform.clone(),
            horizon: args.horizon,
            seam: args.seam,
            lloyd: args.lloyd.unwrap_or(0),
        },
        notes,
    }
}

/// Write the pbrt snippet, the JSON list and the overlay (if any), all or nothing:
/// each is staged in full first and only then put in place. Returns the paths.
fn write_outputs(
    args: &ConvertArgs,
    doc: &Document,
    overlay: impl FnOnce() -> anyhow::Result<Option<(emit::Staged, String)>>,
) -> anyhow::Result<Vec<String>> {
    let stem = output_stem(args);
    let default_path = |ext: &str| args.out_dir.join(format!("{stem}.{ext}"));
    let pbrt_path = args.pbrt.clone().unwrap_or_else(|| default_path("pbrt"));
    let json_path = args.json.clone().unwrap_or_else(|| default_path("json"));
    let created_out_dir = (args.pbrt.is_none() || args.json.is_none()) && !args.out_dir.exists();
    if created_out_dir {
        std::fs::create_dir_all(&args.out_dir)
            .with_context(|| format!("cannot create output directory {}", args.out_dir.display()))?;
    }
    let pbrt = emit::pbrt::Pbrt {
        version: if args.pbrt_version == 3 { emit::pbrt::PbrtVersion::V3 } else { emit::pbrt::PbrtVersion::V4 },
        transform: args.pbrt_transform.clone(),
    };
    let stage_all = || -> anyhow::Result<Vec<(emit::Staged, String)>> {
        let mut staged = Vec::new();
        for (path, emitter) in [(&pbrt_path, &pbrt as &dyn emit::Emitter), (&json_path, &emit::json::Json)] {
            let s =
                emit::stage_document(emitter, doc, path).with_context(|| format!("cannot write {}", shown(path)))?;
            staged.push((s, shown(path)));
        }
        staged.extend(overlay()?);
        Ok(staged)
    };
    let staged = match stage_all() {
        Ok(s) => s,
        Err(e) => {
            if created_out_dir {
                let _ = std::fs::remove_dir(&args.out_dir); // only if still empty
            }
            return Err(e);
        }
    };
    let mut written = Vec::new();
    for (s, name) in staged {
        s.commit().with_context(|| format!("cannot write {name}"))?;
        written.push(name);
    }
    Ok(written)
}

/// `<probe stem>-<n>[-options]`: the name of every output not named explicitly;
/// options that change the lights add a suffix, so runs do not overwrite each other.
fn output_stem(args: &ConvertArgs) -> String {
    let probe = args.probe.file_stem().map_or_else(|| "probe".into(), |s| s.to_string_lossy().into_owned());
    let mut stem = format!("{probe}-{}", args.n);
    if let super::MethodArg::Variance = args.method {
        stem.push_str("-variance");
    }
    if args.horizon {
        stem.push_str("-horizon-cut");
    }
    if args.seam {
        stem.push_str("-seam");
    }
    if let Some(k) = args.lloyd {
        stem.push_str(&format!("-lloyd{k}"));
    }
    if args.max_error.is_some() {
        stem.push_str("-max-error");
    }
    if let super::IntensityArg::Moment = args.intensity {
        stem.push_str("-moment");
    }
    if args.hemisphere.is_some() {
        stem.push_str("-hemisphere");
    }
    if args.cull_below.is_some() {
        stem.push_str("-culled");
    }
    if args.min_energy.is_some() {
        stem.push_str(if args.fold { "-folded" } else { "-min-energy" });
    }
    stem
}

fn plural(k: usize) -> &'static str {
    if k == 1 { "" } else { "s" }
}

fn shown(p: &Path) -> String {
    if p.as_os_str() == "-" { "stdout".into() } else { p.display().to_string() }
}
