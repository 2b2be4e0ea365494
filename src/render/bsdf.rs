//! Materials: a Lambertian diffuse BxDF and a GGX (Trowbridge-Reitz) microfacet
//! conductor, after pbrt-v4 ("Physically Based Rendering", 4th ed., sections 9.2
//! `DiffuseBxDF`, 9.6 `TrowbridgeReitzDistribution`, 9.6.3 `ConductorBxDF`).
//!
//! Directions in the local shading frame have the surface normal along +z; `wo`
//! points towards the viewer, `wi` towards the light, both unit and away from the
//! surface. Only reflection exists here: below the horizon every BSDF is 0.

use super::sampling::{sample_cosine_hemisphere, sample_uniform_disk_polar};
use glam::DVec3;
use std::f64::consts::{FRAC_1_PI, PI};

pub use crate::color::Rgb;
use crate::color::scale;

/// A material as the scene file names it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Material {
    /// Lambertian reflection with albedo `albedo` (each channel in [0, 1]).
    Diffuse { albedo: Rgb },
    /// GGX microfacet conductor: `alpha` is the Trowbridge-Reitz width (not a
    /// perceptual roughness), `f0` the reflectance at normal incidence.
    Glossy {
        alpha: f64,
        f0: Rgb,
        #[serde(default)]
        fresnel: FresnelKind,
    },
}

/// How reflectance varies with the angle to the microfacet normal.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FresnelKind {
    /// Schlick's approximation `F0 + (1 - F0)(1 - cos)^5` (Schlick 1994).
    #[default]
    Schlick,
    /// `F = F0` at every angle.
    Constant,
}

impl Material {
    pub fn validate(&self) -> Result<(), super::Invalid> {
        let unit = |c: &Rgb| c.iter().all(|v| (0.0..=1.0).contains(v));
        match self {
            Material::Diffuse { albedo } if !unit(albedo) => {
                Err(super::Invalid(format!("diffuse albedo {albedo:?} is not in [0, 1]")))
            }
            Material::Glossy { f0, .. } if !unit(f0) => {
                Err(super::Invalid(format!("glossy f0 {f0:?} is not in [0, 1]")))
            }
            Material::Glossy { alpha, .. } if !(1e-3..=1.0).contains(alpha) => {
                Err(super::Invalid(format!("glossy alpha {alpha} is not in [0.001, 1]")))
            }
            _ => Ok(()),
        }
    }
}

/// A BSDF sample: value, direction (local) and density over solid angle.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    pub f: Rgb,
    pub wi: DVec3,
    pub pdf: f64,
}

impl Material {
    /// Whether `f` is the same for every pair of directions above the horizon (no
    /// local frame needed).
    #[inline]
    pub fn is_diffuse(&self) -> bool {
        matches!(self, Material::Diffuse { .. })
    }

    /// `f(wo, wi)`, local directions.
    #[inline]
    pub fn f(&self, wo: DVec3, wi: DVec3) -> Rgb {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return [0.0; 3];
        }
        match *self {
            Material::Diffuse { albedo } => scale(albedo, FRAC_1_PI),
            Material::Glossy { alpha, f0, fresnel } => {
                let wm = wi + wo;
                if wm.length_squared() == 0.0 {
                    return [0.0; 3];
                }
                let wm = wm.normalize();
                let distrib = TrowbridgeReitz { alpha };
                let k = distrib.d(wm) * distrib.g(wo, wi) / (4.0 * wi.z * wo.z);
                scale(fresnel_eval(fresnel, f0, wo.dot(wm).abs()), k)
            }
        }
    }

    /// Sample `wi` given `wo` (pbrt-v4 `Sample_f`): cosine-weighted for diffuse,
    /// visible normals for GGX.
    #[inline]
    pub fn sample_f(&self, wo: DVec3, u: [f64; 2]) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        match *self {
            Material::Diffuse { albedo } => {
                let wi = sample_cosine_hemisphere(u);
                let pdf = wi.z * FRAC_1_PI;
                (pdf > 0.0).then_some(BsdfSample { f: scale(albedo, FRAC_1_PI), wi, pdf })
            }
            Material::Glossy { alpha, .. } => {
                let distrib = TrowbridgeReitz { alpha };
                let wm = distrib.sample_wm(wo, u);
                let wi = reflect(wo, wm);
                if wi.z <= 0.0 {
                    return None;
                }
                let pdf = distrib.pdf(wo, wm) / (4.0 * wo.dot(wm).abs());
                (pdf > 0.0).then(|| BsdfSample { f: self.f(wo, wi), wi, pdf })
            }
        }
    }

    /// Density over solid angle with which [`Material::sample_f`] picks `wi` (pbrt-v4 `PDF`).
    #[inline]
    pub fn pdf(&self, wo: DVec3, wi: DVec3) -> f64 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        match *self {
            Material::Diffuse { .. } => wi.z * FRAC_1_PI,
            Material::Glossy { alpha, .. } => {
                let wm = wo + wi;
                if wm.length_squared() == 0.0 {
                    return 0.0;
                }
                let wm = wm.normalize();
                TrowbridgeReitz { alpha }.pdf(wo, wm) / (4.0 * wo.dot(wm).abs())
            }
        }
    }
}

fn fresnel_eval(kind: FresnelKind, f0: Rgb, cos: f64) -> Rgb {
    match kind {
        FresnelKind::Constant => f0,
        FresnelKind::Schlick => {
            let m = (1.0 - cos).clamp(0.0, 1.0).powi(5);
            [f0[0] + (1.0 - f0[0]) * m, f0[1] + (1.0 - f0[1]) * m, f0[2] + (1.0 - f0[2]) * m]
        }
    }
}

/// Mirror `wo` about `n` (pbrt-v4 `Reflect`).
#[inline]
pub fn reflect(wo: DVec3, n: DVec3) -> DVec3 {
    -wo + 2.0 * wo.dot(n) * n
}

/// Isotropic Trowbridge-Reitz (GGX) microfacet distribution with Smith's
/// height-correlated masking-shadowing (pbrt-v4 section 9.6).
#[derive(Clone, Copy, Debug)]
pub struct TrowbridgeReitz {
    pub alpha: f64,
}

impl TrowbridgeReitz {
    /// `D(wm) = 1 / (pi a^2 cos^4 theta (1 + tan^2 theta / a^2)^2)` (pbrt-v4 eq. 9.16).
    #[inline]
    pub fn d(&self, wm: DVec3) -> f64 {
        let cos2 = wm.z * wm.z;
        let cos4 = cos2 * cos2;
        if cos4 < 1e-16 {
            return 0.0;
        }
        let tan2 = (1.0 - cos2).max(0.0) / cos2;
        let a2 = self.alpha * self.alpha;
        let e = tan2 / a2;
        1.0 / (PI * a2 * cos4 * (1.0 + e) * (1.0 + e))
    }

    /// `Lambda(w) = (sqrt(1 + a^2 tan^2 theta) - 1) / 2` (pbrt-v4 eq. 9.20).
    #[inline]
    pub fn lambda(&self, w: DVec3) -> f64 {
        let cos2 = w.z * w.z;
        if cos2 == 0.0 {
            return f64::INFINITY;
        }
        let tan2 = (1.0 - cos2).max(0.0) / cos2;
        ((1.0 + self.alpha * self.alpha * tan2).sqrt() - 1.0) * 0.5
    }

    #[inline]
    pub fn g1(&self, w: DVec3) -> f64 {
        1.0 / (1.0 + self.lambda(w))
    }

    /// Height-correlated masking-shadowing `G = 1 / (1 + Lambda(wo) + Lambda(wi))` (pbrt-v4 eq. 9.22).
    #[inline]
    pub fn g(&self, wo: DVec3, wi: DVec3) -> f64 {
        1.0 / (1.0 + self.lambda(wo) + self.lambda(wi))
    }

    /// Density of visible normals `D_w(wm) = G1(w) / cos theta_w * D(wm) * |w . wm|`
    /// (pbrt-v4 eq. 9.23), what [`TrowbridgeReitz::sample_wm`] draws from.
    #[inline]
    pub fn pdf(&self, w: DVec3, wm: DVec3) -> f64 {
        self.g1(w) / w.z.abs() * self.d(wm) * w.dot(wm).abs()
    }

    /// Sample a visible normal for `w` (Heitz 2018, "Sampling the GGX Distribution of
    /// Visible Normals"; pbrt-v4 `TrowbridgeReitzDistribution::Sample_wm`).
    #[inline]
    pub fn sample_wm(&self, w: DVec3, u: [f64; 2]) -> DVec3 {
        // Stretch to the hemispherical configuration.
        let mut wh = DVec3::new(self.alpha * w.x, self.alpha * w.y, w.z).normalize();
        if wh.z < 0.0 {
            wh = -wh;
        }
        let t1 = if wh.z < 0.99999 { DVec3::Z.cross(wh).normalize() } else { DVec3::X };
        let t2 = wh.cross(t1);
        let (px, py) = sample_uniform_disk_polar(u);
        // Warp the disk so that it covers the projected visible hemisphere.
        let h = (1.0 - px * px).max(0.0).sqrt();
        let s = (1.0 + wh.z) * 0.5;
        let py = (1.0 - s) * h + s * py;
        let pz = (1.0 - px * px - py * py).max(0.0).sqrt();
        let nh = px * t1 + py * t2 + pz * wh;
        DVec3::new(self.alpha * nh.x, self.alpha * nh.y, nh.z.max(1e-6)).normalize()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::sampling::Pcg32;

    fn spherical(theta: f64, phi: f64) -> DVec3 {
        DVec3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos())
    }

    /// Midpoint quadrature of `f` over the upper hemisphere (`nt` polar by `np` azimuthal cells).
    fn hemisphere_integral(nt: usize, np: usize, f: impl Fn(DVec3) -> f64) -> f64 {
        let (dt, dp) = (PI / 2.0 / nt as f64, 2.0 * PI / np as f64);
        let mut sum = 0.0;
        for i in 0..nt {
            let t = (i as f64 + 0.5) * dt;
            for j in 0..np {
                sum += f(spherical(t, (j as f64 + 0.5) * dp)) * t.sin() * dt * dp;
            }
        }
        sum
    }

    #[test]
    fn ggx_d_integrates_to_one_over_projected_area() {
        // int D(wm) cos(theta_m) dwm = 1 (pbrt-v4 eq. 9.13), by midpoint quadrature.
        for alpha in [0.05, 0.3, 1.0] {
            let d = TrowbridgeReitz { alpha };
            let sum = hemisphere_integral(4000, 8, |w| d.d(w) * w.z);
            assert!((sum - 1.0).abs() < 2e-3, "alpha {alpha}: {sum}");
        }
    }

    #[test]
    fn sample_weights_never_exceed_one_and_pdfs_agree() {
        // With visible-normal sampling f cos / pdf = F G / G1(wo) <= F <= 1: a GGX
        // surface never reflects more than it receives, sample by sample.
        let mut rng = Pcg32::new(7, 0);
        for alpha in [0.01, 0.1, 0.5, 1.0] {
            let m = Material::Glossy { alpha, f0: [1.0; 3], fresnel: FresnelKind::Constant };
            for k in 0..20 {
                let wo = spherical((k as f64 + 0.5) / 20.0 * PI / 2.0, 0.3);
                let mut albedo = 0.0;
                let n = 4000;
                for _ in 0..n {
                    let Some(s) = m.sample_f(wo, rng.uniform2()) else { continue };
                    let w = s.f[0] * s.wi.z / s.pdf;
                    assert!(w <= 1.0 + 1e-9, "alpha {alpha}: weight {w}");
                    let pdf = m.pdf(wo, s.wi);
                    assert!((pdf - s.pdf).abs() <= 1e-6 * s.pdf, "pdf {pdf} vs {}", s.pdf);
                    albedo += w;
                }
                albedo /= n as f64;
                assert!(albedo <= 1.0 && albedo > 0.3, "alpha {alpha} wo {wo}: albedo {albedo}");
            }
        }
    }

    #[test]
    fn glossy_pdf_integrates_to_the_share_of_samples_above_the_horizon() {
        // The density over the upper hemisphere integrates to 1 minus the share of
        // visible normals that reflect wo below the horizon (sample_f returns None).
        let m = Material::Glossy { alpha: 0.4, f0: [0.9; 3], fresnel: FresnelKind::Schlick };
        let wo = spherical(0.8, 0.0);
        let integral = hemisphere_integral(400, 400, |w| m.pdf(wo, w));
        let mut rng = Pcg32::new(9, 9);
        let n = 100_000;
        let above = (0..n).filter(|_| m.sample_f(wo, rng.uniform2()).is_some()).count() as f64 / n as f64;
        assert!((integral - above).abs() < 0.01, "integral {integral} vs share above {above}");
    }

    #[test]
    fn diffuse_is_albedo_over_pi() {
        let m = Material::Diffuse { albedo: [0.5, 0.25, 1.0] };
        let f = m.f(DVec3::Z, spherical(0.3, 1.0));
        assert!((f[0] - 0.5 / PI).abs() < 1e-15 && (f[2] - 1.0 / PI).abs() < 1e-15);
        assert_eq!(m.f(DVec3::Z, -DVec3::Z), [0.0; 3]);
    }
}
