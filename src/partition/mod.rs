//! Partitioning the sphere into regions of roughly equal energy.
//!
//! [`median_cut`] is Debevec's algorithm ("A Median Cut Algorithm for Light Probe
//! Sampling", SIGGRAPH 2005 poster; CONVENTIONS section 3) on the lat-long
//! [`EnergyGrid`]: split every region across its longest side (width measured at
//! the region's latitude) where each half holds half the energy.
//!
//! Counts: for `n` a power of two this is Debevec's full binary tree (every region
//! split once per pass). For other counts, full passes run while they fit and the
//! remaining splits go, one at a time, to the splittable region with the most
//! energy. If a pass meets a region that cannot be split, the budget it leaves is
//! spent the same way, so the count is exact whenever the map allows.
//!
//! Regions are kept tight around their non-zero cells, so that every cut leaves
//! energy on both sides: a region can no longer be split only when it is a single
//! non-zero cell. Fewer than `n` lights therefore means the map has fewer than `n`
//! non-zero cells, and [`Partition::shortfall`] says so.

pub mod cells;
pub mod grid;
pub mod horizon;
mod variance;

pub use grid::{CellBox, Domain, EnergyGrid};

/// How a region is cut in two.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Debevec 2005: across the longest side, at half the energy.
    #[default]
    #[value(alias = "median")]
    MedianCut,
    /// Viriyothai & Debevec 2009: the cut, along either axis, that minimises the
    /// larger of the two halves' energy-weighted variances of direction.
    Variance,
}

impl Method {
    /// The name on the command line (clap's kebab-case) and in outputs (serde's).
    pub fn name(self) -> &'static str {
        match self {
            Method::MedianCut => "median-cut",
            Method::Variance => "variance",
        }
    }
}

use rayon::prelude::*;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// The regions median cut produced and, if there are fewer than asked for, why.
#[derive(Clone, Debug)]
pub struct Partition {
    pub method: Method,
    pub regions: Vec<CellBox>,
    pub requested: usize,
    pub shortfall: Option<Shortfall>,
}

/// Why a partition has fewer regions than requested.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shortfall {
    /// Nothing in the grid carries energy.
    NoEnergy,
    /// Every region is a single non-zero cell: the map has only this many.
    TooFewNonZeroCells(usize),
}

impl std::fmt::Display for Shortfall {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Shortfall::NoEnergy => write!(f, "the map holds no energy"),
            Shortfall::TooFewNonZeroCells(k) => {
                write!(f, "the map has only {k} non-zero cell{} to split into", if *k == 1 { "" } else { "s" })
            }
        }
    }
}

/// Median cut of `grid` into `n >= 1` regions (fewer only when the map forces it).
pub fn median_cut(grid: &EnergyGrid, n: usize) -> Partition {
    partition(grid, n, Method::MedianCut)
}

/// Partition `grid` into `n >= 1` regions with `method` (the same tree and budget
/// rules for both methods; only the cut differs).
pub fn partition(grid: &EnergyGrid, n: usize, method: Method) -> Partition {
    assert!(n >= 1, "median_cut needs n >= 1");
    let whole = CellBox { x0: 0, y0: 0, x1: grid.width, y1: grid.height };
    if grid.nonzero_cells(&whole) == 0 {
        return Partition { method, regions: Vec::new(), requested: n, shortfall: Some(Shortfall::NoEnergy) };
    }
    let regions = Region::cells_of(partition_box(&Cutter { grid, method }, whole, n));
    let shortfall = (regions.len() < n).then_some(Shortfall::TooFewNonZeroCells(regions.len()));
    Partition { method, regions, requested: n, shortfall }
}

/// A cut method on its grid.
struct Cutter<'g, 'p> {
    grid: &'g EnergyGrid<'p>,
    method: Method,
}

impl Cutter<'_, '_> {
    /// The energy of region `r`: for variance cuts from the marginal its parent's cut
    /// left it (or cell by cell), so that they need no summed-area table.
    fn energy(&self, r: &Region) -> f64 {
        match (self.method, &r.shared) {
            (Method::Variance, Some(shared)) => shared.energy(&r.cells),
            (Method::Variance, None) => self.grid.direct_energy(&r.cells),
            (Method::MedianCut, _) => self.grid.box_energy(&r.cells),
        }
    }
}

/// A region being cut, with the sums its parent's cut left it (variance cuts only).
struct Region {
    cells: CellBox,
    shared: Option<variance::Shared>,
}

impl Region {
    fn new(cells: CellBox) -> Self {
        Region { cells, shared: None }
    }

    fn cells_of(regions: Vec<Region>) -> Vec<CellBox> {
        regions.into_iter().map(|r| r.cells).collect()
    }
}

/// The regions of `root` (holding at least one non-zero cell) cut into `n`: full
/// binary passes, then greedy splits.
fn partition_box(cutter: &Cutter, root: CellBox, n: usize) -> Vec<Region> {
    let grid = cutter.grid;
    let mut regions = vec![Region::new(tighten(grid, root))];

    // Full binary passes while a whole pass fits the budget; the regions of a pass
    // split independently, so in parallel (collected in order: deterministic).
    while regions.len() * 2 <= n {
        let halves: Vec<Option<(Region, Region)>> = regions.par_iter().map(|r| split(cutter, r)).collect();
        if halves.iter().all(Option::is_none) {
            break;
        }
        regions = regions
            .into_iter()
            .zip(halves)
            .flat_map(|(r, h)| match h {
                Some((a, b)) => vec![a, b],
                None => vec![r],
            })
            .collect();
    }

    // The rest of the budget: always split the most energetic splittable region.
    if regions.len() < n {
        regions = split_most_energetic(cutter, regions, n);
    }
    regions
}

/// Greedy splitting until `n` regions or none can be split. Ties go to the region
/// made first, so the result does not depend on anything but the map.
fn split_most_energetic(cutter: &Cutter, regions: Vec<Region>, n: usize) -> Vec<Region> {
    let grid = cutter.grid;
    // Heap entries: (energy bits, Reverse(slot)). Non-negative f64s order like their
    // bits; slots are numbered in creation order, so ties go to the older region.
    let mut slots: Vec<Option<Region>> = Vec::with_capacity(n);
    let mut heap = BinaryHeap::new();
    let push = |slots: &mut Vec<Option<Region>>, heap: &mut BinaryHeap<(u64, Reverse<usize>)>, r: Region| {
        if grid.nonzero_cells(&r.cells) >= 2 {
            heap.push((cutter.energy(&r).to_bits(), Reverse(slots.len())));
        }
        slots.push(Some(r));
    };
    for r in regions {
        push(&mut slots, &mut heap, r);
    }
    let mut live = slots.len();
    while live < n {
        let Some((_, Reverse(slot))) = heap.pop() else { break };
        let r = slots[slot].take().expect("a region is split once");
        let (a, b) = split(cutter, &r).expect("regions in the heap are splittable");
        push(&mut slots, &mut heap, a);
        push(&mut slots, &mut heap, b);
        live += 1;
    }
    slots.into_iter().flatten().collect()
}

/// Which way a cut runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Axis {
    /// Cut at a column: the halves are left and right.
    X,
    /// Cut at a row: the halves are top and bottom.
    Y,
}

/// Split `r` in two by the cutter's method; `None` for a single non-empty cell.
fn split(cutter: &Cutter, r: &Region) -> Option<(Region, Region)> {
    let grid = cutter.grid;
    let cells = &r.cells;
    if grid.nonzero_cells(cells) < 2 {
        return None;
    }
    let (axis, cut, shared) = match cutter.method {
        Method::Variance => {
            let cut = variance::best_cut(grid, cells, r.shared.as_ref());
            let (axis, at) = (cut.axis, cut.at);
            let (a, b) = cut.halves();
            (axis, at, [Some(a), Some(b)])
        }
        Method::MedianCut => {
            let axis = longest_axis(grid, cells);
            (axis, balanced_cut(grid, cells, axis), [None, None])
        }
    };
    let (a, b) = match axis {
        Axis::X => (CellBox { x1: cut, ..*cells }, CellBox { x0: cut, ..*cells }),
        Axis::Y => (CellBox { y1: cut, ..*cells }, CellBox { y0: cut, ..*cells }),
    };
    let [sa, sb] = shared;
    Some((Region { cells: tighten(grid, a), shared: sa }, Region { cells: tighten(grid, b), shared: sb }))
}

/// The axis along which `r` is longest on the sphere: lat-long widths shrink by
/// `sin(theta)` at the region's central polar angle (Debevec 2005).
fn longest_axis(grid: &EnergyGrid, r: &CellBox) -> Axis {
    if r.width() < 2 {
        return Axis::Y;
    }
    if r.height() < 2 {
        return Axis::X;
    }
    let pi = std::f64::consts::PI;
    let theta = pi * (r.y0 + r.y1) as f64 * 0.5 / grid.height as f64;
    let width = r.width() as f64 * 2.0 * pi / grid.width as f64 * theta.sin();
    let height = r.height() as f64 * pi / grid.height as f64;
    if width >= height { Axis::X } else { Axis::Y }
}

/// The cut position (a column for X, a row for Y) strictly inside `r` whose first
/// part's energy is closest to half of `r`'s. `r` is tight, so both parts keep
/// some energy.
fn balanced_cut(grid: &EnergyGrid, r: &CellBox, axis: Axis) -> usize {
    let (lo, hi) = match axis {
        Axis::X => (r.x0, r.x1),
        Axis::Y => (r.y0, r.y1),
    };
    // Energy of r's part before position c (lo < c < hi), monotone in c.
    let prefix: Box<dyn Fn(usize) -> f64> = if grid.needs_direct_sums(r) {
        let cumulative = direct_cumulative(grid, r, axis);
        Box::new(move |c| cumulative[c - lo])
    } else {
        Box::new(move |c| match axis {
            Axis::X => grid.box_energy(&CellBox { x1: c, ..*r }),
            Axis::Y => grid.box_energy(&CellBox { y1: c, ..*r }),
        })
    };
    let half = 0.5 * prefix(hi);
    // Smallest c in [lo+1, hi-1] with prefix(c) >= half (or hi-1 if none).
    let a = first_where(lo + 1..hi - 1, |c| prefix(c) >= half);
    // The cut just before may be closer to half.
    if a > lo + 1 && (half - prefix(a - 1)) <= (prefix(a) - half) { a - 1 } else { a }
}

/// Exact cumulative energy along `axis` over `r`: entry `i` is the energy of the
/// first `i` columns (or rows) of `r`. Used where the summed-area table is too coarse.
fn direct_cumulative(grid: &EnergyGrid, r: &CellBox, axis: Axis) -> Vec<f64> {
    let len = match axis {
        Axis::X => r.width(),
        Axis::Y => r.height(),
    };
    let mut marginal = vec![0f64; len];
    for y in r.y0..r.y1 {
        for x in r.x0..r.x1 {
            let i = match axis {
                Axis::X => x - r.x0,
                Axis::Y => y - r.y0,
            };
            marginal[i] += grid.cell_energy(x, y);
        }
    }
    let mut cumulative = Vec::with_capacity(len + 1);
    let mut s = 0.0;
    cumulative.push(0.0);
    for m in marginal {
        s += m;
        cumulative.push(s);
    }
    cumulative
}

/// Shrink `r` to the bounding box of its non-zero cells (exact, by the count table).
fn tighten(grid: &EnergyGrid, r: CellBox) -> CellBox {
    let has = |b: CellBox| grid.nonzero_cells(&b) > 0;
    // The first non-empty column is the first i whose prefix [x0, i] has a cell; the
    // last is the first i after which nothing is left. Likewise for rows.
    let x0 = first_where(r.x0..r.x1 - 1, |i| has(CellBox { x1: i + 1, ..r }));
    let x1 = 1 + first_where(r.x0..r.x1 - 1, |i| !has(CellBox { x0: i + 1, ..r }));
    let r = CellBox { x0, x1, ..r };
    let y0 = first_where(r.y0..r.y1 - 1, |i| has(CellBox { y1: i + 1, ..r }));
    let y1 = 1 + first_where(r.y0..r.y1 - 1, |i| !has(CellBox { y0: i + 1, ..r }));
    CellBox { y0, y1, ..r }
}

/// The first `i` in `range` where the monotone predicate (false... then true...)
/// holds, or `range.end` if it holds nowhere: bisection.
fn first_where(range: std::ops::Range<usize>, pred: impl Fn(usize) -> bool) -> usize {
    let (mut a, mut b) = (range.start, range.end);
    while a < b {
        let m = a + (b - a) / 2;
        if pred(m) { b = m } else { a = m + 1 }
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::probe::{Layout, Probe};

    /// The greedy phase splits the most energetic region, ties going to the region
    /// made first: on a uniform map, whose four quarters hold the same energy bit for
    /// bit, the fifth light splits the first quarter and leaves the others whole.
    /// (Variance cuts, whose region energies are their marginals' exact sums; median
    /// cut reads them from the summed-area table, whose rounding breaks such ties:
    /// there the last quarter is split.)
    #[test]
    fn greedy_ties_go_to_the_older_region() {
        let probe = Probe { width: 64, height: 32, layout: Layout::LatLong, pixels: vec![[1.0; 3]; 64 * 32] };
        let method = Method::Variance;
        let grid = EnergyGrid::for_method(&probe, Domain::Sphere, method);
        let four = partition(&grid, 4, method).regions;
        let energies: Vec<u64> = four.iter().map(|r| grid.direct_energy(r).to_bits()).collect();
        assert!(energies.iter().all(|&e| e == energies[0]), "{method:?}: {four:?}");
        let five = partition(&grid, 5, method).regions;
        assert!(!five.contains(&four[0]), "{method:?}: {five:?}");
        assert!(four[1..].iter().all(|r| five.contains(r)), "{method:?}: {five:?}");
    }
}
