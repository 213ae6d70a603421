#!/usr/bin/env python3
"""Equal-time comparison inside Mitsuba 3: the glints BSDF against Mitsuba's own normalmap +
roughconductor over the same map, on scenes/mitsuba/glints-plane-point.xml and
glints-plane-envmap.xml, in llvm_ad_rgb (the numbers of docs/mitsuba-plugin.md).

Needs the venv of tests/mitsuba_plugin.rs (or any with mitsuba, numpy and ./python):

  target/mitsuba-venv/bin/python scripts/mitsuba_equal_time.py [--quick] [SCENE]

Per scene it renders two converged references, normalmap + roughconductor at many samples
(what a Mitsuba user takes as the truth) and the glints BSDF at many samples (what it
converges to), then each BSDF at a ladder of sample counts, and prints per render the
render time (wall clock, kernels compiled by a warm-up render) and the RMSE over all pixels
and channels relative to each reference's mean.
"""
import sys
import time

import mitsuba as mi
import numpy as np

mi.set_variant("llvm_ad_rgb")
import glints.mitsuba  # noqa: E402

glints.mitsuba.register()
QUICK = "--quick" in sys.argv
SCENES = {
    # name: (reference spp normalmap, reference spp glints, glints ladder, normalmap ladder)
    "glints-plane-point": (4096, 16, [1, 4], [16, 64, 256, 1024]),
    "glints-plane-envmap": (1024, 1024, [1, 4, 16, 64], [16, 64, 256]),
}


def render(name, spp, bsdf, seed):
    # The same 0.5-px Gaussian pixel filter for both: Mitsuba's path tracer and Gaussian
    # film filter for normalmap, glints_path's pixel footprint (box film filter) for glints.
    extra = {"integrator": "path", "rfilter": "gaussian"} if bsdf == "normalmap" else {}
    scene = mi.load_file(f"scenes/mitsuba/{name}.xml", spp=str(spp), bsdf=bsdf, **extra)
    start = time.perf_counter()
    img = np.array(mi.render(scene, spp=spp, seed=seed), dtype=np.float64)[:, :, :3]
    return img, time.perf_counter() - start


def rel_rmse(img, ref):
    return np.sqrt(((img - ref) ** 2).mean()) / ref.mean()


ONLY = [a for a in sys.argv[1:] if not a.startswith("--")]
for name, (ref_n, ref_g, ladder_g, ladder_n) in SCENES.items():
    if ONLY and name not in ONLY:
        continue
    if QUICK:
        ref_n, ref_g, ladder_g, ladder_n = ref_n // 16, ref_g // 8, ladder_g[:1], ladder_n[:2]
    for bsdf in ["glints", "normalmap"]:
        render(name, 1, bsdf, 99)  # compile the kernels
    truth_n, t_n = render(name, ref_n, "normalmap", 1000)
    truth_g, t_g = render(name, ref_g, "glints", 1000)
    print(f"{name}: references normalmap {ref_n} spp ({t_n:.1f} s, mean {truth_n.mean():.5f}), "
          f"glints {ref_g} spp ({t_g:.1f} s, mean {truth_g.mean():.5f}); the two differ by "
          f"{100 * rel_rmse(truth_g, truth_n):.1f} % RMSE")
    print("| BSDF | spp | render s | error vs normalmap reference | error vs glints reference |")
    print("|---|---|---|---|---|")
    for bsdf, ladder in [("glints", ladder_g), ("normalmap", ladder_n)]:
        for spp in ladder:
            img, t = render(name, spp, bsdf, 7)
            print(f"| {bsdf} | {spp} | {t:.2f} | {100 * rel_rmse(img, truth_n):.1f} % | "
                  f"{100 * rel_rmse(img, truth_g):.1f} % |", flush=True)
