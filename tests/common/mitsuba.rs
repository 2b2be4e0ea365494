//! Mitsuba 3 scenes of probecut's render scenes, for the client tests
//! (tests/clients.rs) and the per-sample benchmark against Mitsuba's LLVM backend
//! (benches/vs_mitsuba.rs), which include this file by path; and the libLLVM
//! that Mitsuba's LLVM backend runs on here.
#![allow(dead_code)]

use glam::DVec3;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Mitsuba's documented convention (CONVENTIONS section 4), from a probe direction
/// `d` towards the light: `envmap` axes.
pub fn mitsuba_axes(d: DVec3) -> DVec3 {
    DVec3::new(-d.x, d.y, -d.z)
}

/// A Mitsuba 3 scene of a probecut scene (spheres, planes, diffuse materials),
/// including the written lights. Probecut's scenes are in the probe frame and the
/// lights in Mitsuba's (`envmap`) axes, so every point and vector of the scene goes
/// through the same map (a rotation: the picture is the same). The camera takes
/// one sample at each pixel centre through a box filter, as probecut's renderer does.
pub fn mitsuba_scene(scene: &probecut::render::Scene, lights: &Path) -> String {
    use probecut::render::bsdf::Material;
    use probecut::render::geometry::Shape;
    let v = |p: DVec3| format!("x=\"{}\" y=\"{}\" z=\"{}\"", p.x, p.y, p.z);
    let mut cam = scene.camera;
    (cam.from, cam.to, cam.up) = (mitsuba_axes(cam.from), mitsuba_axes(cam.to), mitsuba_axes(cam.up));
    let mut xml = format!(
        r#"<scene version="3.0.0">
    <integrator type="direct"/>
    <sensor type="perspective">
        <float name="fov" value="{}"/>
        <string name="fov_axis" value="y"/>
        <float name="far_clip" value="1e6"/>
        <transform name="to_world"><lookat origin="{}, {}, {}" target="{}, {}, {}" up="{}, {}, {}"/></transform>
        <sampler type="stratified"><integer name="sample_count" value="1"/><boolean name="jitter" value="false"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="{}"/><integer name="height" value="{}"/>
            <string name="pixel_format" value="rgb"/><rfilter type="box"/>
        </film>
    </sensor>
    <include filename="{}"/>
"#,
        cam.vfov,
        cam.from.x,
        cam.from.y,
        cam.from.z,
        cam.to.x,
        cam.to.y,
        cam.to.z,
        cam.up.x,
        cam.up.y,
        cam.up.z,
        cam.width,
        cam.height,
        lights.display()
    );
    for o in &scene.objects {
        let Material::Diffuse { albedo } = o.material else { panic!("only diffuse materials are written") };
        let bsdf = format!(
            r#"<bsdf type="diffuse"><rgb name="reflectance" value="{}, {}, {}"/></bsdf>"#,
            albedo[0], albedo[1], albedo[2]
        );
        match o.shape {
            Shape::Sphere { center, radius } => {
                let center = mitsuba_axes(center);
                xml.push_str(&format!(
                    "    <shape type=\"sphere\"><point name=\"center\" {}/><float name=\"radius\" value=\"{radius}\"/>{bsdf}</shape>\n",
                    v(center)
                ));
            }
            Shape::Plane { point, normal, radius } => {
                let (point, normal) = (mitsuba_axes(point), mitsuba_axes(normal));
                // A rectangle (local [-1, 1]^2, normal +Z) scaled out towards the horizon.
                let size = radius.unwrap_or(1e4);
                let t = point + normal;
                let up = if normal.y.abs() < 0.9 { DVec3::Y } else { DVec3::Z };
                xml.push_str(&format!(
                    "    <shape type=\"rectangle\"><transform name=\"to_world\"><scale value=\"{size}\"/><lookat origin=\"{}, {}, {}\" target=\"{}, {}, {}\" up=\"{}, {}, {}\"/></transform>{bsdf}</shape>\n",
                    point.x, point.y, point.z, t.x, t.y, t.z, up.x, up.y, up.z
                ));
            }
        }
    }
    xml.push_str("</scene>\n");
    xml
}

/// `mitsuba_scene` with sampled lighting for a reference: the `direct` integrator
/// taking `$shading` emitter and BSDF samples (a parameter of the file), emitters
/// hidden from camera rays (the check measures lit geometry), and independent pixel
/// samples over each pixel (box filter), since Mitsuba's samplers cannot keep the
/// pixel centre fixed while the light samples vary.
pub fn mitsuba_sampled_scene(scene: &probecut::render::Scene, include: &Path) -> String {
    let xml = mitsuba_scene(scene, include);
    let sampled = xml
        .replace(
            r#"<integrator type="direct"/>"#,
            r#"<default name="shading" value="1"/>
    <integrator type="direct"><integer name="shading_samples" value="$shading"/><boolean name="hide_emitters" value="true"/></integrator>"#,
        )
        .replace(
            r#"<sampler type="stratified"><integer name="sample_count" value="1"/><boolean name="jitter" value="false"/></sampler>"#,
            r#"<sampler type="independent"/>"#,
        );
    assert!(sampled.contains("shading_samples") && sampled.contains("independent"), "{sampled}");
    sampled
}

/// A libLLVM for Dr.Jit: `DRJIT_LIBLLVM_PATH` (which must exist), else the Rust
/// toolchain's own (`$(rustc --print sysroot)/lib/libLLVM*`, the large file, not the
/// linker script beside it); the machine's LLVM 14 and 15 cannot select the
/// `fmaximum` Mitsuba 3.9 emits. `Err` says why there is none.
pub fn libllvm() -> Result<PathBuf, String> {
    if let Some(p) = std::env::var_os("DRJIT_LIBLLVM_PATH") {
        let p = PathBuf::from(p);
        return if p.is_file() { Ok(p) } else { Err(format!("DRJIT_LIBLLVM_PATH {} is not a file", p.display())) };
    }
    let out = Command::new("rustc").args(["--print", "sysroot"]).output().map_err(|e| format!("rustc: {e}"))?;
    if !out.status.success() {
        return Err(format!("rustc --print sysroot failed: {}", String::from_utf8_lossy(&out.stderr).trim()));
    }
    let lib = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim()).join("lib");
    let entries = std::fs::read_dir(&lib).map_err(|e| format!("{}: {e}", lib.display()))?;
    entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| {
            p.file_name().is_some_and(|n| n.to_string_lossy().starts_with("libLLVM"))
                && p.metadata().is_ok_and(|m| m.len() > 1 << 20)
        })
        .ok_or_else(|| format!("no libLLVM* in {}: set DRJIT_LIBLLVM_PATH", lib.display()))
}

/// `mitsuba_sampled_scene`'s XML with Mitsuba's sampler `sampler` (`ldsampler`,
/// `multijitter`, ...) in place of its independent one.
pub fn with_sampler(xml: &str, sampler: &str) -> String {
    let independent = r#"<sampler type="independent"/>"#;
    assert!(xml.contains(independent), "{xml}");
    xml.replace(independent, &format!(r#"<sampler type="{sampler}"/>"#))
}
