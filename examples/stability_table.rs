//! Prints the measured table of docs/stability.md:
//! `cargo run --release --example stability_table > /tmp/table.md`.

use probecut::lights::{self, Intensity};
use probecut::partition::{Domain, EnergyGrid};
use probecut::probe::luminance;
use probecut::synthetic::stability_cases;
use std::time::Instant;

fn main() {
    println!("| case | what it is | n | lights | why fewer | energy error (rel.) | worst abs(abs(d)-1) | time (ms) |");
    println!("|---|---|---|---|---|---|---|---|");
    for case in stability_cases() {
        let probe = &case.probe;
        // The plainest possible reference: every pixel's L dw, in f64.
        let mut reference = [0f64; 3];
        for y in 0..probe.height {
            for x in 0..probe.width {
                let dw = probe.solid_angle(x, y);
                let p = probe.pixel(x, y);
                (0..3).for_each(|c| reference[c] += p[c] as f64 * dw);
            }
        }
        for n in [1, 64, 4096] {
            let t = Instant::now();
            let grid = EnergyGrid::new(probe, Domain::Sphere);
            let c = lights::convert(&grid, n, Intensity::Sum);
            let ms = t.elapsed().as_secs_f64() * 1e3;
            let made = c.lights.iter().fold([0f64; 3], |a, l| [a[0] + l.rgb[0], a[1] + l.rgb[1], a[2] + l.rgb[2]]);
            let (e_ref, e_made) = (luminance(reference), luminance(made));
            let err =
                if e_ref > 0.0 { format!("{:.1e}", ((e_made - e_ref) / e_ref).abs()) } else { "(no energy)".into() };
            let unit = c.lights.iter().map(|l| (l.direction.length() - 1.0).abs()).fold(0f64, f64::max);
            let why = c.partition.shortfall.map_or(String::new(), |s| s.to_string());
            println!(
                "| {} | {} | {n} | {} | {why} | {err} | {unit:.0e} | {ms:.2} |",
                case.name,
                case.what,
                c.lights.len()
            );
        }
    }
}
