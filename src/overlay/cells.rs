//! Cell boundaries: after a refinement (`fit::refine`) the regions are cells, unions
//! of blocks split pixel by pixel along their edges, not boxes; their boundaries are
//! found in the output image itself, as the pixels whose cell differs from the cell
//! of the pixel right of them or below them.

use crate::partition::EnergyGrid;
use crate::partition::cells::CellMap;
use crate::probe::{Layout, Probe};
use rayon::prelude::*;

/// A pixel of [`cell_image`] in no cell.
pub const NO_CELL: u32 = u32::MAX;

/// The cell of every output pixel of a `w x h` image in `layout` (the probe pixel
/// its centre's direction falls in decides), [`NO_CELL`] where no cell is: outside
/// an angular image's circle or outside the domain. (4 bytes a pixel: an
/// `Option<u32>` took 8, 18 MB more fresh pages on the studio probe.)
pub fn cell_image(probe: &Probe, grid: &EnergyGrid, cells: &CellMap, layout: Layout, w: usize, h: usize) -> Vec<u32> {
    // A lat-long picture of a lat-long probe at its own size: each picture pixel is
    // the probe's pixel (the round trip through its direction gives it back), without
    // the trigonometry that was a third of a 3000x1500 overlay's time. (An angular
    // picture's corners look at no direction, so it keeps the round trip.)
    let same_pixels =
        layout == Layout::LatLong && probe.layout == Layout::LatLong && (w, h) == (probe.width, probe.height);
    (0..h)
        .into_par_iter()
        .flat_map_iter(|y| {
            (0..w).map(move |x| {
                let (px, py) = if same_pixels {
                    (x, y)
                } else {
                    let Some(d) = layout.direction_at(x as f64 + 0.5, y as f64 + 0.5, w, h) else { return NO_CELL };
                    probe.layout.pixel_of(d, probe.width, probe.height)
                };
                cells.cell_of_pixel(grid, px, py).unwrap_or(NO_CELL)
            })
        })
        .collect()
}

/// The pixels of `image` (`w` wide) on a boundary between two cells: whose cell
/// differs from the right neighbour's (across the seam of a lat-long image, whose
/// left and right edges meet) or from the one below. Pixels without a cell are no
/// boundary.
pub fn boundary_pixels(image: &[u32], w: usize, layout: Layout) -> Vec<(usize, usize)> {
    let h = image.len() / w.max(1);
    let at = |x: usize, y: usize| Some(image[y * w + x]).filter(|&c| c != NO_CELL);
    let mut out = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let Some(c) = at(x, y) else { continue };
            let right = match (x + 1 < w, layout) {
                (true, _) => Some(at(x + 1, y)),
                (false, Layout::LatLong) => Some(at(0, y)),
                (false, Layout::Angular) => None,
            };
            let below = (y + 1 < h).then(|| at(x, y + 1));
            if [right, below].into_iter().flatten().any(|n| n.is_some_and(|n| n != c)) {
                out.push((x, y));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boundaries_are_where_the_cell_changes_and_wrap_in_lat_long() {
        // Two cells in a 4x2 lat-long image: columns 0-1 and 2-3.
        let image: Vec<u32> = [0, 0, 1, 1, 0, 0, 1, 1].to_vec();
        assert_eq!(boundary_pixels(&image, 4, Layout::LatLong), vec![(1, 0), (3, 0), (1, 1), (3, 1)]);
        // An angular image does not wrap, and a pixel without a cell is no boundary.
        let image = vec![0, 1, NO_CELL, 1];
        assert_eq!(boundary_pixels(&image, 2, Layout::Angular), vec![(0, 0)]);
    }
}
