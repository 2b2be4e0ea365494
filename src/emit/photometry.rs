//! Photometric units for the formats that expect them: glTF's `KHR_lights_punctual`
//! (`intensity` in lux) and UsdLux (`intensity * 2^exposure * color` = illuminance).
//! A probe's values are relative; `--illuminance LUX` scales them so that the probe's
//! illuminance on an upward plane (probe frame +Y), `sum_p Y_p dw_p max(0, w_p . y)`,
//! is LUX. Without it the probe's values are taken as cd/m^2, so that a light's
//! luminance irradiance `Y(E)` is read as lux.

use super::Document;
use crate::color::Rgb;

/// The scale that puts the probe's units into lux.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Photometry {
    /// The `--illuminance` asked for, lux on an upward plane.
    pub lux: f64,
    /// The probe's own illuminance on an upward plane, in its units.
    pub probe_illuminance: f64,
}

impl Photometry {
    /// `None` when the probe casts no light on an upward plane (nothing to scale),
    /// or so little that the scale would overflow.
    pub fn new(lux: f64, probe_illuminance: f64) -> Option<Photometry> {
        let scale = lux / probe_illuminance;
        (lux.is_finite() && lux > 0.0 && probe_illuminance > 0.0 && scale.is_finite())
            .then_some(Photometry { lux, probe_illuminance })
    }

    /// Lux per probe unit.
    pub fn scale(&self) -> f64 {
        self.lux / self.probe_illuminance
    }
}

/// Lux per probe unit for `doc`: `--illuminance`'s scale, or 1 (values read as cd/m^2).
pub fn lux_per_unit(doc: &Document) -> f64 {
    doc.photometry.map_or(1.0, |p| p.scale())
}

/// One header line saying how the probe's values were put into lux.
pub fn describe(doc: &Document) -> String {
    match doc.photometry {
        Some(p) => format!(
            "photometry: --illuminance {} lux on an upward plane (probe frame +Y); the probe gives {} there, so every light is scaled by {}",
            p.lux,
            super::format_number(p.probe_illuminance),
            super::format_number(p.scale())
        ),
        None => {
            "photometry: no --illuminance given: the probe's values are read as cd/m^2, so E is read as lux".to_string()
        }
    }
}

/// `rgb` as an intensity and a colour in [0, 1]: the largest channel and `rgb` over it
/// (glTF's `color` is linear RGB in [0, 1]). Black is intensity 0 and white.
pub fn max_channel_split(rgb: Rgb) -> (f64, Rgb) {
    let max = rgb[0].max(rgb[1]).max(rgb[2]);
    if max > 0.0 { (max, rgb.map(|c| c / max)) } else { (0.0, [1.0; 3]) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_keeps_the_product_and_bounds_the_colour() {
        for rgb in [[3.0, 1.5, 0.25], [0.0, 2.0, 0.0], [1e-30, 1e-31, 0.0]] {
            let (i, c) = max_channel_split(rgb);
            assert!(c.iter().all(|v| (0.0..=1.0).contains(v)) && c.contains(&1.0));
            for k in 0..3 {
                assert!((i * c[k] - rgb[k]).abs() <= 1e-15 * rgb[k].abs().max(1e-300));
            }
        }
        assert_eq!(max_channel_split([0.0; 3]), (0.0, [1.0; 3]));
    }

    #[test]
    fn scale_is_lux_over_the_probe_illuminance_and_refuses_nothing_to_scale() {
        assert_eq!(Photometry::new(1000.0, 4.0).unwrap().scale(), 250.0);
        assert!(Photometry::new(1000.0, 0.0).is_none());
        assert!(Photometry::new(f64::NAN, 1.0).is_none());
        assert!(Photometry::new(-1.0, 1.0).is_none());
        assert!(Photometry::new(1e5, 1e-320).is_none(), "a scale that overflows");
    }
}
