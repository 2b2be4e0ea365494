//! `probecut report`: error against run time for the lights and the probe estimator.

use super::check::SEED;
use super::{lit_grid, load};
use anyhow::{Context, bail};
use probecut::convert::Loaded;
use probecut::output;
use probecut::render::check::default_cache_dir;
use probecut::render::{Progress, Scene};
use probecut::report::export::{self, Table};
use probecut::report::{self, SweepConfig, plot};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct ReportArgs {
    /// The probe: OpenEXR, Radiance .hdr or PFM.
    pub probe: PathBuf,
    /// Scene: a preset (sphere, sphere-on-plane, three-spheres) or a JSON file.
    #[arg(long, default_value = "sphere-on-plane")]
    pub scene: String,
    /// Override the scene's image width (the height follows the aspect unless given).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=16384))]
    pub width: Option<u32>,
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=16384))]
    pub height: Option<u32>,
    /// Light counts of the lights estimator.
    #[arg(long, value_delimiter = ',', default_value = "1,2,4,8,16,32,64,128,256,512,1024",
          value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub counts: Vec<u32>,
    /// Samples per pixel of the probe estimator.
    #[arg(long, value_delimiter = ',', default_value = "1,2,4,8,16,32,64,128,256",
          value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub spp: Vec<u32>,
    /// Samples per pixel of the reference (cached on disk; at least 4x the largest --spp).
    /// Default: 16x the largest --spp, between 1024 and 4096.
    #[arg(long, value_parser = clap::value_parser!(u32).range(2..=10_000_000))]
    pub reference_spp: Option<u32>,
    /// Intensity rules of the lights to sweep. Default: every rule.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub intensity: Vec<probecut::lights::Intensity>,
    /// Partitioning methods to sweep. Default: every method.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub method: Vec<probecut::partition::Method>,
    /// Timed runs per point (median) for renders quicker than half a second.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub repeats: u32,
    /// Seed of the swept probe renders (the reference's is the check's own).
    #[arg(long, default_value_t = SEED + 1)]
    pub seed: u64,
    /// Directory for <probe>-<scene>.{csv,json,md,svg,png}.
    #[arg(long, default_value = "probecut-out")]
    pub out_dir: PathBuf,
    #[arg(long, value_enum, default_value_t)]
    pub layout: probecut::probe::read::LayoutChoice,
    /// Replace NaN, Inf and negative pixel values with 0 instead of refusing the probe.
    #[arg(long)]
    pub sanitize: bool,
    /// Also sweep the compact sources (summed exactly) plus the residual sky map (by MIS)
    /// at every --spp: a third curve.
    #[arg(long)]
    pub sun: bool,
    #[command(flatten)]
    pub read: super::ReadArgs,
}

fn stem_of(path: &std::path::Path) -> String {
    path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "probe".into())
}

pub fn run(args: ReportArgs) -> anyhow::Result<()> {
    // Ctrl-C stops the sweep between renders and nothing is written; a second one
    // stops at once (temporary files are removed then too: see cli::interrupts).
    let cancel = super::interrupts::cooperate();

    let Loaded { probe, notes, .. } = load(&args.probe, args.layout, args.sanitize, args.read)?;
    for note in &notes {
        eprintln!("note: {note}");
    }
    // The sweep makes its own grid; refuse a black probe here, in one line.
    lit_grid(&probe, probecut::partition::Domain::Sphere, probecut::partition::Method::Variance, &args.probe)?;
    let (mut scene, scene_name) = Scene::from_name_or_file_named(&args.scene)?;
    super::render::resize(&mut scene, args.width, args.height);
    let probe_name = stem_of(&args.probe);

    let sorted = |v: &[u32]| {
        let mut v = v.to_vec();
        v.sort_unstable();
        v.dedup();
        v
    };
    let config = SweepConfig {
        counts: sorted(&args.counts).into_iter().map(|n| n as usize).collect(),
        spp: sorted(&args.spp),
        methods: dedup(or_all(&args.method).iter().copied()),
        intensities: dedup(or_all(&args.intensity).iter().copied()),
        reference_spp: args
            .reference_spp
            .unwrap_or_else(|| args.spp.iter().max().map_or(1024, |&m| m.saturating_mul(16).clamp(1024, 4096))),
        reference_seed: SEED,
        seed: args.seed,
        repeats: args.repeats as usize,
        sources: args.sun,
        ..SweepConfig::default()
    };
    if args.seed == SEED {
        bail!("--seed {SEED} is the reference's seed: the swept renders would share its samples");
    }
    std::fs::create_dir_all(&args.out_dir)
        .with_context(|| format!("cannot create output directory {}", args.out_dir.display()))?;

    let progress = Progress::new("report", scene.camera.height as u64, true);
    let sweep = report::run_sweep(
        report::Subject { probe: &probe, probe_name: &probe_name, scene: &scene, scene_name: &scene_name },
        &config,
        default_cache_dir().as_deref(),
        &progress,
        cancel,
    );
    progress.finish();
    let Ok(report) = sweep else { return Err(super::interrupts::Stopped("no report written").into()) };

    print!("{}", export::to_string(&Table, &report));
    let stem = format!("{probe_name}-{scene_name}");
    // Every file staged first, then all put in place: a failure writes none of them.
    let mut staged = Vec::new();
    for format in export::FILE_FORMATS {
        let path = args.out_dir.join(format!("{stem}.{}", format.extension()));
        let s =
            output::stage_as(*format, &report, &path).with_context(|| format!("cannot write {}", path.display()))?;
        staged.push((s, path));
    }
    staged.extend(plot::stage(&report, &args.out_dir, &stem).context("cannot write the plot")?);
    let mut names = Vec::new();
    for (s, path) in staged {
        s.commit().with_context(|| format!("cannot write {}", path.display()))?;
        names.push(path.display().to_string());
    }
    eprintln!("wrote {}", names.join(", "));
    Ok(())
}

/// The values given, or every value of the enum when none was.
fn or_all<T: clap::ValueEnum + Clone>(given: &[T]) -> Vec<T> {
    if given.is_empty() { T::value_variants().to_vec() } else { given.to_vec() }
}

fn dedup<T: PartialEq>(items: impl Iterator<Item = T>) -> Vec<T> {
    let mut out = Vec::new();
    for i in items {
        if !out.contains(&i) {
            out.push(i);
        }
    }
    out
}
