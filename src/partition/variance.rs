//! Variance-minimising cuts (Viriyothai & Debevec, "Variance Minimization Light
//! Probe Sampling", SIGGRAPH 2009 poster; CONVENTIONS section 3).
//!
//! The variance of a region is measured on the sphere: with energies `E_p` and
//! unit directions `w_p`, `sum E_p |w_p - c|^2` is least for `c = M / E` (`M =
//! sum E_p w_p`, `E = sum E_p`), where it equals `E - |M|^2 / E` because
//! `|w_p| = 1`. Prefix sums of `E` and `M` along an axis therefore give the
//! variance of both halves of every cut in O(1); building them costs one pass
//! over the region.

use super::{Axis, CellBox, EnergyGrid};
use glam::DVec3;

/// The cut (axis and position strictly inside `r`) minimising the larger of the
/// two halves' variances. `r` is tight, so both halves keep some energy.
pub(super) fn best_cut(grid: &EnergyGrid, r: &CellBox) -> (Axis, usize) {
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
            // Strictly better only: ties keep the first axis (X) and the first position.
            if best.is_none_or(|(b, _, _)| worst < b) {
                best = Some((worst, axis, lo + i + 1));
            }
        }
    }
    let (_, axis, cut) = best.expect("a tight region of two or more cells has a cut");
    (axis, cut)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::partition::Domain;
    use crate::probe::{Layout, Probe};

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
        let (axis, cut) = best_cut(&grid, &r);
        let chosen = worst(axis, cut);
        for c in r.x0 + 1..r.x1 {
            assert!(chosen <= worst(Axis::X, c) * (1.0 + 1e-9));
        }
        for c in r.y0 + 1..r.y1 {
            assert!(chosen <= worst(Axis::Y, c) * (1.0 + 1e-9));
        }
    }
}
