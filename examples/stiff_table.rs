//! The real stiff probes of docs/stability.md at 1 to 4096 lights: count, energy
//! error, and the quick check's errors (sphere-on-plane 64x48, 256 spp reference).
//! `cargo run --release --example stiff_table`

use probecut::lights::{self, Intensity};
use probecut::partition::{Domain, EnergyGrid};
use probecut::probe::luminance;
use probecut::probe::read::{LayoutChoice, read_probe};
use probecut::render::check::{compare, default_cache_dir, reference};
use probecut::render::{Progress, scene::Scene};
use std::time::Instant;

fn main() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/probes");
    let mut scene = Scene::preset("sphere-on-plane").unwrap();
    (scene.camera.width, scene.camera.height) = (64, 48);
    let progress = Progress::hidden();
    println!(
        "| probe | n | lights | energy error (rel.) | convert (ms) | image rel. RMSE | reference noise | irradiance rel. RMS |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for name in [
        "quarry_01_latlong.hdr",
        "spot1lux_synthetic_latlong.hdr",
        "royal_esplanade_latlong.hdr",
        "moonless_golf_latlong.hdr",
    ] {
        let (probe, _) = read_probe(&dir.join(name), LayoutChoice::Auto).unwrap();
        let mut notes = Vec::new();
        let reference = reference(&probe, &scene, 256, 0, default_cache_dir().as_deref(), &progress, &mut notes);
        for k in [0, 2, 4, 6, 8, 10, 12] {
            let n = 1usize << k;
            let t = Instant::now();
            let grid = EnergyGrid::new(&probe, Domain::Sphere);
            let c = lights::convert(&grid, n, Intensity::Sum);
            let ms = t.elapsed().as_secs_f64() * 1e3;
            let energy_error = (luminance(c.lights_power) - luminance(c.probe_power)).abs() / luminance(c.probe_power);
            let r = compare(&probe, &c.lights, &scene, reference.clone(), Domain::Sphere, &progress, Vec::new());
            println!(
                "| {name} | {n} | {} | {energy_error:.1e} | {ms:.1} | {:.2}% | {:.2}% | {:.2}% |",
                c.lights.len(),
                r.image.rel_rmse * 100.0,
                r.image.noise_rel_rmse * 100.0,
                r.irradiance.rel_rms * 100.0
            );
        }
    }
}
