import numpy as np
import pytest

from ilc.datasets import example_collection
from ilc.shape import Shape
from ilc.verify import DistortionProbe, OrientationProbe, flipped_fraction, map_energy


@pytest.fixture(scope="module")
def pair():
    col = example_collection()
    a = col.shape("tr_reg_000")
    mirror = Shape(a.vertices * [-1, 1, 1], a.faces[:, ::-1])  # outward normals kept
    return a, mirror


def test_identity_map_is_perfect(pair):
    a, _ = pair
    ident = np.arange(a.n_vertices)
    assert flipped_fraction(a, a, ident) < 1e-3  # a few triangles at sharp folds disagree with vertex normals
    probe = DistortionProbe.build(a, 12)
    assert probe.distortion(a, ident) < 1e-9
    assert OrientationProbe.build(a).flipped(a, ident) == 0.0


def test_mirror_map_turns_triangles_over_but_keeps_distances(pair):
    a, m = pair
    ident = np.arange(a.n_vertices)  # vertex i of a -> vertex i of its mirror image
    assert flipped_fraction(a, m, ident) > 0.99
    assert OrientationProbe.build(a).flipped(m, ident) > 0.99
    assert DistortionProbe.build(a, 12).distortion(m, ident) < 1e-6


def test_random_map_is_distorted(pair):
    a, _ = pair
    rnd = np.random.default_rng(0).integers(0, a.n_vertices, a.n_vertices)
    probe = DistortionProbe.build(a, 12)
    e = map_energy(a, a, rnd, probe)
    assert e["distortion"] > 0.1 and 0.3 < e["flipped"] < 0.7
    assert e["energy"] > map_energy(a, a, np.arange(a.n_vertices), probe)["energy"]


def test_descriptor_residual_is_zero_for_identity_small_for_truth_and_scale_free():
    from ilc.spectral.descriptors import normalize_descriptors, wks
    from ilc.verify import descriptor_residual

    col = example_collection()
    a, b = col.shape("tr_reg_000"), col.shape("tr_reg_001")
    va, vb = col.correspondence("tr_reg_000"), col.correspondence("tr_reg_001")

    def desc(s):
        evals, evecs = s.eigenbasis(60)
        _, M = s.laplacian
        return normalize_descriptors(wks(evals, evecs, 40), M), np.asarray(M.diagonal()).ravel()

    da, ma = desc(a)
    db, mb = desc(b)
    assert descriptor_residual(da, da, ma, ma, np.arange(a.n_vertices)) < 1e-12
    truth = descriptor_residual(da[va], db, ma[va], mb, vb)
    rnd = descriptor_residual(da[va], db, ma[va], mb, np.random.default_rng(0).integers(0, b.n_vertices, len(va)))
    assert truth < 0.3 * rnd
    big = Shape(b.vertices * 10.0, b.faces)
    dbig, mbig = desc(big)
    assert abs(descriptor_residual(da[va], dbig, ma[va], mbig, vb) - truth) < 1e-6
