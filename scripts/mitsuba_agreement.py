#!/usr/bin/env python3
"""Measures glints against Mitsuba 3 (scalar_rgb): the numbers docs/PERFORMANCE.md and the
tests record.

Development-time only (pip install mitsuba numpy). Usage:

  python3 scripts/mitsuba_agreement.py [SPP] [GLINTS_BINARY]
      renders the scenes of scenes/mitsuba/ in both at SPP samples per pixel (default 256)
      and prints, per scene, the mean ratio glints/Mitsuba, the RMSE of 8x8-block means
      relative to Mitsuba's mean (all channels) and both renderers' times (scene setup and
      render, wall clock).
  python3 scripts/mitsuba_agreement.py references
      prints the reference numbers tests/import_mitsuba.rs commits: the block means of
      normalmap-to-uv.xml at 64x48 and the means of plastic-path.xml at 96x72 and
      envmap-objs.xml at 80x60 (1024 and 2048 spp).
  python3 scripts/mitsuba_agreement.py bsdf
      prints Mitsuba's plastic and roughplastic BRDF values that tests/bsdf_plastic.rs
      commits.
"""
import math
import os
import re
import subprocess
import sys
import tempfile
import time

import mitsuba as mi
import numpy as np

mi.set_variant("scalar_rgb")
SCENES = [
    "rough-conductor-point",
    "smooth-conductor-constant",
    "diffuse-constant",
    "normalmap-to-uv",
    "plastic-path",
    "envmap-objs",
]


def blocks(img, b=8):
    h, w, c = img.shape
    return img[: h // b * b, : w // b * b].reshape(h // b, b, w // b, b, c).mean(axis=(1, 3))


def mitsuba_render(xml, spp, **defines):
    """The image (float64, RGB) and the load and render times in seconds."""
    start = time.perf_counter()
    scene = mi.load_file(xml, spp=str(spp), **{k: str(v) for k, v in defines.items()})
    loaded = time.perf_counter()
    img = np.array(mi.render(scene, spp=spp))[:, :, :3].astype(np.float64)
    return img, loaded - start, time.perf_counter() - loaded


def agreement(spp, glints):
    with tempfile.TemporaryDirectory() as tmp:
        for name in SCENES:
            xml = f"scenes/mitsuba/{name}.xml"
            ref, m_load, m_render = mitsuba_render(xml, spp)
            out = os.path.join(tmp, f"{name}.exr")
            run = subprocess.run([glints, "render", xml, "-D", f"spp={spp}", "-o", out],
                                 check=True, capture_output=True, text=True)
            summary = re.search(r"scene setup \(maps, evaluators\) ([\d.]+) s; render \d+ px in ([\d.]+) s",
                                run.stderr)
            g_load, g_render = (float(summary.group(1)), float(summary.group(2))) if summary else (math.nan, math.nan)
            ours = np.array(mi.Bitmap(out)).astype(np.float64)[:, :, :3]
            rb, ob = blocks(ref), blocks(ours)
            ratio = ours.mean() / ref.mean()
            rmse = np.sqrt(((ob - rb) ** 2).mean()) / rb.mean()
            print(f"{name}: {ref.shape[1]}x{ref.shape[0]}, {spp} spp: mean Mitsuba {ref.mean():.5f}, "
                  f"glints {ours.mean():.5f}, ratio {ratio:.4f}, block RMSE {100 * rmse:.2f} %; "
                  f"time Mitsuba {m_load:.2f} + {m_render:.2f} s, glints {g_load:.2f} + {g_render:.2f} s")


def references():
    img, _, _ = mitsuba_render("scenes/mitsuba/normalmap-to-uv.xml", 1024, width=64, height=48)
    grey = blocks(img).mean(axis=2)
    print("normalmap-to-uv.xml, 64x48, 1024 spp, grey 8x8-block means:")
    print(",\n".join("    " + ", ".join(f"{v:.4f}" for v in row) for row in grey))
    for name, w, h in [("plastic-path", 96, 72), ("envmap-objs", 80, 60)]:
        img, _, _ = mitsuba_render(f"scenes/mitsuba/{name}.xml", 2048, width=w, height=h)
        print(f"{name}.xml, {w}x{h}, 2048 spp: mean {img.mean():.6f}")


def direction(theta, phi):
    t, p = math.radians(theta), math.radians(phi)
    return mi.Vector3f(math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t))


def bsdf():
    """f = eval / cos(light) (Mitsuba's eval includes the cosine), viewer si.wi, light wo."""
    rgb = lambda v: {"type": "rgb", "value": v}
    cases = {
        "plastic": {"type": "plastic", "int_ior": 1.5, "diffuse_reflectance": rgb([0.2, 0.5, 0.8])},
        "plastic nonlinear": {"type": "plastic", "int_ior": 1.5, "nonlinear": True,
                              "diffuse_reflectance": rgb([0.2, 0.5, 0.8])},
        "roughplastic beckmann 0.3": {"type": "roughplastic", "alpha": 0.3,
                                      "diffuse_reflectance": rgb([0.5, 0.5, 0.5])},
        "roughplastic ggx 0.1 nonlinear": {"type": "roughplastic", "distribution": "ggx", "alpha": 0.1,
                                           "int_ior": 1.6, "ext_ior": 1.2, "nonlinear": True,
                                           "diffuse_reflectance": rgb([0.8, 0.4, 0.1])},
    }
    pairs = [((20, 0), (20, 180)), ((20, 0), (60, 90)), ((60, 0), (60, 180)), ((80, 30), (10, 200)),
             ((45, 0), (85, 120))]
    for name, desc in cases.items():
        b = mi.load_dict(desc)
        # Component 1 is the diffuse base; None evaluates every component.
        for component in [1] if name.startswith("plastic") else [1, None]:
            ctx = mi.BSDFContext()
            if component is not None:
                ctx.component = component
            for view, light in pairs:
                si = mi.SurfaceInteraction3f()
                si.wi = direction(*view)
                wl = direction(*light)
                value = b.eval(ctx, si, wl)
                f = [value[i] / wl.z for i in range(3)]
                part = "diffuse" if component == 1 else "all"
                print(f"{name}, {part}, view {view}, light {light}: " + ", ".join(f"{x:.6e}" for x in f))


if len(sys.argv) > 1 and sys.argv[1] == "bsdf":
    bsdf()
elif len(sys.argv) > 1 and sys.argv[1] == "references":
    references()
else:
    agreement(int(sys.argv[1]) if len(sys.argv) > 1 else 256,
              sys.argv[2] if len(sys.argv) > 2 else "target/release/glints")
