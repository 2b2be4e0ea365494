//! Sines and cosines of angles near one whose sine and cosine are known: a pixel's
//! sub-points and samples lie within a pixel of its corner, whose `(sin, cos)` a
//! table holds, so theirs come from the sum formulas and a short series instead of
//! a library call each (`sky::equal_area`'s resampler, `render::environment`'s
//! samples).

/// `(sin, cos)` of `base + delta` from `base`'s `(sin, cos)`, by the sum formulas.
#[inline]
pub fn sin_cos_offset((s, c): (f64, f64), delta: f64) -> (f64, f64) {
    let (sd, cd) = small_sin_cos(delta);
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
    let s = d * S.iter().rev().fold(0.0, |acc, &k| acc * d2 + k);
    let c = C.iter().rev().fold(0.0, |acc, &k| acc * d2 + k);
    (s, c)
}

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
}
