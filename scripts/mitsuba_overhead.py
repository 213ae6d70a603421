#!/usr/bin/env python3
"""Cost per BSDF call of the Mitsuba plugin against the direct C batch call on the same
queries (docs/mitsuba-plugin.md): eval of N lanes of <bsdf type="glints"> in llvm_ad_rgb
(inputs already evaluated) against glints_material_eval_brdf_batch over the same N queries,
packed beforehand, split over the same threads; and eval_pdf against
glints_material_eval_brdf_pdf_batch (f and the pdf from one P-NDF query per lane) and
against the two batches it replaces (glints_material_eval_brdf_batch, then
glints_material_pdf_brdf_batch). Times are the best of 5 calls each.

  target/mitsuba-venv/bin/python scripts/mitsuba_overhead.py [N]
"""
import sys
import time

import drjit as dr
import mitsuba as mi
import numpy as np

mi.set_variant("llvm_ad_rgb")
import glints  # noqa: E402
import glints.mitsuba  # noqa: E402
from glints import _capi  # noqa: E402

glints.mitsuba.register()
N = int(sys.argv[1]) if len(sys.argv) > 1 else 65536
MAP = "scenes/mitsuba/glints-plane/scratches.exr"
bsdf = mi.load_string(f'<bsdf version="3.0.0" type="glints"><string name="normalmap" value="{MAP}"/>'
                      '<float name="alpha" value="0.02"/><string name="material" value="Al"/></bsdf>')
rng = np.random.default_rng(0)
wi = np.column_stack([rng.uniform(-0.4, 0.4, (N, 2)), np.ones(N)])
wi /= np.linalg.norm(wi, axis=1, keepdims=True)
wo = np.column_stack([rng.uniform(-0.4, 0.4, (N, 2)), np.ones(N)])
wo /= np.linalg.norm(wo, axis=1, keepdims=True)
uv = rng.random((N, 2))
# A footprint of about 1.2 × 0.8 texels (σ), as the 128×96 scenes give.
dx, dy = np.full((N, 2), [1.2 / 256, 0.0]), np.full((N, 2), [0.0, 0.8 / 256])
si = dr.zeros(mi.SurfaceInteraction3f, N)
si.wi = mi.Vector3f(wi.T.astype(np.float32))
si.uv = mi.Point2f(uv.T.astype(np.float32))
si.duv_dx, si.duv_dy = mi.Vector2f(dx.T.astype(np.float32)), mi.Vector2f(dy.T.astype(np.float32))
light = mi.Vector3f(wo.T.astype(np.float32))
dr.eval(si, light)
ctx = mi.BSDFContext()
mat = glints.Material(glints.NormalMap.load(MAP, encoding="unorm"), sigma_r=0.02 / 2 ** 0.5,
                      metal="aluminium")
q, _ = mat._queries(_capi.BRDF_QUERY, uv * 256, np.column_stack(
    [dx[:, 0] ** 2 * 65536 + dy[:, 0] ** 2 * 65536, np.zeros(N), dy[:, 1] ** 2 * 65536
     + dx[:, 1] ** 2 * 65536]), "texels", wi=wo, wo=wi)
out, pdfs = np.empty((N, 3)), np.empty(N)


def best(f, reps=5):
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def batch(name, *outs):
    glints._batch(getattr(glints._lib, name), mat._handle, q, *outs)


plugin = best(lambda: dr.eval(bsdf.eval(ctx, si, light)))
direct = best(lambda: batch("glints_material_eval_brdf_batch", out))
print(f"{N} lanes, {glints.THREADS} threads: plugin eval {plugin * 1e9 / N:.0f} ns/lane, direct C "
      f"batch {direct * 1e9 / N:.0f} ns/lane, ratio {plugin / direct:.3f}")
plugin = best(lambda: dr.eval(bsdf.eval_pdf(ctx, si, light)))
combined = best(lambda: batch("glints_material_eval_brdf_pdf_batch", out, pdfs))
two = best(lambda: (batch("glints_material_eval_brdf_batch", out),
                    batch("glints_material_pdf_brdf_batch", pdfs)))
print(f"{N} lanes, {glints.THREADS} threads: plugin eval_pdf {plugin * 1e9 / N:.0f} ns/lane, direct "
      f"C eval_brdf_pdf_batch {combined * 1e9 / N:.0f} ns/lane, ratio {plugin / combined:.3f}; "
      f"eval_brdf_batch + pdf_brdf_batch {two * 1e9 / N:.0f} ns/lane, {two / combined:.3f}x the "
      f"combined call")
