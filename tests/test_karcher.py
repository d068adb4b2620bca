import numpy as np
import pytest

from ilc.errors import InvalidArgumentError
from ilc.karcher import farthest_point_sampling, geometric_median, karcher_mean, karcher_means
from ilc.shape import Shape

from .conftest import grid


@pytest.fixture(scope="module")
def plane():
    return Shape(*grid(41, 2.0), name="plane")


def test_karcher_mean_on_plane_is_euclidean_mean(plane):
    v = plane.vertices
    sites = np.nonzero((v[:, 0] > 0.3) & (v[:, 0] < 1.1) & (v[:, 1] > 0.5) & (v[:, 1] < 1.5))[0]
    res = karcher_mean(plane, sites=sites, weights=np.ones(len(sites)), start=0)
    target = v[sites].mean(axis=0)
    assert res.converged
    assert np.linalg.norm(v[res.vertex] - target) < 1.5 * plane.mean_edge_length
    assert np.linalg.norm(res.position - target) < 1.5 * plane.mean_edge_length


def test_energy_never_increases(plane):
    from ilc.geodesics import log_map

    sites = np.arange(0, plane.n_vertices, 7)
    res = karcher_mean(plane, sites=sites, start=plane.n_vertices - 1)
    w = plane.vertex_areas[sites] / plane.vertex_areas[sites].sum()
    energies = [0.5 * w @ np.linalg.norm(log_map(plane, x)[sites], axis=1) ** 2 for x in res.path]
    assert len(res.path) > 2
    assert np.all(np.diff(energies) <= 1e-12)
    assert np.isclose(energies[-1], res.energy)


def test_geometric_median_resists_outliers(plane):
    v = plane.vertices
    cluster = np.nonzero(np.linalg.norm(v[:, :2] - [0.5, 0.5], axis=1) < 0.2)[0]
    outliers = np.nonzero(np.linalg.norm(v[:, :2] - [1.9, 1.9], axis=1) < 0.08)[0]
    sites = np.concatenate([cluster, outliers])
    w = np.ones(len(sites))
    med = geometric_median(plane, sites=sites, weights=w, start=int(outliers[0]))
    mean = karcher_mean(plane, sites=sites, weights=w, start=int(outliers[0]))
    d_med = np.linalg.norm(v[med.vertex, :2] - [0.5, 0.5])
    d_mean = np.linalg.norm(v[mean.vertex, :2] - [0.5, 0.5])
    assert d_med < 0.1 < d_mean


def test_area_weights_make_mean_density_independent():
    """Refining one half of the plane must not drag the area-weighted mean there."""
    from ilc.meshops import subdivide

    v, f = grid(21, 2.0)
    mask = v[f].mean(axis=1)[:, 0] > 1.0
    v2, f2 = subdivide(*subdivide(v, f, mask), None)
    dense = Shape(v2, f2)
    weighted = karcher_mean(dense, start=0)
    uniform = karcher_mean(dense, weights=np.ones(dense.n_vertices), start=0)
    assert abs(dense.vertices[weighted.vertex, 0] - 1.0) < 0.1
    assert dense.vertices[uniform.vertex, 0] - 1.0 > 0.2


def test_seeded_and_validated(plane):
    a = karcher_mean(plane, seed=3)
    b = karcher_mean(plane, seed=3)
    assert a.vertex == b.vertex and a.start == b.start
    with pytest.raises(InvalidArgumentError):
        karcher_mean(plane, p=3)
    with pytest.raises(InvalidArgumentError):
        karcher_mean(plane, sites=[0, 1], weights=[1.0])
    with pytest.raises(InvalidArgumentError):
        karcher_mean(plane, sites=[0, plane.n_vertices])


def test_fps_spreads_points(plane):
    s = farthest_point_sampling(plane, 4, first=0)
    corners = plane.vertices[s][:, :2]
    assert len(set(map(tuple, np.round(corners, 3)))) == 4
    # after a corner, FPS on a square takes the opposite corner
    assert np.allclose(np.abs(corners[1] - corners[0]), [2, 2], atol=0.1)


def test_multistart_groups_minima(faust):
    s = faust.shape("tr_reg_000")
    km = karcher_means(s, n_starts=10, seed=0)
    assert 1 <= len(km) <= 4
    assert km.counts.sum() == 10
    assert np.all(np.diff(km.energies) >= 0)
    assert all(r.converged for r in km.runs)
    # heat-distance energies agree with the log-map energies of the runs (within 10 %)
    assert abs(km.energies[0] - min(r.energy for r in km.runs)) < 0.1 * km.energies[0]
    # the best mean is on the torso: within 0.4 sqrt(area) of the area-weighted centroid's nearest vertex
    centroid = (s.vertex_areas[:, None] * s.vertices).sum(0) / s.area
    assert np.linalg.norm(s.vertices[km.vertices[0]] - centroid) < 0.4 * s.sqrt_area
