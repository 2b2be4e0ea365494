//! probecut: turn an HDR light probe into a small set of directional lights with
//! Debevec's median cut, write them for renderers, and check them by rendering.
//!
//! The modules follow the pipeline: [`probe`] (reading files, layouts, solid
//! angles) -> [`partition`] (median cut over an energy grid) -> [`lights`]
//! (a light per region) -> [`frame`] (probe, pbrt, Mitsuba, Blender, USD, glTF axes)
//! -> [`emit`] (pbrt, JSON, Mitsuba 3, Blender, USD and glTF files, written atomically).

pub mod alloc;
pub mod angles;
pub mod budget;
pub mod color;
pub mod convert;
pub mod cull;
pub mod emit;
pub mod fit;
pub mod frame;
pub mod lights;
pub mod output;
pub mod overlay;
pub mod partition;
pub mod picture;
pub mod probe;
pub mod render;
#[cfg(feature = "report")]
pub mod report;
pub mod sky;
pub mod synthetic;
