//! The check's reference renderer against Mitsuba 3's LLVM backend (issue 15, item 5),
//! per sample, on the same scene, probe and machine: probecut's probe estimator (one
//! light and one BSDF sample a pixel sample, MIS) and Mitsuba's `direct` integrator
//! with one emitter and one BSDF sample (`mitsuba_sampled_scene`, the scene the
//! client test compares the check's error with), both on all cores; Mitsuba with
//! its independent sampler and with its low-discrepancy `ldsampler`.
//!
//! Mitsuba is timed after one render has compiled its kernels (`mitsuba_speed.py`);
//! probecut's time is the render alone (`render::render`), its sampling tables built
//! before, as Mitsuba's are when its scene loads. Also printed: each image's noise
//! (`noise_of`: a pixel's relative standard error, the median over the pixels that
//! see geometry) and the cost of equal noise, time x noise^2 (noise falls as
//! 1 / sqrt(samples)).
//!
//! Needs the client environments and a libLLVM for Dr.Jit: the Rust toolchain's own
//! (`rustc --print sysroot`/lib) unless `DRJIT_LIBLLVM_PATH` names one. Run:
//! `.ci/clients cargo bench --bench vs_mitsuba` (optionally `-- RUNS`).

#[path = "../tests/common/clients.rs"]
mod clients;
#[path = "../tests/common/mitsuba.rs"]
mod mitsuba;

use probecut::picture::HdrImage;
use probecut::probe::read::{LayoutChoice, read_image, read_probe};
use probecut::render::environment::EnvironmentLight;
use probecut::render::{ProbeEstimator, Progress, Scene, render};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Mitsuba's samplers compared: its plain random one, and its low-discrepancy one
/// (the counterpart of probecut's scrambled Sobol' points).
const MITSUBA_SAMPLERS: [&str; 2] = ["independent", "ldsampler"];

/// Samples per pixel of every timed render, and the image size.
const SPP: u32 = 256;
const SIZE: (usize, usize) = (160, 120);

fn main() {
    let runs: usize = std::env::args()
        .skip(1)
        .find(|a| !a.starts_with('-'))
        .map_or(5, |a| a.parse().unwrap_or_else(|_| panic!("RUNS must be a count, not {a}")));
    let python = clients::python("render");
    let llvm = mitsuba::libllvm().unwrap_or_else(|why| panic!("Mitsuba's LLVM backend needs a libLLVM: {why}"));
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let shared =
        std::env::var_os("PROBECUT_SHARED_PROBES").map(PathBuf::from).unwrap_or_else(|| root.join("../shared/probes"));
    let probes = [root.join("probes/quarry_01_latlong.hdr"), shared.join("grace_latlong.exr")];
    let dir = tempfile::tempdir().unwrap();
    let mut scene = Scene::preset("sphere-on-plane").unwrap();
    (scene.camera.width, scene.camera.height) = SIZE;
    let samples = (SIZE.0 * SIZE.1) as f64 * SPP as f64;
    println!(
        "sphere-on-plane {}x{}, {SPP} spp, {runs} timed runs each (medians), {} threads; libLLVM {}",
        SIZE.0,
        SIZE.1,
        rayon::current_num_threads(),
        llvm.display()
    );
    println!(
        "{:<24} {:<12} {:>11} {:>11} {:>8} {:>10} {:>10} {:>14}",
        "probe", "Mi sampler", "probecut ns", "Mitsuba ns", "speedup", "noise ours", "noise Mi", "equal-noise x"
    );
    for path in &probes {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let (probe, _) = read_probe(path, LayoutChoice::Auto).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let environment = EnvironmentLight::new(&probe);
        let mut estimator = ProbeEstimator { environment, spp: SPP, seed: 1 };
        let mut ours = Vec::new();
        for _ in 0..runs {
            let start = Instant::now();
            std::hint::black_box(render(&scene, &probe, &estimator, &Progress::hidden()));
            ours.push(start.elapsed().as_secs_f64());
        }
        let ours_a = render(&scene, &probe, &estimator, &Progress::hidden());
        estimator.seed = 2;
        let ours_b = render(&scene, &probe, &estimator, &Progress::hidden());
        let hit = &ours_a.hit;
        let ours_noise = noise_of(&ours_a.image, &ours_b.image, hit);

        let include = dir.path().join(format!("{name}.xml"));
        std::fs::write(
            &include,
            format!(
                "<scene version=\"3.0.0\"><emitter type=\"envmap\"><string name=\"filename\" value=\"{}\"/></emitter></scene>\n",
                path.canonicalize().unwrap().display()
            ),
        )
        .unwrap();
        let sampled = mitsuba::mitsuba_sampled_scene(&scene, &include);
        let t_ours = median(ours);
        for sampler in MITSUBA_SAMPLERS {
            let xml = dir.path().join(format!("{name}-{sampler}.xml"));
            std::fs::write(&xml, mitsuba::with_sampler(&sampled, sampler)).unwrap();
            let (a, b) = (dir.path().join(format!("{name}-a.exr")), dir.path().join(format!("{name}-b.exr")));
            let said = mitsuba_speed(&python, &llvm, &xml, runs, &a, &b);
            let theirs: Vec<f64> = said["times"].as_array().unwrap().iter().map(|t| t.as_f64().unwrap()).collect();
            let (their_a, their_b) = (exr(&a), exr(&b));
            let their_noise = noise_of(&their_a, &their_b, hit);
            let (mean_ours, mean_theirs) = (mean_over(&ours_a.image, hit), mean_over(&their_a, hit));
            let t_theirs = median(theirs);
            let (n_ours, n_theirs) = (ours_noise, their_noise);
            println!(
                "{:<24} {:<12} {:>11.1} {:>11.1} {:>7.2}x {:>9.2}% {:>9.2}% {:>13.2}x",
                name,
                sampler,
                t_ours / samples * 1e9,
                t_theirs / samples * 1e9,
                t_theirs / t_ours,
                100.0 * n_ours,
                100.0 * n_theirs,
                (t_theirs * n_theirs * n_theirs) / (t_ours * n_ours * n_ours)
            );
            println!(
                "{:<37} probecut {:.1} ms, Mitsuba {:.1} ms a render ({:.2} s for its first, compiling; {} threads); mean radiance {:.4} and {:.4} ({:+.2}%)",
                "",
                t_ours * 1e3,
                t_theirs * 1e3,
                said["first"].as_f64().unwrap(),
                said["threads"],
                mean_ours,
                mean_theirs,
                100.0 * (mean_theirs / mean_ours - 1.0)
            );
        }
    }
}

/// The noise of one image from two renders at independent seeds: each pixel's
/// standard error is `|a - b| / sqrt 2`, relative to the pixel's mean; the median
/// over the pixels that see geometry. A median, not an RMS: Mitsuba's camera rays
/// spread over each pixel, so the few pixels on the sphere's outline carry the
/// variance of their area (which probecut's, through the pixel centres, do not)
/// and would dominate an RMS.
fn noise_of(a: &HdrImage, b: &HdrImage, hit: &[bool]) -> f64 {
    let norm = |p: [f32; 3]| p.iter().map(|&c| c as f64 * c as f64).sum::<f64>().sqrt();
    let mut rel: Vec<f64> = (0..a.data.len())
        .filter(|&i| hit[i])
        .filter_map(|i| {
            let (p, q) = (a.data[i], b.data[i]);
            let mean = norm([0, 1, 2].map(|c| 0.5 * (p[c] + q[c])));
            (mean > 0.0).then(|| norm([0, 1, 2].map(|c| p[c] - q[c])) / std::f64::consts::SQRT_2 / mean)
        })
        .collect();
    assert!(!rel.is_empty(), "no lit pixel sees geometry");
    rel.sort_by(f64::total_cmp);
    rel[rel.len() / 2]
}

/// The mean of an image's channels over the pixels that see geometry: the two
/// renderers must agree on it (within noise) for their noise to be compared.
fn mean_over(image: &HdrImage, hit: &[bool]) -> f64 {
    let lit = image.data.iter().zip(hit).filter(|(_, h)| **h);
    let (sum, count) = lit.fold((0.0, 0), |(s, n), (p, _)| (s + p.iter().map(|&c| c as f64).sum::<f64>(), n + 3));
    sum / count as f64
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn exr(path: &Path) -> HdrImage {
    let image = read_image(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    HdrImage { width: image.width, height: image.height, data: image.pixels }
}

fn mitsuba_speed(python: &Path, llvm: &Path, xml: &Path, runs: usize, a: &Path, b: &Path) -> Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/mitsuba_speed.py");
    let (spp, runs) = (PathBuf::from(SPP.to_string()), PathBuf::from(runs.to_string()));
    clients::run_script(python, &script, &[xml, &spp, &runs, a, b], &[("DRJIT_LIBLLVM_PATH", llvm)])
}
