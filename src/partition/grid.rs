//! The grid that median cut partitions: one energy value (luminance x solid angle)
//! per lat-long cell, with summed-area tables for O(1) box sums.
//!
//! A lat-long probe is its own grid (cell = pixel). An angular probe is splatted
//! onto a lat-long grid of N x N/2 cells (about one cell per angular pixel at the
//! centre): every valid angular pixel adds its whole energy to the cell its
//! direction falls in, so the grid holds exactly the probe's energy, and the lights
//! are later summed over the original pixels, so their directions are exact too.

use crate::probe::{Layout, Probe, pixel_luminance};
use glam::DVec3;
use rayon::prelude::*;

/// Below this share of the total, a box's energy is summed cell by cell instead of
/// read from the summed-area table, whose absolute error is about 1e-16 x total.
const SAT_RELATIVE_FLOOR: f64 = 1e-9;

/// A half-open box of grid cells `[x0, x1) x [y0, y1)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
pub struct CellBox {
    pub x0: usize,
    pub y0: usize,
    pub x1: usize,
    pub y1: usize,
}

impl CellBox {
    pub fn width(&self) -> usize {
        self.x1 - self.x0
    }
    pub fn height(&self) -> usize {
        self.y1 - self.y0
    }
}

/// Which directions the partition may use: all of them, or one hemisphere.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Domain {
    #[default]
    Sphere,
    /// Only directions `d` with `n . d > 0` (n unit, probe frame).
    Hemisphere(DVec3),
}

impl Domain {
    #[inline]
    pub fn contains(&self, d: DVec3) -> bool {
        match self {
            Domain::Sphere => true,
            Domain::Hemisphere(n) => n.dot(d) > 0.0,
        }
    }
}

/// How source pixels map to grid cells.
#[derive(Debug)]
enum CellSource {
    /// Lat-long probe: cell (x, y) is pixel (x, y).
    Identity,
    /// Angular probe: the pixels of cell `c` are `pixels[start[c]..start[c + 1]]`,
    /// each stored as `y * width + x` of the angular image.
    Splat { start: Vec<u32>, pixels: Vec<u32> },
}

/// Energy per cell (f64: values from 1e-30 to 1e30 must survive) and its summed-area tables.
#[derive(Debug)]
pub struct EnergyGrid {
    pub width: usize,
    pub height: usize,
    pub domain: Domain,
    energy: Vec<f64>,
    /// `sat[(y) * (w+1) + x]` = energy of cells `[0, x) x [0, y)`, in f64.
    sat: Vec<f64>,
    /// The same for the number of cells with non-zero energy (exact integers).
    count: Vec<u32>,
    total: f64,
    source: CellSource,
}

impl EnergyGrid {
    /// Build the grid for `probe`, keeping only directions inside `domain`.
    pub fn new(probe: &Probe, domain: Domain) -> Self {
        let (width, height, energy, source) = match probe.layout {
            Layout::LatLong => {
                let energy = latlong_energy(probe, domain);
                (probe.width, probe.height, energy, CellSource::Identity)
            }
            Layout::Angular => splat_angular(probe, domain),
        };
        let (sat, count, total) = summed_area_tables(&energy, width, height);
        EnergyGrid { width, height, domain, energy, sat, count, total, source }
    }

    /// Whether the grid is the probe itself or a lat-long resampling of it.
    pub fn is_resampled(&self) -> bool {
        matches!(self.source, CellSource::Splat { .. })
    }

    /// Total energy in the grid (luminance x solid angle, sr-weighted).
    pub fn total(&self) -> f64 {
        self.total
    }

    /// Energy of cell `(x, y)`.
    #[inline]
    pub fn cell_energy(&self, x: usize, y: usize) -> f64 {
        self.energy[y * self.width + x]
    }

    /// Number of cells with non-zero energy in box `b` (exact).
    #[inline]
    pub fn nonzero_cells(&self, b: &CellBox) -> u32 {
        let s = |x: usize, y: usize| self.count[y * (self.width + 1) + x];
        // Wrapping arithmetic: the result is exact although partial terms may underflow.
        s(b.x1, b.y1).wrapping_sub(s(b.x0, b.y1)).wrapping_sub(s(b.x1, b.y0)).wrapping_add(s(b.x0, b.y0))
    }

    /// Energy of box `b`: from the summed-area table, or cell by cell where the
    /// table's rounding could matter (a dark box beside a bright sun).
    pub fn box_energy(&self, b: &CellBox) -> f64 {
        let fast = self.sat_energy(b);
        if fast < self.total * SAT_RELATIVE_FLOOR { self.direct_energy(b) } else { fast }
    }

    fn sat_energy(&self, b: &CellBox) -> f64 {
        let s = |x: usize, y: usize| self.sat[y * (self.width + 1) + x];
        ((s(b.x1, b.y1) - s(b.x0, b.y1)) - (s(b.x1, b.y0) - s(b.x0, b.y0))).max(0.0)
    }

    fn direct_energy(&self, b: &CellBox) -> f64 {
        (b.y0..b.y1).map(|y| self.energy[y * self.width + b.x0..y * self.width + b.x1].iter().sum::<f64>()).sum()
    }

    /// Whether box sums inside `b` must be computed cell by cell.
    pub fn needs_direct_sums(&self, b: &CellBox) -> bool {
        self.sat_energy(b) < self.total * SAT_RELATIVE_FLOOR
    }

    /// Calls `f(x, y)` for every source pixel of the probe whose light lands in cell `(cx, cy)`.
    pub fn for_each_source_pixel(&self, cx: usize, cy: usize, probe_width: usize, mut f: impl FnMut(usize, usize)) {
        match &self.source {
            CellSource::Identity => f(cx, cy),
            CellSource::Splat { start, pixels } => {
                let c = cy * self.width + cx;
                for &p in &pixels[start[c] as usize..start[c + 1] as usize] {
                    f(p as usize % probe_width, p as usize / probe_width);
                }
            }
        }
    }

    /// Direction of the centre of cell `(x, y)` (the grid is always lat-long).
    pub fn cell_direction(&self, x: f64, y: f64) -> DVec3 {
        Layout::LatLong.direction_at(x, y, self.width, self.height).expect("lat-long covers the sphere")
    }
}

/// Energy per pixel of a lat-long probe: `Y * dw_row(y)`, zero outside `domain`.
fn latlong_energy(probe: &Probe, domain: Domain) -> Vec<f64> {
    let (w, h) = (probe.width, probe.height);
    let mut energy = vec![0f64; w * h];
    energy.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        let dw = crate::probe::layout::latlong_row_solid_angle(y, w, h);
        let src = &probe.pixels[y * w..(y + 1) * w];
        for (x, (e, p)) in row.iter_mut().zip(src).enumerate() {
            let inside = match domain {
                Domain::Sphere => true,
                Domain::Hemisphere(_) => domain.contains(probe.direction(x, y).unwrap_or(DVec3::ZERO)),
            };
            *e = if inside { pixel_luminance(*p) * dw } else { 0.0 };
        }
    });
    energy
}

/// Splat an angular probe onto an N x N/2 lat-long grid; also index which pixels went where.
fn splat_angular(probe: &Probe, domain: Domain) -> (usize, usize, Vec<f64>, CellSource) {
    let gh = (probe.height / 2).max(1);
    let gw = 2 * gh;
    let mut energy = vec![0f64; gw * gh];
    let mut cell_of = vec![u32::MAX; probe.width * probe.height];
    let mut per_cell = vec![0u32; gw * gh + 1];
    for y in 0..probe.height {
        for x in 0..probe.width {
            let dw = probe.solid_angle(x, y);
            let Some(d) = probe.direction(x, y) else { continue };
            if dw <= 0.0 || !domain.contains(d) {
                continue;
            }
            let (cx, cy) = Layout::LatLong.pixel_of(d, gw, gh);
            let c = cy * gw + cx;
            energy[c] += pixel_luminance(probe.pixel(x, y)) * dw;
            cell_of[y * probe.width + x] = c as u32;
            per_cell[c + 1] += 1;
        }
    }
    // Counting sort of the pixels by cell (CSR layout).
    for c in 0..gw * gh {
        per_cell[c + 1] += per_cell[c];
    }
    let start = per_cell;
    let mut next = start.clone();
    let mut pixels = vec![0u32; start[gw * gh] as usize];
    for (p, &c) in cell_of.iter().enumerate() {
        if c != u32::MAX {
            pixels[next[c as usize] as usize] = p as u32;
            next[c as usize] += 1;
        }
    }
    (gw, gh, energy, CellSource::Splat { start, pixels })
}

/// Summed-area tables of energy (f64) and of the count of non-zero cells (u32),
/// each `(w+1) x (h+1)` with a zero first row and column; and the total energy.
fn summed_area_tables(energy: &[f64], w: usize, h: usize) -> (Vec<f64>, Vec<u32>, f64) {
    let stride = w + 1;
    let mut sat = vec![0f64; stride * (h + 1)];
    let mut count = vec![0u32; stride * (h + 1)];
    // Row prefix sums, rows in parallel...
    sat[stride..].par_chunks_mut(stride).zip(count[stride..].par_chunks_mut(stride)).enumerate().for_each(
        |(y, (srow, crow))| {
            let (mut s, mut c) = (0f64, 0u32);
            for (x, &e) in energy[y * w..(y + 1) * w].iter().enumerate() {
                s += e;
                c += (e > 0.0) as u32;
                srow[x + 1] = s;
                crow[x + 1] = c;
            }
        },
    );
    // ...then accumulate down the columns.
    for y in 1..h {
        let (above, rest) = sat.split_at_mut((y + 1) * stride);
        let prev = &above[y * stride..];
        rest[..stride].iter_mut().zip(prev).for_each(|(v, p)| *v += p);
        let (above, rest) = count.split_at_mut((y + 1) * stride);
        let prev = &above[y * stride..];
        rest[..stride].iter_mut().zip(prev).for_each(|(v, p)| *v += p);
    }
    let total = energy.iter().sum();
    (sat, count, total)
}
