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
