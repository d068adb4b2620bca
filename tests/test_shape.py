import numpy as np
import pytest

from ilc.errors import InvalidArgumentError, InvalidShapeError
from ilc.shape import Shape

from .conftest import grid, icosphere


def test_basic_geometry(sphere_shape):
    s = sphere_shape
    assert s.vertices.dtype == np.float64 and s.faces.dtype == np.int64
    assert np.isclose(s.area, 4 * np.pi, rtol=0.02)
    assert np.isclose(s.vertex_areas.sum(), s.area)
    # outward normals on a sphere centred at 0
    assert np.all(np.sum(s.vertex_normals * s.vertices, axis=1) > 0)
    assert s.cleanup.n_components == 1 and not s.cleanup.changed


def test_operators_are_cached(sphere_shape):
    s = sphere_shape
    assert s.heat_solver is s.heat_solver
    assert s.vector_heat_solver is s.vector_heat_solver
    assert s.laplacian is s.laplacian
    e1 = s.eigenbasis(10)
    e2 = s.eigenbasis(5)
    np.testing.assert_array_equal(e1[1][:, :5], e2[1])  # sliced from the cached basis


def test_eigenbasis_is_mass_orthonormal(sphere_shape):
    evals, evecs = sphere_shape.eigenbasis(9)
    _, M = sphere_shape.laplacian
    np.testing.assert_allclose(evecs.T @ (M @ evecs), np.eye(9), atol=1e-6)
    # sphere: eigenvalues 0, then 2 (x3), then 6 (x5) for radius 1
    np.testing.assert_allclose(evals[1:4], 2.0, rtol=0.05)
    np.testing.assert_allclose(evals[4:9], 6.0, rtol=0.05)


def test_with_eigenbasis_shares_the_mesh_and_keeps_to_the_given_pairs():
    s = Shape(*icosphere(2), name="own")
    s.memo("landmarks", 0, lambda: "kept on s")
    evals, evecs = s.eigenbasis(12)
    given = s.with_eigenbasis(evals[:6] * 2, evecs[:, :6], name="given")
    assert given.name == "given" and given.eigenbasis_given and not s.eigenbasis_given
    assert given.vertices is s.vertices and given.laplacian is s.laplacian  # the geometry is shared
    np.testing.assert_array_equal(given.eigenbasis(4)[0], 2 * evals[:4])
    np.testing.assert_array_equal(given.eigenbasis(6)[1], evecs[:, :6])
    with pytest.raises(InvalidArgumentError, match="6 eigenpairs were given"):
        given.eigenbasis(7)  # never solved again behind the caller's back
    assert given.memo("landmarks", 0, lambda: "computed again") == "computed again"
    np.testing.assert_array_equal(s.eigenbasis(12)[0], evals)  # the shape itself unchanged
    with pytest.raises(InvalidArgumentError):
        s.with_eigenbasis(evals[:6], evecs[:, :5])
    with pytest.raises(InvalidArgumentError):
        s.with_eigenbasis(evals[:6][::-1], evecs[:, :6])
    bad = evecs[:, :6].copy()
    bad[0, 0] = np.nan
    with pytest.raises(InvalidArgumentError):
        s.with_eigenbasis(evals[:6], bad)


def test_nan_coordinates():
    v, f = icosphere(1)
    v[5, 1] = np.nan
    with pytest.raises(InvalidShapeError, match="NaN or infinite"):
        Shape(v, f)


def test_index_out_of_range():
    v, f = icosphere(1)
    f[3, 2] = len(v)
    with pytest.raises(InvalidShapeError, match="out of range|refers to vertex"):
        Shape(v, f)


def test_no_faces_is_point_cloud():
    v, _ = icosphere(1)
    with pytest.raises(InvalidShapeError, match="point cloud"):
        Shape(v, np.zeros((0, 3), int))


def test_degenerate_faces():
    v, f = icosphere(1)
    f[0] = [f[0, 0], f[0, 0], f[0, 1]]
    with pytest.raises(InvalidShapeError, match="degenerate"):
        Shape(v, f)
    v, f = grid(5)
    v = np.vstack([v, v[0] + (v[1] - v[0]) * 0.5])  # a point on an edge: zero-area sliver
    f = np.vstack([f, [0, 1, len(v) - 1]])
    with pytest.raises(InvalidShapeError, match="degenerate"):
        Shape(v, f)


def test_non_manifold_edge():
    v, f = grid(4)
    apex = len(v)
    v = np.vstack([v, [0.1, 0.1, 1.0]])
    a, b = f[0][:2]
    f = np.vstack([f, [a, b, apex], [b, a, apex]])  # third and fourth face on edge a-b
    with pytest.raises(InvalidShapeError, match="non-manifold edges"):
        Shape(v, f)


def test_bowtie_vertex():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0.0]])
    f = np.array([[0, 1, 2], [0, 3, 4]])
    with pytest.raises(InvalidShapeError, match="non-manifold vertices"):
        Shape(v, f)


def test_inconsistent_orientation():
    v, f = icosphere(1)
    f[0] = f[0, ::-1]
    with pytest.raises(InvalidShapeError, match="not consistently oriented"):
        Shape(v, f)


def test_components_largest_by_default_and_reported():
    v1, f1 = icosphere(2, radius=1.0)
    v2, f2 = icosphere(1, radius=0.3)
    v = np.vstack([v2 + 5.0, v1])  # the small one first, so indices must be remapped
    f = np.vstack([f2, f1 + len(v2)])
    s = Shape(v, f)
    assert s.n_vertices == len(v1)
    assert s.cleanup.n_components == 2
    assert s.cleanup.dropped_vertices == len(v2)
    np.testing.assert_array_equal(s.input_index, np.arange(len(v2), len(v)))
    np.testing.assert_allclose(v[s.input_index], s.vertices)
    with pytest.raises(InvalidShapeError, match="2 connected components"):
        Shape(v, f, component="error")
    with pytest.raises(InvalidArgumentError):
        Shape(v, f, component="smallest")


def test_unreferenced_vertices_dropped():
    v, f = icosphere(1)
    v = np.vstack([v, [[9, 9, 9]]])
    s = Shape(v, f)
    assert s.n_vertices == len(v) - 1 and s.cleanup.dropped_vertices == 1


def test_check_vertex(sphere_shape):
    assert sphere_shape.check_vertex(3) == 3
    with pytest.raises(InvalidArgumentError):
        sphere_shape.check_vertex(sphere_shape.n_vertices)
    with pytest.raises(InvalidArgumentError):
        sphere_shape.check_vertex(1.5)


def test_eigenvalue_count_by_inertia(sphere_shape):
    from ilc.spectral.basis import eigenvalues_below

    L, M = sphere_shape.laplacian
    evals, _ = sphere_shape.eigenbasis(30)
    # 1 + 3 + 5 + 7 + 9 = 25 eigenvalues of the unit sphere lie below ~20 (l(l+1) for l <= 4)
    assert eigenvalues_below(L, M, 0.5 * (evals[24] + evals[25])) == 25
    # and the basis of 30 holds every copy of each multiple eigenvalue (none skipped)
    np.testing.assert_allclose(evals[9:16], 12.0, rtol=0.05)


def test_inward_winding_is_reversed_so_orientation_tests_agree():
    """A mesh whose faces wind inward is turned outward on load: the identity map between it
    and the same mesh wound outward keeps orientation (no triangle turned over)."""
    from ilc.verify import flipped_fraction

    v, f = icosphere(2)
    out, inward = Shape(v, f), Shape(v, f[:, ::-1])
    assert inward.cleanup.reversed_faces and not out.cleanup.reversed_faces
    assert "reversed the faces" in inward.cleanup.describe()
    np.testing.assert_allclose(inward.vertex_normals, out.vertex_normals, atol=1e-12)
    assert flipped_fraction(inward, out, np.arange(out.n_vertices)) == 0.0


def test_interpolation_matrix_rows_are_weights_and_points_keep_their_values():
    from ilc.spectral.basis import interpolation_matrix

    rng = np.random.default_rng(0)
    pts = rng.standard_normal((50, 3))
    queries = np.vstack([pts[:5], rng.standard_normal((20, 3))])
    P = interpolation_matrix(pts, queries, n_neighbors=4)
    assert P.shape == (25, 50) and np.all(P.getnnz(axis=1) == 4) and P.min() >= 0
    np.testing.assert_allclose(np.asarray(P.sum(axis=1)).ravel(), 1.0)
    f = rng.standard_normal(50)
    np.testing.assert_allclose(P[:5] @ f, f[:5], atol=1e-9)  # a query on a point takes its value


def test_facing_neighbors_do_not_mix_touching_sheets():
    """Two sheets 0.3 apart facing each other (a hand on a thigh), points 1 apart within each: a
    query on the lower sheet, offset within it, is nearer in 3D to upper-sheet points. Plain
    interpolation mixes the sheets' values; with normals it keeps to its own sheet."""
    from ilc.spectral.basis import facing_neighbors, interpolation_matrix

    g = np.stack(np.meshgrid(np.arange(6.0), np.arange(6.0)), -1).reshape(-1, 2)
    lower, upper = np.c_[g, np.zeros(len(g))], np.c_[g, np.full(len(g), 0.3)]
    pts = np.vstack([lower, upper])
    normals = np.vstack([np.tile([0, 0, 1.0], (len(g), 1)), np.tile([0, 0, -1.0], (len(g), 1))])
    f = np.r_[np.zeros(len(g)), np.ones(len(g))]  # 0 on the lower sheet, 1 on the upper
    queries = np.array([[2.5, 2.5, 0.2], [1.5, 3.5, 0.25]])
    q_normals = np.tile([0, 0, 1.0], (2, 1))
    plain = interpolation_matrix(pts, queries) @ f
    facing = interpolation_matrix(pts, queries, point_normals=normals, query_normals=q_normals) @ f
    assert np.all(plain > 0.5) and np.allclose(facing, 0.0)
    dist, idx = facing_neighbors(pts, queries, 4, normals, q_normals)
    assert np.all(idx < len(g)) and np.all(np.diff(dist, axis=1) >= 0)
    # no candidate faces the query's way: the nearest point, the other slots empty
    dist, idx = facing_neighbors(pts, queries[:1], 3, normals, np.array([[1.0, 0, 0]]))
    assert np.isfinite(dist[0, 0]) and np.all(np.isinf(dist[0, 1:])) and np.all(idx[0] == idx[0, 0])
    P = interpolation_matrix(pts, queries[:1], 3, point_normals=normals, query_normals=np.array([[1.0, 0, 0]]))
    np.testing.assert_allclose(P.sum(), 1.0)


def test_nearest_vertex_with_normals_keeps_to_the_facing_side():
    shape = Shape(*icosphere(3), name="ico3")
    pts = shape.vertices[::7] * 1.01
    np.testing.assert_array_equal(shape.nearest_vertex(pts, shape.vertex_normals[::7]), shape.nearest_vertex(pts))
    # a point just inside a thin spot, said to face inward: no vertex faces that way, the nearest one
    assert shape.nearest_vertex(pts[:1], -shape.vertex_normals[:1])[0] == shape.nearest_vertex(pts[:1])[0]


def test_small_eigenproblems_are_solved_densely_with_arpacks_answer(monkeypatch):
    """Where ``n <= DENSE_FACTOR * k`` LAPACK solves the eigenproblem: the eigenvalues and the span
    of the complete multiplets (l <= 5: 36 functions on a sphere) are ARPACK's, M-orthonormal."""
    from ilc.spectral import basis

    shape = Shape(*icosphere(2), name="ico2")  # 162 vertices
    L, M = shape.laplacian
    mass = M.diagonal()
    k = 40
    assert shape.n_vertices <= basis.DENSE_FACTOR * k
    w, V = basis.laplacian_eigenbasis(L, M, k)
    monkeypatch.setattr(basis, "DENSE_FACTOR", 0)  # ARPACK
    w_arpack, V_arpack = basis.laplacian_eigenbasis(L, M, k)
    np.testing.assert_allclose(w[1:], w_arpack[1:], rtol=1e-8)
    assert w[0] == pytest.approx(0.0, abs=1e-10)
    np.testing.assert_allclose(V.T @ (mass[:, None] * V), np.eye(k), atol=1e-10)
    overlap = np.linalg.svd(V_arpack[:, :36].T @ (mass[:, None] * V[:, :36]), compute_uv=False)
    assert overlap.min() > 1 - 1e-8
    # precision="single": a float32 solve, float64 results, close to the double one (not exact)
    w32, V32 = basis.laplacian_eigenbasis(L, M, k, precision="single")
    assert w32.dtype == np.float64 and V32.dtype == np.float64 and V32.shape == V.shape
    np.testing.assert_allclose(w32[1:], w[1:], rtol=1e-3)
    assert not np.array_equal(w32, w)
    overlap = np.linalg.svd(V[:, :36].T @ (mass[:, None] * V32[:, :36]), compute_uv=False)
    assert overlap.min() > 1 - 1e-4
    with pytest.raises(InvalidArgumentError):
        basis.laplacian_eigenbasis(L, M, k, precision="half")


def test_two_grid_eigenbasis_from_a_coarse_sphere_matches_arpack():
    """A coarse sphere's eigenvectors interpolated to a finer one and improved by subspace
    iteration: eigenvalues and the span of the first 16 (the complete multiplets l <= 3) as
    ARPACK's on the fine mesh; more steps, smaller residual."""
    from ilc.spectral.basis import interpolation_matrix, refined_eigenbasis

    coarse, fine = Shape(*icosphere(2), name="coarse"), Shape(*icosphere(4), name="fine")
    L, M = fine.laplacian
    mass = M.diagonal()
    ev, V = fine.eigenbasis(25)
    start = interpolation_matrix(coarse.vertices, fine.vertices) @ coarse.eigenbasis(33)[1]
    residuals = []
    for steps in (1, 2, 3):
        w, X, res = refined_eigenbasis(L, M, start, 25, steps=steps, tol=None)
        residuals.append(res)
    assert residuals[0] > residuals[1] > residuals[2]
    assert X.shape == (fine.n_vertices, 25)
    np.testing.assert_allclose(X.T @ (mass[:, None] * X), np.eye(25), atol=1e-8)  # M-orthonormal
    np.testing.assert_allclose(w[1:], ev[1:25], rtol=1e-3)
    assert w[0] == pytest.approx(0.0, abs=1e-8)
    overlap = np.linalg.svd(V[:, :16].T @ (mass[:, None] * X[:, :16]), compute_uv=False)
    assert overlap.min() > 0.999
    # the start's own Rayleigh-Ritz values (no solve) are far worse: the steps do the work
    import scipy.linalg as la

    w_start = la.eigh(start.T @ (L @ start), start.T @ (mass[:, None] * start), eigvals_only=True)
    assert np.max(np.abs(w_start[1:25] - ev[1:25]) / ev[1:25]) > 100 * np.max(np.abs(w[1:] - ev[1:25]) / ev[1:25])
    # tol: steps are added until the residual is under it (or max_steps)
    _, _, res_tol = refined_eigenbasis(L, M, start, 25, steps=1, max_steps=3, tol=residuals[1] * 1.0001)
    assert res_tol <= residuals[1] * 1.0001
    with pytest.raises(InvalidArgumentError):
        refined_eigenbasis(L, M, start, 34)
    with pytest.raises(InvalidArgumentError):
        refined_eigenbasis(L, M, start, 25, steps=0)
    # a given shift (here the coarse copy's first non-zero eigenvalue) skips the start's own
    # Rayleigh-Ritz; one step then lands as close to ARPACK's eigenvalues as with it
    w1, X1, _ = refined_eigenbasis(L, M, start, 25, steps=1, tol=None)
    ws, Xs, _ = refined_eigenbasis(L, M, start, 25, steps=1, tol=None, shift=coarse.eigenbasis(33)[0][1])
    np.testing.assert_allclose(Xs.T @ (mass[:, None] * Xs), np.eye(25), atol=1e-8)
    err_1 = np.abs(w1[1:] - ev[1:25]) / ev[1:25]
    err_s = np.abs(ws[1:] - ev[1:25]) / ev[1:25]
    assert err_s.max() < 2 * err_1.max() and err_s.max() < 1e-2
    # residual=False: the same pairs, the residual not computed
    wn, Xn, res_n = refined_eigenbasis(L, M, start, 25, steps=2, tol=None, residual=False)
    w2, X2, _ = refined_eigenbasis(L, M, start, 25, steps=2, tol=None)
    np.testing.assert_array_equal(wn, w2)
    np.testing.assert_array_equal(Xn, X2)
    assert np.isnan(res_n) and np.isfinite(residuals[1])


def test_two_grid_eigenbasis_in_single_precision_is_the_double_one():
    """precision="single" (float32 factorisation, solves and products; turbo's one step): the
    same eigenvalues and vectors as in float64 to ~1e-5, M-orthonormal in float64, and a first
    vector constant enough that the area ratio of the maps is still read off it."""
    from ilc.spectral.basis import interpolation_matrix, refined_eigenbasis
    from ilc.spectral.convert import basis_area

    coarse, fine = Shape(*icosphere(2), name="coarse"), Shape(*icosphere(4), name="fine")
    L, M = fine.laplacian
    mass = M.diagonal()
    start = interpolation_matrix(coarse.vertices, fine.vertices) @ coarse.eigenbasis(33)[1]
    shift = coarse.eigenbasis(33)[0][1]
    wd, Xd, _ = refined_eigenbasis(L, M, start, 25, steps=1, tol=None, shift=shift, residual=False)
    ws, Xs, _ = refined_eigenbasis(L, M, start, 25, steps=1, tol=None, shift=shift, residual=False,
                                   precision="single")
    assert Xs.dtype == np.float64 and ws.dtype == np.float64
    np.testing.assert_allclose(ws[1:], wd[1:], rtol=1e-4)
    np.testing.assert_allclose(Xs.T @ (mass[:, None] * Xs), np.eye(25), atol=1e-5)
    overlap = np.linalg.svd(Xd[:, :16].T @ (mass[:, None] * Xs[:, :16]), compute_uv=False)
    assert overlap.min() > 1 - 1e-5
    area = float(mass.sum())
    assert basis_area(Xs) == pytest.approx(area, rel=1e-4) and basis_area(Xd) == pytest.approx(area, rel=1e-6)
    assert np.ptp(Xs[:, 0]) > np.ptp(Xd[:, 0])  # float32 leaves ripples the tolerance must allow
    with pytest.raises(InvalidArgumentError):
        refined_eigenbasis(L, M, start, 25, precision="half")


def test_nested_two_grid_eigenbases_share_one_solve():
    """nested_refined_eigenbases: the first basis is refined_eigenbasis' one step from the first
    block, bit for bit; the second the one step from both blocks (same span), though only the
    added block is solved; sizes that do not nest are refused."""
    from ilc.spectral.basis import interpolation_matrix, nested_refined_eigenbases, refined_eigenbasis

    coarse, fine = Shape(*icosphere(2), name="coarse"), Shape(*icosphere(4), name="fine")
    L, M = fine.laplacian
    mass = M.diagonal()
    evals, evecs = coarse.eigenbasis(40)
    start = interpolation_matrix(coarse.vertices, fine.vertices) @ evecs
    for precision in ("double", "single"):
        first, second = nested_refined_eigenbases(L, M, [start[:, :26], start[:, 26:]], [20, 30], evals[1],
                                                  precision=precision)
        _, alone, _ = refined_eigenbasis(L, M, start[:, :26], 20, steps=1, tol=None, shift=evals[1],
                                         residual=False, precision=precision)
        _, both, _ = refined_eigenbasis(L, M, start, 30, steps=1, tol=None, shift=evals[1], residual=False,
                                        precision=precision)
        np.testing.assert_array_equal(first, alone)
        assert second.shape == (fine.n_vertices, 30)
        np.testing.assert_allclose(second.T @ (mass[:, None] * second), np.eye(30), atol=1e-5)
        # the first 25 (the complete multiplets l <= 4) span what the step from the whole start spans
        overlap = np.linalg.svd(both[:, :25].T @ (mass[:, None] * second[:, :25]), compute_uv=False)
        assert overlap.min() > 1 - 1e-5
    # more steps for the last basis only: the first stays bit for bit, the last gets closer to
    # the eigenvectors (relative residual |L v - (v.L v) M v| / |(v.L v) M v|, largest of the 29
    # non-constant ones)
    def residual(V):
        V = V[:, 1:]
        lam = np.einsum("ij,ij->j", V, L @ V)
        return float(np.max(np.linalg.norm(L @ V - mass[:, None] * V * lam, axis=0)
                            / np.linalg.norm(mass[:, None] * V * np.maximum(lam, 1e-12), axis=0)))

    one = nested_refined_eigenbases(L, M, [start[:, :26], start[:, 26:]], [20, 30], evals[1])
    two = nested_refined_eigenbases(L, M, [start[:, :26], start[:, 26:]], [20, 30], evals[1], last_steps=2)
    np.testing.assert_array_equal(one[0], two[0])
    np.testing.assert_allclose(two[1].T @ (mass[:, None] * two[1]), np.eye(30), atol=1e-8)
    assert residual(two[1]) < 0.2 * residual(one[1])
    with pytest.raises(InvalidArgumentError):
        nested_refined_eigenbases(L, M, [start[:, :26], start[:, 26:]], [20, 30], evals[1], last_steps=0)
    with pytest.raises(InvalidArgumentError):
        nested_refined_eigenbases(L, M, [start[:, :26], start[:, 26:]], [30, 20], evals[1])
    with pytest.raises(InvalidArgumentError):
        nested_refined_eigenbases(L, M, [start[:, :26]], [27], evals[1])
    with pytest.raises(InvalidArgumentError):
        nested_refined_eigenbases(L, M, [start[:, :26]], [20, 25], evals[1])
