//! Directional lights from partition regions (CONVENTIONS section 3).
//!
//! For region P with pixels p (radiance L_p, solid angle dw_p, direction w_p):
//! - power `Phi = sum L_p dw_p` per channel; a pbrt distant light of "radiance" L
//!   gives irradiance L at normal incidence, so `L = Phi` keeps the probe's energy;
//! - direction: the energy-weighted mean direction `m = sum Y_p dw_p w_p / sum Y_p dw_p`,
//!   normalised (on the sphere, not in pixel coordinates);
//! - `|m|` measures concentration: with `--intensity moment` a channel's intensity is
//!   `|R_c|`, `R_c = sum L_pc dw_p w_p`, exact for a normal that sees the whole region.

use crate::color;
use crate::partition::{CellBox, EnergyGrid, Partition};
use crate::probe::{LUMINANCE_WEIGHTS, PixelGeometry, Probe, luminance};
use glam::DVec3;
use rayon::prelude::*;

/// How a light's intensity is derived from its region.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Intensity {
    /// `sum L dw` over the region: the region's whole energy (Debevec).
    #[default]
    Sum,
    /// `|sum L dw w|` per channel: preserves the first moment.
    Moment,
}

impl Intensity {
    /// The name used on the command line and in outputs.
    pub fn name(self) -> &'static str {
        match self {
            Intensity::Sum => "sum",
            Intensity::Moment => "moment",
        }
    }
}

/// One directional light, in the probe frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Light {
    /// Unit vector towards the light.
    pub direction: DVec3,
    /// What pbrt's `L` gets (irradiance at normal incidence, per channel).
    pub rgb: [f64; 3],
    /// The region's `sum L dw` per channel (equal to `rgb` for `Intensity::Sum`).
    pub power: [f64; 3],
    /// Solid angle of the region (sr).
    pub solid_angle: f64,
    /// Luminance of the region's power `sum Y dw`.
    pub energy: f64,
    /// `energy` over the probe's total.
    pub energy_fraction: f64,
    /// `|m|` in [0, 1]: 1 for a point-like region, lower for a spread one.
    pub concentration: f64,
    /// The region's box in the partitioned grid (empty for a compact source, which
    /// is no region of the grid).
    pub region: CellBox,
    /// Full angular diameter (radians) of the disc the light stands for: 0 for a
    /// median-cut light (a point), the disc-equivalent size of a compact source
    /// (`sky::sources`). Not serialised when 0, so plain outputs do not change.
    #[serde(skip_serializing_if = "is_point_like")]
    pub angular_diameter: f64,
}

fn is_point_like(diameter: &f64) -> bool {
    *diameter == 0.0
}

/// Running sums over a region's source pixels.
#[derive(Clone, Copy, Debug, Default)]
pub struct RegionSums {
    /// `sum L dw` per channel.
    pub power: [f64; 3],
    /// `sum L_c dw w` per channel.
    pub moment: [DVec3; 3],
    /// `sum dw`.
    pub solid_angle: f64,
}

impl RegionSums {
    #[inline]
    pub fn add(&mut self, radiance: [f32; 3], dw: f64, w: DVec3) {
        for ((power, moment), &l) in self.power.iter_mut().zip(&mut self.moment).zip(&radiance) {
            let p = l as f64 * dw;
            *power += p;
            *moment += p * w;
        }
        self.solid_angle += dw;
    }

    /// Add another part of the same region.
    pub fn merge(&mut self, other: &RegionSums) {
        self.power = color::add(self.power, other.power);
        for (m, o) in self.moment.iter_mut().zip(&other.moment) {
            *m += *o;
        }
        self.solid_angle += other.solid_angle;
    }

    pub fn energy(&self) -> f64 {
        luminance(self.power)
    }

    /// Luminance-weighted first moment `sum Y dw w`.
    pub fn luminance_moment(&self) -> DVec3 {
        (0..3).map(|c| LUMINANCE_WEIGHTS[c] * self.moment[c]).sum()
    }
}

/// Sum each region's source pixels (in parallel; each region's sum runs in a
/// fixed order, so the result does not depend on the thread count).
pub fn region_sums(grid: &EnergyGrid, regions: &[CellBox]) -> Vec<RegionSums> {
    let (probe, geometry) = grid.probe();
    if grid.is_plain_latlong() {
        if regions.len() > MAX_REGIONS_BY_ROWS {
            return regions.par_iter().map(|r| latlong_region_sums(probe, geometry, r)).collect();
        }
        return latlong_sums_by_rows(probe, geometry, regions);
    }
    sums_in_image_order(grid, regions)
}

/// Probe rows per parallel task of [`sums_in_image_order`].
const IMAGE_BAND_ROWS: usize = 64;

/// [`region_sums`] for any grid: the probe's pixels in image order (memory read
/// once, in sequence), each added to the region its cell belongs to. Bands of
/// rows run in parallel into their own sums, folded in band order, so the result
/// depends on the map and the regions only, not on the thread count.
fn sums_in_image_order(grid: &EnergyGrid, regions: &[CellBox]) -> Vec<RegionSums> {
    let (probe, geometry) = grid.probe();
    let mut region_of = vec![u32::MAX; grid.width * grid.height];
    for (i, r) in regions.iter().enumerate() {
        for y in r.y0..r.y1 {
            region_of[y * grid.width + r.x0..y * grid.width + r.x1].fill(i as u32);
        }
    }
    let bands: Vec<std::ops::Range<usize>> =
        (0..probe.height).step_by(IMAGE_BAND_ROWS).map(|y| y..(y + IMAGE_BAND_ROWS).min(probe.height)).collect();
    // Bands in flight hold a full set of sums each: at most about 8 M of them at once.
    let group = (8usize << 20).checked_div(regions.len()).unwrap_or(1).clamp(1, 8);
    let mut total = vec![RegionSums::default(); regions.len()];
    for chunk in bands.chunks(group) {
        let partial: Vec<Vec<RegionSums>> = chunk
            .par_iter()
            .map(|rows| {
                let mut sums = vec![RegionSums::default(); regions.len()];
                for y in rows.clone() {
                    for x in 0..probe.width {
                        let Some(c) = grid.source_cell(x, y) else { continue };
                        let r = region_of[c];
                        if r == u32::MAX {
                            continue; // a cell with no energy, in no region
                        }
                        if let Some((dw, w)) = geometry.at(x, y)
                            && grid.domain.contains(w)
                        {
                            sums[r as usize].add(probe.pixel(x, y), dw, w);
                        }
                    }
                }
                sums
            })
            .collect();
        for band in partial {
            for (t, s) in total.iter_mut().zip(band) {
                t.merge(&s);
            }
        }
    }
    total
}

/// Rows per parallel task in [`latlong_sums_by_rows`] (the result does not depend
/// on the split: each region's rows are folded in order whatever it is).
const SUM_BAND_ROWS: usize = 16;

/// Bands summed before their rows are folded: the row sums waiting to be folded
/// are at most one per pixel of 64 rows (42 MB for an 8192-wide map cut into
/// one-pixel regions, a few hundred kB for real light counts).
const SUM_GROUP_BANDS: usize = 4;

/// Beyond this many regions, every band would scan a long region list: sum region
/// by region instead (the same bits).
const MAX_REGIONS_BY_ROWS: usize = 1 << 16;

/// [`region_sums`] for a lat-long probe over the whole sphere, in image order:
/// every row is read once from left to right, each region's segment of it summed
/// by [`row_sums`]; then each region folds its rows' sums top to bottom by
/// [`fold_row`]. The same operations in the same order as summing region by
/// region ([`latlong_region_sums`]), so the same bits, but the pixels stream through
/// the cache in memory order instead of one short segment per region per row
/// (docs/performance.md has the gain).
fn latlong_sums_by_rows(probe: &Probe, geometry: &PixelGeometry, regions: &[CellBox]) -> Vec<RegionSums> {
    let (w, h) = (probe.width, probe.height);
    let columns = geometry.latlong_columns();
    let bands = h.div_ceil(SUM_BAND_ROWS);
    let mut sums = vec![RegionSums::default(); regions.len()];
    for group in (0..bands).step_by(SUM_GROUP_BANDS) {
        let rows: Vec<Vec<(u32, u32, RowSum)>> = (group..(group + SUM_GROUP_BANDS).min(bands))
            .into_par_iter()
            .map(|band| {
                let rows = band * SUM_BAND_ROWS..((band + 1) * SUM_BAND_ROWS).min(h);
                let mut here: Vec<u32> = (0..regions.len() as u32)
                    .filter(|&i| regions[i as usize].y0 < rows.end && regions[i as usize].y1 > rows.start)
                    .collect();
                here.sort_by_key(|&i| regions[i as usize].x0);
                let mut out = Vec::new();
                for y in rows {
                    for &i in &here {
                        let r = &regions[i as usize];
                        if (r.y0..r.y1).contains(&y) {
                            let pixels = &probe.pixels[y * w + r.x0..y * w + r.x1];
                            out.push((i, y as u32, row_sums(pixels, &columns[r.x0..r.x1])));
                        }
                    }
                }
                out
            })
            .collect();
        for (i, y, row) in rows.iter().flatten() {
            fold_row(&mut sums[*i as usize], geometry.latlong_row(*y as usize), regions[*i as usize].width(), row);
        }
    }
    sums
}

/// One row segment's `S = sum L`, `S_sin = sum L sin p`, `S_cos = sum L cos p` per channel.
pub(crate) type RowSum = [[f64; 3]; 3];

#[inline]
pub(crate) fn row_sums(pixels: &[[f32; 3]], columns: &[(f64, f64)]) -> RowSum {
    let (mut s, mut s_sin, mut s_cos) = ([0f64; 3], [0f64; 3], [0f64; 3]);
    for (p, &(sp, cp)) in pixels.iter().zip(columns) {
        for c in 0..3 {
            let l = p[c] as f64;
            s[c] += l;
            s_sin[c] += l * sp;
            s_cos[c] += l * cp;
        }
    }
    [s, s_sin, s_cos]
}

/// Add a row's segment (`width` pixels, sums `row`; the row's `(sin t, cos t, dw)`)
/// to a region's sums. With `w = (sin t sin p, cos t, -sin t cos p)` and `dw`
/// constant along a row, the row contributes `dw (sin t S_sin, cos t S, -sin t S_cos)`
/// to the moment.
#[inline]
pub(crate) fn fold_row(sums: &mut RegionSums, (st, ct, dw): (f64, f64, f64), width: usize, row: &RowSum) {
    let [s, s_sin, s_cos] = row;
    for c in 0..3 {
        sums.power[c] += dw * s[c];
        sums.moment[c] += dw * DVec3::new(st * s_sin[c], ct * s[c], -st * s_cos[c]);
    }
    sums.solid_angle += dw * width as f64;
}

/// [`region_sums`] for one box of a lat-long probe over the whole sphere, region
/// by region: the reference that [`latlong_sums_by_rows`] reorders, and the path
/// for very many regions.
fn latlong_region_sums(probe: &Probe, geometry: &PixelGeometry, r: &CellBox) -> RegionSums {
    let w = probe.width;
    let columns = &geometry.latlong_columns()[r.x0..r.x1];
    let mut sums = RegionSums::default();
    for y in r.y0..r.y1 {
        let row = row_sums(&probe.pixels[y * w + r.x0..y * w + r.x1], columns);
        fold_row(&mut sums, geometry.latlong_row(y), r.width(), &row);
    }
    sums
}

/// Turn region sums into lights. `total_energy` is the probe's `sum Y dw` (for
/// `energy_fraction`). Regions with no energy make no light.
pub fn lights_from_sums(
    grid: &EnergyGrid,
    regions: &[CellBox],
    sums: &[RegionSums],
    intensity: Intensity,
    total_energy: f64,
) -> Vec<Light> {
    let mut lights: Vec<Light> = regions
        .iter()
        .zip(sums)
        .filter(|(_, s)| s.energy() > 0.0)
        .map(|(r, s)| light_from_region(grid, r, s, intensity, total_energy))
        .collect();
    // Brightest first; ties keep partition order (sort is stable).
    lights.sort_by(|a, b| b.energy.total_cmp(&a.energy));
    lights
}

fn light_from_region(grid: &EnergyGrid, r: &CellBox, s: &RegionSums, intensity: Intensity, total: f64) -> Light {
    let energy = s.energy();
    let m = s.luminance_moment();
    let concentration = (m.length() / energy).clamp(0.0, 1.0);
    // A region whose light comes equally from all sides (a whole uniform sphere) has
    // no mean direction; point the light at the region's centre instead.
    let direction = if concentration > 1e-12 {
        m.normalize()
    } else {
        grid.cell_direction((r.x0 + r.x1) as f64 * 0.5, (r.y0 + r.y1) as f64 * 0.5)
    };
    let rgb = match intensity {
        Intensity::Sum => s.power,
        Intensity::Moment => [s.moment[0].length(), s.moment[1].length(), s.moment[2].length()],
    };
    Light {
        direction,
        rgb,
        power: s.power,
        solid_angle: s.solid_angle,
        energy,
        energy_fraction: if total > 0.0 { energy / total } else { 0.0 },
        concentration,
        region: *r,
        angular_diameter: 0.0,
    }
}

/// Everything `convert` computes: the partition and its lights.
#[derive(Clone, Debug)]
pub struct Conversion {
    pub partition: Partition,
    pub lights: Vec<Light>,
    /// The whole probe's `sum L dw` per channel.
    pub probe_power: [f64; 3],
    /// The power of the regions behind `lights` (`sum L dw`, per channel).
    pub lights_power: [f64; 3],
    /// Energy deliberately not in `lights`, and why. The bookkeeping is exact:
    /// `lights_power + sum of left_out = probe_power`.
    pub left_out: Vec<LeftOut>,
    /// After a refinement (`fit::refine`), which cell each pixel went to: the
    /// regions are then cells, not the partition's boxes.
    pub cells: Option<crate::partition::cells::CellMap>,
}

/// A share of the probe's energy that the lights leave out.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LeftOut {
    /// Why, in a few words ("below the horizon of (0, 1, 0)").
    pub reason: String,
    /// How many lights were dropped for it (0 when the energy was never partitioned).
    pub lights: usize,
    /// Its `sum L dw` per channel.
    pub power: [f64; 3],
}

impl Conversion {
    /// Luminance of the lights' power over the probe's: 1 when nothing was left out.
    pub fn energy_ratio(&self) -> f64 {
        let p = luminance(self.probe_power);
        if p > 0.0 { luminance(self.lights_power) / p } else { 0.0 }
    }

    /// The intensities written (`sum of rgb`): the regions' power for `Intensity::Sum`,
    /// less for `Intensity::Moment`.
    pub fn intensities(&self) -> [f64; 3] {
        color::sum(self.lights.iter().map(|l| l.rgb))
    }

    /// Recompute `lights_power` and `energy_fraction` after lights were removed or merged.
    pub fn refresh_totals(&mut self) {
        self.lights_power = self.lights.iter().fold([0.0; 3], |a, l| color::add(a, l.power));
        let total = luminance(self.probe_power);
        for l in &mut self.lights {
            l.energy_fraction = if total > 0.0 { l.energy / total } else { 0.0 };
        }
    }
}

/// Partition the grid's domain into `n` regions and make their lights. Energy
/// outside the domain (below a hemisphere's horizon) is recorded as left out.
pub fn convert(grid: &EnergyGrid, n: usize, intensity: Intensity) -> Conversion {
    convert_with(grid, n, intensity, crate::partition::Method::MedianCut)
}

/// [`convert`] with a choice of partitioning method.
pub fn convert_with(grid: &EnergyGrid, n: usize, intensity: Intensity, method: crate::partition::Method) -> Conversion {
    conversion_of(grid, crate::partition::partition(grid, n, method), intensity)
}

/// The lights of `partition`'s regions, with the books.
pub fn conversion_of(grid: &EnergyGrid, partition: Partition, intensity: Intensity) -> Conversion {
    let sums = region_sums(grid, &partition.regions);
    let regions = partition.regions.clone();
    conversion_from_sums(grid, partition, &regions, &sums, intensity)
}

/// The conversion whose lights have the sums `sums` (one per box of `regions`:
/// the partition's regions, or the cells a refinement made from them, each with
/// the box it started from), with the books of what the domain left out.
pub fn conversion_from_sums(
    grid: &EnergyGrid,
    partition: Partition,
    regions: &[CellBox],
    sums: &[RegionSums],
    intensity: Intensity,
) -> Conversion {
    let lights_power = sums.iter().fold([0.0; 3], |acc, s| color::add(acc, s.power));
    let probe_power = color::add(grid.domain_power(), grid.outside_power());
    let lights = lights_from_sums(grid, regions, sums, intensity, luminance(probe_power));
    Conversion { partition, lights, probe_power, lights_power, left_out: left_out_of(grid), cells: None }
}

/// What the grid's domain leaves out of the partition: the light below a
/// hemisphere's horizon, or nothing.
pub fn left_out_of(grid: &EnergyGrid) -> Vec<LeftOut> {
    let mut left_out = Vec::new();
    // Nothing to book when no light lies below the horizon.
    if let crate::partition::Domain::Hemisphere(n) = grid.domain
        && grid.outside_power() != [0.0; 3]
    {
        left_out.push(LeftOut {
            reason: format!(
                "below the horizon of ({:.4}, {:.4}, {:.4}) in the probe frame: not partitioned",
                n.x, n.y, n.z
            ),
            lights: 0,
            power: grid.outside_power(),
        });
    }
    left_out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::probe::{Layout, PixelGeometry};

    /// The row-factored lat-long sums equal the plain per-pixel sums.
    #[test]
    fn latlong_fast_path_matches_per_pixel_sums() {
        let (w, h) = (48, 24);
        let pixels = (0..w * h).map(|i| [(i % 7) as f32, (i % 5) as f32 * 0.5, 1.0]).collect();
        let probe = Probe { width: w, height: h, layout: Layout::LatLong, pixels };
        let geometry = PixelGeometry::new(&probe);
        let r = CellBox { x0: 3, y0: 2, x1: 40, y1: 19 };
        let fast = latlong_region_sums(&probe, &PixelGeometry::new(&probe), &r);
        let mut slow = RegionSums::default();
        for y in r.y0..r.y1 {
            for x in r.x0..r.x1 {
                let (dw, d) = geometry.at(x, y).unwrap();
                slow.add(probe.pixel(x, y), dw, d);
            }
        }
        for c in 0..3 {
            assert!((fast.power[c] - slow.power[c]).abs() < 1e-12 * slow.power[c]);
            assert!((fast.moment[c] - slow.moment[c]).length() < 1e-12 * slow.power[c]);
        }
        assert!((fast.solid_angle - slow.solid_angle).abs() < 1e-12);
    }

    /// Summing in image order gives the same bits as summing region by region.
    #[test]
    fn row_order_sums_are_the_region_sums() {
        let (w, h) = (96, 160);
        let pixels = (0..w * h).map(|i| [(i % 11) as f32 * 0.3, (i % 5) as f32, 1.0 + (i % 3) as f32]).collect();
        let probe = Probe { width: w, height: h, layout: Layout::LatLong, pixels };
        // Boxes with gaps between them and rows shared by several, across band and
        // group borders (rows 16, 32... and 64, 128).
        let regions = [
            CellBox { x0: 0, y0: 0, x1: 40, y1: 17 },
            CellBox { x0: 40, y0: 3, x1: 96, y1: 140 },
            CellBox { x0: 5, y0: 20, x1: 30, y1: 160 },
            CellBox { x0: 50, y0: 40, x1: 51, y1: 41 },
        ];
        let by_rows = latlong_sums_by_rows(&probe, &PixelGeometry::new(&probe), &regions);
        for (r, got) in regions.iter().zip(&by_rows) {
            let want = latlong_region_sums(&probe, &PixelGeometry::new(&probe), r);
            assert_eq!(got.power.map(f64::to_bits), want.power.map(f64::to_bits));
            assert_eq!(got.moment, want.moment);
            assert_eq!(got.solid_angle.to_bits(), want.solid_angle.to_bits());
        }
    }
}
