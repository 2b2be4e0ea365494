//! Decode alone, cut alone (grid + median cut + lights) and both, and `--sun`'s steps, on the shipped
//! 1024x512 quarry probe and the 3000x1500 studio probe of ../shared/probes.
//! Run: `cargo bench --bench convert`. Figures go in docs/performance.md.

use criterion::{Criterion, criterion_group, criterion_main};
use probecut::fit::Options;
use probecut::lights::{self, Intensity};
use probecut::partition::{Domain, EnergyGrid, Method};
use probecut::probe::read::{LayoutChoice, read_probe};
use std::hint::black_box;
use std::path::PathBuf;

fn probes() -> Vec<(&'static str, PathBuf)> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut v = vec![("quarry_1024x512", root.join("probes/quarry_01_latlong.hdr"))];
    // The README's studio figures come from this probe: its absence is an error, not a shorter run.
    let studio = root.join("../shared/probes/nv_default_studio_latlong.hdr");
    assert!(studio.exists(), "{} is absent: lay ../shared beside the checkout", studio.display());
    v.push(("studio_3000x1500", studio));
    v.push(("quarry_angular_1024", root.join("probes/quarry_01_angular_derived.hdr")));
    v
}

fn bench(c: &mut Criterion) {
    for (name, path) in probes() {
        let mut group = c.benchmark_group(name);
        group.sample_size(20);
        group.bench_function("decode", |b| b.iter(|| black_box(read_probe(&path, LayoutChoice::Auto).unwrap())));
        let (probe, _) = read_probe(&path, LayoutChoice::Auto).unwrap();
        for n in [64, 256] {
            group.bench_function(format!("cut_{n}"), |b| {
                b.iter(|| {
                    let grid = EnergyGrid::new(&probe, Domain::Sphere);
                    black_box(lights::convert(&grid, n, Intensity::Sum))
                })
            });
            // The partition options of issue 12 (docs/fidelity.md).
            for (label, options) in [
                ("variance", Options { method: Method::Variance, ..Options::MEDIAN_CUT }),
                ("default", Options::DEFAULT),
            ] {
                group.bench_function(format!("cut_{n}_{label}"), |b| {
                    b.iter(|| {
                        let grid = EnergyGrid::new(&probe, Domain::Sphere);
                        black_box(probecut::fit::convert(&grid, n, Intensity::Sum, &options))
                    })
                });
            }
            group.bench_function(format!("decode_and_cut_{n}"), |b| {
                b.iter(|| {
                    let (p, _) = read_probe(&path, LayoutChoice::Auto).unwrap();
                    let grid = EnergyGrid::new(&p, Domain::Sphere);
                    black_box(lights::convert(&grid, n, Intensity::Sum).lights.len())
                })
            });
        }
        // `convert --sun`'s own steps (issue 11): the sources and the residual, the
        // residual's pbrt-v4 equal-area map at its default size, its SH9.
        use probecut::sky::{equal_area, sh, sources};
        group.bench_function("sun_extract", |b| {
            b.iter(|| black_box(sources::extract(&probe, &sources::Options::default())))
        });
        let residual = sources::extract(&probe, &sources::Options::default()).residual;
        let size = equal_area::default_size(&residual);
        let k = equal_area::default_supersampling(&residual, size);
        group.bench_function("sun_equal_area", |b| b.iter(|| black_box(equal_area::resample(&residual, size, k))));
        group.bench_function("sun_sh9", |b| b.iter(|| black_box(sh::Irradiance::of(&residual))));
        group.finish();
    }
}

// No HTML plots: criterion draws them with plotters' text, which needs a system
// font backend this project does not enable (the report embeds its own font).
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bench
}
criterion_main!(benches);
