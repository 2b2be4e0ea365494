//! Rays and the two shapes the renderer knows: spheres and planes (optionally
//! clipped to a disk). All in the probe frame (`CONVENTIONS.md` section 1).

use glam::DVec3;

#[derive(Clone, Copy, Debug)]
pub struct Ray {
    pub o: DVec3,
    /// Unit direction.
    pub d: DVec3,
}

impl Ray {
    #[inline]
    pub fn at(&self, t: f64) -> DVec3 {
        self.o + t * self.d
    }
}

/// A shape's surface.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Shape {
    Sphere {
        center: DVec3,
        radius: f64,
    },
    /// The plane through `point` with unit normal `normal`; only its front side
    /// (where `normal` points) is lit. `radius`, if given, clips it to a disk.
    Plane {
        point: DVec3,
        normal: DVec3,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        radius: Option<f64>,
    },
}

impl Shape {
    /// Smallest `t` in `(t_min, t_max)` where the ray meets the surface.
    #[inline]
    pub fn intersect(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<f64> {
        match *self {
            Shape::Sphere { center, radius } => {
                // Ray Tracing Gems ch. 7 (Haines et al. 2019): the discriminant from the
                // distance of the ray's closest point to the centre, which keeps its
                // precision for far-away or tangent rays (pbrt-v4 does the same).
                let oc = ray.o - center;
                let b = oc.dot(ray.d);
                let h = oc - b * ray.d;
                let disc = radius * radius - h.length_squared();
                if disc < 0.0 {
                    return None;
                }
                let c = oc.length_squared() - radius * radius;
                // Stable roots: q = -(b + sign(b) sqrt(disc)), t0 = c / q, t1 = q.
                let q = -(b + b.signum() * disc.sqrt());
                let (mut t0, mut t1) = (c / q, q);
                if t0 > t1 {
                    std::mem::swap(&mut t0, &mut t1);
                }
                if t0 > t_min && t0 < t_max {
                    Some(t0)
                } else if t1 > t_min && t1 < t_max {
                    Some(t1)
                } else {
                    None
                }
            }
            Shape::Plane { point, normal, radius } => {
                let denom = normal.dot(ray.d);
                if denom == 0.0 {
                    return None;
                }
                let t = (point - ray.o).dot(normal) / denom;
                if !(t > t_min && t < t_max) {
                    return None;
                }
                if let Some(r) = radius
                    && (ray.at(t) - point).length_squared() > r * r
                {
                    return None;
                }
                Some(t)
            }
        }
    }

    /// Outward unit normal at surface point `p`.
    #[inline]
    pub fn normal_at(&self, p: DVec3) -> DVec3 {
        match *self {
            Shape::Sphere { center, .. } => (p - center).normalize(),
            Shape::Plane { normal, .. } => normal,
        }
    }
}

/// An orthonormal frame around a unit normal `n` (Duff et al. 2017, "Building an
/// Orthonormal Basis, Revisited"; pbrt-v4 `CoordinateSystem`): local `z` is `n`.
#[derive(Clone, Copy, Debug)]
pub struct ShadingFrame {
    pub x: DVec3,
    pub y: DVec3,
    pub z: DVec3,
}

impl ShadingFrame {
    pub fn from_z(n: DVec3) -> Self {
        let sign = 1f64.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let x = DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let y = DVec3::new(b, sign + n.y * n.y * a, -n.y);
        ShadingFrame { x, y, z: n }
    }

    #[inline]
    pub fn to_local(&self, v: DVec3) -> DVec3 {
        DVec3::new(v.dot(self.x), v.dot(self.y), v.dot(self.z))
    }

    #[inline]
    pub fn from_local(&self, v: DVec3) -> DVec3 {
        v.x * self.x + v.y * self.y + v.z * self.z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_hits_front_then_back() {
        let s = Shape::Sphere { center: DVec3::new(0.0, 0.0, -5.0), radius: 1.0 };
        let ray = Ray { o: DVec3::ZERO, d: DVec3::NEG_Z };
        assert!((s.intersect(&ray, 1e-9, f64::INFINITY).unwrap() - 4.0).abs() < 1e-12);
        assert!((s.intersect(&ray, 4.5, f64::INFINITY).unwrap() - 6.0).abs() < 1e-12);
        assert!(s.intersect(&ray, 1e-9, 3.0).is_none());
        let miss = Ray { o: DVec3::new(0.0, 1.0001, 0.0), d: DVec3::NEG_Z };
        assert!(s.intersect(&miss, 1e-9, f64::INFINITY).is_none());
    }

    #[test]
    fn plane_and_disk() {
        let p = Shape::Plane { point: DVec3::ZERO, normal: DVec3::Y, radius: Some(2.0) };
        let down = Ray { o: DVec3::new(1.0, 3.0, 0.0), d: DVec3::NEG_Y };
        assert!((p.intersect(&down, 1e-9, f64::INFINITY).unwrap() - 3.0).abs() < 1e-12);
        let outside = Ray { o: DVec3::new(3.0, 3.0, 0.0), d: DVec3::NEG_Y };
        assert!(p.intersect(&outside, 1e-9, f64::INFINITY).is_none());
        let up = Ray { o: DVec3::new(1.0, 3.0, 0.0), d: DVec3::Y };
        assert!(p.intersect(&up, 1e-9, f64::INFINITY).is_none());
    }

    #[test]
    fn shading_frame_is_orthonormal() {
        for n in [DVec3::Z, DVec3::NEG_Z, DVec3::Y, DVec3::new(0.3, -0.5, 0.8).normalize()] {
            let f = ShadingFrame::from_z(n);
            assert!(f.x.dot(f.y).abs() < 1e-12 && f.x.dot(n).abs() < 1e-12 && f.y.dot(n).abs() < 1e-12);
            assert!((f.x.cross(f.y) - n).length() < 1e-12);
            let v = DVec3::new(0.2, 0.7, -0.1);
            assert!((f.from_local(f.to_local(v)) - v).length() < 1e-12);
        }
    }
}
