//! Sun and sky (issue 11): split a probe into its compact bright sources and the
//! residual sky, and describe the residual the ways renderers and engines take it.
//!
//! - [`sources`]: the compact, very bright regions (the sun, a few lamps) found as
//!   connected regions on the sphere above `threshold x` the sky around them; each
//!   becomes a [`sources::Source`] with exact power, an energy-centroid direction and
//!   a disc-equivalent angular diameter. The residual probe has each source's pixels
//!   replaced by its sky level, so `residual + sources = probe` exactly. Clipped suns
//!   are detected and can be restored from an illuminance or a ratio to the sky.
//! - [`equal_area`]: pbrt-v4's square equal-area (octahedral) map, the only image
//!   pbrt-v4's `infinite` light takes, written from any probe with exact energy.
//! - [`sh`]: the 9 spherical-harmonic irradiance coefficients per channel
//!   (Ramamoorthi and Hanrahan 2001), windowed so no normal gets negative irradiance.
//!
//! A typical use:
//!
//! ```no_run
//! # let probe: probecut::probe::Probe = unimplemented!();
//! use probecut::sky::{equal_area, sh, sources};
//! let split = sources::extract(&probe, &sources::Options::default());
//! let map = equal_area::resample(&split.residual, equal_area::default_size(&probe),
//!     equal_area::default_supersampling(&probe, equal_area::default_size(&probe)));
//! let irradiance = sh::Irradiance::of(&split.residual);
//! ```
//!
//! Measured figures on the shared probes are in `docs/sky.md`.

pub mod equal_area;
pub mod sh;
pub mod sources;
