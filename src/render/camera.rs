//! A pinhole camera: from, to, up, vertical field of view, image size.

use super::geometry::Ray;
use glam::DVec3;

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    pub from: DVec3,
    pub to: DVec3,
    #[serde(default = "default_up")]
    pub up: DVec3,
    /// Vertical field of view, degrees.
    pub vfov: f64,
    pub width: usize,
    pub height: usize,
}

fn default_up() -> DVec3 {
    DVec3::Y
}

/// Largest image side we render (a typo of an extra digit should fail, not run for hours).
pub const MAX_SIDE: usize = 16384;

impl Camera {
    pub fn validate(&self) -> Result<(), super::Invalid> {
        let forward = self.to - self.from;
        if !(forward.is_finite() && self.up.is_finite()) || forward.length() == 0.0 {
            return Err(super::Invalid("camera: from and to must be distinct finite points".into()));
        }
        if forward.normalize().cross(self.up).length() < 1e-9 {
            return Err(super::Invalid("camera: up is parallel to the view direction (or zero)".into()));
        }
        if !(self.vfov > 0.0 && self.vfov < 180.0) {
            return Err(super::Invalid(format!("camera: vfov {} is not in (0, 180) degrees", self.vfov)));
        }
        if !(1..=MAX_SIDE).contains(&self.width) || !(1..=MAX_SIDE).contains(&self.height) {
            return Err(super::Invalid(format!(
                "camera: {}x{} is not an image size in 1..={MAX_SIDE}",
                self.width, self.height
            )));
        }
        Ok(())
    }

    /// The camera's basis, computed once per render.
    pub fn rays(&self) -> CameraRays {
        let forward = (self.to - self.from).normalize();
        let right = forward.cross(self.up).normalize();
        let up = right.cross(forward);
        let tan_half = (self.vfov.to_radians() * 0.5).tan();
        let aspect = self.width as f64 / self.height as f64;
        CameraRays { origin: self.from, forward, right: right * tan_half * aspect, up: up * tan_half, camera: *self }
    }
}

/// Generates the ray through each pixel centre.
#[derive(Clone, Copy, Debug)]
pub struct CameraRays {
    origin: DVec3,
    forward: DVec3,
    right: DVec3,
    up: DVec3,
    camera: Camera,
}

impl CameraRays {
    /// The ray through the centre of pixel `(x, y)` (y = 0 the top row). Every
    /// estimator uses the same one ray per pixel, so that two renders compare the
    /// lighting of exactly the same surface points.
    #[inline]
    pub fn ray(&self, x: usize, y: usize) -> Ray {
        let sx = 2.0 * (x as f64 + 0.5) / self.camera.width as f64 - 1.0;
        let sy = 1.0 - 2.0 * (y as f64 + 0.5) / self.camera.height as f64;
        Ray { o: self.origin, d: (self.forward + sx * self.right + sy * self.up).normalize() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_ray_looks_at_target_and_right_is_plus_x() {
        let cam =
            Camera { from: DVec3::new(0.0, 0.0, 5.0), to: DVec3::ZERO, up: DVec3::Y, vfov: 90.0, width: 3, height: 3 };
        let rays = cam.rays();
        assert!((rays.ray(1, 1).d - DVec3::NEG_Z).length() < 1e-12);
        assert!(rays.ray(2, 1).d.x > 0.0 && rays.ray(1, 0).d.y > 0.0);
    }
}
