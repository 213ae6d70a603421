#!/usr/bin/env python3
"""Writes the assets of the Mitsuba comparison scenes: scenes/mitsuba/normalmap-tilts.exr
(normalmap-to-uv.xml's map: 4 x 4 blocks of one tilt each) and, into
scenes/mitsuba/envmap-objs/, envmap-objs.xml's OBJ meshes with UVs (a torus, a subdivided
octahedron "pebble", a cylinder, a ground disk), its tileable bump normal map (unorm RGB,
n = 2·rgb − 1) and its lat-long sky.

Development-time only (numpy, and Mitsuba 3 to write the EXR files); the outputs are
committed. Usage: python3 scripts/make_mitsuba_assets.py
"""
import os

import mitsuba as mi
import numpy as np

mi.set_variant("scalar_rgb")
OUT = "scenes/mitsuba/envmap-objs"
os.makedirs(OUT, exist_ok=True)


def write_obj(name, positions, uvs, normals, faces):
    """faces: triangles of vertex indices (0-based); one index for v, vt and vn."""
    with open(os.path.join(OUT, name), "w") as f:
        f.write(f"# {name}: written by scripts/make_mitsuba_assets.py\n")
        for p in positions:
            f.write("v %.6f %.6f %.6f\n" % tuple(p))
        for t in uvs:
            f.write("vt %.6f %.6f\n" % tuple(t))
        for n in normals:
            f.write("vn %.6f %.6f %.6f\n" % tuple(n))
        for a, b, c in faces:
            f.write(f"f {a+1}/{a+1}/{a+1} {b+1}/{b+1}/{b+1} {c+1}/{c+1}/{c+1}\n")


def grid_faces(nu, nv):
    """Two triangles per cell of an (nu+1) x (nv+1) vertex grid, counter-clockwise seen
    from outside for the parameterisations below."""
    faces = []
    for i in range(nu):
        for j in range(nv):
            a, b = i * (nv + 1) + j, (i + 1) * (nv + 1) + j
            faces += [(a, b, b + 1), (a, b + 1, a + 1)]
    return faces


def torus(R=0.55, r=0.22, nu=64, nv=32):
    pos, uv, nrm = [], [], []
    for i in range(nu + 1):
        u = i / nu
        phi = 2 * np.pi * u
        for j in range(nv + 1):
            v = j / nv
            th = 2 * np.pi * v
            c = np.array([np.cos(phi), 0.0, -np.sin(phi)])
            n = np.cos(th) * c + np.sin(th) * np.array([0.0, 1.0, 0.0])
            pos.append(R * c + r * n)
            uv.append((3 * u, v))
            nrm.append(n)
    write_obj("torus.obj", pos, uv, nrm, grid_faces(nu, nv))


def cylinder(r=0.35, h=0.8, n=64):
    pos, uv, nrm, faces = [], [], [], []
    for i in range(n + 1):
        phi = 2 * np.pi * i / n
        d = np.array([np.cos(phi), 0.0, -np.sin(phi)])
        for y in (0.0, h):
            pos.append(r * d + [0, y, 0])
            uv.append((i / n, y / h))
            nrm.append(d)
    faces = grid_faces(n, 1)
    # The top cap, a fan around its centre.
    c = len(pos)
    pos.append([0, h, 0]); uv.append((0.5, 0.5)); nrm.append([0, 1, 0])
    for i in range(n + 1):
        phi = 2 * np.pi * i / n
        pos.append([r * np.cos(phi), h, -r * np.sin(phi)])
        uv.append((0.5 + 0.5 * np.cos(phi), 0.5 + 0.5 * np.sin(phi)))
        nrm.append([0, 1, 0])
    faces += [(c, c + 1 + i, c + 2 + i) for i in range(n)]
    write_obj("cylinder.obj", pos, uv, nrm, faces)


def pebble(levels=3):
    """An octahedron subdivided `levels` times, pushed onto a squashed sphere."""
    v = [np.array(p, float) for p in [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]]
    f = [(0, 2, 4), (4, 2, 1), (1, 2, 5), (5, 2, 0), (4, 3, 0), (1, 3, 4), (5, 3, 1), (0, 3, 5)]
    for _ in range(levels):
        mid = {}
        def m(a, b):
            k = (min(a, b), max(a, b))
            if k not in mid:
                v.append((v[a] + v[b]) / 2)
                mid[k] = len(v) - 1
            return mid[k]
        f = [t for a, b, c in f for t in ((a, m(a, b), m(c, a)), (m(a, b), b, m(b, c)), (m(c, a), m(b, c), c), (m(a, b), m(b, c), m(c, a)))]
    s = np.array([0.45, 0.32, 0.4])
    pos = [p / np.linalg.norm(p) * s for p in v]
    nrm = [(p / np.linalg.norm(p)) / s for p in v]
    nrm = [n / np.linalg.norm(n) for n in nrm]
    uv = [(0.5 + np.arctan2(p[2], p[0]) / (2 * np.pi), 0.5 + np.arcsin(np.clip(p[1] / np.linalg.norm(p), -1, 1)) / np.pi) for p in v]
    write_obj("pebble.obj", pos, uv, nrm, f)


def ground(radius=4.0, n=64):
    pos, uv, nrm, faces = [[0, 0, 0]], [(0.5, 0.5)], [[0, 1, 0]], []
    for i in range(n + 1):
        phi = 2 * np.pi * i / n
        pos.append([radius * np.cos(phi), 0, -radius * np.sin(phi)])
        uv.append((0.5 + 0.5 * np.cos(phi), 0.5 + 0.5 * np.sin(phi)))
        nrm.append([0, 1, 0])
    faces = [(0, 1 + i, 2 + i) for i in range(n)]
    write_obj("ground.obj", pos, uv, nrm, faces)


def bump_map(size=128, bumps=40, seed=3):
    """A tileable height field of Gaussian bumps; normals (−∂h/∂x, ∂h/∂y, 1) (rows run
    down the image) with slopes scaled to at most 0.25 (14°), stored as unorm RGB, half
    floats."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:size, 0:size] / size
    h = np.zeros((size, size))
    for _ in range(bumps):
        cx, cy, w, a = rng.random(), rng.random(), 0.02 + 0.05 * rng.random(), rng.normal()
        dx = (x - cx + 0.5) % 1 - 0.5
        dy = (y - cy + 0.5) % 1 - 0.5
        h += a * w * np.exp(-(dx * dx + dy * dy) / (2 * w * w))
    gy, gx = np.gradient(h, 1 / size)
    n = np.stack([-gx, gy, np.ones_like(h)], axis=-1)  # image rows run down: +t is up
    n *= 0.25 / np.abs(n[..., :2]).max() if np.abs(n[..., :2]).max() > 0.25 else 1.0
    n[..., 2] = 1.0
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    mi.Bitmap((0.5 * n + 0.5).astype(np.float16)).write(os.path.join(OUT, "bumps.exr"))


def sky(w=256, h=128):
    """Lat-long radiance: a blue gradient sky, a warm soft sun 35° up, a dark ground."""
    j, i = np.mgrid[0:h, 0:w]
    theta = (j + 0.5) / h * np.pi          # from +y down
    phi = (i + 0.5) / w * 2 * np.pi
    d = np.stack([np.sin(theta) * np.sin(phi), np.cos(theta), -np.sin(theta) * np.cos(phi)], -1)
    up = np.clip(d[..., 1], 0, 1)[..., None]
    img = np.where(d[..., 1:2] > 0, (1 - up) * [0.9, 0.95, 1.0] + up * [0.25, 0.45, 0.9], [0.12, 0.1, 0.08])
    sun = np.array([np.cos(np.radians(35)) * 0.6, np.sin(np.radians(35)), np.cos(np.radians(35)) * 0.8])
    c = np.clip((d * sun).sum(-1), -1, 1)
    img = img + 40 * np.exp(-(1 - c) / 0.002)[..., None] * [1.0, 0.85, 0.6]
    mi.Bitmap(img.astype(np.float32)).write(os.path.join(OUT, "sky.exr"))


def tilts(n=32, seed=7):
    """n x n texels in 4 x 4 blocks, each one normal tilted 10°, 14° or 18° towards one of
    16 azimuths (a random permutation)."""
    img = np.zeros((n, n, 3), np.float32)
    angles = np.random.default_rng(seed).permutation(16) * (2 * np.pi / 16)
    b = n // 4
    for by in range(4):
        for bx in range(4):
            a, t = angles[by * 4 + bx], np.radians(10 + 4 * ((bx + by) % 3))
            v = np.array([np.sin(t) * np.cos(a), np.sin(t) * np.sin(a), np.cos(t)])
            img[by * b:(by + 1) * b, bx * b:(bx + 1) * b] = 0.5 * v + 0.5
    mi.Bitmap(img).write("scenes/mitsuba/normalmap-tilts.exr")


tilts()
torus()
cylinder()
pebble()
ground()
bump_map()
sky()
