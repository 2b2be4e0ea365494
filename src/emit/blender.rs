//! Blender: a Python script of sun lamps in one collection (CONVENTIONS section 8).
//! Blender's world is `(-d.z, -d.x, d.y)` of a probe direction `d` (+Z up); a sun
//! shines along its local -Z, so `Vector(w).to_track_quat('Z', 'Y')` with `w` the
//! world direction towards the light turns it the right way. A sun's `energy` is
//! irradiance in W/m^2, applied per channel through `color`: the script writes
//! `energy` = the luminance `Y(E)` and `color` = `E / Y(E)` (luminance 1), so that
//! `energy * color` = E. Running the script again replaces the rig (idempotent).
//! With `convert --sun` the residual sky becomes the scene's world: an Environment
//! Texture of the lat-long residual into a Background of strength 1 (texels are
//! radiance in the probe's units, as the suns' energy is irradiance in them). The
//! texture needs no rotation: Blender puts an equirectangular image's centre at +X,
//! u = 0.75 at -Y and the top row at +Z (CONVENTIONS section 8), which is where
//! `(-d.z, -d.x, d.y)` puts the probe's -Z, +X and +Y.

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

/// The world the script makes of a residual sky (reused and rebuilt on a rerun).
pub const WORLD: &str = "probecut residual sky";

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

    fn writes_residual_map(&self) -> bool {
        true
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
        writeln!(out, "import os\n")?;
        writeln!(out, "import bpy")?;
        writeln!(out, "from mathutils import Vector\n")?;
        writeln!(out, "COLLECTION = {}", quoted(COLLECTION))?;
        writeln!(out, "WORLD = {}", quoted(WORLD))?;
        // The residual sky (`convert --sun`), named as for the pbrt snippet beside this
        // script; a relative name is taken from the script's folder.
        match doc.residual.as_ref().filter(|r| r.given_as == "map") {
            Some(r) => writeln!(out, "RESIDUAL_SKY = {}  # lat-long EXR, radiance", quoted(&r.latlong_file))?,
            None => writeln!(out, "RESIDUAL_SKY = None")?,
        }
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


def residual_sky_path():
    """RESIDUAL_SKY as an absolute path: a relative one is beside this script."""
    if os.path.isabs(RESIDUAL_SKY):
        return RESIDUAL_SKY
    try:
        here = os.path.dirname(os.path.abspath(__file__))
    except NameError:  # pasted into Blender's text editor: the working directory
        here = os.getcwd()
    return os.path.join(here, RESIDUAL_SKY)


def set_world(scene):
    """Make `scene`'s world the residual sky: Environment Texture -> Background (strength 1)."""
    world = bpy.data.worlds.get(WORLD) or bpy.data.worlds.new(WORLD)
    world.use_nodes = True
    nodes, links = world.node_tree.nodes, world.node_tree.links
    nodes.clear()
    texture = nodes.new("ShaderNodeTexEnvironment")
    texture.image = bpy.data.images.load(residual_sky_path(), check_existing=True)
    # The texels are linear radiance already: no colour conversion.
    texture.image.colorspace_settings.name = "Non-Color"
    background = nodes.new("ShaderNodeBackground")
    background.inputs["Strength"].default_value = 1.0
    output = nodes.new("ShaderNodeOutputWorld")
    links.new(texture.outputs["Color"], background.inputs["Color"])
    links.new(background.outputs["Background"], output.inputs["Surface"])
    scene.world = world
    return world


def build(scene=None):
    """Make the rig in `scene` (default: the current scene), replacing an earlier one;
    with a residual sky, make it the scene's world too."""
    scene = scene or bpy.context.scene
    if RESIDUAL_SKY is not None:
        set_world(scene)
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
