//! The large-map benchmark of issue 5: an 8192x4096 float sky with a sun, written
//! as a PFM to a temporary directory, then decoded and converted (64 and 256 lights)
//! in this process, reporting time and peak memory (`VmHWM`) against the decoded
//! image (8192 * 4096 * 12 bytes = 402 MB).
//!
//! Run: `cargo run --release --example bigmap [-- WIDTH [KEEP_DIR]]`. The map is
//! written row by row, so making it costs no memory; with KEEP_DIR the PFM stays
//! there (and is reused by the next run) for timing the CLI: `/usr/bin/time -v target/release/probecut convert
//! KEEP_DIR/sky.pfm -n 256 --out-dir /tmp/out`.

use probecut::lights::{self, Intensity};
use probecut::partition::{Domain, EnergyGrid};
use probecut::probe::read::{LayoutChoice, read_probe};
use std::io::Write;
use std::time::Instant;

/// Sky radiance at pixel (x, y) of a w x h lat-long map: a blue-ish gradient over
/// the upper hemisphere, a dim ground, and a 5x3-pixel sun 1e5 times the sky.
fn radiance(x: usize, y: usize, w: usize, h: usize) -> [f32; 3] {
    let (sun_x, sun_y) = (w * 5 / 8, h * 3 / 10);
    if x.abs_diff(sun_x) <= 2 && y.abs_diff(sun_y) <= 1 {
        return [1.0e5, 0.95e5, 0.9e5];
    }
    let elevation = 0.5 - (y as f32 + 0.5) / h as f32; // +0.5 at the zenith
    if elevation > 0.0 {
        let k = 0.3 + elevation;
        [0.4 * k, 0.6 * k, 1.0 * k]
    } else {
        [0.05, 0.04, 0.03]
    }
}

/// Write the map as a little-endian PFM (rows bottom to top), one row at a time.
fn write_sky(path: &std::path::Path, w: usize, h: usize) -> std::io::Result<()> {
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    write!(out, "PF\n{w} {h}\n-1.0\n")?;
    let mut row = Vec::with_capacity(w * 12);
    for y in (0..h).rev() {
        row.clear();
        for x in 0..w {
            for v in radiance(x, y, w, h) {
                row.extend_from_slice(&v.to_le_bytes());
            }
        }
        out.write_all(&row)?;
    }
    out.flush()
}

/// Peak resident memory of this process so far, in bytes.
fn peak_rss() -> usize {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let kb = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok());
    kb.unwrap_or(0usize) * 1024
}

fn main() -> anyhow::Result<()> {
    let w: usize = std::env::args().nth(1).map(|s| s.parse()).transpose()?.unwrap_or(8192);
    let h = w / 2;
    let keep = std::env::args().nth(2).map(std::path::PathBuf::from);
    let tmp = tempfile::tempdir()?;
    let dir = keep.clone().unwrap_or_else(|| tmp.path().to_path_buf());
    std::fs::create_dir_all(&dir)?;
    let path = dir.join("sky.pfm");
    let decoded_bytes = w * h * 12;
    // A kept file of the right size is reused (writing 400 MB, and the writeback that
    // follows, disturbs the timing of the next run).
    let reuse = keep.is_some() && std::fs::metadata(&path).is_ok_and(|m| m.len() as usize > decoded_bytes);
    if !reuse {
        let t = Instant::now();
        write_sky(&path, w, h)?;
        println!("wrote {}x{} PFM ({:.0} MB) in {:.2} s", w, h, decoded_bytes as f64 / 1e6, t.elapsed().as_secs_f64());
    }
    let before = peak_rss();

    let t = Instant::now();
    let (probe, _) = read_probe(&path, LayoutChoice::Auto)?;
    let t_decode = t.elapsed();
    let after_decode = peak_rss();
    for n in [64, 256] {
        let t = Instant::now();
        let grid = EnergyGrid::new(&probe, Domain::Sphere);
        let conversion = lights::convert(&grid, n, Intensity::Sum);
        let t_cut = t.elapsed();
        println!(
            "n={n}: decode {:.0} ms, cut {:.0} ms (cut/decode {:.0}%), {} lights, energy ratio {:.12}",
            t_decode.as_secs_f64() * 1e3,
            t_cut.as_secs_f64() * 1e3,
            100.0 * t_cut.as_secs_f64() / t_decode.as_secs_f64(),
            conversion.lights.len(),
            conversion.energy_ratio()
        );
    }
    let peak = peak_rss();
    let ratio = |b: usize| b as f64 / decoded_bytes as f64;
    println!(
        "peak RSS: before decoding {:.0} MB, after decoding {:.0} MB ({:.2}x the decoded image), after converting {:.0} MB ({:.2}x)",
        before as f64 / 1e6,
        after_decode as f64 / 1e6,
        ratio(after_decode),
        peak as f64 / 1e6,
        ratio(peak)
    );
    Ok(())
}
