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
    /// Blender's world (+Z up): `(-d.z, -d.x, d.y)`, a rotation (CONVENTIONS section 8).
    Blender,
    /// A USD stage with `upAxis = "Y"`: the probe frame's axes (CONVENTIONS section 8).
    Usd,
    /// glTF 2.0's axes (+Y up, right-handed): the probe frame's (CONVENTIONS section 8).
    Gltf,
}

impl Frame {
    pub fn name(self) -> &'static str {
        match self {
            Frame::Pbrt => "pbrt",
            Frame::Mitsuba => "mitsuba",
            Frame::Probe => "probe",
            Frame::Blender => "blender",
            Frame::Usd => "usd",
            Frame::Gltf => "gltf",
        }
    }

    /// Express probe-frame direction `d` in this frame.
    pub fn from_probe(self, d: DVec3) -> DVec3 {
        match self {
            Frame::Pbrt => DVec3::new(d.z, -d.x, d.y),
            Frame::Mitsuba => DVec3::new(-d.x, d.y, -d.z),
            Frame::Probe | Frame::Usd | Frame::Gltf => d,
            Frame::Blender => DVec3::new(-d.z, -d.x, d.y),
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
            Frame::Blender => "Blender world (+Z up; probe image centre -Z -> +X, probe +X -> -Y: (-d.z, -d.x, d.y))",
            Frame::Usd => "USD stage axes, upAxis Y (= probe frame: +Y up, image centre -Z, +X right)",
            Frame::Gltf => "glTF axes (+Y up, right-handed; = probe frame: image centre -Z, +X right)",
        }
    }
}

/// `n` directions spread evenly over the sphere (the Fibonacci lattice, Gonzalez 2010).
pub fn fibonacci_sphere(n: usize) -> Vec<DVec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let y = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - y * y).sqrt();
            let (s, c) = (golden * i as f64).sin_cos();
            DVec3::new(r * c, y, r * s)
        })
        .collect()
}

/// The rotation that turns a light's local +Z onto `towards` (a unit vector towards
/// the light): USD's `DistantLight` and glTF's directional light shine along their
/// local -Z, which it turns onto `-towards`, the way the light travels
/// (CONVENTIONS section 8). (A delta light has no roll, so which of the rotations
/// that do this is immaterial.)
/// An arc from an axis nearly opposite `towards` loses precision, so a light in the
/// -Z half first turns half way round +X (+Z onto -Z) and then takes the short arc.
pub fn light_rotation(towards: DVec3) -> glam::DQuat {
    use glam::DQuat;
    let t = towards.normalize();
    if t.z >= 0.0 {
        DQuat::from_rotation_arc(DVec3::Z, t)
    } else {
        DQuat::from_rotation_arc(DVec3::NEG_Z, t) * DQuat::from_rotation_x(std::f64::consts::PI)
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

    /// Blender's equirectangular Environment Texture (CONVENTIONS section 8): the image
    /// centre at +X, u = 0.75 at -Y, the top row at +Z, longitude running with -u:
    /// `(cos lat cos lon, cos lat sin lon, sin lat)`, `lon = 2 pi (0.5 - u)`, `lat = pi (0.5 - v)`.
    #[test]
    fn blender_frame_matches_blender_equirectangular_lookup() {
        let (w, h) = (64, 32);
        for (x, y) in [(0, 0), (10, 5), (40, 20), (63, 31), (32, 16), (48, 16)] {
            let d = Layout::LatLong.pixel_direction(x, y, w, h).unwrap();
            let (u, v) = ((x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64);
            let (lon, lat) = (2.0 * std::f64::consts::PI * (0.5 - u), std::f64::consts::PI * (0.5 - v));
            let expect = DVec3::new(lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin());
            assert!((Frame::Blender.from_probe(d) - expect).length() < 1e-12, "({x}, {y})");
        }
    }

    /// Blender's map is a rotation of the probe frame (no mirror, unlike pbrt's); USD
    /// and glTF share the probe's axes.
    #[test]
    fn blender_is_a_rotation_and_usd_gltf_are_the_identity() {
        let (ex, ey, ez) = (
            Frame::Blender.from_probe(DVec3::X),
            Frame::Blender.from_probe(DVec3::Y),
            Frame::Blender.from_probe(DVec3::Z),
        );
        assert!((ex.cross(ey).dot(ez) - 1.0).abs() < 1e-12);
        assert_eq!(Frame::Blender.from_probe(DVec3::NEG_Z), DVec3::X, "the image centre faces Blender's +X");
        assert_eq!(Frame::Blender.from_probe(DVec3::Y), DVec3::Z, "up is Blender's +Z");
        let d = DVec3::new(0.3, -0.5, 0.8).normalize();
        assert_eq!(Frame::Usd.from_probe(d), d);
        assert_eq!(Frame::Gltf.from_probe(d), d);
    }

    /// The light's -Z goes to the direction of travel, for any direction including
    /// straight along the axes (where the shortest arc is a half turn).
    #[test]
    fn light_rotation_points_minus_z_along_the_travel() {
        let mut dirs = vec![DVec3::X, DVec3::Y, DVec3::Z, DVec3::NEG_X, DVec3::NEG_Y, DVec3::NEG_Z];
        dirs.push(DVec3::new(0.2, 0.9, -0.3).normalize());
        dirs.push(DVec3::new(-1e-9, 0.0, -1.0).normalize());
        for towards in dirs {
            let q = light_rotation(towards);
            assert!((q.length() - 1.0).abs() < 1e-12);
            assert!((q * DVec3::NEG_Z + towards).length() < 1e-8, "{towards}");
        }
    }
}
