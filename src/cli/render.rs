//! `probecut render`: render a scene under the probe or under its lights.

use super::check::{SEED, print_report, write_pictures};
use super::{lit_grid, load};
use anyhow::{Context, bail};
use clap::ValueEnum;
use probecut::convert::Loaded;
use probecut::fit;
use probecut::partition::Domain;
use probecut::render::check::{self, default_cache_dir};
use probecut::render::environment::EnvironmentLight;
use probecut::render::{LightsEstimator, ProbeEstimator, Progress, Scene, render};
use std::path::PathBuf;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum EstimatorArg {
    /// Sum over the N lights `convert` makes by default (variance + horizon + Lloyd), one shadow ray each (deterministic).
    Lights,
    /// The full probe: map and BSDF sampling combined by MIS.
    Probe,
}

#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// The probe: OpenEXR, Radiance .hdr or PFM.
    pub probe: PathBuf,
    #[arg(long, value_enum, default_value_t = EstimatorArg::Probe)]
    pub estimator: EstimatorArg,
    /// Number of lights (lights estimator).
    #[arg(short = 'n', long = "lights", default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub n: u32,
    #[arg(long, value_enum, default_value_t)]
    pub intensity: probecut::lights::Intensity,
    /// Samples per pixel (probe estimator; each is one light and one BSDF sample).
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub spp: u32,
    /// Seed of the probe estimator's random streams.
    #[arg(long, default_value_t = SEED)]
    pub seed: u64,
    /// Scene: a preset (sphere, sphere-on-plane, three-spheres) or a JSON file (docs/scenes.md).
    #[arg(long, visible_alias = "preset", default_value = "sphere-on-plane")]
    pub scene: String,
    /// Override the scene's image width (the height follows the aspect unless given).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=16384))]
    pub width: Option<u32>,
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=16384))]
    pub height: Option<u32>,
    /// Output image, .png (sRGB) or .exr (linear). Default: probecut-out/<probe>-<scene>-<estimator>.png
    #[arg(short = 'o', long)]
    pub out: Option<PathBuf>,
    /// Exposure in stops for PNG output (default: mean of the geometry to mid grey).
    #[arg(long, allow_hyphen_values = true)]
    pub exposure: Option<f64>,
    /// With --estimator lights: also render the probe reference and print the check.
    #[arg(long)]
    pub compare: bool,
    #[arg(long, value_enum, default_value_t)]
    pub layout: probecut::probe::read::LayoutChoice,
    /// Replace NaN, Inf and negative pixel values with 0 instead of refusing the probe.
    #[arg(long)]
    pub sanitize: bool,
    #[command(flatten)]
    pub read: super::ReadArgs,
}

pub fn run(args: RenderArgs) -> anyhow::Result<()> {
    if args.compare && args.estimator != EstimatorArg::Lights {
        bail!("--compare needs --estimator lights");
    }
    let Loaded { probe, notes, .. } = load(&args.probe, args.layout, args.sanitize, args.read)?;
    for note in &notes {
        eprintln!("note: {note}");
    }
    let (mut scene, scene_name) = Scene::from_name_or_file_named(&args.scene)?;
    resize(&mut scene, args.width, args.height);
    let stem = args.probe.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "probe".into());
    let estimator_name = match args.estimator {
        EstimatorArg::Lights => format!("lights{}", args.n),
        EstimatorArg::Probe => format!("probe{}", args.spp),
    };
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("probecut-out").join(format!("{stem}-{}-{estimator_name}.png", &scene_name)));
    let ext = out.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    if !matches!(ext.as_deref(), Some("png" | "exr")) {
        bail!("--out {}: the output must end in .png or .exr", out.display());
    }
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let (w, h) = (scene.camera.width, scene.camera.height);
    let progress = Progress::new("render", h as u64, true);
    let mut lights_for_compare = None;
    let result = match args.estimator {
        EstimatorArg::Lights => {
            let grid = lit_grid(&probe, Domain::Sphere, fit::Options::DEFAULT.method, &args.probe)?;
            let conversion = fit::convert(&grid, args.n as usize, args.intensity, &fit::Options::DEFAULT);
            let r = render(&scene, &probe, &LightsEstimator { lights: &conversion.lights }, &progress);
            progress.finish();
            eprintln!(
                "lights estimator: {} lights, {w}x{h}, {} shadow rays in {:.3} s ({:.1} M rays/s)",
                conversion.lights.len(),
                r.shadow_rays,
                r.seconds,
                r.shadow_rays as f64 / r.seconds / 1e6
            );
            lights_for_compare = Some(conversion.lights);
            r
        }
        EstimatorArg::Probe => {
            let estimator =
                ProbeEstimator { environment: EnvironmentLight::new(&probe), spp: args.spp, seed: args.seed };
            let r = render(&scene, &probe, &estimator, &progress);
            progress.finish();
            let hits = r.hit.iter().filter(|&&h| h).count() as f64;
            eprintln!(
                "probe estimator: {w}x{h}, {} spp, {:.0} samples in {:.3} s ({:.2} M samples/s, {:.1} M shadow rays/s)",
                args.spp,
                hits * args.spp as f64,
                r.seconds,
                hits * args.spp as f64 / r.seconds / 1e6,
                r.shadow_rays as f64 / r.seconds / 1e6
            );
            r
        }
    };
    if ext.as_deref() == Some("exr") {
        result.image.write_exr(&out).with_context(|| format!("cannot write {}", out.display()))?;
    } else {
        let exposure = args.exposure.unwrap_or_else(|| result.image.auto_exposure(Some(&result.hit)));
        result.image.to_picture(exposure).write_png(&out).with_context(|| format!("cannot write {}", out.display()))?;
    }
    eprintln!("wrote {}", out.display());

    if args.compare {
        let lights = lights_for_compare.expect("--compare was checked to come with --estimator lights");
        let progress = Progress::new("reference", h as u64, true);
        let report = check::check(
            &probe,
            &lights,
            &scene,
            args.spp.max(2),
            args.seed,
            default_cache_dir().as_deref(),
            &progress,
        );
        progress.finish();
        let dir = out.parent().filter(|d| !d.as_os_str().is_empty()).map(PathBuf::from).unwrap_or_else(|| ".".into());
        let stem = out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        let written = write_pictures(&report, &dir, &format!("{stem}-check"))?;
        print_report(&scene_name, &scene, &report, &written);
    }
    Ok(())
}

/// Apply --width/--height; one alone keeps the scene's aspect ratio.
pub(super) fn resize(scene: &mut Scene, width: Option<u32>, height: Option<u32>) {
    let c = &mut scene.camera;
    let aspect = c.width as f64 / c.height as f64;
    match (width, height) {
        (Some(w), Some(h)) => (c.width, c.height) = (w as usize, h as usize),
        (Some(w), None) => (c.width, c.height) = (w as usize, ((w as f64 / aspect).round() as usize).max(1)),
        (None, Some(h)) => (c.width, c.height) = (((h as f64 * aspect).round() as usize).max(1), h as usize),
        (None, None) => {}
    }
}
