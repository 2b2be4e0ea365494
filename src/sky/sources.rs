//! Compact bright sources (the sun, a few lamps) cut out of a probe, and the
//! residual sky left behind.
//!
//! **Candidates.** A pixel is a candidate when its luminance exceeds
//! `threshold x` a smooth local background: the probe's luminance is binned on a
//! coarse 64 x 32 lat-long grid (5.6 degree cells, whatever the probe's layout), each
//! cell takes the median of its pixels, and the background of a cell is the median
//! of its 3 x 3 neighbourhood (wrapping the seam, joining across the poles). A sun
//! or a lamp covers a small part of a cell and leaves the medians alone; a large
//! bright region (a window, an overcast sky) raises its own background and is
//! never a candidate.
//!
//! **Regions.** Candidates are joined into connected regions on the sphere: two
//! candidates are neighbours when their directions are within 1.5 pixel pitches
//! (the largest distance between the centres of neighbouring pixels is sqrt 2
//! pitches), so regions wrap across the lat-long seam, join across the poles and
//! across an angular map's rim, with no special case.
//!
//! **Sky level.** Each region's sky is the per-channel median of a ring of
//! non-candidate pixels around it (inner radius twice the region's, plus two
//! pitches; at least a degree wide). The region then grows over every connected
//! pixel above `threshold x` that sky (so a source keeps all its bright pixels,
//! and a large bright area, whose inside its own background hides, is one large
//! region rather than pieces of its edge), and its ring is measured again. A
//! region is a source when its peak luminance exceeds `threshold x` that sky, its
//! pixels cover at most `max_solid_angle` (0.1% of the sphere by default, a
//! 7.3-degree disc: interiors give their lamps or nothing, never a window or a
//! large dim region) and it carries at least `min_share` of the probe's energy.
//! Regions are taken brightest first and never share a pixel.
//!
//! **A source** (CONVENTIONS section 3): power `sum_p (L_p - sky) dw_p` per channel
//! in f64; direction the energy centroid of the excess luminance
//! `sum_p (Y_p - Y_sky) dw_p w_p`, normalised; angular diameter from its solid angle
//! as a disc, `omega = 2 pi (1 - cos(theta / 2))`, where omega is the power over
//! the disc's radiance, fitted (least squares over each pixel's covered fraction of
//! a disc at the centroid) because a 0.53-degree sun is one or two pixels of a 1k
//! map and the plain pixel count would make it twice as wide. A source smaller
//! than its pixels can resolve (a sun on the corner of four 0.35-degree pixels fits
//! any disc up to 1.2 degrees) reports the range of sizes its pixels allow
//! ([`DiscFit`]) and takes `unresolved_diameter` (the sun's) when inside it.
//!
//! **The residual** is the probe with every source pixel replaced by its source's
//! sky level (stored as f32, and the power computed against that stored value), so
//! that `residual + sources = probe` to f64 rounding.
//!
//! **Clipped suns.** The brightest spot is flagged when it saturates half floats
//! (65504), when it is a plateau (4 or more connected pixels within 3% of the
//! brightest value, at 2 to `sun_min_ratio` times its sky, no larger than
//! `max_solid_angle`: a smooth sky's broad maximum is no plateau), or when it is a
//! spot 5 to `sun_min_ratio` times its sky (an unclipped sun is 1e4 to 1e6 times a
//! clear sky; the clipped suns of the shared probes are 9 to 159 times theirs).
//! The flag is a remark; [`restore_clipped_sun`] gives the sun a chosen power.
//!
//! The probe is expected to hold finite, non-negative radiance (as after
//! [`Probe::sanitize`]); the measurements are in `docs/sky.md`.

use crate::probe::{Layout, PixelGeometry, Probe, luminance, pixel_luminance};
use glam::DVec3;
use std::collections::{HashMap, HashSet};
use std::f64::consts::PI;

/// What counts as a compact source.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// A source's pixels exceed `threshold x` the background, and its peak exceeds
    /// `threshold x` the sky of its ring. 20 finds the unclipped suns and the lamps
    /// of the shared interiors while a clear blue sky's brightest parts stay well
    /// below it (see `docs/sky.md`).
    pub threshold: f64,
    /// The largest solid angle (sr) a source's pixels may cover: 0.1% of the sphere
    /// (0.0126 sr, a disc 7.3 degrees across). The sun with its aureole and the
    /// shared interiors' lamps stay well inside it (under 2 degrees); the windows of
    /// newport_loft (15 to 18 degrees) and grace's window groups (10 to 14) do not.
    pub max_solid_angle: f64,
    /// The smallest share of the probe's luminance energy a source may carry (1%):
    /// fainter spots (the dozens of small lamps and window panes of the shared
    /// interiors) are not worth a light of their own and stay in the residual.
    pub min_share: f64,
    /// A sun fewer times brighter than its sky than this is flagged as clipped (1000).
    pub sun_min_ratio: f64,
    /// The diameter (degrees) given to a source too small for its pixels to tell
    /// its size, when the pixels allow it: the sun's 0.53.
    pub unresolved_diameter: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            threshold: 20.0,
            max_solid_angle: 0.001 * 4.0 * PI,
            min_share: 0.01,
            sun_min_ratio: 1000.0,
            unresolved_diameter: 0.53,
        }
    }
}

/// One compact source.
#[derive(Clone, Debug)]
pub struct Source {
    /// Unit direction towards the source (probe frame).
    pub direction: DVec3,
    /// `sum (L - sky) dw` per channel: a distant light's `L` (irradiance at normal incidence).
    pub power: [f64; 3],
    /// Luminance of `power`.
    pub energy: f64,
    /// `energy` over the probe's luminance energy.
    pub share: f64,
    /// The sky level (radiance) subtracted, and written into the residual.
    pub sky: [f32; 3],
    /// Largest luminance of its pixels.
    pub peak: f64,
    /// Disc-equivalent solid angle (sr): the power over the fitted disc radiance.
    pub solid_angle: f64,
    /// Full angular diameter (radians) of the disc of that solid angle.
    pub angular_diameter: f64,
    /// How well the pixels determine the size.
    pub disc: DiscFit,
    /// Indices (`y * width + x`) of its pixels.
    pub pixels: Vec<usize>,
    /// Solid angle of its pixels (sr).
    pub pixel_solid_angle: f64,
}

/// A bright region that did not become a source, and why.
#[derive(Clone, Debug)]
pub struct Rejected {
    pub direction: DVec3,
    pub peak: f64,
    pub pixel_solid_angle: f64,
    pub reason: String,
}

/// A brightest spot that looks clipped.
#[derive(Clone, Debug)]
pub struct Clipped {
    pub direction: DVec3,
    /// Index of its brightest pixel.
    pub pixel: usize,
    pub peak: f64,
    /// Luminance of the sky around it.
    pub sky: f64,
    /// `peak / sky`.
    pub ratio: f64,
    /// Connected pixels at the brightest value (within 3%).
    pub plateau_pixels: usize,
    /// The source it became, if any (index into `sources`).
    pub source: Option<usize>,
    pub reason: String,
}

/// A probe split into compact sources and the residual sky.
#[derive(Clone, Debug)]
pub struct Extraction {
    /// Brightest (by energy) first.
    pub sources: Vec<Source>,
    /// The probe with each source's pixels set to its sky level.
    pub residual: Probe,
    /// The threshold used.
    pub threshold: f64,
    /// The probe's `sum L dw` per channel.
    pub probe_power: [f64; 3],
    /// Power added by [`restore_clipped_sun`] (zero otherwise): residual + sources = probe + added.
    pub added: [f64; 3],
    pub rejected: Vec<Rejected>,
    pub clipped: Option<Clipped>,
    /// Why there is no source, when there is none.
    pub none_reason: Option<String>,
}

impl Extraction {
    /// Sum of the sources' powers per channel.
    pub fn sources_power(&self) -> [f64; 3] {
        self.sources.iter().fold([0.0; 3], |a, s| [a[0] + s.power[0], a[1] + s.power[1], a[2] + s.power[2]])
    }

    /// The residual sky's `sum L dw` per channel, from the books: `probe_power + added
    /// - sources_power()` (equal to summing the residual's pixels, to rounding; taken
    /// this way, `sources + residual = probe + added` holds exactly and no pass over
    /// the pixels is made). The one value the conversion, the outputs and
    /// [`Restore::SkyRatio`] use.
    pub fn residual_power(&self) -> [f64; 3] {
        let s = self.sources_power();
        [0, 1, 2].map(|c| self.probe_power[c] + self.added[c] - s[c])
    }

    /// One line per finding, for the user.
    pub fn summary(&self) -> Vec<String> {
        let mut lines =
            vec![format!("{} compact source(s) above {} x the surrounding sky", self.sources.len(), self.threshold)];
        for (i, s) in self.sources.iter().enumerate() {
            lines.push(format!(
                "source {}: {:.2}% of the energy, {:.3} degrees across, towards ({:.4}, {:.4}, {:.4}), peak {:.4} over a sky of {:.4}",
                i + 1,
                100.0 * s.share,
                s.angular_diameter.to_degrees(),
                s.direction.x,
                s.direction.y,
                s.direction.z,
                s.peak,
                luminance(s.sky.map(f64::from))
            ));
        }
        lines.extend(self.none_reason.iter().cloned());
        lines.extend(self.clipped.iter().map(|c| c.reason.clone()));
        lines
    }
}

/// Split `probe` into its compact sources and the residual sky (see the module header).
pub fn extract(probe: &Probe, options: &Options) -> Extraction {
    let geometry = PixelGeometry::new(probe);
    let probe_power = plain_power(probe, &geometry);
    let total_energy = luminance(probe_power);
    let background = Background::new(probe, &geometry);
    let threshold = options.threshold.max(1.0);
    let candidates = candidates(probe, &geometry, &background, threshold);
    let candidate_set: HashSet<usize> = candidates.iter().map(|c| c.0).collect();
    let regions = connected_regions(probe, &candidates);

    let mut sources = Vec::new();
    let mut rejected = Vec::new();
    // Brightest region first; a region another one grew over is part of it.
    let mut regions = regions;
    let peak_of = |r: &Vec<usize>| r.iter().map(|&i| pixel_luminance(probe.pixels[i])).fold(0.0, f64::max);
    regions.sort_by(|a, b| peak_of(b).total_cmp(&peak_of(a)));
    let mut claimed: HashSet<usize> = HashSet::new();
    for region in regions {
        if region.iter().any(|i| claimed.contains(i)) {
            continue;
        }
        let region = grow(probe, &geometry, &region, &candidate_set, &claimed, threshold, options.max_solid_angle);
        claimed.extend(region.iter().copied());
        match judge(probe, &geometry, &region, &candidate_set, total_energy, threshold, options) {
            Ok(s) => sources.push(s),
            Err(r) => rejected.push(r),
        }
    }
    sources.sort_by(|a, b| b.energy.total_cmp(&a.energy));
    rejected.sort_by(|a, b| b.peak.total_cmp(&a.peak));

    let mut residual = probe.clone();
    for s in &sources {
        s.pixels.iter().for_each(|&i| residual.pixels[i] = s.sky);
    }
    let clipped = find_clipped(probe, &geometry, &candidate_set, &sources, options);
    let none_reason = sources.is_empty().then(|| no_source_reason(&rejected, threshold));
    Extraction { sources, residual, threshold, probe_power, added: [0.0; 3], rejected, clipped, none_reason }
}

fn no_source_reason(rejected: &[Rejected], threshold: f64) -> String {
    match rejected.first() {
        None => format!("no compact source: no pixel is {threshold} times brighter than the sky around it"),
        Some(r) => format!("no compact source: the brightest candidate region was rejected ({})", r.reason),
    }
}

/// `sum L dw` per channel, rows in order.
fn plain_power(probe: &Probe, geometry: &PixelGeometry) -> [f64; 3] {
    let mut t = [0.0; 3];
    for y in 0..probe.height {
        for x in 0..probe.width {
            if let Some((dw, _)) = geometry.at(x, y) {
                let p = probe.pixel(x, y);
                (0..3).for_each(|c| t[c] += p[c] as f64 * dw);
            }
        }
    }
    t
}

/// Largest angular distance between the centres of neighbouring pixels, over
/// sqrt 2: the row step of a lat-long map (`pi / H`, the column step `2 pi / W`
/// being no larger at W = 2H), the radial step `2 pi / N` of an angular map (its
/// tangential step `2 sin(pi r) / (r N)` is at most that).
pub fn pixel_pitch(probe: &Probe) -> f64 {
    match probe.layout {
        Layout::LatLong => (PI / probe.height as f64).max(2.0 * PI / probe.width as f64),
        Layout::Angular => 2.0 * PI / probe.width.min(probe.height) as f64,
    }
}

/// The coarse lat-long background of the module header.
struct Background {
    /// Smoothed (3 x 3 median) cell medians, `row * COLS + col`.
    level: Vec<f64>,
}

const BG_COLS: usize = 64;
const BG_ROWS: usize = 32;

impl Background {
    fn new(probe: &Probe, geometry: &PixelGeometry) -> Self {
        // Sample every `stride`-th pixel per axis: a few hundred per cell is plenty for a median.
        let target = (BG_COLS * BG_ROWS * 512) as f64;
        let stride = (((probe.width * probe.height) as f64 / target).sqrt().floor() as usize).max(1);
        let mut bins: Vec<Vec<f32>> = vec![Vec::new(); BG_COLS * BG_ROWS];
        for y in (0..probe.height).step_by(stride) {
            for x in (0..probe.width).step_by(stride) {
                if let Some((_, d)) = geometry.at(x, y) {
                    bins[cell(d)].push(pixel_luminance(probe.pixel(x, y)) as f32);
                }
            }
        }
        let medians: Vec<Option<f64>> = bins.iter_mut().map(|b| median(b)).collect();
        let all: Vec<f32> = medians.iter().flatten().map(|&v| v as f32).collect();
        let fallback = median(&mut all.clone()).unwrap_or(0.0);
        let level = (0..BG_ROWS * BG_COLS)
            .map(|c| {
                let mut around: Vec<f32> =
                    neighbourhood(c).into_iter().filter_map(|n| medians[n]).map(|v| v as f32).collect();
                median(&mut around).unwrap_or(fallback)
            })
            .collect();
        Background { level }
    }

    fn at(&self, d: DVec3) -> f64 {
        self.level[cell(d)]
    }
}

/// The background cell of direction `d`.
fn cell(d: DVec3) -> usize {
    let (x, y) = Layout::LatLong.pixel_of(d, BG_COLS, BG_ROWS);
    y * BG_COLS + x
}

/// The 3 x 3 cells around cell `c`: columns wrap; beyond a pole the row continues
/// on the opposite meridian.
fn neighbourhood(c: usize) -> Vec<usize> {
    let (cx, cy) = ((c % BG_COLS) as i64, (c / BG_COLS) as i64);
    let mut out = Vec::with_capacity(9);
    for dy in -1..=1 {
        for dx in -1..=1 {
            let (mut x, mut y) = (cx + dx, cy + dy);
            if y < 0 || y >= BG_ROWS as i64 {
                y = if y < 0 { 0 } else { BG_ROWS as i64 - 1 };
                x += BG_COLS as i64 / 2;
            }
            out.push(y as usize * BG_COLS + x.rem_euclid(BG_COLS as i64) as usize);
        }
    }
    out
}

/// Median (the upper one of an even count), `None` when empty.
fn median(v: &mut [f32]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    let (_, m, _) = v.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    Some(*m as f64)
}

/// `(pixel index, direction)` of every pixel brighter than `threshold x` its background.
fn candidates(probe: &Probe, geometry: &PixelGeometry, bg: &Background, threshold: f64) -> Vec<(usize, DVec3)> {
    use rayon::prelude::*;
    let rows: Vec<Vec<(usize, DVec3)>> = (0..probe.height)
        .into_par_iter()
        .map(|y| {
            let mut out = Vec::new();
            for x in 0..probe.width {
                let Some((_, d)) = geometry.at(x, y) else { continue };
                let lum = pixel_luminance(probe.pixel(x, y));
                // A black background makes every lit pixel a candidate; the ring and
                // share tests sort them out.
                if lum > threshold * bg.at(d) && lum > 0.0 {
                    out.push((y * probe.width + x, d));
                }
            }
            out
        })
        .collect();
    rows.into_iter().flatten().collect()
}

/// Candidates joined on the sphere (see the module header), each region as the
/// list of its pixel indices, in a deterministic order.
fn connected_regions(probe: &Probe, candidates: &[(usize, DVec3)]) -> Vec<Vec<usize>> {
    let reach = 1.5 * pixel_pitch(probe);
    // Chord length of that angle; a hash grid of cubes of that side finds the pairs.
    let chord = 2.0 * (0.5 * reach).sin();
    let key = |d: DVec3| ((d.x / chord).floor() as i64, (d.y / chord).floor() as i64, (d.z / chord).floor() as i64);
    let mut grid: HashMap<(i64, i64, i64), Vec<usize>> = HashMap::new();
    for (i, c) in candidates.iter().enumerate() {
        grid.entry(key(c.1)).or_default().push(i);
    }
    let mut parent: Vec<usize> = (0..candidates.len()).collect();
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for (i, c) in candidates.iter().enumerate() {
        let (kx, ky, kz) = key(c.1);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let Some(cell) = grid.get(&(kx + dx, ky + dy, kz + dz)) else { continue };
                    for &j in cell {
                        if j < i && (candidates[j].1 - c.1).length() <= chord {
                            let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                            parent[a.max(b)] = a.min(b);
                        }
                    }
                }
            }
        }
    }
    let mut regions: Vec<Vec<usize>> = Vec::new();
    let mut slot: HashMap<usize, usize> = HashMap::new();
    for (i, c) in candidates.iter().enumerate() {
        let root = find(&mut parent, i);
        let k = *slot.entry(root).or_insert_with(|| {
            regions.push(Vec::new());
            regions.len() - 1
        });
        regions[k].push(c.0);
    }
    regions
}

/// The pixels (index, direction) carrying light whose directions ([`PixelGeometry::at`])
/// lie within `radius` of `centre`.
fn pixels_within(probe: &Probe, geometry: &PixelGeometry, centre: DVec3, radius: f64) -> Vec<(usize, DVec3)> {
    let (w, h) = (probe.width, probe.height);
    let cos_r = radius.min(PI).cos();
    let mut out = Vec::new();
    let mut visit = |x: usize, y: usize| {
        if let Some((_, d)) = geometry.at(x, y)
            && d.dot(centre) >= cos_r
        {
            out.push((y * w + x, d));
        }
    };
    match probe.layout {
        Layout::LatLong => {
            let theta = centre.y.clamp(-1.0, 1.0).acos();
            let row = |t: f64| (t / PI * h as f64).floor();
            let y0 = row(theta - radius).max(0.0) as usize;
            let y1 = (row(theta + radius) as usize).min(h - 1);
            let pole = theta - radius <= 0.0 || theta + radius >= PI;
            let half = if pole { PI } else { (radius.sin() / theta.sin()).min(1.0).asin() };
            // Two columns of margin for the pixel widths.
            let span = (half / (2.0 * PI) * w as f64).ceil() as i64 + 2;
            let (cx, _) = Layout::LatLong.pixel_of(centre, w, h);
            for y in y0..=y1 {
                if 2 * span + 1 >= w as i64 {
                    (0..w).for_each(|x| visit(x, y));
                } else {
                    (-span..=span).for_each(|dx| visit((cx as i64 + dx).rem_euclid(w as i64) as usize, y));
                }
            }
        }
        Layout::Angular => {
            let alpha = (-centre.z).clamp(-1.0, 1.0).acos();
            let (mut x0, mut y0, mut x1, mut y1) = (0.0f64, 0.0f64, w as f64, h as f64);
            if alpha + radius < PI - 1e-9 {
                // The cap misses the rim (+Z): its image is the inside of its boundary's image.
                let (t1, t2) = centre.any_orthonormal_pair();
                let (s, c) = radius.sin_cos();
                let pts: Vec<(f64, f64)> = (0..64)
                    .map(|k| {
                        let a = 2.0 * PI * k as f64 / 64.0;
                        let d = centre * c + (t1 * a.cos() + t2 * a.sin()) * s;
                        Layout::Angular.position_of(d, w, h)
                    })
                    .chain(std::iter::once(Layout::Angular.position_of(centre, w, h)))
                    .collect();
                // Sixty-four boundary points bound the curve to within a few pixels: margin 3.
                x0 = pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min) - 3.0;
                x1 = pts.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max) + 3.0;
                y0 = pts.iter().map(|p| p.1).fold(f64::INFINITY, f64::min) - 3.0;
                y1 = pts.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max) + 3.0;
            }
            let clamp = |v: f64, n: usize| (v.max(0.0) as usize).min(n);
            // A cap around the rim holds only directions at alpha >= alpha_c - radius,
            // i.e. radii r >= r_min: per row, skip the columns inside that circle.
            let r_min = if alpha + radius < PI - 1e-9 { 0.0 } else { ((alpha - radius) / PI).max(0.0) };
            for y in clamp(y0, h)..clamp(y1.ceil(), h) {
                let b = 1.0 - 2.0 * (y as f64 + 0.5) / h as f64;
                let inner = (r_min * r_min - b * b).max(0.0).sqrt();
                // Columns whose |a| < inner, less a pixel of margin, cannot be in the cap:
                // visit the two runs outside it.
                let cut = inner - 2.0 / w as f64;
                let (lo, hi) = (clamp(x0, w), clamp(x1.ceil(), w));
                if cut <= 0.0 {
                    (lo..hi).for_each(|x| visit(x, y));
                } else {
                    // |a| >= cut  <=>  x <= (1 - cut) w/2 - 0.5  or  x >= (1 + cut) w/2 - 0.5.
                    let left = ((1.0 - cut) * 0.5 * w as f64 - 0.5).floor().max(-1.0) as i64;
                    let right = ((1.0 + cut) * 0.5 * w as f64 - 0.5).ceil().max(0.0) as usize;
                    (lo..hi.min((left + 1).max(0) as usize)).for_each(|x| visit(x, y));
                    (right.max(lo)..hi).for_each(|x| visit(x, y));
                }
            }
        }
    }
    out
}

/// Sky level of a region: the per-channel median of the non-candidate pixels in a
/// ring around `centre` (region radius `radius`), and the ring's pixel count.
fn ring_sky(
    probe: &Probe,
    geometry: &PixelGeometry,
    centre: DVec3,
    radius: f64,
    candidates: &HashSet<usize>,
) -> ([f32; 3], usize) {
    let pitch = pixel_pitch(probe);
    let inner = 2.0 * radius + 2.0 * pitch;
    let outer = inner + radius.max(3.0 * pitch).max(1f64.to_radians());
    let cos_inner = inner.cos();
    let ring: Vec<[f32; 3]> = pixels_within(probe, geometry, centre, outer)
        .into_iter()
        .filter(|(i, d)| d.dot(centre) <= cos_inner && !candidates.contains(i))
        .map(|(i, _)| probe.pixels[i])
        .collect();
    let mut sky = [0f32; 3];
    for (c, s) in sky.iter_mut().enumerate() {
        let mut v: Vec<f32> = ring.iter().map(|p| p[c]).collect();
        *s = median(&mut v).unwrap_or(0.0) as f32;
    }
    (sky, ring.len())
}

/// A region's plain luminance centroid (to place its ring) and its angular radius
/// about it (to its farthest pixel centre, plus half a pitch).
fn centre_and_radius(probe: &Probe, geometry: &PixelGeometry, region: &[usize]) -> (DVec3, f64) {
    let w = probe.width;
    let at = |i: usize| geometry.at(i % w, i / w).unwrap_or((0.0, DVec3::Y));
    let m = region.iter().fold(DVec3::ZERO, |m, &i| {
        let (dw, d) = at(i);
        m + d * pixel_luminance(probe.pixels[i]) * dw
    });
    let centre = m.try_normalize().unwrap_or_else(|| at(region[0]).1);
    let radius = region.iter().map(|&i| angle(at(i).1, centre)).fold(0.0, f64::max) + 0.5 * pixel_pitch(probe);
    (centre, radius)
}

/// `region` grown over every connected pixel brighter than `threshold x` the sky
/// of its ring: the background finds a source's core, this gives it all of its
/// pixels above the sky, and makes a large bright area (whose own background hides
/// its inside, leaving candidates only along its edge) one region too large to be
/// a source. Growth stops past `max_solid_angle`, and at pixels an earlier
/// (brighter) region holds: every pixel belongs to one region at most.
fn grow(
    probe: &Probe,
    geometry: &PixelGeometry,
    region: &[usize],
    candidates: &HashSet<usize>,
    claimed: &HashSet<usize>,
    threshold: f64,
    max_solid_angle: f64,
) -> Vec<usize> {
    let w = probe.width;
    let (centre, radius) = centre_and_radius(probe, geometry, region);
    let (sky, ring_pixels) = ring_sky(probe, geometry, centre, radius, candidates);
    if ring_pixels == 0 {
        return region.to_vec();
    }
    let level = threshold * pixel_luminance(sky);
    let reach = 1.5 * pixel_pitch(probe);
    let mut members: HashSet<usize> = region.iter().copied().collect();
    let mut solid_angle: f64 = region.iter().map(|&i| geometry.at(i % w, i / w).map_or(0.0, |g| g.0)).sum();
    let mut stack = region.to_vec();
    while let Some(i) = stack.pop() {
        if solid_angle > max_solid_angle {
            break;
        }
        let Some((_, d)) = geometry.at(i % w, i / w) else { continue };
        for (j, _) in pixels_within(probe, geometry, d, reach) {
            if !members.contains(&j) && !claimed.contains(&j) && pixel_luminance(probe.pixels[j]) > level {
                members.insert(j);
                solid_angle += geometry.at(j % w, j / w).map_or(0.0, |g| g.0);
                stack.push(j);
            }
        }
    }
    let mut out: Vec<usize> = members.into_iter().collect();
    out.sort_unstable();
    out
}

/// Accept `region` as a source, or say why not.
fn judge(
    probe: &Probe,
    geometry: &PixelGeometry,
    region: &[usize],
    candidates: &HashSet<usize>,
    total_energy: f64,
    threshold: f64,
    options: &Options,
) -> Result<Source, Rejected> {
    let w = probe.width;
    // Every region pixel carries light (candidates and growth both check); a pixel
    // that did not would weigh nothing.
    let at = |i: usize| geometry.at(i % w, i / w).unwrap_or((0.0, DVec3::Y));
    let pixel_solid_angle: f64 = region.iter().map(|&i| at(i).0).sum();
    let peak = region.iter().map(|&i| pixel_luminance(probe.pixels[i])).fold(0.0, f64::max);
    let (first, radius) = centre_and_radius(probe, geometry, region);
    let reject = |reason: String| Rejected { direction: first, peak, pixel_solid_angle, reason };
    if pixel_solid_angle > options.max_solid_angle {
        return Err(reject(format!(
            "covers {pixel_solid_angle:.4} sr, more than the compact limit of {:.4} sr",
            options.max_solid_angle
        )));
    }
    let (sky, ring_pixels) = ring_sky(probe, geometry, first, radius, candidates);
    let sky_y = pixel_luminance(sky);
    if ring_pixels == 0 {
        return Err(reject("no sky pixels around it to measure the sky level".into()));
    }
    if peak <= threshold * sky_y {
        return Err(reject(format!("its peak {peak:.4} is less than {threshold} x the sky around it ({sky_y:.4})")));
    }
    let mut power = [0.0; 3];
    let mut moment = DVec3::ZERO;
    for &i in region {
        let (dw, d) = at(i);
        let l = probe.pixels[i];
        (0..3).for_each(|c| power[c] += (l[c] as f64 - sky[c] as f64) * dw);
        moment += d * (pixel_luminance(l) - sky_y) * dw;
    }
    let energy = luminance(power);
    let share = if total_energy > 0.0 { energy / total_energy } else { 0.0 };
    if share < options.min_share || energy <= 0.0 {
        return Err(reject(format!("carries {share:.2e} of the energy, less than {:.0e}", options.min_share)));
    }
    let direction = moment.try_normalize().unwrap_or(first);
    let prior = options.unresolved_diameter.to_radians();
    let disc = fit_disc(probe, region, direction, sky_y, energy, pixel_solid_angle, prior);
    Ok(Source {
        direction,
        power,
        energy,
        share,
        sky,
        peak,
        solid_angle: disc.solid_angle,
        angular_diameter: disc_diameter(disc.solid_angle),
        disc,
        pixels: region.to_vec(),
        pixel_solid_angle,
    })
}

/// Angle (radians) between unit vectors.
fn angle(a: DVec3, b: DVec3) -> f64 {
    // atan2 of the cross and dot products: accurate for tiny angles, unlike acos.
    a.cross(b).length().atan2(a.dot(b))
}

/// Full angle of a disc of solid angle `omega`: `omega = 2 pi (1 - cos(theta / 2))`.
pub fn disc_diameter(omega: f64) -> f64 {
    2.0 * (1.0 - (omega / (2.0 * PI)).clamp(0.0, 2.0)).clamp(-1.0, 1.0).acos()
}

/// Sources with more pixels than this take their pixels' solid angle as the disc's
/// (their partly covered rim pixels are a small part of them).
const FIT_MAX_PIXELS: usize = 5000;

/// The size of a source as a uniform disc.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DiscFit {
    /// Solid angle (sr) of the disc: the source's energy over the disc radiance.
    pub solid_angle: f64,
    /// Full angular diameters (radians) the pixels cannot tell apart: a source
    /// smaller than a pixel or two may be any size in this range.
    pub range: (f64, f64),
    /// Whether the pixels pin the size down (the range within 20%).
    pub resolved: bool,
}

/// The uniform disc that explains the region's excess luminance.
///
/// For a trial centre and radius rho: every pixel's covered fraction `c_p(rho)`
/// (sub-pixel samples weighted by the layout's Jacobian), the least-squares radiance
/// `R = sum e_p c_p / sum c_p^2` and the misfit `sum (e_p - R c_p)^2`. Trial
/// centres: the energy centroid, and for sources of a few pixels (whose apparent
/// size depends on where exactly they sit) a 9 x 9 grid within a quarter pixel
/// pitch of it. Every trial whose misfit is within 1e-3 of `sum e_p^2` of the best
/// is consistent with the pixels (about 3% disagreement in radiance per pixel: RGBE
/// stores 0.4 to 0.8%, and real suns are not uniform discs). When the
/// consistent diameters span more than 20% the source is unresolved, and the one
/// closest to `prior` (the sun's 0.53 degree by default: a source under a pixel or
/// two is most likely the sun) is taken. The solid angle is then `energy / R`, so
/// that a disc of radiance R and that size carries exactly the source's power.
fn fit_disc(
    probe: &Probe,
    region: &[usize],
    centre: DVec3,
    sky_y: f64,
    energy: f64,
    plain: f64,
    prior: f64,
) -> DiscFit {
    let as_plain = || {
        let d = disc_diameter(plain);
        DiscFit { solid_angle: plain, range: (d, d), resolved: true }
    };
    if region.len() > FIT_MAX_PIXELS || energy <= 0.0 {
        return as_plain();
    }
    let samples = DiscSamples::new(probe, region, sky_y);
    let centres = if region.len() <= 64 { tangent_grid(centre, 0.25 * pixel_pitch(probe), 4) } else { vec![centre] };
    let trials: Vec<(f64, f64, f64)> = centres.iter().flat_map(|&c| samples.scan(c, 200)).collect();
    let Some(best) = trials.iter().min_by(|a, b| a.1.total_cmp(&b.1)).copied() else { return as_plain() };
    let tolerance = best.1 + 1e-3 * samples.signal;
    let consistent: Vec<&(f64, f64, f64)> = trials.iter().filter(|t| t.1 <= tolerance).collect();
    let lo = consistent.iter().map(|t| t.0).fold(f64::INFINITY, f64::min);
    let hi = consistent.iter().map(|t| t.0).fold(0.0, f64::max);
    let resolved = hi <= 1.2 * lo;
    let chosen = if resolved {
        best
    } else {
        let half = 0.5 * prior;
        **consistent
            .iter()
            .min_by(|a, b| (a.0 - half).abs().total_cmp(&(b.0 - half).abs()))
            .expect("best is consistent")
    };
    DiscFit { solid_angle: energy / chosen.2, range: (2.0 * lo, 2.0 * hi), resolved }
}

/// `centre` and the points of a `(2 n + 1)^2` grid of side `2 span` around it in its tangent plane.
fn tangent_grid(centre: DVec3, span: f64, n: i32) -> Vec<DVec3> {
    let (t1, t2) = centre.any_orthonormal_pair();
    let step = span / n as f64;
    let mut out = vec![centre];
    for i in -n..=n {
        for j in -n..=n {
            if (i, j) != (0, 0) {
                out.push((centre + (t1 * i as f64 + t2 * j as f64) * step).normalize());
            }
        }
    }
    out
}

/// A region's pixels as sub-pixel samples, for [`fit_disc`].
struct DiscSamples {
    /// Per pixel: its excess luminance and its samples' (direction, weight), weights summing to 1.
    pixels: Vec<(f64, Vec<(DVec3, f64)>)>,
    /// `sum e_p^2`.
    signal: f64,
}

impl DiscSamples {
    fn new(probe: &Probe, region: &[usize], sky_y: f64) -> Self {
        // Sub-samples per axis: a coverage of a few percent needs many (64^2 for a
        // sun of a few pixels), and the cost grows with the pixel count.
        let k = match region.len() {
            0..=64 => 64,
            65..=500 => 16,
            _ => 8,
        };
        let (w, h) = (probe.width, probe.height);
        let pixels: Vec<(f64, Vec<(DVec3, f64)>)> = region
            .iter()
            .map(|&i| {
                let (x, y) = (i % w, i / w);
                let mut subs = Vec::with_capacity(k * k);
                for j in 0..k {
                    for s in 0..k {
                        let px = x as f64 + (s as f64 + 0.5) / k as f64;
                        let py = y as f64 + (j as f64 + 0.5) / k as f64;
                        if let Some(d) = probe.layout.direction_at(px, py, w, h) {
                            subs.push((d, probe.layout.jacobian_at(px, py, w, h)));
                        }
                    }
                }
                let total: f64 = subs.iter().map(|s| s.1).sum();
                subs.iter_mut().for_each(|s| s.1 /= total.max(f64::MIN_POSITIVE));
                (pixel_luminance(probe.pixels[i]) - sky_y, subs)
            })
            .collect();
        let signal = pixels.iter().map(|(e, _)| e * e).sum();
        DiscSamples { pixels, signal }
    }

    /// `(rho, misfit, R)` for `steps` radii up to the farthest sample, about `centre`.
    fn scan(&self, centre: DVec3, steps: usize) -> Vec<(f64, f64, f64)> {
        let angles: Vec<Vec<f64>> =
            self.pixels.iter().map(|(_, subs)| subs.iter().map(|&(d, _)| angle(d, centre)).collect()).collect();
        let largest = angles.iter().flatten().fold(0.0, |m: f64, &a| m.max(a));
        // Per pixel, its covered fraction at every radius rho_s = largest s / steps: a
        // sample at angle a is inside rho_s when s > a steps / largest, so a histogram
        // of the samples by their first such s, summed, gives every radius at once
        // (in place of sorting each pixel's thousands of samples per trial centre).
        let covers: Vec<(f64, Vec<f64>)> = self
            .pixels
            .iter()
            .zip(&angles)
            .map(|((e, subs), angles)| {
                let mut cover = vec![0.0; steps + 1];
                for (&(_, weight), &a) in subs.iter().zip(angles) {
                    let first = if largest > 0.0 { (a / largest * steps as f64) as usize + 1 } else { 1 };
                    if first <= steps {
                        cover[first] += weight;
                    }
                }
                for s in 1..=steps {
                    cover[s] += cover[s - 1];
                }
                (*e, cover)
            })
            .collect();
        (1..=steps)
            .filter_map(|s| {
                let rho = largest * s as f64 / steps as f64;
                let (mut ec, mut cc) = (0.0, 0.0);
                for (e, cover) in &covers {
                    ec += e * cover[s];
                    cc += cover[s] * cover[s];
                }
                if cc <= 0.0 || ec <= 0.0 {
                    return None;
                }
                let r = ec / cc;
                let err = covers.iter().map(|(e, cover)| (e - r * cover[s]).powi(2)).sum();
                Some((rho, err, r))
            })
            .collect()
    }
}

/// The clipped-sun test of the module header, on the brightest spot.
fn find_clipped(
    probe: &Probe,
    geometry: &PixelGeometry,
    candidates: &HashSet<usize>,
    sources: &[Source],
    options: &Options,
) -> Option<Clipped> {
    const HALF_MAX: f32 = 65504.0;
    let w = probe.width;
    let (brightest, peak) = (0..probe.pixels.len())
        .filter(|&i| geometry.at(i % w, i / w).is_some())
        .map(|i| (i, pixel_luminance(probe.pixels[i])))
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    if peak <= 0.0 {
        return None;
    }
    let direction = geometry.at(brightest % w, brightest / w)?.1;
    let plateau_pixels = plateau_region(probe, geometry, brightest, peak);
    let plateau = plateau_pixels.len();
    let plateau_solid_angle: f64 = plateau_pixels.iter().map(|&i| geometry.at(i % w, i / w).map_or(0.0, |g| g.0)).sum();
    let saturated = probe.pixels[brightest].contains(&HALF_MAX);
    let source = sources.iter().position(|s| s.pixels.contains(&brightest));
    let radius = ((plateau as f64).sqrt() * pixel_pitch(probe)).max(pixel_pitch(probe));
    let (sky, _) = ring_sky(probe, geometry, direction, radius, candidates);
    let sky_y = pixel_luminance(sky);
    let ratio = if sky_y > 0.0 { peak / sky_y } else { f64::INFINITY };
    // A flat top is clipping only when low: a synthetic uniform sun 1e4 x its sky is
    // flat too. A single bright pixel alone (the shared spot probe) is a delta light.
    let weak = ratio < options.sun_min_ratio;
    let reason = if saturated {
        format!("the brightest spot is clipped at 65504, the largest half float ({plateau} pixel(s))")
    } else if weak
        && plateau >= PLATEAU_PIXELS
        && ratio >= PLATEAU_MIN_RATIO
        && plateau_solid_angle <= options.max_solid_angle
    {
        format!(
            "the brightest spot is a plateau: {plateau} connected pixels share the brightest value {peak:.4}, only {ratio:.1} x the sky around it"
        )
    } else if weak && ratio >= WEAK_SPOT_RATIO {
        format!(
            "the brightest spot is only {ratio:.1} x the sky around it (an unclipped sun is 1e4 to 1e6 x): if it is the sun, it is clipped"
        )
    } else {
        return None;
    };
    Some(Clipped { direction, pixel: brightest, peak, sky: sky_y, ratio, plateau_pixels: plateau, source, reason })
}

/// Pixels at (within [`PLATEAU_TOLERANCE`] of) the brightest value that make a plateau.
const PLATEAU_PIXELS: usize = 4;

/// How far below the brightest value a plateau pixel may be: a few RGBE mantissa
/// steps (1/128 to 1/256 each), the noise left on the shared probes' clipped suns
/// (cedar_city's spreads over 12.56..12.81).
const PLATEAU_TOLERANCE: f64 = 0.03;

/// A plateau at most this many times its sky is a flat bright area (a studio's
/// soft box), not a clipped sun standing out of its sky.
const PLATEAU_MIN_RATIO: f64 = 2.0;

/// A brightest spot without a plateau is flagged only when it stands out at least
/// this much (else it is no spot at all: an overcast sky's brightest pixel).
const WEAK_SPOT_RATIO: f64 = 5.0;

/// The pixels connected (on the sphere, as for sources) to `start` whose luminance
/// is within [`PLATEAU_TOLERANCE`] of `peak`: one scan for the pixels that bright,
/// then the regions.
fn plateau_region(probe: &Probe, geometry: &PixelGeometry, start: usize, peak: f64) -> Vec<usize> {
    let level = peak * (1.0 - PLATEAU_TOLERANCE);
    let w = probe.width;
    let bright: Vec<(usize, DVec3)> = (0..probe.pixels.len())
        .filter_map(|i| {
            let (_, d) = geometry.at(i % w, i / w)?;
            (pixel_luminance(probe.pixels[i]) >= level).then_some((i, d))
        })
        .collect();
    connected_regions(probe, &bright).into_iter().find(|r| r.contains(&start)).unwrap_or_else(|| vec![start])
}

/// How to give a clipped sun its power back.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Restore {
    /// The sun's illuminance at normal incidence, in lux when the map's luminance is
    /// in cd/m^2 (its `sum Y dw` units otherwise).
    Illuminance(f64),
    /// The sun's energy as this multiple of the residual sky's `sum Y dw`
    /// (a clear midday sky: about 3 to 10).
    SkyRatio(f64),
}

/// Give the flagged clipped sun the power `how` asks for, keeping its colour.
/// A clipped sun that did not pass as a source is cut out first (its plateau
/// pixels over its sky). The added power is booked in `added`, so that
/// `residual + sources = probe + added`. Returns what was done, for the user.
pub fn restore_clipped_sun(split: &mut Extraction, how: Restore) -> Result<String, String> {
    let Some(clipped) = split.clipped.clone() else {
        return Err("no clipped sun was detected: nothing to restore".into());
    };
    let target = match how {
        Restore::Illuminance(lux) => lux,
        Restore::SkyRatio(r) => r * luminance(split.residual_power()),
    };
    if !(target.is_finite() && target > 0.0) {
        return Err(format!("the sun's power must be positive and finite (got {target})"));
    }
    let index = match clipped.source {
        Some(i) => i,
        None => cut_plateau(split, &clipped)?,
    };
    let source = &mut split.sources[index];
    let before = source.energy;
    // Keep the colour of what the sun held; a grey sun if it held nothing measurable.
    let colour = if before > 0.0 && source.power.iter().all(|&p| p >= 0.0) {
        source.power.map(|p| p / before)
    } else {
        [1.0; 3]
    };
    let power = colour.map(|c| c * target);
    (0..3).for_each(|c| split.added[c] += power[c] - source.power[c]);
    source.power = power;
    source.energy = luminance(power);
    // The disc keeps its size; its radiance is what grew.
    let total = luminance(split.probe_power) + luminance(split.added);
    split.sources.iter_mut().for_each(|s| s.share = if total > 0.0 { s.energy / total } else { 0.0 });
    // Brightest first again, and the clipped sun's index follows its source.
    let mut ranked: Vec<(usize, Source)> = std::mem::take(&mut split.sources).into_iter().enumerate().collect();
    ranked.sort_by(|a, b| b.1.energy.total_cmp(&a.1.energy));
    let index = ranked.iter().position(|&(i, _)| i == index).expect("the restored source is among the sources");
    split.sources = ranked.into_iter().map(|(_, s)| s).collect();
    if let Some(c) = split.clipped.as_mut() {
        c.source = Some(index);
    }
    split.none_reason = None;
    Ok(format!(
        "restored the clipped sun towards ({:.4}, {:.4}, {:.4}): its energy {before:.4} became {target:.4} (x{:.1}); the map's energy grew by {:.4}",
        clipped.direction.x,
        clipped.direction.y,
        clipped.direction.z,
        if before > 0.0 { target / before } else { f64::INFINITY },
        luminance(split.added)
    ))
}

/// Make the clipped spot's plateau a source (against its ring sky) and return its index.
fn cut_plateau(split: &mut Extraction, clipped: &Clipped) -> Result<usize, String> {
    let probe = &split.residual;
    let geometry = PixelGeometry::new(probe);
    let w = probe.width;
    let mut pixels = plateau_region(probe, &geometry, clipped.pixel, clipped.peak);
    pixels.sort_unstable();
    let pixel_solid_angle: f64 = pixels.iter().map(|&i| geometry.at(i % w, i / w).map_or(0.0, |g| g.0)).sum();
    let radius = (pixel_solid_angle / PI).sqrt() + pixel_pitch(probe);
    let (sky, _) = ring_sky(probe, &geometry, clipped.direction, radius, &pixels.iter().copied().collect());
    let mut power = [0.0; 3];
    for &i in &pixels {
        let dw = geometry.at(i % w, i / w).map_or(0.0, |g| g.0);
        (0..3).for_each(|c| power[c] += (probe.pixels[i][c] as f64 - sky[c] as f64) * dw);
    }
    let energy = luminance(power);
    for &i in &pixels {
        split.residual.pixels[i] = sky;
    }
    split.sources.push(Source {
        direction: clipped.direction,
        power,
        energy,
        share: 0.0,
        sky,
        peak: clipped.peak,
        solid_angle: pixel_solid_angle,
        angular_diameter: disc_diameter(pixel_solid_angle),
        disc: DiscFit {
            solid_angle: pixel_solid_angle,
            range: (disc_diameter(pixel_solid_angle), disc_diameter(pixel_solid_angle)),
            resolved: true,
        },
        pixels,
        pixel_solid_angle,
    });
    Ok(split.sources.len() - 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disc_diameter_inverts_the_cap_area() {
        for deg in [0.01f64, 0.53, 5.0, 90.0, 180.0] {
            let t = deg.to_radians();
            let omega = 2.0 * PI * (1.0 - (t / 2.0).cos());
            assert!((disc_diameter(omega) - t).abs() < 1e-9 * t.max(1.0), "{deg}");
        }
    }

    #[test]
    fn neighbourhood_wraps_and_crosses_poles() {
        let n = neighbourhood(0);
        assert!(n.contains(&(BG_COLS - 1)), "the seam wraps");
        assert!(n.contains(&(BG_COLS / 2)), "the row above the top continues on the far meridian");
        assert_eq!(n.len(), 9);
    }

    /// The cap enumeration finds exactly the pixels a full scan finds.
    #[test]
    fn pixels_within_is_a_full_scan() {
        for (layout, w, h) in [(Layout::LatLong, 128, 64), (Layout::Angular, 96, 96)] {
            let probe = Probe { width: w, height: h, layout, pixels: vec![[1.0; 3]; w * h] };
            let geometry = PixelGeometry::new(&probe);
            for (c, r) in [
                (DVec3::NEG_Z, 0.1),
                (DVec3::Y, 0.2),
                (DVec3::new(0.01, -1.0, 0.0).normalize(), 0.05),
                (DVec3::new(0.0, 0.3, 1.0).normalize(), 0.3),
                (DVec3::Z, 0.05),
                (DVec3::new(-1.0, 0.2, 0.001).normalize(), 0.15),
            ] {
                let mut got: Vec<usize> = pixels_within(&probe, &geometry, c, r).into_iter().map(|p| p.0).collect();
                got.sort_unstable();
                let want: Vec<usize> = (0..w * h)
                    .filter(|&i| geometry.at(i % w, i / w).is_some_and(|(_, d)| d.dot(c) >= r.cos()))
                    .collect();
                assert_eq!(got, want, "{layout:?} {c:?} {r}");
            }
        }
    }
}
