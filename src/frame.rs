//! Output frames (CONVENTIONS section 4). Every direction inside probecut is in
//! the probe frame (+Y up, image centre -Z, +X right); conversion happens only
//! when writing.

use glam::DVec3;

/// The axes in which output directions are written.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Frame {
    /// pbrt's lat-long frame: `d_pbrt = (d.z, -d.x, d.y)` (a reflection: pbrt's map is mirrored).
    #[default]
    Pbrt,
    /// Mitsuba 3's `envmap` frame: `d_mi = (-d.x, d.y, -d.z)`.
    Mitsuba,
    /// The probe frame itself.
    Probe,
}

impl Frame {
    pub fn name(self) -> &'static str {
        match self {
            Frame::Pbrt => "pbrt",
            Frame::Mitsuba => "mitsuba",
            Frame::Probe => "probe",
        }
    }

    /// Express probe-frame direction `d` in this frame.
    pub fn from_probe(self, d: DVec3) -> DVec3 {
        match self {
            Frame::Pbrt => DVec3::new(d.z, -d.x, d.y),
            Frame::Mitsuba => DVec3::new(-d.x, d.y, -d.z),
            Frame::Probe => d,
        }
    }

    /// One line saying what the axes are, for file headers.
    pub fn description(self) -> &'static str {
        match self {
            Frame::Pbrt => {
                "pbrt's lat-long frame (+Z up): the axes of LightSource \"infinite\" given this probe as a lat-long map"
            }
            Frame::Mitsuba => "Mitsuba 3 envmap frame (+Y up)",
            Frame::Probe => "probe frame (+Y up, image centre -Z, +X right)",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::probe::Layout;

    /// pbrt's lat-long lookup: u -> phi = 2 pi u from +X towards +Y, v -> theta = pi v from +Z.
    #[test]
    fn pbrt_frame_matches_pbrt_latlong_lookup() {
        let (w, h) = (64, 32);
        for (x, y) in [(0, 0), (10, 5), (40, 20), (63, 31), (32, 16)] {
            let d = Layout::LatLong.pixel_direction(x, y, w, h).unwrap();
            let (u, v) = ((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
            let (p, t) = (2.0 * std::f64::consts::PI * u, std::f64::consts::PI * v);
            let expect = DVec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos());
            assert!((Frame::Pbrt.from_probe(d) - expect).length() < 1e-12);
        }
    }

    /// Mitsuba: d = (sin(2 pi u) sin t, cos t, -cos(2 pi u) sin t).
    #[test]
    fn mitsuba_frame_matches_mitsuba_envmap_lookup() {
        let (w, h) = (64, 32);
        for (x, y) in [(0, 0), (10, 5), (40, 20), (63, 31)] {
            let d = Layout::LatLong.pixel_direction(x, y, w, h).unwrap();
            let (u, v) = ((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
            let (p, t) = (2.0 * std::f64::consts::PI * u, std::f64::consts::PI * v);
            let expect = DVec3::new(p.sin() * t.sin(), t.cos(), -p.cos() * t.sin());
            assert!((Frame::Mitsuba.from_probe(d) - expect).length() < 1e-12);
        }
    }
}
