//! Partitioning a lat-long map without its seam (issue 12, item 3).
//!
//! A box partition of the lat-long grid cannot hold a source that crosses the
//! `u = 0 / 1` edge in one region: the edge is a cut made before any other. The
//! map is therefore partitioned rolled so that the seam falls on its darkest
//! column, where a cut costs least, and the results are rolled back: a roll of
//! `k` columns is a rotation by `2 pi k / W` about `+y` (CONVENTIONS section 1:
//! `phi` grows with the column), which the lights' directions undergo exactly and
//! the pixel values, solid angles and so energies not at all.
//!
//! Boxes are rolled back as boxes whose columns run modulo the width: `x0 < W`
//! and `x1` up to `x0 + W`, a box with `x1 > W` wrapping over the seam
//! ([`CellBox::wrapped_parts`] gives its two pieces).

use crate::lights::Conversion;
use crate::partition::{CellBox, Domain, EnergyGrid};
use crate::probe::{Layout, Probe};
use glam::DVec3;

/// The column of a lat-long grid with the least energy (the first on ties), or
/// `None` for a grid that is not the probe itself (an angular probe's
/// resampling) or has nothing to roll.
pub fn darkest_column(grid: &EnergyGrid) -> Option<usize> {
    column_energies(grid).map(|columns| darkest(&columns))
}

/// How much brighter than the median column a column at the seam must be for the
/// roll to be worth its cost (a rolled copy of the map and of its tables): a source
/// across the seam makes its columns many times the median, an ordinary sky's seam
/// columns are within a few times of it.
pub const SEAM_RATIO: f64 = 4.0;

/// The roll [`convert`](super::convert) makes by default: to the darkest column, and
/// only when the seam holds light worth keeping whole (a seam column above
/// [`SEAM_RATIO`] times the median column's energy) and is not itself the darkest.
pub fn roll_needed(grid: &EnergyGrid) -> Option<usize> {
    let columns = column_energies(grid)?;
    let k = darkest(&columns);
    let mut sorted = columns.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let seam = columns[0].max(columns[columns.len() - 1]);
    (k > 0 && seam > SEAM_RATIO * median).then_some(k)
}

/// Each column's energy, or `None` for a grid that cannot be rolled.
fn column_energies(grid: &EnergyGrid) -> Option<Vec<f64>> {
    if grid.is_resampled() || grid.width < 2 {
        return None;
    }
    // Summed cell by cell, top to bottom: columns holding the same values give the
    // same sums (the table's differences would break such ties by rounding). Blocks
    // of columns run in parallel, each column still summed in row order.
    use rayon::prelude::*;
    const BLOCK: usize = 512;
    let mut columns = vec![0f64; grid.width];
    columns.par_chunks_mut(BLOCK).enumerate().for_each(|(b, block)| grid.add_column_energies(b * BLOCK, block));
    Some(columns)
}

/// The first column with the least energy.
fn darkest(columns: &[f64]) -> usize {
    let mut best = 0;
    for (x, &e) in columns.iter().enumerate() {
        if e < columns[best] {
            best = x;
        }
    }
    best
}

/// `probe` rolled left by `k` columns: column `x` of the result is column
/// `(x + k) mod W` of the probe.
pub fn rolled(probe: &Probe, k: usize) -> Probe {
    let w = probe.width;
    let mut pixels = Vec::with_capacity(probe.pixels.len());
    for row in probe.pixels.chunks_exact(w) {
        pixels.extend_from_slice(&row[k..]);
        pixels.extend_from_slice(&row[..k]);
    }
    Probe { width: w, height: probe.height, layout: Layout::LatLong, pixels }
}

/// Rotation by `a` about `+y` in the direction of growing `phi`: with
/// `w = (sin t sin p, cos t, -sin t cos p)`, `p -> p + a` gives
/// `x' = x cos a - z sin a`, `z' = x sin a + z cos a`.
pub fn rotate_phi(d: DVec3, a: f64) -> DVec3 {
    let (s, c) = a.sin_cos();
    DVec3::new(d.x * c - d.z * s, d.y, d.x * s + d.z * c)
}

/// The angle a roll of `k` columns of a `w`-wide map turns by.
pub fn roll_angle(k: usize, w: usize) -> f64 {
    2.0 * std::f64::consts::PI * k as f64 / w as f64
}

/// The domain as the rolled map sees it.
pub fn rolled_domain(domain: Domain, k: usize, w: usize) -> Domain {
    match domain {
        Domain::Sphere => Domain::Sphere,
        Domain::Hemisphere(n) => Domain::Hemisphere(rotate_phi(n, -roll_angle(k, w))),
    }
}

/// Turn a conversion made on the map rolled by `k` columns back into the
/// probe's coordinates: directions rotated, boxes shifted (wrapping past the seam).
pub fn unroll(conversion: &mut Conversion, k: usize, w: usize) {
    let a = roll_angle(k, w);
    let shift = |b: &mut CellBox| {
        let (x0, x1) = (b.x0 + k, b.x1 + k);
        (b.x0, b.x1) = if x0 >= w { (x0 - w, x1 - w) } else { (x0, x1) };
    };
    for l in &mut conversion.lights {
        l.direction = rotate_phi(l.direction, a).normalize();
        shift(&mut l.region);
    }
    conversion.partition.regions.iter_mut().for_each(shift);
    if let Some(cells) = &mut conversion.cells {
        cells.roll = k;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::partition::Domain;

    /// The default rolls only a map whose seam holds light: a sun across it, not an
    /// even sky, nor a map whose seam is already its darkest column.
    #[test]
    fn the_roll_is_made_only_where_the_seam_holds_light() {
        let (w, h) = (64, 32);
        let sky = |x: usize| 1.0 + 0.5 * (x as f32 / w as f32 * std::f32::consts::TAU).cos();
        let mut probe = Probe {
            width: w,
            height: h,
            layout: Layout::LatLong,
            pixels: (0..w * h).map(|i| [sky(i % w); 3]).collect(),
        };
        let grid = EnergyGrid::new(&probe, Domain::Sphere);
        assert_eq!(roll_needed(&grid), None, "an even sky keeps its seam");
        probe.pixels[10 * w] = [5000.0; 3];
        probe.pixels[10 * w + w - 1] = [5000.0; 3];
        let grid = EnergyGrid::new(&probe, Domain::Sphere);
        assert_eq!(roll_needed(&grid), darkest_column(&grid));
        assert!(roll_needed(&grid).is_some_and(|k| k > 0));
        // The same sun in the middle of the map: nothing to keep whole at the seam.
        probe.pixels[10 * w] = [sky(0); 3];
        probe.pixels[10 * w + w - 1] = [sky(w - 1); 3];
        probe.pixels[10 * w + w / 2] = [5000.0; 3];
        let grid = EnergyGrid::new(&probe, Domain::Sphere);
        assert_eq!(roll_needed(&grid), None);
    }

    /// Rolling the map by `k` columns turns every pixel's direction by `roll_angle`.
    #[test]
    fn a_roll_is_a_rotation_about_y() {
        let (w, h) = (16, 8);
        for k in [1, 5, 15] {
            for y in 0..h {
                for x in 0..w {
                    let rolled = Layout::LatLong.direction_at(x as f64 + 0.5, y as f64 + 0.5, w, h).unwrap();
                    let src = ((x + k) % w) as f64 + 0.5;
                    let original = Layout::LatLong.direction_at(src, y as f64 + 0.5, w, h).unwrap();
                    assert!((rotate_phi(rolled, roll_angle(k, w)) - original).length() < 1e-12, "{k} {x} {y}");
                }
            }
        }
    }
}
