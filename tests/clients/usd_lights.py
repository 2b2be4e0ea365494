"""Open probecut's .usda layers with usd-core and print, as JSON, what UsdLux reads:
per DistantLight the world direction its light comes from (minus the local -Z
through ComputeLocalToWorldTransform), intensity, exposure, color, angle and
normalize; the stage's up axis and layer metadata; and what usd-core's own
validators (every one UsdValidation registers) find wrong with the stage.

usage: python usd_lights.py FILE.usda ...
"""

import json
import sys

from pxr import Gf, Usd, UsdGeom, UsdLux, UsdValidation


def read(path):
    stage = Usd.Stage.Open(path)
    lights = []
    for prim in stage.Traverse():
        if not prim.IsA(UsdLux.DistantLight):
            continue
        light = UsdLux.DistantLight(prim)
        xf = UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default())
        travel = xf.TransformDir(Gf.Vec3d(0.0, 0.0, -1.0)).GetNormalized()
        lights.append({
            "path": str(prim.GetPath()),
            "towards": [-travel[0], -travel[1], -travel[2]],
            "intensity": light.GetIntensityAttr().Get(),
            "exposure": light.GetExposureAttr().Get(),
            "color": list(light.GetColorAttr().Get()),
            "angle": light.GetAngleAttr().Get(),
            "normalize": light.GetNormalizeAttr().Get(),
        })
    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    problems = UsdValidation.ValidationContext(validators).Validate(stage)
    return {
        "lights": lights,
        "up_axis": str(UsdGeom.GetStageUpAxis(stage)),
        "default_prim": str(stage.GetDefaultPrim().GetPath()),
        "metadata": dict(stage.GetRootLayer().customLayerData),
        "validators": len(validators),
        "problems": [f"{e.GetName()}: {e.GetMessage()}" for e in problems],
    }


print("PROBECUT-JSON " + json.dumps({path: read(path) for path in sys.argv[1:]}))
