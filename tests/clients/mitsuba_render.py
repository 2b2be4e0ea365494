"""Render a Mitsuba 3 scene (scalar_rgb, direct lighting, one sample at each pixel
centre through a box filter, as probecut's renderer takes one ray per pixel centre)
and compare it with a reference EXR: prints JSON with the relative RMSE
sqrt(sum |test - ref|^2 / sum |ref|^2) over RGB pixels (probecut's check measure),
over every pixel and over the pixels where both agree on whether the light is
seen at all: a shadow ray that grazes a silhouette can go either way in f32
(Mitsuba) and f64 (probecut), and one such pixel alone weighs more than 0.5%.

usage: python mitsuba_render.py SCENE.xml OUT.exr REFERENCE.exr
"""

import json
import math
import sys

import mitsuba as mi

mi.set_variant("scalar_rgb")

scene_path, out_path, reference_path = sys.argv[1:4]
scene = mi.load_file(scene_path)
image = mi.render(scene, spp=1)
mi.Bitmap(image).write(out_path)


def rgb(bitmap):
    bitmap = bitmap.convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, srgb_gamma=False)
    return list(mi.TensorXf(bitmap).array), bitmap.size()


test, size = rgb(mi.Bitmap(out_path))
reference, reference_size = rgb(mi.Bitmap(reference_path))
assert list(size) == list(reference_size), (size, reference_size)


def rel_rmse(pixels):
    err2 = sum((t - r) ** 2 for p in pixels for t, r in zip(test[3 * p:3 * p + 3], reference[3 * p:3 * p + 3]))
    ref2 = sum(r * r for p in pixels for r in reference[3 * p:3 * p + 3])
    return math.sqrt(err2 / ref2) if ref2 > 0 else float("inf")


every = range(len(test) // 3)
lit = [max(values[3 * p:3 * p + 3]) > 0 for values in (test, reference) for p in every]
agree = [p for p in every if lit[p] == lit[len(test) // 3 + p]]
print("PROBECUT-JSON " + json.dumps({
    "rel_rmse": rel_rmse(every),
    "rel_rmse_agreeing": rel_rmse(agree),
    "disagreeing_pixels": len(test) // 3 - len(agree),
    "mean_test": sum(test) / len(test),
    "mean_reference": sum(reference) / len(reference),
    "size": list(size),
}))
