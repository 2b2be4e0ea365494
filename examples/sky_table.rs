//! The table of docs/sky.md: for every probe of ../shared/probes, its compact
//! sources (energy shares, diameters; `*` where the pixels cannot resolve the size),
//! the clipped-sun flag, and the SH9 error of the whole probe and of the residual
//! (`sky::sh::Irradiance::luminance_errors` on 1000 normals).
//! `cargo run --release --example sky_table` (about 75 s on 2 cores);
//! `cargo run --release --example sky_table -- --pictures DIR` also writes quarry_01's
//! residual as tone-mapped PNGs (lat-long and equal-area) to look at.

#[path = "common/mod.rs"]
mod common;

use probecut::probe::read::{LayoutChoice, read_probe};
use probecut::sky::equal_area;
use probecut::sky::sh::Irradiance;
use probecut::sky::sources::{self, Extraction, Options};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = common::probes_dir();
    if let [flag, out] = &args[..] {
        assert_eq!(flag, "--pictures", "usage: sky_table [--pictures DIR]");
        pictures(&dir.join("quarry_01_latlong.hdr"), std::path::Path::new(out));
        return;
    }
    let normals = probecut::frame::fibonacci_sphere(1000);
    println!("| probe | sources | shares | diameters (deg) | clipped | SH9 full | SH9 residual |");
    println!("|---|---|---|---|---|---|---|");
    for name in common::probe_names(&dir) {
        let probe = read_probe(&dir.join(&name), LayoutChoice::Auto).unwrap_or_else(|e| panic!("{name}: {e}")).0;
        let split = sources::extract(&probe, &Options::default());
        let errors = |p| Irradiance::of(p).luminance_errors(p, &normals);
        let ((full, full_norm, _), (res, res_norm, _)) = (errors(&probe), errors(&split.residual));
        println!(
            "| {name} | {} | {} | {} | {} | {:.1}% ({:.1}%) | {:.1}% ({:.1}%) |",
            split.sources.len(),
            split.sources.iter().map(|s| format!("{:.3}", s.share)).collect::<Vec<_>>().join(" "),
            diameters(&split),
            clipped(&split),
            100.0 * full,
            100.0 * full_norm,
            100.0 * res,
            100.0 * res_norm
        );
    }
}

/// Each source's angular diameter in degrees, `*` where unresolved.
fn diameters(split: &Extraction) -> String {
    let one = |s: &sources::Source| {
        let mark = if s.disc.resolved { "" } else { "*" };
        format!("{:.2}{mark}", s.angular_diameter.to_degrees())
    };
    split.sources.iter().map(one).collect::<Vec<_>>().join(" ")
}

/// The clipped-sun flag: its kind, its ratio to its sky and its plateau's pixels.
fn clipped(split: &Extraction) -> String {
    split.clipped.as_ref().map_or("-".to_string(), |c| {
        let kind = if c.reason.contains("plateau") {
            "plateau"
        } else if c.reason.contains("65504") {
            "65504"
        } else {
            "weak"
        };
        format!("{kind} (x{:.0}, {} px)", c.ratio, c.plateau_pixels)
    })
}

/// quarry_01's residual, its equal-area map and the probe's, as PNGs in `out`.
fn pictures(path: &std::path::Path, out: &std::path::Path) {
    std::fs::create_dir_all(out).unwrap_or_else(|e| panic!("{}: {e}", out.display()));
    let probe = read_probe(path, LayoutChoice::Auto).unwrap().0;
    let split = sources::extract(&probe, &Options::default());
    let n = equal_area::default_size(&probe);
    let map = equal_area::resample(&split.residual, n, equal_area::default_supersampling(&probe, n));
    // Each exposed to its own mean (the library's tone map: mid grey, clamp, sRGB).
    let png = |name: &str, w: usize, h: usize, pixels: &[[f32; 3]]| {
        let image = probecut::picture::HdrImage { width: w, height: h, data: pixels.to_vec() };
        let path = out.join(name);
        image
            .to_picture(image.auto_exposure(None))
            .write_png(&path)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    };
    png("residual_latlong.png", probe.width, probe.height, &split.residual.pixels);
    png("residual_equal_area.png", n, n, &map.pixels);
    png("probe_equal_area.png", n, n, &equal_area::resample(&probe, n, 2).pixels);
    println!("wrote {}", out.display());
}
