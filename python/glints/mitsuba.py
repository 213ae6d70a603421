"""The ``glints`` BSDF and the ``glints_path`` integrator for Mitsuba 3 (docs/mitsuba-plugin.md).

    import mitsuba as mi
    mi.set_variant("llvm_ad_rgb")           # or scalar_rgb
    import glints.mitsuba
    glints.mitsuba.register()               # <bsdf type="glints">, <integrator type="glints_path">

The BSDF evaluates, samples and weighs through libglints' batch calls, one call per Mitsuba
call: in a vectorised variant each call carries every lane Mitsuba hands the BSDF. Its
footprint comes from the surface interaction's UV partials (``si.duv_dx``, ``si.duv_dy``),
which ``glints_path`` fills at the camera's hit from the sensor's ray differentials; lanes
without them (later bounces, stock integrators) shade with the map's smooth baseline. The
BSDF reads ``duv_dx`` and ``duv_dy`` as the axes of the footprint's standard deviation in uv
(covariance ``J Jᵀ``, ``J = [duv_dx, duv_dy]``).
"""
import math
import threading

import drjit as dr
import mitsuba as mi
import numpy as np

from . import METHODS, GlintsError, Material, NormalMap

#: Mitsuba's conductor ``material`` names glints has presets for; ``none`` is Mitsuba's
#: default, a perfect mirror (η ≈ 0, k = 1: F = 1 to 4e-9).
MITSUBA_METALS = {"Al": "aluminium", "Ag": "silver", "Au": "gold", "Cu": "copper",
                  "Cr": "chromium", "Fe": "iron", "none": None}
#: Added to a footprint's covariance diagonal (texels²): keeps grazing footprints positive
#: definite.
MIN_FOOTPRINT_VARIANCE = 1e-6
_PARAMETERS = {"normalmap", "alpha", "sigma_r", "material", "eta", "k", "tiling", "method"}


def _rgb(value, name):
    if isinstance(value, (int, float)):
        return [float(value)] * 3
    try:
        rgb = [float(x) for x in value]
    except TypeError:
        raise ValueError(f"glints: '{name}' must be a <float> or an <rgb>, got {value}") from None
    if len(rgb) != 3:
        raise ValueError(f"glints: '{name}' must have 3 components, got {len(rgb)}")
    return rgb


def _is_scalar():
    return not dr.is_jit_v(mi.Float)


class GlintsBSDF:
    """``<bsdf type="glints">``: a conductor whose NDF is the P-NDF of a normal map (its
    methods; :func:`register` derives the current variant's ``mi.BSDF`` with them)."""

    def __init__(self, props):
        mi.BSDF.__init__(self, props)
        unknown = sorted(set(props.keys()) - _PARAMETERS)
        if unknown:
            raise ValueError(f"glints: unreferenced propert{'ies' if len(unknown) > 1 else 'y'} "
                             f"{', '.join(repr(u) for u in unknown)} (the BSDF takes "
                             f"{', '.join(sorted(_PARAMETERS))})")
        if "normalmap" not in props:
            raise ValueError("glints: needs <string name=\"normalmap\" value=\"…\"/> "
                             "(a tangent-space normal map file)")
        path = str(mi.file_resolver().resolve(props["normalmap"]))
        if "alpha" in props and "sigma_r" in props:
            raise ValueError("glints: give either 'alpha' or 'sigma_r', not both")
        if "alpha" in props:
            alpha = float(props["alpha"])
            if not alpha > 0:
                raise ValueError(f"glints: 'alpha' must be > 0, got {alpha}")
            sigma_r = alpha / math.sqrt(2)
        else:
            sigma_r = float(props.get("sigma_r", 0.01))
        method = props.get("method", "auto")
        if method not in METHODS:
            raise ValueError(f"glints: 'method' is '{method}', not one of {', '.join(METHODS)}")
        tiling = float(props.get("tiling", 1.0))
        if not (tiling > 0 and math.isfinite(tiling)):
            raise ValueError(f"glints: 'tiling' must be finite and > 0, got {tiling}")
        if ("eta" in props) != ("k" in props):
            raise ValueError("glints: give both 'eta' and 'k', or neither")
        if "eta" in props and "material" in props:
            raise ValueError("glints: give either 'material' or 'eta' and 'k'")
        if "eta" in props:
            fresnel = {"eta": _rgb(props["eta"], "eta"), "k": _rgb(props["k"], "k")}
        else:
            name = props.get("material", "none")
            if name not in MITSUBA_METALS:
                raise ValueError(f"glints: 'material' '{name}' has no preset here "
                                 f"({', '.join(MITSUBA_METALS)}); give 'eta' and 'k'")
            metal = MITSUBA_METALS[name]
            fresnel = {"metal": metal} if metal else {"eta": [1e-9] * 3, "k": [1.0] * 3}
        try:
            # Mitsuba reads every bitmap as n = 2c − 1 (unorm) in its frame (s, t = n × s).
            self.map = NormalMap.load(path, encoding="unorm")
            self.material = Material(self.map, method=method, sigma_r=sigma_r, **fresnel)
            # Lanes without UV partials: the map's smooth baseline over one whole tile.
            self.baseline = Material(self.map, method="smooth", sigma_r=sigma_r, **fresnel)
        except GlintsError as e:
            raise ValueError(f"glints: {e}") from None
        self.path, self.sigma_r, self.method, self.tiling = path, sigma_r, method, tiling
        # How many glints_path samples are running on this BSDF (its estimator while any
        # is; `sample`, `eval_pdf`): a count, since Mitsuba's scalar variants run samples
        # on several threads at once.
        self._without_d = 0
        flags = (mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide
                 | mi.BSDFFlags.SpatiallyVarying)
        self.m_components = [flags]
        self.m_flags = flags

    # --- lanes between Mitsuba and numpy ------------------------------------------------
    @staticmethod
    def _np(x, n):
        """A Mitsuba value as a (n, lanes) float64 array."""
        return np.asarray(x, dtype=np.float64).reshape(n, -1)

    def _footprints(self, si, lanes):
        """Texel-space centres (N, 2), covariances (N, 3) and whether each lane had UV
        partials."""
        w, h, t = self.map.width, self.map.height, self.tiling
        scale = np.array([[w * t], [h * t]])
        uv = self._np(si.uv, 2) * scale
        dx = self._np(si.duv_dx, 2) * scale
        dy = self._np(si.duv_dy, 2) * scale
        cov = np.stack([dx[0] ** 2 + dy[0] ** 2, dx[0] * dx[1] + dy[0] * dy[1],
                             dx[1] ** 2 + dy[1] ** 2])
        has = (cov[0] * cov[2] - cov[1] ** 2 > 0) & np.isfinite(cov).all(axis=0)
        cov[0] += MIN_FOOTPRINT_VARIANCE
        cov[2] += MIN_FOOTPRINT_VARIANCE
        cov[:, ~has] = np.array([[w * w], [0.0], [h * h]])
        uv, cov = np.broadcast_to(uv, (2, lanes)), np.broadcast_to(cov, (3, lanes))
        return uv.T, cov.T, np.broadcast_to(has, lanes)

    def _split(self, call, si, mask, out_shape, **vectors):
        """``call(material, center, cov, **vectors)`` on the lanes of ``mask``, the P-NDF
        material where a lane has a footprint, the baseline elsewhere; zeros elsewhere."""
        lanes = mask.shape[0]
        center, cov, has = self._footprints(si, lanes)
        out = np.zeros((lanes,) + out_shape)
        for material, sel in [(self.material, mask & has), (self.baseline, mask & ~has)]:
            if sel.any():
                out[sel] = call(material, center[sel], cov[sel],
                                **{k: v[sel] for k, v in vectors.items()})
        return out

    def _lanes(self, si, wo, active, *more):
        """(N, 3) viewer and light directions and the mask of lanes both are above; N is
        the widest of the inputs (Mitsuba may pass width-1 values to broadcast)."""
        inputs = [si.wi, si.uv, si.duv_dx, si.duv_dy, active, *more]
        lanes = max(dr.width(x) for x in inputs + ([wo] if wo is not None else []))
        view = np.broadcast_to(self._np(si.wi, 3).T, (lanes, 3))
        light = None if wo is None else np.broadcast_to(self._np(wo, 3).T, (lanes, 3))
        mask = np.broadcast_to(np.asarray(active, dtype=bool).reshape(-1), lanes).copy()
        mask &= np.isfinite(view).all(axis=1) & (view[:, 2] > 0)
        uv = self._np(si.uv, 2)
        mask &= np.broadcast_to(np.isfinite(uv).all(axis=0), lanes)
        if light is not None:
            mask &= np.isfinite(light).all(axis=1) & (light[:, 2] > 0)
        return view, light, mask

    @staticmethod
    def _float(a):
        return float(a[0]) if _is_scalar() else mi.Float(a.astype(np.float32))

    @staticmethod
    def _vec(cls, a):
        if _is_scalar():
            return cls(*(float(x) for x in a[0]))
        return cls(np.ascontiguousarray(a.T, dtype=np.float32))

    # --- the BSDF interface -------------------------------------------------------------
    def _eval(self, si, wo, active, with_pdf):
        view, light, mask = self._lanes(si, wo, active)
        if not with_pdf:
            f = self._split(lambda m, c, v, wi, wo: m.brdf(wi, wo, c, v), si, mask, (3,),
                            wi=light, wo=view)
            return self._vec(mi.Color3f, f * light[:, 2:3])
        # f and the pdf from one P-NDF query per lane (Material.brdf_pdf).
        def f_and_pdf(m, c, v, wi, wo):
            f, p = m.brdf_pdf(wi, wo, c, v)
            if self._without_d > 0 and m is self.material:
                # Under glints_path's estimator (see `sample`) the P-NDF lanes' BSDF samples
                # take every non-delta emitter: an infinite density gives light samples of
                # those emitters MIS weight 0, of delta emitters 1.
                p = np.full_like(p, np.inf)
            return np.column_stack([f, p])

        fp = self._split(f_and_pdf, si, mask, (4,), wi=light, wo=view)
        return self._vec(mi.Color3f, fp[:, :3] * light[:, 2:3]), self._float(fp[:, 3])

    def eval(self, ctx, si, wo, active=True):
        if not ctx.is_enabled(mi.BSDFFlags.GlossyReflection):
            return self._vec(mi.Color3f, np.zeros((max(dr.width(si.wi), dr.width(wo)), 3)))
        return self._eval(si, wo, active, False)

    def eval_pdf(self, ctx, si, wo, active=True):
        if not ctx.is_enabled(mi.BSDFFlags.GlossyReflection):
            zero = np.zeros((max(dr.width(si.wi), dr.width(wo)), 3))
            return self._vec(mi.Color3f, zero), self._float(zero[:, 0])
        return self._eval(si, wo, active, True)

    def pdf(self, ctx, si, wo, active=True):
        view, light, mask = self._lanes(si, wo, active)
        if not ctx.is_enabled(mi.BSDFFlags.GlossyReflection):
            mask[:] = False
        p = self._split(lambda m, c, v, wi, wo: m.pdf(wi, wo, c, v), si, mask, (), wi=light,
                        wo=view)
        return self._float(p)

    def sample(self, ctx, si, sample1, sample2, active=True):
        view, _, mask = self._lanes(si, None, active, sample1, sample2)
        if not ctx.is_enabled(mi.BSDFFlags.GlossyReflection):
            mask[:] = False
        lanes = view.shape[0]
        s1 = np.broadcast_to(self._np(sample1, 1)[0], lanes)
        s2 = np.broadcast_to(self._np(sample2, 2), (2, lanes))
        # Five uniforms from Mitsuba's three: the lobe choice is unused (no base), sample2
        # places the footprint position, sample1's high and low 12 bits the roughness
        # offset (each uniform to 1/4096).
        hi = np.floor(s1 * 4096.0)
        u = np.stack([np.full(lanes, 0.5), s2[0], s2[1], s1 * 4096.0 - hi,
                      (hi + 0.5) / 4096.0], axis=1)
        u = np.clip(u, 0.0, np.nextafter(1.0, 0.0))

        def draw(m, c, v, wo, u):
            # Under glints_path's estimator the P-NDF lanes draw without D: no P-NDF query,
            # which would cost far more here than anywhere (D where the sample landed, where
            # it is large); the sample then stands alone for the emitters it hits (flagged
            # delta below, so the integrator weights it 1; its pdf is not used).
            without_d = self._without_d > 0 and m is self.material
            s = m.sample(wo, u, c, v, pdf=not without_d)
            pdf = np.ones_like(s.pdf) if without_d else s.pdf
            flag = np.full(len(pdf), float(without_d))
            return np.column_stack([s.wi, s.weight, pdf, s.valid, flag])

        out = self._split(draw, si, mask, (9,), wo=view, u=u)
        valid = out[:, 7] > 0
        bs = mi.BSDFSample3f() if _is_scalar() else dr.zeros(mi.BSDFSample3f, lanes)
        bs.wo = self._vec(mi.Vector3f, out[:, 0:3])
        bs.pdf = self._float(np.where(valid, out[:, 6], 0.0))
        bs.eta = 1.0
        glossy = int(mi.BSDFFlags.GlossyReflection)
        alone = glossy | int(mi.BSDFFlags.DeltaReflection)
        types = np.where(valid, np.where(out[:, 8] > 0, alone, glossy), 0).astype(np.uint32)
        bs.sampled_type = int(types[0]) if _is_scalar() else mi.UInt32(types)
        bs.sampled_component = 0 if _is_scalar() else mi.UInt32(np.zeros(lanes, np.uint32))
        return bs, self._vec(mi.Color3f, np.where(valid[:, None], out[:, 3:6], 0.0))

    def traverse(self, callback):
        pass

    def to_string(self):
        return (f"GlintsBSDF[normalmap=\"{self.path}\", sigma_r={self.sigma_r}, "
                f"method={self.method}, tiling={self.tiling}]")


def _not(mask):
    """Logical not of a mask, a Python bool in scalar variants."""
    return (not mask) if isinstance(mask, bool) else ~mask


#: Guards the glints BSDFs' counts of running glints_path samples.
_ESTIMATOR_LOCK = threading.Lock()


def _mis(a, b):
    """Power heuristic, as Mitsuba's path integrator."""
    a2, b2 = a * a, b * b
    w = a2 / (a2 + b2)
    return dr.select(dr.isfinite(w), w, 0.0)


class GlintsPathIntegrator:
    """``<integrator type="glints_path">``: Mitsuba's path tracer (next-event estimation and
    BSDF sampling by MIS, Russian roulette) that also hands the BSDF, at the camera's hit,
    the footprint of its pixel: every camera ray goes through its pixel's centre (a pinhole
    sensor's), and its footprint is a Gaussian of ``footprint_sigma`` pixels (default 0.5)
    from the sensor's ray differentials. With a ``box`` film filter every sample of a pixel
    then sees the P-NDF of the whole pixel filter, as ``glints render`` at one sample per
    pixel: the only noise left is the light transport's, and other materials are not
    antialiased (the pixel's footprint is the glints BSDF's filter). Parameters as
    ``path``: ``max_depth`` (−1: no limit), ``rr_depth``, ``hide_emitters``."""

    def __init__(self, props):
        mi.SamplingIntegrator.__init__(self, props)
        self.max_depth = int(props.get("max_depth", -1))
        self.rr_depth = int(props.get("rr_depth", 5))
        self.hide_emitters = bool(props.get("hide_emitters", False))
        self.footprint_sigma = float(props.get("footprint_sigma", 0.5))
        if not (self.footprint_sigma > 0 and math.isfinite(self.footprint_sigma)):
            raise ValueError(f"glints_path: 'footprint_sigma' must be finite and > 0, got "
                             f"{self.footprint_sigma}")
        if self.max_depth < 0 and self.max_depth != -1:
            raise ValueError("glints_path: 'max_depth' must be -1 (no limit) or >= 0")
        if self.rr_depth <= 0:
            raise ValueError("glints_path: 'rr_depth' must be > 0")
        unknown = sorted(set(props.keys()) - {"max_depth", "rr_depth", "hide_emitters",
                                              "footprint_sigma"})
        if unknown:
            raise ValueError(f"glints_path: unreferenced property {', '.join(unknown)}")

    def _centre_ray(self, scene, sampler, ray):
        """``ray`` moved to the centre of its pixel (a pinhole's: the origin is kept), its
        differentials through the next pixels' centres. Image-plane coordinates of the
        sensor's frame are linear in pixels; Mitsuba's differentials (scaled by 1/√spp)
        give the step per pixel."""
        sensor = scene.sensors()[0]
        to_world = sensor.world_transform()
        to_local = to_world.inverse()

        def plane(d):
            v = to_local @ d
            return mi.Point2f(v.x / v.z, v.y / v.z)

        def direction(q):
            return dr.normalize(to_world @ mi.Vector3f(q.x, q.y, 1.0))

        per_pixel = math.sqrt(sampler.sample_count())
        p = plane(ray.d)
        step_x = (plane(ray.d_x) - p) * per_pixel
        step_y = (plane(ray.d_y) - p) * per_pixel
        size = sensor.film().crop_size()
        px = p.x / step_x.x + 0.5 * size[0]
        py = p.y / step_y.y + 0.5 * size[1]
        centre = p + step_x * (dr.floor(px) + 0.5 - px) + step_y * (dr.floor(py) + 0.5 - py)
        out = mi.RayDifferential3f(ray)
        out.d = direction(centre)
        out.d_x = direction(centre + step_x)
        out.d_y = direction(centre + step_y)
        out.o_x = out.o_y = ray.o
        out.has_differentials = True
        return out

    def _emitted(self, scene, si, active):
        if _is_scalar():
            e = si.emitter(scene)
            return e.eval(si) if (active and e is not None) else mi.Spectrum(0.0)
        return si.emitter(scene, active).eval(si, active)

    def sample(self, scene, sampler, ray_, medium=None, active=True):
        """One camera sample's radiance. On the glints BSDFs' P-NDF lanes the estimator is
        `glints render`'s (docs/sampling.md): BSDF samples drawn without `D` (no P-NDF
        query) take every non-delta emitter they hit at full weight, light samples only the
        delta emitters; elsewhere next-event estimation and BSDF sampling by MIS."""
        glints = [b for b in (shape.bsdf() for shape in scene.shapes())
                  if hasattr(b, "_without_d")]
        with _ESTIMATOR_LOCK:
            for b in glints:
                b._without_d += 1
        try:
            return self._radiance(scene, sampler, ray_, active)
        finally:
            with _ESTIMATOR_LOCK:
                for b in glints:
                    b._without_d -= 1

    def _radiance(self, scene, sampler, ray_, active):
        scalar = _is_scalar()
        max_depth = 0xFFFFFFFF if self.max_depth < 0 else self.max_depth
        ctx = mi.BSDFContext()
        ray_ = self._centre_ray(scene, sampler, ray_)
        ray = mi.Ray3f(ray_)
        active = mi.Bool(active)
        throughput = mi.Spectrum(1.0)
        result = mi.Spectrum(0.0)
        depth = mi.UInt32(0)
        prev_si = dr.zeros(mi.SurfaceInteraction3f)
        prev_pdf = mi.Float(1.0)
        prev_delta = mi.Bool(True)
        valid_ray = mi.Bool(False)
        first = True
        area_lights = any(not mi.has_flag(e.flags(), mi.EmitterFlags.Delta)
                          for e in scene.emitters())
        while dr.any(active):
            si = scene.ray_intersect(ray, mi.RayFlags.All, first, active)
            if first:
                # UV partials per pixel step, as the axes of footprint_sigma pixels.
                si.compute_uv_partials(ray_)
                si.duv_dx = si.duv_dx * self.footprint_sigma
                si.duv_dy = si.duv_dy * self.footprint_sigma
            # Emitters hit by the path (MIS against next-event estimation).
            ds = mi.DirectionSample3f(scene, si, prev_si)
            em_pdf = mi.Float(0.0)
            hit_emitter = (ds.emitter is not None) if scalar else (ds.emitter != None)  # noqa: E711
            if dr.any(_not(prev_delta) & hit_emitter):
                em_pdf = scene.pdf_emitter_direction(prev_si, ds, _not(prev_delta) & hit_emitter)
            w_bsdf = dr.select(prev_delta, 1.0, _mis(prev_pdf, em_pdf))
            seen = active & _not(mi.Bool(self.hide_emitters) & (depth == 0))
            result = dr.fma(throughput, self._emitted(scene, si, seen) * w_bsdf, result)
            valid_ray |= active & si.is_valid()
            active_next = active & si.is_valid() & (depth + 1 < max_depth)
            if not dr.any(active_next):
                break
            bsdf = si.bsdf(ray)
            # Next-event estimation.
            if scalar:
                smooth = active_next and mi.has_flag(bsdf.flags(), mi.BSDFFlags.Smooth)
            else:
                smooth = active_next & mi.has_flag(bsdf.flags(), mi.BSDFFlags.Smooth)
            ds, em_weight = scene.sample_emitter_direction(si, sampler.next_2d(), True, smooth)
            smooth &= ds.pdf != 0.0
            wo = si.to_local(ds.d)
            if scalar:
                value, bsdf_pdf = (bsdf.eval_pdf(ctx, si, wo, smooth) if smooth
                                   else (mi.Spectrum(0.0), 0.0))
            else:
                value, bsdf_pdf = bsdf.eval_pdf(ctx, si, wo, smooth)
            w_em = dr.select(ds.delta, 1.0, _mis(ds.pdf, bsdf_pdf))
            result = dr.select(smooth, dr.fma(throughput, value * em_weight * w_em, result),
                               result)
            # BSDF sampling (skipped at the last vertex when only delta emitters light the
            # scene: no sampled direction can reach one).
            s1, s2 = sampler.next_1d(), sampler.next_2d()
            if scalar and not active_next:
                break
            if not area_lights and not dr.any(active_next & (depth + 2 < max_depth)):
                break
            bs, weight = bsdf.sample(ctx, si, s1, s2, active_next)
            ray = si.spawn_ray(si.to_world(bs.wo))
            throughput = dr.select(active_next, throughput * weight, 0.0)
            prev_si = si
            prev_pdf = bs.pdf
            prev_delta = mi.has_flag(bs.sampled_type, mi.BSDFFlags.Delta)
            depth = depth + 1
            # Russian roulette from rr_depth on.
            q = dr.minimum(dr.max(throughput), 0.95)
            rr = active_next & (depth >= self.rr_depth)
            survive = sampler.next_1d() < q
            throughput = dr.select(rr, throughput / dr.maximum(q, 1e-30), throughput)
            active = active_next & (_not(rr) | survive) & (dr.max(throughput) != 0.0) & (bs.pdf > 0.0)
            first = False
        return result, valid_ray, []

    def to_string(self):
        return f"GlintsPathIntegrator[max_depth={self.max_depth}, rr_depth={self.rr_depth}]"


def _derive(methods, base):
    body = {k: v for k, v in vars(methods).items() if k not in ("__dict__", "__weakref__")}
    return type(methods.__name__, (base,), body)


def register():
    """Registers ``glints`` (BSDF) and ``glints_path`` (integrator) with the current variant.
    In a JIT variant (``llvm_ad_rgb``, ``cuda_ad_rgb``) it also turns off symbolic loops,
    calls and conditionals: the BSDF hands evaluated lanes to the C library."""
    if not _is_scalar():
        for flag in (dr.JitFlag.SymbolicLoops, dr.JitFlag.SymbolicCalls,
                     dr.JitFlag.SymbolicConditionals):
            dr.set_flag(flag, False)
    # The classes derive from the variant's own mi.BSDF and mi.SamplingIntegrator (nanobind
    # types take one base: the methods are copied).
    bsdf = _derive(GlintsBSDF, mi.BSDF)
    integrator = _derive(GlintsPathIntegrator, mi.SamplingIntegrator)
    mi.register_bsdf("glints", lambda props: bsdf(props))
    mi.register_integrator("glints_path", lambda props: integrator(props))
