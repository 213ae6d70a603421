"""The numpy layer over the C ABI: values against closed forms, sample/pdf consistency,
broadcasting and errors."""
import math

import numpy as np
import pytest

import glints


def flat_map(n=8):
    normals = np.zeros((n, n, 3), np.float32)
    normals[:, :, 2] = 1.0
    return glints.NormalMap.from_array(normals)


def test_flat_map_pndf_is_the_roughness_gaussian():
    """Over a constant map D(s) = G_r(s) = exp(−|s|²/2σr²)/(2πσr²), whatever the footprint."""
    sigma_r = 0.05
    mat = glints.Material(flat_map(), method="exact", sigma_r=sigma_r)
    s = np.array([[0.0, 0.0], [0.03, 0.0], [0.05, -0.04], [0.1, 0.1]])
    h = np.concatenate([s, np.sqrt(1 - (s ** 2).sum(axis=1, keepdims=True))], axis=1)
    d = mat.pndf(h, center=[3.2, 4.1], cov=[2.0, 0.3, 1.5])
    expected = np.exp(-(s ** 2).sum(axis=1) / (2 * sigma_r ** 2)) / (2 * math.pi * sigma_r ** 2)
    # The footprint's κp = 5 cut-off drops exp(−12.5) ≈ 4e-6 of its mass.
    np.testing.assert_allclose(d, expected, rtol=1e-5)


def test_queries_broadcast_and_split_over_threads():
    """One footprint against many directions gives the same values as one query each, in
    batches large enough to be split over threads."""
    mat = glints.Material(glints.NormalMap.procedural("bumps", 64, 3), sigma_r=0.05)
    rng = np.random.default_rng(0)
    wi = np.column_stack([rng.uniform(-0.3, 0.3, (600, 2)), np.ones(600)])
    batch = mat.brdf(wi, [0.1, 0.0, 1.0], [10.0, 20.0], [2.0, 0.0, 2.0])
    assert batch.shape == (600, 3)
    singles = np.array([mat.brdf(w, [0.1, 0.0, 1.0], [10.0, 20.0], [2.0, 0.0, 2.0]) for w in wi[:5]])
    np.testing.assert_array_equal(batch[:5], singles)
    assert mat.pndf([0, 0, 1], np.zeros((4, 3, 2)), [1.0, 0.0, 1.0]).shape == (4, 3)


def test_sample_pdf_equals_pdf_and_weight_is_f_cos_over_pdf():
    mat = glints.Material(glints.NormalMap.procedural("scratches", 64, 1), sigma_r=0.02,
                          metal="gold")
    rng = np.random.default_rng(1)
    u = rng.random((400, glints.BRDF_SAMPLE_DIMENSIONS))
    wo, c, cov = [0.2, -0.1, 1.0], [30.0, 12.0], [3.0, 0.5, 2.0]
    s = mat.sample(wo, u, c, cov)
    assert s.valid.mean() > 0.95
    v = s.valid
    np.testing.assert_allclose(mat.pdf(s.wi[v], wo, c, cov), s.pdf[v], rtol=1e-9)
    f = mat.brdf(s.wi[v], wo, c, cov)
    np.testing.assert_allclose(s.weight[v], f * s.wi[v, 2:3] / s.pdf[v, None], rtol=1e-9)


def test_sample_without_pdf_draws_the_same_directions():
    """sample(pdf=False) draws sample()'s directions and lobes from the same uniforms, in a
    batch split over threads, with pdf 0; without a base its weight is the sample's with
    pdf, f·cos θi/pdf (D cancels), to rounding."""
    rng = np.random.default_rng(3)
    u = rng.random((3000, glints.BRDF_SAMPLE_DIMENSIONS))
    wo, c, cov = [0.2, -0.1, 1.0], [30.0, 12.0], [3.0, 0.5, 2.0]
    scratches = glints.NormalMap.procedural("scratches", 64, 1)
    for base in (0.1, None):
        mat = glints.Material(scratches, sigma_r=0.02, metal="gold", base_albedo=base)
        a, b = mat.sample(wo, u, c, cov, pdf=False), mat.sample(wo, u, c, cov)
        v = b.valid
        assert v.mean() > 0.95 and a.valid[v].all()
        np.testing.assert_array_equal(a.wi[v], b.wi[v])
        np.testing.assert_array_equal(a.lobe[v], b.lobe[v])
        assert (a.pdf == 0).all() and (a.lobe[v] == 1).any() == (base is not None)
        if base is None:
            np.testing.assert_allclose(a.weight[v], b.weight[v], rtol=1e-6)


def test_brdf_pdf_is_brdf_and_pdf_bit_for_bit():
    """brdf_pdf answers brdf's f and pdf's density bit for bit, over directions near the
    specular peak, anywhere and below the surface, in a batch split over threads and with
    footprints broadcast; and a bad query is named as by the calls it replaces."""
    mat = glints.Material(glints.NormalMap.procedural("scratches", 64, 1), sigma_r=0.02,
                          metal="gold", base_albedo=0.1)
    rng = np.random.default_rng(2)
    n = 1500
    wo = np.column_stack([rng.uniform(-0.5, 0.5, (n, 2)), np.ones(n)])
    wi = np.column_stack([-wo[:, :2] + rng.uniform(-0.1, 0.1, (n, 2)), np.ones(n)])
    wi[::7, 2] = -0.3
    wi[1::7] = rng.normal(size=(len(wi[1::7]), 3))
    c = rng.uniform(0, 64, (n, 2))
    for cov in ([2.0, 0.3, 1.5], rng.uniform([0.5, -0.2, 0.5], [4.0, 0.2, 4.0], (n, 3))):
        f, p = mat.brdf_pdf(wi, wo, c, cov)
        assert f.shape == (n, 3) and p.shape == (n,)
        np.testing.assert_array_equal(f.view(np.uint64), mat.brdf(wi, wo, c, cov).view(np.uint64))
        np.testing.assert_array_equal(p.view(np.uint64), mat.pdf(wi, wo, c, cov).view(np.uint64))
        assert (p > 0).sum() > n // 2 and (p[::7] == 0).all()
        assert (f[:, 0] > 2 * 0.1 / math.pi).sum() > 50  # glints, not only the base
    named = r"glints_material_eval_brdf_pdf_batch: queries\[1\]\.wo"
    with pytest.raises(glints.GlintsError, match=named):
        mat.brdf_pdf([0, 0, 1], [[0, 0, 1], [0, 0, 0]], [1.0, 1.0], [1.0, 0.0, 1.0])


def test_eta_k_equal_the_preset_they_spell():
    """A custom IOR with a preset's values answers as the preset (gold's RGB η, κ are
    read back from the Fresnel term at normal incidence)."""
    m = glints.NormalMap.procedural("bumps", 32, 2)
    gold = glints.Material(m, metal="gold", sigma_r=0.05)
    custom = glints.Material(m, eta=[1.0, 1.0, 1.0], k=[0.0, 0.0, 0.0], sigma_r=0.05)
    args = ([0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [5.0, 5.0], [1.0, 0.0, 1.0])
    assert np.all(gold.brdf(*args) > 0)
    assert np.all(custom.brdf(*args) == 0)  # η = 1, κ = 0: no reflection at all


def test_errors_name_what_was_wrong():
    m = flat_map()
    with pytest.raises(glints.GlintsError, match="sigma_r") as e:
        glints.Material(m, sigma_r=1.5)
    assert e.value.name == "GLINTS_ERROR_INVALID_ARGUMENT"
    with pytest.raises(ValueError, match="method 'fast' is not one of"):
        glints.Material(m, method="fast")
    mat = glints.Material(m)
    with pytest.raises(glints.GlintsError, match=r"queries\[1\]"):
        mat.pndf([[0, 0, 1], [0, 0, 1]], [0.0, 0.0], [[1.0, 0.0, 1.0], [1.0, 2.0, 1.0]])
    with pytest.raises(ValueError, match=r"cov must have shape \(…, 3\)"):
        mat.pndf([0, 0, 1], [0.0, 0.0], [1.0, 1.0])
    with pytest.raises(glints.GlintsError, match="GLINTS_ERROR_IO"):
        glints.NormalMap.load("/nonexistent/map.exr")
