//! Checking a conversion by rendering: the lights' image against a converged
//! probe reference (cached on disk), the reference's own noise beside it, and the
//! noise-free irradiance of the lights against the map's on a set of normals.

use super::Progress;
use super::environment::EnvironmentLight;
use super::estimate::{LightsEstimator, Mark, ProbeContinuation, ProbeEstimator, Render, render};
use super::image::heat_map;
use super::noise;
use super::scene::Scene;
use crate::lights::Light;
use crate::partition::Domain;
use crate::picture::{HdrImage, Picture};
use crate::probe::{PixelGeometry, Probe, luminance};
use glam::DVec3;
use rayon::prelude::*;
use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};

/// Bump when the probe estimator or the cache layout changes: old references become misses.
const CACHE_VERSION: u32 = 9;
const CACHE_MAGIC: &[u8; 8] = b"PCUTREF2";

/// How big an error is, over the pixels whose camera ray hit geometry.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct ImageError {
    /// `sqrt(sum |test - ref|^2 / sum |ref|^2)` over hit pixels, RGB vectors.
    pub rel_rmse: f64,
    /// The same of the reference's own noise estimate against the reference.
    pub noise_rel_rmse: f64,
    /// Largest `|test - ref| / max(|ref|, floor)`, the floor being 1% of the RMS `|ref|`.
    pub max_rel: f64,
    pub max_at: (usize, usize),
    /// The reference's noise at that pixel, relative in the same way.
    pub noise_at_max: f64,
    pub pixels: usize,
}

impl ImageError {
    /// The error with the reference's own noise taken out, `sqrt(max(0, e^2 - s^2))`:
    /// for independent noise the measured error is `sqrt(t^2 + s^2)` of the true one `t`.
    pub fn denoised(&self) -> f64 {
        (self.rel_rmse.powi(2) - self.noise_rel_rmse.powi(2)).max(0.0).sqrt()
    }
}

/// Per-pixel relative error `|test - ref| / max(|ref|, floor)` of the hit pixels
/// (`None` elsewhere), and its floor. One definition for the summary and the map.
pub fn relative_errors(test: &HdrImage, reference: &HdrImage, hit: &[bool]) -> (Vec<Option<f64>>, f64) {
    let norm = |p: [f32; 3]| (p.iter().map(|&c| (c as f64) * (c as f64)).sum::<f64>()).sqrt();
    let diff = |a: [f32; 3], b: [f32; 3]| norm([a[0] - b[0], a[1] - b[1], a[2] - b[2]]);
    let (mut sum2, mut n) = (0.0, 0usize);
    for (p, &h) in reference.data.iter().zip(hit) {
        if h {
            sum2 += norm(*p).powi(2);
            n += 1;
        }
    }
    let floor = 0.01 * (sum2 / n.max(1) as f64).sqrt();
    let floor = if floor > 0.0 { floor } else { f64::MIN_POSITIVE };
    let errors = (0..hit.len())
        .map(|i| hit[i].then(|| diff(test.data[i], reference.data[i]) / norm(reference.data[i]).max(floor)))
        .collect();
    (errors, floor)
}

/// Compare `test` with `reference` (whose per-pixel standard error is `noise`).
pub fn image_error(test: &HdrImage, reference: &HdrImage, noise: &HdrImage, hit: &[bool]) -> ImageError {
    let norm2 = |p: [f32; 3]| p.iter().map(|&c| (c as f64) * (c as f64)).sum::<f64>();
    let (mut err2, mut noise2, mut ref2, mut pixels) = (0.0, 0.0, 0.0, 0);
    for (i, _) in hit.iter().enumerate().filter(|(_, h)| **h) {
        {
            let (t, r) = (test.data[i], reference.data[i]);
            err2 += norm2([t[0] - r[0], t[1] - r[1], t[2] - r[2]]);
            noise2 += norm2(noise.data[i]);
            ref2 += norm2(r);
            pixels += 1;
        }
    }
    let (errors, floor) = relative_errors(test, reference, hit);
    let (mut max_rel, mut at) = (0.0, 0);
    for (i, e) in errors.iter().enumerate() {
        if let Some(e) = e
            && *e > max_rel
        {
            max_rel = *e;
            at = i;
        }
    }
    let rel = |x: f64| if ref2 > 0.0 { (x / ref2).sqrt() } else { 0.0 };
    let noise_at_max = norm2(noise.data[at]).sqrt() / norm2(reference.data[at]).sqrt().max(floor);
    ImageError {
        rel_rmse: rel(err2),
        noise_rel_rmse: rel(noise2),
        max_rel,
        max_at: (at % test.width, at / test.width),
        noise_at_max: if pixels > 0 { noise_at_max } else { 0.0 },
        pixels,
    }
}

/// The lights' irradiance against the map's on `normals` directions, no noise:
/// map `E(n) = sum_p Y_p dw_p max(0, n . w_p)`, lights `sum_i Y_i max(0, n . w_i)`
/// (luminance; CONVENTIONS section 3).
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct IrradianceError {
    pub normals: usize,
    /// `sqrt(sum (E_lights - E_map)^2 / sum E_map^2)`.
    pub rel_rms: f64,
    /// Largest `|E_lights - E_map| / max(E_map, 1% of the mean E_map)`.
    pub max_rel: f64,
    pub max_at: DVec3,
    pub seconds: f64,
}

pub use crate::frame::fibonacci_sphere;

/// The map's luminance irradiance on a plane with normal `n`, `sum_p Y_p dw_p max(0, n . w_p)`
/// (`--illuminance` scales the probe so that this, with `n` = +Y, is the lux given).
pub fn map_irradiance(probe: &Probe, n: DVec3) -> f64 {
    MapIrradiance::on(probe, Domain::Sphere, &[n.normalize()])[0]
}

/// The lights' luminance irradiance on a plane with normal `n`, `sum_i Y_i max(0, n . w_i)`.
pub fn lights_irradiance(lights: &[Light], n: DVec3) -> f64 {
    lights.iter().map(|l| luminance(l.rgb) * n.dot(l.direction).max(0.0)).sum()
}

pub fn irradiance_error(probe: &Probe, lights: &[Light], normals: usize) -> IrradianceError {
    irradiance_error_in(probe, lights, normals, Domain::Sphere)
}

/// [`irradiance_error`] against only the part of the map inside `domain`: the light
/// a scene on a ground plane can receive, which is what `--hemisphere` and
/// `--cull-below` lights aim to reproduce.
pub fn irradiance_error_in(probe: &Probe, lights: &[Light], normals: usize, domain: Domain) -> IrradianceError {
    let t0 = std::time::Instant::now();
    let mut e = IrradianceTarget::new(probe, normals, domain).error(lights);
    e.seconds = t0.elapsed().as_secs_f64();
    e
}

/// The map's irradiance on `normals` Fibonacci directions, computed once, to
/// measure many sets of lights against (`budget` searches counts).
pub struct IrradianceTarget {
    dirs: Vec<DVec3>,
    map: Vec<f64>,
}

impl IrradianceTarget {
    pub fn new(probe: &Probe, normals: usize, domain: Domain) -> Self {
        let dirs = fibonacci_sphere(normals);
        let map = MapIrradiance::on(probe, domain, &dirs);
        IrradianceTarget { dirs, map }
    }

    /// The lights' irradiance error against the map's (`seconds`: this comparison's).
    pub fn error(&self, lights: &[Light]) -> IrradianceError {
        irradiance_error_against(&self.dirs, &self.map, lights)
    }
}

fn irradiance_error_against(dirs: &[DVec3], map: &[f64], lights: &[Light]) -> IrradianceError {
    let t0 = std::time::Instant::now();
    let lit: Vec<f64> = dirs.iter().map(|n| lights_irradiance(lights, *n)).collect();
    IrradianceError { seconds: t0.elapsed().as_secs_f64(), ..irradiance_error_of(dirs, map, &lit) }
}

/// [`irradiance_error_in`] for compact sources and the residual sky together: the
/// residual's exact irradiance (inside `domain`) plus the sources'.
pub fn irradiance_error_with_residual(
    probe: &Probe,
    sources: &[Light],
    residual: &Probe,
    normals: usize,
    domain: Domain,
) -> IrradianceError {
    let t0 = std::time::Instant::now();
    let target = IrradianceTarget::new(probe, normals, domain);
    let sky = MapIrradiance::on(residual, domain, &target.dirs);
    let lit: Vec<f64> = target.dirs.par_iter().zip(sky).map(|(n, sky)| lights_irradiance(sources, *n) + sky).collect();
    IrradianceError { seconds: t0.elapsed().as_secs_f64(), ..irradiance_error_of(&target.dirs, &target.map, &lit) }
}

/// The irradiance `lit` against the map's `map` on the normals `dirs`.
fn irradiance_error_of(dirs: &[DVec3], map: &[f64], lit: &[f64]) -> IrradianceError {
    let normals = dirs.len();
    let mean = map.iter().sum::<f64>() / normals.max(1) as f64;
    let floor = (0.01 * mean).max(f64::MIN_POSITIVE);
    let (mut d2, mut m2, mut max_rel, mut max_at) = (0.0, 0.0, 0.0, DVec3::Y);
    for i in 0..normals {
        d2 += (lit[i] - map[i]).powi(2);
        m2 += map[i].powi(2);
        let r = (lit[i] - map[i]).abs() / map[i].max(floor);
        if r > max_rel {
            max_rel = r;
            max_at = dirs[i];
        }
    }
    IrradianceError { normals, rel_rms: if m2 > 0.0 { (d2 / m2).sqrt() } else { 0.0 }, max_rel, max_at, seconds: 0.0 }
}

const LANES: usize = 8;

/// Pixels per side of a tile of [`MapIrradiance`].
const TILE: usize = 16;

/// Tiles per side of a block of [`MapIrradiance`].
const BLOCK: usize = 8;

/// The map's exact irradiance `E(n) = sum_p Y_p dw_p max(0, n . w_p)` on any normal,
/// fast: the pixels are grouped in image tiles, and a tile whose directions all lie
/// on one side of `n`'s horizon contributes `n . M` (`M = sum Y dw w`, exact there
/// because the clamp does nothing) or 0; only tiles the horizon crosses are summed
/// pixel by pixel. The tiles are grouped the same way in blocks of `BLOCK x BLOCK`,
/// so that only the blocks the horizon crosses are looked into: a great circle
/// crosses few blocks, few tiles of those and few pixels of those, and a normal
/// costs about the square root of the work of its level below at each level
/// (studio's 17 600 tiles were 270 us a normal, 90% of them decided one by one).
struct MapIrradiance {
    /// One entry per row of tiles of a band, each with its own arrays (built in
    /// parallel, never copied).
    rows: Vec<TileRow>,
    blocks: Vec<Block>,
}

/// A row of tiles: the tiles, and their pixels as a structure of arrays in f32 for
/// the vectorised sum, each tile's run zero-padded to whole lanes.
#[derive(Default)]
struct TileRow {
    tiles: Vec<Tile>,
    e: Vec<f32>,
    wx: Vec<f32>,
    wy: Vec<f32>,
    wz: Vec<f32>,
}

struct Tile {
    /// `sum Y dw w` over the tile, and its pixels' range in its row's arrays.
    moment: DVec3,
    pixels: std::ops::Range<usize>,
    cone: Cone,
    /// Its column among the map's tiles.
    column: usize,
}

/// Up to `BLOCK x BLOCK` tiles: their moment, a cone holding all their directions,
/// and for each of its rows of tiles the range of its tiles in that row.
struct Block {
    moment: DVec3,
    cone: Cone,
    parts: Vec<(usize, std::ops::Range<usize>)>,
}

/// A cone holding a set of directions: its axis, and the cosine and sine of its
/// half-angle.
#[derive(Clone, Copy, Debug)]
struct Cone {
    axis: DVec3,
    cos_r: f64,
    sin_r: f64,
}

/// Where a cone's directions lie against the horizon of a normal.
enum Side {
    Above,
    Below,
    Across,
}

impl Cone {
    /// The cone about `axis` holding every direction of `dirs`.
    fn around(axis: DVec3, dirs: impl Iterator<Item = DVec3>) -> Cone {
        let cos_r = dirs.map(|w| axis.dot(w)).fold(1.0f64, f64::min).clamp(-1.0, 1.0);
        Cone { axis, cos_r, sin_r: (1.0 - cos_r * cos_r).max(0.0).sqrt() }
    }

    /// The cone about `axis` holding every one of `cones` (the spherical triangle
    /// inequality: angle to the cone's axis plus its half-angle), a whole sphere where
    /// that passes pi.
    fn holding(axis: DVec3, cones: impl Iterator<Item = Cone>) -> Cone {
        // The angle between unit vectors as atan2(|a x b|, a . b): acos of a dot near 1
        // is off by up to sqrt(ulp), 1.5e-8 rad; this is good to a few ulp everywhere.
        let r = cones
            .map(|c| axis.cross(c.axis).length().atan2(axis.dot(c.axis)) + c.cos_r.clamp(-1.0, 1.0).acos())
            .fold(0.0f64, f64::max);
        // A hair wider than computed, for the rounding of the acos and cos above.
        let r = (r + 1e-12).min(std::f64::consts::PI);
        Cone { axis, cos_r: r.cos(), sin_r: r.sin() }
    }

    fn side(&self, n: DVec3) -> Side {
        // A margin keeps cones that graze the horizon on the exact per-pixel path.
        const MARGIN: f64 = 1e-9;
        let cos_a = n.dot(self.axis).clamp(-1.0, 1.0);
        let sin_a = (1.0 - cos_a * cos_a).max(0.0).sqrt();
        // Every direction within the cone is above the horizon iff cos(a + r) > 0,
        // below iff cos(a - r) < 0 (a: the angle from n to the axis, r: the cone's).
        if self.cos_r > 0.0 && cos_a * self.cos_r - sin_a * self.sin_r > MARGIN {
            Side::Above
        } else if self.cos_r > 0.0 && cos_a * self.cos_r + sin_a * self.sin_r < -MARGIN {
            Side::Below
        } else {
            Side::Across
        }
    }
}

impl MapIrradiance {
    /// `E(n)` on every normal of `dirs`. The map is tiled one band of blocks
    /// (`TILE x BLOCK` rows) at a time, each band's blocks added to every normal's
    /// running total in the order [`MapIrradiance::add_to`] adds them: the same sums
    /// as over the whole map's blocks at once, with a band's arrays in memory
    /// (16 bytes a pixel of it), not the whole map's.
    fn on(probe: &Probe, domain: Domain, dirs: &[DVec3]) -> Vec<f64> {
        let geometry = PixelGeometry::new(probe);
        let mut totals = vec![0.0; dirs.len()];
        for y0 in (0..probe.height).step_by(TILE * BLOCK) {
            let band = Self::band(probe, &geometry, domain, y0..(y0 + TILE * BLOCK).min(probe.height));
            totals.par_iter_mut().zip(dirs).for_each(|(total, n)| *total = band.add_to(*total, *n));
        }
        totals
    }

    /// The tiles and blocks of pixel rows `band` (whole bands of blocks, or the last).
    fn band(probe: &Probe, geometry: &PixelGeometry, domain: Domain, band: std::ops::Range<usize>) -> Self {
        let rows: Vec<TileRow> = band
            .clone()
            .into_par_iter()
            .step_by(TILE)
            .map(|ty| {
                let rows = ty..(ty + TILE).min(band.end);
                // Capacity for every pixel of the band (and padding): no regrowth.
                let capacity = rows.len() * probe.width + LANES * probe.width.div_ceil(TILE);
                let mut row = TileRow {
                    tiles: Vec::new(),
                    e: Vec::with_capacity(capacity),
                    wx: Vec::with_capacity(capacity),
                    wy: Vec::with_capacity(capacity),
                    wz: Vec::with_capacity(capacity),
                };
                let mut members: Vec<(f64, DVec3)> = Vec::with_capacity(TILE * TILE);
                for tx in (0..probe.width).step_by(TILE) {
                    members.clear();
                    for y in rows.clone() {
                        for x in tx..(tx + TILE).min(probe.width) {
                            let Some((dw, w)) = geometry.at(x, y) else { continue };
                            let energy = crate::probe::pixel_luminance(probe.pixel(x, y)) * dw;
                            if energy > 0.0 && domain.contains(w) {
                                members.push((energy, w));
                            }
                        }
                    }
                    row.push_tile(&members, tx / TILE);
                }
                row
            })
            .collect();
        let blocks = blocks_of(&rows, probe.width.div_ceil(TILE));
        MapIrradiance { rows, blocks }
    }

    /// `total` plus these blocks' share of `E(n)`, block by block.
    fn add_to(&self, mut total: f64, n: DVec3) -> f64 {
        for block in &self.blocks {
            match block.cone.side(n) {
                Side::Above => total += n.dot(block.moment),
                Side::Below => {}
                Side::Across => {
                    for (r, tiles) in &block.parts {
                        let row = &self.rows[*r];
                        for t in &row.tiles[tiles.clone()] {
                            total += row.tile_irradiance(t, n);
                        }
                    }
                }
            }
        }
        total
    }
}

/// The blocks over `rows` of tiles, `columns` tiles wide: each band of `BLOCK` rows
/// of tiles cut every `BLOCK` columns (tiles are in column order within a row).
fn blocks_of(rows: &[TileRow], columns: usize) -> Vec<Block> {
    let mut blocks = Vec::new();
    for band in (0..rows.len()).step_by(BLOCK) {
        for bx in (0..columns).step_by(BLOCK) {
            let parts: Vec<(usize, std::ops::Range<usize>)> = (band..(band + BLOCK).min(rows.len()))
                .map(|r| {
                    let tiles = &rows[r].tiles;
                    let start = tiles.partition_point(|t| t.column < bx);
                    let end = tiles.partition_point(|t| t.column < bx + BLOCK);
                    (r, start..end)
                })
                .filter(|(_, tiles)| !tiles.is_empty())
                .collect();
            if parts.is_empty() {
                continue;
            }
            let members = || parts.iter().flat_map(|(r, tiles)| rows[*r].tiles[tiles.clone()].iter());
            let moment: DVec3 = members().map(|t| t.moment).sum();
            let sum_axes: DVec3 = members().map(|t| t.cone.axis).sum();
            let axis = if sum_axes.length() > 0.0 { sum_axes.normalize() } else { members().next().unwrap().cone.axis };
            blocks.push(Block { moment, cone: Cone::holding(axis, members().map(|t| t.cone)), parts });
        }
    }
    blocks
}

impl TileRow {
    fn push_tile(&mut self, members: &[(f64, DVec3)], column: usize) {
        if members.is_empty() {
            return;
        }
        let moment: DVec3 = members.iter().map(|&(e, w)| e * w).sum();
        let sum_w: DVec3 = members.iter().map(|&(_, w)| w).sum();
        let axis = if sum_w.length() > 0.0 { sum_w.normalize() } else { members[0].1 };
        let cone = Cone::around(axis, members.iter().map(|&(_, w)| w));
        let start = self.e.len();
        for &(e, w) in members {
            self.e.push(e as f32);
            self.wx.push(w.x as f32);
            self.wy.push(w.y as f32);
            self.wz.push(w.z as f32);
        }
        // Zero padding to a whole number of lanes adds nothing to any sum.
        let end = self.e.len().next_multiple_of(LANES);
        for v in [&mut self.e, &mut self.wx, &mut self.wy, &mut self.wz] {
            v.resize(end, 0.0);
        }
        self.tiles.push(Tile { moment, pixels: start..end, cone, column });
    }

    /// Tile `t`'s share of `E(n)`: `n . M` or 0 where its cone is on one side, else
    /// its pixels summed.
    fn tile_irradiance(&self, t: &Tile, n: DVec3) -> f64 {
        match t.cone.side(n) {
            Side::Above => n.dot(t.moment),
            Side::Below => 0.0,
            Side::Across => {
                let r = t.pixels.clone();
                clamped_cosine_sum(&self.e[r.clone()], &self.wx[r.clone()], &self.wy[r.clone()], &self.wz[r], n)
            }
        }
    }
}

/// `sum_i e_i max(0, n . w_i)`, written with 8 independent f32 lanes so that the
/// compiler vectorises it (a single running float sum cannot be reordered), each
/// block of 4096 terms added into an f64 total.
fn clamped_cosine_sum(e: &[f32], wx: &[f32], wy: &[f32], wz: &[f32], n: DVec3) -> f64 {
    let (nx, ny, nz) = (n.x as f32, n.y as f32, n.z as f32);
    let mut total = 0.0f64;
    for start in (0..e.len()).step_by(4096) {
        let end = (start + 4096).min(e.len());
        let mut acc = [0.0f32; LANES];
        let lanes = e[start..end]
            .chunks_exact(LANES)
            .zip(wx[start..end].chunks_exact(LANES))
            .zip(wy[start..end].chunks_exact(LANES).zip(wz[start..end].chunks_exact(LANES)));
        for ((e8, x8), (y8, z8)) in lanes {
            for k in 0..LANES {
                acc[k] += e8[k] * (nx * x8[k] + ny * y8[k] + nz * z8[k]).max(0.0);
            }
        }
        total += acc.iter().map(|&v| v as f64).sum::<f64>();
    }
    total
}

/// A converged probe render and how it was made.
#[derive(Clone, Debug)]
pub struct Reference {
    pub render: Render,
    pub spp: u32,
    /// Whether it came from the cache (then `render.seconds` is the original render's time).
    pub cached: bool,
    /// The cache it came from or was stored in; `None` when there is none or storing failed.
    pub cache: Option<PathBuf>,
    /// For a [`converged_reference`](super::converge::converged_reference): why its
    /// samples stopped; `None` for a fixed count.
    pub stopped: Option<super::converge::Stopped>,
}

/// The reference cache directory: `$PROBECUT_CACHE_DIR`, else `$XDG_CACHE_HOME/probecut`,
/// else `~/.cache/probecut`; `None` if none can be named.
pub fn default_cache_dir() -> Option<PathBuf> {
    let var = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty()).map(PathBuf::from);
    var("PROBECUT_CACHE_DIR")
        .or_else(|| var("XDG_CACHE_HOME").map(|d| d.join("probecut")))
        .or_else(|| var("HOME").map(|d| d.join(".cache").join("probecut")))
}

/// The cache keys of one probe, scene and seed: the probe's pixels are hashed once,
/// not once a round.
#[derive(Clone)]
pub(super) struct ReferenceKeys {
    #[allow(deprecated)]
    base: std::hash::SipHasher,
    seed: u64,
}

impl ReferenceKeys {
    pub(super) fn new(probe: &Probe, scene: &Scene, seed: u64) -> Self {
        // SipHash with fixed keys: stable for a given build. A change of Rust release
        // could change it, which only costs a cache miss.
        #[allow(deprecated)]
        let mut base = std::hash::SipHasher::new_with_keys(0x7072_6f62_6563_7574, CACHE_VERSION as u64);
        (probe.width, probe.height, probe.layout.name()).hash(&mut base);
        // The pixels through XXH3 first: SipHash took 4.7 ms of quarry's check and
        // about 40 ms of studio's, XXH3 a tenth of that; its 64 bits then join the key.
        base.write_u64(xxhash_rust::xxh3::xxh3_64(bytemuck::cast_slice(&probe.pixels)));
        scene.to_json().hash(&mut base);
        ReferenceKeys { base, seed }
    }

    /// The key of the reference of `spp` samples per pixel rendered at once (a
    /// fixed-count reference, a converged reference's first round).
    pub(super) fn of(&self, spp: u32) -> u64 {
        let mut h = self.base.clone();
        (spp, self.seed).hash(&mut h);
        h.finish()
    }

    /// The key of the reference of `spp` samples grown by rounds to it
    /// ([`super::converge`]): the same points as [`ReferenceKeys::of`]'s, equal to it
    /// within f32 rounding but not bit for bit, so kept apart from it.
    pub(super) fn grown(&self, spp: u32) -> u64 {
        let mut h = self.base.clone();
        (spp, self.seed, "grown").hash(&mut h);
        h.finish()
    }
}

pub(super) fn cache_path(dir: &Path, key: u64) -> PathBuf {
    dir.join(format!("reference-{key:016x}.bin"))
}

/// Whether `name` is what [`cache_path`] names.
fn is_cache_file(name: &str) -> bool {
    name.strip_prefix("reference-")
        .and_then(|r| r.strip_suffix(".bin"))
        .is_some_and(|hex| hex.len() == 16 && hex.bytes().all(|b| b.is_ascii_hexdigit()))
}

/// The reference cache's size limit: the oldest references go beyond it.
pub const CACHE_MAX_BYTES: u64 = 256 << 20;

/// Remove the least recently written references of `dir` until the rest fit in
/// `max_bytes` (the newest is always kept). Only files of the cache's own naming
/// are touched; failures leave files in place (a full cache costs disk, not results).
pub fn prune_cache(dir: &Path, max_bytes: u64) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let mut files: Vec<(std::time::SystemTime, u64, PathBuf)> = entries
        .flatten()
        .filter(|e| is_cache_file(&e.file_name().to_string_lossy()))
        .filter_map(|e| {
            let m = e.metadata().ok()?;
            Some((m.modified().ok()?, m.len(), e.path()))
        })
        .collect();
    files.sort_by_key(|f| std::cmp::Reverse(f.0)); // newest first
    let mut total = 0u64;
    for (i, (_, len, path)) in files.iter().enumerate() {
        total = total.saturating_add(*len);
        if i > 0 && total > max_bytes {
            let _ = std::fs::remove_file(path);
        }
    }
}

/// Read a cached reference; anything unexpected is a miss. The layout is
/// [`store_reference`]'s: a header, the image, its noise, the hits, then each mark's
/// count and mean. The file's length is checked against what the header claims before
/// anything is read beyond it, and the marks must be the ones a render of `spp` keeps
/// ([`noise::marks`]), so that a continued reference always finds its half.
pub(super) fn load_reference(path: &Path, key: u64, scene: &Scene, spp: u32) -> Option<Render> {
    const HEADER: usize = 8 + 8 + 4 + 4 + 4 + 8 + 8 + 8 + 4;
    // Only a plain file: opening a FIFO put there would wait for a writer forever.
    let meta = std::fs::metadata(path).ok()?;
    if !meta.is_file() {
        return None;
    }
    let mut file = std::fs::File::open(path).ok()?;
    let mut header = [0u8; HEADER];
    std::io::Read::read_exact(&mut file, &mut header).ok()?;
    let u64_at = |b: &[u8], o: usize| u64::from_le_bytes(b[o..o + 8].try_into().unwrap());
    let u32_at = |b: &[u8], o: usize| u32::from_le_bytes(b[o..o + 4].try_into().unwrap());
    let (w, h) = (scene.camera.width, scene.camera.height);
    let at = noise::marks(0, spp);
    let fits = &header[..8] == CACHE_MAGIC
        && u64_at(&header, 8) == key
        && (u32_at(&header, 16) as usize, u32_at(&header, 20) as usize, u32_at(&header, 24)) == (w, h, spp)
        && u32_at(&header, HEADER - 4) as usize == at.len();
    let image_bytes = w.checked_mul(h)?.checked_mul(12)?;
    let expected =
        (2 * image_bytes + w * h).checked_add(at.len().checked_mul(4 + image_bytes)?)?.checked_add(HEADER)?;
    if !fits || meta.len() != expected as u64 {
        return None;
    }
    let (seconds, shadow_rays) = (f64::from_bits(u64_at(&header, 28)), u64_at(&header, 36));
    // The time plans the next rounds: a NaN or negative one would stop them or lift the budget.
    if !(seconds.is_finite() && seconds >= 0.0) {
        return None;
    }
    // NaN for "not measured"; anything else outside the range is not ours.
    let beta = match f64::from_bits(u64_at(&header, 44)) {
        b if b.is_nan() => None,
        b if (noise::BETA_RANGE.0..=noise::BETA_RANGE.1).contains(&b) => Some(b),
        _ => return None,
    };
    let mut bytes = Vec::with_capacity(expected - HEADER);
    std::io::Read::read_to_end(&mut file, &mut bytes).ok()?;
    if bytes.len() != expected - HEADER {
        return None;
    }
    let image_at = |o: usize| HdrImage {
        width: w,
        height: h,
        data: bytes[o..o + image_bytes]
            .chunks_exact(12)
            .map(|p| [0, 1, 2].map(|c| f32::from_le_bytes(p[4 * c..4 * c + 4].try_into().unwrap())))
            .collect(),
    };
    let (image, noise) = (image_at(0), image_at(image_bytes));
    let hits = 2 * image_bytes;
    let hit = bytes[hits..hits + w * h].iter().map(|&b| b != 0).collect();
    let mut marks = Vec::with_capacity(at.len());
    for (j, &samples) in at.iter().enumerate() {
        let o = hits + w * h + j * (4 + image_bytes);
        if u32_at(&bytes, o) != samples {
            return None;
        }
        marks.push(Mark { samples, mean: image_at(o + 4) });
    }
    Some(Render { image, noise, marks, beta, hit, shadow_rays, seconds })
}

pub(super) fn store_reference(path: &Path, key: u64, r: &Render, spp: u32) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    // Only over a plain file or nothing: `write_atomic` writes into a named pipe or a
    // link's target (right for a user's outputs), which for the cache would wait
    // for a reader forever or write outside it.
    if std::fs::symlink_metadata(path).is_ok_and(|m| !m.is_file()) {
        return Err(std::io::Error::other("the cache entry there is not a plain file"));
    }
    crate::output::write_atomic(path, |out| {
        out.write_all(CACHE_MAGIC)?;
        out.write_all(&key.to_le_bytes())?;
        out.write_all(&(r.image.width as u32).to_le_bytes())?;
        out.write_all(&(r.image.height as u32).to_le_bytes())?;
        out.write_all(&spp.to_le_bytes())?;
        out.write_all(&r.seconds.to_bits().to_le_bytes())?;
        out.write_all(&r.shadow_rays.to_le_bytes())?;
        out.write_all(&r.beta.unwrap_or(f64::NAN).to_bits().to_le_bytes())?;
        out.write_all(&(r.marks.len() as u32).to_le_bytes())?;
        for p in r.image.data.iter().chain(&r.noise.data) {
            out.write_all(bytemuck::cast_slice(p))?;
        }
        out.write_all(&r.hit.iter().map(|&h| h as u8).collect::<Vec<_>>())?;
        for mark in &r.marks {
            out.write_all(&mark.samples.to_le_bytes())?;
            for p in &mark.mean.data {
                out.write_all(bytemuck::cast_slice(p))?;
            }
        }
        Ok(())
    })
}

/// Store `render` in the cache `dir` under `key` and keep the cache within its limit;
/// the directory it went to, or `None` with a note when it could not be written.
pub(super) fn cache_reference(
    dir: &Path,
    key: u64,
    render: &Render,
    spp: u32,
    notes: &mut Vec<String>,
) -> Option<PathBuf> {
    match store_reference(&cache_path(dir, key), key, render, spp) {
        Ok(()) => {
            prune_cache(dir, CACHE_MAX_BYTES);
            Some(dir.to_path_buf())
        }
        Err(e) => {
            notes.push(format!("could not cache the reference in {}: {e:#}", dir.display()));
            None
        }
    }
}

/// The reference for `scene` under `probe` at `spp` samples per pixel, rounded up to a
/// power of two or three times one (where its noise estimate holds: `render::noise`;
/// [`Reference::spp`] says what it took): from `cache_dir` if there, else rendered
/// (and stored there). A cache that cannot be written is reported in `notes`.
pub fn reference(
    probe: &Probe,
    scene: &Scene,
    spp: u32,
    seed: u64,
    cache_dir: Option<&Path>,
    progress: &Progress,
    notes: &mut Vec<String>,
) -> Reference {
    reference_keyed(probe, scene, spp, &ReferenceKeys::new(probe, scene, seed), &mut None, cache_dir, progress, notes)
}

/// [`reference`] with the probe's cache keys made already (their seed is the
/// render's), rendered (on a miss) by the estimator in `estimator`, which is made
/// there if it is `None`: the map's sampling tables are then built once for all of a
/// converged reference's rounds.
#[allow(clippy::too_many_arguments)]
pub(super) fn reference_keyed<'a>(
    probe: &'a Probe,
    scene: &Scene,
    spp: u32,
    keys: &ReferenceKeys,
    estimator: &mut Option<ProbeEstimator<'a>>,
    cache_dir: Option<&Path>,
    progress: &Progress,
    notes: &mut Vec<String>,
) -> Reference {
    // At a count where the noise estimate holds (`noise`: off the ladder it runs high).
    let asked = spp;
    let spp = noise::ladder_at_or_above(asked);
    if spp != asked {
        notes.push(format!(
            "the reference's {asked} spp rounded up to {spp}: its noise is estimated at powers of two and three times them"
        ));
    }
    let key = keys.of(spp);
    if let Some(dir) = cache_dir
        && let Some(render) = load_reference(&cache_path(dir, key), key, scene, spp)
    {
        return Reference { render, spp, cached: true, cache: Some(dir.to_path_buf()), stopped: None };
    }
    progress.reset(&format!("reference ({spp} spp)"), scene.camera.height as u64);
    let r = render_probe(estimator, probe, scene, 0..spp, keys.seed, progress);
    let cache = cache_dir.and_then(|dir| cache_reference(dir, key, &r, spp, notes));
    Reference { render: r, spp, cached: false, cache, stopped: None }
}

/// `scene` under `probe` by the probe estimator in `estimator` (made there if it is
/// `None`, so that the map's sampling tables are built once): samples `samples` of
/// `seed`'s sequence (`0..spp` for a render of `spp`; a later range continues it).
pub(super) fn render_probe<'a>(
    estimator: &mut Option<ProbeEstimator<'a>>,
    probe: &'a Probe,
    scene: &Scene,
    samples: std::ops::Range<u32>,
    seed: u64,
    progress: &Progress,
) -> Render {
    let spp = samples.end;
    let estimator =
        estimator.get_or_insert_with(|| ProbeEstimator { environment: EnvironmentLight::new(probe), spp, seed });
    (estimator.spp, estimator.seed) = (spp, seed);
    if samples.start == 0 {
        render(scene, probe, &*estimator, progress)
    } else {
        render(scene, probe, &ProbeContinuation { estimator, from_spp: samples.start }, progress)
    }
}

/// Everything one check found.
#[derive(Clone, Debug)]
pub struct CheckReport {
    pub reference: Reference,
    pub lights: Render,
    pub image: ImageError,
    pub irradiance: IrradianceError,
    pub notes: Vec<String>,
}

/// Render `scene` under the lights and under the probe and compare.
pub fn check(
    probe: &Probe,
    lights: &[Light],
    scene: &Scene,
    spp: u32,
    seed: u64,
    cache_dir: Option<&Path>,
    progress: &Progress,
) -> CheckReport {
    let mut notes = Vec::new();
    let reference = reference(probe, scene, spp, seed, cache_dir, progress, &mut notes);
    compare(probe, lights, scene, reference, Domain::Sphere, progress, notes)
}

/// Render `scene` under the lights and compare with `reference`, a render of the
/// same scene under the whole map. The irradiance check compares the lights with
/// the part of the map inside `domain`: lights made for a hemisphere (`--hemisphere`,
/// `--cull-below`) aim at the light a scene on a ground plane can receive.
pub fn compare(
    probe: &Probe,
    lights: &[Light],
    scene: &Scene,
    reference: Reference,
    domain: Domain,
    progress: &Progress,
    notes: Vec<String>,
) -> CheckReport {
    let lights_render = render_lights(probe, lights, scene, progress);
    compare_rendered(probe, lights, lights_render, reference, domain, notes)
}

/// `scene` under `lights` (exact, no noise), as the check renders it.
pub fn render_lights(probe: &Probe, lights: &[Light], scene: &Scene, progress: &Progress) -> Render {
    progress.reset(&format!("{} lights", lights.len()), scene.camera.height as u64);
    render(scene, probe, &LightsEstimator { lights }, progress)
}

/// [`compare`] with the lights' render already made ([`render_lights`]).
pub fn compare_rendered(
    probe: &Probe,
    lights: &[Light],
    lights_render: Render,
    reference: Reference,
    domain: Domain,
    notes: Vec<String>,
) -> CheckReport {
    let r = &reference.render;
    let image = image_error(&lights_render.image, &r.image, &r.noise, &r.hit);
    let irradiance = irradiance_error_in(probe, lights, 300, domain);
    CheckReport { reference, lights: lights_render, image, irradiance, notes }
}

/// [`compare`] for compact sources with the residual sky as a map: the test image is
/// the sources summed exactly plus the residual sky rendered by MIS at the reference's
/// samples (what
/// [`super::estimate::SourcesAndMapEstimator`] computes, by linearity in two renders, so that the
/// residual's render is cached like a reference: from `cache_dir` when there).
/// Its noise adds to the reference's in quadrature (independent renders), so the
/// noise figure reported is the two together.
#[allow(clippy::too_many_arguments)]
pub fn compare_with_residual(
    probe: &Probe,
    sources: &[Light],
    residual: &Probe,
    scene: &Scene,
    reference: Reference,
    domain: Domain,
    cache_dir: Option<&Path>,
    progress: &Progress,
    mut notes: Vec<String>,
) -> CheckReport {
    let sky = self::reference(residual, scene, reference.spp, RESIDUAL_SEED, cache_dir, progress, &mut notes);
    let sources_render = render_lights(probe, sources, scene, progress);
    compare_sources_and_sky(probe, sources, sources_render, residual, reference, sky, domain, notes)
}

/// The test image of sources plus residual sky: the sources' exact render with the
/// residual's render added where camera rays hit (where they miss, both show the
/// probe, which the sources' render already does), and the residual's noise.
fn sources_and_sky(sources: &Render, sky: &Render) -> Render {
    let mut test = sources.clone();
    for (i, &hit) in test.hit.iter().enumerate() {
        if hit {
            test.image.data[i] = [0, 1, 2].map(|c| test.image.data[i][c] + sky.image.data[i][c]);
            test.noise.data[i] = sky.noise.data[i];
        }
    }
    test.shadow_rays += sky.shadow_rays;
    test
}

/// The error of sources plus residual sky (their renders summed) against `reference`,
/// the two renders' noise together in quadrature (they are independent).
pub fn sources_and_sky_error(sources: &Render, sky: &Render, reference: &Render) -> ImageError {
    test_image_error(&sources_and_sky(sources, sky), reference)
}

/// The error of a sources-plus-sky test image against `reference`, the noises together.
fn test_image_error(test: &Render, reference: &Render) -> ImageError {
    let mut noise = reference.noise.clone();
    for (n, t) in noise.data.iter_mut().zip(&test.noise.data) {
        *n = [0, 1, 2].map(|c| n[c].hypot(t[c]));
    }
    image_error(&test.image, &reference.image, &noise, &reference.hit)
}

/// [`compare_with_residual`] with the sources' render and the residual's made already
/// (`render::converge::converged_with_residual` grows the residual with the reference).
#[allow(clippy::too_many_arguments)]
pub fn compare_sources_and_sky(
    probe: &Probe,
    sources: &[Light],
    sources_render: Render,
    residual: &Probe,
    reference: Reference,
    sky: Reference,
    domain: Domain,
    mut notes: Vec<String>,
) -> CheckReport {
    let mut test = sources_and_sky(&sources_render, &sky.render);
    // The time this check spent: a cached residual cost nothing now (its first time is noted).
    if !sky.cached {
        test.seconds += sky.render.seconds;
    }
    let image = test_image_error(&test, &reference.render);
    let irradiance = irradiance_error_with_residual(probe, sources, residual, 300, domain);
    notes.push(format!(
        "the test image is the sources ({} lights) plus the residual sky map at {} spp{}; the noise figures are the reference's and that render's together",
        sources.len(),
        sky.spp,
        if sky.cached {
            format!(" (from the cache; its first render took {:.1} s)", sky.render.seconds)
        } else {
            String::new()
        }
    ));
    CheckReport { reference, lights: test, image, irradiance, notes }
}

/// The residual's samples are drawn independently of the reference's.
pub const RESIDUAL_SEED: u64 = 0x5eed_5a11;

/// The smallest of 1%, 2%, 5%, 10%, ... at or above the 99th percentile of `errors`,
/// so that a few outliers do not wash out the map.
pub fn error_scale(errors: &[Option<f64>]) -> f64 {
    let mut v: Vec<f64> = errors.iter().flatten().copied().filter(|e| e.is_finite()).collect();
    if v.is_empty() {
        return 0.01;
    }
    v.sort_by(f64::total_cmp);
    let p99 = v[((v.len() - 1) as f64 * 0.99) as usize];
    let mut scale = 0.01;
    for step in [2.0, 2.5, 2.0].iter().cycle() {
        if scale >= p99 || scale > 1e6 {
            break;
        }
        scale *= step;
    }
    scale
}

/// reference | lights | relative error map (with its scale), side by side; both
/// renders tone-mapped with the reference's exposure.
pub fn composite(report: &CheckReport, exposure: Option<f64>) -> Picture {
    let r = &report.reference.render;
    let exposure = exposure.unwrap_or_else(|| r.image.auto_exposure(Some(&r.hit)));
    let (errors, _) = relative_errors(&report.lights.image, &r.image, &r.hit);
    // Small check images are enlarged (by whole pixels) to at least 192 rows.
    let zoom = 192usize.div_ceil(r.image.height).max(1);
    let map = heat_map(r.image.width, r.image.height, &errors, error_scale(&errors), zoom);
    let gap = 4;
    let (w, h) = (r.image.width * zoom, r.image.height * zoom);
    let mut pic = Picture::new(2 * (w + gap) + map.width, h.max(map.height), [0, 0, 0]);
    pic.blit(&r.image.to_picture(exposure).upscale(zoom), 0, 0);
    pic.blit(&report.lights.image.to_picture(exposure).upscale(zoom), w + gap, 0);
    pic.blit(&map, 2 * (w + gap), 0);
    pic
}

#[cfg(test)]
mod cache_tests {
    use super::*;

    #[test]
    fn the_cache_keeps_the_newest_references_within_its_limit() {
        let dir = tempfile::tempdir().unwrap();
        let now = std::time::SystemTime::now();
        for k in 0..5u64 {
            let p = cache_path(dir.path(), k);
            std::fs::write(&p, vec![0u8; 1000]).unwrap();
            let f = std::fs::File::options().write(true).open(&p).unwrap();
            f.set_modified(now - std::time::Duration::from_secs(100 - k)).unwrap();
        }
        std::fs::write(dir.path().join("notes.txt"), vec![0u8; 5000]).unwrap();
        prune_cache(dir.path(), 2500);
        let kept: Vec<bool> = (0..5).map(|k| cache_path(dir.path(), k).exists()).collect();
        assert_eq!(kept, [false, false, false, true, true], "the two newest fit in 2500 bytes");
        assert!(dir.path().join("notes.txt").exists(), "other files are not the cache's");
    }
}

#[cfg(test)]
mod irradiance_tests {
    use super::*;

    /// The tiled irradiance equals the plain per-pixel sum (f64) on every normal, and
    /// band by band is the same bits as the whole map's tiles at once,
    /// for both layouts and a hemisphere domain, on maps small and large enough for
    /// whole blocks of tiles to be decided at once (counted: the test can fail).
    #[test]
    fn tiled_map_irradiance_is_the_per_pixel_sum() {
        use crate::synthetic::sky_with_suns;
        let mut blocks_decided = 0;
        for probe in [
            sky_with_suns(crate::probe::Layout::LatLong, 200, 100, 0.3, &[(120, 30, 500.0), (10, 90, 50.0)]),
            sky_with_suns(crate::probe::Layout::Angular, 120, 120, 0.3, &[(70, 40, 500.0)]),
            sky_with_suns(crate::probe::Layout::LatLong, 1024, 512, 0.3, &[(700, 100, 5000.0)]),
            // Taller than a band, not a whole number of bands (300 = 2 x 128 + 44).
            sky_with_suns(crate::probe::Layout::LatLong, 600, 300, 0.3, &[(400, 260, 800.0)]),
            sky_with_suns(crate::probe::Layout::Angular, 512, 512, 0.3, &[(300, 200, 5000.0)]),
        ] {
            for domain in [Domain::Sphere, Domain::Hemisphere(DVec3::new(0.2, 1.0, 0.1).normalize())] {
                let geometry = PixelGeometry::new(&probe);
                let whole = MapIrradiance::band(&probe, &geometry, domain, 0..probe.height);
                blocks_decided += fibonacci_sphere(97)
                    .iter()
                    .flat_map(|&n| whole.blocks.iter().map(move |b| b.cone.side(n)))
                    .filter(|side| !matches!(side, Side::Across))
                    .count();
                let banded = MapIrradiance::on(&probe, domain, &fibonacci_sphere(97));
                for (n, got) in fibonacci_sphere(97).into_iter().zip(banded) {
                    // Band by band, the same sums in the same order as all at once.
                    assert_eq!(got.to_bits(), whole.add_to(0.0, n).to_bits(), "{n:?}");
                    let mut exact = 0.0;
                    for y in 0..probe.height {
                        for x in 0..probe.width {
                            if let Some((dw, w)) = geometry.at(x, y)
                                && domain.contains(w)
                            {
                                exact += crate::probe::pixel_luminance(probe.pixel(x, y)) * dw * n.dot(w).max(0.0);
                            }
                        }
                    }
                    assert!((got - exact).abs() <= 1e-5 * exact.max(1e-9), "{n:?}: {got} vs {exact}");
                }
            }
        }
        assert!(blocks_decided > 1000, "{blocks_decided}");
    }
}
