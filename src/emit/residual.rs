//! What the outputs say about the residual sky of a conversion with compact
//! sources (issue 11): the files it was written to and its SH9 irradiance.

use crate::sky::sh::Irradiance;

/// The residual sky beside the lights: the probe less its compact sources.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ResidualInfo {
    /// `"map"`: the lights are the sources and the residual is the map below (pbrt's
    /// `infinite` light in the snippet); `"lights"`: the residual is among the lights
    /// and the maps are written for other uses.
    pub given_as: &'static str,
    /// How many of the lights are compact sources (the first ones).
    pub sources: usize,
    /// The extraction's threshold (times the surrounding sky).
    pub threshold: f64,
    /// The pbrt snippet writes each source of visible size as this many distant
    /// lights over its disc (`convert::disc_lights`); 1: one light.
    pub pbrt_disc_lights: usize,
    /// The lat-long EXR (pbrt-v3 `mapname`, Mitsuba `envmap`, Blender), named as the
    /// pbrt snippet refers to it: relative to the snippet's folder when beside it.
    pub latlong_file: String,
    /// pbrt-v4's square equal-area EXR (`infinite` `filename`), named likewise.
    pub equal_area_file: String,
    pub equal_area_size: usize,
    /// The residual's `sum L dw` per channel.
    pub energy_rgb: [f64; 3],
    /// The residual's irradiance as 9 SH coefficients per channel (probe frame).
    pub sh9: Sh9,
}

/// SH9 as written: Ramamoorthi and Hanrahan's real basis in the probe frame.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Sh9 {
    pub frame: &'static str,
    /// The coefficients' order.
    pub order: [&'static str; 9],
    /// Radiance coefficients `[coefficient][channel]` (windowed, or fitted); irradiance is
    /// `E(n) = sum A_l c_lm Y_lm(n)` with `A = (pi, 2 pi / 3, pi / 4)`.
    pub coefficients: [[f64; 3]; 9],
    /// The window's strength (0: none; the projection, or the fit).
    pub lambda: f64,
    /// `projection`, `window` or `fit` (the projection gave some normal negative
    /// irradiance, and the constrained fit beat the window): `sky::sh` explains them.
    pub method: crate::sky::sh::Method,
}

impl Sh9 {
    pub fn of(irradiance: &Irradiance) -> Self {
        Sh9 {
            frame: "probe",
            order: ["L00", "L1-1", "L10", "L11", "L2-2", "L2-1", "L20", "L21", "L22"],
            coefficients: irradiance.coefficients,
            lambda: irradiance.lambda,
            method: irradiance.method,
        }
    }
}
