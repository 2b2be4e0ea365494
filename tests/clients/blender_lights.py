"""Run probecut's Blender scripts in Blender (the bpy module) and print, as JSON,
what Blender made of each: per sun lamp the world direction its light comes from
(minus the world matrix's local -Z), energy, color and angle, and how many
collections, objects and lamps the scene holds. Each script runs twice, to show
that a second run replaces the rig instead of adding one.

usage: python blender_lights.py SCRIPT.py ...
"""

import json
import runpy
import sys

import bpy
from mathutils import Vector


def rig(path):
    for _ in range(2):
        runpy.run_path(path, run_name="__main__")
    bpy.context.view_layer.update()
    module = runpy.run_path(path)  # COLLECTION, without building again
    collection = bpy.data.collections[module["COLLECTION"]]
    suns = []
    for obj in collection.objects:
        travel = obj.matrix_world.to_3x3() @ Vector((0.0, 0.0, -1.0))
        suns.append({
            "name": obj.name,
            "type": obj.data.type,
            "towards": list(-travel.normalized()),
            "energy": obj.data.energy,
            "color": list(obj.data.color),
            "angle": obj.data.angle,
        })
    return {
        "suns": suns,
        "collections_named": sum(1 for c in bpy.data.collections if c.name.startswith(module["COLLECTION"])),
        "lamps": len(bpy.data.lights),
        "lamp_objects": sum(1 for o in bpy.data.objects if o.type == "LIGHT"),
    }


bpy.ops.wm.read_factory_settings(use_empty=True)
print("PROBECUT-JSON " + json.dumps({path: rig(path) for path in sys.argv[1:]}))
