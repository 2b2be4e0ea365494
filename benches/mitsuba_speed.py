"""Time Mitsuba 3's LLVM backend (llvm_ad_rgb) rendering a scene, for
benches/vs_mitsuba.rs: one render to compile the kernels, then RUNS timed renders
of the same kernels (same seed, so nothing recompiles); writes the last image
and a second one at another seed (untimed) for the noise.

usage: python mitsuba_speed.py SCENE.xml SPP RUNS OUT_A.exr OUT_B.exr
(DRJIT_LIBLLVM_PATH names the libLLVM to use.)
"""

import json
import sys
import time

import drjit as dr
import mitsuba as mi

mi.set_variant("llvm_ad_rgb")

scene_path, spp, runs, out_a, out_b = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5]
scene = mi.load_file(scene_path)


def render(seed):
    image = mi.render(scene, spp=spp, seed=seed)
    dr.eval(image)
    dr.sync_thread()
    return image


start = time.perf_counter()
render(1)
first = time.perf_counter() - start
times = []
for _ in range(runs):
    start = time.perf_counter()
    image = render(1)
    times.append(time.perf_counter() - start)
mi.Bitmap(image).write(out_a)
mi.Bitmap(render(2)).write(out_b)
print("PROBECUT-JSON " + json.dumps({"first": first, "times": times, "threads": dr.thread_count()}))
