//! Which cell of a lat-long grid a direction falls in, without inverse
//! trigonometry for nearly every direction, and with exactly the answer of
//! [`Layout::pixel_of`] (its `acos` and `atan2`) for every one.
//!
//! The column depends on the azimuth alone and the row on the polar angle alone.
//! Each is measured by a cheap coordinate that grows with it, the "diamond angle"
//! (one unit a quadrant, a division instead of an arctangent): of `(-d.z, d.x)` for
//! the azimuth (0 to 4), of `(d.y, sqrt(d.x^2 + d.z^2))` for the polar angle (0 to
//! 2). The cell edges are placed on that scale once per grid, and the scale is cut
//! into buckets narrower than the space between two edges, so a bucket holds at most
//! one edge: a direction is on one side of it or the other, unless it lies within
//! a margin far wider than the rounding of either computation, where it takes
//! [`Layout::pixel_of`] itself.

use super::Layout;
use glam::DVec3;
use std::f64::consts::PI;

/// Buckets per grid cell along each axis. Edges are at least `pi / 2` cells of the
/// diamond scale apart (its slope per radian is between 1/2 and 1), so at 4 buckets a
/// cell no bucket holds two.
const BUCKETS_PER_CELL: usize = 4;

/// The margin kept around each edge: on the diamond scale (about radians), on the
/// sine of the azimuth to a meridian (`cell_near`'s columns: a sine of 1e-9 is an
/// angle of at least 1e-9) and on `d.y` against a parallel's cosine (its rows: a
/// step of 1e-9 in `cos theta` is at least 1e-9 in `theta`, as `sin theta <= 1`). Far
/// above the rounding of `pixel_of` (~1e-15), of the diamond angle and of the plane
/// tests (a few 1e-16).
const MARGIN: f64 = 1e-9;

/// One bucket: the cell below and above its edge (the same cell when it has none,
/// with the edge at -inf; a NaN edge sends every direction to `pixel_of`).
#[derive(Clone, Copy, Debug)]
struct Bucket {
    edge: f64,
    below: u32,
    above: u32,
}

/// One axis: buckets over `[0, span]` of a diamond scale.
#[derive(Clone, Debug)]
struct Axis {
    buckets: Vec<Bucket>,
    per_unit: f64,
}

impl Axis {
    /// `edges` ascending on the scale, `cells[i]` the cell below edge `i` and
    /// `cells[edges.len()]` the one above the last.
    fn new(span: f64, count: usize, edges: &[f64], cells: &[u32]) -> Self {
        let per_unit = count as f64 / span;
        let buckets = (0..count)
            .map(|b| {
                let (lo, hi) = (b as f64 / per_unit - MARGIN, (b + 1) as f64 / per_unit + MARGIN);
                let first = edges.partition_point(|&e| e < lo);
                let last = edges.partition_point(|&e| e <= hi);
                match last - first {
                    0 => Bucket { edge: f64::NEG_INFINITY, below: cells[first], above: cells[first] },
                    1 => Bucket { edge: edges[first], below: cells[first], above: cells[first + 1] },
                    _ => Bucket { edge: f64::NAN, below: 0, above: 0 },
                }
            })
            .collect();
        Axis { buckets, per_unit }
    }

    /// The cell at scale value `t`, or `None` within the margin of an edge (or for NaN).
    #[inline]
    fn cell(&self, t: f64) -> Option<u32> {
        let i = ((t * self.per_unit) as usize).min(self.buckets.len() - 1);
        let b = self.buckets[i];
        if t > b.edge + MARGIN {
            Some(b.above)
        } else if t < b.edge - MARGIN {
            Some(b.below)
        } else {
            None
        }
    }
}

/// Steps a walk from a nearby cell takes along each axis before it gives up.
const WALK_STEPS: usize = 3;

/// Tables for one `w x h` lat-long grid.
#[derive(Clone, Debug)]
pub struct LatLongCells {
    w: usize,
    h: usize,
    cols: Axis,
    rows: Axis,
    /// `(sin, cos)` of the azimuth of column edge `j` in `0..=w` (edge `j` starts
    /// column `j`; edge `w` is edge 0 again, the seam), for [`LatLongCells::cell_near`].
    meridians: Vec<(f64, f64)>,
    /// `cos` of the polar angle of row edge `k` in `0..=h` (edge `k` starts row `k`).
    parallels: Vec<f64>,
}

impl LatLongCells {
    pub fn new(w: usize, h: usize) -> Self {
        // Columns. pixel_of takes u = atan2(d.x, -d.z) / (2 pi) + 0.5 and the column
        // floor(u w) mod w; on the azimuth psi in [0, 2 pi) that is floor(v) mod w with
        // v = (psi / (2 pi) + 0.5) w, in [w/2, 3w/2]: an edge at every integer v.
        let (first, last) = (w.div_ceil(2), (3 * w) / 2);
        let col_edges: Vec<f64> = (first..=last)
            .map(|j| {
                let (s, c) = (2.0 * PI * (j as f64 / w as f64 - 0.5)).sin_cos();
                diamond(c, s).unwrap_or(0.0)
            })
            .collect();
        let col_cells: Vec<u32> = (first - 1..=last).map(|j| (j % w) as u32).collect();
        // Rows: theta in [0, pi], row floor(theta h / pi) clamped; edges at k = 1..h-1.
        let row_edges: Vec<f64> = (1..h)
            .map(|k| {
                let (s, c) = (PI * k as f64 / h as f64).sin_cos();
                diamond(c, s).unwrap_or(0.0)
            })
            .collect();
        let row_cells: Vec<u32> = (0..h as u32).collect();
        LatLongCells {
            w,
            h,
            cols: Axis::new(4.0, BUCKETS_PER_CELL * w, &col_edges, &col_cells),
            rows: Axis::new(2.0, BUCKETS_PER_CELL * h, &row_edges, &row_cells),
            meridians: (0..=w).map(|j| (2.0 * PI * (j as f64 / w as f64 - 0.5)).sin_cos()).collect(),
            parallels: (0..=h).map(|k| (PI * k as f64 / h as f64).cos()).collect(),
        }
    }

    /// The cell of unit direction `d`, found by walking from cell `near` (the
    /// previous pixel's, say) with plane tests instead of divisions: `d` is in
    /// column `c` when it lies past the meridian plane of edge `c` and before that of
    /// edge `c + 1`, and in row `k` when `cos theta_(k+1) < d.y <= cos theta_k`. Each
    /// test is decided only when `d` is farther than the margin from the edge (`|sin|`
    /// of the azimuth to it, or `|d.y - cos theta|`, over `MARGIN`), so the cell is
    /// exactly [`LatLongCells::cell`]'s; `None` when a test is that close, when `d`
    /// is not within a few cells of `near`, or at a pole, for the caller to take
    /// [`LatLongCells::cell`].
    #[inline]
    pub fn cell_near(&self, d: DVec3, near: (usize, usize)) -> Option<(usize, usize)> {
        Some((self.column_near(d, near.0)?, self.row_near(d.y, near.1)?))
    }

    /// [`LatLongCells::cell_near`]'s column: with `(alpha, beta) = rho (cos phi, sin phi)`
    /// the azimuth's coordinates (`pixel_of`'s `atan2(d.x, -d.z)`), `rho sin(phi - psi_j)
    /// = beta cos psi_j - alpha sin psi_j` is positive past edge `j`. A column spans
    /// `2 pi / w`, under half a turn from `w = 3` on, so its two half-planes meet in it alone.
    #[inline]
    fn column_near(&self, d: DVec3, mut c: usize) -> Option<usize> {
        let (alpha, beta) = (-d.z, d.x);
        let margin2 = MARGIN * MARGIN * (alpha * alpha + beta * beta);
        if self.w < 3 || margin2.is_nan() || margin2 <= 0.0 {
            return None; // a pole (no azimuth), or a grid too coarse for half-planes
        }
        let past = |j: usize| {
            let (sin, cos) = self.meridians[j];
            beta * cos - alpha * sin
        };
        for _ in 0..WALK_STEPS {
            let start = past(c);
            if start * start <= margin2 {
                return None;
            }
            if start < 0.0 {
                c = if c == 0 { self.w - 1 } else { c - 1 };
                continue;
            }
            let end = past(c + 1);
            if end * end <= margin2 {
                return None;
            }
            if end > 0.0 {
                c = if c + 1 == self.w { 0 } else { c + 1 };
                continue;
            }
            return Some(c);
        }
        None
    }

    /// [`LatLongCells::cell_near`]'s row, from `y = d.y`: row 0 has no upper edge
    /// and row `h - 1` no lower one (`pixel_of` clamps the polar angle there).
    #[inline]
    fn row_near(&self, y: f64, mut k: usize) -> Option<usize> {
        if y.is_nan() {
            return None;
        }
        for _ in 0..WALK_STEPS {
            if k > 0 {
                let above = y - self.parallels[k];
                if above.abs() <= MARGIN {
                    return None;
                }
                if above > 0.0 {
                    k -= 1;
                    continue;
                }
            }
            if k + 1 < self.h {
                let below = y - self.parallels[k + 1];
                if below.abs() <= MARGIN {
                    return None;
                }
                if below < 0.0 {
                    k += 1;
                    continue;
                }
            }
            return Some(k);
        }
        None
    }

    /// The grid's width in cells.
    pub fn width(&self) -> usize {
        self.w
    }

    /// `Layout::LatLong.pixel_of(d, w, h)`, the same cell for every `d`.
    #[inline]
    pub fn cell(&self, d: DVec3) -> (usize, usize) {
        let col = diamond(-d.z, d.x).and_then(|p| self.cols.cell(p));
        let row = diamond(d.y, (d.x * d.x + d.z * d.z).sqrt()).and_then(|p| self.rows.cell(p));
        match (col, row) {
            (Some(c), Some(r)) => (c as usize, r as usize),
            _ => Layout::LatLong.pixel_of(d, self.w, self.h),
        }
    }
}

/// Diamond angle of `(x, y)` in `[0, 4]`, increasing with `atan2(y, x)` taken in
/// `[0, 2 pi)`: quadrant `q` plus `y' / (x' + y')` in that quadrant's own axes.
/// `None` at the origin.
#[inline]
fn diamond(x: f64, y: f64) -> Option<f64> {
    if x == 0.0 && y == 0.0 || x.is_nan() || y.is_nan() {
        return None;
    }
    Some(if y >= 0.0 {
        if x > 0.0 { y / (x + y) } else { 1.0 - x / (y - x) }
    } else if x < 0.0 {
        2.0 - y / (-x - y)
    } else {
        3.0 + x / (x - y)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every direction of a fine spiral, the poles, the seam and the cell edges
    /// land where `pixel_of` puts them.
    #[test]
    fn same_cells_as_pixel_of() {
        for (w, h) in [(2, 1), (64, 32), (1024, 512), (7, 3), (1, 1)] {
            let cells = LatLongCells::new(w, h);
            let check = |d: DVec3| {
                let d = d.normalize();
                assert_eq!(cells.cell(d), Layout::LatLong.pixel_of(d, w, h), "{w}x{h} {d:?}");
            };
            let n = 200_000;
            for i in 0..n {
                let y = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let phi = i as f64 * 2.399963229728653;
                let s = (1.0 - y * y).sqrt();
                check(DVec3::new(s * phi.sin(), y, -s * phi.cos()));
            }
            for d in [DVec3::Y, DVec3::NEG_Y, DVec3::Z, DVec3::NEG_Z, DVec3::X, DVec3::NEG_X] {
                check(d);
            }
            // Directions at and a hair either side of every cell edge.
            for k in 0..=w {
                for eps in [-1e-12, 0.0, 1e-12] {
                    let phi = 2.0 * PI * (k as f64 / w as f64 - 0.5) + eps;
                    check(DVec3::new(0.6 * phi.sin(), 0.8, -0.6 * phi.cos()));
                }
            }
            for k in 0..=h {
                for eps in [-1e-12, 0.0, 1e-12] {
                    let theta = PI * k as f64 / h as f64 + eps;
                    check(DVec3::new(theta.sin() * 0.3, theta.cos(), -theta.sin() * 0.9539392014169456));
                }
            }
        }
    }

    /// The walk from a nearby cell gives `cell`'s answer whenever it answers: on a
    /// spiral of directions, from cells up to four away in each
    /// axis (across the seam), and a hair either side of edges; and on the spiral it
    /// answers from the cell itself and its neighbours for nearly every direction.
    #[test]
    fn walk_from_a_near_cell_agrees_with_cell() {
        for (w, h) in [(3, 1), (4, 2), (64, 32), (1024, 512), (7, 3)] {
            let cells = LatLongCells::new(w, h);
            let (mut asked, mut answered) = (0, 0);
            let mut check = |d: DVec3, counted: bool| {
                let d = d.normalize();
                let want = cells.cell(d);
                for dx in -4i64..=4 {
                    for dy in -4i64..=4 {
                        let near = (
                            (want.0 as i64 + dx).rem_euclid(w as i64) as usize,
                            (want.1 as i64 + dy).clamp(0, h as i64 - 1) as usize,
                        );
                        let got = cells.cell_near(d, near);
                        if let Some(got) = got {
                            assert_eq!(got, want, "{w}x{h} {d:?} from {near:?}");
                        }
                        if counted && dx.abs() <= 1 && dy.abs() <= 1 {
                            asked += 1;
                            answered += got.is_some() as usize;
                        }
                    }
                }
            };
            let n = 20_000;
            for i in 0..n {
                let y = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let phi = i as f64 * 2.399963229728653;
                let s = (1.0 - y * y).sqrt();
                check(DVec3::new(s * phi.sin(), y, -s * phi.cos()), true);
            }
            for k in 0..=w {
                for eps in [-1e-12, 0.0, 1e-12, 1e-8] {
                    let phi = 2.0 * PI * (k as f64 / w as f64 - 0.5) + eps;
                    check(DVec3::new(0.6 * phi.sin(), 0.8, -0.6 * phi.cos()), false);
                }
            }
            for k in 0..=h {
                for eps in [-1e-12, 0.0, 1e-12, -1e-8] {
                    let theta = PI * k as f64 / h as f64 + eps;
                    check(DVec3::new(theta.sin() * 0.3, theta.cos(), -theta.sin() * 0.9539392014169456), false);
                }
            }
            assert!(answered as f64 > 0.99 * asked as f64, "{w}x{h}: {answered} of {asked}");
        }
    }

    #[test]
    fn diamond_angle_is_monotone_in_azimuth() {
        let mut last = -1.0;
        for i in 0..10_000 {
            let psi = 2.0 * PI * i as f64 / 10_000.0;
            let p = diamond(psi.cos(), psi.sin()).unwrap();
            assert!(p > last, "{psi}");
            last = p;
        }
        assert_eq!(diamond(0.0, 0.0), None);
    }
}
