//! Helpers shared by the integration tests: synthetic probes, the shared probe
//! folder, and independent (naive) reference sums.
#![allow(dead_code)]

use glam::DVec3;
use probecut::lights::{self, Conversion, Intensity};
use probecut::partition::{Domain, EnergyGrid};
use probecut::probe::{Layout, Probe};
use std::path::PathBuf;

/// The real probes: `$PROBECUT_SHARED_PROBES`, else `../shared/probes` beside the
/// checkout (CI lays shared/ there). A test that needs them fails when they are
/// absent: it never passes without having run.
pub fn shared_probes() -> PathBuf {
    let dir = std::env::var_os("PROBECUT_SHARED_PROBES")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/probes"));
    assert!(
        dir.join("MANIFEST.md").exists(),
        "the shared probes are not at {}: lay shared/ beside the checkout or set PROBECUT_SHARED_PROBES",
        dir.display()
    );
    dir
}

/// The shared probes' file names (everything but the folder's notes), sorted.
pub fn shared_probe_names() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(shared_probes())
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| !n.ends_with(".md"))
        .collect();
    names.sort();
    assert!(names.len() >= 23, "the shared probes are incomplete: {names:?}");
    names
}

/// The probes shipped in the repository.
pub fn shipped(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("probes").join(name)
}

pub fn constant(layout: Layout, w: usize, h: usize, value: [f32; 3]) -> Probe {
    Probe { width: w, height: h, layout, pixels: vec![value; w * h] }
}

pub fn black(layout: Layout, w: usize, h: usize) -> Probe {
    constant(layout, w, h, [0.0; 3])
}

/// Convert on the whole sphere.
pub fn convert(probe: &Probe, n: usize) -> Conversion {
    let grid = EnergyGrid::new(probe, Domain::Sphere);
    lights::convert(&grid, n, Intensity::Sum)
}

/// `sum L dw` by the plainest loop there is, independent of the library's fast paths.
pub fn naive_power(probe: &Probe) -> [f64; 3] {
    let mut t = [0.0; 3];
    for y in 0..probe.height {
        for x in 0..probe.width {
            let dw = probe.layout.pixel_solid_angle(x, y, probe.width, probe.height);
            let p = probe.pixel(x, y);
            for c in 0..3 {
                t[c] += p[c] as f64 * dw;
            }
        }
    }
    t
}

pub fn total_rgb(c: &Conversion) -> [f64; 3] {
    c.lights.iter().fold([0.0; 3], |a, l| [a[0] + l.rgb[0], a[1] + l.rgb[1], a[2] + l.rgb[2]])
}

pub fn rel(a: f64, b: f64) -> f64 {
    if a == b { 0.0 } else { (a - b).abs() / a.abs().max(b.abs()) }
}

/// Angle between two unit vectors, in degrees.
pub fn angle_deg(a: DVec3, b: DVec3) -> f64 {
    a.dot(b).clamp(-1.0, 1.0).acos().to_degrees()
}

/// `count` directions spread evenly over the sphere (the renderer's Fibonacci lattice).
pub fn sphere_directions(count: usize) -> Vec<DVec3> {
    probecut::render::check::fibonacci_sphere(count)
}

/// Luminance irradiance of the lights on a surface with normal `n`.
pub fn lights_irradiance(c: &Conversion, n: DVec3) -> f64 {
    c.lights.iter().map(|l| probecut::probe::luminance(l.rgb) * n.dot(l.direction).max(0.0)).sum()
}

/// Write a PFM (little-endian, rows bottom to top).
pub fn write_pfm(path: &std::path::Path, w: usize, h: usize, pixels: &[[f32; 3]]) {
    let mut bytes = format!("PF\n{w} {h}\n-1.0\n").into_bytes();
    for y in (0..h).rev() {
        for p in &pixels[y * w..(y + 1) * w] {
            for v in p {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    std::fs::write(path, bytes).unwrap();
}

/// A tiny deterministic generator for test maps (no external state).
pub struct Lcg(pub u64);

impl Lcg {
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The formats beyond pbrt and JSON, with their default file extensions.
pub const CLIENT_FORMATS: [(&str, &str); 5] =
    [("mitsuba", "xml"), ("mitsuba-py", "mitsuba.py"), ("blender", "blender.py"), ("usd", "usda"), ("gltf", "gltf")];
