#!/usr/bin/env python3
"""Renders the scenes of scenes/mitsuba/ in Mitsuba 3 (scalar_rgb) and in glints, and prints
the mean ratio glints/Mitsuba and the relative RMSE of 8x8-block means (all channels).

Development-time only (pip install mitsuba); docs/PERFORMANCE.md records the numbers.
Usage: python3 scripts/mitsuba_agreement.py [SPP] [GLINTS_BINARY]
"""
import os
import subprocess
import sys
import tempfile

import mitsuba as mi
import numpy as np

mi.set_variant("scalar_rgb")
SPP = int(sys.argv[1]) if len(sys.argv) > 1 else 256
GLINTS = sys.argv[2] if len(sys.argv) > 2 else "target/release/glints"
SCENES = ["rough-conductor-point", "smooth-conductor-constant", "diffuse-constant"]


def blocks(img, b=8):
    h, w, c = img.shape
    return img[: h // b * b, : w // b * b].reshape(h // b, b, w // b, b, c).mean(axis=(1, 3))


with tempfile.TemporaryDirectory() as tmp:
    for name in SCENES:
        xml = f"scenes/mitsuba/{name}.xml"
        scene = mi.load_file(xml, spp=str(SPP))
        ref = np.array(mi.render(scene, spp=SPP))[:, :, :3].astype(np.float64)
        out = os.path.join(tmp, f"{name}.exr")
        subprocess.run([GLINTS, "render", xml, "-D", f"spp={SPP}", "-o", out, "-q"], check=True)
        ours = np.array(mi.Bitmap(out)).astype(np.float64)[:, :, :3]
        rb, ob = blocks(ref), blocks(ours)
        ratio = ours.mean() / ref.mean()
        rmse = np.sqrt(((ob - rb) ** 2).mean()) / rb.mean()
        print(f"{name}: {ref.shape[1]}x{ref.shape[0]}, {SPP} spp: mean Mitsuba {ref.mean():.5f}, "
              f"glints {ours.mean():.5f}, ratio {ratio:.4f}, block RMSE {100 * rmse:.2f} %")
