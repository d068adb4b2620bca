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


def test_close_boundary_loops_restores_a_closed_oriented_surface():
    """Two holes cut into a sphere (one face, and a vertex's whole fan) are closed by fans
    around new centre vertices, oriented like their neighbours: no boundary, no edge
    oriented against its neighbour, Euler characteristic 2 again."""
    from ilc.meshops import boundary_edges, close_boundary_loops, inconsistently_oriented_edges, unique_edges

    v, f = icosphere(3)
    fan = np.flatnonzero((f == 0).any(axis=1))
    cut = np.setdiff1d(np.arange(len(f)), np.r_[fan, [len(f) - 1]])
    f_cut = f[cut]
    # vertex 0 is now unused: keep it, the closure only adds vertices
    assert len(boundary_edges(f_cut)) == len(fan) + 3
    v2, f2 = close_boundary_loops(v, f_cut)
    assert len(v2) == len(v) + 2 and len(f2) == len(f_cut) + len(fan) + 3
    assert len(boundary_edges(f2)) == 0 and len(inconsistently_oriented_edges(f2)) == 0
    used = np.unique(f2)
    assert len(used) - len(unique_edges(f2)[0]) + len(f2) == 2
    # a closed mesh is returned as it is
    v3, f3 = close_boundary_loops(v, f)
    assert v3 is v and np.array_equal(f3, f)


def test_close_boundary_loops_leaves_a_slit_open():
    """A loop enclosing no area (where a zero-area face was removed, as decimation does) is not
    closed with a fan of zero-area faces; a real hole beside it still is."""
    from ilc.meshops import boundary_edges, close_boundary_loops, face_areas

    v, f = icosphere(3)
    v = v.copy()
    a, b, c = f[0]
    v[b] = 0.5 * (v[a] + v[c])  # face 0 now has zero area: removing it leaves a slit
    far = int(np.argmax(np.linalg.norm(v - v[a], axis=1)))
    hole = np.flatnonzero((f == far).any(axis=1))[:1]  # a face on the other side: a real hole
    f_cut = np.delete(f, np.r_[0, hole], axis=0)
    assert len(boundary_edges(f_cut)) == 6
    v2, f2 = close_boundary_loops(v, f_cut)
    assert len(v2) == len(v) + 1 and len(f2) == len(f_cut) + 3  # only the hole got a fan
    assert face_areas(v2, f2[len(f_cut):]).min() > 0
    assert len(boundary_edges(f2)) == 3  # the slit's edges
