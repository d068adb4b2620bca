import numpy as np
import pytest

from ilc.errors import InvalidArgumentError
from ilc.geodesics import exp_map, geodesic_distance, geodesic_distances, log_map
from ilc.shape import Shape

from .conftest import grid, icosphere


@pytest.fixture(scope="module")
def sphere():
    return Shape(*icosphere(4), name="sphere")


def great_circle(v, i):
    u = v / np.linalg.norm(v, axis=1, keepdims=True)
    return np.arccos(np.clip(u @ u[i], -1, 1))


def test_heat_distance_matches_great_circle(sphere):
    d = geodesic_distance(sphere, 0)
    exact = great_circle(sphere.vertices, 0)
    assert np.abs(d - exact).mean() < 0.02 * np.pi


def test_multisource_is_min_of_single(sphere):
    src = [0, 100, 500]
    multi = geodesic_distance(sphere, src)
    single = geodesic_distances(sphere, src).min(axis=0)
    # equal away from the sources; the heat method smooths each source's tip differently
    assert np.median(np.abs(multi - single)) < 0.01


def test_log_map_length_is_distance_and_direction_planar():
    v, f = grid(31, 2.0)
    s = Shape(v, f)
    c = int(np.argmin(np.linalg.norm(v - [1, 1, 0], axis=1)))
    L = log_map(s, c)
    r = np.linalg.norm(v - v[c], axis=1)
    far = r > 0.2
    assert np.median(np.abs(np.linalg.norm(L, axis=1)[far] - r[far]) / r[far]) < 0.05
    # on a plane the log map is the identity up to a rotation of the frame
    bx, by, _ = s.tangent_frames
    expected = np.c_[(v - v[c]) @ bx[c], (v - v[c]) @ by[c]]
    ang = np.angle((L[far, 0] + 1j * L[far, 1]) / (expected[far, 0] + 1j * expected[far, 1]))
    assert np.median(np.abs(ang)) < np.radians(3)


def test_exp_inverts_log_for_nearby_points(sphere):
    x = 10
    L = log_map(sphere, x)
    d = np.linalg.norm(L, axis=1)
    targets = np.nonzero((d > 0.2) & (d < 0.6))[0][:20]
    rel = []
    for y in targets:
        p = exp_map(sphere, x, L[y])
        rel.append(np.linalg.norm(p.position - sphere.vertices[y]) / d[y])
        assert np.isclose(np.linalg.norm(p.position), 1.0, atol=0.01)  # stays on the surface
    # the vector-heat log map's direction is approximate: exp(log(y)) lands within ~10 % of |log|
    assert np.median(rel) < 0.12 and np.max(rel) < 0.3


def test_exp_zero_vector_and_bad_input(sphere):
    p = exp_map(sphere, 7, [0.0, 0.0])
    assert p.vertex == 7
    with pytest.raises(InvalidArgumentError):
        exp_map(sphere, 7, [np.nan, 0])
    with pytest.raises(InvalidArgumentError):
        log_map(sphere, -1)
    with pytest.raises(InvalidArgumentError):
        geodesic_distance(sphere, [])


def test_native_stderr_is_silenced_only_inside(capfd):
    import os

    from ilc.geodesics import _native_stderr_silenced

    with _native_stderr_silenced():
        os.write(2, b"from C++\n")
    os.write(2, b"after\n")
    assert capfd.readouterr().err == "after\n"


def test_log_map_falls_back_quietly_where_the_solver_fails(tosca, capfd):
    """TOSCA_r victoria7: the intrinsic-Delaunay connection Laplacian fails to factorise; the
    same solver on vertices moved by 1e-6 of an edge works, its log-map lengths agree with the
    heat-method distance as on other shapes (the plain Laplacian's drifted: median 0.1-0.35 far
    from the base point), and the C++ message is not printed (it broke --quiet runs)."""
    shape = tosca.shape("victoria7")
    for v in (0, 1000, 2500):
        lg = log_map(shape, v)
        d = np.linalg.norm(lg, axis=1) / shape.sqrt_area
        g = geodesic_distance(shape, v) / shape.sqrt_area
        assert np.median(np.abs(d - g)) < 0.05
    assert shape.__dict__.get("_vh_fallback") == "moved"
    assert "factorization" not in capfd.readouterr().err
