"""Load probecut's Mitsuba outputs with Mitsuba 3 itself and print what its
directional emitters do, as JSON: for each file, per emitter, the direction
towards the light and the irradiance that Emitter.sample_direction returns at the
origin (a delta light: pdf 1, weight = irradiance).

usage: python mitsuba_lights.py FILE.xml|FILE.py ...
"""

import json
import runpy
import sys

import mitsuba as mi

mi.set_variant("scalar_rgb")


def load(path):
    if path.endswith(".py"):
        module = runpy.run_path(path)
        return mi.load_dict(module["scene"]())
    return mi.load_file(path)


def lights(scene):
    found = []
    it = mi.Interaction3f()
    it.p = mi.Point3f(0.0, 0.0, 0.0)
    for emitter in scene.emitters():
        ds, weight = emitter.sample_direction(it, mi.Point2f(0.5, 0.5), True)
        found.append({
            "towards": [float(ds.d[i]) for i in range(3)],
            "pdf": float(ds.pdf),
            "irradiance": [float(weight[i]) for i in range(3)],
            "delta": bool(mi.has_flag(emitter.flags(), mi.EmitterFlags.Delta)),
        })
    return found


print("PROBECUT-JSON " + json.dumps({path: lights(load(path)) for path in sys.argv[1:]}))
