//! Sines and cosines of angles near one whose sine and cosine are known: a pixel's
//! sub-points and samples lie within a pixel of its corner, whose `(sin, cos)` a
//! table holds, so theirs come from the sum formulas and a short series instead of
//! a library call each (`sky::equal_area`'s resampler, `render::environment`'s
//! samples); and of a fraction of a turn, from the middle of its eighth
//! (`render::sampling`'s disk samples).

/// `(sin, cos)` of `base + delta` from `base`'s `(sin, cos)`, by the sum formulas.
#[inline]
pub fn sin_cos_offset(base: (f64, f64), delta: f64) -> (f64, f64) {
    sin_cos_sum(base, small_sin_cos(delta))
}

/// `(sin (a + b), cos (a + b))` from `(sin a, cos a)` and `(sin b, cos b)`.
#[inline]
fn sin_cos_sum((s, c): (f64, f64), (sd, cd): (f64, f64)) -> (f64, f64) {
    (s * cd + c * sd, c * cd - s * sd)
}

/// `(sin d, cos d)`: the Taylor series through `d^9` and `d^10` for `|d| <= 0.1`
/// (the first terms left out are under 3e-19 and 2e-21), the library beyond.
#[inline]
pub fn small_sin_cos(d: f64) -> (f64, f64) {
    if d.abs() > 0.1 {
        return d.sin_cos();
    }
    // Horner's rule on the coefficients 1/n!, multiplied (a division per term would
    // be a chain of long-latency divisions on every call).
    const S: [f64; 5] = [1.0, -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0];
    const C: [f64; 6] = [1.0, -1.0 / 2.0, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0, -1.0 / 3628800.0];
    let d2 = d * d;
    (d * horner(d2, &S), horner(d2, &C))
}

/// `sum k_i x^i` for the coefficients `k` (lowest power first), by Horner's rule.
#[inline]
fn horner(x: f64, k: &[f64]) -> f64 {
    k.iter().rev().fold(0.0, |acc, &k| acc * x + k)
}

/// `(sin 2 pi u, cos 2 pi u)` for `u` in `[0, 1)`, within 1e-15 of the library's in
/// absolute terms (not relative ones: near a zero of sin or cos the result keeps its
/// absolute error, about 2e-16, which a disk sample's coordinates can afford), and
/// without the library's argument reduction or branches: `8 u` (exact) puts `u` in an
/// eighth `k` of the turn, whose middle `(k + 1/2) pi / 4` has a tabled `(sin, cos)`,
/// and the rest, `|d| <= pi / 8`, takes the Taylor series through `d^13` and `d^14`
/// (the first terms left out are under 7e-19 and 2e-20), added by the sum formulas.
/// A disk sample's angle (pbrt-v4's `SampleUniformDiskPolar`) spent 13% of a reference
/// render in `sincos`.
#[inline]
pub fn sin_cos_turn(u: f64) -> (f64, f64) {
    debug_assert!((0.0..1.0).contains(&u), "a fraction of a turn in [0, 1), not {u}");
    const S: [f64; 7] =
        [1.0, -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0, -1.0 / 39916800.0, 1.0 / 6227020800.0];
    const C: [f64; 8] = [
        1.0,
        -1.0 / 2.0,
        1.0 / 24.0,
        -1.0 / 720.0,
        1.0 / 40320.0,
        -1.0 / 3628800.0,
        1.0 / 479001600.0,
        -1.0 / 87178291200.0,
    ];
    let e = 8.0 * u;
    let k = (e as usize).min(7);
    let d = (e - k as f64 - 0.5) * std::f64::consts::FRAC_PI_4;
    let d2 = d * d;
    sin_cos_sum(EIGHTHS[k], (d * horner(d2, &S), horner(d2, &C)))
}

/// sin and cos of pi / 8, rounded to nearest.
const SIN_PI_8: f64 = 0.382_683_432_365_089_8;
const COS_PI_8: f64 = 0.923_879_532_511_286_7;

/// `(sin, cos)` of the middle of each eighth of the turn, `(k + 1/2) pi / 4`.
const EIGHTHS: [(f64, f64); 8] = [
    (SIN_PI_8, COS_PI_8),
    (COS_PI_8, SIN_PI_8),
    (COS_PI_8, -SIN_PI_8),
    (SIN_PI_8, -COS_PI_8),
    (-SIN_PI_8, -COS_PI_8),
    (-COS_PI_8, -SIN_PI_8),
    (-COS_PI_8, SIN_PI_8),
    (-SIN_PI_8, COS_PI_8),
];

#[cfg(test)]
mod tests {
    use super::*;

    /// Both agree with the library's to a few ulp.
    #[test]
    fn they_match_the_library() {
        let mut worst = [0f64; 2];
        for i in 0..=200_000 {
            let b = i as f64 / 200_000.0;
            let d = 0.2 * b - 0.1;
            let (s, c) = small_sin_cos(d);
            worst[0] = worst[0].max((s - d.sin()).abs()).max((c - d.cos()).abs());
            let base = 7.0 * b - 3.0;
            let (s, c) = sin_cos_offset(base.sin_cos(), d);
            worst[1] = worst[1].max((s - (base + d).sin()).abs()).max((c - (base + d).cos()).abs());
        }
        assert!(worst[0] < 4e-16 && worst[1] < 1e-15, "{worst:?}");
        assert_eq!(small_sin_cos(0.5), 0.5f64.sin_cos());
    }

    /// A fraction of a turn's: within 1e-15 of the library's on [0, 1), eighths'
    /// edges and the ends included (the library's own argument, `2 pi u` rounded, is
    /// off by up to 4.4e-16 near a whole turn), and the tabled middles are the
    /// library's.
    #[test]
    fn turns_match_the_library() {
        let (sin, cos) = std::f64::consts::FRAC_PI_8.sin_cos();
        assert_eq!((SIN_PI_8, COS_PI_8), (sin, cos));
        let n = 1 << 20;
        let edges = (0..=8).flat_map(|k| {
            let e = k as f64 / 8.0;
            [e.next_down(), e, e.next_up()]
        });
        let us = (0..n).map(|i| i as f64 / n as f64).chain(edges).chain([1.0f64.next_down()]);
        let mut worst = 0f64;
        for u in us.filter(|u| (0.0..1.0).contains(u)) {
            let (s, c) = sin_cos_turn(u);
            let (ls, lc) = (2.0 * std::f64::consts::PI * u).sin_cos();
            worst = worst.max((s - ls).abs()).max((c - lc).abs());
            assert!(s.abs() <= 1.0 && c.abs() <= 1.0, "{u}");
        }
        assert!(worst < 1e-15, "{worst:e}");
    }
}
