//! Blender: a Python script of sun lamps in one collection (CONVENTIONS section 8).
//! Blender's world is `(-d.z, -d.x, d.y)` of a probe direction `d` (+Z up); a sun
//! shines along its local -Z, so `Vector(w).to_track_quat('Z', 'Y')` with `w` the
//! world direction towards the light turns it the right way. A sun's `energy` is
//! irradiance in W/m^2, applied per channel through `color`: the script writes
//! `energy` = the luminance `Y(E)` and `color` = `E / Y(E)` (luminance 1), so that
//! `energy * color` = E. Running the script again replaces the rig (idempotent).
//! A world of a residual sky would be set by the same script, with the Environment
//! Texture's mapping rotated into these axes.

use super::{Document, Emitter, format_exact, header, quoted};
use crate::color::{Rgb, luminance};
use crate::frame::Frame;
use crate::output::Format;
use std::io::{self, Write};

/// The Blender script emitter.
#[derive(Clone, Copy, Debug, Default)]
pub struct Blender;

/// The collection that holds the rig: the script replaces whatever it holds.
pub const COLLECTION: &str = "probecut lights";

/// `E` as a sun's `energy` (W/m^2, the luminance `Y(E)`) and `color` (`E / Y(E)`).
/// Black is energy 0 and white.
pub fn strength_and_colour(e: Rgb) -> (f64, Rgb) {
    let y = luminance(e);
    if y > 0.0 { (y, e.map(|c| c / y)) } else { (0.0, [1.0; 3]) }
}

impl Emitter for Blender {
    fn frame(&self, _: &Document) -> Frame {
        Frame::Blender
    }

    fn units(&self) -> &'static str {
        "energy = Y(E), the luminance of the irradiance at normal incidence, in W/m^2 (the probe's units); \
         color = E / Y(E), so energy * color = E per channel"
    }
}

impl Format<Document<'_>> for Blender {
    fn name(&self) -> &'static str {
        "blender"
    }

    /// `.py` alone would clash with the Mitsuba dictionary's default name.
    fn extension(&self) -> &'static str {
        "blender.py"
    }

    fn write(&self, doc: &Document, out: &mut dyn Write) -> io::Result<()> {
        super::refuse_beyond_f32(doc, 1.0, "Blender")?;
        for line in header::lines(doc, self, "sun lamps for Blender") {
            writeln!(out, "# {line}")?;
        }
        writeln!(out, "# use: blender --background scene.blend --python this.py, or import it and call build()")?;
        writeln!(
            out,
            "\"\"\"probecut's lights as Blender sun lamps, in one collection; build() (re)makes the rig.\"\"\"\n"
        )?;
        writeln!(out, "import bpy")?;
        writeln!(out, "from mathutils import Vector\n")?;
        writeln!(out, "COLLECTION = {}", quoted(COLLECTION))?;
        writeln!(out, "# (name, world direction towards the light, energy in W/m^2, color, angle in radians)")?;
        writeln!(out, "LIGHTS = [")?;
        for (i, l) in doc.conversion.lights.iter().enumerate() {
            let w = self.frame(doc).from_probe(l.direction).to_array();
            let (energy, colour) = strength_and_colour(l.rgb);
            // A sun's angle is its full angular diameter: a compact source's (`--sun`), else 0.
            writeln!(
                out,
                "    (\"probecut sun {i}\", ({}), {}, ({}), {}),",
                w.map(format_exact).join(", "),
                format_exact(energy),
                colour.map(format_exact).join(", "),
                format_exact(l.angular_diameter)
            )?;
        }
        writeln!(out, "]\n")?;
        out.write_all(BUILD.as_bytes())
    }
}

/// The part of the script that does not depend on the lights.
const BUILD: &str = r#"
def remove_rig():
    """Remove the collection COLLECTION, its objects and their lamps, if there."""
    old = bpy.data.collections.get(COLLECTION)
    if old is None:
        return
    for obj in list(old.objects):
        lamp = obj.data
        bpy.data.objects.remove(obj, do_unlink=True)
        if lamp is not None and lamp.users == 0:
            bpy.data.lights.remove(lamp)
    bpy.data.collections.remove(old)


def build(scene=None):
    """Make the rig in `scene` (default: the current scene), replacing an earlier one."""
    scene = scene or bpy.context.scene
    remove_rig()
    rig = bpy.data.collections.new(COLLECTION)
    scene.collection.children.link(rig)
    for name, toward, energy, color, angle in LIGHTS:
        lamp = bpy.data.lights.new(name, type="SUN")
        lamp.energy = energy
        lamp.color = color
        lamp.angle = angle
        obj = bpy.data.objects.new(name, lamp)
        obj.rotation_mode = "QUATERNION"
        obj.rotation_quaternion = Vector(toward).to_track_quat("Z", "Y")
        rig.objects.link(obj)
    return rig


if __name__ == "__main__":
    build()
"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strength_is_the_luminance_and_colour_has_luminance_one() {
        let e = [3.0, 1.5, 0.25];
        let (energy, colour) = strength_and_colour(e);
        assert!((energy - luminance(e)).abs() < 1e-15);
        assert!((luminance(colour) - 1.0).abs() < 1e-15);
        for c in 0..3 {
            assert!((energy * colour[c] - e[c]).abs() < 1e-14);
        }
        assert_eq!(strength_and_colour([0.0; 3]), (0.0, [1.0; 3]));
    }
}
