//! Linear RGB triples, the one colour type of probecut: radiance, power, irradiance
//! and albedo are all `Rgb` (f64 per channel), with the few operations every layer
//! needs. Luminance uses Rec.709 / sRGB primaries (`CONVENTIONS.md` section 2); the
//! readers convert other primaries to these, so the weights always match the data.

/// Linear RGB, one f64 per channel.
pub type Rgb = [f64; 3];

/// Rec.709 / sRGB luminance weights (`CONVENTIONS.md` section 2).
pub const LUMINANCE_WEIGHTS: Rgb = [0.2126, 0.7152, 0.0722];

/// Luminance `Y = 0.2126 R + 0.7152 G + 0.0722 B`.
#[inline]
pub fn luminance(rgb: Rgb) -> f64 {
    LUMINANCE_WEIGHTS[0] * rgb[0] + LUMINANCE_WEIGHTS[1] * rgb[1] + LUMINANCE_WEIGHTS[2] * rgb[2]
}

/// Luminance of an f32 pixel, computed in f64.
#[inline]
pub fn pixel_luminance(p: [f32; 3]) -> f64 {
    luminance(widen(p))
}

/// An f32 pixel as an `Rgb`.
#[inline]
pub fn widen(p: [f32; 3]) -> Rgb {
    [p[0] as f64, p[1] as f64, p[2] as f64]
}

/// Channel-wise sum.
#[inline]
pub fn add(a: Rgb, b: Rgb) -> Rgb {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// Every channel times `k`.
#[inline]
pub fn scale(c: Rgb, k: f64) -> Rgb {
    [c[0] * k, c[1] * k, c[2] * k]
}

/// The sum of many triples, in order (so the same inputs give the same bits).
pub fn sum(items: impl IntoIterator<Item = Rgb>) -> Rgb {
    items.into_iter().fold([0.0; 3], add)
}
