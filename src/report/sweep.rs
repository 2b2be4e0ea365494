//! Running the sweep: one reference, then the lights estimator at every count for
//! every method and intensity rule, then the probe estimator at every sample count.

use super::{EstimatorKind, Point, ReferenceInfo, Report};
use crate::lights::{self, Intensity};
use crate::partition::{Domain, EnergyGrid, Method};
use crate::probe::Probe;
use crate::render::check::{self, image_error};
use crate::render::environment::EnvironmentLight;
use crate::render::estimate::SourcesAndMapEstimator;
use crate::render::{LightsEstimator, ProbeEstimator, Progress, Render, Scene, render};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// What to sweep.
#[derive(Clone, Debug)]
pub struct SweepConfig {
    pub counts: Vec<usize>,
    pub spp: Vec<u32>,
    pub methods: Vec<Method>,
    pub intensities: Vec<Intensity>,
    pub reference_spp: u32,
    /// The reference's seed: the check's, so that `convert --check` and the report share cached references.
    pub reference_seed: u64,
    /// The swept probe renders' seed. It must differ from the reference's: with the same
    /// seed the first samples of every pixel are the reference's own, and the error
    /// would come out too small.
    pub seed: u64,
    /// Timed runs per point, of which the median is reported...
    pub repeats: usize,
    /// ...when one run takes less than this; slower points are run once.
    pub repeat_below_seconds: f64,
    /// Also sweep the compact sources (default extraction) plus the residual map at every
    /// `spp`, and plus median-cut lights of the residual at every count.
    pub sources: bool,
}

impl Default for SweepConfig {
    fn default() -> Self {
        SweepConfig {
            counts: (0..=10).map(|k| 1 << k).collect(),
            spp: (0..=8).map(|k| 1 << k).collect(),
            methods: vec![Method::MedianCut, Method::Variance],
            intensities: vec![Intensity::Sum, Intensity::Moment],
            reference_spp: 4096,
            reference_seed: 0,
            seed: 1,
            repeats: 3,
            repeat_below_seconds: 0.5,
            sources: false,
        }
    }
}

impl SweepConfig {
    /// Number of sweep points (the progress bar's length).
    pub fn points(&self) -> usize {
        let (sampled, counted) = if self.sources { (2, 1) } else { (1, 0) };
        self.counts.len() * (self.methods.len() * self.intensities.len() + counted) + sampled * self.spp.len()
    }
}

/// The sweep was interrupted (Ctrl-C); nothing should be written.
#[derive(Debug, thiserror::Error)]
#[error("interrupted")]
pub struct Cancelled;

/// Run `f` once, and `repeats - 1` more times if it was quicker than `cheap`;
/// return the first result, the median time and the number of runs. The renders are
/// deterministic, so every run gives the same result and only the time varies.
fn timed<T>(repeats: usize, cheap: f64, mut f: impl FnMut() -> T) -> (T, f64, usize) {
    let t0 = Instant::now();
    let first = f();
    let mut times = vec![t0.elapsed().as_secs_f64()];
    if times[0] < cheap {
        for _ in 1..repeats.max(1) {
            let t = Instant::now();
            let _ = f();
            times.push(t.elapsed().as_secs_f64());
        }
    }
    times.sort_by(f64::total_cmp);
    let n = times.len();
    let median = if n % 2 == 1 { times[n / 2] } else { 0.5 * (times[n / 2 - 1] + times[n / 2]) };
    (first, median, n)
}

/// What a report is about: a probe lighting a scene, and the names to show them by.
#[derive(Clone, Copy, Debug)]
pub struct Subject<'a> {
    pub probe: &'a Probe,
    pub probe_name: &'a str,
    pub scene: &'a Scene,
    pub scene_name: &'a str,
}

/// Sweep `config` for the subject's scene under its probe, against a reference from `cache_dir`
/// (rendered and stored there if missing). `cancel` is polled between renders.
pub fn run_sweep(
    subject: Subject,
    config: &SweepConfig,
    cache_dir: Option<&Path>,
    progress: &Progress,
    cancel: &AtomicBool,
) -> Result<Report, Cancelled> {
    let Subject { probe, probe_name, scene, scene_name } = subject;
    let check_cancel = || if cancel.load(Ordering::Relaxed) { Err(Cancelled) } else { Ok(()) };
    let mut notes = Vec::new();
    let reference =
        check::reference(probe, scene, config.reference_spp, config.reference_seed, cache_dir, progress, &mut notes);
    check_cancel()?;
    let r = &reference.render;
    let error_of = |test: &Render| image_error(&test.image, &r.image, &r.noise, &r.hit);
    let noise_rel_rmse = error_of(r).noise_rel_rmse;
    let (repeats, cheap) = (config.repeats, config.repeat_below_seconds);
    progress.reset("sweep", config.points() as u64);
    let hidden = Progress::hidden();
    let mut points = Vec::with_capacity(config.points());

    for &method in &config.methods {
        // The energy grid (with the tables the method cuts with) is what every
        // conversion starts from; `convert` pays for it each time, so each
        // conversion's time includes it.
        let (grid, grid_seconds, _) = timed(repeats, cheap, || EnergyGrid::for_method(probe, Domain::Sphere, method));
        for &intensity in &config.intensities {
            for &n in &config.counts {
                check_cancel()?;
                progress.message(&format!("lights {} {} n={n}", method.name(), intensity.name()));
                let (conversion, convert_seconds, _) =
                    timed(repeats, cheap, || lights::convert_with(&grid, n, intensity, method));
                let estimator = LightsEstimator { lights: &conversion.lights };
                let (test, render_seconds, runs) = timed(repeats, cheap, || render(scene, probe, &estimator, &hidden));
                let timing = Timing { setup_seconds: grid_seconds + convert_seconds, render_seconds, runs };
                points.push(Point {
                    method: Some(method),
                    intensity: Some(intensity),
                    lights_asked: Some(n),
                    lights: Some(conversion.lights.len()),
                    ..measured(EstimatorKind::Lights, &error_of(&test), &test, timing)
                });
                progress.inc(1);
            }
        }
    }
    for &spp in &config.spp {
        check_cancel()?;
        progress.message(&format!("probe {spp} spp"));
        let (environment, setup_seconds, _) = timed(repeats, cheap, || EnvironmentLight::new(probe));
        let estimator = ProbeEstimator { environment, spp, seed: config.seed };
        let (test, render_seconds, runs) = timed(repeats, cheap, || render(scene, probe, &estimator, &hidden));
        let timing = Timing { setup_seconds, render_seconds, runs };
        points.push(Point { spp: Some(spp), ..measured(EstimatorKind::Probe, &error_of(&test), &test, timing) });
        progress.inc(1);
    }
    if config.sources {
        sweep_sources(subject, config, &error_of, progress, &check_cancel, &mut points, &mut notes)?;
    }
    if config.spp.iter().any(|&s| s.saturating_mul(4) > config.reference_spp) {
        notes.push(format!(
            "the reference has {} spp, less than 4x the largest swept spp: the probe's errors near it are mostly the reference's noise",
            config.reference_spp
        ));
    }
    let mut report = Report {
        probecut_version: env!("CARGO_PKG_VERSION"),
        probe: probe_name.to_string(),
        scene: scene_name.to_string(),
        width: scene.camera.width,
        height: scene.camera.height,
        reference: ReferenceInfo {
            spp: reference.spp,
            seed: config.reference_seed,
            seconds: r.seconds,
            cached: reference.cached,
            noise_rel_rmse,
        },
        seed: config.seed,
        repeats,
        threads: rayon::current_num_threads(),
        points,
        crossovers: Vec::new(),
        notes,
    };
    report.crossovers = super::crossover::crossovers(&report);
    Ok(report)
}

/// What a point cost.
struct Timing {
    setup_seconds: f64,
    render_seconds: f64,
    runs: usize,
}

/// A point's measurements, with no settings yet (the caller fills those in).
fn measured(estimator: EstimatorKind, e: &check::ImageError, test: &Render, t: Timing) -> Point {
    Point {
        estimator,
        method: None,
        intensity: None,
        lights_asked: None,
        lights: None,
        spp: None,
        rel_rmse: e.rel_rmse,
        max_rel: e.max_rel,
        setup_seconds: t.setup_seconds,
        render_seconds: t.render_seconds,
        seconds: t.setup_seconds + t.render_seconds,
        runs: t.runs,
        shadow_rays: test.shadow_rays,
    }
}

/// The two curves of compact sources (issue 11): the sources plus the residual map by
/// MIS at every `spp` (`sources-map`), and the sources plus `n - sources` median-cut
/// lights of the residual at every count `n` (`sources-lights`, as `convert --sun
/// --residual lights -n N` makes them with `convert::Options`' defaults for the cut).
/// The split is the setup of both, as the grid is the lights'; sources of visible size
/// are rendered as the check renders them ([`crate::convert::as_rendered`]).
fn sweep_sources(
    subject: Subject,
    config: &SweepConfig,
    error_of: &dyn Fn(&Render) -> check::ImageError,
    progress: &Progress,
    check_cancel: &dyn Fn() -> Result<(), Cancelled>,
    points: &mut Vec<Point>,
    notes: &mut Vec<String>,
) -> Result<(), Cancelled> {
    use crate::convert::{Options, Residual, SourcesOptions, as_rendered};
    let Subject { probe, scene, .. } = subject;
    let (repeats, cheap) = (config.repeats, config.repeat_below_seconds);
    let hidden = Progress::hidden();
    let find = SourcesOptions::default();
    // The default extraction cannot fail: only a restore can.
    let (split, split_seconds, _) = timed(repeats, cheap, || find.split(probe).expect("no restore asked"));
    let x = &split.extraction;
    let sources = split.source_lights(Intensity::Sum);
    let rendered = as_rendered(&sources, 1);
    notes.push(format!(
        "sources-map, sources-lights: {} compact source(s) at the default threshold, each of visible size rendered as a disc of {} lights",
        sources.len(),
        crate::convert::RENDERED_DISC_LIGHTS
    ));
    for &spp in &config.spp {
        check_cancel()?;
        progress.message(&format!("sources + residual {spp} spp"));
        let (environment, map_seconds, _) = timed(repeats, cheap, || EnvironmentLight::new(&x.residual));
        let estimator = SourcesAndMapEstimator {
            sources: LightsEstimator { lights: &rendered },
            residual: ProbeEstimator { environment, spp, seed: config.seed },
        };
        let (test, render_seconds, runs) = timed(repeats, cheap, || render(scene, probe, &estimator, &hidden));
        let timing = Timing { setup_seconds: split_seconds + map_seconds, render_seconds, runs };
        let point = measured(EstimatorKind::SourcesMap, &error_of(&test), &test, timing);
        points.push(Point { spp: Some(spp), lights: Some(sources.len()), ..point });
        progress.inc(1);
    }
    let with = SourcesOptions { residual: Residual::Lights, ..find };
    for &n in &config.counts {
        check_cancel()?;
        progress.message(&format!("sources + residual lights n={n}"));
        let options = Options { lights: n, sources: Some(with.clone()), ..Options::default() };
        // Residual lights always exist, so the split always converts.
        let (conversion, convert_seconds, _) =
            timed(repeats, cheap, || options.run_split(&split).expect("the residual holds light").conversion);
        let lights = as_rendered(&conversion.lights, 1);
        let estimator = LightsEstimator { lights: &lights };
        let (test, render_seconds, runs) = timed(repeats, cheap, || render(scene, probe, &estimator, &hidden));
        let timing = Timing { setup_seconds: split_seconds + convert_seconds, render_seconds, runs };
        points.push(Point {
            method: Some(options.method),
            lights_asked: Some(n),
            lights: Some(conversion.lights.len()),
            ..measured(EstimatorKind::SourcesLights, &error_of(&test), &test, timing)
        });
        progress.inc(1);
    }
    Ok(())
}
