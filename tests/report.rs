//! The report (issue 6): the sweep's structure, its reproducibility, the exports
//! agreeing with each other, the plot files, the crossover, and the command line
//! (including Ctrl-C). Tiny images and few samples so that the suite stays quick.

mod common;

use probecut::lights::Intensity;
use probecut::partition::Method;
use probecut::probe::{Layout, Probe};
use probecut::render::{Progress, Scene};
use probecut::report::export::{self, Csv, Json, Markdown, Table};
use probecut::report::{
    CrossoverKind, EstimatorKind, Point, Report, Subject, SweepConfig, crossover::crossover, plot, run_sweep,
};
use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;

/// A dim sky with a sun and a smaller lamp: enough structure for the counts to matter.
fn small_probe() -> Probe {
    probecut::synthetic::sky_with_suns(Layout::LatLong, 64, 32, 0.5, &[(40, 12, 400.0), (12, 6, 60.0)])
}

fn small_scene() -> Scene {
    let mut scene = Scene::preset("sphere-on-plane").unwrap();
    (scene.camera.width, scene.camera.height) = (24, 18);
    scene
}

fn small_config() -> SweepConfig {
    SweepConfig {
        counts: vec![1, 2, 4, 8, 16],
        spp: vec![1, 2, 4, 8],
        reference_spp: 64,
        repeats: 1,
        ..SweepConfig::default()
    }
}

fn sweep(probe: &Probe, scene: &Scene, config: &SweepConfig) -> Report {
    let subject = Subject { probe, probe_name: "small", scene, scene_name: "sphere-on-plane" };
    run_sweep(subject, config, None, &Progress::hidden(), &AtomicBool::new(false)).expect("not cancelled")
}

#[test]
fn every_sweep_point_is_there_with_its_error_time_and_settings() {
    let (probe, scene, config) = (small_probe(), small_scene(), small_config());
    let report = sweep(&probe, &scene, &config);
    assert_eq!(report.points.len(), config.points());
    assert_eq!(report.points.len(), 5 * 2 * 2 + 4);
    for method in [Method::MedianCut, Method::Variance] {
        for intensity in [Intensity::Sum, Intensity::Moment] {
            for &n in &config.counts {
                let p = report
                    .points
                    .iter()
                    .find(|p| p.method == Some(method) && p.intensity == Some(intensity) && p.lights_asked == Some(n))
                    .unwrap_or_else(|| panic!("missing {method:?} {intensity:?} n={n}"));
                assert_eq!(p.estimator, EstimatorKind::Lights);
                assert_eq!(p.spp, None);
                assert!(p.lights.is_some_and(|made| made >= 1 && made <= n));
            }
        }
    }
    for &spp in &config.spp {
        let p = report.points.iter().find(|p| p.spp == Some(spp)).unwrap_or_else(|| panic!("missing {spp} spp"));
        assert_eq!((p.estimator, p.method, p.intensity, p.lights_asked), (EstimatorKind::Probe, None, None, None));
    }
    for p in &report.points {
        assert!(p.rel_rmse.is_finite() && p.rel_rmse > 0.0, "{p:?}");
        // The largest pixel error bounds the RMS one (up to the 1% floor of the denominators).
        assert!(p.max_rel.is_finite() && p.max_rel * 1.0001 >= p.rel_rmse, "{p:?}");
        assert!(p.render_seconds > 0.0 && p.setup_seconds > 0.0, "{p:?}");
        assert!((p.seconds - (p.setup_seconds + p.render_seconds)).abs() < 1e-12, "{p:?}");
        assert_eq!(p.runs, 1);
    }
    assert_eq!(report.reference.spp, 64);
    assert!(report.reference.noise_rel_rmse > 0.0 && report.reference.noise_rel_rmse < 0.2);
    assert_ne!(report.seed, report.reference.seed, "the swept renders must not share the reference's samples");
    assert_eq!(report.crossovers.len(), 4, "one per lights curve");
    // On a diffuse scene more lights and more samples both bring the error down
    // over the sweep as a whole.
    for (name, points) in report.curves() {
        let (first, last) = (points[0], points[points.len() - 1]);
        assert!(last.rel_rmse < first.rel_rmse, "{name}: {} -> {}", first.rel_rmse, last.rel_rmse);
    }
}

/// The parts of a point that must not change from run to run (everything but times).
fn errors(report: &Report) -> Vec<(String, u64, Option<usize>, u64, u64, u64)> {
    report
        .points
        .iter()
        .map(|p| (p.curve(), p.parameter(), p.lights, p.rel_rmse.to_bits(), p.max_rel.to_bits(), p.shadow_rays))
        .collect()
}

#[test]
fn the_sweep_is_reproducible_apart_from_its_times() {
    let (probe, scene, config) = (small_probe(), small_scene(), small_config());
    let (a, b) = (sweep(&probe, &scene, &config), sweep(&probe, &scene, &config));
    assert_eq!(errors(&a), errors(&b));
    assert_eq!(a.reference.noise_rel_rmse.to_bits(), b.reference.noise_rel_rmse.to_bits());
    // A cached reference gives the same errors as a freshly rendered one.
    let cache = tempfile::tempdir().unwrap();
    let subject = Subject { probe: &probe, probe_name: "small", scene: &scene, scene_name: "sphere-on-plane" };
    let hidden = Progress::hidden();
    let cancel = AtomicBool::new(false);
    let first = run_sweep(subject, &config, Some(cache.path()), &hidden, &cancel).unwrap();
    let cached = run_sweep(subject, &config, Some(cache.path()), &hidden, &cancel).unwrap();
    assert!(!first.reference.cached && cached.reference.cached);
    assert_eq!(errors(&first), errors(&a));
    assert_eq!(errors(&cached), errors(&a));
}

#[test]
fn a_cancelled_sweep_returns_nothing() {
    let (probe, scene, config) = (small_probe(), small_scene(), small_config());
    let subject = Subject { probe: &probe, probe_name: "small", scene: &scene, scene_name: "sphere-on-plane" };
    assert!(run_sweep(subject, &config, None, &Progress::hidden(), &AtomicBool::new(true)).is_err());
}

/// Split a CSV line on commas (the test data has no quoted fields).
fn csv_table(text: &str) -> Vec<BTreeMap<String, String>> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            assert_eq!(cells.len(), header.len(), "{l}");
            header.iter().zip(cells).map(|(h, c)| (h.to_string(), c.to_string())).collect()
        })
        .collect()
}

#[test]
fn csv_and_json_hold_every_point_and_agree() {
    let report = sweep(&small_probe(), &small_scene(), &small_config());
    let csv = csv_table(&export::to_string(&Csv, &report));
    let json: serde_json::Value = serde_json::from_str(&export::to_string(&Json, &report)).unwrap();
    let points = json["points"].as_array().unwrap();
    assert_eq!(csv.len(), report.points.len());
    assert_eq!(points.len(), report.points.len());
    let num = |v: &serde_json::Value| v.as_f64().unwrap();
    let opt = |v: &serde_json::Value| match v {
        serde_json::Value::Null => String::new(),
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    };
    for ((row, j), p) in csv.iter().zip(points).zip(&report.points) {
        // Numbers agree to the last bit or so (serde_json's default float parser may be
        // one ulp off; the CSV holds the shortest exact form).
        for key in ["rel_rmse", "max_rel", "setup_seconds", "render_seconds", "seconds"] {
            let (from_csv, from_json): (f64, f64) = (row[key].parse().unwrap(), num(&j[key]));
            assert!((from_csv - from_json).abs() <= 1e-14 * from_csv.abs(), "{key}: {from_csv} {from_json}");
        }
        assert_eq!(row["rel_rmse"].parse::<f64>().unwrap(), p.rel_rmse);
        for key in ["estimator", "method", "intensity", "lights_asked", "lights", "spp", "runs", "shadow_rays"] {
            assert_eq!(row[key], opt(&j[key]), "{key}");
        }
        assert_eq!(row["curve"], p.curve());
        let noise: f64 = row["noise_rel_rmse"].parse().unwrap();
        assert!((noise - num(&json["reference"]["noise_rel_rmse"])).abs() <= 1e-14 * noise);
        assert_eq!(row["reference_spp"], json["reference"]["spp"].to_string());
        assert_eq!(row["width"], "24");
        assert_eq!(row["probe"], "small");
    }
    assert_eq!(json["crossovers"].as_array().unwrap().len(), 4);
    // The table and the Markdown have one row per point too.
    let table = export::to_string(&Table, &report);
    let markdown = export::to_string(&Markdown, &report);
    assert_eq!(table.lines().filter(|l| l.starts_with("lights ") || l.starts_with("probe ")).count(), 24);
    assert_eq!(markdown.lines().filter(|l| l.starts_with("| lights ") || l.starts_with("| probe ")).count(), 24);
    assert!(table.contains("noise floor"));
}

#[test]
fn the_plot_files_are_written_and_show_the_curves() {
    let report = sweep(&small_probe(), &small_scene(), &small_config());
    let dir = tempfile::tempdir().unwrap();
    let staged = plot::stage(&report, dir.path(), "small").unwrap();
    assert_eq!(staged.len(), 2);
    assert!(!dir.path().join("small.png").exists(), "nothing in place before the commit");
    for (s, _) in staged {
        s.commit().unwrap();
    }
    let png = image::open(dir.path().join("small.png")).expect("the PNG decodes").to_rgb8();
    assert_eq!((png.width(), png.height()), plot::SIZE);
    // Not blank: the curves' colours are there.
    let blue = png.pixels().filter(|p| p.0 == [31, 110, 200]).count();
    let orange = png.pixels().filter(|p| p.0 == [230, 120, 0]).count();
    assert!(blue > 200 && orange > 200, "blue {blue}, orange {orange}");
    let svg = std::fs::read_to_string(dir.path().join("small.svg")).unwrap();
    assert!(svg.starts_with("<svg"));
    for (name, _) in report.curves().iter().filter(|(n, _)| n.starts_with("lights")) {
        // plotters writes each text element's content on a line of its own.
        assert!(svg.lines().any(|l| l.trim() == name), "legend for {name}");
    }
    assert!(svg.contains("probe: map + BSDF sampling"));
    assert!(svg.contains("reference noise floor"));
    assert!(svg.matches("<polyline").count() >= report.curves().len());
    assert!(svg.matches("<circle").count() >= report.points.len());
    // Nothing else is left in the directory (no temporary files).
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
}

fn point(estimator: EstimatorKind, parameter: usize, seconds: f64, rel_rmse: f64) -> Point {
    let lights = estimator == EstimatorKind::Lights;
    Point {
        estimator,
        method: lights.then_some(Method::MedianCut),
        intensity: lights.then_some(Intensity::Sum),
        lights_asked: lights.then_some(parameter),
        lights: lights.then_some(parameter),
        spp: (!lights).then_some(parameter as u32),
        rel_rmse,
        max_rel: rel_rmse,
        setup_seconds: 0.0,
        render_seconds: seconds,
        seconds,
        runs: 1,
        shadow_rays: 0,
    }
}

#[test]
fn the_crossover_is_where_sampling_overtakes_the_lights_bias() {
    use EstimatorKind::{Lights, Probe};
    // Lights fall fast and level off at 2% (bias); sampling falls as 1/sqrt(t).
    let lights: Vec<Point> = [(1, 0.001, 0.5), (4, 0.002, 0.1), (16, 0.004, 0.03), (64, 0.01, 0.02), (256, 0.04, 0.02)]
        .iter()
        .map(|&(n, t, e)| point(Lights, n, t, e))
        .collect();
    let probe: Vec<Point> =
        (0..10).map(|k| 1usize << k).map(|s| point(Probe, s, 0.01 * s as f64, 0.2 / (s as f64).sqrt())).collect();
    let (l, p): (Vec<&Point>, Vec<&Point>) = (lights.iter().collect(), probe.iter().collect());
    let c = crossover("lights median-cut sum", &l, &p);
    assert_eq!(c.kind, CrossoverKind::Crosses);
    // Sampling reaches 2% at 100 spp, i.e. at 1 s.
    let t = c.seconds.unwrap();
    assert!((t - 1.0).abs() < 0.2, "{t}");
    assert!((c.rel_rmse.unwrap() - 0.02).abs() < 0.003);
    assert_eq!(c.lights, Some(64), "the last lights point that improved");
    assert_eq!(c.spp, Some(64));
    // Lights that keep falling are better throughout; lights that are always worse, worse.
    let good: Vec<Point> =
        [(1, 0.001, 0.05), (4, 0.01, 0.001)].iter().map(|&(n, t, e)| point(Lights, n, t, e)).collect();
    let good: Vec<&Point> = good.iter().collect();
    assert_eq!(crossover("x", &good, &p).kind, CrossoverKind::LightsBetterThroughout);
    let bad: Vec<Point> = [(1, 0.01, 0.9), (4, 20.0, 0.5)].iter().map(|&(n, t, e)| point(Lights, n, t, e)).collect();
    let bad: Vec<&Point> = bad.iter().collect();
    assert_eq!(crossover("x", &bad, &p).kind, CrossoverKind::SamplingBetterThroughout);
    assert_eq!(crossover("x", &bad, &[]).kind, CrossoverKind::NoOverlap);
    // Lights whose conversion alone takes longer than a sample, then catch up.
    let late: Vec<Point> =
        [(1, 0.02, 0.9), (16, 0.03, 0.05), (64, 0.05, 0.001)].iter().map(|&(n, t, e)| point(Lights, n, t, e)).collect();
    let late: Vec<&Point> = late.iter().collect();
    let c = crossover("x", &late, &p);
    assert_eq!(c.kind, CrossoverKind::LightsBetterBeyond);
    assert!(c.seconds.unwrap() > 0.02 && c.seconds.unwrap() < 0.03, "{c:?}");
}

fn report_cmd(cache: &std::path::Path) -> assert_cmd::Command {
    let mut cmd = assert_cmd::Command::cargo_bin("probecut").unwrap();
    cmd.env("PROBECUT_CACHE_DIR", cache);
    cmd
}

#[test]
fn the_command_writes_the_table_and_every_file() {
    let probes = common::shared_probes();
    let (cache, out) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let result = report_cmd(cache.path())
        .args(["report", "--width", "20", "--counts", "1,4,16", "--spp", "1,2", "--reference-spp", "16"])
        .args(["--repeats", "1", "--method", "median-cut", "--intensity", "sum", "--out-dir"])
        .arg(out.path())
        .arg(probes.join("grace_latlong_256.hdr"))
        .assert()
        .success();
    let stdout = String::from_utf8(result.get_output().stdout.clone()).unwrap();
    assert!(stdout.contains("lights median-cut sum") && stdout.contains("noise floor"), "{stdout}");
    let mut names: Vec<String> =
        std::fs::read_dir(out.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    let expected: Vec<String> =
        ["csv", "json", "md", "png", "svg"].iter().map(|e| format!("grace_latlong_256-sphere-on-plane.{e}")).collect();
    assert_eq!(names, expected);
    let csv = std::fs::read_to_string(out.path().join(&expected[0])).unwrap();
    assert_eq!(csv.lines().count(), 1 + 3 + 2);
    // The reference's own seed is refused for the swept renders.
    report_cmd(cache.path())
        .args(["report", "--seed", "0"])
        .arg(probes.join("grace_latlong_256.hdr"))
        .assert()
        .failure();
}

#[cfg(unix)]
#[test]
fn ctrl_c_leaves_no_files() {
    let probes = common::shared_probes();
    let (cache, out) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    // A reference big enough to be still rendering when the signal comes.
    let mut child = std::process::Command::new(assert_cmd::cargo::cargo_bin("probecut"))
        .env("PROBECUT_CACHE_DIR", cache.path())
        .args(["report", "--reference-spp", "100000", "--out-dir"])
        .arg(out.path())
        .arg(probes.join("grace_latlong_256.hdr"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(700));
    for _ in 0..2 {
        // The second one stops the reference render at once.
        let kill = std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
        assert!(kill.success());
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    let status = child.wait().unwrap();
    assert!(!status.success());
    assert_eq!(std::fs::read_dir(out.path()).unwrap().count(), 0, "no output, not even a temporary file");
    assert_eq!(std::fs::read_dir(cache.path()).map_or(0, |d| d.count()), 0, "no half-cached reference");
}

/// `--sun`'s two curves (issue 11): the sources plus the residual map at every spp,
/// and the sources plus median-cut lights of the residual at every count, `n` lights
/// in all (the sources first), each point measured like the others.
#[test]
fn the_sources_curves_are_swept_by_spp_and_by_count() {
    let (probe, scene) = (small_probe(), small_scene());
    let config = SweepConfig { sources: true, methods: vec![Method::MedianCut], ..small_config() };
    let report = sweep(&probe, &scene, &config);
    assert_eq!(report.points.len(), config.points());
    let sources = probecut::sky::sources::extract(&probe, &Default::default()).sources.len();
    assert!(sources >= 1, "the small probe's sun is a compact source");
    for &spp in &config.spp {
        let p = report.points.iter().find(|p| p.estimator == EstimatorKind::SourcesMap && p.spp == Some(spp));
        assert_eq!(p.and_then(|p| p.lights), Some(sources), "sources-map at {spp} spp");
    }
    for &n in &config.counts {
        let p = report
            .points
            .iter()
            .find(|p| p.estimator == EstimatorKind::SourcesLights && p.lights_asked == Some(n))
            .unwrap_or_else(|| panic!("missing sources-lights n={n}"));
        // n in all, but at least the sources and one light for the residual.
        assert_eq!(p.lights, Some(n.max(sources + 1)), "n={n}");
        assert!(p.rel_rmse.is_finite() && p.rel_rmse > 0.0 && p.setup_seconds > 0.0, "{p:?}");
    }
    let curves: Vec<String> = report.curves().into_iter().map(|(name, _)| name).collect();
    // The residual is cut as convert's defaults say, whichever method that is.
    let method = probecut::convert::Options::default().method.name();
    assert!(curves.iter().any(|c| *c == format!("sources-lights {method}")), "{curves:?}");
}
