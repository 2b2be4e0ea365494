//! The measured table of docs/culling.md: for every probe of ../shared/probes, the
//! sphere-on-plane preset lit by 64 lights over the whole sphere, 64 lights
//! culled below the horizon, and 64 lights partitioned over the upper hemisphere.
//! `cargo run --release --example culling_table -- [WIDTH HEIGHT SPP]`

#[path = "common/mod.rs"]
mod common;

use glam::DVec3;
use probecut::cull;
use probecut::lights::{self, Intensity};
use probecut::partition::{Domain, EnergyGrid};
use probecut::probe::read::{LayoutChoice, read_probe};
use probecut::render::check::{compare, default_cache_dir, reference};
use probecut::render::{Progress, scene::Scene};

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).map(|a| a.parse().expect("WIDTH HEIGHT SPP")).collect();
    let (w, h, spp) = match args[..] {
        [w, h, spp] => (w, h, spp as u32),
        _ => (64, 48, 256),
    };
    let dir = common::probes_dir();
    let names = common::probe_names(&dir);
    let mut scene = Scene::preset("sphere-on-plane").unwrap();
    (scene.camera.width, scene.camera.height) = (w, h);
    println!("sphere-on-plane {w}x{h}, reference {spp} spp; relative RMSE of the lights render (64 lights)\n");
    println!("| probe | whole sphere | culled below (lights kept) | upper hemisphere | reference noise |");
    println!("|---|---|---|---|---|");
    let progress = Progress::hidden();
    for name in names {
        let (probe, _) = read_probe(&dir.join(&name), LayoutChoice::Auto).unwrap();
        let mut notes = Vec::new();
        let reference = reference(&probe, &scene, spp, 0, default_cache_dir().as_deref(), &progress, &mut notes);
        let sphere = lights::convert(&EnergyGrid::new(&probe, Domain::Sphere), 64, Intensity::Sum);
        let mut culled = sphere.clone();
        cull::cull_below(&mut culled, DVec3::Y);
        let upper = lights::convert(&EnergyGrid::new(&probe, Domain::Hemisphere(DVec3::Y)), 64, Intensity::Sum);
        let up = Domain::Hemisphere(DVec3::Y);
        let err = |c: &lights::Conversion, d| {
            compare(&probe, &c.lights, &scene, reference.clone(), d, &progress, Vec::new()).image
        };
        let (a, b, c) = (err(&sphere, Domain::Sphere), err(&culled, up), err(&upper, up));
        println!(
            "| {name} | {:.2}% | {:.2}% ({}) | {:.2}% | {:.2}% |",
            a.rel_rmse * 100.0,
            b.rel_rmse * 100.0,
            culled.lights.len(),
            c.rel_rmse * 100.0,
            a.noise_rel_rmse * 100.0
        );
    }
}
