//! The cells a refinement made (`fit::refine`): which cell each probe pixel
//! belongs to, kept block by block (a cell is a union of whole blocks of pixels,
//! each block split at the horizon into at most two parts), so that the overlay
//! can draw the cells' boundaries instead of the boxes they started from.

use super::EnergyGrid;
use super::horizon::horizon_row;
use glam::DVec3;

/// Which cell every pixel of the domain went to, by blocks of pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct CellMap {
    /// Pixels per side of a block.
    pub block: usize,
    /// Blocks per row of the (rolled) map.
    pub blocks_x: usize,
    /// Per block (row-major), the cell of its pixels above the horizon and of those
    /// below it ([`pixel_side`]): `u32::MAX` for a part with no pixel, [`CellMap::MIXED`]
    /// for a part a cell boundary crosses, whose pixels each belong to their nearest
    /// allowed centre. A cell is named by the index of the region it started from,
    /// not by the light's place in the sorted list.
    pub labels: Vec<[u32; 2]>,
    /// Columns the map was rolled left by before the cells were made (`fit::seam`):
    /// probe column `x` is column `(x + W - roll) mod W` of the blocks, and the
    /// centres are in the rolled map's frame.
    pub roll: usize,
    /// The directions the cells are the nearest-light cells of.
    pub centres: Vec<DVec3>,
    /// For each [`CellMap::MIXED`] part `2 * block + side`, the lights (indices into
    /// `centres`, in index order) one of its pixels can be nearest to among those it
    /// may join: `near[near_start[part]..near_start[part + 1]]`, empty for the other
    /// parts. The lists the exact cells were summed with (`fit::refine`), so a
    /// pixel's cell here is the one its light was given.
    pub near_start: Vec<u32>,
    pub near: Vec<u32>,
}

impl CellMap {
    /// The label of a block part split pixel by pixel.
    pub const MIXED: u32 = u32::MAX - 1;

    /// The cell of probe pixel `(x, y)` of `grid`'s probe, `None` outside the domain.
    pub fn cell_of_pixel(&self, grid: &EnergyGrid, x: usize, y: usize) -> Option<u32> {
        let side = pixel_side(grid, x, y)?;
        let (probe, geometry) = grid.probe();
        let xr = (x + probe.width - self.roll % probe.width) % probe.width;
        let part = 2 * ((y / self.block) * self.blocks_x + xr / self.block) + side;
        let cell = self.labels.get(part / 2)?[side];
        if cell != Self::MIXED {
            return (cell != u32::MAX).then_some(cell);
        }
        // The nearest of the part's lights (the first on ties), from the direction of
        // the pixel in the frame the cells were made in.
        let (_, w) = geometry.at(xr, y)?;
        let lights = &self.near[self.near_start[part] as usize..self.near_start[part + 1] as usize];
        nearest_centre(lights.iter().map(|&i| i as usize), &self.centres, w).map(|i| i as u32)
    }
}

/// The centre among `candidates` (indices into `centres`) with the largest
/// `c . w`, the first on ties: the cell a direction `w` belongs to. Any list that
/// holds the nearest centre, in index order, gives the same answer.
#[inline]
pub fn nearest_centre(candidates: impl Iterator<Item = usize>, centres: &[DVec3], w: DVec3) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for i in candidates {
        let d = centres[i].dot(w);
        if best.is_none_or(|(_, b)| d > b) {
            best = Some((i, d));
        }
    }
    best.map(|(i, _)| i)
}

/// The side of the horizon probe pixel `(x, y)` is on, as the horizon cut sees it
/// (its grid cell's row: 0 above [`horizon_row`], 1 from it on), or `None` for a
/// pixel outside the domain (or outside an angular map's circle).
#[inline]
pub fn pixel_side(grid: &EnergyGrid, x: usize, y: usize) -> Option<usize> {
    pixel_side_at(grid, x, y).map(|(side, _)| side)
}

/// [`pixel_side`] with the pixel's `(solid angle, direction)` from the same
/// lookup, for loops that need both (on an angular map the direction is the
/// cost).
#[inline(always)]
pub fn pixel_side_at(grid: &EnergyGrid, x: usize, y: usize) -> Option<(usize, (f64, DVec3))> {
    let (_, geometry) = grid.probe();
    let at @ (_, w) = geometry.at(x, y)?;
    if !grid.domain.contains(w) {
        return None;
    }
    let cell = grid.source_cell(x, y)?;
    Some(((cell / grid.width >= horizon_row(grid)) as usize, at))
}
