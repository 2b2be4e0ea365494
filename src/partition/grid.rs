//! The grid that the cuts partition: one energy value (luminance x solid angle)
//! per lat-long cell, with a summed-area table for O(1) box sums where median cut
//! needs it ([`EnergyGrid::for_method`]).
//!
//! A lat-long probe is its own grid (cell = pixel), and its cell energies are
//! computed from the pixels when needed rather than stored. An angular probe is
//! splatted onto a lat-long grid of N x N/2 cells (about one cell per angular pixel
//! at the centre): every valid angular pixel adds its whole energy to the cell its
//! direction falls in, so the grid holds exactly the probe's energy; the lights are
//! later summed over the original pixels, so their directions are exact too.

use crate::color;
use crate::probe::latlong_cells::LatLongCells;
use crate::probe::{Layout, PixelGeometry, Probe, pixel_luminance};
use glam::DVec3;
use rayon::prelude::*;

/// Below this share of the total, a box's energy is summed cell by cell instead of
/// read from the summed-area table, whose absolute error is about 1e-16 x total.
const SAT_RELATIVE_FLOOR: f64 = 1e-9;

/// Rows per band of the summed-area table. The table is built band by band in
/// parallel; the band height is fixed, not derived from the thread count, so that
/// every table entry (and so every cut) is the same on any number of threads.
const BAND_ROWS: usize = 64;

/// Maps with at most this many empty cells list them instead of building a dense
/// count table (18 MB for a 3000x1500 map whose only empty cells are its top row).
const SPARSE_EMPTY_MAX: usize = 1 << 14;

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

    /// The box as pieces inside a grid `width` wide: itself, or, for a box that
    /// wraps over the lat-long seam (`x1 > width`, made by `fit::seam`), its
    /// part up to the seam and its part after it.
    pub fn wrapped_parts(&self, width: usize) -> Vec<CellBox> {
        if self.x1 <= width {
            return vec![*self];
        }
        vec![CellBox { x1: width, ..*self }, CellBox { x0: 0, x1: self.x1 - width, ..*self }]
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
    /// Lat-long probe: cell (x, y) is pixel (x, y); energies come from the pixels.
    Identity,
    /// Angular probe: cell energies are stored, and `cells[y * width + x]` is the cell
    /// probe pixel `(x, y)` landed in (`u32::MAX`: none, outside the circle or domain).
    Splat { energy: Vec<f64>, cells: Vec<u32> },
}

/// Cell energies of a probe, their summed-area tables, and the probe's total power.
#[derive(Debug)]
pub struct EnergyGrid<'a> {
    pub width: usize,
    pub height: usize,
    pub domain: Domain,
    probe: &'a Probe,
    /// The probe's pixel geometry, and the grid's own (the same for a lat-long probe).
    geometry: PixelGeometry,
    cells: PixelGeometry,
    source: CellSource,
    /// The summed-area table of the energies, where the grid was built with one.
    table: Option<SumTable>,
    /// `full_width[y]` = energy of cells `[0, w) x [0, y)`: the table's last column,
    /// the same bits, kept with or without the table (`h + 1` entries).
    full_width: Vec<f64>,
    /// Which cells have no energy, for exact non-empty tests.
    occupancy: Occupancy,
    total: f64,
    /// The probe's `sum L dw` per channel inside the domain, and outside it.
    domain_power: [f64; 3],
    outside_power: [f64; 3],
}

impl<'a> EnergyGrid<'a> {
    /// Build the grid for `probe`, keeping only directions inside `domain`, with
    /// its summed-area table (O(1) box sums).
    pub fn new(probe: &'a Probe, domain: Domain) -> Self {
        Self::with_box_table(probe, domain, true)
    }

    /// The grid for cutting with `method`: the summed-area table only where the
    /// method needs it. Median cut finds its balanced cuts in it; variance cuts sum
    /// their regions' marginals instead (`partition::variance`), so for them the
    /// table's 8 bytes a cell (36 MB beside a 3000x1500 map) are not made.
    pub fn for_method(probe: &'a Probe, domain: Domain, method: super::Method) -> Self {
        Self::with_box_table(probe, domain, method == super::Method::MedianCut)
    }

    /// A grid like this one's (with the summed-area table if it has one) for `probe`.
    pub fn like(&self, probe: &'a Probe, domain: Domain) -> Self {
        Self::with_box_table(probe, domain, self.table.is_some())
    }

    fn with_box_table(probe: &'a Probe, domain: Domain, table: bool) -> Self {
        let geometry = PixelGeometry::new(probe);
        let mut grid = match probe.layout {
            Layout::LatLong => {
                let (w, h) = (probe.width, probe.height);
                EnergyGrid {
                    width: w,
                    height: h,
                    domain,
                    probe,
                    cells: geometry.clone(),
                    geometry,
                    source: CellSource::Identity,
                    table: None,
                    full_width: Vec::new(),
                    occupancy: Occupancy::Full,
                    total: 0.0,
                    domain_power: [0.0; 3],
                    outside_power: [0.0; 3],
                }
            }
            Layout::Angular => splat_angular(probe, geometry, domain),
        };
        grid.fill_tables(table);
        grid
    }

    /// Whether the grid is the probe itself or a lat-long resampling of it.
    pub fn is_resampled(&self) -> bool {
        matches!(self.source, CellSource::Splat { .. })
    }

    /// Total energy in the grid (`sum Y dw` inside the domain).
    pub fn total(&self) -> f64 {
        self.total
    }

    /// The probe's `sum L dw` per channel over the pixels inside the domain,
    /// summed independently of any partition.
    pub fn domain_power(&self) -> [f64; 3] {
        self.domain_power
    }

    /// The probe's `sum L dw` per channel over the pixels outside the domain
    /// (below the horizon): what a hemisphere partition leaves out.
    pub fn outside_power(&self) -> [f64; 3] {
        self.outside_power
    }

    /// The probe this grid was built from, and its tabulated pixel geometry.
    pub fn probe(&self) -> (&'a Probe, &PixelGeometry) {
        (self.probe, &self.geometry)
    }

    /// Energy of cell `(x, y)`.
    #[inline]
    pub fn cell_energy(&self, x: usize, y: usize) -> f64 {
        match &self.source {
            CellSource::Identity => self.pixel_energy(x, y),
            CellSource::Splat { energy, .. } => energy[y * self.width + x],
        }
    }

    /// Add the energies of row `y`'s cells `x0..x0 + out.len()` to `out`: each
    /// [`EnergyGrid::cell_energy`], a lat-long row over the whole sphere without the
    /// per-cell lookups (`Y dw`, one `dw` a row), the same values.
    pub fn add_row_energies(&self, y: usize, x0: usize, out: &mut [f64]) {
        match self.plain_row_energies(y, x0, out.len()) {
            Some(row) => out.iter_mut().zip(row).for_each(|(c, e)| *c += e),
            None => out.iter_mut().enumerate().for_each(|(i, c)| *c += self.cell_energy(x0 + i, y)),
        }
    }

    /// Adds each column's energy over all rows to `out` (columns `x0..x0 +
    /// out.len()`), each column summed top to bottom as [`EnergyGrid::add_row_energies`]
    /// row by row would sum it. A plain lat-long grid's rows go eight at a time, so that
    /// a column's sum is loaded and stored once per eight rows (the seam test's column
    /// energies of the 3000x1500 studio probe: 12.2 -> 6.4-8.2 ms on one thread).
    pub fn add_column_energies(&self, x0: usize, out: &mut [f64]) {
        if !self.is_plain_latlong() {
            (0..self.height).for_each(|y| self.add_row_energies(y, x0, out));
            return;
        }
        for rows in row_groups(0..self.height, 8) {
            with_group_len!(rows.len(), K => self.add_rows_to_columns::<K>(rows.start, x0, out));
        }
    }

    /// Rows `y..y + K` of a plain lat-long grid added to the column sums `out`, row
    /// after row in each column.
    #[inline(always)]
    fn add_rows_to_columns<const K: usize>(&self, y: usize, x0: usize, out: &mut [f64]) {
        let len = out.len();
        let rows: [(&[[f32; 3]], f64); K] =
            std::array::from_fn(|j| self.plain_row_pixels(y + j, x0, len).expect("a plain lat-long grid"));
        for (i, column) in out.iter_mut().enumerate() {
            let mut sum = *column;
            for (pixels, dw) in &rows {
                sum += pixel_luminance(pixels[i]) * dw;
            }
            *column = sum;
        }
    }

    /// The energies of row `y`'s cells `x0..x0 + len` straight from the pixels (`Y dw`,
    /// one `dw` a row), for a lat-long probe over the whole sphere (else `None`):
    /// [`EnergyGrid::cell_energy`]'s values without its per-cell lookups.
    #[inline]
    pub(crate) fn plain_row_energies(&self, y: usize, x0: usize, len: usize) -> Option<impl Iterator<Item = f64> + '_> {
        self.plain_row_pixels(y, x0, len).map(|(pixels, dw)| pixels.iter().map(move |p| pixel_luminance(*p) * dw))
    }

    /// The pixels of row `y`'s cells `x0..x0 + len` and the row's `dw`, for a lat-long
    /// probe over the whole sphere (else `None`): a cell's energy is `Y dw` of its pixel.
    #[inline]
    pub(crate) fn plain_row_pixels(&self, y: usize, x0: usize, len: usize) -> Option<(&'a [[f32; 3]], f64)> {
        self.is_plain_latlong()
            .then(|| (&self.probe.pixels[y * self.width + x0..][..len], self.geometry.latlong_row(y).2))
    }

    /// `Y dw` of probe pixel `(x, y)`, 0 outside the domain.
    #[inline]
    fn pixel_energy(&self, x: usize, y: usize) -> f64 {
        match self.geometry.at(x, y) {
            Some((dw, d)) if self.domain.contains(d) => pixel_luminance(self.probe.pixel(x, y)) * dw,
            _ => 0.0,
        }
    }

    /// Number of cells with non-zero energy in box `b` (exact).
    #[inline]
    pub fn nonzero_cells(&self, b: &CellBox) -> u32 {
        let area = (b.width() * b.height()) as u32;
        match &self.occupancy {
            Occupancy::Full => area,
            Occupancy::Sparse { row_start, xs } => area - sparse_empty_cells(row_start, xs, b),
            Occupancy::Dense(count) => {
                let s = |x: usize, y: usize| count[y * (self.width + 1) + x];
                // Wrapping arithmetic: the result is exact although partial terms may underflow.
                s(b.x1, b.y1).wrapping_sub(s(b.x0, b.y1)).wrapping_sub(s(b.x1, b.y0)).wrapping_add(s(b.x0, b.y0))
            }
        }
    }

    /// Energy of box `b`: from the summed-area table, or cell by cell where the
    /// table's rounding could matter (a dark box beside a bright sun) or the grid
    /// has no table and `b` is not the full width.
    pub fn box_energy(&self, b: &CellBox) -> f64 {
        match self.sat_energy(b) {
            Some(fast) if fast >= self.total * SAT_RELATIVE_FLOOR => fast,
            _ => self.direct_energy(b),
        }
    }

    /// Energy of box `b` from the summed-area table alone (O(1); its absolute error
    /// is about 1e-16 x total, see [`EnergyGrid::needs_direct_sums`]), where the
    /// grid has the entries: always for boxes of the full width.
    pub(crate) fn sat_energy(&self, b: &CellBox) -> Option<f64> {
        let s = |x: usize, y: usize| self.sat_at(x, y);
        Some(((s(b.x1, b.y1)? - s(b.x0, b.y1)?) - (s(b.x1, b.y0)? - s(b.x0, b.y0)?)).max(0.0))
    }

    /// Energy of cells `[0, x) x [0, y)`: the band-local entry plus its band's carry.
    /// (The same sum a final "add the carry to every row" pass would store, without
    /// that pass over the whole table.) Without the table, only columns 0 and `w`.
    #[inline]
    fn sat_at(&self, x: usize, y: usize) -> Option<f64> {
        if x == 0 {
            Some(0.0)
        } else if x == self.width {
            Some(self.full_width[y])
        } else {
            self.table.as_ref().map(|t| banded_at(&t.sat, &t.carry, self.width + 1, x, y))
        }
    }

    /// Energy of box `b`, cell by cell in row order.
    pub(crate) fn direct_energy(&self, b: &CellBox) -> f64 {
        (b.y0..b.y1).map(|y| (b.x0..b.x1).map(|x| self.cell_energy(x, y)).sum::<f64>()).sum()
    }

    /// Whether box sums inside `b` must be computed cell by cell.
    pub fn needs_direct_sums(&self, b: &CellBox) -> bool {
        self.sat_energy(b).is_none_or(|e| e < self.total * SAT_RELATIVE_FLOOR)
    }

    /// The cell (`y * width + x` of the grid) that probe pixel `(x, y)`'s light lands in.
    #[inline]
    pub fn source_cell(&self, x: usize, y: usize) -> Option<usize> {
        match &self.source {
            CellSource::Identity => Some(y * self.width + x),
            CellSource::Splat { cells, .. } => {
                let c = cells[y * self.probe.width + x];
                (c != u32::MAX).then_some(c as usize)
            }
        }
    }

    /// The grid's own (lat-long) cell geometry: `(sin t, cos t, dw)` of each row and
    /// `(sin p, cos p)` of each column, whose products are [`EnergyGrid::cell_centre_direction`].
    pub(crate) fn cell_geometry(&self) -> &PixelGeometry {
        &self.cells
    }

    /// Direction of the centre of cell `(x, y)`, from the grid's tables.
    #[inline]
    pub fn cell_centre_direction(&self, x: usize, y: usize) -> DVec3 {
        self.cells.at(x, y).expect("lat-long cells all carry light").1
    }

    /// Direction of continuous grid position `(x, y)` (the grid is always lat-long).
    pub fn cell_direction(&self, x: f64, y: f64) -> DVec3 {
        Layout::LatLong.direction_at(x, y, self.width, self.height).expect("lat-long covers the sphere")
    }

    /// Fill the summed-area table (if `table`), the total and (for lat-long) the
    /// probe power.
    ///
    /// One pass over the cells, in parallel over fixed bands of `BAND_ROWS` rows:
    /// each row's prefix sums are added to the row above (within the band) while
    /// both are in cache, and the band's empty cells are listed. A sequential pass
    /// over the bands' last rows then makes the carries (one row per band). Without
    /// the table only the rows' totals are kept, summed as the table's last column
    /// would be: a plain lat-long grid's rows a group at a time
    /// ([`EnergyGrid::plain_row_sums`]), other grids' each into one scratch row.
    fn fill_tables(&mut self, table: bool) {
        let (w, h) = (self.width, self.height);
        let stride = w + 1;
        let mut sat = if table { crate::alloc::zeroed(0f64, (h + 1) * stride) } else { Vec::new() };
        let this = &*self;
        // Band `k`'s rows, into `band` (the table's) or, without a table, their totals
        // (a plain lat-long grid's a group of rows at a time; other grids' each through one
        // scratch row above a zero row).
        let fill_band = |k: usize, rows_in_band: usize, mut band: Option<&mut [f64]>| {
            let mut rows = Vec::with_capacity(BAND_ROWS);
            let mut empty = Vec::new();
            if band.is_none() && this.is_plain_latlong() {
                // No table to fill: only the rows' sums, a group of rows at a time.
                let first = k * BAND_ROWS;
                for group in row_groups(first..first + rows_in_band, 4) {
                    with_group_len!(group.len(), K => rows.extend(this.plain_row_sums::<K>(group.start)));
                }
                for (i, r) in rows.iter().enumerate() {
                    if r.empty_cells > 0 {
                        this.list_empty_cells(first + i, &mut empty);
                    }
                }
                return (rows, empty);
            }
            let zero_row = vec![0f64; stride];
            let mut scratch = if band.is_none() { vec![0f64; stride] } else { Vec::new() };
            for i in 0..rows_in_band {
                let (srow, above): (&mut [f64], &[f64]) = match band.as_deref_mut() {
                    Some(band) => {
                        let (done, rest) = band.split_at_mut(i * stride);
                        (&mut rest[..stride], if i == 0 { &zero_row } else { &done[(i - 1) * stride..] })
                    }
                    None => (&mut scratch, &zero_row),
                };
                rows.push(this.fill_row(k * BAND_ROWS + i, srow, above, &mut empty));
            }
            (rows, empty)
        };
        let bands: Vec<(Vec<RowSums>, Vec<u32>)> = if table {
            sat[stride..]
                .par_chunks_mut(BAND_ROWS * stride)
                .enumerate()
                .map(|(k, band)| fill_band(k, band.len() / stride, Some(band)))
                .collect()
        } else {
            (0..h.div_ceil(BAND_ROWS))
                .into_par_iter()
                .map(|k| fill_band(k, BAND_ROWS.min(h - k * BAND_ROWS), None))
                .collect()
        };
        self.full_width = full_width_sums(bands.iter().flat_map(|(rows, _)| rows.iter().map(|r| r.energy)), h);
        if table {
            let carry = band_carries(&sat, stride, bands.len());
            self.table = Some(SumTable { sat, carry });
        }
        self.total = self.full_width[h];
        let rows = bands.iter().flat_map(|(rows, _)| rows);
        if matches!(self.source, CellSource::Identity) {
            self.domain_power = rows.clone().fold([0.0; 3], |acc, r| color::add(acc, r.inside));
            self.outside_power = rows.clone().fold([0.0; 3], |acc, r| color::add(acc, r.outside));
        }
        let empty_cells: usize = rows.map(|r| r.empty_cells).sum();
        self.occupancy = if empty_cells == 0 {
            Occupancy::Full
        } else if empty_cells <= SPARSE_EMPTY_MAX {
            let mut row_start = vec![0u32; h + 1];
            let mut xs = Vec::with_capacity(empty_cells);
            for &c in bands.iter().flat_map(|(_, e)| e) {
                row_start[c as usize / w + 1] += 1;
                xs.push(c % w as u32);
            }
            for y in 0..h {
                row_start[y + 1] += row_start[y];
            }
            Occupancy::Sparse { row_start, xs }
        } else {
            Occupancy::Dense(self.count_table())
        };
    }

    /// Row `y`: `srow[x + 1] = above[x + 1] + ` the prefix sum of the row's energy
    /// up to cell `x`. Lists the row's empty cells in `empty` (as `y * w + x`, while
    /// the list is short enough to be useful) and returns the row's `sum L dw`
    /// inside and outside the domain (lat-long only: an angular probe's power is
    /// summed while splatting) and how many of its cells have no energy.
    ///
    /// The loops keep their running sums in locals (a closure capturing them by
    /// reference kept them in memory: twice as slow) and only count empty cells;
    /// the rare rows that have some are scanned again to list them.
    fn fill_row(&self, y: usize, srow: &mut [f64], above: &[f64], empty: &mut Vec<u32>) -> RowSums {
        let w = self.width;
        let out = srow[1..].iter_mut().zip(&above[1..]);
        let mut totals = RowTotals::default();
        let (inside, outside) = match (&self.source, self.domain) {
            // The common case, kept tight: every pixel of a lat-long row has the same dw.
            (CellSource::Identity, Domain::Sphere) => {
                let (row, dw) = self.plain_row_pixels(y, 0, w).expect("a lat-long grid over the sphere");
                for (p, (o, &a)) in row.iter().zip(out) {
                    totals.add_pixel(*p, dw);
                    *o = totals.energy + a;
                }
                (totals.light_times(dw), [0.0; 3])
            }
            (CellSource::Identity, _) => {
                let (mut inside, mut outside) = ([0f64; 3], [0f64; 3]);
                for (x, (o, &a)) in out.enumerate() {
                    totals.add_energy(self.row_pixel_energy(x, y, &mut inside, &mut outside));
                    *o = totals.energy + a;
                }
                (inside, outside)
            }
            (CellSource::Splat { energy, .. }, _) => {
                for (&e, (o, &a)) in energy[y * w..(y + 1) * w].iter().zip(out) {
                    totals.add_energy(e);
                    *o = totals.energy + a;
                }
                ([0.0; 3], [0.0; 3])
            }
        };
        if totals.empty_cells > 0 {
            self.list_empty_cells(y, empty);
        }
        RowSums { inside, outside, empty_cells: totals.empty_cells, energy: totals.energy }
    }

    /// [`EnergyGrid::fill_row`]'s sums of rows `y..y + K` of a plain lat-long grid
    /// without a table: the rows side by side, so that their sums are independent
    /// chains of additions (each row's still in its own order: the same bits).
    #[inline(always)]
    fn plain_row_sums<const K: usize>(&self, y: usize) -> [RowSums; K] {
        let w = self.width;
        let rows: [(&[[f32; 3]], f64); K] =
            std::array::from_fn(|j| self.plain_row_pixels(y + j, 0, w).expect("a lat-long grid over the sphere"));
        let mut totals = [RowTotals::default(); K];
        for x in 0..w {
            for (t, (pixels, dw)) in totals.iter_mut().zip(&rows) {
                t.add_pixel(pixels[x], *dw);
            }
        }
        std::array::from_fn(|j| {
            let t = &totals[j];
            RowSums {
                inside: t.light_times(rows[j].1),
                outside: [0.0; 3],
                empty_cells: t.empty_cells,
                energy: t.energy,
            }
        })
    }

    /// Lists row `y`'s empty cells in `empty` (as `y * w + x`) while the list is short
    /// enough to be useful: exactly [`EnergyGrid::fill_row`]'s tests, the same
    /// energies computed the same way.
    fn list_empty_cells(&self, y: usize, empty: &mut Vec<u32>) {
        let w = self.width;
        if empty.len() > SPARSE_EMPTY_MAX {
            return;
        }
        let (mut i, mut o) = ([0f64; 3], [0f64; 3]);
        for x in 0..w {
            let e = match &self.source {
                CellSource::Identity => self.row_pixel_energy(x, y, &mut i, &mut o),
                CellSource::Splat { energy, .. } => energy[y * w + x],
            };
            if e <= 0.0 && empty.len() <= SPARSE_EMPTY_MAX {
                empty.push((y * w + x) as u32);
            }
        }
    }

    /// `Y dw` of lat-long pixel `(x, y)` (0 outside the domain), adding its `L dw`
    /// to `inside` or `outside`.
    #[inline]
    fn row_pixel_energy(&self, x: usize, y: usize, inside: &mut [f64; 3], outside: &mut [f64; 3]) -> f64 {
        let (dw, d) = self.geometry.at(x, y).expect("lat-long pixels all carry light");
        let p = self.probe.pixel(x, y);
        let power = [p[0] as f64 * dw, p[1] as f64 * dw, p[2] as f64 * dw];
        if self.domain.contains(d) {
            *inside = color::add(*inside, power);
            pixel_luminance(p) * dw
        } else {
            *outside = color::add(*outside, power);
            0.0
        }
    }

    /// Summed-area table of the number of cells with energy (built only for maps
    /// with many empty cells).
    fn count_table(&self) -> Vec<u32> {
        let stride = self.width + 1;
        let mut count = crate::alloc::zeroed(0u32, stride * (self.height + 1));
        count[stride..].par_chunks_mut(stride).enumerate().for_each(|(y, crow)| {
            let mut c = 0u32;
            let plain = self.is_plain_latlong();
            for x in 0..self.width {
                let has =
                    if plain { pixel_luminance(self.probe.pixel(x, y)) > 0.0 } else { self.cell_energy(x, y) > 0.0 };
                c += has as u32;
                crow[x + 1] = c;
            }
        });
        accumulate_columns(&mut count, stride, self.height);
        count
    }

    /// Whether cell (x, y) is pixel (x, y) of a lat-long probe with the whole sphere
    /// in the domain: the case the hot loops specialise.
    pub fn is_plain_latlong(&self) -> bool {
        matches!((&self.source, self.domain), (CellSource::Identity, Domain::Sphere))
    }
}

/// Entry `(x, y)` of a band-local summed-area table (rows of `stride` entries, row
/// 0 zero, bands of [`BAND_ROWS`] rows) with its band's carry: the sum over
/// `[0, x) x [0, y)`. (The same sum a final "add the carry to every row" pass
/// would store, without that pass over the whole table.)
#[inline]
pub(crate) fn banded_at<T: Copy + std::ops::Add<Output = T>>(
    sat: &[T],
    carry: &[T],
    stride: usize,
    x: usize,
    y: usize,
) -> T {
    let band = y.saturating_sub(1) / BAND_ROWS;
    sat[y * stride + x] + carry[band * stride + x]
}

/// The carries of a band-local table of `bands` bands: `carry[k * stride + x]` is
/// the sum over `[0, x) x [0, k * BAND_ROWS)`, made sequentially from the bands'
/// last rows (so the same on any number of threads).
pub(crate) fn band_carries<T: Copy + Default + std::ops::Add<Output = T>>(
    sat: &[T],
    stride: usize,
    bands: usize,
) -> Vec<T> {
    carries_of(stride, bands, |k| &sat[(k + 1) * BAND_ROWS * stride..][..stride])
}

/// [`band_carries`] from each band's last row, `last(k)` for band `k`.
fn carries_of<'a, T: Copy + Default + std::ops::Add<Output = T> + 'a>(
    stride: usize,
    bands: usize,
    last: impl Fn(usize) -> &'a [T],
) -> Vec<T> {
    let mut carry = vec![T::default(); bands * stride];
    for k in 1..bands {
        let (done, next) = carry.split_at_mut(k * stride);
        let prev = &done[(k - 1) * stride..];
        next[..stride].iter_mut().zip(prev.iter().zip(last(k - 1))).for_each(|(c, (&p, &l))| *c = l + p);
    }
    carry
}

/// Which cells of the grid have no energy.
#[derive(Debug)]
enum Occupancy {
    /// Every cell has energy (most real maps): a box's count is its area.
    Full,
    /// A few empty cells, sorted by row then column: those of row `y` have columns
    /// `xs[row_start[y]..row_start[y + 1]]`.
    Sparse { row_start: Vec<u32>, xs: Vec<u32> },
    /// Summed-area table of the number of non-empty cells (exact integers).
    Dense(Vec<u32>),
}

/// Number of listed empty cells inside `b`: a scan of the rows' columns when they
/// are few, else a binary search per row.
fn sparse_empty_cells(row_start: &[u32], xs: &[u32], b: &CellBox) -> u32 {
    let (lo, hi) = (row_start[b.y0] as usize, row_start[b.y1] as usize);
    let (x0, x1) = (b.x0 as u32, b.x1 as u32);
    if hi - lo <= 4 * b.height() {
        return xs[lo..hi].iter().map(|&x| (x0 <= x && x < x1) as u32).sum();
    }
    (b.y0..b.y1)
        .map(|y| {
            let row = &xs[row_start[y] as usize..row_start[y + 1] as usize];
            (row.partition_point(|&x| x < x1) - row.partition_point(|&x| x < x0)) as u32
        })
        .sum()
}

/// What one row of the energy pass found.
struct RowSums {
    inside: [f64; 3],
    outside: [f64; 3],
    empty_cells: usize,
    /// The row's energy, summed left to right.
    energy: f64,
}

/// The band-local summed-area table of the energies and its carries (see [`banded_at`]):
/// for `y` in band `k = (y - 1) / BAND_ROWS`, `sat[y * (w+1) + x]` = energy of cells
/// `[0, x) x [k * BAND_ROWS, y)`, row 0 zero, and `carry[k * (w+1) + x]` = energy of
/// cells `[0, x) x [0, k * BAND_ROWS)`.
#[derive(Debug)]
struct SumTable {
    sat: Vec<f64>,
    carry: Vec<f64>,
}

/// Entry `y` (0..=h) = energy of rows `[0, y)` from the rows' energies, added as the
/// table's last column adds them: the same band-local column (within a band each
/// row's energy plus the entry above, the band's first row plus 0) and the same
/// carries ([`band_carries`], [`banded_at`]), one entry a row.
fn full_width_sums(rows: impl Iterator<Item = f64>, h: usize) -> Vec<f64> {
    let mut local = Vec::with_capacity(h + 1);
    local.push(0.0);
    for (y, e) in rows.enumerate() {
        let above = if y % BAND_ROWS == 0 { 0.0 } else { local[y] };
        local.push(e + above);
    }
    let carry = band_carries(&local, 1, h.div_ceil(BAND_ROWS));
    (0..=h).map(|y| banded_at(&local, &carry, 1, 0, y)).collect()
}

/// Turn per-row prefix sums (rows 1..=h of a `(h+1) x stride` table) into a
/// summed-area table by adding each row to the next, in parallel bands.
fn accumulate_columns<T>(table: &mut [T], stride: usize, h: usize)
where
    T: Copy + Send + Sync + std::ops::AddAssign,
{
    let rows = &mut table[stride..];
    let band = h.div_ceil(rayon::current_num_threads().max(1)).max(1) * stride;
    // 1. Within each band, accumulate down the rows.
    rows.par_chunks_mut(band).for_each(|b| {
        for r in 1..b.len() / stride {
            let (above, below) = b.split_at_mut(r * stride);
            below[..stride].iter_mut().zip(&above[(r - 1) * stride..]).for_each(|(v, &a)| *v += a);
        }
    });
    // 2. Carry: each band's last row gains the last rows of all bands above it.
    let bands = rows.len().div_ceil(band);
    let mut carries: Vec<Vec<T>> = Vec::with_capacity(bands);
    for i in 1..bands {
        let last = (i * band).min(rows.len()) - stride;
        let mut carry = rows[last..last + stride].to_vec();
        if let Some(prev) = carries.last() {
            carry.iter_mut().zip(prev).for_each(|(v, &p)| *v += p);
        }
        carries.push(carry);
    }
    // 3. Add the carry into every row of the bands below.
    rows.par_chunks_mut(band).skip(1).zip(carries.par_iter()).for_each(|(b, carry)| {
        for row in b.chunks_mut(stride) {
            row.iter_mut().zip(carry).for_each(|(v, &c)| *v += c);
        }
    });
}

/// Runs `$body` with the const `$k` set to `$len`, a group's length from
/// [`row_groups`] (a power of two up to 8): a grouped loop compiled for each count.
macro_rules! with_group_len {
    ($len:expr, $k:ident => $body:expr) => {
        match $len {
            8 => {
                const $k: usize = 8;
                $body
            }
            4 => {
                const $k: usize = 4;
                $body
            }
            2 => {
                const $k: usize = 2;
                $body
            }
            _ => {
                const $k: usize = 1;
                $body
            }
        }
    };
}
pub(crate) use with_group_len;

/// Consecutive groups of the rows `rows`: groups of `max` rows (a power of two), then
/// at the end groups of the smaller powers of two, largest first. The grouped loops
/// (the grid's row sums, the seam's column sums, the variance marginals) are compiled
/// for those counts, and add each group's rows in order.
pub(crate) fn row_groups(rows: std::ops::Range<usize>, max: usize) -> impl Iterator<Item = std::ops::Range<usize>> {
    debug_assert!(max.is_power_of_two());
    let end = rows.end;
    let mut y = rows.start;
    std::iter::from_fn(move || {
        (y < end).then(|| {
            let k = max.min(1 << (end - y).ilog2());
            y += k;
            y - k..y
        })
    })
}

/// Running sums along a row of the grid ([`EnergyGrid::fill_row`]'s, cell after
/// cell): `sum Y dw`, how many cells have no energy and, for a lat-long map over the
/// sphere, `sum L`.
#[derive(Clone, Copy, Default)]
struct RowTotals {
    energy: f64,
    empty_cells: usize,
    light: [f64; 3],
}

impl RowTotals {
    /// The next cell, of energy `e`.
    #[inline(always)]
    fn add_energy(&mut self, e: f64) {
        self.energy += e;
        self.empty_cells += (e <= 0.0) as usize;
    }

    /// The next pixel of a lat-long row over the sphere, whose `dw` is `dw`.
    #[inline(always)]
    fn add_pixel(&mut self, p: [f32; 3], dw: f64) {
        self.light = color::add(self.light, color::widen(p));
        self.add_energy(pixel_luminance(p) * dw);
    }

    /// `sum L dw` of the row's pixels, all of the same `dw`.
    fn light_times(&self, dw: f64) -> [f64; 3] {
        self.light.map(|v| v * dw)
    }
}

/// Rows of an angular probe whose geometry is computed at once while splatting.
const SPLAT_BAND_ROWS: usize = 32;

/// Splat an angular probe onto an N x N/2 lat-long grid, record which cell each
/// pixel went to, and sum the probe's power.
fn splat_angular(probe: &Probe, geometry: PixelGeometry, domain: Domain) -> EnergyGrid<'_> {
    let gh = (probe.height / 2).max(1);
    let gw = 2 * gh;
    // Per pixel: its cell (u32::MAX for none), kept for the region sums.
    // The solid angles are only needed for the sums, so they go through buffers of
    // one band of rows: each band's geometry and cells (the cost) are found in
    // parallel while the band before is summed, in pixel order, beside them. (A
    // (cell, dw) pair per pixel was 16 bytes a pixel, more than the image itself.)
    let pw = probe.width;
    let band_len = SPLAT_BAND_ROWS * pw;
    let mut cells = vec![u32::MAX; pw * probe.height];
    let mut dws = [vec![0f64; band_len], vec![0f64; band_len]];
    let mut sums = SplatSums { energy: vec![0f64; gw * gh], domain_power: [0.0; 3], outside_power: [0.0; 3] };
    // Layout::LatLong.pixel_of's cells, from tables instead of acos and atan2.
    let lookup = LatLongCells::new(gw, gh);
    let mut bands: Vec<&mut [u32]> = cells.chunks_mut(band_len).collect();
    for band in 0..=bands.len() {
        let (done, todo) = bands.split_at_mut(band);
        let (even, odd) = dws.split_at_mut(1);
        let (this_dws, last_dws) = if band % 2 == 0 { (&mut even[0], &odd[0]) } else { (&mut odd[0], &even[0]) };
        rayon::join(
            || {
                // Pixels outside the domain keep the cell u32::MAX but their solid angle, so
                // that their power is counted as left out; outside the circle dw stays 0.
                let Some(band_cells) = todo.first_mut() else { return };
                let rows = band_cells.par_chunks_mut(pw).zip(this_dws.par_chunks_mut(pw));
                rows.enumerate().for_each(|(i, (crow, drow))| {
                    splat_row(&geometry, &lookup, domain, band * SPLAT_BAND_ROWS + i, crow, drow)
                });
            },
            || {
                if let Some(last_cells) = done.last() {
                    let pixels = &probe.pixels[(band - 1) * band_len..][..last_cells.len()];
                    sums.add_band(last_cells, &last_dws[..last_cells.len()], pixels);
                }
            },
        );
    }
    let SplatSums { energy, domain_power, outside_power } = sums;
    EnergyGrid {
        width: gw,
        height: gh,
        domain,
        probe,
        geometry,
        cells: PixelGeometry::latlong(gw, gh),
        source: CellSource::Splat { energy, cells },
        table: None,
        full_width: Vec::new(),
        occupancy: Occupancy::Full,
        total: 0.0,
        domain_power,
        outside_power,
    }
}

/// What splatting an angular probe sums: each grid cell's energy, and the probe's
/// power inside the domain and outside it.
struct SplatSums {
    energy: Vec<f64>,
    domain_power: [f64; 3],
    outside_power: [f64; 3],
}

impl SplatSums {
    /// Add a band's pixels, in pixel order, given their cells and solid angles.
    fn add_band(&mut self, cells: &[u32], dws: &[f64], pixels: &[[f32; 3]]) {
        for ((&c, &dw), p) in cells.iter().zip(dws).zip(pixels) {
            if dw <= 0.0 {
                continue; // outside an angular map's circle: carries no light, whatever it holds
            }
            let power = [p[0] as f64 * dw, p[1] as f64 * dw, p[2] as f64 * dw];
            if c != u32::MAX {
                self.energy[c as usize] += pixel_luminance(*p) * dw;
                self.domain_power = color::add(self.domain_power, power);
            } else {
                self.outside_power = color::add(self.outside_power, power);
            }
        }
    }
}

/// Row `y` of an angular probe: each pixel's solid angle (0 outside the circle)
/// and, inside the domain, the grid cell its direction falls in.
///
/// A pixel's cell is found by a walk from the previous pixel's
/// ([`LatLongCells::cell_near`]), which is the cell [`LatLongCells::cell`] gives
/// its direction, or, where the walk gives up, by [`LatLongCells::cell`] itself.
fn splat_row(
    geometry: &PixelGeometry,
    lookup: &LatLongCells,
    domain: Domain,
    y: usize,
    cells: &mut [u32],
    dws: &mut [f64],
) {
    let gw = lookup.width();
    let mut near: Option<(usize, usize)> = None;
    for (x, (cell, dw_out)) in cells.iter_mut().zip(dws.iter_mut()).enumerate() {
        *dw_out = 0.0;
        let Some((dw, d)) = geometry.at(x, y) else { continue };
        *dw_out = dw;
        near = domain
            .contains(d)
            .then(|| near.and_then(|near| lookup.cell_near(d, near)).unwrap_or_else(|| lookup.cell(d)));
        if let Some((cx, cy)) = near {
            *cell = (cy * gw + cx) as u32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A lat-long map with `zeros` empty pixels scattered by a fixed generator.
    fn probe_with_zeros(w: usize, h: usize, zeros: usize) -> Probe {
        let mut pixels: Vec<[f32; 3]> = (0..w * h).map(|i| [1.0 + (i % 13) as f32, 0.5, (i % 7) as f32]).collect();
        let mut state = 12345u64;
        for _ in 0..zeros {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            pixels[(state >> 33) as usize % (w * h)] = [0.0; 3];
        }
        Probe { width: w, height: h, layout: Layout::LatLong, pixels }
    }

    /// Sparse, dense and full occupancy all give the exact count of non-zero cells,
    /// and the banded table gives every box's energy.
    #[test]
    fn occupancy_and_banded_table_match_brute_force() {
        // Three bands, the last one partial; 40 000 draws leave about 26 000 distinct zeros.
        let (w, h) = (300, 150);
        for zeros in [0, 40, 40_000] {
            let probe = probe_with_zeros(w, h, zeros);
            let grid = EnergyGrid::new(&probe, Domain::Sphere);
            let kind = match grid.occupancy {
                Occupancy::Full => "full",
                Occupancy::Sparse { .. } => "sparse",
                Occupancy::Dense(_) => "dense",
            };
            let expected = match zeros {
                0 => "full",
                40 => "sparse",
                _ => "dense",
            };
            assert_eq!(kind, expected);
            let mut state = 99u64;
            let mut next = |n: usize| {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (state >> 33) as usize % n
            };
            for _ in 0..300 {
                let (xa, xb) = (next(w + 1), next(w + 1));
                let (ya, yb) = (next(h + 1), next(h + 1));
                let b = CellBox { x0: xa.min(xb), x1: xa.max(xb), y0: ya.min(yb), y1: ya.max(yb) };
                let brute = (b.y0..b.y1)
                    .flat_map(|y| (b.x0..b.x1).map(move |x| (x, y)))
                    .filter(|&(x, y)| grid.cell_energy(x, y) > 0.0)
                    .count();
                assert_eq!(grid.nonzero_cells(&b) as usize, brute, "{kind} {b:?}");
                let direct = grid.direct_energy(&b);
                assert!((grid.sat_energy(&b).unwrap() - direct).abs() <= 1e-12 * grid.total(), "{kind} {b:?}");
            }
            assert!((grid.total() - grid.direct_energy(&CellBox { x0: 0, y0: 0, x1: w, y1: h })).abs() < 1e-12);
        }
    }

    /// The row groups cover the rows in order, each a power of two within the bound,
    /// the full groups first.
    #[test]
    fn row_groups_cover_the_rows_in_order() {
        for max in [1, 2, 4, 8] {
            for (start, len) in [(0, 0), (0, 1), (3, 7), (5, 8), (0, 17), (10, 63)] {
                let groups: Vec<_> = row_groups(start..start + len, max).collect();
                let rows: Vec<usize> = groups.iter().flat_map(|g| g.clone()).collect();
                assert_eq!(rows, (start..start + len).collect::<Vec<_>>(), "{max} {start} {len}");
                assert!(groups.iter().all(|g| g.len().is_power_of_two() && g.len() <= max));
                assert!(groups.windows(2).all(|w| w[0].len() >= w[1].len()), "{groups:?}");
                assert_eq!(groups.iter().filter(|g| g.len() == max).count(), len / max);
            }
        }
    }

    /// A grid built without the summed-area table has the same total, power,
    /// occupancy and full-width sums, bit for bit, as the table's last column (over
    /// the sphere, a hemisphere and an angular splat, over three bands, the last
    /// partial), and its other box energies are the direct sums.
    #[test]
    fn grid_without_the_table_keeps_the_same_books() {
        let angular = {
            let pixels = (0..200 * 200).map(|i| [1.0 + (i % 7) as f32, 2.0, 0.5 + (i % 3) as f32]).collect();
            Probe { layout: Layout::Angular, width: 200, height: 200, pixels }
        };
        let latlong = probe_with_zeros(300, 150, 40);
        let hemisphere = Domain::Hemisphere(DVec3::new(0.3, 0.9, 0.1).normalize());
        for (probe, domain) in [(&latlong, Domain::Sphere), (&latlong, hemisphere), (&angular, Domain::Sphere)] {
            let with = EnergyGrid::new(probe, domain);
            let without = EnergyGrid::for_method(probe, domain, super::super::Method::Variance);
            assert!(with.table.is_some() && without.table.is_none());
            let (w, h) = (with.width, with.height);
            assert_eq!(with.total.to_bits(), without.total.to_bits());
            assert_eq!(with.domain_power, without.domain_power);
            assert_eq!(with.outside_power, without.outside_power);
            let table = with.table.as_ref().unwrap();
            for y in 0..=h {
                let entry = banded_at(&table.sat, &table.carry, w + 1, w, y);
                assert_eq!(entry.to_bits(), without.full_width[y].to_bits(), "row {y}");
            }
            for (y0, y1) in [(0, h), (0, 70), (63, 64), (64, 99), (99, h)] {
                let b = CellBox { x0: 0, x1: w, y0, y1: y1.min(h) };
                assert_eq!(with.box_energy(&b).to_bits(), without.box_energy(&b).to_bits(), "{b:?}");
            }
            let inner = CellBox { x0: 17, x1: 120, y0: 5, y1: 99 };
            assert_eq!(without.box_energy(&inner), without.direct_energy(&inner));
            assert!(without.needs_direct_sums(&inner));
            for b in [CellBox { x0: 0, x1: w, y0: 0, y1: h }, inner] {
                assert_eq!(with.nonzero_cells(&b), without.nonzero_cells(&b));
            }
        }
    }

    /// A row's energies added at once are `cell_energy`'s, bit for bit, on the
    /// whole sphere (the fast path) and on a hemisphere (the general one).
    #[test]
    fn row_energies_are_the_cells_energies() {
        let probe = probe_with_zeros(90, 45, 30);
        for domain in [Domain::Sphere, Domain::Hemisphere(DVec3::new(0.3, 0.9, 0.1).normalize())] {
            let grid = EnergyGrid::new(&probe, domain);
            for y in [0, 7, 44] {
                let mut got = vec![1.5f64; 40];
                grid.add_row_energies(y, 33, &mut got);
                let want: Vec<f64> = (33..73).map(|x| 1.5 + grid.cell_energy(x, y)).collect();
                assert_eq!(got, want, "{domain:?} row {y}");
            }
        }
    }

    /// The table is the same, bit for bit, on any number of threads.
    #[test]
    fn table_does_not_depend_on_thread_count() {
        let probe = probe_with_zeros(640, 320, 10);
        let bits = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let grid = EnergyGrid::new(&probe, Domain::Sphere);
                let b = CellBox { x0: 0, y0: 0, x1: grid.width, y1: grid.height };
                let all: Vec<u64> = (0..=grid.height)
                    .flat_map(|y| (0..=grid.width).map(move |x| (x, y)))
                    .map(|(x, y)| grid.sat_at(x, y).unwrap().to_bits())
                    .collect();
                (all, grid.nonzero_cells(&b))
            })
        };
        assert_eq!(bits(1), bits(3));
    }

    /// Every pixel of an angular probe lands in the cell `LatLongCells::cell` gives
    /// its direction, the cell energies sum its pixels in order, and the power is
    /// booked, at sizes with and without the trigonometry table (odd sizes have a
    /// centre pixel and no table), over the sphere and a hemisphere; and the walk
    /// from the previous pixel decides nearly every pixel itself.
    #[test]
    fn angular_splat_puts_every_pixel_in_its_direction_cell() {
        for n in [1, 2, 3, 5, 64, 255, 256, 1000] {
            let pixels = (0..n * n).map(|i| [1.0 + (i % 7) as f32, 2.0, 0.5 + (i % 3) as f32]).collect();
            let probe = Probe { layout: Layout::Angular, width: n, height: n, pixels };
            for domain in [Domain::Sphere, Domain::Hemisphere(DVec3::new(0.3, 0.9, -0.2).normalize())] {
                let grid = EnergyGrid::new(&probe, domain);
                let CellSource::Splat { energy, cells } = &grid.source else { panic!("an angular grid is splatted") };
                let (lookup, geometry) = (LatLongCells::new(grid.width, grid.height), PixelGeometry::new(&probe));
                let mut want = vec![0f64; energy.len()];
                let (mut inside, mut outside) = ([0f64; 3], [0f64; 3]);
                for y in 0..n {
                    for x in 0..n {
                        let got = cells[y * n + x];
                        let Some((dw, d)) = geometry.at(x, y) else {
                            assert_eq!(got, u32::MAX, "{n} ({x}, {y}) is dark");
                            continue;
                        };
                        let p = probe.pixel(x, y);
                        let power = [p[0] as f64 * dw, p[1] as f64 * dw, p[2] as f64 * dw];
                        if domain.contains(d) {
                            let (cx, cy) = lookup.cell(d);
                            assert_eq!(got as usize, cy * grid.width + cx, "{n} {domain:?} ({x}, {y}) {d:?}");
                            want[got as usize] += pixel_luminance(p) * dw;
                            inside = color::add(inside, power);
                        } else {
                            assert_eq!(got, u32::MAX, "{n} {domain:?} ({x}, {y}) is outside the domain");
                            outside = color::add(outside, power);
                        }
                    }
                }
                let bits = |v: &[f64]| v.iter().map(|e| e.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(energy), bits(&want), "{n} {domain:?}");
                assert_eq!((bits(&grid.domain_power), bits(&grid.outside_power)), (bits(&inside), bits(&outside)));
            }
        }
        // The walk itself: decided (Some) for all but a few pixels of a large map.
        let n = 1024;
        let probe = Probe { layout: Layout::Angular, width: n, height: n, pixels: vec![[1.0; 3]; n * n] };
        let (lookup, geometry) = (LatLongCells::new(n, n / 2), PixelGeometry::new(&probe));
        let (mut walked, mut lit) = (0, 0);
        for y in 0..n {
            let mut near = None;
            for x in 0..n {
                let Some((_, d)) = geometry.at(x, y) else { continue };
                lit += 1;
                let cell = lookup.cell(d);
                if let Some(near) = near
                    && let Some(c) = lookup.cell_near(d, near)
                {
                    assert_eq!(c, cell, "({x}, {y})");
                    walked += 1;
                }
                near = Some(cell);
            }
        }
        assert!(walked as f64 > 0.97 * lit as f64, "the walk decided {walked} of {lit} pixels");
    }
}
