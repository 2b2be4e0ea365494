//! Which cell of a lat-long grid a direction falls in, without inverse
//! trigonometry for nearly every direction, and with exactly the answer of
//! [`Layout::pixel_of`] (its `acos` and `atan2`) for every one.
//!
//! The row depends on `d.y` alone and the column on the azimuth alone, through
//! monotone functions. Each is cut into many small buckets of a cheap monotone
//! coordinate (`d.y` itself; for the azimuth the "diamond angle" `0..4` of
//! `(-d.z, d.x)`, one unit a quadrant); a bucket that lies, with a margin far
//! wider than the rounding of either computation, inside one cell answers for
//! its directions. The few directions in buckets that meet a cell edge take
//! [`Layout::pixel_of`] itself.

use super::Layout;
use glam::DVec3;
use std::f64::consts::{FRAC_PI_2, PI};

/// Buckets per grid cell along each axis: the share of directions that fall
/// back to `pixel_of` is about the inverse.
const BUCKETS_PER_CELL: usize = 32;

/// The margin (radians) kept between a bucket and a cell edge: far above the
/// rounding of `pixel_of` (~1e-15) and of the bucket coordinates.
const MARGIN: f64 = 1e-9;

/// Marks a bucket that meets a cell edge.
const MIXED: u32 = u32::MAX;

/// Tables for one `w x h` lat-long grid.
#[derive(Clone, Debug)]
pub struct LatLongCells {
    w: usize,
    h: usize,
    /// Cell column per diamond-angle bucket, or [`MIXED`].
    cols: Vec<u32>,
    /// Cell row per `d.y` bucket, or [`MIXED`].
    rows: Vec<u32>,
}

impl LatLongCells {
    pub fn new(w: usize, h: usize) -> Self {
        let (nc, nr) = (BUCKETS_PER_CELL * w, BUCKETS_PER_CELL * h);
        // Column of unwrapped azimuth psi in [0, 2 pi] as pixel_of computes it
        // from atan2 in (-pi, pi]: the same u, one turn later, wraps the same way.
        let col = |psi: f64| column(psi / (2.0 * PI) + 0.5, w);
        let col_edges: Vec<(u32, u32)> = (0..=nc)
            .map(|e| {
                let psi = diamond_to_azimuth(4.0 * e as f64 / nc as f64);
                (col(psi - MARGIN), col(psi + MARGIN))
            })
            .collect();
        let cols = (0..nc).map(|b| pure(col_edges[b].0, col_edges[b + 1].1)).collect();
        // Row of polar angle theta; bucket e of d.y covers [-1 + 2e/nr, -1 + 2(e+1)/nr],
        // where theta falls from acos of its low edge to acos of its high edge.
        let row = |theta: f64| row(theta / PI * h as f64, h);
        let row_edges: Vec<(u32, u32)> = (0..=nr)
            .map(|e| {
                let theta = (-1.0 + 2.0 * e as f64 / nr as f64).clamp(-1.0, 1.0).acos();
                (row(theta - MARGIN), row(theta + MARGIN))
            })
            .collect();
        let rows = (0..nr).map(|b| pure(row_edges[b + 1].0, row_edges[b].1)).collect();
        LatLongCells { w, h, cols, rows }
    }

    /// `Layout::LatLong.pixel_of(d, w, h)`, the same cell for every `d`.
    #[inline]
    pub fn cell(&self, d: DVec3) -> (usize, usize) {
        let (x, y) = (-d.z, d.x);
        let col = match diamond(x, y) {
            Some(p) => self.cols[((p * 0.25 * self.cols.len() as f64) as usize).min(self.cols.len() - 1)],
            None => MIXED,
        };
        let t = (d.y + 1.0) * 0.5 * self.rows.len() as f64;
        let row = if t >= 0.0 { self.rows[(t as usize).min(self.rows.len() - 1)] } else { MIXED };
        if col == MIXED || row == MIXED {
            return Layout::LatLong.pixel_of(d, self.w, self.h);
        }
        (col as usize, row as usize)
    }
}

/// The bucket's cell if both of its (margin-widened) ends are in it.
fn pure(lo: u32, hi: u32) -> u32 {
    if lo == hi { lo } else { MIXED }
}

/// `pixel_of`'s column for `u = phi / (2 pi) + 0.5`.
fn column(u: f64, w: usize) -> u32 {
    ((u * w as f64).floor().rem_euclid(w as f64) as usize).min(w - 1) as u32
}

/// `pixel_of`'s row for `py = theta / pi * h`.
fn row(py: f64, h: usize) -> u32 {
    (py.floor().max(0.0) as usize).min(h - 1) as u32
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

/// The azimuth in `[0, 2 pi]` of diamond angle `p`: `tan(alpha) = f / (1 - f)`.
fn diamond_to_azimuth(p: f64) -> f64 {
    let q = p.floor().min(3.0);
    let f = p - q;
    q * FRAC_PI_2 + f.atan2(1.0 - f)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every direction of a fine spiral, the poles, the seam and the cell edges
    /// land where `pixel_of` puts them.
    #[test]
    fn same_cells_as_pixel_of() {
        for (w, h) in [(2, 1), (64, 32), (1024, 512), (7, 3)] {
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

    #[test]
    fn diamond_angle_is_monotone_in_azimuth() {
        let mut last = -1.0;
        for i in 0..10_000 {
            let psi = 2.0 * PI * i as f64 / 10_000.0;
            let p = diamond(psi.cos(), psi.sin()).unwrap();
            assert!(p > last, "{psi}");
            assert!((diamond_to_azimuth(p) - psi).abs() < 1e-12, "{psi}");
            last = p;
        }
        assert_eq!(diamond(0.0, 0.0), None);
    }
}
