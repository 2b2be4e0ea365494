//! Variance-minimising cuts (Viriyothai & Debevec, "Variance Minimization Light
//! Probe Sampling", SIGGRAPH 2009 poster; CONVENTIONS section 3).
//!
//! The variance of a region is measured on the sphere: with energies `E_p` and
//! unit directions `w_p`, `sum E_p |w_p - c|^2` is least for `c = M / E` (`M =
//! sum E_p w_p`, `E = sum E_p`), where it equals `E - |M|^2 / E` because
//! `|w_p| = 1`.
//!
//! A region's cut comes from its column and row sums of `(E, M)` (its
//! marginals): the two halves of a cut are a prefix and a suffix of one of them,
//! so after one pass over the region every candidate costs O(1), and the sums are
//! exact f64 sums in a fixed order. A child shares its parent's marginal along the
//! cut's axis: a column of the left half holds the same cells, summed in the same
//! order, as that column of the parent (the rows the child's tightening drops are
//! empty there), so each child is scanned for its other marginal only. The tree
//! costs one pass over the map per level and no table per cell (the f32 moment
//! table this replaced held 12 bytes a cell: 54 MB beside a 3000x1500 map).

use super::grid::{row_groups, with_group_len};
use super::{Axis, CellBox, EnergyGrid};
use crate::color::pixel_luminance;
use glam::DVec3;

/// `(sum E, sum E w)` over each column or row of a region, in order.
type Marginal = Vec<(f64, DVec3)>;

/// A marginal a child region shares with its parent: entry `i` sums column (for
/// [`Axis::X`]) or row (for [`Axis::Y`]) `start + i` over the region's cells.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Shared {
    axis: Axis,
    start: usize,
    sums: Marginal,
}

impl Shared {
    /// `E` of `cells`, a box inside the region the marginal was summed over: the
    /// sum of its entries over the box's span, in order.
    pub(super) fn energy(&self, cells: &CellBox) -> f64 {
        let span = match self.axis {
            Axis::X => self.span(cells.x0, cells.x1),
            Axis::Y => self.span(cells.y0, cells.y1),
        };
        span.iter().map(|(e, _)| e).sum()
    }

    /// The entries for columns (or rows) `lo..hi`.
    fn span(&self, lo: usize, hi: usize) -> &[(f64, DVec3)] {
        &self.sums[lo - self.start..hi - self.start]
    }
}

/// The cut of a region strictly inside it: `axis` at position `at`, and the
/// region's marginal along `axis`, which the two halves share.
pub(super) struct Cut {
    pub axis: Axis,
    pub at: usize,
    shared: Shared,
}

impl Cut {
    /// What each half shares: the marginal's part before the cut and after it.
    pub(super) fn halves(self) -> (Shared, Shared) {
        let Shared { axis, start, mut sums } = self.shared;
        let after = sums.split_off(self.at - start);
        (Shared { axis, start, sums }, Shared { axis, start: self.at, sums: after })
    }
}

/// The cut (axis and position strictly inside `r`) minimising the larger of the
/// two halves' variances, ties to the first (X before Y, left before right). `r`
/// is tight, so both halves keep some energy. `shared` is what the parent's cut
/// already summed over `r` (see [`Cut::halves`]); the rest is summed here.
pub(super) fn best_cut(grid: &EnergyGrid, r: &CellBox, shared: Option<&Shared>) -> Cut {
    let (columns, rows) = match shared {
        Some(s) if s.axis == Axis::X => (s.span(r.x0, r.x1).to_vec(), marginals::<false, true>(grid, r).1),
        Some(s) => (marginals::<true, false>(grid, r).0, s.span(r.y0, r.y1).to_vec()),
        None => marginals::<true, true>(grid, r),
    };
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
    let (_, axis, at) = best.expect("a tight region of two or more cells has a cut");
    let shared = match axis {
        Axis::X => Shared { axis, start: r.x0, sums: columns },
        Axis::Y => Shared { axis, start: r.y0, sums: rows },
    };
    Cut { axis, at, shared }
}

/// Relative margin under which two cuts' variances are a tie.
const TIE: f64 = 1e-9;

/// Whether a cut of variance `v` beats the best so far, `best`, by more than a
/// tie: ties keep the first axis (X) and the first position. (On maps with exact
/// ties in exact arithmetic, such as a uniform sky, a strict `<` would let the
/// rounding choose.)
#[inline]
fn better(v: f64, best: f64) -> bool {
    v < best - TIE * best
}

/// `E - |M|^2 / E`, the least energy-weighted squared spread of directions.
fn variance(e: f64, m: DVec3) -> f64 {
    if e > 0.0 { (e - m.length_squared() / e).max(0.0) } else { 0.0 }
}

/// The column sums (if `COLUMNS`) and row sums (if `ROWS`) of `(E, E w)` over the
/// cells of `r`, with `w` the cell centre's direction `(sin t sin p, cos t, -sin t
/// cos p)` from the grid's row and column tables: each column summed top to
/// bottom, each row left to right (empty where not asked for). A lat-long map over
/// the sphere gives its energies straight from the pixels; other grids a row at a
/// time through [`EnergyGrid::add_row_energies`]. Empty cells are added, not
/// skipped: a sum that starts at +0 is the same with or without terms of +-0.
///
/// Rows go in groups ([`row_groups`], [`Sums::add_rows`]), so that a column's running sum is loaded and
/// stored once a group and the group's row sums are independent chains of additions
/// (on a 3000 x 1500 map, one thread, a whole-map pass of column sums took 9.7 ms
/// with groups of two rows and 7.3 with eight; of row sums 14.7 and 11.1 with four).
fn marginals<const COLUMNS: bool, const ROWS: bool>(grid: &EnergyGrid, r: &CellBox) -> (Marginal, Marginal) {
    let cells = grid.cell_geometry();
    let trig = &cells.latlong_columns()[r.x0..r.x1];
    let width = r.width();
    // Eight rows' sums of four lanes each would not stay in registers.
    let group = if ROWS { 4 } else { MAX_GROUP };
    let mut sums = Sums { columns: vec![(0.0, DVec3::ZERO); if COLUMNS { width } else { 0 }], rows: Vec::new() };
    sums.rows.reserve(if ROWS { r.height() } else { 0 });
    let mut energies = Vec::new();
    for rows in row_groups(r.y0..r.y1, group) {
        let y = rows.start;
        let mut angles = [(0.0, 0.0); MAX_GROUP];
        for (a, y) in angles.iter_mut().zip(rows.clone()) {
            let (st, ct, _) = cells.latlong_row(y);
            *a = (st, ct);
        }
        if let Some(first) = grid.plain_row_pixels(y, r.x0, width) {
            // Slots past the group's rows hold its first row; they are never read.
            let pixels: [_; MAX_GROUP] = std::array::from_fn(|j| {
                let row = if j < rows.len() { grid.plain_row_pixels(y + j, r.x0, width) } else { None };
                row.unwrap_or(first)
            });
            let energy = |j: usize, i: usize| pixel_luminance(pixels[j].0[i]) * pixels[j].1;
            sums.add_group::<COLUMNS, ROWS>(rows.len(), energy, &angles, trig);
        } else {
            energies.resize(group * width, 0.0);
            for (y, out) in rows.clone().zip(energies.chunks_exact_mut(width)) {
                out.fill(0.0);
                grid.add_row_energies(y, r.x0, out);
            }
            let energy = |j: usize, i: usize| energies[j * width + i];
            sums.add_group::<COLUMNS, ROWS>(rows.len(), energy, &angles, trig);
        }
    }
    (sums.columns, sums.rows)
}

/// The most rows [`marginals`] adds at once.
const MAX_GROUP: usize = 8;

/// Running column and row sums (each only if asked for) of [`marginals`].
struct Sums {
    columns: Marginal,
    rows: Marginal,
}

impl Sums {
    /// The next `k` rows (a group of [`row_groups`]), whose cell `i` of row `j` has energy
    /// `energy(j, i)` and whose `(sin t, cos t)` are `angles[j]`.
    #[inline(always)]
    fn add_group<const COLUMNS: bool, const ROWS: bool>(
        &mut self,
        k: usize,
        energy: impl Fn(usize, usize) -> f64,
        angles: &[(f64, f64); MAX_GROUP],
        trig: &[(f64, f64)],
    ) {
        with_group_len!(k, K => self.add_rows::<K, COLUMNS, ROWS>(&energy, angles, trig))
    }

    /// [`Sums::add_group`] for `K` rows, cell by cell: in each column the rows'
    /// cells in order (so each column is still summed top to bottom), each row's
    /// sum its own chain.
    #[inline(always)]
    fn add_rows<const K: usize, const COLUMNS: bool, const ROWS: bool>(
        &mut self,
        energy: &impl Fn(usize, usize) -> f64,
        angles: &[(f64, f64); MAX_GROUP],
        trig: &[(f64, f64)],
    ) {
        let mut rows = [(0.0, DVec3::ZERO); K];
        let columns = &mut self.columns[..if COLUMNS { trig.len() } else { 0 }];
        for (i, &(sp, cp)) in trig.iter().enumerate() {
            let mut column = if COLUMNS { columns[i] } else { (0.0, DVec3::ZERO) };
            for (j, row) in rows.iter_mut().enumerate() {
                let e = energy(j, i);
                let (st, ct) = angles[j];
                let m = DVec3::new(e * (st * sp), e * ct, e * (-st * cp));
                if COLUMNS {
                    column.0 += e;
                    column.1 += m;
                }
                if ROWS {
                    row.0 += e;
                    row.1 += m;
                }
            }
            if COLUMNS {
                columns[i] = column;
            }
        }
        if ROWS {
            self.rows.extend(rows);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::partition::Domain;
    use crate::probe::{Layout, Probe};

    /// The probes the tests below cut: every shared probe (both layouts;
    /// `$PROBECUT_SHARED_PROBES` or `../shared/probes`, which must be there) and the
    /// stability suite's extreme maps.
    fn probes() -> Vec<(String, Probe)> {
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
        probes.extend(crate::synthetic::stability_cases().into_iter().map(|c| (c.name.to_string(), c.probe)));
        probes
    }

    /// The marginals cell by cell, skipping empty cells, through
    /// [`EnergyGrid::cell_energy`] and [`EnergyGrid::cell_centre_direction`]: the
    /// definition [`marginals`] must meet bit for bit.
    fn cell_marginals(grid: &EnergyGrid, r: &CellBox) -> (Marginal, Marginal) {
        let mut columns = vec![(0.0, DVec3::ZERO); r.width()];
        let mut rows = vec![(0.0, DVec3::ZERO); r.height()];
        for (j, y) in (r.y0..r.y1).enumerate() {
            for (i, x) in (r.x0..r.x1).enumerate() {
                let e = grid.cell_energy(x, y);
                if e > 0.0 {
                    let m = e * grid.cell_centre_direction(x, y);
                    columns[i].0 += e;
                    columns[i].1 += m;
                    rows[j].0 += e;
                    rows[j].1 += m;
                }
            }
        }
        (columns, rows)
    }

    /// Bits of a marginal, for exact comparisons.
    fn bits(m: &[(f64, DVec3)]) -> Vec<[u64; 4]> {
        m.iter().map(|(e, v)| [e.to_bits(), v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]).collect()
    }

    /// Through four levels of cuts, each child's shared marginal is, bit for bit,
    /// the one a scan of the child gives, so the cuts are those of scanning every
    /// region whole (the method before children shared their parent's sums), on
    /// every shared probe and stability map, over the sphere and a hemisphere.
    #[test]
    fn children_share_the_marginals_a_scan_gives() {
        use crate::partition::{Cutter, Method, Region, split, tighten};
        let hemisphere = Domain::Hemisphere(DVec3::new(0.2, 0.9, -0.3).normalize());
        for (name, probe) in &probes() {
            for domain in [Domain::Sphere, hemisphere] {
                let grid = EnergyGrid::for_method(probe, domain, Method::Variance);
                let whole = CellBox { x0: 0, y0: 0, x1: grid.width, y1: grid.height };
                if grid.nonzero_cells(&whole) == 0 {
                    continue;
                }
                let cutter = Cutter { grid: &grid, method: Method::Variance };
                let mut regions = vec![Region::new(tighten(&grid, whole))];
                for level in 0..4 {
                    let mut next = Vec::new();
                    for r in &regions {
                        let Some((a, b)) = split(&cutter, r) else { continue };
                        for child in [a, b] {
                            let (c, shared) = (child.cells, child.shared.as_ref().expect("variance cuts share"));
                            let (columns, rows) = marginals::<true, true>(&grid, &c);
                            let (scanned, got) = match shared.axis {
                                Axis::X => (columns, shared.span(c.x0, c.x1)),
                                Axis::Y => (rows, shared.span(c.y0, c.y1)),
                            };
                            assert_eq!(bits(got), bits(&scanned), "{name} {domain:?} level {level} {c:?}");
                            next.push(child);
                        }
                    }
                    regions = next;
                }
            }
        }
    }

    /// [`marginals`] sums what [`cell_marginals`] sums, bit for bit (empty cells
    /// added as +-0 rather than skipped), on boxes of odd and even heights, with both
    /// marginals or one, on a lat-long map over the sphere and a hemisphere and on an
    /// angular map's splatted grid.
    #[test]
    fn marginals_are_the_cells_marginals() {
        let (w, h) = (61, 30);
        let pixels = (0..w * h)
            .map(|i| if i % 11 == 3 { [0.0; 3] } else { [(i % 13) as f32 * 0.37 + 0.01, 0.5, (i % 5) as f32] })
            .collect();
        let latlong = Probe { width: w, height: h, layout: Layout::LatLong, pixels };
        let pixels = (0..90 * 90).map(|i| [(i % 17) as f32 * 0.2, 1.0, 0.3]).collect();
        let angular = Probe { width: 90, height: 90, layout: Layout::Angular, pixels };
        let hemisphere = Domain::Hemisphere(DVec3::new(0.3, 0.9, 0.1).normalize());
        for (probe, domain) in [(&latlong, Domain::Sphere), (&latlong, hemisphere), (&angular, Domain::Sphere)] {
            let grid = EnergyGrid::new(probe, domain);
            let (gw, gh) = (grid.width, grid.height);
            for r in [
                CellBox { x0: 0, y0: 0, x1: gw, y1: gh },
                CellBox { x0: 3, y0: 1, x1: 40, y1: 8 },
                CellBox { x0: 17, y0: 11, x1: 18, y1: 29 },
                CellBox { x0: 5, y0: gh - 1, x1: gw - 1, y1: gh },
            ] {
                let (c, rw) = cell_marginals(&grid, &r);
                let (fc, fr) = marginals::<true, true>(&grid, &r);
                assert_eq!((bits(&fc), bits(&fr)), (bits(&c), bits(&rw)), "{domain:?} {r:?}");
                assert_eq!(bits(&marginals::<true, false>(&grid, &r).0), bits(&c));
                assert_eq!(bits(&marginals::<false, true>(&grid, &r).1), bits(&rw));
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
        let Cut { axis, at: cut, .. } = best_cut(&grid, &r, None);
        let chosen = worst(axis, cut);
        for c in r.x0 + 1..r.x1 {
            assert!(chosen <= worst(Axis::X, c) * (1.0 + 1e-9));
        }
        for c in r.y0 + 1..r.y1 {
            assert!(chosen <= worst(Axis::Y, c) * (1.0 + 1e-9));
        }
    }
}
