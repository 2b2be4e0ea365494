//! The rendering check of a conversion, as `convert` runs it (and `render --compare`).

use anyhow::Context;
use probecut::lights::Light;
use probecut::output::Staged;
use probecut::partition::Domain;
use probecut::probe::Probe;
use probecut::render::check::{self, CheckReport};
use probecut::render::converge::{self, Budget};
use probecut::render::image::percent_label;
use probecut::render::{Progress, Scene};
use std::path::Path;

/// The quick check: small enough to run on every conversion. Its reference starts at
/// 64 spp, enough to measure its noise and the lights' error, and gains samples until
/// its noise is under a third of the error (`render::converge`), within `QUICK_BUDGET`.
const QUICK_SCENE: &str = "sphere-on-plane";
const QUICK_SIZE: (usize, usize) = (64, 48);
const QUICK_BUDGET: Budget = Budget { first_spp: 64, max_spp: 8192, seconds: 1.0 };
/// The full check (`--check`); `--check-spp` fixes its samples instead.
const FULL_SCENE: &str = "three-spheres";
const FULL_BUDGET: Budget = Budget { first_spp: 128, max_spp: 16384, seconds: 30.0 };
pub const SEED: u64 = 0;

#[derive(clap::Args, Debug, Clone, Default)]
pub struct CheckArgs {
    /// Run the full check (three-spheres, reference from 128 spp up until its noise is under a third of the error) instead of the quick one.
    #[arg(long, conflicts_with = "no_check")]
    pub check: bool,
    /// Do not check the lights by rendering.
    #[arg(long)]
    pub no_check: bool,
    /// Scene of the check: a preset (sphere, sphere-on-plane, three-spheres) or a JSON file. Implies --check.
    #[arg(long, conflicts_with = "no_check")]
    pub check_scene: Option<String>,
    /// Directory for the check's pictures. Default: beside the --pbrt or --json file
    /// named, else the output directory.
    #[arg(long, value_name = "DIR", conflicts_with = "no_check")]
    pub check_dir: Option<std::path::PathBuf>,
    /// Samples per pixel of the reference render, fixed (by default samples are added until the reference's noise is under a third of the error), rounded up to a power of two or three times one. Implies --check.
    #[arg(long, conflicts_with = "no_check", value_parser = clap::value_parser!(u32).range(2..=1_000_000))]
    pub check_spp: Option<u32>,
}

/// What a check will render: resolved before the conversion, so that a bad
/// `--check-scene` fails before any file is written.
#[derive(Clone)]
pub struct Plan {
    label: String,
    scene: Scene,
    samples: Samples,
}

/// How many samples the check's reference takes.
#[derive(Clone, Copy)]
enum Samples {
    /// This many (`--check-spp`).
    Fixed(u32),
    /// Added until the noise is under a third of the error, within the budget.
    Converge(Budget),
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
            samples: args.check_spp.map_or(Samples::Converge(FULL_BUDGET), Samples::Fixed),
        }
    } else {
        let mut scene = Scene::preset(QUICK_SCENE).expect("the quick preset exists");
        (scene.camera.width, scene.camera.height) = QUICK_SIZE;
        Plan { label: format!("quick, {QUICK_SCENE}"), scene, samples: Samples::Converge(QUICK_BUDGET) }
    }))
}

/// A check that was run, ready to be staged and printed.
pub struct Checked {
    label: String,
    scene: Scene,
    pub report: CheckReport,
}

/// Run the check `plan` describes on `lights` made from `probe` (nothing with `--no-check`).
/// `show_progress`: a bar on stderr if the check takes long (not in batch runs).
/// With `residual` (`--sun` with the residual as a map), `lights` are the compact
/// sources and the residual sky is rendered beside them by MIS at the reference's
/// samples and cached like it (at a quarter of them its noise in the glossy preset's
/// dark pixels, 26-33% there, was what the largest pixel error measured: docs/sky.md);
/// unless `--check-spp` fixes the count, both gain samples until their noise together
/// is under a third of the error.
pub fn run(
    plan: Option<Plan>,
    probe: &Probe,
    lights: &[Light],
    residual: Option<&Probe>,
    domain: Domain,
    show_progress: bool,
) -> Option<Checked> {
    let Plan { label, scene, samples } = plan?;
    let progress = Progress::new("check", scene.camera.height as u64, show_progress);
    let mut notes = Vec::new();
    let cache = check::default_cache_dir();
    let cache = cache.as_deref();
    let report = match (residual, samples) {
        (Some(sky), Samples::Converge(budget)) => {
            // The sources first; the reference and the residual's render then gain
            // samples together until their noise can judge the sources plus sky.
            let sources = check::render_lights(probe, lights, &scene, &progress);
            let seeds = (SEED, check::RESIDUAL_SEED);
            let (reference, residual) = converge::converged_with_residual(
                probe, sky, &sources, &scene, seeds, budget, cache, &progress, &mut notes,
            );
            check::compare_sources_and_sky(probe, lights, sources, sky, reference, residual, domain, notes)
        }
        (Some(sky), Samples::Fixed(spp)) => {
            let reference = check::reference(probe, &scene, spp, SEED, cache, &progress, &mut notes);
            check::compare_with_residual(probe, lights, sky, &scene, reference, domain, cache, &progress, notes)
        }
        (None, Samples::Converge(budget)) => {
            // The lights first: the reference's samples are spent until it can judge them.
            let lit = check::render_lights(probe, lights, &scene, &progress);
            let reference =
                converge::converged_reference(probe, &scene, SEED, &lit.image, budget, cache, &progress, &mut notes);
            check::compare_rendered(probe, lights, lit, reference, domain, notes)
        }
        (None, Samples::Fixed(spp)) => {
            let reference = check::reference(probe, &scene, spp, SEED, cache, &progress, &mut notes);
            check::compare(probe, lights, &scene, reference, domain, &progress, notes)
        }
    };
    progress.finish();
    Some(Checked { label, scene, report })
}

impl Checked {
    pub fn lines(&self, written: &[String]) -> Vec<String> {
        report_lines(&self.label, &self.scene, &self.report, written)
    }
}

/// Stage `<stem>.png` (reference | lights | error) and the two EXR renders in `dir`.
pub fn stage_pictures(report: &CheckReport, dir: &Path, stem: &str) -> anyhow::Result<Vec<(Staged, String)>> {
    let png = dir.join(format!("{stem}.png"));
    let reference = dir.join(format!("{stem}-reference.exr"));
    let lights = dir.join(format!("{stem}-lights.exr"));
    let (shown, cannot) = (super::shown, |p: &Path| format!("cannot write {}", p.display()));
    Ok(vec![
        (check::composite(report, None).stage_png(&png).with_context(|| cannot(&png))?, shown(&png)),
        (report.reference.render.image.stage_exr(&reference).with_context(|| cannot(&reference))?, shown(&reference)),
        (report.lights.image.stage_exr(&lights).with_context(|| cannot(&lights))?, shown(&lights)),
    ])
}

/// [`stage_pictures`], put in place at once (for `render --compare`).
pub fn write_pictures(report: &CheckReport, dir: &Path, stem: &str) -> anyhow::Result<Vec<String>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create output directory {}", dir.display()))?;
    let staged = stage_pictures(report, dir, stem)?;
    let names = staged.iter().map(|(_, n)| n.clone()).collect();
    super::commit(staged.into_iter().map(|(s, _)| s).collect())?;
    Ok(names)
}

pub fn print_report(label: &str, scene: &Scene, r: &CheckReport, written: &[String]) {
    for line in report_lines(label, scene, r, written) {
        eprintln!("{line}");
    }
}

/// The check's report as lines for stderr.
pub fn report_lines(label: &str, scene: &Scene, r: &CheckReport, written: &[String]) -> Vec<String> {
    let pct = |v: f64| format!("{:.2}%", v * 100.0);
    let (e, irr, reference) = (&r.image, &r.irradiance, &r.reference);
    // The reference's own noise adds to the error measured against it (in quadrature,
    // for independent noise): take it out to estimate the error against a converged one.
    let denoised = e.denoised();
    let mut lines = vec![
        format!(
            "check ({label}, {}x{}): lights vs reference: rel RMSE {} (reference noise {}; {} with that noise taken out), largest pixel error {} at ({}, {}) (noise there {})",
            scene.camera.width,
            scene.camera.height,
            pct(e.rel_rmse),
            pct(e.noise_rel_rmse),
            pct(denoised),
            pct(e.max_rel),
            e.max_at.0,
            e.max_at.1,
            pct(e.noise_at_max),
        ),
        format!(
            "  lights render {:.3} s ({} shadow rays); reference {} spp{}, {:.3} s{}; irradiance on {} normals: rel RMS {}, largest {} ({:.1} ms)",
            r.lights.seconds,
            r.lights.shadow_rays,
            reference.spp,
            reference.stopped.map_or(String::new(), |s| format!(" ({})", s.describe())),
            reference.render.seconds,
            match &reference.cache {
                Some(dir) if reference.cached => format!(" (from the cache in {})", dir.display()),
                Some(dir) => format!(" (now cached in {})", dir.display()),
                None => String::new(),
            },
            irr.normals,
            pct(irr.rel_rms),
            pct(irr.max_rel),
            irr.seconds * 1e3,
        ),
    ];
    let scale =
        check::error_scale(&check::relative_errors(&r.lights.image, &reference.render.image, &reference.render.hit).0);
    lines.push(format!(
        "  picture (reference | lights | error, scale 0-{}): {}",
        percent_label(scale),
        written.join(", ")
    ));
    lines.extend(r.notes.iter().map(|note| format!("note: {note}")));
    lines
}
