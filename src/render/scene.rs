//! Scenes: a camera and a list of objects (shape + material), in the probe frame
//! (+Y up, `CONVENTIONS.md` section 1), so the probe lights them with no transform.
//! Read from JSON (`docs/scenes.md`) or taken from a built-in preset.

use super::Invalid;
use super::bsdf::{FresnelKind, Material};
use super::camera::Camera;
use super::geometry::{Ray, Shape};
use glam::DVec3;
use std::path::Path;

/// Why a scene could not be had.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("cannot read scene {path}: {error}")]
    Read { path: String, error: std::io::Error },
    #[error("scene {path}: {message}")]
    Invalid { path: String, message: String },
    #[error("no scene file {spec} and no preset of that name (presets: {presets})")]
    Unknown { spec: String, presets: String },
}

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Object {
    pub shape: Shape,
    pub material: Material,
}

#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub camera: Camera,
    pub objects: Vec<Object>,
}

/// A surface point a ray found.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub p: DVec3,
    /// Unit normal on the side the ray came from.
    pub n: DVec3,
    pub object: usize,
}

/// Names of the built-in scenes, in the order `--help` lists them.
pub const PRESETS: &[&str] = &["sphere", "sphere-on-plane", "three-spheres"];

const GREY: Material = Material::Diffuse { albedo: [0.8, 0.8, 0.8] };
const GROUND: Material = Material::Diffuse { albedo: [0.5, 0.5, 0.5] };

impl Scene {
    /// A built-in scene by name (see [`PRESETS`]).
    pub fn preset(name: &str) -> Option<Scene> {
        let ground =
            Object { shape: Shape::Plane { point: DVec3::ZERO, normal: DVec3::Y, radius: None }, material: GROUND };
        let sphere_at = |x: f64, material| Object {
            shape: Shape::Sphere { center: DVec3::new(x, 1.0, 0.0), radius: 1.0 },
            material,
        };
        // The cameras look down -Z, the probe's forward direction: the background is
        // the centre of a lat-long probe, as in the image itself.
        let camera =
            |from: DVec3, to: DVec3, vfov, width, height| Camera { from, to, up: DVec3::Y, vfov, width, height };
        Some(match name {
            "sphere" => Scene {
                camera: camera(DVec3::new(0.0, 0.0, 4.5), DVec3::ZERO, 30.0, 160, 120),
                objects: vec![Object { shape: Shape::Sphere { center: DVec3::ZERO, radius: 1.0 }, material: GREY }],
            },
            "sphere-on-plane" => Scene {
                camera: camera(DVec3::new(0.0, 1.8, 6.0), DVec3::new(0.0, 0.9, 0.0), 36.0, 160, 120),
                objects: vec![sphere_at(0.0, GREY), ground],
            },
            "three-spheres" => Scene {
                camera: camera(DVec3::new(0.0, 2.6, 8.5), DVec3::new(0.0, 0.8, 0.0), 34.0, 256, 144),
                objects: vec![
                    sphere_at(-2.3, Material::Diffuse { albedo: [0.75, 0.25, 0.2] }),
                    // A gold-like conductor (F0 of gold, Schlick), fairly sharp: where a
                    // few point lights show as a few highlights instead of a reflection.
                    sphere_at(
                        0.0,
                        Material::Glossy { alpha: 0.08, f0: [1.0, 0.78, 0.34], fresnel: FresnelKind::Schlick },
                    ),
                    sphere_at(2.3, GREY),
                    ground,
                ],
            },
            _ => return None,
        })
    }

    /// Read and validate a JSON scene file.
    pub fn from_json_file(path: &Path) -> Result<Scene, SceneError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|error| SceneError::Read { path: shown.clone(), error })?;
        Scene::from_json(&text).map_err(|Invalid(message)| SceneError::Invalid { path: shown, message })
    }

    pub fn from_json(text: &str) -> Result<Scene, Invalid> {
        let mut scene: Scene = serde_json::from_str(text).map_err(|e| Invalid(e.to_string()))?;
        scene.normalize()?;
        Ok(scene)
    }

    /// A preset name or a path to a JSON file.
    /// [`Scene::from_name_or_file`], with a short name for file names: the preset's
    /// name, or the file's stem.
    pub fn from_name_or_file_named(spec: &str) -> Result<(Scene, String), SceneError> {
        let scene = Scene::from_name_or_file(spec)?;
        let name = if Scene::preset(spec).is_some() {
            spec.to_string()
        } else {
            Path::new(spec).file_stem().map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned())
        };
        Ok((scene, name))
    }

    pub fn from_name_or_file(spec: &str) -> Result<Scene, SceneError> {
        match Scene::preset(spec) {
            Some(s) => Ok(s),
            None if Path::new(spec).exists() => Scene::from_json_file(Path::new(spec)),
            None => Err(SceneError::Unknown { spec: spec.to_string(), presets: PRESETS.join(", ") }),
        }
    }

    /// The normal of the scene's ground: its one unbounded plane, if it has exactly
    /// one. Light from behind that plane never reaches anything in front of it, so
    /// `--hemisphere scene:...` partitions only the directions above it.
    pub fn ground_normal(&self) -> Option<DVec3> {
        let mut planes = self.objects.iter().filter_map(|o| match o.shape {
            Shape::Plane { normal, radius: None, .. } => Some(normal.normalize()),
            _ => None,
        });
        match (planes.next(), planes.next()) {
            (Some(n), None) => Some(n),
            _ => None,
        }
    }

    /// Check every field and make plane normals unit length.
    pub fn normalize(&mut self) -> Result<(), Invalid> {
        self.camera.validate()?;
        for (i, o) in self.objects.iter_mut().enumerate() {
            let err = |m: String| Invalid(format!("object {i}: {m}"));
            o.material.validate().map_err(|Invalid(m)| err(m))?;
            match &mut o.shape {
                Shape::Sphere { center, radius } => {
                    if !(center.is_finite() && *radius > 0.0 && radius.is_finite()) {
                        return Err(err(format!("sphere needs a finite center and a radius > 0 (got {radius})")));
                    }
                }
                Shape::Plane { point, normal, radius } => {
                    if !point.is_finite() || !normal.is_finite() || normal.length() == 0.0 {
                        return Err(err("plane needs a finite point and a non-zero normal".into()));
                    }
                    *normal = normal.normalize();
                    if let Some(r) = radius
                        && (r.is_nan() || *r <= 0.0)
                    {
                        return Err(err(format!("plane radius {r} is not > 0")));
                    }
                }
            }
        }
        Ok(())
    }

    /// The nearest surface along `ray`.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        let mut best = f64::INFINITY;
        let mut found = None;
        for (i, o) in self.objects.iter().enumerate() {
            if let Some(t) = o.shape.intersect(ray, 0.0, best) {
                best = t;
                found = Some(i);
            }
        }
        let object = found?;
        let p = ray.at(best);
        let mut n = self.objects[object].shape.normal_at(p);
        // Seen from behind (inside a sphere, under a plane): shade the side we see.
        if n.dot(ray.d) > 0.0 {
            n = -n;
        }
        Some(Hit { p, n, object })
    }

    /// Whether anything blocks the ray from `origin` (already offset off its surface)
    /// towards direction `d` (a shadow ray towards a light at infinity).
    #[inline(always)]
    pub fn occluded(&self, origin: DVec3, d: DVec3) -> bool {
        let ray = Ray { o: origin, d };
        // Forced inline, as a loop: with one sequence a pixel the probe estimator's
        // sample loop stopped inlining it (7% of a reference render in a call of its own).
        for o in &self.objects {
            if o.shape.intersect(&ray, 0.0, f64::INFINITY).is_some() {
                return true;
            }
        }
        false
    }

    /// Where a shadow or BSDF ray from hit `h` starts: off the surface along the
    /// normal by an amount relative to the coordinates' size, so that the surface
    /// itself is never hit again (pbrt-v4 section 6.8.6 does this with error bounds).
    #[inline]
    pub fn spawn_origin(h: &Hit) -> DVec3 {
        h.p + h.n * (1e-6 * (1.0 + h.p.abs().max_element()))
    }

    /// JSON text of the scene (part of the reference cache key).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a scene always serialises")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_round_trip_through_json() {
        for name in PRESETS {
            let s = Scene::preset(name).unwrap();
            let back = Scene::from_json(&s.to_json()).unwrap();
            assert_eq!(s, back, "{name}");
        }
    }

    #[test]
    fn bad_scenes_are_refused_with_a_message() {
        let base = Scene::preset("sphere").unwrap().to_json();
        let bad_radius = base.replace("\"radius\": 1.0", "\"radius\": -1.0");
        assert!(Scene::from_json(&bad_radius).unwrap_err().to_string().contains("radius"));
        let typo = base.replace("\"albedo\"", "\"albdo\"");
        assert!(Scene::from_json(&typo).is_err());
        let huge = base.replace("\"width\": 160", "\"width\": 1000000");
        assert!(Scene::from_json(&huge).unwrap_err().to_string().contains("image size"));
    }
}
