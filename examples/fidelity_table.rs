//! The measured tables of docs/fidelity.md: for every probe of ../shared/probes
//! (or `$PROBECUT_SHARED_PROBES`), the sphere-on-plane preset lit by 16 and 64
//! lights of every partition option, as the relative RMSE of the lights render
//! against the probe reference with the reference's noise removed,
//! `sqrt(max(0, e^2 - noise^2))`.
//!
//! `cargo run --release --example fidelity_table -- [WIDTH HEIGHT SPP]`
//! `cargo run --release --example fidelity_table -- cells PROBE N OUT.png`: a
//! picture of the probe's cells at N lights, before Lloyd above, after it below.

#[path = "common/mod.rs"]
mod common;

use probecut::fit::{self, Options};
use probecut::lights::Intensity;
use probecut::partition::{Domain, EnergyGrid, Method};
use probecut::probe::read::{LayoutChoice, read_probe};
use probecut::render::check::{compare, default_cache_dir, reference};
use probecut::render::{Progress, scene::Scene};
use std::path::Path;

/// The options compared, in the tables' column order.
fn options() -> Vec<Options> {
    let o = |method, horizon, seam, lloyd| Options { method, horizon, seam, lloyd };
    vec![
        Options::MEDIAN_CUT,
        o(Method::Variance, false, false, 0),
        o(Method::MedianCut, true, false, 0),
        o(Method::MedianCut, false, true, 0),
        o(Method::MedianCut, false, false, 16),
        o(Method::MedianCut, true, false, 16),
        o(Method::Variance, true, false, 0),
        o(Method::Variance, true, false, 8),
        Options::DEFAULT,
    ]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("cells") {
        let [_, probe, n, out] = &args[..] else { panic!("cells PROBE N OUT.png") };
        return cells_picture(Path::new(probe), n.parse().expect("N"), Path::new(out));
    }
    let numbers: Vec<usize> = args.iter().map(|a| a.parse().expect("WIDTH HEIGHT SPP")).collect();
    let (w, h, spp) = match numbers[..] {
        [w, h, spp] => (w, h, spp as u32),
        _ => (160, 120, 1024),
    };
    let dir = common::probes_dir();
    let names = common::probe_names(&dir);
    let mut scene = Scene::preset("sphere-on-plane").unwrap();
    (scene.camera.width, scene.camera.height) = (w, h);
    let all = options();
    let progress = Progress::hidden();
    let mut rows: Vec<(String, Vec<[f64; 2]>, f64)> = Vec::new();
    for name in &names {
        let (probe, _) = read_probe(&dir.join(name), LayoutChoice::Auto).unwrap();
        let mut notes = Vec::new();
        let reference = reference(&probe, &scene, spp, 0, default_cache_dir().as_deref(), &progress, &mut notes);
        let grid = EnergyGrid::new(&probe, Domain::Sphere);
        let mut errors = Vec::new();
        let mut noise = 0.0;
        for o in &all {
            let mut pair = [0.0; 2];
            for (slot, n) in [16, 64].into_iter().enumerate() {
                let c = fit::convert(&grid, n, Intensity::Sum, o);
                let e =
                    compare(&probe, &c.lights, &scene, reference.clone(), Domain::Sphere, &progress, Vec::new()).image;
                noise = e.noise_rel_rmse;
                pair[slot] = e.denoised();
            }
            errors.push(pair);
        }
        eprintln!("{name} done");
        rows.push((name.clone(), errors, noise));
    }
    println!(
        "sphere-on-plane {w}x{h}, reference {spp} spp; relative RMSE of the lights render, the reference's noise removed\n"
    );
    for (slot, n) in [16, 64].into_iter().enumerate() {
        println!("### {n} lights\n");
        let header: Vec<String> = all.iter().map(Options::label).collect();
        println!("| probe | {} | reference noise |", header.join(" | "));
        println!("|---|{}---|", "---|".repeat(all.len()));
        for (name, errors, noise) in &rows {
            let cells: Vec<String> = errors.iter().map(|e| format!("{:.2}%", 100.0 * e[slot])).collect();
            println!("| {name} | {} | {:.2}% |", cells.join(" | "), 100.0 * noise);
        }
        println!();
    }
}

/// The default options (docs/fidelity.md).
const BEST: Options = Options::DEFAULT;

/// The probe tone-mapped in grey, each cell's boundary drawn over it and each
/// light a red dot: the recommended options' regions before Lloyd (top) and
/// their cells after it (bottom).
fn cells_picture(path: &Path, n: usize, out: &Path) {
    let (probe, _) = read_probe(path, LayoutChoice::Auto).unwrap();
    assert_eq!(probe.layout, probecut::probe::Layout::LatLong, "a lat-long probe");
    let grid = EnergyGrid::new(&probe, Domain::Sphere);
    let (w, h) = (probe.width, probe.height);
    let cut = fit::convert(&grid, n, Intensity::Sum, &Options { lloyd: 0, ..BEST });
    let refined = fit::convert(&grid, n, Intensity::Sum, &BEST);
    // The cut's cells are its boxes; the refined cells are Lloyd's (`Conversion::cells`).
    let mut boxes = vec![u32::MAX; w * h];
    for (i, r) in cut.partition.regions.iter().enumerate() {
        for y in r.y0..r.y1 {
            boxes[y * w + r.x0..y * w + r.x1].fill(i as u32);
        }
    }
    let map = refined.cells.as_ref().expect("Lloyd's cells");
    let cells: Vec<u32> = (0..w * h).map(|i| map.cell_of_pixel(&grid, i % w, i / w).unwrap_or(u32::MAX)).collect();
    // Grey from the luminance, log-scaled between the 1st and 99.9th percentiles.
    let mut logs: Vec<f64> = probe.pixels.iter().map(|p| probecut::probe::pixel_luminance(*p).max(1e-9).ln()).collect();
    let mut sorted = logs.clone();
    sorted.sort_by(f64::total_cmp);
    let (lo, hi) = (sorted[sorted.len() / 100], sorted[sorted.len() * 999 / 1000]);
    logs.iter_mut().for_each(|v| *v = ((*v - lo) / (hi - lo).max(1e-9)).clamp(0.0, 1.0));
    let mut rgb = Vec::with_capacity(w * 2 * h * 3 + w * 12);
    for (k, (label, lights)) in [(&boxes, &cut.lights), (&cells, &refined.lights)].into_iter().enumerate() {
        let mut marks = vec![false; w * h];
        for l in lights {
            let (x, y) = probecut::probe::Layout::LatLong.pixel_of(l.direction, w, h);
            for dy in -2i64..=2 {
                for dx in -2i64..=2 {
                    let (mx, my) =
                        ((x as i64 + dx).rem_euclid(w as i64) as usize, (y as i64 + dy).clamp(0, h as i64 - 1));
                    marks[my as usize * w + mx] = true;
                }
            }
        }
        for y in 0..h {
            for x in 0..w {
                let c = label[y * w + x];
                let edge = (x + 1 < w && label[y * w + x + 1] != c) || (y + 1 < h && label[(y + 1) * w + x] != c);
                let g = (logs[y * w + x] * 200.0) as u8;
                let px = if marks[y * w + x] {
                    [255, 40, 40]
                } else if edge {
                    [255, 220, 0]
                } else {
                    [g, g, g]
                };
                rgb.extend_from_slice(&px);
            }
        }
        if k == 0 {
            rgb.extend(std::iter::repeat_n(0u8, w * 4 * 3));
        }
    }
    let staged = probecut::output::stage_png(out, w as u32, (2 * h + 4) as u32, &rgb).unwrap();
    staged.commit().unwrap();
    eprintln!(
        "{}: {} regions of {} above, {} cells of {} below",
        out.display(),
        cut.lights.len(),
        Options { lloyd: 0, ..BEST }.label(),
        refined.lights.len(),
        BEST.label()
    );
}
