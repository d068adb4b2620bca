import numpy as np
import pytest

from ilc.datasets import example_collection
from ilc.shape import Shape
from ilc.verify import DistortionProbe, OrientationProbe, flipped_fraction, map_energy, uncovered_area

WEIGHTS = {"distortion": 0.5, "flipped": 1.0, "uncovered": 2.0}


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
    e = map_energy(a, a, rnd, probe, WEIGHTS)
    assert e["distortion"] > 0.1 and 0.3 < e["flipped"] < 0.7
    assert e["energy"] > map_energy(a, a, np.arange(a.n_vertices), probe, WEIGHTS)["energy"]


def test_energy_is_the_weighted_sum_or_product_of_its_terms(pair):
    from ilc.verify import ENERGY_EPS

    a, _ = pair
    rnd = np.random.default_rng(1).integers(0, a.n_vertices, a.n_vertices)
    probe = DistortionProbe.build(a, 12)
    e = map_energy(a, a, rnd, probe, WEIGHTS, form="product")
    expected = np.prod([(e[k] + ENERGY_EPS) ** w for k, w in WEIGHTS.items()])
    assert abs(e["energy"] / expected - 1) < 1e-12
    assert np.isnan(e["descriptor"]) and np.isnan(e["curvature"])  # not given: left out
    s = map_energy(a, a, rnd, probe, WEIGHTS)  # the default form: the sum
    assert abs(s["energy"] - sum(s[k] * w for k, w in WEIGHTS.items())) < 1e-12
    only = map_energy(a, a, rnd, probe, {"distortion": 1.0}, form="product")
    assert 0 < only["uncovered"] < 1  # reported, not in the energy
    assert abs(only["energy"] - (only["distortion"] + ENERGY_EPS)) < 1e-12


def test_uncovered_area_sees_a_map_that_misses_a_part():
    """The identity covers everything; a map that sends the half of the body with x > 0 onto
    its nearest point with x <= 0 leaves about half of the target uncovered; moving as many
    vertices to random places uncovers only those no image lands near (about 1 / e of them)."""
    col = example_collection()
    a = col.shape("tr_reg_000")
    ident = np.arange(a.n_vertices)
    assert uncovered_area(a, a, ident) == 0.0
    x = a.vertices[:, 0] - np.median(a.vertices[:, 0])
    keep = np.flatnonzero(x <= 0)
    folded = ident.copy()
    folded[x > 0] = keep[_nearest(a.vertices[keep], a.vertices[x > 0])]
    share = a.vertex_areas[x > 0].sum() / a.area
    assert uncovered_area(a, a, folded) > 0.8 * share
    rng = np.random.default_rng(0)
    scattered = ident.copy()
    moved = rng.choice(a.n_vertices, int((x > 0).sum()), replace=False)
    scattered[moved] = rng.integers(0, a.n_vertices, len(moved))
    assert uncovered_area(a, a, scattered) < 0.6 * uncovered_area(a, a, folded)


def _nearest(points, queries):
    from scipy.spatial import cKDTree

    return cKDTree(points).query(queries)[1]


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


def test_combine_energy_leaves_out_terms_without_a_value():
    """A descriptor term that was not computed (nan) is left out of the sum and the product,
    as a term with weight 0 is; it must not turn the energy into nan."""
    from ilc.verify import ENERGY_EPS, combine_energy

    terms = {"distortion": 0.04, "flipped": 0.1, "descriptor": float("nan")}
    weights = {"distortion": 1.0, "flipped": 0.5, "descriptor": 8.0}
    assert combine_energy(terms, weights, "sum") == pytest.approx(0.04 + 0.05)
    assert combine_energy(terms, weights, "product") == pytest.approx((0.04 + ENERGY_EPS) * (0.1 + ENERGY_EPS) ** 0.5)
