"""glints for Python: normal maps, glint materials and batched P-NDF / BRDF queries on numpy
arrays, over the C ABI of libglints (include/glints.h).

Conventions are the C API's: tangent frame x along +u, y along +v, z the shading normal;
``wi`` towards the light, ``wo`` towards the viewer; BRDF values per steradian, not
multiplied by cos; footprints are Gaussians given by a centre ``(…, 2)`` and a covariance
``(…, 3)`` = (xx, xy, yy), in texels (``space="texels"``: x along columns, y along rows from
the top) or texture coordinates (``space="uv"``: v = 0 is the bottom row). Every query takes
arrays that broadcast against each other and answers one value per broadcast element.
"""
import ctypes
import os
from collections import namedtuple
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from . import _capi
from ._capi import BRDF_SAMPLE_DIMENSIONS

__all__ = ["GlintsError", "NormalMap", "Material", "Samples", "version", "METHODS", "METALS",
           "SURFACES", "BRDF_SAMPLE_DIMENSIONS"]

_lib = _capi.load()

METHODS = {"exact": 0, "reference": 1, "yan14": 2, "smooth": 5, "auto": 6, "lod": 7, "yan16": 8,
           "wu25": 9, "prefiltered": 10}
METALS = {"aluminium": 0, "silver": 1, "gold": 2, "copper": 3, "chromium": 4, "iron": 5}
SURFACES = {"bumps": 0, "brushed": 1, "scratches": 2, "flakes": 3, "rough": 4, "hammered": 5}
_ENCODINGS = {"auto": 0, "unorm": 1, "signed": 2}
_ADDRESSING = {"wrap": 0, "clamp": 1}
_SPACES = {"texels": 0, "uv": 1}


class GlintsError(RuntimeError):
    """A failing glints call: ``code`` (the ``GlintsError`` value), ``name``
    (``"GLINTS_ERROR_INVALID_ARGUMENT"``, …) and the library's message."""

    def __init__(self, code, message):
        self.code = code
        self.name = _lib.glints_error_name(code).decode()
        super().__init__(f"{message} ({self.name})")


def _check(code):
    if code != 0:
        raise GlintsError(code, _lib.glints_last_error_message().decode("utf-8", "replace"))


def version():
    """The library's version, ``"MAJOR.MINOR.PATCH"``."""
    return _lib.glints_version().decode()


def _choice(table, value, what):
    try:
        return table[value]
    except KeyError:
        raise ValueError(f"{what} '{value}' is not one of {', '.join(table)}") from None


def _ptr(a):
    return a.ctypes.data_as(ctypes.c_void_p)


#: Worker threads a batch query is split over (ctypes releases the GIL during each call);
#: ``GLINTS_THREADS`` sets it, default one per core.
THREADS = int(os.environ.get("GLINTS_THREADS", 0)) or os.cpu_count() or 1
#: Smallest batch split over threads.
_SPLIT = 256
_pool = None


def _batch(function, handle, queries, *outs):
    """``function(handle, queries, count, *outs)`` over ``queries`` (each output's first axis
    is the query's), in contiguous chunks on :data:`THREADS` threads when the batch is
    large."""
    global _pool
    n = len(queries)
    chunks = min(THREADS, max(1, n // _SPLIT))
    if chunks == 1:
        _check(function(handle, _ptr(queries), n, *map(_ptr, outs)))
        return
    if _pool is None:
        _pool = ThreadPoolExecutor(THREADS, thread_name_prefix="glints")
    bounds = np.linspace(0, n, chunks + 1).astype(int)
    # Errors are per thread in the C library: each call reports its own.
    jobs = [_pool.submit(lambda a, b: (function(handle, _ptr(queries[a:b]), b - a,
                                                *(_ptr(o[a:b]) for o in outs)),
                                       _lib.glints_last_error_message()), a, b)
            for a, b in zip(bounds[:-1], bounds[1:])]
    for job in jobs:
        code, message = job.result()
        if code != 0:
            raise GlintsError(code, message.decode("utf-8", "replace"))


class NormalMap:
    """A decoded tangent-space normal map (immutable; shared by the materials built on it)."""

    def __init__(self, handle):
        self._handle = ctypes.c_void_p(handle)
        info = _capi.NormalMapInfo()
        _check(_lib.glints_normal_map_get_info(self._handle, ctypes.byref(info)))
        #: Size in texels.
        self.width, self.height = info.width, info.height
        #: Texels that carry no mass (non-finite, zero or facing away).
        self.invalid_texels = info.invalid_texels

    @staticmethod
    def _desc(encoding, flip_y, addressing):
        d = _capi.NormalMapDesc()
        _check(_lib.glints_normal_map_desc_default(ctypes.byref(d)))
        d.encoding = _choice(_ENCODINGS, encoding, "encoding")
        d.flip_y = int(bool(flip_y))
        d.addressing = _choice(_ADDRESSING, addressing, "addressing")
        return d

    @classmethod
    def load(cls, path, encoding="auto", flip_y=False, addressing="wrap"):
        """Reads an image file (EXR, PNG, …; integer formats are n = 2c − 1 under ``auto``,
        float formats signed; ``unorm`` reads every format as 2c − 1, as Mitsuba does)."""
        d = cls._desc(encoding, flip_y, addressing)
        h = ctypes.c_void_p()
        _check(_lib.glints_normal_map_load(str(path).encode(), ctypes.byref(d), ctypes.byref(h)))
        return cls(h.value)

    @classmethod
    def load_height(cls, path, scale, addressing="wrap"):
        """Reads a height map and converts it to normals; ``scale`` is the height, in texel
        widths, of one unit of stored height."""
        h = ctypes.c_void_p()
        _check(_lib.glints_normal_map_load_height(str(path).encode(), float(scale),
                                                  _choice(_ADDRESSING, addressing, "addressing"),
                                                  ctypes.byref(h)))
        return cls(h.value)

    @classmethod
    def from_array(cls, normals, encoding="signed", flip_y=False, addressing="wrap"):
        """From an ``(H, W, C)`` array (C = 2: x, y; 3: x, y, z; 4: x, y, z, ignored), row 0
        the top row."""
        a = np.ascontiguousarray(normals, dtype=np.float32)
        if a.ndim != 3 or a.shape[2] not in (2, 3, 4):
            raise ValueError(f"normals must have shape (H, W, 2|3|4), got {a.shape}")
        d = cls._desc(encoding, flip_y, addressing)
        h = ctypes.c_void_p()
        _check(_lib.glints_normal_map_new_from_buffer(_ptr(a), a.shape[1], a.shape[0], a.shape[2],
                                                      0, ctypes.byref(d), ctypes.byref(h)))
        return cls(h.value)

    @classmethod
    def procedural(cls, kind, size, seed=0):
        """A ``size``² procedural surface: ``bumps``, ``brushed``, ``scratches``, ``flakes``,
        ``rough`` or ``hammered`` (the scene file's ``procedural`` maps)."""
        h = ctypes.c_void_p()
        _check(_lib.glints_normal_map_new_procedural(_choice(SURFACES, kind, "surface kind"),
                                                     int(size), int(seed), ctypes.byref(h)))
        return cls(h.value)

    def __del__(self):
        if getattr(self, "_handle", None):
            _lib.glints_normal_map_release(self._handle)
            self._handle = None


Samples = namedtuple("Samples", "wi weight pdf lobe valid")
Samples.__doc__ = """BRDF samples: ``wi`` (N, 3) unit directions, ``weight`` (N, 3) =
f·cos θi / pdf, ``pdf`` (N,) per steradian, ``lobe`` (N,) 0 specular / 1 base, ``valid``
(N,) bool (False: the sample is lost and contributes nothing)."""


class Material:
    """A glint conductor over a normal map: its NDF is the P-NDF of the map seen through each
    query's footprint. Keyword arguments are the C desc's fields (defaults as
    ``glints_material_desc_default``): ``method`` (a name of :data:`METHODS`), ``sigma_r``
    (intrinsic roughness, disk units), ``metal`` (a name of :data:`METALS`) or ``eta`` and
    ``k`` (RGB), ``tiling`` (map repeats per unit of uv), ``base_albedo`` (RGB Lambert base),
    ``shadowing``, ``tolerance``, ``subdivision``, ``kappa_p``, ``kappa_r``,
    ``reference_samples``, ``seed``, ``lod_threshold``, ``prefilter``, ``uv_transform``
    (2×3)."""

    def __init__(self, normal_map, *, method="auto", sigma_r=None, metal=None, eta=None, k=None,
                 tiling=None, base_albedo=None, shadowing=None, tolerance=None, subdivision=None,
                 kappa_p=None, kappa_r=None, reference_samples=None, seed=None,
                 lod_threshold=None, prefilter=None, uv_transform=None):
        d = _capi.MaterialDesc()
        _check(_lib.glints_material_desc_init(ctypes.byref(d), ctypes.sizeof(d)))
        d.method = _choice(METHODS, method, "method")
        if (eta is None) != (k is None):
            raise ValueError("give both eta and k, or neither")
        if eta is not None:
            if metal is not None:
                raise ValueError("give either metal or eta and k")
            d.fresnel.metal = 100
            d.fresnel.eta[:] = np.broadcast_to(np.asarray(eta, float), 3)
            d.fresnel.k[:] = np.broadcast_to(np.asarray(k, float), 3)
        elif metal is not None:
            d.fresnel.metal = _choice(METALS, metal, "metal")
        for name, value in [("sigma_r", sigma_r), ("tolerance", tolerance), ("kappa_p", kappa_p),
                            ("kappa_r", kappa_r), ("lod_threshold", lod_threshold)]:
            if value is not None:
                setattr(d, name, float(value))
        for name, value in [("subdivision", subdivision), ("reference_samples", reference_samples),
                            ("seed", seed)]:
            if value is not None:
                setattr(d, name, int(value))
        if shadowing is not None:
            d.shadowing = int(bool(shadowing))
        if prefilter is not None:
            d.prefilter = int(bool(prefilter))
        if tiling is not None:
            d.tiling[:] = np.broadcast_to(np.asarray(tiling, float), 2)
        if base_albedo is not None:
            d.base_albedo[:] = np.broadcast_to(np.asarray(base_albedo, float), 3)
        if uv_transform is not None:
            t = np.asarray(uv_transform, float).reshape(2, 3)
            for r in range(2):
                d.uv_transform[r][:] = t[r]
        h = ctypes.c_void_p()
        _check(_lib.glints_material_new(normal_map._handle, ctypes.byref(d), ctypes.byref(h)))
        self._handle = ctypes.c_void_p(h.value)
        #: The normal map (kept for reference; the material holds its own).
        self.normal_map = normal_map
        #: The method's name.
        self.method = method

    def __del__(self):
        if getattr(self, "_handle", None):
            _lib.glints_material_release(self._handle)
            self._handle = None

    @staticmethod
    def _queries(dtype, center, cov, space, **vectors):
        arrays = {"center": (np.asarray(center, float), 2), "cov": (np.asarray(cov, float), 3)}
        arrays.update({k: (np.asarray(v, float), dtype[k].shape[0]) for k, v in vectors.items()})
        for name, (a, n) in arrays.items():
            if a.ndim == 0 or a.shape[-1] != n:
                raise ValueError(f"{name} must have shape (…, {n}), got {a.shape}")
        shape = np.broadcast_shapes(*(a.shape[:-1] for a, _ in arrays.values()))
        q = np.empty(int(np.prod(shape)), dtype)
        f = q["footprint"]
        f["center"] = np.broadcast_to(arrays["center"][0], shape + (2,)).reshape(-1, 2)
        f["cov"] = np.broadcast_to(arrays["cov"][0], shape + (3,)).reshape(-1, 3)
        f["space"] = _choice(_SPACES, space, "space")
        for k in vectors:
            q[k] = np.broadcast_to(arrays[k][0], shape + (arrays[k][1],)).reshape(-1, arrays[k][1])
        return q, shape

    def pndf(self, half_vector, center, cov, space="texels"):
        """The P-NDF ``D(h)`` per unit projected-disk area, shape ``(…)``."""
        q, shape = self._queries(_capi.PNDF_QUERY, center, cov, space, half_vector=half_vector)
        out = np.empty(len(q))
        _batch(_lib.glints_material_eval_pndf_batch, self._handle, q, out)
        return out.reshape(shape)

    def brdf(self, wi, wo, center, cov, space="texels"):
        """The BRDF ``f(wi, wo)`` per steradian (not times cos θi), RGB, shape ``(…, 3)``."""
        q, shape = self._queries(_capi.BRDF_QUERY, center, cov, space, wi=wi, wo=wo)
        out = np.empty((len(q), 3))
        _batch(_lib.glints_material_eval_brdf_batch, self._handle, q, out)
        return out.reshape(shape + (3,))

    def pdf(self, wi, wo, center, cov, space="texels"):
        """The solid-angle density :meth:`sample` draws ``wi`` with, shape ``(…)``."""
        q, shape = self._queries(_capi.BRDF_QUERY, center, cov, space, wi=wi, wo=wo)
        out = np.empty(len(q))
        _batch(_lib.glints_material_pdf_brdf_batch, self._handle, q, out)
        return out.reshape(shape)

    def brdf_pdf(self, wi, wo, center, cov, space="texels"):
        """:meth:`brdf` and :meth:`pdf` of the same queries, ``(…, 3)`` and ``(…)``, equal
        to theirs bit for bit, from one P-NDF query each instead of two."""
        q, shape = self._queries(_capi.BRDF_QUERY, center, cov, space, wi=wi, wo=wo)
        f, p = np.empty((len(q), 3)), np.empty(len(q))
        _batch(_lib.glints_material_eval_brdf_pdf_batch, self._handle, q, f, p)
        return f.reshape(shape + (3,)), p.reshape(shape)

    def sample(self, wo, u, center, cov, space="texels", pdf=True):
        """Draws ``wi`` from the BRDF for ``wo``, from ``u`` (…, 5) uniforms in [0, 1)
        (:data:`BRDF_SAMPLE_DIMENSIONS`): a :class:`Samples` of arrays of shape ``(…)``.
        With ``pdf=False`` the same directions and lobes without their density (``pdf`` 0,
        the weight the lobe's alone) and no P-NDF query: far cheaper, for estimators that
        do not weight BRDF samples against light samples."""
        q, shape = self._queries(_capi.SAMPLE_QUERY, center, cov, space, wo=wo, u=u)
        out = np.empty(len(q), _capi.BRDF_SAMPLE)
        call = (_lib.glints_material_sample_brdf_batch if pdf
                else _lib.glints_material_sample_brdf_without_pdf_batch)
        _batch(call, self._handle, q, out)
        return Samples(out["wi"].reshape(shape + (3,)), out["weight"].reshape(shape + (3,)),
                       out["pdf"].reshape(shape), out["lobe"].reshape(shape),
                       out["valid"].reshape(shape).astype(bool))

    def albedo(self, wo, center, cov, space="texels"):
        """The directional albedo ``∫ f cos θi dωi`` for ``wo``, RGB, shape ``(…, 3)``."""
        q, shape = self._queries(_capi.SAMPLE_QUERY, center, cov, space, wo=wo,
                                 u=np.zeros(BRDF_SAMPLE_DIMENSIONS))
        out = np.empty((len(q), 3))
        for i in range(len(q)):
            fp = q["footprint"][i:i + 1].copy()
            wo_i = np.ascontiguousarray(q["wo"][i])
            _check(_lib.glints_material_albedo(self._handle, _ptr(fp), _ptr(wo_i), _ptr(out[i])))
        return out.reshape(shape + (3,))
