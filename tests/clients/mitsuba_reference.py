"""Render a Mitsuba 3 scene twice with independent seeds in VARIANT (llvm_ad_rgb,
on the libLLVM that DRJIT_LIBLLVM_PATH names, or scalar_rgb), the scene's
`$shading` parameter set to SHADING, as two EXRs: the caller takes their mean as a
reference and half their difference as its noise.

usage: python mitsuba_reference.py SCENE.xml OUT_A.exr OUT_B.exr SPP SHADING VARIANT
"""

import json
import sys

import mitsuba as mi

scene_path, out_a, out_b = sys.argv[1:4]
spp, shading, variant = int(sys.argv[4]), int(sys.argv[5]), sys.argv[6]
mi.set_variant(variant)
scene = mi.load_file(scene_path, shading=shading)
for seed, out in ((1, out_a), (2, out_b)):
    mi.Bitmap(mi.render(scene, spp=spp, seed=seed)).write(out)
print("PROBECUT-JSON " + json.dumps({"spp": spp, "shading": shading, "variant": variant}))
