import numpy as np

from ilc import meshops
from ilc.shape import Shape

from .conftest import icosphere


def test_full_subdivision_quadruples_faces_and_keeps_area():
    v, f = icosphere(2)
    v2, f2 = meshops.subdivide(v, f)
    assert len(f2) == 4 * len(f)
    assert np.isclose(meshops.face_areas(v2, f2).sum(), meshops.face_areas(v, f).sum())
    Shape(v2, f2)  # valid: manifold, oriented


def test_partial_subdivision_is_conforming():
    v, f = icosphere(2)
    mask = v[f].mean(axis=1)[:, 0] > 0
    v2, f2 = meshops.subdivide(v, f, mask)
    # closed surface stays closed: every edge has exactly two faces (no T-junction)
    _, counts = meshops.unique_edges(f2)
    assert np.all(counts == 2)
    assert np.isclose(meshops.face_areas(v2, f2).sum(), meshops.face_areas(v, f).sum())
    np.testing.assert_array_equal(v2[: len(v)], v)  # old vertices keep their indices
    s = Shape(v2, f2)
    assert s.n_vertices > len(v)


def test_decimate_reaches_target_and_stays_valid():
    v, f = icosphere(5)  # 10242 vertices
    vd, fd = meshops.decimate(v, f, 1000)
    assert 800 <= len(vd) <= 1200
    s = Shape(vd, fd)
    assert np.isclose(s.area, 4 * np.pi, rtol=0.05)


def test_non_manifold_vertex_detector_on_clean_mesh():
    v, f = icosphere(2)
    assert len(meshops.non_manifold_vertices(len(v), f)) == 0


def test_mean_curvature_of_a_sphere_is_one_over_radius_either_winding():
    v, f = icosphere(3, radius=2.0)
    assert meshops.signed_volume(v, f) > 0 > meshops.signed_volume(v, f[:, ::-1])
    for outward in (1.0, -1.0):
        s = Shape(v, f)
        L, M = s.laplacian
        normals = s.vertex_normals * outward  # as if the faces wound the other way
        H = meshops.mean_curvature(s.vertices, normals, L, np.asarray(M.diagonal()).ravel(), outward)
        assert abs(np.median(H) - 0.5) < 0.02 and H.std() < 0.05


def test_mean_curvature_sign_follows_convexity():
    """A sphere with one vertex pushed in: the dent is concave (negative), the rest convex."""
    v, f = icosphere(3, radius=1.0)
    v = v.copy()
    v[0] *= 0.8
    H = Shape(v, f).mean_curvature
    assert H[0] < 0 < np.median(H)
