//! HDR radiance to 8-bit sRGB for looking at a probe.
//!
//! A probe with a sun 1e5 times brighter than its sky must stay readable, so the
//! exposure is not set by the maximum (that gives a black frame with one white
//! dot) but by the log-average luminance, Reinhard's "key" (Reinhard et al. 2002):
//! the geometric mean is barely moved by a few very bright pixels. A Reinhard
//! curve with a white point then rolls the highlights off instead of clipping
//! the bright sky, and the sRGB transfer function encodes the result.

use crate::picture::srgb_encode;
use crate::probe::pixel_luminance;

/// Scaled luminance the log-average is mapped to (Reinhard's middle grey).
const KEY: f64 = 0.18;

/// The white point is this percentile of the exposed luminance: the brightest
/// 0.5% of the image (sun, lamps) saturate, everything below keeps its contrast.
const WHITE_PERCENTILE: f64 = 0.995;

/// How a picture is exposed: `exposure` in stops (radiance is scaled by 2^stops)
/// and the luminance that maps to white after scaling.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Exposure {
    pub stops: f64,
    pub white: f64,
}

impl Exposure {
    /// Automatic exposure from the pixels that carry light (`valid`), or `stops`
    /// if given; the white point is measured after exposure in both cases.
    pub fn measure(pixels: &[[f32; 3]], valid: impl Fn(usize) -> bool, stops: Option<f64>) -> Exposure {
        let lum: Vec<f64> = pixels
            .iter()
            .enumerate()
            .filter(|&(i, _)| valid(i))
            .map(|(_, p)| pixel_luminance(*p))
            .filter(|y| y.is_finite() && *y > 0.0)
            .collect();
        if lum.is_empty() {
            return Exposure { stops: stops.unwrap_or(0.0), white: 1.0 };
        }
        // Black pixels are left out: a black nadir band is not "the scene is dark".
        let log_average = (lum.iter().map(|y| y.ln()).sum::<f64>() / lum.len() as f64).exp();
        let stops = stops.unwrap_or_else(|| (KEY / log_average).log2());
        let mut sorted = lum;
        let k = ((sorted.len() - 1) as f64 * WHITE_PERCENTILE).round() as usize;
        let (_, high, _) = sorted.select_nth_unstable_by(k, f64::total_cmp);
        // White below 1 would brighten mid-tones past the plain Reinhard curve.
        let white = (*high * stops.exp2()).max(1.0);
        Exposure { stops, white }
    }

    /// Tone-map one linear radiance pixel to 8-bit sRGB.
    pub fn apply(&self, p: [f32; 3]) -> [u8; 3] {
        let scale = self.stops.exp2();
        let y = pixel_luminance(p) * scale;
        if !(y.is_finite() && y > 0.0) {
            return [0; 3];
        }
        // Extended Reinhard on luminance; the colour follows the luminance ratio,
        // so hues keep their saturation (per-channel curves wash them out).
        let w2 = self.white * self.white;
        let mapped = y * (1.0 + y / w2) / (1.0 + y);
        let ratio = scale * mapped / y;
        p.map(|c| srgb_encode(c as f64 * ratio))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sun_does_not_set_the_exposure() {
        // A sky of 1.0 with a 0.1% sun 1e5 times brighter: the sky must come out
        // as a mid tone, not black, and the sun as white.
        let mut pixels = vec![[1.0f32; 3]; 10_000];
        for p in pixels.iter_mut().take(10) {
            *p = [1e5; 3];
        }
        let e = Exposure::measure(&pixels, |_| true, None);
        let sky = e.apply([1.0; 3])[1];
        assert!((80..=200).contains(&sky), "sky {sky}");
        assert_eq!(e.apply([1e5; 3]), [255; 3]);
    }

    #[test]
    fn given_stops_override_the_automatic_exposure() {
        let pixels = vec![[0.25f32; 3]; 100];
        let e = Exposure::measure(&pixels, |_| true, Some(1.0));
        assert_eq!(e.stops, 1.0);
        // 0.25 x 2 = 0.5 scaled; white point 1: 0.5 (1 + 0.5) / (1 + 0.5) = 0.5.
        assert_eq!(e.white, 1.0);
        assert_eq!(e.apply([0.25; 3]), [srgb_encode(0.5); 3]);
        // The white point itself is white.
        assert_eq!(e.apply([0.5; 3]), [255; 3]);
    }

    #[test]
    fn invalid_pixels_are_ignored_and_black_stays_black() {
        let mut pixels = vec![[2.0f32; 3]; 100];
        pixels[0] = [1e9; 3];
        let all = Exposure::measure(&pixels, |_| true, None);
        let valid = Exposure::measure(&pixels, |i| i != 0, None);
        assert!(valid.stops > all.stops);
        assert_eq!(valid.apply([0.0; 3]), [0; 3]);
        assert_eq!(valid.apply([f32::NAN; 3]), [0; 3]);
    }
}
