//! `probecut convert`: flags -> [`probecut::convert::Options`] -> the library's one
//! call -> every asked-for format, staged and written all or none, then the check.

use anyhow::{Context, bail};
use glam::DVec3;
use probecut::convert::{ConvertError, Loaded, Options, Residual};
use probecut::emit::photometry::Photometry;
use probecut::emit::{self, Document, Emitter, PbrtVersion, SourceInfo, Style};
use probecut::fit;
use probecut::frame::Frame;
use probecut::lights::Intensity;
use probecut::output;
use probecut::partition::Method;
use probecut::probe::Probe;
use probecut::probe::read::{Decoded, LayoutChoice};
use probecut::render::check::map_irradiance;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args, Debug)]
pub struct ConvertArgs {
    /// The probe: OpenEXR, Radiance .hdr or PFM. Several files or directories convert
    /// each probe with the same options, in parallel, into --out-dir.
    #[arg(required = true, num_args = 1..)]
    pub probes: Vec<PathBuf>,
    /// Number of lights (any count >= 1; powers of two give Debevec's full tree).
    #[arg(short = 'n', long = "lights", default_value_t = 64, allow_negative_numbers = true,
          value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub n: u32,
    #[arg(long, value_enum, default_value_t)]
    pub layout: LayoutChoice,
    /// How a light's intensity is derived from its region.
    #[arg(long, value_enum, default_value_t)]
    pub intensity: Intensity,
    /// How regions are cut: Debevec's median cut, or variance minimisation (Viriyothai & Debevec 2009).
    /// The default is variance cuts with --horizon on, --seam on and --lloyd 16 (docs/fidelity.md);
    /// Debevec's median cut alone is `--method median-cut --horizon off --seam off --lloyd 0`.
    #[arg(long, value_enum, default_value_t = fit::Options::DEFAULT.method)]
    pub method: Method,
    /// Axes of the output directions.
    #[arg(long, value_enum, default_value_t)]
    pub frame: Frame,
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
    // The help names the formats of the table.
    #[arg(long = "format", value_name = "NAME[=FILE]", value_parser = parse_format, help = format_help())]
    pub formats: Vec<FormatRequest>,
    /// Scale the photometric formats (gltf, usd) so that the probe's illuminance on an
    /// upward plane (probe frame +Y) is LUX; without it the probe's values are read as cd/m^2.
    #[arg(long, value_name = "LUX", value_parser = super::sun::parse_positive)]
    pub illuminance: Option<f64>,
    /// Directory for the outputs not named explicitly.
    #[arg(long, default_value = "probecut-out")]
    pub out_dir: PathBuf,
    /// Replace NaN, Inf and negative pixel values with 0 instead of refusing the probe.
    #[arg(long)]
    pub sanitize: bool,
    #[command(flatten)]
    pub read: super::ReadArgs,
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
    /// other side of it from its energy; the budget is shared by energy^(2/3). On by default;
    /// `--horizon off` partitions the whole sphere at once.
    #[arg(long, value_name = "on|off", num_args = 0..=1, default_value = "on", default_missing_value = "on",
          value_parser = parse_switch)]
    pub horizon: bool,
    /// Where the lat-long seam holds light (a column there over 4x the median column's energy),
    /// partition the map rolled so that its seam falls on its darkest column (and roll the lights
    /// back), so that a source across the u = 0/1 edge is not cut in two. On by default;
    /// `--seam off` always cuts the map as it is stored.
    #[arg(long, value_name = "on|off", num_args = 0..=1, default_value = "on", default_missing_value = "on",
          value_parser = parse_switch)]
    pub seam: bool,
    /// After the cut, K Lloyd iterations: each block of pixels joins its nearest light, each
    /// light moves to its cell's energy-weighted mean direction (Kollig & Keller 2003); the final
    /// cells are pixel exact. 16 by default; `--lloyd 0` keeps the cut's regions.
    #[arg(long, value_name = "K", default_value_t = fit::Options::DEFAULT.lloyd,
          value_parser = clap::value_parser!(u32).range(0..=1000))]
    pub lloyd: u32,
    /// Choose the count: the fewest lights (up to -n) whose noise-free irradiance error on the
    /// check's 300 normals is below E (a fraction, e.g. 0.01).
    #[arg(long, value_name = "E", value_parser = parse_max_error)]
    pub max_error: Option<f64>,
    #[command(flatten)]
    pub sun: super::sun::SunArgs,
    #[command(flatten)]
    pub overlay: super::overlay::OverlayArgs,
    #[command(flatten)]
    pub check: super::check::CheckArgs,
}

pub fn run(args: ConvertArgs) -> anyhow::Result<()> {
    let probes = probe_files(&args.probes)?;
    if probes.len() > 1 {
        return run_batch(&args, &probes);
    }
    // A bad --check-scene fails once, before any work.
    let check = super::check::plan(&args.check)?;
    let lines = convert_one(&args, &probes[0], check, true)?;
    for line in lines {
        eprintln!("{line}");
    }
    Ok(())
}

/// The probe files: each file given, and the probe files (.exr, .hdr, .pfm) of each
/// directory given, in name order.
fn probe_files(given: &[PathBuf]) -> anyhow::Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for p in given {
        if !p.is_dir() {
            files.push(p.clone());
            continue;
        }
        let mut found: Vec<PathBuf> = std::fs::read_dir(p)
            .with_context(|| format!("cannot read directory {}", p.display()))?
            .flatten()
            .map(|e| e.path())
            .filter(|f| {
                f.is_file()
                    && f.extension()
                        .is_some_and(|e| ["exr", "hdr", "pfm"].contains(&e.to_string_lossy().to_lowercase().as_str()))
            })
            .collect();
        if found.is_empty() {
            bail!("{} holds no .exr, .hdr or .pfm file", p.display());
        }
        found.sort();
        files.extend(found);
    }
    Ok(files)
}

/// Many probes with the same options, in parallel across files: each file's lines
/// as it ends (in the order given), one failing file does not stop the others, and
/// the exit status says whether any failed.
fn run_batch(args: &ConvertArgs, probes: &[PathBuf]) -> anyhow::Result<()> {
    let named = args.pbrt.is_some() || args.json.is_some() || args.overlay.overlay.is_some();
    if named || args.formats.iter().any(|f| f.path.is_some()) {
        bail!("with several probes, outputs are named after each probe: use --out-dir, not a file name");
    }
    // Default names come from each probe's file name: two probes of one name would
    // overwrite each other's outputs in --out-dir.
    let options = options(args);
    let mut stems = std::collections::HashMap::new();
    for p in probes {
        if let Some(other) = stems.insert(output_stem(args, p, &options), p) {
            bail!(
                "{} and {} would write the same outputs in {}: convert them apart",
                other.display(),
                p.display(),
                args.out_dir.display()
            );
        }
    }
    let check = super::check::plan(&args.check)?;
    #[cfg(feature = "mimalloc")]
    crate::allocator::keep_freed_memory();
    let t0 = Instant::now();
    let results = largest_first(probes, |p| convert_one(args, p, check.clone(), false));
    let mut failed = 0;
    for r in &results {
        match r {
            Ok(lines) => lines.iter().for_each(|l| eprintln!("{l}")),
            Err(e) => {
                failed += 1;
                eprintln!("{}", super::one_line(e));
            }
        }
    }
    eprintln!(
        "{} probes: {} converted, {failed} failed, {:.1} ms",
        probes.len(),
        probes.len() - failed,
        t0.elapsed().as_secs_f64() * 1e3
    );
    if failed > 0 {
        bail!("{failed} of {} probes failed (see above)", probes.len());
    }
    Ok(())
}

/// `f` of every probe, in parallel, the largest files started first (so that a big
/// map does not start last and run alone at the end: longest-processing-time-first
/// scheduling), one file a task; the results in the order given.
fn largest_first<T: Send>(probes: &[PathBuf], f: impl Fn(&Path) -> T + Sync) -> Vec<T> {
    use rayon::prelude::*;
    let size = |p: &PathBuf| std::fs::metadata(p).map_or(0, |m| m.len());
    let mut order: Vec<(u64, usize)> = probes.iter().enumerate().map(|(i, p)| (size(p), i)).collect();
    order.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    let mut done: Vec<(usize, T)> = order.into_par_iter().with_max_len(1).map(|(_, i)| (i, f(&probes[i]))).collect();
    done.sort_by_key(|&(i, _)| i);
    done.into_iter().map(|(_, t)| t).collect()
}

/// Convert one probe: decode, convert, check, write every output all or none;
/// returns the lines to print (the summary, notes, the check's report).
fn convert_one(
    args: &ConvertArgs,
    path: &Path,
    check: Option<super::check::Plan>,
    show_progress: bool,
) -> anyhow::Result<Vec<String>> {
    let options = options(args);
    let name = output_stem(args, path, &options);
    let outputs = output_paths(args, &name)?;
    let t0 = Instant::now();
    let Loaded { probe, decoded, notes } = super::load(path, args.layout, args.sanitize, args.read)?;
    let t_decode = t0.elapsed();
    // Refused before the cut when the probe lights no upward plane.
    let photometry = photometry(args.illuminance, &probe)?;
    let t1 = Instant::now();
    // With --sun the residual probe is split off first and outlives the grid cut from it.
    let split = options.sources.as_ref().map(|s| s.split(&probe)).transpose().map_err(|e| at(path, e))?;
    let outcome = match &split {
        Some(split) => options.run_split(split),
        None => options.run(&probe),
    }
    .map_err(|e| at(path, e))?;
    let t_cut = t1.elapsed();
    let probecut::convert::Outcome { grid, conversion, notes: cut_notes } = outcome;
    let overlay = super::overlay::draw_if_asked(&args.overlay, &probe, &grid, &conversion)?;
    let grid_info = probecut::emit::GridInfo::of(&grid);
    // The grid's tables go before the check: the check's peak memory is then the
    // probe and the reference's tables (studio: 188 -> 154 MB, the --no-check peak).
    drop(grid);
    let notes = notes.into_iter().chain(cut_notes).collect();
    let mut doc =
        Document::from_parts(source_info(path, &probe, &decoded), grid_info, &conversion, &options, style(args), notes);
    let residual = split.as_ref().map(|split| {
        let residual = residual_as(&options);
        let snippet = outputs.iter().find(|(f, _)| f.name() == "pbrt").map(|(_, p)| p.as_path());
        let disc = args.sun.sun_disc as usize;
        super::sun::ResidualFiles::new(split, residual, disc, &beside_outputs(args), &name, snippet)
    });
    doc.residual = residual.as_ref().map(|r| r.info.clone());
    if let Some(r) = &residual {
        doc.notes.push(r.sh9_note(&probe));
    }
    doc.photometry = photometry;
    let conversion = &conversion;
    // The check renders before anything is written, so that its pictures join the
    // same all-or-none set as the lights.
    let residual_map = split
        .as_ref()
        .filter(|_| options.sources.as_ref().is_some_and(|s| s.residual == Residual::Map))
        .map(|s| &s.extraction.residual);
    // The check renders sources of visible size as discs: the K lights pbrt gets with
    // --sun-disc K, else the uniform disc the JSON, USD and Blender describe.
    let checked = check.and_then(|plan| {
        let disc = args.sun.sun_disc as usize;
        let lights = probecut::convert::as_rendered(&conversion.lights, disc);
        let mut c = super::check::run(Some(plan), &probe, &lights, residual_map, options.lit_domain(), show_progress)?;
        if lights.len() > conversion.lights.len() {
            c.report.notes.push(disc_note(disc));
        }
        Some(c)
    });
    let extras = || -> anyhow::Result<Extras> {
        let mut files: Vec<_> = super::overlay::stage_drawn(&overlay)?.into_iter().collect();
        if let Some(r) = &residual {
            files.extend(r.stage()?);
        }
        let pictures = match &checked {
            Some(c) => super::check::stage_pictures(&c.report, &check_dir(args), &format!("{name}-check"))?,
            None => Vec::new(),
        };
        Ok(Extras { files, pictures })
    };
    let (lights_written, pictures) = write_outputs(args, &outputs, &doc, checked.is_some(), extras)?;

    let mut lines = vec![format!(
        "{}: {}, energy lights/probe {:.9}{}, {:.1} ms (decode {:.1} ms, cut {:.1} ms) -> {}",
        path.display(),
        what_was_made(&conversion.lights, split.as_ref().map(|_| residual_as(&options)), args.n as usize),
        conversion.energy_ratio(),
        intensity_ratio(conversion, args.intensity),
        t0.elapsed().as_secs_f64() * 1e3,
        t_decode.as_secs_f64() * 1e3,
        t_cut.as_secs_f64() * 1e3,
        lights_written.join(", ")
    )];
    lines.extend(doc.notes.iter().map(|note| format!("note: {note}")));
    if let Some(c) = checked {
        lines.extend(c.lines(&pictures));
    }
    Ok(lines)
}

/// What the check made of the sources of visible size.
fn disc_note(disc: usize) -> String {
    if disc > 1 {
        format!("the check rendered each source of visible size as the {disc} distant lights the pbrt snippet holds")
    } else {
        format!(
            "the check rendered each source of visible size as a uniform disc ({} points), as the JSON, USD and Blender outputs give it; the pbrt snippet (unless --sun-disc K) and Mitsuba have one point light per source, with a hard shadow",
            probecut::convert::RENDERED_DISC_LIGHTS
        )
    }
}

/// The summary's count: `64 lights (asked 64)`; with `--sun`, the sources and what
/// the residual became: `1 source light + the residual sky map` (`-n` counts lights
/// only with `--residual lights`), or `1 source light + 63 residual lights (asked 64 in all)`.
/// A source is a light of visible size (median-cut lights have none).
fn what_was_made(lights: &[probecut::lights::Light], residual: Option<Residual>, asked: usize) -> String {
    let sources = lights.iter().filter(|l| l.angular_diameter > 0.0).count();
    let rest = lights.len() - sources;
    match residual {
        None => format!("{} light{} (asked {asked})", lights.len(), plural(lights.len())),
        Some(Residual::Map) => format!("{sources} source light{} + the residual sky map", plural(sources)),
        Some(Residual::Lights) => format!(
            "{sources} source light{} + {rest} residual light{} (asked {asked} in all)",
            plural(sources),
            plural(rest)
        ),
    }
}

fn residual_as(options: &Options) -> Residual {
    options.sources.as_ref().map(|s| s.residual).unwrap_or_default()
}

/// `, intensities/probe R` when the intensities written are not the regions' energy (`--intensity moment`).
fn intensity_ratio(c: &probecut::lights::Conversion, rule: Intensity) -> String {
    use probecut::color::luminance;
    if rule == Intensity::Sum {
        return String::new();
    }
    format!(", intensities/probe {:.9}", luminance(c.intensities()) / luminance(c.probe_power))
}

/// Outputs staged after the lights' formats: files that go with the lights
/// (overlay, residual maps), and the check's pictures, reported with the check.
struct Extras {
    files: Vec<(output::Staged, String)>,
    pictures: Vec<(output::Staged, String)>,
}

/// Where the check's pictures go: `--check-dir`, else [`beside_outputs`].
fn check_dir(args: &ConvertArgs) -> PathBuf {
    args.check.check_dir.clone().unwrap_or_else(|| beside_outputs(args))
}

/// The folder of the first output named as a file, else the output directory.
fn beside_outputs(args: &ConvertArgs) -> PathBuf {
    let beside = |p: &Option<PathBuf>| {
        p.as_ref().filter(|p| p.as_os_str() != "-").map(|p| match p.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        })
    };
    beside(&args.pbrt).or_else(|| beside(&args.json)).unwrap_or_else(|| args.out_dir.clone())
}

/// A library error with the probe's path in front, as every message names its file.
pub fn at(path: &Path, e: ConvertError) -> anyhow::Error {
    match e {
        // Read errors name the file themselves.
        ConvertError::Read(e) => e.into(),
        e => anyhow::anyhow!("{}: {e}", path.display()),
    }
}

/// The library's options from the flags.
fn options(args: &ConvertArgs) -> Options {
    Options {
        lights: args.n as usize,
        method: args.method,
        intensity: args.intensity,
        hemisphere: args.hemisphere,
        cull_below: args.cull_below,
        min_energy: args.min_energy,
        fold: args.fold,
        horizon: args.horizon,
        seam: args.seam,
        lloyd: args.lloyd,
        max_error: args.max_error,
        sources: args.sun.options(),
    }
}

fn style(args: &ConvertArgs) -> Style {
    Style {
        frame: args.frame,
        pbrt_version: if args.pbrt_version == 3 { PbrtVersion::V3 } else { PbrtVersion::V4 },
        pbrt_transform: args.pbrt_transform.clone(),
    }
}

fn source_info(path: &Path, probe: &Probe, decoded: &Decoded) -> SourceInfo {
    SourceInfo {
        path: path.display().to_string(),
        format: decoded.format.to_string(),
        layout: probe.layout,
        width: probe.width,
        height: probe.height,
    }
}

/// `--illuminance`'s scale, refused when the probe casts no light on an upward plane.
fn photometry(lux: Option<f64>, probe: &Probe) -> anyhow::Result<Option<Photometry>> {
    let Some(lux) = lux else { return Ok(None) };
    let upward = map_irradiance(probe, DVec3::Y);
    match Photometry::new(lux, upward) {
        Some(p) => Ok(Some(p)),
        None => bail!("--illuminance: the probe casts no light on an upward plane (+y), so there is nothing to scale"),
    }
}

/// Lux: finite and > 0.
/// A relative error bound in (0, 1].
fn parse_max_error(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(e) if e > 0.0 && e <= 1.0 => Ok(e),
        _ => Err(format!("--max-error takes a relative error in (0, 1], e.g. 0.01, not {s}")),
    }
}

/// `on` or `off` (a refinement that is on by default).
fn parse_switch(s: &str) -> Result<bool, String> {
    match s {
        "on" => Ok(true),
        "off" => Ok(false),
        _ => Err(format!("say on or off, not {s}")),
    }
}

/// A share of the energy in [0, 1).
fn parse_fraction(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(f) if (0.0..1.0).contains(&f) => Ok(f),
        _ => Err(format!("--min-energy takes a fraction in [0, 1), not {s}")),
    }
}

/// `--format NAME` or `--format NAME=FILE`.
#[derive(Clone)]
pub struct FormatRequest {
    pub format: &'static dyn Emitter,
    pub path: Option<PathBuf>,
}

impl std::fmt::Debug for FormatRequest {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}={:?}", self.format.name(), self.path)
    }
}

/// The names of the formats of the table, for messages.
fn format_names() -> String {
    emit::FORMATS.iter().map(|f| f.name()).collect::<Vec<_>>().join(", ")
}

/// `--format`'s help.
fn format_help() -> String {
    format!(
        "Also write format NAME ({}), to OUT_DIR/<probe>-<n>.<ext> or to FILE (`-` for stdout). Repeatable.",
        format_names()
    )
}

fn parse_format(s: &str) -> Result<FormatRequest, String> {
    let (name, path) = match s.split_once('=') {
        Some((name, path)) => (name, Some(PathBuf::from(path))),
        None => (s, None),
    };
    let format = emit::find(name).ok_or_else(|| format!("unknown format {name:?}: choose from {}", format_names()))?;
    Ok(FormatRequest { format, path })
}

/// Every format to write and where: the default formats (`--pbrt`, `--json` name
/// their files), then each `--format`; refused when two would write one file.
fn output_paths(args: &ConvertArgs, stem: &str) -> anyhow::Result<Vec<(&'static dyn Emitter, PathBuf)>> {
    let default_path = |f: &dyn Emitter| args.out_dir.join(format!("{stem}.{}", f.extension()));
    let named = |f: &dyn Emitter| match f.name() {
        "pbrt" => args.pbrt.clone(),
        "json" => args.json.clone(),
        _ => None,
    };
    let mut outputs: Vec<(&'static dyn Emitter, PathBuf)> = Vec::new();
    let requests = emit::FORMATS
        .iter()
        .filter(|f| f.by_default())
        .map(|&f| FormatRequest { format: f, path: named(f) })
        .chain(args.formats.iter().cloned());
    for r in requests {
        let path = r.path.clone().unwrap_or_else(|| default_path(r.format));
        match outputs.iter_mut().find(|(f, _)| f.name() == r.format.name()) {
            Some(o) if r.path.is_some() => o.1 = path,
            Some(_) => {}
            None => outputs.push((r.format, path)),
        }
    }
    let mut paths: Vec<&Path> = outputs.iter().map(|(_, p)| p.as_path()).collect();
    paths.extend(args.overlay.overlay.as_deref());
    if paths.iter().filter(|p| p.as_os_str() == "-").count() > 1 {
        bail!("two formats would be mixed on standard output (`-`): send all but one of them to files");
    }
    // A device (`/dev/null`) may take several outputs; a file would keep only the last.
    let is_device = |p: &Path| std::fs::metadata(p).is_ok_and(|m| !m.is_file() && !m.is_dir());
    for (i, p) in paths.iter().enumerate() {
        if p.as_os_str() != "-" && !is_device(p) && paths[..i].contains(p) {
            bail!("two outputs would be written to {}: give each its own file", p.display());
        }
    }
    Ok(outputs)
}

/// Write every output, all or nothing: each is staged in full first (the lights'
/// formats, then `extras`: overlay, check pictures), and only then are all put in
/// place. Returns the names written, in that order.
fn write_outputs(
    args: &ConvertArgs,
    outputs: &[(&'static dyn Emitter, PathBuf)],
    doc: &Document,
    checked: bool,
    extras: impl FnOnce() -> anyhow::Result<Extras>,
) -> anyhow::Result<(Vec<String>, Vec<String>)> {
    let wants_out_dir = outputs.iter().any(|(_, p)| p.starts_with(&args.out_dir))
        || (checked && check_dir(args) == args.out_dir)
        || (args.sun.sun && beside_outputs(args) == args.out_dir);
    if std::fs::metadata(&args.out_dir).is_ok_and(|m| !m.is_dir()) && wants_out_dir {
        bail!("--out-dir {} is a file, not a directory", args.out_dir.display());
    }
    let created_out_dir = wants_out_dir && !args.out_dir.exists();
    if created_out_dir {
        std::fs::create_dir_all(&args.out_dir)
            .with_context(|| format!("cannot create output directory {}", args.out_dir.display()))?;
    }
    let stage_all = || -> anyhow::Result<(Vec<(output::Staged, String)>, usize)> {
        let mut staged = Vec::new();
        for (emitter, path) in outputs {
            let s = emit::stage_document(*emitter, doc, path)
                .with_context(|| format!("cannot write {}", super::shown(path)))?;
            staged.push((s, super::shown(path)));
        }
        let Extras { files, pictures } = extras()?;
        staged.extend(files);
        let lights = staged.len();
        staged.extend(pictures);
        Ok((staged, lights))
    };
    let result = stage_all().and_then(|(staged, lights)| {
        let mut names: Vec<String> = staged.iter().map(|(_, n)| n.clone()).collect();
        super::commit(staged.into_iter().map(|(s, _)| s).collect())?;
        let pictures = names.split_off(lights);
        Ok((names, pictures))
    });
    if result.is_err() && created_out_dir {
        let _ = std::fs::remove_dir(&args.out_dir); // only if still empty
    }
    result
}

/// `<probe stem>-<n>[-options]`: the name of every output not named explicitly;
/// options that change the lights add a suffix, so runs do not overwrite each other.
fn output_stem(args: &ConvertArgs, probe: &Path, options: &Options) -> String {
    let probe = probe.file_stem().map_or_else(|| "probe".into(), |s| s.to_string_lossy().into_owned());
    format!("{probe}-{}{}", args.n, options.name_suffix())
}

fn plural(k: usize) -> &'static str {
    if k == 1 { "" } else { "s" }
}
