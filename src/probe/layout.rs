//! Probe layouts: where each image position looks on the sphere, and how much
//! of the sphere each pixel covers.
//!
//! All formulas are those of `CONVENTIONS.md` sections 1 and 2 (the probe frame:
//! right-handed, +Y up, image centre looking at -Z, +X to the right). Image
//! positions are continuous pixel coordinates: pixel `(x, y)` spans
//! `[x, x+1) x [y, y+1)` and its centre is `(x + 0.5, y + 0.5)`; `y = 0` is the top row.

use glam::DVec3;
use std::f64::consts::PI;

/// How an environment map's pixels are laid out on the sphere.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Layout {
    /// Equirectangular (latitude-longitude), width = 2 x height.
    #[serde(rename = "latlong")]
    LatLong,
    /// Debevec's angular map ("light probe"), square, the sphere inside the inscribed circle.
    Angular,
}

impl Layout {
    /// The name used on the command line and in JSON output.
    pub fn name(self) -> &'static str {
        match self {
            Layout::LatLong => "latlong",
            Layout::Angular => "angular",
        }
    }

    /// Direction (unit, probe frame) seen at continuous image position `(px, py)`
    /// of a `w x h` map, or `None` outside an angular map's circle.
    pub fn direction_at(self, px: f64, py: f64, w: usize, h: usize) -> Option<DVec3> {
        match self {
            Layout::LatLong => {
                let (u, v) = (px / w as f64, py / h as f64);
                Some(latlong_direction(2.0 * PI * (u - 0.5), PI * v))
            }
            Layout::Angular => {
                let (a, b) = angular_ab(px, py, w, h);
                angular_direction(a, b)
            }
        }
    }

    /// Direction of the centre of pixel `(x, y)`.
    pub fn pixel_direction(self, x: usize, y: usize, w: usize, h: usize) -> Option<DVec3> {
        self.direction_at(x as f64 + 0.5, y as f64 + 0.5, w, h)
    }

    /// Continuous image position at which direction `d` (unit, probe frame) is seen.
    /// The inverse of [`Layout::direction_at`].
    pub fn position_of(self, d: DVec3, w: usize, h: usize) -> (f64, f64) {
        match self {
            Layout::LatLong => {
                let theta = d.y.clamp(-1.0, 1.0).acos();
                let phi = d.x.atan2(-d.z);
                let u = phi / (2.0 * PI) + 0.5;
                (u * w as f64, theta / PI * h as f64)
            }
            Layout::Angular => {
                let alpha = (-d.z).clamp(-1.0, 1.0).acos();
                let r = alpha / PI;
                let s = (d.x * d.x + d.y * d.y).sqrt();
                let (a, b) = if s > 0.0 { (r * d.x / s, r * d.y / s) } else { (0.0, r) };
                ((a + 1.0) * 0.5 * w as f64, (1.0 - b) * 0.5 * h as f64)
            }
        }
    }

    /// The pixel that direction `d` falls in (clamped to the image).
    pub fn pixel_of(self, d: DVec3, w: usize, h: usize) -> (usize, usize) {
        let (px, py) = self.position_of(d, w, h);
        self.pixel_at(px, py, w, h)
    }

    /// The pixel holding continuous image position `(px, py)` from
    /// [`Layout::position_of`] (clamped to the image), for a caller that needs the
    /// position too: one `position_of` (its `acos` and `atan2`) for both.
    ///
    /// `position_of` gives `px` in `[0, w]` and `py` in `[0, h]` (never negative:
    /// `atan2` stays in `[-pi, pi]`, `acos` in `[0, pi]`), so truncation is the floor
    /// and the seam's wrap is one comparison: the same pixels as `floor` and
    /// `rem_euclid`, without their library calls (x86-64's baseline has no
    /// rounding instruction), which were 3.5% of a reference render.
    #[inline]
    pub fn pixel_at(self, px: f64, py: f64, w: usize, h: usize) -> (usize, usize) {
        // `as usize` saturates: a negative or NaN position gives 0, as floor and max(0) did.
        let clamp = |v: f64, n: usize| (v as usize).min(n - 1);
        let x = match self {
            // The azimuth wraps around the seam: px = w is column 0 again.
            Layout::LatLong => {
                let x = px as usize;
                (if x >= w { x - w } else { x }).min(w - 1)
            }
            Layout::Angular => clamp(px, w),
        };
        (x, clamp(py, h))
    }

    /// Whether pixel `(x, y)` covers part of the map: always for lat-long; for an
    /// angular map, where its square overlaps the circle (tested in exact integers).
    #[inline]
    pub fn carries_light(self, x: usize, y: usize, w: usize, h: usize) -> bool {
        match self {
            Layout::LatLong => true,
            Layout::Angular => super::angular_solid_angle::overlaps_disc(x, y, square(w, h)),
        }
    }

    /// Solid angle (sr) of pixel `(x, y)`; 0 for pixels outside an angular map's circle.
    ///
    /// Both are exact, so a map's pixels sum to 4*pi at every size: lat-long by the
    /// per-row band area, angular by the area of the pixel's square on the circle
    /// ([`super::angular_solid_angle`]; where the midpoint rule of `CONVENTIONS.md`
    /// section 2 gave a 1x1 map 39.5 sr). The angular one integrates for each call:
    /// loops over pixels use [`super::PixelGeometry`], which tabulates it.
    pub fn pixel_solid_angle(self, x: usize, y: usize, w: usize, h: usize) -> f64 {
        match self {
            Layout::LatLong => latlong_row_solid_angle(y, w, h),
            Layout::Angular => super::angular_solid_angle::pixel_solid_angle(x, y, square(w, h)),
        }
    }

    /// Solid angle per unit image area (sr per square pixel) at continuous position
    /// `(px, py)`: the Jacobian |d omega / d(px, py)| that converts a density over the
    /// image into a density over directions. 0 outside an angular map's circle.
    pub fn jacobian_at(self, px: f64, py: f64, w: usize, h: usize) -> f64 {
        match self {
            Layout::LatLong => latlong_jacobian((PI * py / h as f64).sin(), w, h),
            Layout::Angular => {
                let (a, b) = angular_ab(px, py, w, h);
                let r = (a * a + b * b).sqrt();
                if r > 1.0 { 0.0 } else { angular_jacobian(r) * (2.0 / w as f64) * (2.0 / h as f64) }
            }
        }
    }
}

/// A `w x h` lat-long map's [`Layout::jacobian_at`] where `sin theta` is `sin_theta`:
/// `(2 pi / w)(pi / h) sin theta` steradians per square pixel.
#[inline]
pub fn latlong_jacobian(sin_theta: f64, w: usize, h: usize) -> f64 {
    (2.0 * PI / w as f64) * (PI / h as f64) * sin_theta
}

/// `d = (sin t sin p, cos t, -sin t cos p)`: azimuth `phi` from the image centre (-Z)
/// towards +X, polar angle `theta` from +Y.
pub fn latlong_direction(phi: f64, theta: f64) -> DVec3 {
    latlong_direction_from(theta.sin_cos(), phi.sin_cos())
}

/// [`latlong_direction`] from `(sin, cos)` of `theta` and of `phi`.
#[inline]
pub fn latlong_direction_from((st, ct): (f64, f64), (sp, cp): (f64, f64)) -> DVec3 {
    DVec3::new(st * sp, ct, -st * cp)
}

/// Exact solid angle of one pixel of lat-long row `y`:
/// `(2 pi / W) (cos(pi y / H) - cos(pi (y+1) / H))`.
pub fn latlong_row_solid_angle(y: usize, w: usize, h: usize) -> f64 {
    let t0 = PI * y as f64 / h as f64;
    let t1 = PI * (y + 1) as f64 / h as f64;
    // cos t0 - cos t1 = 2 sin((t0+t1)/2) sin((t1-t0)/2): no cancellation near the poles.
    (2.0 * PI / w as f64) * 2.0 * ((t0 + t1) * 0.5).sin() * ((t1 - t0) * 0.5).sin()
}

/// The side of an angular map, which is square ([`super::read::resolve_layout`]
/// refuses others).
fn square(w: usize, h: usize) -> usize {
    debug_assert_eq!(w, h, "angular maps are square");
    w
}

/// Angular-map coordinates `a, b` in [-1, 1] (b up) of continuous image position `(px, py)`.
pub fn angular_ab(px: f64, py: f64, w: usize, h: usize) -> (f64, f64) {
    (2.0 * px / w as f64 - 1.0, 1.0 - 2.0 * py / h as f64)
}

/// Direction at angular-map coordinates `(a, b)`: `alpha = pi r` from -Z.
fn angular_direction(a: f64, b: f64) -> Option<DVec3> {
    let r = (a * a + b * b).sqrt();
    if r > 1.0 {
        return None;
    }
    Some(angular_direction_from(a, b, r, (PI * r).sin_cos()))
}

/// The direction at angular-map coordinates `(a, b)` at radius `r = |(a, b)| <= 1`,
/// from `(sin, cos)` of `alpha = pi r`.
#[inline]
pub fn angular_direction_from(a: f64, b: f64, r: f64, (sa, ca): (f64, f64)) -> DVec3 {
    if r == 0.0 { DVec3::NEG_Z } else { DVec3::new(a / r * sa, b / r * sa, -ca) }
}

/// `d omega / d(a, b) = pi sin(pi r) / r`, with its limit pi^2 at r = 0.
fn angular_jacobian(r: f64) -> f64 {
    angular_jacobian_from(r, (PI * r).sin())
}

/// [`angular_jacobian`] from `sin(pi r)`.
#[inline]
pub fn angular_jacobian_from(r: f64, sin_alpha: f64) -> f64 {
    if r < 1e-12 { PI * PI } else { PI * sin_alpha / r }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latlong_rows_sum_to_four_pi() {
        for &(w, h) in &[(2, 1), (64, 32), (1000, 500), (3, 7)] {
            let total: f64 = (0..h).map(|y| latlong_row_solid_angle(y, w, h) * w as f64).sum();
            assert!((total - 4.0 * PI).abs() < 1e-12, "{w}x{h}: {total}");
        }
    }

    #[test]
    fn angular_pixels_sum_to_four_pi() {
        for n in [1, 2, 3, 256] {
            let total: f64 =
                (0..n).map(|y| (0..n).map(|x| Layout::Angular.pixel_solid_angle(x, y, n, n)).sum::<f64>()).sum();
            assert!((total - 4.0 * PI).abs() < 1e-12, "{n}: {total}");
        }
    }

    #[test]
    fn latlong_centre_looks_forward_and_top_looks_up() {
        let d = Layout::LatLong.direction_at(50.0, 25.0, 100, 50).unwrap();
        assert!((d - DVec3::NEG_Z).length() < 1e-12);
        let d = Layout::LatLong.direction_at(50.0, 0.0, 100, 50).unwrap();
        assert!((d - DVec3::Y).length() < 1e-12);
        // A quarter turn to the right of the centre is +X.
        let d = Layout::LatLong.direction_at(75.0, 25.0, 100, 50).unwrap();
        assert!((d - DVec3::X).length() < 1e-12);
    }

    #[test]
    fn angular_centre_rim_and_right() {
        let d = Layout::Angular.direction_at(50.0, 50.0, 100, 100).unwrap();
        assert!((d - DVec3::NEG_Z).length() < 1e-12);
        // Half way to the right edge: alpha = pi/2, looking at +X.
        let d = Layout::Angular.direction_at(75.0, 50.0, 100, 100).unwrap();
        assert!((d - DVec3::X).length() < 1e-12);
        let d = Layout::Angular.direction_at(50.0, 25.0, 100, 100).unwrap();
        assert!((d - DVec3::Y).length() < 1e-12);
        assert!(Layout::Angular.direction_at(0.0, 0.0, 100, 100).is_none());
    }

    #[test]
    fn position_of_inverts_direction_at() {
        // Odd, single-row and single-column sizes too: the overlay takes a lat-long
        // probe's pixel for its own picture's pixel on the strength of this.
        let latlong = [(64, 32), (1, 1), (7, 3), (1, 4096), (4096, 1), (3, 1000), (1023, 511), (3000, 1500)];
        let sizes = latlong.iter().map(|&s| (Layout::LatLong, s)).chain([(Layout::Angular, (64, 64))]);
        for (layout, (w, h)) in sizes {
            for y in 0..h {
                for x in 0..w {
                    let Some(d) = layout.pixel_direction(x, y, w, h) else { continue };
                    assert_eq!(layout.pixel_of(d, w, h), (x, y), "{layout:?} {w}x{h}: {x} {y}");
                }
            }
        }
    }
}
