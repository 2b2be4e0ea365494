//! The noise of a render whose samples are one scrambled low-discrepancy sequence
//! per pixel (issue 15, item 5), estimated from the render itself.
//!
//! Randomised quasi-Monte Carlo is usually given a noise estimate by independent
//! replicates: two scrambled sets of half the samples each, whose difference is
//! honest. But a set of `n` scrambled Sobol' points converges faster than two sets of
//! `n / 2` (its variance falls as `n^-2 beta` with `beta` 0.58-0.85 on the check
//! scenes, not 0.5): at 256 samples the two half sets had 1.4-1.7x the variance of one
//! set (docs/performance.md), 1.2-1.4x the samples for the same noise at those
//! `beta`. Here each pixel has one sequence, and its noise comes from
//! the two halves of that sequence and the rate at which it converges:
//!
//! - With `A` the mean of samples `0..n/2`, `B` that of `n/2..n` and `V(k)` the
//!   variance of a mean of `k` of the sequence's samples (either half: `B`'s points
//!   are as stratified as `A`'s), the full mean `(A + B) / 2` has variance
//!   `V(n) = (2 V(n/2) + 2 cov) / 4`, so `cov = 2 V(n) - V(n/2)` and
//!   `E[((A - B) / 2)^2] = (2 V(n/2) - 2 cov) / 4 = V(n/2) - V(n)`.
//! - Where `V(n/2) = 2^(2 beta) V(n)`, that is `V(n) (2^(2 beta) - 1)`, so the noise
//!   is `|A - B| / 2 / sqrt(2^(2 beta) - 1)`. Independent samples (`beta = 0.5`)
//!   give the familiar `|A - B| / 2`; a faster sequence has halves that differ by
//!   more than its noise, and the estimate takes that out.
//! - `beta` is measured in the same render, over its lit pixels, from the first half's
//!   own halves (samples `0..n/4` and `n/4..n/2`): their squared difference is
//!   `V(n/4) - V(n/2) = 2^(2 beta)` times the full one's.
//!
//! - Measured against the spread of 32 independently seeded renders (sphere-on-plane
//!   32x24, quarry and grace), the estimate's variance is 0.86-1.29x the spread's at
//!   powers of two from 64 to 512 samples, 0.87-1.38x at three times a power of two
//!   (96, 192, 384), where the halves are not nets of the sequence; the plain half
//!   difference would claim about twice it. At other counts it runs 1.1-1.5x high and
//!   the sequence converges worse (on quarry 144 samples were noisier than 128), so a
//!   reference that grows stops only on the ladder of those two kinds of count
//!   ([`on_ladder`]), and the command line rounds `--check-spp` up to it. Below about
//!   16 samples the estimate is rough either way (0.65-0.82x at 4-8 on quarry and
//!   grace).
//!
//! A render that is continued (`render::converge`) to a later rung (a ladder count
//! that is a multiple of 4) needs the prefix means at that total's half and quarter,
//! on the ladder too: so a render keeps the ladder's counts from a quarter of its
//! total up ([`marks`]), and the next round, whatever rung it goes to, finds its half
//! and quarter there, at its own start, or renders them itself.

use super::estimate::Mark;
use crate::picture::HdrImage;

/// How a low-discrepancy render's noise falls with its samples, `n^-beta`, where the
/// render cannot measure it (fewer than 4 samples, or no noise in its first half):
/// independent samples' 0.5, the rate no scrambled sequence falls short of for long,
/// which makes the estimate the plain half difference.
pub const BETA_UNMEASURED: f64 = 0.5;

/// The range a measured exponent is kept in: independent samples' 0.5 at the least,
/// and no faster than the check scenes' fastest (0.85 over 64 to 4096 spp on quarry,
/// grace and royal_esplanade), so that a lucky render does not promise too much.
pub const BETA_RANGE: (f64, f64) = (0.5, 0.85);

/// Whether `n` is a power of two or three times one (1, 2, 3, 4, 6, 8, 12, 16, 24,
/// ...): the totals a continued render stops at. Steps of 1.33x and 1.5x, and the half
/// of one is another.
pub fn on_ladder(n: u32) -> bool {
    n > 0 && matches!(n >> n.trailing_zeros(), 1 | 3)
}

/// The ladder's counts from `lo` (inclusive) to `hi` (exclusive), ascending: `2^k`
/// then `3 2^(k-1)` for each `k` from `lo`'s octave.
pub fn ladder(lo: u32, hi: u32) -> impl Iterator<Item = u32> {
    let counts = (lo.max(1).ilog2()..32).flat_map(|k| [Some(1u64 << k), (k > 0).then(|| 3u64 << (k - 1))]);
    counts.flatten().take_while(move |&n| n < hi as u64).map(|n| n as u32).filter(move |&n| n >= lo)
}

/// The first of the ladder's counts at or above `n` (`n` itself past the ladder's end).
pub fn ladder_at_or_above(n: u32) -> u32 {
    ladder(n, u32::MAX).next().unwrap_or(n)
}

/// The sample counts at which a render of samples `from..to` keeps prefix means: the
/// half and quarter of `to` (its own noise and exponent) and the ladder's counts from a
/// quarter of `to` up (the halves and quarters of every later rung), all past `from`
/// (earlier ones come from the render it continues).
pub fn marks(from: u32, to: u32) -> Vec<u32> {
    let mut m: Vec<u32> = ladder(to / 4, to).chain([to / 2, to / 4]).filter(|&m| m > from && m < to).collect();
    m.sort_unstable();
    m.dedup();
    m
}

/// The mean image of `marks` at `samples`, if they hold one there.
pub fn mean_at(marks: &[Mark], samples: u32) -> Option<&HdrImage> {
    marks.iter().find(|m| m.samples == samples).map(|m| &m.mean)
}

/// Per pixel and channel, half the difference of the means of samples `0..m` and
/// `m..n` (`m = n / 2` of the prefix of `n` samples, with prefix means `of_n` and
/// `of_m`), in f64.
fn half_differences(of_n: &HdrImage, n: u32, of_m: &HdrImage, m: u32) -> Vec<[f64; 3]> {
    let (n, m) = (n as f64, m as f64);
    of_n.data
        .iter()
        .zip(&of_m.data)
        .map(|(whole, first)| {
            [0, 1, 2].map(|c| {
                let (whole, first) = (whole[c] as f64, first[c] as f64);
                let second = (n * whole - m * first) / (n - m);
                0.5 * (first - second)
            })
        })
        .collect()
}

/// The noise of a render of samples `0..total` (mean `image`, prefix means `marks`)
/// and the exponent it measured (`None` where it could not): see the module's text.
/// Pixels not in `lit` (camera rays that missed) do not count towards the exponent.
/// `None` if `marks` lack the half of `total` (at least 2), which a render and a
/// continued render always keep: no noise is then claimed rather than none.
pub fn estimate(image: &HdrImage, marks: &[Mark], total: u32, lit: &[bool]) -> Option<(HdrImage, Option<f64>)> {
    let (half, quarter) = (total / 2, total / 4);
    let first_half = mean_at(marks, half)?;
    let mut noise = HdrImage::new(image.width, image.height);
    let d = half_differences(image, total, first_half, half);
    let beta = mean_at(marks, quarter).and_then(|first_quarter| {
        let early = half_differences(first_half, half, first_quarter, quarter);
        // Over the lit pixels, skipping any whose sums overflowed f32.
        let sum2 = |v: &[[f64; 3]]| -> f64 {
            let lit_values = v.iter().zip(lit).filter(|(_, l)| **l).flat_map(|(p, _)| p.iter());
            lit_values.filter(|c| c.is_finite()).map(|c| c * c).sum()
        };
        let (now, before) = (sum2(&d), sum2(&early));
        let beta = 0.5 * (before / now).log2();
        (now > 0.0 && before > 0.0 && beta.is_finite()).then(|| beta.clamp(BETA_RANGE.0, BETA_RANGE.1))
    });
    let scale = 1.0 / (2f64.powf(2.0 * beta.unwrap_or(BETA_UNMEASURED)) - 1.0).sqrt();
    for (n, d) in noise.data.iter_mut().zip(&d) {
        *n = d.map(|c| (c.abs() * scale) as f32);
    }
    Some((noise, beta))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ladder_is_the_powers_of_two_and_three_times_them() {
        assert_eq!(ladder(1, 50).collect::<Vec<_>>(), [1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48]);
        assert!(ladder(1, u32::MAX).all(on_ladder));
        assert_eq!(ladder(1, 1 << 20).count(), (1..1 << 20).filter(|&n| on_ladder(n)).count());
        assert!(ladder(2, u32::MAX).filter(|n| n % 2 == 0).all(|n| on_ladder(n / 2)));
        assert_eq!(ladder(0, u32::MAX).last(), Some(3 << 30));
    }

    #[test]
    fn marks_reach_from_a_quarter_of_the_total_and_hold_its_half_and_quarter() {
        assert_eq!(marks(0, 128), [32, 48, 64, 96]);
        assert_eq!(marks(64, 192), [96, 128]);
        assert_eq!(marks(0, 100), [25, 32, 48, 50, 64, 96]);
        assert_eq!(marks(0, 3), [1, 2]);
        assert!(marks(0, 1).is_empty() && marks(5, 6).is_empty());
    }

    /// An image whose every pixel is `v`.
    fn flat(v: f32) -> HdrImage {
        HdrImage { width: 2, height: 1, data: vec![[v; 3]; 2] }
    }

    #[test]
    fn the_noise_is_the_half_difference_less_what_the_rate_puts_in_it() {
        // Halves 0..4 and 4..8 with means 1 and 3: half difference 1. The quarters 0..2
        // and 2..4 with means 0 and 2 also differ by 2, so the half difference did not
        // fall: beta is clamped to 0.5 and the noise is the half difference itself.
        let m = |samples, v| Mark { samples, mean: flat(v) };
        let lit = [true, true];
        let (noise, beta) = estimate(&flat(2.0), &[m(2, 0.0), m(4, 1.0)], 8, &lit).unwrap();
        assert_eq!((noise.data[0], beta), ([1.0; 3], Some(0.5)));
        // The first half's quarters 8 apart (half difference 4) against the halves' 1:
        // 16x in squares, 2^(2 beta) = 16, beta 2, clamped to 0.85.
        let (noise, beta) = estimate(&flat(2.0), &[m(2, 1.0 - 4.0), m(4, 1.0)], 8, &lit).unwrap();
        assert_eq!(beta, Some(BETA_RANGE.1));
        let expected = 1.0 / (2f64.powf(2.0 * BETA_RANGE.1) - 1.0).sqrt();
        assert!((noise.data[1][0] as f64 - expected).abs() < 1e-6, "{noise:?}");
        // Independent samples: the first half's half difference is sqrt(2) times the
        // whole's (2 in squares: half the samples), beta 0.5, noise = half difference.
        let q = std::f32::consts::SQRT_2;
        let (noise, beta) = estimate(&flat(2.0), &[m(2, 1.0 - q), m(4, 1.0)], 8, &lit).unwrap();
        assert!((beta.unwrap() - 0.5).abs() < 1e-6 && (noise.data[0][2] - 1.0).abs() < 1e-6, "{beta:?} {noise:?}");
        // No quarter kept: not measured, independent samples' rate assumed.
        let (noise, beta) = estimate(&flat(2.0), &[m(4, 1.0)], 8, &lit).unwrap();
        assert_eq!((noise.data[0], beta), ([1.0; 3], None));
        // No half: no estimate at all, not a noise of zero.
        assert!(estimate(&flat(2.0), &[], 8, &lit).is_none() && estimate(&flat(2.0), &[], 1, &lit).is_none());
    }
}
