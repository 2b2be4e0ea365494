//! Irradiance as 9 spherical-harmonic coefficients per channel: Ramamoorthi and
//! Hanrahan, "An Efficient Representation for Irradiance Environment Maps"
//! (SIGGRAPH 2001), what real-time engines and AR toolkits take beside one main light.
//!
//! Projection (their eq. 10): `L_lm = sum_p L_p Y_lm(w_p) dw_p` over the probe's
//! pixels with their exact solid angles (CONVENTIONS section 2). Irradiance (their
//! eq. 7 and 8): `E(n) = sum_lm A_l L_lm Y_lm(n)` with `A_0 = pi`, `A_1 = 2 pi / 3`,
//! `A_2 = pi / 4`. The real basis is theirs (eq. 3), in the probe frame (x right,
//! y up, z backwards: CONVENTIONS section 1), in the order
//! `[L00, L1-1, L10, L11, L2-2, L2-1, L20, L21, L22]` where `Y1-1 ~ y`, `Y10 ~ z`,
//! `Y11 ~ x`.
//!
//! Three bands cannot follow a sun: truncation rings, and the ringing can make the
//! irradiance of normals facing away from the sun negative. When the plain
//! projection gives no normal negative irradiance it is what is written
//! ([`Method::Projection`]). When it does, two repairs are tried and the one with
//! the smaller mean relative error over a lattice of normals is kept:
//!
//! - [`Method::Window`]: the coefficients windowed by
//!   `sigma_l = 1 / (1 + lambda l^2 (l+1)^2)` (the smoothing window of Sloan's
//!   "Stupid Spherical Harmonics Tricks", 2008) with the smallest `lambda`
//!   (bisection) for which no normal of any channel gets negative irradiance. One
//!   number for the whole sphere: it damps band 2 everywhere to lift one dark spot.
//! - [`Method::Fit`]: the nine irradiance coefficients of each channel fitted to the
//!   map's irradiance at 4096 normals by least squares in relative error, with the
//!   weight of every normal still negative raised until none is (a penalty method
//!   for the constraint `E(n) >= 0`). On dark interiors it is the better repair by
//!   far (grace_latlong.exr's residual: 23.9% with the window, about 6% fitted;
//!   docs/sky.md).
//!
//! The minimum over normals is found on a Fibonacci lattice refined by a local
//! search on the sphere, for every method.

use crate::probe::{PixelGeometry, Probe};
use glam::DVec3;
use std::f64::consts::PI;
use std::sync::LazyLock;

/// `A_l` for the 9 coefficients in order (Ramamoorthi and Hanrahan eq. 8).
const A: [f64; 9] =
    [PI, 2.0 * PI / 3.0, 2.0 * PI / 3.0, 2.0 * PI / 3.0, PI / 4.0, PI / 4.0, PI / 4.0, PI / 4.0, PI / 4.0];

/// The band `l` of each coefficient.
const BAND: [usize; 9] = [0, 1, 1, 1, 2, 2, 2, 2, 2];

/// The normalisation constants of the real SH basis (Ramamoorthi and Hanrahan eq. 3,
/// given there to 6 digits): `1/(2 sqrt pi)`, `sqrt(3/(4 pi))`, `sqrt(15/pi)/2`,
/// `sqrt(5/pi)/4`, `sqrt(15/pi)/4`, to full double precision.
const K0: f64 = 0.28209479177387814;
const K1: f64 = 0.4886025119029199;
const K2: f64 = 1.0925484305920792;
const K20: f64 = 0.31539156525252005;
const K22: f64 = 0.5462742152960396;

/// The 9 real SH basis functions at unit direction `d`.
pub fn basis(d: DVec3) -> [f64; 9] {
    let (x, y, z) = (d.x, d.y, d.z);
    [K0, K1 * y, K1 * z, K1 * x, K2 * x * y, K2 * y * z, K20 * (3.0 * z * z - 1.0), K2 * x * z, K22 * (x * x - y * y)]
}

/// A probe's irradiance as 9 SH coefficients per channel.
#[derive(Clone, Debug, PartialEq)]
pub struct Irradiance {
    /// Radiance coefficients `[coefficient][channel]`: `sigma_l L_lm` (projection,
    /// window) or the fitted irradiance coefficients over `A_l` (fit), so that
    /// [`Irradiance::evaluate`] is `sum A_l c_lm Y_lm(n)` for every method.
    pub coefficients: [[f64; 3]; 9],
    /// The window's strength (0: none).
    pub lambda: f64,
    /// `sigma_l` for l = 0, 1, 2.
    pub window: [f64; 3],
    /// How the coefficients were made.
    pub method: Method,
}

/// How [`Irradiance::of`] made the coefficients (module header).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// The plain projection: no normal was negative.
    Projection,
    /// The projection windowed by the smallest `lambda` that leaves none negative.
    Window,
    /// Least squares in relative error at 4096 normals, constrained to none negative.
    Fit,
}

impl Irradiance {
    /// The 9 coefficients of `probe` that give no normal negative irradiance: the
    /// projection if it does not, else the better of the window and the fit.
    pub fn of(probe: &Probe) -> Self {
        let windowed = Irradiance::windowed(project(probe));
        if windowed.method == Method::Projection {
            return windowed;
        }
        Irradiance::repaired(windowed, &LatticeIrradiance::of(probe)).0
    }

    /// [`Irradiance::of`] and its mean relative error against `probe`'s own
    /// irradiance over the 4096 normals of the lattice (per channel, normals under
    /// 1% of the channel's mean left out; the map's irradiance from its 128 x 64
    /// bins), the measure the choice between window and fit is made by. What
    /// `convert --sun` reports.
    pub fn measured(probe: &Probe) -> (Self, f64) {
        let windowed = Irradiance::windowed(project(probe));
        let target = LatticeIrradiance::of(probe);
        if windowed.method == Method::Projection {
            let error = target.mean_relative_error(&windowed);
            return (windowed, error);
        }
        Irradiance::repaired(windowed, &target)
    }

    /// The better of `windowed` and the constrained fit to `target`, with its error.
    fn repaired(windowed: Irradiance, target: &LatticeIrradiance) -> (Self, f64) {
        let windowed_error = target.mean_relative_error(&windowed);
        let fitted = Irradiance::fitted(target).map(|fit| {
            let error = target.mean_relative_error(&fit);
            (fit, error)
        });
        match fitted {
            Some((fit, error)) if error < windowed_error => (fit, error),
            _ => (windowed, windowed_error),
        }
    }

    /// docs/sky.md's table measure of this irradiance against `probe`'s exact
    /// irradiance ([`exact_irradiance`]) at `normals`, on the luminance: the mean of
    /// `|E_SH - E| / E` (normals under 1% of the mean irradiance left out), the mean
    /// `|E_SH - E|` over the mean `E` (which dark normals do not dominate), and the
    /// lowest SH value of any channel.
    pub fn luminance_errors(&self, probe: &Probe, normals: &[DVec3]) -> (f64, f64, f64) {
        use crate::color::luminance;
        let exact = exact_irradiance(probe, normals);
        let mean_e = exact.iter().map(|e| luminance(*e)).sum::<f64>() / normals.len().max(1) as f64;
        let (mut sum, mut count, mut absolute, mut lowest) = (0.0, 0usize, 0.0, f64::INFINITY);
        for (n, e) in normals.iter().zip(&exact) {
            let got = self.evaluate(*n);
            lowest = lowest.min(got.into_iter().fold(f64::INFINITY, f64::min));
            absolute += (luminance(got) - luminance(*e)).abs();
            if luminance(*e) > 0.01 * mean_e {
                sum += (luminance(got) - luminance(*e)).abs() / luminance(*e);
                count += 1;
            }
        }
        let normalised = if mean_e > 0.0 { absolute / normals.len() as f64 / mean_e } else { 0.0 };
        (if count > 0 { sum / count as f64 } else { 0.0 }, normalised, lowest)
    }

    /// Per channel, the irradiance coefficients `e` minimising
    /// `sum_n w_n (e . Y(n) - E(n))^2` with `w_n = 1 / max(E(n), floor)^2` (relative
    /// error), then the weights of lattice normals still negative multiplied by 8 and
    /// the fit redone, until none is; `None` if 40 rounds do not get there or if
    /// [`Irradiance::minimum`] then finds a negative normal between them.
    fn fitted(target: &LatticeIrradiance) -> Option<Self> {
        let mut weights: Vec<[f64; 3]> = vec![[0.0; 3]; target.normals.len()];
        for c in 0..3 {
            let mean = target.values.iter().map(|e| e[c]).sum::<f64>() / target.values.len() as f64;
            let floor = (1e-2 * mean).max(f64::MIN_POSITIVE);
            for (w, e) in weights.iter_mut().zip(&target.values) {
                w[c] = 1.0 / e[c].max(floor).powi(2);
            }
        }
        for _ in 0..40 {
            let mut coefficients = [[0.0; 3]; 9];
            for c in 0..3 {
                let e = weighted_least_squares(
                    &target.normals,
                    target.values.iter().map(|v| v[c]),
                    weights.iter().map(|w| w[c]),
                )?;
                (0..9).for_each(|i| coefficients[i][c] = e[i] / A[i]);
            }
            let fit = Irradiance { coefficients, lambda: 0.0, window: [1.0; 3], method: Method::Fit };
            let mut any = false;
            for (n, w) in target.normals.iter().zip(weights.iter_mut()) {
                let e = fit.evaluate(*n);
                for c in 0..3 {
                    if e[c] < 0.0 {
                        w[c] *= 8.0;
                        any = true;
                    }
                }
            }
            if !any {
                // None negative on the lattice: the local search between its normals decides.
                return (fit.minimum() >= 0.0).then_some(fit);
            }
        }
        None
    }

    /// Window projected coefficients `l` with the smallest `lambda` that leaves
    /// every normal's irradiance non-negative in every channel.
    pub fn windowed(l: [[f64; 3]; 9]) -> Self {
        let plain = Irradiance::with_lambda(&l, 0.0);
        if plain.minimum() >= 0.0 {
            return plain;
        }
        // A large enough lambda leaves band 0 alone, pi L00 Y00 >= 0 for a
        // non-negative map: grow the bracket until it holds, then bisect.
        let mut hi = 1e-3;
        while Irradiance::with_lambda(&l, hi).minimum() < 0.0 {
            hi *= 4.0;
            if hi > 1e12 {
                // Only a map with negative radiance gets here: keep band 0 only.
                return Irradiance::with_lambda(&l, f64::INFINITY);
            }
        }
        let mut lo = 0.0;
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            if Irradiance::with_lambda(&l, mid).minimum() >= 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Irradiance::with_lambda(&l, hi)
    }

    fn with_lambda(l: &[[f64; 3]; 9], lambda: f64) -> Self {
        let sigma = |band: usize| {
            let k = (band * band * (band + 1) * (band + 1)) as f64;
            if lambda.is_infinite() { if band == 0 { 1.0 } else { 0.0 } } else { 1.0 / (1.0 + lambda * k) }
        };
        let window = [sigma(0), sigma(1), sigma(2)];
        let mut coefficients = *l;
        for (i, c) in coefficients.iter_mut().enumerate() {
            c.iter_mut().for_each(|v| *v *= window[BAND[i]]);
        }
        let method = if lambda == 0.0 { Method::Projection } else { Method::Window };
        Irradiance { coefficients, lambda, window, method }
    }

    /// Irradiance `E(n)` per channel at unit normal `n`.
    pub fn evaluate(&self, n: DVec3) -> [f64; 3] {
        let y = basis(n);
        let mut e = [0.0; 3];
        for i in 0..9 {
            (0..3).for_each(|c| e[c] += A[i] * self.coefficients[i][c] * y[i]);
        }
        e
    }

    /// The smallest irradiance of any channel over all normals: the minimum of a
    /// Fibonacci lattice of 4096 normals, each of the 16 lowest refined by a local
    /// search on the sphere (E is a quadratic in n: smooth, with few minima). The
    /// lattice is built once per process ([`windowed`](Self::windowed)'s bisection
    /// calls this some fifty times).
    pub fn minimum(&self) -> f64 {
        let lowest = |n: DVec3| self.evaluate(n).into_iter().fold(f64::INFINITY, f64::min);
        let mut samples: Vec<(f64, DVec3)> = lattice().iter().map(|&n| (lowest(n), n)).collect();
        samples.sort_by(|a, b| a.0.total_cmp(&b.0));
        samples.iter().take(16).map(|&(e, n)| refine_minimum(&lowest, n, e)).fold(f64::INFINITY, f64::min)
    }
}

/// Solve the 9 x 9 normal equations of `sum_n w_n (e . Y(n) - v_n)^2` (Gaussian
/// elimination with partial pivoting); `None` if they are singular.
fn weighted_least_squares(
    normals: &[DVec3],
    values: impl Iterator<Item = f64>,
    weights: impl Iterator<Item = f64>,
) -> Option<[f64; 9]> {
    let mut m = [[0.0; 10]; 9];
    for ((n, v), w) in normals.iter().zip(values).zip(weights) {
        let y = basis(*n);
        for i in 0..9 {
            for j in 0..9 {
                m[i][j] += w * y[i] * y[j];
            }
            m[i][9] += w * y[i] * v;
        }
    }
    for col in 0..9 {
        let pivot = (col..9).max_by(|&a, &b| m[a][col].abs().total_cmp(&m[b][col].abs()))?;
        m.swap(col, pivot);
        if m[col][col] == 0.0 || m[col][col].is_nan() {
            return None;
        }
        let pivot_row = m[col];
        for (row, r) in m.iter_mut().enumerate() {
            if row != col {
                let f = r[col] / pivot_row[col];
                r.iter_mut().zip(&pivot_row).skip(col).for_each(|(v, p)| *v -= f * p);
            }
        }
    }
    let e: [f64; 9] = std::array::from_fn(|i| m[i][9] / m[i][i]);
    e.iter().all(|v| v.is_finite()).then_some(e)
}

/// A map's irradiance at the 4096 normals of the lattice [`Irradiance::minimum`]
/// searches, the target of [`Irradiance::fitted`]. The map is first gathered into
/// 128 x 64 bins by direction, each a point of its pixels' `sum L dw` at their
/// energy centroid (bins of 2.8 degrees: irradiance, a cosine-weighted integral,
/// changes by well under 0.1% against the pixels), so that the 4096 sums are cheap
/// for any probe size.
struct LatticeIrradiance {
    normals: Vec<DVec3>,
    values: Vec<[f64; 3]>,
}

impl LatticeIrradiance {
    fn of(probe: &Probe) -> Self {
        use rayon::prelude::*;
        const BW: usize = 128;
        const BH: usize = 64;
        let geometry = PixelGeometry::new(probe);
        let mut bins = vec![([0.0f64; 3], DVec3::ZERO); BW * BH];
        // The bin of a direction without acos and atan2 a pixel (the same bins).
        let cells = crate::probe::latlong_cells::LatLongCells::new(BW, BH);
        for y in 0..probe.height {
            for x in 0..probe.width {
                let Some((dw, w)) = geometry.at(x, y) else { continue };
                let l = probe.pixel(x, y);
                let (bx, by) = cells.cell(w);
                let bin = &mut bins[by * BW + bx];
                (0..3).for_each(|c| bin.0[c] += l[c] as f64 * dw);
                bin.1 += w * crate::probe::pixel_luminance(l).max(0.0) * dw;
            }
        }
        let points: Vec<([f64; 3], DVec3)> = bins
            .into_iter()
            .filter(|b| b.0.iter().any(|&v| v != 0.0))
            .map(|(p, m)| (p, m.try_normalize().unwrap_or(DVec3::Y)))
            .collect();
        let normals = lattice().clone();
        let values = normals
            .par_iter()
            .map(|n| {
                let mut e = [0.0; 3];
                for (p, w) in &points {
                    let c = n.dot(*w);
                    if c > 0.0 {
                        (0..3).for_each(|k| e[k] += p[k] * c);
                    }
                }
                e
            })
            .collect();
        LatticeIrradiance { normals, values }
    }

    /// Mean over normals and channels of `|E_SH - E| / E`, normals under 1% of the
    /// channel's mean irradiance left out (as docs/sky.md's table does).
    fn mean_relative_error(&self, sh: &Irradiance) -> f64 {
        let mut means = [0.0; 3];
        for e in &self.values {
            (0..3).for_each(|c| means[c] += e[c] / self.values.len() as f64);
        }
        let (mut sum, mut count) = (0.0, 0usize);
        for (n, e) in self.normals.iter().zip(&self.values) {
            let got = sh.evaluate(*n);
            for c in 0..3 {
                if e[c] >= 1e-2 * means[c] && e[c] > 0.0 {
                    sum += (got[c] - e[c]).abs() / e[c];
                    count += 1;
                }
            }
        }
        if count == 0 { 0.0 } else { sum / count as f64 }
    }
}

/// The 4096-normal Fibonacci lattice, built once per process.
fn lattice() -> &'static Vec<DVec3> {
    static LATTICE: LazyLock<Vec<DVec3>> = LazyLock::new(|| crate::frame::fibonacci_sphere(4096));
    &LATTICE
}

/// Pattern search on the sphere from `n` (value `e`): try steps along two tangent
/// directions, halve the step when none improves.
fn refine_minimum(f: &impl Fn(DVec3) -> f64, mut n: DVec3, mut e: f64) -> f64 {
    let mut step = 0.05;
    while step > 1e-7 {
        let (t1, t2) = n.any_orthonormal_pair();
        let mut improved = false;
        for t in [t1, -t1, t2, -t2, t1 + t2, t1 - t2, -t1 + t2, -t1 - t2] {
            let m = (n + t * step).normalize();
            let v = f(m);
            if v < e {
                (n, e, improved) = (m, v, true);
                break;
            }
        }
        if !improved {
            step *= 0.5;
        }
    }
    e
}

/// The plain projection `L_lm = sum_p L_p Y_lm(w_p) dw_p` (rows in parallel, summed in row order).
pub fn project(probe: &Probe) -> [[f64; 3]; 9] {
    use rayon::prelude::*;
    let geometry = PixelGeometry::new(probe);
    let rows: Vec<[[f64; 3]; 9]> = (0..probe.height)
        .into_par_iter()
        .map(|y| {
            let mut acc = [[0.0; 3]; 9];
            for x in 0..probe.width {
                let Some((dw, w)) = geometry.at(x, y) else { continue };
                let l = probe.pixel(x, y);
                let b = basis(w);
                for i in 0..9 {
                    (0..3).for_each(|c| acc[i][c] += l[c] as f64 * b[i] * dw);
                }
            }
            acc
        })
        .collect();
    rows.into_iter().fold([[0.0; 3]; 9], |mut t, r| {
        for i in 0..9 {
            (0..3).for_each(|c| t[i][c] += r[i][c]);
        }
        t
    })
}

/// The exact irradiance `sum_p L_p dw_p max(0, n . w_p)` of `probe` at each normal.
pub fn exact_irradiance(probe: &Probe, normals: &[DVec3]) -> Vec<[f64; 3]> {
    use rayon::prelude::*;
    let geometry = PixelGeometry::new(probe);
    // The pixels once, as (dw L, w): each normal is then a pass over a flat list.
    let pixels: Vec<([f64; 3], DVec3)> = (0..probe.height)
        .flat_map(|y| (0..probe.width).map(move |x| (x, y)))
        .filter_map(|(x, y)| {
            let (dw, w) = geometry.at(x, y)?;
            let l = probe.pixel(x, y);
            Some((l.map(|v| v as f64 * dw), w))
        })
        .collect();
    normals
        .par_iter()
        .map(|&n| {
            let mut e = [0.0; 3];
            for (p, w) in &pixels {
                let c = n.dot(*w);
                if c > 0.0 {
                    (0..3).for_each(|k| e[k] += p[k] * c);
                }
            }
            e
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::probe::Layout;

    fn latlong(w: usize, h: usize, f: impl Fn(DVec3) -> f32) -> Probe {
        let mut p = Probe { width: w, height: h, layout: Layout::LatLong, pixels: vec![[0.0; 3]; w * h] };
        for y in 0..h {
            for x in 0..w {
                let d = p.direction(x, y).unwrap();
                p.pixels[y * w + x] = [f(d); 3];
            }
        }
        p
    }

    /// A constant sky of radiance 1 gives pi everywhere, with no window (to the
    /// pixel-centre quadrature's O(1/H^2) error in the band-2 terms).
    #[test]
    fn constant_sky_gives_pi() {
        let sh = Irradiance::of(&latlong(128, 64, |_| 1.0));
        assert_eq!(sh.lambda, 0.0);
        for n in crate::frame::fibonacci_sphere(50) {
            let e = sh.evaluate(n)[0];
            assert!((e - PI).abs() < 1e-3, "{e}");
        }
    }

    /// Radiance `1 + d.y` (a linear sky) is band-limited: SH irradiance is exact,
    /// `pi + (2 pi / 3) n.y`.
    #[test]
    fn linear_sky_is_exact() {
        let sh = Irradiance::of(&latlong(256, 128, |d| 1.0 + d.y as f32));
        for n in crate::frame::fibonacci_sphere(50) {
            let e = sh.evaluate(n)[0];
            let want = PI + 2.0 * PI / 3.0 * n.y;
            assert!((e - want).abs() < 1e-4 * want, "{n:?}: {e} against {want}");
        }
    }

    /// A one-pixel sun rings into negative irradiance unwindowed; the window
    /// removes it and keeps the total (band 0) untouched.
    #[test]
    fn a_sun_is_windowed_to_non_negative() {
        let sun = DVec3::new(0.3, 0.8, -0.5).normalize();
        let probe = latlong(256, 128, |d| if d.dot(sun) > 0.9995 { 1e4 } else { 0.01 });
        let plain = Irradiance::with_lambda(&project(&probe), 0.0);
        assert!(plain.minimum() < 0.0, "the test needs a map that rings");
        let sh = Irradiance::windowed(project(&probe));
        assert!(sh.lambda > 0.0 && sh.method == Method::Window);
        assert!(sh.minimum() >= 0.0);
        assert_eq!(sh.coefficients[0], plain.coefficients[0]);
        for n in crate::frame::fibonacci_sphere(100_000) {
            assert!(sh.evaluate(n).iter().all(|&e| e >= 0.0), "{n:?}");
        }
        // What `of` keeps (window or fit) is non-negative too.
        let kept = Irradiance::of(&probe);
        assert_ne!(kept.method, Method::Projection);
        for n in crate::frame::fibonacci_sphere(100_000) {
            assert!(kept.evaluate(n).iter().all(|&e| e >= 0.0), "{n:?}");
        }
    }

    /// A dark room lit through one broad window (a 40-degree bright cap over a dim
    /// rest): the projection rings negative on the far side; the window must damp
    /// band 2 everywhere to lift it, the constrained fit only where needed. `of`
    /// keeps the fit, with no negative normal and a mean relative error (against the
    /// exact irradiance, 1000 normals) under half the window's.
    #[test]
    fn a_dark_room_is_fitted_better_than_windowed() {
        let window = DVec3::new(0.2, 0.3, -0.9).normalize();
        let cos_edge = 40f64.to_radians().cos();
        let probe = latlong(256, 128, |d| if d.dot(window) > cos_edge { 50.0 } else { 0.02 });
        let windowed = Irradiance::windowed(project(&probe));
        assert_eq!(windowed.method, Method::Window, "the test needs a map whose projection rings negative");
        let kept = Irradiance::of(&probe);
        assert_eq!(kept.method, Method::Fit);
        for n in crate::frame::fibonacci_sphere(100_000) {
            assert!(kept.evaluate(n).iter().all(|&e| e >= 0.0), "{n:?}");
        }
        let normals = crate::frame::fibonacci_sphere(1000);
        let exact = exact_irradiance(&probe, &normals);
        let error = |sh: &Irradiance| {
            normals.iter().zip(&exact).map(|(n, e)| (sh.evaluate(*n)[0] - e[0]).abs() / e[0]).sum::<f64>()
                / normals.len() as f64
        };
        let (fit, win) = (error(&kept), error(&windowed));
        assert!(fit < 0.5 * win, "fit {fit} against window {win}");
    }
}
