"""ctypes declarations of include/glints.h: the structs, the functions this package calls and
the library lookup. Struct layouts are checked against the library at load time (the desc
init refuses a size it does not know)."""
import ctypes
import ctypes.util
import os
from ctypes import c_char_p, c_double, c_size_t, c_uint32, c_uint64, c_void_p

import numpy as np

BRDF_SAMPLE_DIMENSIONS = 5


class Fresnel(ctypes.Structure):
    _fields_ = [("metal", c_uint32), ("eta", c_double * 3), ("k", c_double * 3)]


class MaterialDesc(ctypes.Structure):
    _fields_ = [
        ("struct_size", c_uint32),
        ("method", c_uint32),
        ("sigma_r", c_double),
        ("subdivision", c_uint32),
        ("kappa_p", c_double),
        ("kappa_r", c_double),
        ("reference_samples", c_uint64),
        ("seed", c_uint64),
        ("fresnel", Fresnel),
        ("shadowing", c_uint32),
        ("base_albedo", c_double * 3),
        ("tiling", c_double * 2),
        ("tolerance", c_double),
        ("lod_threshold", c_double),
        ("wu25_lod_threshold", c_double),
        ("prefilter", c_uint32),
        ("half_vector", c_uint32),
        ("uv_transform", (c_double * 3) * 2),
    ]


class NormalMapDesc(ctypes.Structure):
    _fields_ = [("struct_size", c_uint32), ("encoding", c_uint32), ("flip_y", c_uint32),
                ("addressing", c_uint32)]


class NormalMapInfo(ctypes.Structure):
    _fields_ = [("width", c_uint32), ("height", c_uint32), ("invalid_texels", c_uint64),
                ("addressing", c_uint32)]


# numpy mirrors of the query structs (aligned=True gives the C layout).
FOOTPRINT = np.dtype([("center", "f8", 2), ("cov", "f8", 3), ("space", "u4")], align=True)
PNDF_QUERY = np.dtype([("footprint", FOOTPRINT), ("half_vector", "f8", 3)], align=True)
BRDF_QUERY = np.dtype([("footprint", FOOTPRINT), ("wi", "f8", 3), ("wo", "f8", 3)], align=True)
SAMPLE_QUERY = np.dtype([("footprint", FOOTPRINT), ("wo", "f8", 3),
                         ("u", "f8", BRDF_SAMPLE_DIMENSIONS)], align=True)
BRDF_SAMPLE = np.dtype([("wi", "f8", 3), ("weight", "f8", 3), ("pdf", "f8"), ("lobe", "u4"),
                        ("valid", "u4")], align=True)
# sizeof in include/glints.h (x86-64 and aarch64 alike).
for _dtype, _size in [(FOOTPRINT, 48), (PNDF_QUERY, 72), (BRDF_QUERY, 96), (SAMPLE_QUERY, 112),
                      (BRDF_SAMPLE, 64)]:
    assert _dtype.itemsize == _size, (_dtype, _size)
assert ctypes.sizeof(MaterialDesc) == 240 and ctypes.sizeof(NormalMapDesc) == 16

_P = c_void_p
_SIGNATURES = {
    "glints_version": (c_char_p, []),
    "glints_last_error_message": (c_char_p, []),
    "glints_error_name": (c_char_p, [c_uint32]),
    "glints_material_desc_init": (c_uint32, [_P, c_uint32]),
    "glints_material_new": (c_uint32, [_P, _P, _P]),
    "glints_material_release": (None, [_P]),
    "glints_material_eval_pndf_batch": (c_uint32, [_P, _P, c_size_t, _P]),
    "glints_material_eval_brdf_batch": (c_uint32, [_P, _P, c_size_t, _P]),
    "glints_material_pdf_brdf_batch": (c_uint32, [_P, _P, c_size_t, _P]),
    "glints_material_eval_brdf_pdf_batch": (c_uint32, [_P, _P, c_size_t, _P, _P]),
    "glints_material_sample_brdf_batch": (c_uint32, [_P, _P, c_size_t, _P]),
    "glints_material_sample_brdf_without_pdf_batch": (c_uint32, [_P, _P, c_size_t, _P]),
    "glints_material_albedo": (c_uint32, [_P, _P, _P, _P]),
    "glints_normal_map_desc_default": (c_uint32, [_P]),
    "glints_normal_map_new_from_buffer": (c_uint32, [_P, c_uint32, c_uint32, c_uint32, c_size_t,
                                                     _P, _P]),
    "glints_normal_map_new_procedural": (c_uint32, [c_uint32, c_uint32, c_uint64, _P]),
    "glints_normal_map_load": (c_uint32, [c_char_p, _P, _P]),
    "glints_normal_map_load_height": (c_uint32, [c_char_p, c_double, c_uint32, _P]),
    "glints_normal_map_get_info": (c_uint32, [_P, _P]),
    "glints_normal_map_release": (None, [_P]),
}


def library_path():
    """Where libglints is loaded from: $GLINTS_LIBRARY, else the copy installed with this
    package, else the dynamic loader's search (e.g. after scripts/install.sh)."""
    env = os.environ.get("GLINTS_LIBRARY")
    if env:
        return env
    bundled = os.path.join(os.path.dirname(__file__), "libglints.so")
    if os.path.exists(bundled):
        return bundled
    found = ctypes.util.find_library("glints")
    if found is None:
        raise OSError("libglints not found: set GLINTS_LIBRARY to the path of libglints.so, "
                      "or reinstall the package from a tree where `cargo build --release` ran")
    return found


def load():
    lib = ctypes.CDLL(library_path())
    for name, (restype, argtypes) in _SIGNATURES.items():
        f = getattr(lib, name)
        f.restype, f.argtypes = restype, argtypes
    return lib
