"""The glints BSDF and glints_path integrator inside Mitsuba 3 (from PyPI): renders against
`glints render` of the same XML scene, a chi-square test of sample/pdf through Mitsuba's own
sampler interface, the BSDF against the numpy layer for every documented parameter, and
bad parameters."""
import math
import os
import subprocess

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SCENES = os.path.join(ROOT, "scenes", "mitsuba")
GLINTS = os.environ.get("GLINTS_BIN", os.path.join(ROOT, "target", "release", "glints"))
MAP = os.path.join(SCENES, "glints-plane", "scratches.exr")


def use(variant):
    mi.set_variant(variant)
    import glints.mitsuba
    glints.mitsuba.register()


def blocks(img, b=8):
    h, w, c = img.shape
    return img[: h // b * b, : w // b * b].reshape(h // b, b, w // b, b, c).mean(axis=(1, 3))


def glints_render(xml, tmp_path, **defines):
    out = str(tmp_path / "glints.exr")
    cmd = [GLINTS, "render", xml, "-o", out]
    for k, v in defines.items():
        cmd += ["-D", f"{k}={v}"]
    subprocess.run(cmd, check=True, capture_output=True)
    return np.array(mi.Bitmap(out), dtype=np.float64)[:, :, :3]


def mitsuba_render(xml, seed, **defines):
    scene = mi.load_file(xml, **{k: str(v) for k, v in defines.items()})
    return np.array(mi.render(scene, seed=seed), dtype=np.float64)[:, :, :3]


# Small films: 64×48 (48 blocks of 8×8), the map tiled 0.5 times to keep the texels per pixel
# of the 128×96 default (2 across a pixel).
SMALL = {"width": 64, "height": 48, "tiling": 0.5}


@pytest.mark.parametrize("variant,scene,spp,ref_spp,block_sigmas", [
    # Point light: the pixel-centred footprint leaves no noise but float32 rounding in
    # Mitsuba's rays (2 % of pixels move between seeds).
    ("scalar_rgb", "glints-plane-point", 1, 1, 4.0),
    ("llvm_ad_rgb", "glints-plane-point", 1, 1, 4.0),
    # The sky: glints_path's BSDF samples without D take it at full weight where glints
    # render weights its light and BSDF samples (the same expectation, other noise; the
    # BSDF samples' emitter hits weighted by MIS instead of 1 move the mean by 3 %). The
    # mean only: blocks along the horizon and the plane's edges differ by 2–19 % with
    # either estimator (not explained yet, docs/mitsuba-plugin.md).
    ("llvm_ad_rgb", "glints-plane-envmap", 64, 256, None),
])
def test_render_agrees_with_glints_render(variant, scene, spp, ref_spp, block_sigmas, tmp_path):
    """mi.render of <bsdf type="glints"> under glints_path against `glints render` of the same
    file: means within 1 %, and (given `block_sigmas`) every 8×8 block within `block_sigmas`
    standard deviations of the blocks' noise (measured from two Mitsuba seeds) plus 1 % of
    the block mean (float32 against float64 geometry)."""
    use(variant)
    xml = os.path.join(SCENES, f"{scene}.xml")
    a = mitsuba_render(xml, 1, spp=spp, **SMALL)
    b = mitsuba_render(xml, 2, spp=spp, **SMALL)
    ref = glints_render(xml, tmp_path, spp=ref_spp, **SMALL)
    mean = (a + b) / 2
    assert abs(mean.mean() / ref.mean() - 1) < 0.01, (mean.mean(), ref.mean())
    if block_sigmas is None:
        return
    ba, bb, br = blocks(a), blocks(b), blocks(ref)
    # Noise of the two-seed mean per block: |a − b|/2 per block, pooled over the image
    # relative to each block's mean (single blocks' differences are too few to stand alone).
    rel = np.sqrt((((ba - bb) / 2) ** 2).mean() / (br ** 2).mean())
    # The reference's own noise at ref_spp against ours at 2·spp.
    rel *= math.sqrt(1 + 2 * spp / ref_spp)
    bm = (ba + bb) / 2
    tol = block_sigmas * rel * np.abs(br) + 0.01 * np.abs(br) + 1e-4 * br.mean()
    bad = np.abs(bm - br) > tol
    assert not bad.any(), (bm[bad], br[bad], tol[bad], rel)


def adapter(xml, wi, sigma_texels):
    """Sample and pdf functions for mi.chi2.ChiSquareTest: a surface interaction with a
    footprint of `sigma_texels` on the 256² map (as glints_path would set it)."""
    bsdf = mi.load_string(f'<bsdf version="3.0.0" type="glints">{xml}</bsdf>')

    def interaction(n):
        si = dr.zeros(mi.SurfaceInteraction3f, n)
        si.wi = mi.Vector3f(wi)
        si.uv = mi.Point2f(0.3, 0.6)
        si.duv_dx = mi.Vector2f(sigma_texels / 256, 0)
        si.duv_dy = mi.Vector2f(0, sigma_texels / 256)
        return si

    def sample(s):
        n = dr.width(s)
        bs, weight = bsdf.sample(mi.BSDFContext(), interaction(n), s[0], mi.Point2f(s[1], s[2]))
        w = dr.select(dr.all(weight == 0), 0.0, 1.0)
        return bs.wo, mi.Float(w)

    def pdf(wo):
        return bsdf.pdf(mi.BSDFContext(), interaction(dr.width(wo)), wo)

    return sample, pdf


@pytest.mark.parametrize("wi", [[0.0, 0.0, 1.0], [0.5, -0.3, 0.81]])
def test_chi2_sample_matches_pdf(wi, monkeypatch, tmp_path):
    """Mitsuba's chi-square test (its sampler interface: sample1, sample2) of the glints
    BSDF's sample against its pdf, at a footprint of several texels' normals."""
    monkeypatch.chdir(tmp_path)  # a failing test writes chi2_data.py here
    use("llvm_ad_rgb")
    wi = [float(x) for x in np.array(wi) / np.linalg.norm(wi)]
    xml = f'<string name="normalmap" value="{MAP}"/><float name="alpha" value="0.4"/>'
    sample, pdf = adapter(xml, wi, 0.5)
    test = mi.chi2.ChiSquareTest(domain=mi.chi2.SphericalDomain(), sample_func=sample,
                                 pdf_func=pdf, sample_dim=3, sample_count=100_000, res=32,
                                 ires=4)
    assert test.run(), test.messages


def test_chi2_rejects_a_wrong_pdf(monkeypatch, tmp_path):
    """The chi-square check can fail: the same samples against a pdf 20 % too high on one
    hemisphere half."""
    monkeypatch.chdir(tmp_path)
    use("llvm_ad_rgb")
    xml = f'<string name="normalmap" value="{MAP}"/><float name="alpha" value="0.4"/>'
    sample, pdf = adapter(xml, [0.0, 0.0, 1.0], 0.5)

    def wrong(wo):
        return pdf(wo) * dr.select(wo.x > 0, 1.2, 1.0)

    test = mi.chi2.ChiSquareTest(domain=mi.chi2.SphericalDomain(), sample_func=sample,
                                 pdf_func=wrong, sample_dim=3, sample_count=100_000, res=32,
                                 ires=4)
    assert not test.run()


PARAMETER_CASES = [
    # (XML parameters, the Material keyword arguments they mean, tiling)
    # No material: Mitsuba's default "none", F = 1.
    ('<float name="alpha" value="0.05"/>', {"sigma_r": 0.05 / math.sqrt(2), "eta": 1e-9, "k": 1.0},
     1.0),
    ('<float name="sigma_r" value="0.02"/><string name="material" value="Au"/>',
     {"sigma_r": 0.02, "metal": "gold"}, 1.0),
    ('<rgb name="eta" value="0.2, 0.9, 1.1"/><rgb name="k" value="3.9, 2.4, 2.1"/>'
     '<float name="tiling" value="3"/><string name="method" value="exact"/>',
     {"sigma_r": 0.01, "eta": [0.2, 0.9, 1.1], "k": [3.9, 2.4, 2.1], "method": "exact"}, 3.0),
    ('<float name="eta" value="1.5"/><float name="k" value="2"/><string name="method" value="smooth"/>',
     {"sigma_r": 0.01, "eta": 1.5, "k": 2.0, "method": "smooth"}, 1.0),
]


@pytest.mark.parametrize("variant", ["scalar_rgb", "llvm_ad_rgb"])
@pytest.mark.parametrize("xml,kwargs,tiling", PARAMETER_CASES)
def test_bsdf_is_the_material_the_parameters_name(variant, xml, kwargs, tiling):
    """eval, pdf and eval_pdf of <bsdf type="glints"> equal the numpy layer's material with
    the documented meaning of each parameter: the map read as n = 2c − 1 in Mitsuba's frame,
    the footprint centre (u·W, v·H)·tiling in texels and its axes duv_dx, duv_dy."""
    use(variant)
    import glints
    bsdf = mi.load_string(f'<bsdf version="3.0.0" type="glints">'
                          f'<string name="normalmap" value="{MAP}"/>{xml}</bsdf>')
    mat = glints.Material(glints.NormalMap.load(MAP, encoding="unorm"), **kwargs)
    wi, wo = np.array([0.3, -0.2, 0.93]), np.array([-0.25, 0.3, 0.92])
    wi, wo = wi / np.linalg.norm(wi), wo / np.linalg.norm(wo)
    uv, dx, dy = (0.41, 0.73), (0.006, 0.001), (-0.002, 0.009)
    si = mi.SurfaceInteraction3f() if variant == "scalar_rgb" else dr.zeros(mi.SurfaceInteraction3f, 1)
    si.wi, si.uv = mi.Vector3f(*map(float, wi)), mi.Point2f(*uv)
    si.duv_dx, si.duv_dy = mi.Vector2f(*dx), mi.Vector2f(*dy)
    ctx, light = mi.BSDFContext(), mi.Vector3f(*map(float, wo))
    value = np.array(bsdf.eval(ctx, si, light)).ravel()
    p = float(np.array(bsdf.pdf(ctx, si, light)).ravel()[0])
    v2, p2 = bsdf.eval_pdf(ctx, si, light)
    s = 256 * tiling
    center = [uv[0] * s, uv[1] * s]
    jx, jy = np.array(dx) * s, np.array(dy) * s
    cov = [jx[0] ** 2 + jy[0] ** 2, jx[0] * jx[1] + jy[0] * jy[1], jx[1] ** 2 + jy[1] ** 2]
    f = mat.brdf(wo, wi, center, cov) * wo[2]
    assert f.max() > 1e-3  # the case reflects something
    np.testing.assert_allclose(value, f, rtol=2e-5)  # float32 inputs
    np.testing.assert_allclose(p, mat.pdf(wo, wi, center, cov), rtol=2e-5)
    np.testing.assert_allclose(np.array(v2).ravel(), value, rtol=1e-6)
    assert abs(float(np.array(p2).ravel()[0]) - p) <= 1e-6 * p


def _bits(x):
    """A Mitsuba value's float32 bits, lanes last."""
    return np.ascontiguousarray(np.array(x, dtype=np.float32)).view(np.uint32)


@pytest.mark.parametrize("variant", ["scalar_rgb", "llvm_ad_rgb"])
def test_eval_pdf_is_eval_and_pdf_bit_for_bit(variant):
    """eval_pdf of <bsdf type="glints"> (one C call: f and the pdf from one P-NDF query per
    lane) answers what eval and pdf answer, bit for bit: lanes near the specular peak and
    anywhere, grazing, with the light or the viewer below the surface, without UV partials
    (the smooth baseline) and inactive; in llvm_ad_rgb 3000 lanes in one call, split over
    threads. Not vacuous: many lanes reflect a glint, and the zero lanes are zero in all."""
    use(variant)
    bsdf = mi.load_string(f'<bsdf version="3.0.0" type="glints"><string name="normalmap" '
                          f'value="{MAP}"/><float name="alpha" value="0.05"/>'
                          '<string name="material" value="Au"/></bsdf>')
    rng = np.random.default_rng(7)
    n = 40 if variant == "scalar_rgb" else 3000
    view = np.column_stack([rng.uniform(-0.6, 0.6, (n, 2)), np.ones(n)])
    view[::11] = [0.99, 0.0, 0.002]  # grazing
    view /= np.linalg.norm(view, axis=1, keepdims=True)
    h = np.column_stack([rng.uniform(-0.08, 0.08, (n, 2)), np.ones(n)])
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    light = 2 * (view * h).sum(axis=1, keepdims=True) * h - view  # mirror directions
    light[1::5] = rng.normal(size=(len(light[1::5]), 3))          # anywhere, some below
    light[2::9, 2] = -np.abs(light[2::9, 2]) - 1e-3                # light below
    view[3::13, 2] = -view[3::13, 2]                               # viewer below
    uv = rng.random((n, 2))
    dx = np.column_stack([rng.uniform(0.5, 3.0, n) / 256, np.zeros(n)])
    dy = np.column_stack([np.zeros(n), rng.uniform(0.5, 3.0, n) / 256])
    dx[::4] = dy[::4] = 0.0                                        # no partials: baseline
    active = rng.random(n) > 0.1
    ctx = mi.BSDFContext()
    if variant == "scalar_rgb":
        lanes = []
        for i in range(n):
            si = mi.SurfaceInteraction3f()
            si.wi, si.uv = mi.Vector3f(*map(float, view[i])), mi.Point2f(*map(float, uv[i]))
            si.duv_dx, si.duv_dy = mi.Vector2f(*map(float, dx[i])), mi.Vector2f(*map(float, dy[i]))
            wo, a = mi.Vector3f(*map(float, light[i])), bool(active[i])
            v, p = bsdf.eval_pdf(ctx, si, wo, a)
            lanes.append((_bits(v), _bits(p), _bits(bsdf.eval(ctx, si, wo, a)),
                          _bits(bsdf.pdf(ctx, si, wo, a))))
        value, pdf, want_value, want_pdf = (np.array(x) for x in zip(*lanes))
    else:
        si = dr.zeros(mi.SurfaceInteraction3f, n)
        si.wi = mi.Vector3f(view.T.astype(np.float32))
        si.uv = mi.Point2f(uv.T.astype(np.float32))
        si.duv_dx = mi.Vector2f(dx.T.astype(np.float32))
        si.duv_dy = mi.Vector2f(dy.T.astype(np.float32))
        wo, a = mi.Vector3f(light.T.astype(np.float32)), mi.Bool(active)
        v, p = bsdf.eval_pdf(ctx, si, wo, a)
        value, pdf = _bits(v).T, _bits(p)
        want_value, want_pdf = _bits(bsdf.eval(ctx, si, wo, a)).T, _bits(bsdf.pdf(ctx, si, wo, a))
    np.testing.assert_array_equal(value, want_value)
    np.testing.assert_array_equal(pdf, want_pdf)
    f, p = value.view(np.float32).reshape(n, 3), pdf.view(np.float32).reshape(n)
    assert (p > 0).sum() > n // 3, (p > 0).sum()
    assert (f[:, 0] > 0.5).sum() > n // 20, np.sort(f[:, 0])[-10:]  # glints
    zero = ~active | (light[:, 2] <= 0) | (view[:, 2] <= 0)
    assert zero.any() and (p[zero] == 0).all() and (f[zero] == 0).all()


@pytest.mark.parametrize("xml,message", [
    ("", 'needs <string name="normalmap"'),
    ('<string name="normalmap" value="missing.exr"/>', "GLINTS_ERROR_IO"),
    ('<string name="normalmap" value="{map}"/><float name="alpha" value="-0.1"/>',
     "'alpha' must be > 0, got -0.1"),
    ('<string name="normalmap" value="{map}"/><float name="alpha" value="0.4"/>'
     '<float name="sigma_r" value="0.1"/>', "either 'alpha' or 'sigma_r'"),
    ('<string name="normalmap" value="{map}"/><float name="sigma_r" value="2"/>',
     "sigma_r = 2.0 must be in [0, 1)"),
    ('<string name="normalmap" value="{map}"/><string name="method" value="fast"/>',
     "'method' is 'fast', not one of exact"),
    ('<string name="normalmap" value="{map}"/><string name="material" value="Unobtainium"/>',
     "'material' 'Unobtainium' has no preset here"),
    ('<string name="normalmap" value="{map}"/><float name="eta" value="1.5"/>',
     "both 'eta' and 'k'"),
    ('<string name="normalmap" value="{map}"/><float name="tiling" value="0"/>',
     "'tiling' must be finite and > 0, got 0.0"),
    ('<string name="normalmap" value="{map}"/><float name="roughness" value="0.1"/>',
     "unreferenced property 'roughness'"),
])
def test_bad_parameters_are_mitsuba_errors(xml, message):
    """Mitsuba's loader reports the plugin, the place in the file and what was wrong."""
    use("scalar_rgb")
    with pytest.raises(RuntimeError) as e:
        mi.load_string('<scene version="3.0.0"><shape type="rectangle">'
                       f'<bsdf type="glints">{xml.format(map=MAP)}</bsdf></shape></scene>')
    text = str(e.value)
    assert 'failed to instantiate bsdf plugin of type "glints"' in text
    assert "line 1" in text and message in text, text


def test_glints_path_parameters():
    """footprint_sigma scales the footprint (a wider one blurs the glints: lower peaks, the
    same mean within 2 %); max_depth = 1 sees emitters only (a black plane); bad values are
    errors."""
    use("llvm_ad_rgb")
    xml = os.path.join(SCENES, "glints-plane-point.xml")

    def render(integrator):
        scene = mi.load_file(xml, spp="1", **{k: str(v) for k, v in SMALL.items()})
        d = {"type": "glints_path", "max_depth": 2, **integrator}
        return np.array(mi.render(scene, integrator=mi.load_dict(d)), dtype=np.float64)

    sharp, wide = render({"footprint_sigma": 0.5}), render({"footprint_sigma": 2.0})
    assert wide.max() < 0.5 * sharp.max()
    assert abs(wide.mean() / sharp.mean() - 1) < 0.02
    assert render({"max_depth": 1}).max() == 0.0
    assert render({"rr_depth": 1, "hide_emitters": True}).mean() > 0
    with pytest.raises(RuntimeError, match="'footprint_sigma' must be finite and > 0"):
        mi.load_dict({"type": "glints_path", "footprint_sigma": -1.0})
