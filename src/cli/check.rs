//! The rendering check of a conversion, as `convert` runs it (and `render --compare`).

use anyhow::Context;
use probecut::lights::Light;
use probecut::partition::Domain;
use probecut::probe::Probe;
use probecut::render::check::{self, CheckReport};
use probecut::render::image::percent_label;
use probecut::render::{Progress, Scene};
use std::path::{Path, PathBuf};

/// The quick check: small enough to run on every conversion.
const QUICK_SCENE: &str = "sphere-on-plane";
const QUICK_SIZE: (usize, usize) = (64, 48);
const QUICK_SPP: u32 = 256;
/// The full check (`--check`).
const FULL_SCENE: &str = "three-spheres";
const FULL_SPP: u32 = 512;
pub const SEED: u64 = 0;

#[derive(clap::Args, Debug, Clone, Default)]
pub struct CheckArgs {
    /// Run the full check (three-spheres, 512 spp reference) instead of the quick one.
    #[arg(long, conflicts_with = "no_check")]
    pub check: bool,
    /// Do not check the lights by rendering.
    #[arg(long)]
    pub no_check: bool,
    /// Scene of the check: a preset (sphere, sphere-on-plane, three-spheres) or a JSON file. Implies --check.
    #[arg(long, conflicts_with = "no_check")]
    pub check_scene: Option<String>,
    /// Samples per pixel of the reference render. Implies --check.
    #[arg(long, conflicts_with = "no_check", value_parser = clap::value_parser!(u32).range(2..=1_000_000))]
    pub check_spp: Option<u32>,
}

/// What a check will render: resolved before the conversion, so that a bad
/// `--check-scene` fails before any file is written.
pub struct Plan {
    label: String,
    scene: Scene,
    spp: u32,
}

/// The check `args` ask for, or `None` with `--no-check`.
pub fn plan(args: &CheckArgs) -> anyhow::Result<Option<Plan>> {
    if args.no_check {
        return Ok(None);
    }
    let full = args.check || args.check_scene.is_some() || args.check_spp.is_some();
    Ok(Some(if full {
        let spec = args.check_scene.as_deref().unwrap_or(FULL_SCENE);
        Plan {
            label: spec.to_string(),
            scene: Scene::from_name_or_file(spec)?,
            spp: args.check_spp.unwrap_or(FULL_SPP),
        }
    } else {
        let mut scene = Scene::preset(QUICK_SCENE).expect("the quick preset exists");
        (scene.camera.width, scene.camera.height) = QUICK_SIZE;
        Plan { label: format!("quick, {QUICK_SCENE}"), scene, spp: QUICK_SPP }
    }))
}

/// Run the check that `args` asks for on `lights` made from `probe`, print it on
/// stderr and write the picture and the EXR renders to `out_dir` as `<name>-check*`.
pub fn run(
    plan: Option<Plan>,
    probe: &Probe,
    lights: &[Light],
    domain: Domain,
    out_dir: &Path,
    name: &str,
) -> anyhow::Result<()> {
    let Some(Plan { label, scene, spp }) = plan else { return Ok(()) };
    let progress = Progress::new("check", scene.camera.height as u64, true);
    let mut notes = Vec::new();
    let reference =
        check::reference(probe, &scene, spp, SEED, check::default_cache_dir().as_deref(), &progress, &mut notes);
    let report = check::compare(probe, lights, &scene, reference, domain, &progress, notes);
    progress.finish();
    let written = write_pictures(&report, out_dir, &format!("{name}-check"))?;
    print_report(&label, &scene, &report, &written);
    Ok(())
}

/// Write `<stem>.png` (reference | lights | error) and the two EXR renders.
pub fn write_pictures(report: &CheckReport, out_dir: &Path, stem: &str) -> anyhow::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out_dir)
        .with_context(|| format!("cannot create output directory {}", out_dir.display()))?;
    let png = out_dir.join(format!("{stem}.png"));
    check::composite(report, None).write_png(&png).with_context(|| format!("cannot write {}", png.display()))?;
    let reference = out_dir.join(format!("{stem}-reference.exr"));
    report
        .reference
        .render
        .image
        .write_exr(&reference)
        .with_context(|| format!("cannot write {}", reference.display()))?;
    let lights = out_dir.join(format!("{stem}-lights.exr"));
    report.lights.image.write_exr(&lights).with_context(|| format!("cannot write {}", lights.display()))?;
    Ok(vec![png, reference, lights])
}

pub fn print_report(label: &str, scene: &Scene, r: &CheckReport, written: &[PathBuf]) {
    let pct = |v: f64| format!("{:.2}%", v * 100.0);
    let (e, irr, reference) = (&r.image, &r.irradiance, &r.reference);
    eprintln!(
        "check ({label}, {}x{}): lights vs reference: rel RMSE {} (reference noise {}), largest pixel error {} at ({}, {}) (noise there {})",
        scene.camera.width,
        scene.camera.height,
        pct(e.rel_rmse),
        pct(e.noise_rel_rmse),
        pct(e.max_rel),
        e.max_at.0,
        e.max_at.1,
        pct(e.noise_at_max),
    );
    eprintln!(
        "  lights render {:.3} s ({} shadow rays); reference {} spp, {:.3} s{}; irradiance on {} normals: rel RMS {}, largest {} ({:.1} ms)",
        r.lights.seconds,
        r.lights.shadow_rays,
        reference.spp,
        reference.render.seconds,
        if reference.cached { " (cached)" } else { "" },
        irr.normals,
        pct(irr.rel_rms),
        pct(irr.max_rel),
        irr.seconds * 1e3,
    );
    let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
    let scale =
        check::error_scale(&check::relative_errors(&r.lights.image, &reference.render.image, &reference.render.hit).0);
    eprintln!("  picture (reference | lights | error, scale 0-{}): {}", percent_label(scale), names.join(", "));
    for note in &r.notes {
        eprintln!("note: {note}");
    }
}
