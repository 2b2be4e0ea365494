//! Exact solid angles of angular-map pixels.
//!
//! Under the angular map (`CONVENTIONS.md` section 1) the solid angle per unit
//! image area at radius `r` is `pi sin(pi r) / r` (section 2), so in polar
//! coordinates `d omega = pi sin(pi r) dr dtheta`, and a ray from the centre out to
//! radius `R` sweeps `(1 - cos(pi min(1, R))) dtheta`. A pixel's solid angle is that
//! of its square intersected with the unit disc, found by inclusion-exclusion from
//! `F(a, b)`, the solid angle of `[0, a] x [0, b]` intersected with the disc: shared
//! corners make the pixels of a map sum to `4 F(1, 1) = 4 pi` at every size.
//!
//! `F(a, b) = T(a, b) + T(b, a)`, split along the diagonal into the two triangles with
//! a vertex at the centre, `T(c, u)` the one whose far side is the edge `x = c`,
//! `0 <= y <= u`. Where that edge is inside the disc, its rays are measured by the
//! point `y` where they cross it (`dtheta = c dy / (c^2 + y^2)`):
//!
//! `T(c, u) = int_0^u c (1 - cos(pi sqrt(s))) / s dy,  s = c^2 + y^2,`
//!
//! an integrand entire in `y` (`(1 - cos(pi sqrt(s))) / s` is entire in `s`), which
//! Gauss-Legendre quadrature integrates to rounding error; rays that leave the disc
//! before the edge add `2 dtheta` each.

use std::f64::consts::PI;
use std::sync::OnceLock;

/// Gauss-Legendre rule for a whole edge (the one-off per-pixel function).
const EDGE_NODES: usize = 10;
/// Rule for each step between consecutive corners of the table, and the longest
/// step it is used on (longer steps are cut into pieces).
const STEP_NODES: usize = 3;
const MAX_STEP: f64 = 1.0 / 128.0;

/// Nodes and weights of the `n`-point Gauss-Legendre rule on [-1, 1], by Newton's
/// iteration on the Legendre recurrence (Numerical Recipes' `gauleg`, written anew).
fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let (mut x, mut w) = (vec![0.0; n], vec![0.0; n]);
    for i in 0..n.div_ceil(2) {
        let mut z = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, 0.0);
            for j in 0..n {
                let p2 = p1;
                p1 = p0;
                p0 = ((2 * j + 1) as f64 * z * p1 - j as f64 * p2) / (j + 1) as f64;
            }
            dp = n as f64 * (z * p0 - p1) / (z * z - 1.0);
            let dz = p0 / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        x[i] = -z;
        x[n - 1 - i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
        w[n - 1 - i] = w[i];
    }
    (x, w)
}

fn rule(n: usize) -> &'static (Vec<f64>, Vec<f64>) {
    static EDGE: OnceLock<(Vec<f64>, Vec<f64>)> = OnceLock::new();
    static STEP: OnceLock<(Vec<f64>, Vec<f64>)> = OnceLock::new();
    let cell = if n == EDGE_NODES { &EDGE } else { &STEP };
    cell.get_or_init(|| gauss_legendre(n))
}

/// `int_{u0}^{u1} c (1 - cos(pi sqrt(c^2 + y^2))) / (c^2 + y^2) dy` by the `n`-point
/// rule on pieces no longer than `max_piece`.
fn edge_integral(c: f64, u0: f64, u1: f64, n: usize, max_piece: f64) -> f64 {
    if c == 0.0 || u1 <= u0 {
        return 0.0;
    }
    let (x, w) = rule(n);
    let pieces = ((u1 - u0) / max_piece).ceil().max(1.0) as usize;
    let h = (u1 - u0) / pieces as f64;
    let mut total = 0.0;
    for p in 0..pieces {
        let mid = u0 + (p as f64 + 0.5) * h;
        let piece: f64 = x
            .iter()
            .zip(w)
            .map(|(&xi, &wi)| {
                let y = mid + 0.5 * h * xi;
                wi * one_minus_cos_over_s(c * c + y * y)
            })
            .sum();
        total += 0.5 * h * piece;
    }
    c * total
}

/// Terms of the series `(1 - cos(pi sqrt(s))) / s = sum_k (-1)^(k+1) pi^(2k) s^(k-1) / (2k)!`
/// kept: the first left out is below 3e-16 of the sum for `s <= 1` (inside the disc).
const SERIES_TERMS: usize = 14;

/// The series' coefficients, highest power first (for Horner's rule).
const SERIES: [f64; SERIES_TERMS] = series();

const fn series() -> [f64; SERIES_TERMS] {
    let mut c = [0f64; SERIES_TERMS];
    let mut term = 1.0; // (-1)^(k+1) pi^(2k) / (2k)!, from k = 1 on
    let mut k = 1;
    while k <= SERIES_TERMS {
        term *= PI * PI / ((2 * k - 1) * (2 * k)) as f64;
        c[SERIES_TERMS - k] = if k % 2 == 1 { term } else { -term };
        k += 1;
    }
    c
}

/// `(1 - cos(pi sqrt(s))) / s` for `0 <= s <= 1`: a polynomial in `s` (no square
/// root, no sine, no cancellation at the centre).
#[inline]
fn one_minus_cos_over_s(s: f64) -> f64 {
    // Plain multiply-adds: `mul_add` is a library call on targets built without FMA.
    SERIES.iter().fold(0.0, |acc, &c| acc * s + c)
}

/// Where the edge `x = c` (0 <= c < 1) leaves the unit disc: `sqrt(1 - c^2)`, from
/// the exact integers of a corner at `c = m / n`.
fn rim(m: usize, n: usize) -> f64 {
    (((n - m) * (n + m)) as f64).sqrt() / n as f64
}

/// `T(c, u)` for `c = m / n`, given the edge integral up to `min(u, rim)`.
fn triangle(m: usize, n: usize, u: f64, edge: impl FnOnce(f64) -> f64) -> f64 {
    let c = m as f64 / n as f64;
    if m >= n {
        return 2.0 * u.atan2(c);
    }
    let y1 = rim(m, n);
    if u <= y1 { edge(u) } else { edge(y1) + 2.0 * (u.atan2(c) - y1.atan2(c)) }
}

/// `F(a, b)` for `a = ma / n`, `b = mb / n` (both >= 0), each triangle by one rule.
fn quarter(ma: usize, mb: usize, n: usize) -> f64 {
    let t = |m: usize, other: usize| {
        let c = m as f64 / n as f64;
        triangle(m, n, other as f64 / n as f64, |u| edge_integral(c, 0.0, u, EDGE_NODES, 1.0))
    };
    t(ma, mb) + t(mb, ma)
}

/// The corner coordinates of a pixel's span on one axis, as signed multiples of
/// `1/n` folded onto the positive side: pixel `v` of `n` spans `[lo, hi] / n`.
fn span(v: usize, n: usize) -> (i64, i64) {
    let (a0, a1) = (2 * v as i64 - n as i64, 2 * v as i64 + 2 - n as i64);
    if a1 <= 0 { (-a1, -a0) } else { (a0, a1) }
}

/// Whether pixel `(x, y)` of an `n x n` angular map overlaps the open unit disc:
/// its point nearest the centre, in exact integers.
pub(crate) fn overlaps_disc(x: usize, y: usize, n: usize) -> bool {
    let near = |v: usize| span(v, n).0.max(0);
    let (a, b) = (near(x), near(y));
    a * a + b * b < (n * n) as i64
}

/// Inclusion-exclusion of a pixel from its four corners: `corner(ma, mb)` is
/// `F(|ma|/n, |mb|/n)`, and a corner with a negative coordinate counts with the
/// opposite sign (the pixel straddles an axis).
fn combine(x: usize, y: usize, n: usize, corner: impl Fn(usize, usize) -> f64) -> f64 {
    if !overlaps_disc(x, y, n) {
        return 0.0;
    }
    let ((alo, ahi), (blo, bhi)) = (span(x, n), span(y, n));
    let s = |a: i64, b: i64| {
        (a.signum() * b.signum()) as f64 * corner(a.unsigned_abs() as usize, b.unsigned_abs() as usize)
    };
    ((s(ahi, bhi) - s(alo, bhi)) - (s(ahi, blo) - s(alo, blo))).max(0.0)
}

/// Exact solid angle (sr) of pixel `(x, y)` of an `n x n` angular map.
pub fn pixel_solid_angle(x: usize, y: usize, n: usize) -> f64 {
    combine(x, y, n, |ma, mb| quarter(ma, mb, n))
}

/// Solid angles of one quadrant's pixels, folded as [`super::PixelGeometry`]'s
/// trigonometry table: entry `j * m + i` (`m = ceil(n / 2)`) is pixel `(i, j)`,
/// the same as `(n-1-i, j)`, `(i, n-1-j)` and `(j, i)`.
///
/// The corners are tabulated first: along each edge `x = c` the triangle integral
/// grows step by step from one corner to the next (a short step, so a 3-point rule
/// is exact to rounding: its error is `O(h^7)` of the integrand's sixth derivative),
/// and each corner value is then shared by the four pixels around it. Only the
/// corners of pixels that meet the disc are computed.
pub(crate) fn folded_table(n: usize) -> Vec<f64> {
    use rayon::prelude::*;
    // Corner coordinates m = n % 2, n % 2 + 2, ..., n: index t = m / 2.
    let k = n / 2 + 1;
    let m_of = |t: usize| 2 * t + n % 2;
    // tri[c * k + u] = T(m_of(c) / n, m_of(u) / n).
    let mut tri = vec![0f64; k * k];
    tri.par_chunks_mut(k).enumerate().for_each(|(ci, row)| {
        let (mc, c) = (m_of(ci), m_of(ci) as f64 / n as f64);
        let (mut g, mut at) = (0.0, 0.0);
        for (ui, slot) in row.iter_mut().enumerate() {
            // A corner of a pixel that meets the disc is at most one pixel (2 in m)
            // beyond that pixel's nearest point, inside the disc.
            let near = |m: usize| m.saturating_sub(2);
            if near(mc).pow(2) + near(m_of(ui)).pow(2) >= n * n {
                break;
            }
            let u = m_of(ui) as f64 / n as f64;
            *slot = triangle(mc, n, u, |end| {
                // Steps run corner to corner; past the rim every corner asks for the
                // integral up to the rim, which adds nothing after the first time.
                g += edge_integral(c, at, end, STEP_NODES, MAX_STEP);
                at = end;
                g
            });
        }
    });
    let corner = |ma: usize, mb: usize| {
        let (a, b) = (ma / 2, mb / 2);
        tri[a * k + b] + tri[b * k + a]
    };
    let m = n.div_ceil(2);
    let mut table = vec![0f64; m * m];
    // Pixels (i <= j), then their mirror images: F is symmetric in its arguments,
    // so pixel (j, i) is the same four corners (taken in another order).
    table.par_chunks_mut(m).enumerate().for_each(|(j, row)| {
        for (i, slot) in row.iter_mut().enumerate().take(j + 1) {
            *slot = combine(i, j, n, corner);
        }
    });
    for j in 0..m {
        for i in j + 1..m {
            table[j * m + i] = table[i * m + j];
        }
    }
    table
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Neumaier's compensated sum: the test judges the values, not a summation order.
    fn exact_sum(values: impl Iterator<Item = f64>) -> f64 {
        let (mut sum, mut comp) = (0f64, 0f64);
        for v in values {
            let t = sum + v;
            comp += if sum.abs() >= v.abs() { (sum - t) + v } else { (v - t) + sum };
            sum = t;
        }
        sum + comp
    }

    fn unfolded(table: &[f64], n: usize) -> impl Iterator<Item = f64> + '_ {
        let m = n.div_ceil(2);
        let fold = move |v: usize| v.min(n - 1 - v);
        (0..n * n).map(move |p| table[fold(p / n) * m + fold(p % n)])
    }

    #[test]
    fn series_is_one_minus_cosine() {
        for s in [0.0, 1e-9, 0.01, 0.3, 0.77, 1.0] {
            let direct = if s == 0.0 { PI * PI / 2.0 } else { 2.0 * (0.5 * PI * f64::sqrt(s)).sin().powi(2) / s };
            assert!((one_minus_cos_over_s(s) - direct).abs() < 4e-16 * direct, "{s}");
        }
    }

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        let (x, w) = gauss_legendre(4);
        let integral = |k: i32| x.iter().zip(&w).map(|(x, w)| w * x.powi(k)).sum::<f64>();
        assert!((integral(0) - 2.0).abs() < 1e-15);
        assert!((integral(6) - 2.0 / 7.0).abs() < 1e-15);
        assert!(integral(7).abs() < 1e-15);
    }

    /// The whole disc, a quadrant, and a half-quadrant triangle.
    #[test]
    fn quarter_of_the_square_is_pi() {
        for n in [1, 2, 5, 64] {
            assert!((quarter(n, n, n) - PI).abs() < 1e-14, "{n}");
        }
        // T(1/2, 1/2): the triangle under the diagonal, inside the disc: half of
        // F(1/2, 1/2), which a fine midpoint sum of the density confirms.
        let k = 2000;
        let h = 0.5 / k as f64;
        let mid: f64 = (0..k * k)
            .map(|i| {
                let (a, b) = (((i % k) as f64 + 0.5) * h, ((i / k) as f64 + 0.5) * h);
                let r = (a * a + b * b).sqrt();
                PI * (PI * r).sin() / r * h * h
            })
            .sum();
        assert!((quarter(1, 1, 2) - mid).abs() < 1e-6 * mid, "{} {mid}", quarter(1, 1, 2));
    }

    #[test]
    fn pixels_sum_to_four_pi_at_every_size() {
        for n in [1, 2, 3, 7, 256, 1024] {
            let table = folded_table(n);
            let total = exact_sum(unfolded(&table, n));
            assert!((total - 4.0 * PI).abs() < 1e-12, "{n}: {total:e} off by {:e}", total - 4.0 * PI);
            if n <= 7 {
                let direct = exact_sum((0..n * n).map(|p| pixel_solid_angle(p % n, p / n, n)));
                assert!((direct - 4.0 * PI).abs() < 1e-12, "{n} direct: {direct}");
            }
        }
        // One pixel is the whole sphere.
        assert!((pixel_solid_angle(0, 0, 1) - 4.0 * PI).abs() < 1e-13);
    }

    /// The table's stepped integrals and the one-rule corners agree (to the
    /// rounding of corner values near 1 whose difference is a pixel of 2e-5 sr);
    /// inside the circle both agree with the midpoint rule to its O(1/n^2) error.
    #[test]
    fn table_direct_and_midpoint_agree() {
        let n = 1024;
        let table = folded_table(n);
        let m = n / 2;
        for (i, j) in [(0, 300), (100, 200), (511, 511), (300, 300), (3, 511), (150, 40)] {
            let t = table[j * m + i];
            let direct = pixel_solid_angle(i, j, n);
            assert!((t - direct).abs() <= 1e-10 * direct, "({i}, {j}): {t} {direct}");
            let (a, b) = (2.0 * (i as f64 + 0.5) / n as f64 - 1.0, 1.0 - 2.0 * (j as f64 + 0.5) / n as f64);
            let r = (a * a + b * b).sqrt();
            if r < 0.99 {
                let midpoint = PI * (PI * r).sin() / r * (2.0 / n as f64).powi(2);
                assert!((t - midpoint).abs() < 1e-4 * t, "({i}, {j}): {t} vs {midpoint}");
            }
        }
    }

    /// Pixels outside the disc have none; those that touch it, some.
    #[test]
    fn only_pixels_meeting_the_disc_have_solid_angle() {
        let n = 7;
        for p in 0..n * n {
            let (x, y) = (p % n, p / n);
            assert_eq!(pixel_solid_angle(x, y, n) > 0.0, overlaps_disc(x, y, n), "({x}, {y})");
        }
        assert!(!overlaps_disc(0, 0, 7) && overlaps_disc(1, 0, 7) && overlaps_disc(0, 0, 1));
    }
}
