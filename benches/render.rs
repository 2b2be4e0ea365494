//! Renderer throughput: shadow rays per second of the lights estimator and samples
//! per second of the probe estimator, on the sphere-on-plane preset (160x120).
//! Uses the quarry probe shipped in probes/ (the README's figures come from it).
//! Run: `cargo bench --bench render`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use probecut::lights::{self, Intensity};
use probecut::partition::{Domain, EnergyGrid};
use probecut::probe::Probe;
use probecut::probe::read::{LayoutChoice, read_probe};
use probecut::render::environment::EnvironmentLight;
use probecut::render::{LightsEstimator, ProbeEstimator, Progress, Scene, render};
use std::path::Path;

fn probe() -> Probe {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("probes/quarry_01_latlong.hdr");
    read_probe(&path, LayoutChoice::Auto).unwrap_or_else(|e| panic!("the benchmark's probe: {e}")).0
}

fn bench(c: &mut Criterion) {
    let probe = probe();
    let scene = Scene::preset("sphere-on-plane").unwrap();
    let grid = EnergyGrid::new(&probe, Domain::Sphere);
    let mut group = c.benchmark_group("render");
    group.sample_size(10);
    for n in [64, 256] {
        let lights = lights::convert(&grid, n, Intensity::Sum).lights;
        let estimator = LightsEstimator { lights: &lights };
        let rays = render(&scene, &probe, &estimator, &Progress::hidden()).shadow_rays;
        group.throughput(Throughput::Elements(rays));
        group.bench_function(format!("lights estimator, {n} lights (shadow rays)"), |b| {
            b.iter(|| render(&scene, &probe, &estimator, &Progress::hidden()))
        });
    }
    let spp = 16;
    let estimator = ProbeEstimator { environment: EnvironmentLight::new(&probe), spp, seed: 0 };
    let r = render(&scene, &probe, &estimator, &Progress::hidden());
    let samples = r.hit.iter().filter(|h| **h).count() as u64 * spp as u64;
    group.throughput(Throughput::Elements(samples));
    group.bench_function(format!("probe estimator, {spp} spp (samples)"), |b| {
        b.iter(|| render(&scene, &probe, &estimator, &Progress::hidden()))
    });
    group.finish();
}

// No HTML plots: criterion draws them with plotters' text, which needs a system
// font backend this project does not enable (the report embeds its own font).
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);
