//! Variance-minimising cuts (Viriyothai & Debevec, "Variance Minimization Light
//! Probe Sampling", SIGGRAPH 2009 poster; CONVENTIONS section 3).
//!
//! The variance of a region is measured on the sphere: with energies `E_p` and
//! unit directions `w_p`, `sum E_p |w_p - c|^2` is least for `c = M / E` (`M =
//! sum E_p w_p`, `E = sum E_p`), where it equals `E - |M|^2 / E` because
//! `|w_p| = 1`. A summed-area table of `M` beside the grid's table of `E` gives
//! both for any box in O(1), so each candidate cut costs O(1) and a region's
//! best cut O(width + height) (issue 12, item 4).
//!
//! Where the tables' rounding could matter (a region darker than
//! [`EnergyGrid::needs_direct_sums`] allows, beside a bright sun), the cut is
//! found from the region's own column and row sums instead, in one pass over it.

use super::grid::{BlockedTable, F64_SUM_ERROR};
use super::{Axis, CellBox, EnergyGrid};
use glam::DVec3;

/// Band-local summed-area table of `M = sum E w` over the grid's cells (three
/// lanes a cell), built band by band like the energy table ([`BlockedTable`]), so the
/// same on any thread count. Its entries are mostly f32 (12 bytes a cell, not 24):
/// a box's moment comes with a bound on its rounding, and [`best_cut`] evaluates
/// again to f64 precision the candidates whose order that bound leaves open.
pub(super) struct MomentTable(BlockedTable);

impl MomentTable {
    /// One pass over the cells: `E` times the cell centre's direction, as the
    /// column and row sums of [`scan_cut`] take them.
    pub(super) fn new(grid: &EnergyGrid) -> Self {
        let (probe, geometry) = grid.probe();
        let plain = grid.is_plain_latlong();
        let table = BlockedTable::new(grid.width, grid.height, 3, |y, out: &mut [f64]| {
            let cells = out[3..].chunks_exact_mut(3);
            if plain {
                // Lat-long over the whole sphere: with w = (sin t sin p, cos t, -sin t cos p)
                // and dw constant along the row, the running sums of Y, Y sin p and
                // Y cos p give M (as `lights::fold_row` does for the region sums).
                let (st, ct, dw) = geometry.latlong_row(y);
                let row = &probe.pixels[y * grid.width..(y + 1) * grid.width];
                let (mut s, mut s_sin, mut s_cos) = (0f64, 0f64, 0f64);
                for ((o, p), &(sp, cp)) in cells.zip(row).zip(geometry.latlong_columns()) {
                    let l = crate::probe::pixel_luminance(*p);
                    s += l;
                    s_sin += l * sp;
                    s_cos += l * cp;
                    o.copy_from_slice(&[dw * (st * s_sin), dw * (ct * s), dw * (-st * s_cos)]);
                }
                return;
            }
            let mut m = DVec3::ZERO;
            for (x, o) in cells.enumerate() {
                if let Some((_, cell)) = cell_sums(grid, x, y) {
                    m += cell;
                }
                o.copy_from_slice(&m.to_array());
            }
        });
        MomentTable(table)
    }

    /// `M` over cells `[0, x) x [0, y)` and a per-lane bound on its error.
    #[inline]
    fn at(&self, x: usize, y: usize) -> (DVec3, DVec3) {
        let lane = |c: usize| self.0.at(x, y, c);
        let ((a, da), (b, db), (c, dc)) = (lane(0), lane(1), lane(2));
        (DVec3::new(a, b, c), DVec3::new(da, db, dc))
    }

    /// `M` over cells `[0, x) x [0, y)` to f64 precision, with the table's f32 part
    /// summed again from the cells (at most a block of them), and a bound on its
    /// error (the f64 sums' rounding, with room to spare).
    fn exact_at(&self, grid: &EnergyGrid, x: usize, y: usize) -> (DVec3, DVec3) {
        let (_, local) = self.0.coarse(x, y, 0);
        let coarse = DVec3::from_array([0, 1, 2].map(|c| self.0.coarse(x, y, c).0));
        let mut own = DVec3::ZERO;
        for cy in local.y0..local.y1 {
            for cx in local.x0..local.x1 {
                if let Some((_, cell)) = cell_sums(grid, cx, cy) {
                    own += cell;
                }
            }
        }
        (coarse + own, (coarse.abs() + own.abs()) * F64_SUM_ERROR)
    }

    /// `M` over box `b` and a per-lane bound on its error, from `corner` (one of
    /// the two `at`s above).
    #[inline]
    fn moment_with(&self, b: &CellBox, corner: impl Fn(usize, usize) -> (DVec3, DVec3)) -> (DVec3, DVec3) {
        let ((m11, d11), (m01, d01), (m10, d10), (m00, d00)) =
            (corner(b.x1, b.y1), corner(b.x0, b.y1), corner(b.x1, b.y0), corner(b.x0, b.y0));
        ((m11 - m01) - (m10 - m00), d11 + d01 + d10 + d00)
    }
}

/// `(E, E w)` of one cell with energy, `w` its centre's direction: what the table,
/// its re-evaluations and the scans sum.
#[inline]
fn cell_sums(grid: &EnergyGrid, x: usize, y: usize) -> Option<(f64, DVec3)> {
    let e = grid.cell_energy(x, y);
    (e > 0.0).then(|| (e, e * grid.cell_centre_direction(x, y)))
}

/// The cut (axis and position strictly inside `r`) minimising the larger of the
/// two halves' variances. `r` is tight, so both halves keep some energy.
///
/// Each candidate's variance comes from the tables with a bound on its error, and
/// the choice is always the one exact sums ([`scan_cut`]) make: it is kept when the
/// bounds decide it, the candidates they leave open are evaluated again to f64
/// precision, and the region is scanned only if that still leaves it open (or
/// where the energy table itself is too coarse).
pub(super) fn best_cut(grid: &EnergyGrid, table: &MomentTable, r: &CellBox) -> (Axis, usize) {
    if grid.needs_direct_sums(r) {
        return scan_cut(grid, r);
    }
    // The energy table's absolute error (about 1e-16 x total, see
    // `EnergyGrid::needs_direct_sums`); a variance moves by at most twice an error in E.
    let energy_error = F64_SUM_ERROR * grid.total();
    // Corners evaluated to f64 precision, kept: a region's candidates share most.
    let exact_corners = std::cell::RefCell::new(std::collections::HashMap::new());
    let exact_at =
        |x: usize, y: usize| *exact_corners.borrow_mut().entry((x, y)).or_insert_with(|| table.exact_at(grid, x, y));
    let worse_half = |a: CellBox, b: CellBox, exact: bool| {
        let half = |h: CellBox| {
            let (m, dm) =
                if exact { table.moment_with(&h, exact_at) } else { table.moment_with(&h, |x, y| table.at(x, y)) };
            let e = grid.sat_energy(&h);
            (variance(e, m), variance_error(e, m, dm) + 2.0 * energy_error)
        };
        let ((va, da), (vb, db)) = (half(a), half(b));
        // |max(a', b') - max(a, b)| <= max(|a' - a|, |b' - b|).
        (va.max(vb), da.max(db))
    };
    let halves_at = |axis: Axis, c: usize| match axis {
        Axis::X => (CellBox { x1: c, ..*r }, CellBox { x0: c, ..*r }),
        Axis::Y => (CellBox { y1: c, ..*r }, CellBox { y0: c, ..*r }),
    };
    let mut candidates: Vec<Candidate> = Vec::with_capacity(r.width() + r.height());
    for (axis, lo, hi) in [(Axis::X, r.x0, r.x1), (Axis::Y, r.y0, r.y1)] {
        for c in lo + 1..hi {
            let (a, b) = halves_at(axis, c);
            let (v, dv) = worse_half(a, b, false);
            candidates.push(Candidate { v, dv, axis, cut: c });
        }
    }
    // Where the f32 table leaves the choice open, the candidates in question are
    // evaluated again to f64 precision (a few blocks of cells each), and only if
    // that still leaves it open is the region scanned.
    let best = match decision(&candidates) {
        Ok(best) => best,
        Err(open) => {
            for i in open {
                let Candidate { axis, cut, .. } = candidates[i];
                let (a, b) = halves_at(axis, cut);
                (candidates[i].v, candidates[i].dv) = worse_half(a, b, true);
            }
            match decision(&candidates) {
                Ok(best) => best,
                Err(_) => return scan_cut(grid, r),
            }
        }
    };
    (candidates[best].axis, candidates[best].cut)
}

/// One cut of a region: its worse half's variance `v`, within `dv`.
#[derive(Clone, Copy)]
struct Candidate {
    v: f64,
    dv: f64,
    axis: Axis,
    cut: usize,
}

/// The candidate `b` the exact rule ([`better`] in order) picks, if the bounds
/// decide it whatever the exact values within them: `b` beats every earlier
/// candidate by more than a tie, and no later one beats `b` by more than a tie.
/// Otherwise the candidates that leave it open (`b` among them).
fn decision(candidates: &[Candidate]) -> Result<usize, Vec<usize>> {
    let mut best = 0;
    for (i, c) in candidates.iter().enumerate().skip(1) {
        if better(c.v, candidates[best].v) {
            best = i;
        }
    }
    let high = candidates[best].v + candidates[best].dv;
    let open: Vec<usize> = candidates
        .iter()
        .enumerate()
        .filter(|&(i, c)| match i.cmp(&best) {
            std::cmp::Ordering::Less => high >= (c.v - c.dv) * (1.0 - TIE),
            std::cmp::Ordering::Equal => true,
            std::cmp::Ordering::Greater => c.v - c.dv < high * (1.0 - TIE),
        })
        .map(|(i, _)| i)
        .collect();
    if open.len() == 1 { Ok(best) } else { Err(open) }
}

/// A bound on the error of `variance(e, m)` when each lane of `m` may be off by
/// up to `dm`: `| |m'|^2 - |m|^2 | <= sum (2 |m_c| dm_c + dm_c^2)`, over `e`.
#[inline]
fn variance_error(e: f64, m: DVec3, dm: DVec3) -> f64 {
    if e > 0.0 { (2.0 * m.abs().dot(dm) + dm.length_squared()) / e } else { 0.0 }
}

/// [`best_cut`] from the region's own column and row sums (one pass over the
/// region): exact where the tables are too coarse, and the reference the table
/// path is tested against.
pub(super) fn scan_cut(grid: &EnergyGrid, r: &CellBox) -> (Axis, usize) {
    let (columns, rows) = marginals(grid, r);
    let mut best: Option<(f64, Axis, usize)> = None;
    for (axis, marginal, lo) in [(Axis::X, &columns, r.x0), (Axis::Y, &rows, r.y0)] {
        if marginal.len() < 2 {
            continue;
        }
        let (total_e, total_m) = marginal.iter().fold((0.0, DVec3::ZERO), |(e, m), (de, dm)| (e + de, m + *dm));
        let (mut e, mut m) = (0.0, DVec3::ZERO);
        for (i, (de, dm)) in marginal[..marginal.len() - 1].iter().enumerate() {
            e += de;
            m += *dm;
            let worst = variance(e, m).max(variance(total_e - e, total_m - m));
            if best.is_none_or(|(b, _, _)| better(worst, b)) {
                best = Some((worst, axis, lo + i + 1));
            }
        }
    }
    let (_, axis, cut) = best.expect("a tight region of two or more cells has a cut");
    (axis, cut)
}

/// Relative margin under which two cuts' variances are a tie.
const TIE: f64 = 1e-9;

/// Whether a cut of variance `v` beats the best so far, `best`, by more than a
/// tie: ties keep the first axis (X) and the first position. (Rounding differs
/// between the table and the scan; on maps with exact ties in exact arithmetic,
/// such as a uniform sky, a strict `<` would let it choose.)
#[inline]
fn better(v: f64, best: f64) -> bool {
    v < best - TIE * best
}

/// `E - |M|^2 / E`, the least energy-weighted squared spread of directions.
fn variance(e: f64, m: DVec3) -> f64 {
    if e > 0.0 { (e - m.length_squared() / e).max(0.0) } else { 0.0 }
}

/// `(sum E, sum E w)` over one column or row of a region.
type Marginal = Vec<(f64, DVec3)>;

/// Per column and per row of `r`: `(sum E, sum E w)` over the cells, with `w` the
/// cell centre's direction.
fn marginals(grid: &EnergyGrid, r: &CellBox) -> (Marginal, Marginal) {
    let mut columns = vec![(0.0, DVec3::ZERO); r.width()];
    let mut rows = vec![(0.0, DVec3::ZERO); r.height()];
    for (j, y) in (r.y0..r.y1).enumerate() {
        for (i, x) in (r.x0..r.x1).enumerate() {
            if let Some((e, m)) = cell_sums(grid, x, y) {
                columns[i].0 += e;
                columns[i].1 += m;
                rows[j].0 += e;
                rows[j].1 += m;
            }
        }
    }
    (columns, rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::partition::Domain;
    use crate::probe::{Layout, Probe};

    /// The regions the partition makes with the (f32) tables equal the regions made
    /// by scanning every region (the method before the tables), on every shared
    /// probe (both layouts; `$PROBECUT_SHARED_PROBES` or `../shared/probes`, which
    /// must be there) and the stability suite's extreme maps.
    #[test]
    fn table_cuts_make_the_scans_regions() {
        use crate::partition::{Cutter, Method, partition_box};
        use crate::probe::read::{LayoutChoice, read_probe};
        let dir = std::env::var_os("PROBECUT_SHARED_PROBES")
            .map(std::path::PathBuf::from)
            .unwrap_or_else(|| std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/probes"));
        assert!(dir.join("MANIFEST.md").exists(), "the shared probes are not at {}", dir.display());
        let mut probes: Vec<(String, Probe)> = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .filter(|e| e.path().extension().is_some_and(|x| x != "md"))
            .map(|e| {
                let probe = read_probe(&e.path(), LayoutChoice::Auto).unwrap_or_else(|err| panic!("{err}")).0;
                (e.file_name().to_string_lossy().into_owned(), probe)
            })
            .collect();
        assert!(probes.len() >= 23, "{} shared probes", probes.len());
        // The stability suite's maps whose regions are not decided by rounding: a
        // uniform sky beside a sun has cuts of equal variance in exact arithmetic,
        // which the two summation orders break differently (docs/fidelity.md).
        let decided = ["sun-1e30", "two-equal-suns", "constant", "one-pixel-ring", "one-pixel-meridian", "angular-sun"];
        probes.extend(
            crate::synthetic::stability_cases()
                .into_iter()
                .filter(|c| decided.contains(&c.name))
                .map(|c| (c.name.to_string(), c.probe)),
        );
        for (name, probe) in &probes {
            let grid = EnergyGrid::new(probe, Domain::Sphere);
            let whole = CellBox { x0: 0, y0: 0, x1: grid.width, y1: grid.height };
            if grid.nonzero_cells(&whole) == 0 {
                continue;
            }
            let scan = Cutter { grid: &grid, method: Method::Variance, moments: None };
            for n in [7, 64, 256] {
                let fast = partition_box(&Cutter::new(&grid, Method::Variance), whole, n);
                assert_eq!(fast, partition_box(&scan, whole, n), "{name} at {n}");
            }
        }
    }

    /// Brute force: the chosen cut's worse half has the least variance of all cuts,
    /// with variances computed from scratch as `sum E |w - M/E|^2`.
    #[test]
    fn best_cut_minimises_the_larger_variance() {
        let (w, h) = (24, 12);
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            (seed >> 40) as f32 / (1u64 << 24) as f32
        };
        let pixels = (0..w * h).map(|_| [next() * next() * 10.0 + 0.01; 3]).collect();
        let probe = Probe { width: w, height: h, layout: Layout::LatLong, pixels };
        let grid = EnergyGrid::new(&probe, Domain::Sphere);
        let r = CellBox { x0: 2, y0: 1, x1: 20, y1: 11 };
        let spread = |b: CellBox| {
            let cells: Vec<(f64, DVec3)> = (b.y0..b.y1)
                .flat_map(|y| (b.x0..b.x1).map(move |x| (x, y)))
                .map(|(x, y)| (grid.cell_energy(x, y), grid.cell_direction(x as f64 + 0.5, y as f64 + 0.5)))
                .collect();
            let e: f64 = cells.iter().map(|c| c.0).sum();
            let c = cells.iter().map(|c| c.0 * c.1).sum::<DVec3>() / e;
            cells.iter().map(|(ei, wi)| ei * (*wi - c).length_squared()).sum::<f64>()
        };
        let worst = |axis: Axis, cut: usize| match axis {
            Axis::X => spread(CellBox { x1: cut, ..r }).max(spread(CellBox { x0: cut, ..r })),
            Axis::Y => spread(CellBox { y1: cut, ..r }).max(spread(CellBox { y0: cut, ..r })),
        };
        let table = MomentTable::new(&grid);
        let (axis, cut) = best_cut(&grid, &table, &r);
        assert_eq!((axis, cut), scan_cut(&grid, &r));
        let chosen = worst(axis, cut);
        for c in r.x0 + 1..r.x1 {
            assert!(chosen <= worst(Axis::X, c) * (1.0 + 1e-9));
        }
        for c in r.y0 + 1..r.y1 {
            assert!(chosen <= worst(Axis::Y, c) * (1.0 + 1e-9));
        }
    }
}
