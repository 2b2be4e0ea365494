//! Cutting at the horizon first, for scenes on a ground plane whose plane is not
//! known (issue 12, item 2).
//!
//! A whole-sphere region that straddles the horizon (`y = 0` in the probe frame,
//! CONVENTIONS section 1) puts its light at its energy-weighted mean direction,
//! which can lie below the horizon although most of its energy is above it: a
//! ground plane then occludes the light, and that energy is lost from the scene.
//! Cutting the sphere at the horizon before anything else means that no region
//! straddles it: every light of the upper part is above the horizon (the mean of
//! directions with `y > 0` has `y > 0`), every light of the lower part below.

use super::{CellBox, Cutter, EnergyGrid, Method, Partition, Region, Shortfall, partition_box, split_most_energetic};

/// The grid row where the upper hemisphere ends: lat-long row `y` spans polar
/// angles `[pi y / h, pi (y + 1) / h]`, so rows `[0, h / 2)` lie above `y = 0`
/// (for an odd height the middle row, centred on the horizon, goes below).
pub fn horizon_row(grid: &EnergyGrid) -> usize {
    grid.height / 2
}

/// How the budget is shared between the two parts: in proportion to `E^(2/3)`.
///
/// A part of energy `E` cut into `k` regions has regions about `1 / sqrt(k)` of
/// its size across (the sphere is two-dimensional), and its lights' error grows
/// with their regions' size: about `E / sqrt(k)`. The total `sum_i E_i k_i^(-1/2)`
/// under `sum_i k_i = n` is least for `k_i` proportional to `E_i^(2/3)` (a
/// Lagrange multiplier: `E_i k_i^(-3/2)` equal for all parts). In proportion to
/// `E` itself, a probe whose light is mostly below the horizon (grace: a fifth
/// above) leaves three of 16 lights for everything a scene on the ground sees.
const SHARE_EXPONENT: f64 = 2.0 / 3.0;

/// [`super::partition`] with the sphere cut at the horizon first: the upper and
/// lower parts are partitioned separately, the budget shared by
/// [`SHARE_EXPONENT`] (at least one light each when both have some), and whatever
/// a part cannot use is spent by the greedy rule on the whole list.
pub fn partition_at_horizon(grid: &EnergyGrid, n: usize, method: Method) -> Partition {
    assert!(n >= 1, "a partition needs n >= 1");
    let whole = CellBox { x0: 0, y0: 0, x1: grid.width, y1: grid.height };
    let row = horizon_row(grid);
    let parts = [CellBox { y1: row, ..whole }, CellBox { y0: row, ..whole }];
    let lit: Vec<CellBox> = parts.into_iter().filter(|b| b.height() > 0 && grid.nonzero_cells(b) > 0).collect();
    if n < 2 || lit.len() < 2 {
        // Nothing to separate (one light, or all the energy on one side).
        return super::partition(grid, n, method);
    }
    let energy: Vec<f64> = lit.iter().map(|b| grid.box_energy(b)).collect();
    let (a, b) = (energy[0].powf(SHARE_EXPONENT), energy[1].powf(SHARE_EXPONENT));
    let upper = ((n as f64 * a / (a + b)).round() as usize).clamp(1, n - 1);
    let cutter = Cutter { grid, method };
    // The two parts are cut independently, so at once (each pass within a part is
    // parallel too, but a part's first cuts are one or two regions wide).
    let (mut regions, lower) =
        rayon::join(|| partition_box(&cutter, lit[0], upper), || partition_box(&cutter, lit[1], n - upper));
    regions.extend(lower);
    if regions.len() < n {
        regions = split_most_energetic(&cutter, regions, n);
    }
    let regions = Region::cells_of(regions);
    let shortfall = (regions.len() < n).then_some(Shortfall::TooFewNonZeroCells(regions.len()));
    Partition { method, regions, requested: n, shortfall }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::partition::Domain;
    use crate::probe::{Layout, Probe};

    /// A sky brighter above the horizon than below, with a band of light just
    /// under it: no region crosses the horizon row, the budget is all spent, and
    /// the upper part gets the larger share.
    #[test]
    fn no_region_straddles_the_horizon() {
        let (w, h) = (64, 32);
        let pixels = (0..w * h)
            .map(|i| {
                let y = i / w;
                let v = if y < h / 2 {
                    4.0
                } else if y < h / 2 + 2 {
                    3.0
                } else {
                    0.2
                };
                [v + (i % 5) as f32 * 0.1; 3]
            })
            .collect();
        let probe = Probe { width: w, height: h, layout: Layout::LatLong, pixels };
        let grid = EnergyGrid::new(&probe, Domain::Sphere);
        for n in [2, 5, 16, 64] {
            let p = partition_at_horizon(&grid, n, Method::MedianCut);
            assert_eq!(p.regions.len(), n);
            let row = horizon_row(&grid);
            assert!(p.regions.iter().all(|r| r.y1 <= row || r.y0 >= row), "{n}: {:?}", p.regions);
            let upper = p.regions.iter().filter(|r| r.y1 <= row).count();
            assert!(upper >= n - upper, "{n}: {upper} above");
        }
    }
}
