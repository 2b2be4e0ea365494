"""Render probecut's Blender script's lights on a diffuse sphere with Cycles (CPU)
and compare the sphere with the analytic shading of the expected lights,
albedo / pi * sum_i E_i max(0, n . w_i) per channel (CONVENTIONS section 8: a
white plane facing a strength-1 sun renders 1/pi). Prints JSON: the ratio of the
rendered to the analytic sum over the sphere's well-lit inner pixels per channel,
the largest per-pixel relative deviation there, and every inner pixel as
[nx, ny, nz, r, g, b] (its normal in Blender's world, its rendered value), for a
caller whose expected shading is more than lights (a world of a residual sky).

usage: python blender_render.py LIGHTS.py EXPECTED.json OUT.exr [SAMPLES]
EXPECTED.json: [{"towards": [x, y, z] (Blender world), "irradiance": [r, g, b]}, ...]
"""

import json
import math
import runpy
import sys

import bpy

script, expected_path, out_path = sys.argv[1:4]
samples = int(sys.argv[4]) if len(sys.argv) > 4 else 16
expected = json.load(open(expected_path))
ALBEDO = 0.8
SIZE = 48
HALF = 1.2  # the orthographic view spans [-HALF, HALF] on both axes

bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = samples
scene.cycles.use_denoising = False
scene.cycles.max_bounces = 0  # direct light only, as the analytic sum
scene.render.resolution_x = scene.render.resolution_y = SIZE
scene.render.resolution_percentage = 100
scene.render.image_settings.file_format = "OPEN_EXR"
scene.render.image_settings.color_depth = "32"
scene.view_settings.view_transform = "Standard"
scene.world = None  # a new world's Background node emits 0.05: none is black (the script may set one)
scene.render.dither_intensity = 0.0

bpy.ops.mesh.primitive_uv_sphere_add(segments=128, ring_count=64, radius=1.0)
sphere = bpy.context.active_object
bpy.ops.object.shade_smooth()
material = bpy.data.materials.new("grey")
material.use_nodes = True
nodes = material.node_tree.nodes
nodes.clear()
diffuse = nodes.new("ShaderNodeBsdfDiffuse")
diffuse.inputs["Color"].default_value = (ALBEDO, ALBEDO, ALBEDO, 1.0)
output = nodes.new("ShaderNodeOutputMaterial")
material.node_tree.links.new(diffuse.outputs["BSDF"], output.inputs["Surface"])
sphere.data.materials.append(material)

# Looking along +Y from -Y, up +Z: image right = +X, image up = +Z.
camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
camera.data.type = "ORTHO"
camera.data.ortho_scale = 2 * HALF
camera.location = (0.0, -5.0, 0.0)
camera.rotation_euler = (math.pi / 2, 0.0, 0.0)
scene.collection.objects.link(camera)
scene.camera = camera

runpy.run_path(script, run_name="__main__")
scene.render.filepath = out_path
bpy.ops.render.render(write_still=True)
image = bpy.data.images.load(out_path)
pixels = list(image.pixels)  # rows bottom first, RGBA

rendered, analytic, worst, inner = [0.0] * 3, [0.0] * 3, 0.0, []
peak = sum(max(e["irradiance"]) for e in expected) * ALBEDO / math.pi
for row in range(SIZE):
    for col in range(SIZE):
        x = ((col + 0.5) / SIZE * 2 - 1) * HALF
        z = ((row + 0.5) / SIZE * 2 - 1) * HALF
        r2 = x * x + z * z
        if r2 > 0.85 ** 2:
            continue  # the rim: facets and the filter's reach over the edge
        n = (x, -math.sqrt(1 - r2), z)
        got = pixels[4 * (row * SIZE + col): 4 * (row * SIZE + col) + 3]
        inner.append(list(n) + list(got))
        want = [0.0] * 3
        for e in expected:
            cos = max(0.0, sum(a * b for a, b in zip(n, e["towards"])))
            for c in range(3):
                want[c] += ALBEDO / math.pi * e["irradiance"][c] * cos
        if max(want) < 0.2 * peak:
            continue  # near the terminator the mesh's normals are least exact
        for c in range(3):
            rendered[c] += got[c]
            analytic[c] += want[c]
            if want[c] > 0:
                worst = max(worst, abs(got[c] - want[c]) / want[c])

print("PROBECUT-JSON " + json.dumps({
    "ratio": [rendered[c] / analytic[c] if analytic[c] > 0 else 0.0 for c in range(3)],
    "worst_pixel": worst,
    "albedo": ALBEDO,
    "pixels": inner,
}))
