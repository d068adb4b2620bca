"""Spectral descriptors, functional maps, conversions, refinement and orientation operators."""

from __future__ import annotations

import numpy as np
import pytest

from ilc.datasets import example_collection
from ilc.errors import InvalidArgumentError
from ilc.evaluation import geodesic_error
from ilc.shape import Shape
from ilc.spectral import convert as cv
from ilc.spectral import descriptors as de
from ilc.spectral import fmap as fm
from ilc.spectral import operators as op
from ilc.spectral import refine as rf

from .conftest import grid, icosphere, star

# five template points of FAUST spread over the body: both feet, both hands, the head
FAUST_LANDMARKS = np.array([0, 307, 1, 3, 4])


def _rotation(seed=0):
    q, _ = np.linalg.qr(np.random.default_rng(seed).standard_normal((3, 3)))
    return q * np.sign(np.linalg.det(q))


def _basis(shape: Shape, k: int):
    evals, evecs = shape.eigenbasis(k)
    return evals, evecs, shape.laplacian[1].diagonal()


@pytest.fixture(scope="module")
def starfish():
    return Shape(*star(5, 3), name="star")


@pytest.fixture(scope="module")
def starfish_copy(starfish):
    """The star rotated, scaled by 1.5 and with its vertices relabelled: vertex y is starfish vertex perm[y]."""
    perm = np.random.default_rng(1).permutation(starfish.n_vertices)
    inv = np.argsort(perm)
    v = 1.5 * starfish.vertices[perm] @ _rotation(2).T + [1.0, -2.0, 0.5]
    return Shape(v, inv[starfish.faces], name="star copy"), perm


# ----------------------------------------------------------------- descriptors
def test_hks_wks_shapes_and_invariance(starfish, starfish_copy):
    copy, perm = starfish_copy
    ev1, ph1, _ = _basis(starfish, 40)
    ev2, ph2, _ = _basis(copy, 40)
    assert np.isclose(cv.area_ratio(ph1, ph2), 2.25, rtol=1e-6)
    t1, t2 = de.default_hks_times(ev1, 16), de.default_hks_times(ev2, 16)
    # (the star's regular mesh has Delaunay ties that robust_laplacian breaks differently once
    # rotated, which moves the top eigenvalues by ~2e-4: hence the tolerances)
    assert np.allclose(t2, 2.25 * t1, rtol=1e-3)  # times follow the scale of the shape
    h1, h2 = de.hks(ev1, ph1, t1), de.hks(ev2, ph2, t2)
    w1, w2 = de.wks(ev1, ph1, 30), de.wks(ev2, ph2, 30)
    assert h1.shape == (starfish.n_vertices, 16) and w1.shape == (starfish.n_vertices, 30)
    # rotation, translation, relabelling and scale change nothing, up to the global 1/area
    assert np.abs(h2 * 2.25 - h1[perm]).max() < 5e-3 * np.abs(h1).max()
    assert np.abs(w2 * 2.25 - w1[perm]).max() < 3e-2 * np.abs(w1).max()
    # and the descriptors are informative: they vary over the surface far more than that
    assert np.all(h1.std(axis=0) > 0.05 * np.abs(h1).max(axis=0))


def test_heat_kernel_maps_symmetric_and_match_hks(starfish):
    ev, ph, _ = _basis(starfish, 40)
    src = np.array([3, 100, 500])
    times = de.relative_times(ev, [0.05, 0.2, 1.0])
    hk = de.heat_kernel_maps(ev, ph, src, times, scaled=False)
    assert hk.shape == (starfish.n_vertices, 9)
    for a in range(3):
        for b in range(3):
            for t in range(3):  # k_t(p, x) = k_t(x, p)
                assert np.isclose(hk[src[b], 3 * a + t], hk[src[a], 3 * b + t], rtol=1e-10)
    # on the diagonal it is the heat kernel signature (plus the constant mode, 1/area)
    diag = hk[src, np.arange(3) * 3 + 1]
    ref = de.hks(ev, ph, times[1:2], scaled=False)[src, 0] + 1 / starfish.area
    assert np.allclose(diag, ref, rtol=1e-8)
    # the heat spreads: largest at the source for a short time
    assert np.argmax(hk[:, 0]) == src[0]


def test_normalize_descriptors(starfish):
    M = starfish.laplacian[1]
    d = np.random.default_rng(0).random((starfish.n_vertices, 4))
    d[:, 3] = 0.0
    out = de.normalize_descriptors(d, M)
    norms = np.einsum("np,np->p", out, M @ out)
    assert np.allclose(norms[:3], 1.0) and norms[3] == 0.0
    assert np.allclose(de.normalize_descriptors(d, M.diagonal()), out)


def test_descriptor_arguments_checked(starfish):
    ev, ph, _ = _basis(starfish, 10)
    with pytest.raises(InvalidArgumentError):
        de.hks(ev, ph, [-1.0])
    with pytest.raises(InvalidArgumentError):
        de.heat_kernel_maps(ev, ph, [starfish.n_vertices], [1.0])
    with pytest.raises(InvalidArgumentError):
        de.wks(ev, ph[:, :5])


# ------------------------------------------------------- fmaps and conversion
def test_identity_map_of_a_shape_with_itself(starfish):
    ev, ph, m = _basis(starfish, 30)
    d = de.normalize_descriptors(de.wks(ev, ph, 50), m)
    C = fm.fit_functional_map(d, d, ev, ph, m, ev, ph, m, 20, 20)
    assert C.shape == (20, 20)
    assert np.abs(C - np.eye(20)).max() < 1e-6
    ident = np.arange(starfish.n_vertices)
    assert np.mean(cv.pointmap_from_fmap(C, ph, ph) == ident) > 0.99
    assert np.mean(cv.pointmap_12_from_fmap(C, ph, ph) == ident) > 0.99
    assert np.allclose(cv.fmap_from_pointmap(ident, ph, ph, m, 20, 20), np.eye(20), atol=1e-8)


def test_conventions_on_a_relabelled_scaled_copy(starfish, starfish_copy):
    """p2p_21 pulls back (target -> source); p2p_12 is its inverse; areas may differ."""
    copy, perm = starfish_copy  # copy vertex y is starfish vertex perm[y]
    ev1, ph1, m1 = _basis(starfish, 30)
    ev2, ph2, m2 = _basis(copy, 30)
    C = cv.fmap_from_pointmap(perm, ph1, ph2, m2, 20, 20)
    assert np.isclose(C[0, 0] ** 2, 2.25, rtol=1e-6)  # constants map to constants: sqrt(area2 / area1)
    assert np.mean(cv.pointmap_from_fmap(C, ph1, ph2) == perm) > 0.97
    inv = np.argsort(perm)
    assert np.mean(cv.pointmap_12_from_fmap(C, ph1, ph2) == inv) > 0.97
    assert np.mean(cv.pointmap_12_from_fmap(C, ph1, ph2, adjoint=False) == inv) > 0.97
    # the true map preserves the descriptors as the fit measures them, whatever their scale
    d1 = de.wks(ev1, ph1, 50)
    d2 = 7.0 * de.wks(ev2, ph2, 50)
    terms = fm.fmap_energy(C, d1, d2, ev1, ph1, m1, ev2, ph2, m2, terms=True)
    assert terms["desc"] < 1e-6 and terms["lap"] < 1e-3
    assert fm.fmap_energy(np.diag(np.r_[1.5, np.ones(19)]), d1, d2, ev1, ph1, m1, ev2, ph2, m2) > 1e-2
    # the least-squares fit on a sample of target vertices agrees with the projection
    sample = np.arange(0, copy.n_vertices, 3)
    Cs = cv.fmap_from_pointmap(perm[sample], ph1, ph2[sample], None, 20, 20)
    assert np.abs(Cs - C).max() < 0.05


def test_nearest_neighbors_methods_agree():
    rng = np.random.default_rng(0)
    db, q = rng.standard_normal((3000, 12)), rng.standard_normal((300, 12))
    a = cv.nearest_neighbors(db, q, method="gemm")
    b = cv.nearest_neighbors(db, q, method="kdtree")
    assert np.mean(a == b) > 0.999
    d = ((q[:, None, :] - db[None]) ** 2).sum(-1)
    assert np.allclose(d[np.arange(300), a], d.min(1), rtol=1e-4)
    d3 = ((q[:, None, :3] - db[None, :, :3]) ** 2).sum(-1)
    assert np.array_equal(cv.nearest_neighbors(db[:, :3], q[:, :3]), np.argmin(d3, 1))  # auto: tree


def test_cell_search_finds_the_nearest_rows_of_a_surface_embedding(starfish):
    """The approximate cell search on a spectral embedding (rows of a surface's eigenvectors,
    queries near them): nearly always the brute force's row, and where not, a row about as
    near; with every cell probed it is the brute force."""
    _, evecs, _ = _basis(starfish, 30)
    rng = np.random.default_rng(0)
    db = evecs[:, 1:30] * np.sqrt(starfish.area)
    nq = len(db) // 2
    q = db[rng.choice(len(db), nq, replace=False)] + 0.05 * rng.standard_normal((nq, 29))
    exact = cv.nearest_neighbors(db, q, method="gemm")
    cells = cv.nearest_neighbors(db, q, method="cells", probes=8)
    assert cells.shape == (nq,) and cells.min() >= 0 and cells.max() < len(db)
    assert np.mean(cells == exact) > 0.97
    d_exact = np.linalg.norm(q - db[exact], axis=1)
    d_cells = np.linalg.norm(q - db[cells], axis=1)
    assert np.all(d_cells >= d_exact - 1e-5) and np.median(d_cells / d_exact) == pytest.approx(1.0)
    everything = cv.nearest_neighbors(db, q, method="cells", probes=10 ** 6)
    np.testing.assert_array_equal(everything, exact)
    with pytest.raises(InvalidArgumentError):
        cv.nearest_neighbors(db, q, method="magic")


def test_solvers_agree_and_reach_the_minimum(starfish, starfish_copy):
    copy, _ = starfish_copy
    ev1, ph1, m1 = _basis(starfish, 30)
    ev2, ph2, m2 = _basis(copy, 30)
    d1 = de.wks(ev1, ph1, 20)
    d2 = de.wks(ev2, ph2, 20)
    k = 10
    args = (d1, d2, ev1, ph1, m1, ev2, ph2, m2, k, k)
    w = np.linspace(0.5, 2.0, 20)
    C_row = fm.fit_functional_map(*args, w_lap=0.3, desc_weights=w, solver="rowwise")
    C_dense = fm.fit_functional_map(*args, w_lap=0.3, desc_weights=w, solver="dense")
    assert np.abs(C_row - C_dense).max() < 1e-8
    ops = (
        op.spectral_orientation_operators(starfish.vertices, starfish.faces, ph1[:, :k], d1),
        op.spectral_orientation_operators(copy.vertices, copy.faces, ph2[:, :k], d2),
    )
    kw = dict(w_lap=0.3, w_dcomm=0.5, w_orient=2.0, orient_ops=ops, desc_weights=w)
    C_d = fm.fit_functional_map(*args, solver="dense", **kw)
    C_l = fm.fit_functional_map(*args, solver="lbfgs", **kw)
    E = lambda C: fm.fmap_energy(C, *args[:8], **kw)  # noqa: E731
    assert abs(E(C_d) - E(C_l)) <= 1e-6 * E(C_d)
    rng = np.random.default_rng(0)
    for _ in range(5):  # a minimum (first column pinned): every other direction costs energy
        dC = rng.standard_normal(C_d.shape) * 1e-3
        dC[:, 0] = 0
        assert E(C_d + dC) > E(C_d)
    terms = fm.fmap_energy(C_d, *args[:8], terms=True, **kw)
    assert set(terms) == {"desc", "lap", "dcomm", "orient", "total"} and terms["orient"] > 0
    with pytest.raises(InvalidArgumentError):
        fm.fit_functional_map(*args, w_orient=1.0)  # orientation needs its operators
    # precomputed descriptor-commutativity operators of the raw columns give the same map
    given = (fm.multiplicative_operators(d1, ph1[:, :k], m1), fm.multiplicative_operators(d2, ph2[:, :k], m2))
    C_g = fm.fit_functional_map(*args, solver="dense", dcomm_ops=given, **kw)
    assert np.abs(C_g - C_d).max() < 1e-10
    with pytest.raises(InvalidArgumentError):
        fm.fit_functional_map(*args, solver="dense", dcomm_ops=(given[0][:3], given[1][:3]), **kw)


def test_sampled_least_squares_fit_matches_lstsq():
    rng = np.random.default_rng(0)
    A, B = rng.standard_normal((400, 30)), rng.standard_normal((400, 20))
    np.testing.assert_allclose(cv._least_squares(A, B), np.linalg.lstsq(A, B, rcond=None)[0], atol=1e-10)
    A[:, 5] = A[:, 4]  # rank-deficient: falls back to lstsq's minimum-norm solution
    np.testing.assert_allclose(cv._least_squares(A, B), np.linalg.lstsq(A, B, rcond=None)[0], atol=1e-8)


@pytest.mark.parametrize("dim", [2, 3, 5])
def test_euclidean_farthest_point_sampling_takes_the_farthest_point_each_step(dim):
    X = np.random.default_rng(dim).standard_normal((300, dim))
    s = rf.farthest_point_sampling(X, 40, seed=3)
    assert len(np.unique(s)) == 40
    assert s[0] == np.random.default_rng(3).integers(300)
    for i in range(1, 40):  # by brute force: the point farthest from those chosen before it
        d = np.linalg.norm(X[:, None, :] - X[s[:i]][None, :, :], axis=2).min(axis=1)
        assert d[s[i]] == pytest.approx(d.max(), rel=1e-12)
    assert sorted(rf.farthest_point_sampling(X, 1000, seed=0)) == list(range(300))


def test_grid_sampling_spreads_about_n_samples_like_farthest_points():
    """One sample per occupied grid cell: about the number asked for, distinct and sorted, covering
    the points about as well as a farthest-point sample of the same size; seeded."""
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(0)
    X = rng.standard_normal((4000, 3))
    X /= np.linalg.norm(X, axis=1, keepdims=True)  # a sphere's surface, like a mesh's vertices
    s = rf.grid_sampling(X, 400, seed=1)
    assert abs(len(s) - 400) <= 8 and np.all(np.diff(s) > 0)
    f = rf.farthest_point_sampling(X, len(s), seed=1)
    cover_grid = cKDTree(X[s]).query(X)[0]
    cover_fps = cKDTree(X[f]).query(X)[0]
    assert cover_grid.max() < 2.0 * cover_fps.max() and cover_grid.mean() < 1.25 * cover_fps.mean()
    np.testing.assert_array_equal(rf.grid_sampling(X, 400, seed=1), s)
    assert not np.array_equal(rf.grid_sampling(X, 400, seed=2), s)
    np.testing.assert_array_equal(rf.grid_sampling(X, 5000), np.arange(4000))
    with pytest.raises(InvalidArgumentError):
        rf.grid_sampling(X, 0)


def test_refine_samples_of_every_vertex_are_all_vertices(starfish):
    from ilc.multires import _refine_samples

    np.testing.assert_array_equal(_refine_samples(starfish, starfish.n_vertices + 5, 0),
                                  np.arange(starfish.n_vertices))
    part = _refine_samples(starfish, 50, 0)
    np.testing.assert_array_equal(part, np.sort(rf.farthest_point_sampling(starfish.vertices, 50, 0)))
    np.testing.assert_array_equal(_refine_samples(starfish, 50, 0, "grid"), rf.grid_sampling(starfish.vertices, 50, 0))


def test_desc_weights_favour_the_weighted_descriptor(starfish, starfish_copy):
    copy, perm = starfish_copy
    ev1, ph1, m1 = _basis(starfish, 30)
    ev2, ph2, m2 = _basis(copy, 30)
    d1 = de.wks(ev1, ph1, 30)
    d2 = de.wks(ev2, ph2, 30)
    d2[:, 4] = d1[perm[::-1], 4]  # one descriptor column disagrees with the others
    w = np.ones(30)
    w[4] = 1000.0
    k = 10

    def residual(C, j):
        a = fm.project(d1[:, j] / np.sqrt(m1 @ d1[:, j] ** 2 / m1.sum()), ph1[:, :k], m1)
        b = fm.project(d2[:, j] / np.sqrt(m2 @ d2[:, j] ** 2 / m2.sum()), ph2[:, :k], m2)
        return np.linalg.norm(C @ a - b) / np.linalg.norm(b)

    C_plain = fm.fit_functional_map(d1, d2, ev1, ph1, m1, ev2, ph2, m2, k, k)
    C_w = fm.fit_functional_map(d1, d2, ev1, ph1, m1, ev2, ph2, m2, k, k, desc_weights=w)
    assert residual(C_w, 4) < 0.5 * residual(C_plain, 4)
    assert residual(C_w, 7) > residual(C_plain, 7)  # at the expense of the others


def test_icp_and_zoomout_recover_a_perturbed_identity(starfish):
    ev, ph, m = _basis(starfish, 40)
    rng = np.random.default_rng(0)
    C0 = np.eye(15) + 0.08 * rng.standard_normal((15, 15))
    ident = np.arange(starfish.n_vertices)
    start = np.mean(cv.pointmap_from_fmap(C0, ph, ph) == ident)
    C_icp, p_icp = rf.icp_refine(C0, ph, ph, n_iter=15, M2=m)
    assert np.allclose(C_icp @ C_icp.T, np.eye(15), atol=1e-8)
    assert np.mean(p_icp == ident) > max(start, 0.9)
    C_zo, p_zo = rf.zoomout(C0, ph, ph, m, 40, step=2)
    assert C_zo.shape == (40, 40) and np.mean(p_zo == ident) > 0.95
    C_f, p_f = rf.fast_zoomout(C0, ph, ph, m, (40, 35), step=(5, 4), n_samples=400, vertices2=starfish.vertices)
    assert C_f.shape == (35, 40) and np.mean(p_f == ident) > 0.9
    with pytest.raises(InvalidArgumentError):
        rf.zoomout(C0, ph, ph, m, 60)  # more eigenvectors than given


def test_bijective_zoomout_recovers_both_maps_of_a_relabelled_scaled_copy(starfish, starfish_copy):
    copy, perm = starfish_copy  # copy vertex y is starfish vertex perm[y]; area x 2.25
    inv = np.argsort(perm)
    _, ph1, m1 = _basis(starfish, 40)
    _, ph2, m2 = _basis(copy, 40)
    C_true = cv.fmap_from_pointmap(perm, ph1, ph2, m2, 15, 15)
    rng = np.random.default_rng(0)
    C0 = C_true + 0.08 * np.abs(C_true[0, 0]) * rng.standard_normal((15, 15))
    start = np.mean(cv.pointmap_from_fmap(C0, ph1, ph2) == perm)
    C12, C21, p21, p12 = rf.bijective_zoomout(C0, ph1, ph2, m1, m2, 40, step=5)
    assert C12.shape == (40, 40) and C21.shape == (40, 40)
    assert np.mean(p21 == perm) > max(start, 0.95) and np.mean(p12 == inv) > 0.95
    # both maps are in the bases as given: C21 ~ C12^T / (area2 / area1), constants to constants
    assert np.isclose(C12[0, 0] ** 2, 2.25, rtol=1e-3) and np.isclose(C21[0, 0] ** 2, 1 / 2.25, rtol=1e-3)
    assert np.abs(C21 - C12.T / 2.25).max() < 0.05 * np.abs(C21[0, 0])
    # sampled iterations (every third vertex of each shape), final maps on every vertex
    _, _, q21, q12 = rf.bijective_zoomout(C0, ph1, ph2, m1, m2, 40, step=5,
                                          samples1=np.arange(0, starfish.n_vertices, 3),
                                          samples2=np.arange(1, copy.n_vertices, 3))
    assert len(q21) == copy.n_vertices and len(q12) == starfish.n_vertices
    assert np.mean(q21 == perm) > 0.9 and np.mean(q12 == inv) > 0.9


def test_bijective_zoomout_arguments_checked(starfish):
    _, ph, m = _basis(starfish, 30)
    C0 = np.eye(10)
    with pytest.raises(InvalidArgumentError):
        rf.bijective_zoomout(C0, ph, ph, m, m, 40)  # more eigenvectors than given
    with pytest.raises(InvalidArgumentError):
        rf.bijective_zoomout(C0, ph, ph, m, m, 20, C21=np.eye(12))
    with pytest.raises(InvalidArgumentError):
        rf.bijective_zoomout(C0, ph, ph, m, m, 20, samples1=[0, starfish.n_vertices])
    with pytest.raises(InvalidArgumentError):
        rf.bijective_zoomout(C0, ph, ph, m, m, 20, samples2=np.arange(5))  # too few to fit 20
    with pytest.raises(InvalidArgumentError):
        rf.bijective_zoomout(C0, ph, ph, m[:-1], m, 20)  # mass of another mesh


# ------------------------------------------------------------------ operators
def test_face_gradient_of_a_linear_function():
    v, f = grid(9, 2.0)
    G = op.face_gradient_operator(v, f)
    assert G.shape == (3 * len(f), len(v))
    g = (G @ (2 * v[:, 0] - 3 * v[:, 1] + 1)).reshape(-1, 3)
    assert np.allclose(g, [2.0, -3.0, 0.0])
    vs, fs = icosphere(2)
    gs = op.face_gradients(vs, fs, vs[:, 2])
    nrm, _ = op.face_normals(vs, fs)
    assert np.allclose(np.einsum("mc,mc->m", gs, nrm), 0.0, atol=1e-12)  # tangent to the faces


def test_orientation_operator_of_coordinates_on_a_plane():
    v, f = grid(9, 2.0)
    areas = Shape(v, f).vertex_areas
    # n x grad x = z x e_x = e_y, and <e_y, grad y> = 1: W y integrates 1 against each hat function
    W = op.orientation_operator(v, f, v[:, 0])
    assert np.allclose(W @ v[:, 1], areas)
    assert np.allclose(W @ v[:, 0], 0.0)  # <n x grad f, grad f> = 0
    assert np.allclose(op.orientation_operator(v, f[:, ::-1], v[:, 0]) @ v[:, 1], -areas)  # flipped faces
    # in a basis the operators are the Galerkin form of W, and (nearly) antisymmetric
    s = Shape(*icosphere(3))
    ev, ph = s.eigenbasis(16)
    D = np.c_[s.vertices[:, 0], s.vertices[:, 1] ** 2]
    ops = op.spectral_orientation_operators(s.vertices, s.faces, ph, D)
    ref = ph.T @ (op.orientation_operator(s.vertices, s.faces, D[:, 1]) @ ph)
    assert np.allclose(ops[1], ref, atol=1e-10)
    assert np.abs(ops + ops.transpose(0, 2, 1)).max() < 0.05 * np.abs(ops).max()
    assert np.allclose(op.spectral_orientation_operators(s.vertices, s.faces, ph, D, reversing=True), -ops)
    nrm, _ = op.face_normals(s.vertices, s.faces)  # explicit normals: the general (not closed-surface) path
    assert np.allclose(op.spectral_orientation_operators(s.vertices, s.faces, ph, D, normals=nrm), ops, atol=1e-12)
    assert np.allclose(op.spectral_orientation_operators(s.vertices, s.faces, ph, D, normals=-nrm), -ops, atol=1e-12)
    plane = Shape(v, f)  # a surface with boundary
    _, ph_p = plane.eigenbasis(8)
    ops_p = op.spectral_orientation_operators(v, f, ph_p, v[:, :1])
    assert np.allclose(ops_p[0], ph_p.T @ (W @ ph_p), atol=1e-10)
    unit = op.spectral_orientation_operators(s.vertices, s.faces, ph, D[:, :1], normalize=True)
    assert unit.shape == (1, 16, 16) and np.isfinite(unit).all()


# ------------------------------------------------------------- real shapes
def _err(shape_b, p2p_12, vts_a, vts_b, every=10):
    return 100 * geodesic_error(shape_b, p2p_12, vts_a[::every], vts_b[::every]).mean()


def test_orientation_term_tells_a_shape_from_its_mirror_image():
    col = example_collection()
    s = col.shape("tr_reg_000")
    vts, vts_sym = col.correspondence("tr_reg_000"), col.correspondence("tr_reg_000", symmetric=True)
    mirror = Shape(s.vertices * [-1.0, 1.0, 1.0], s.faces[:, ::-1], name="mirror")  # outward normals kept
    ev1, ph1, m1 = _basis(s, 60)
    ev2, ph2, m2 = _basis(mirror, 60)
    d1 = de.normalize_descriptors(de.wks(ev1, ph1, 100), m1)[:, ::5]
    d2 = de.normalize_descriptors(de.wks(ev2, ph2, 100), m2)[:, ::5]
    k = 20
    O1 = op.spectral_orientation_operators(s.vertices, s.faces, ph1[:, :k], d1)
    C_true = cv.fmap_from_pointmap(np.arange(s.n_vertices), ph1, ph2, m2, k, k)  # the vertex identity
    res = {}
    for name, reversing in (("preserving", False), ("reversing", True)):
        O2 = op.spectral_orientation_operators(mirror.vertices, mirror.faces, ph2[:, :k], d2, reversing=reversing)
        kw = dict(w_orient=3.0, orient_ops=(O1, O2))
        C = fm.fit_functional_map(d1, d2, ev1, ph1, m1, ev2, ph2, m2, k, k, **kw)
        e_true = fm.fmap_energy(C_true, d1, d2, ev1, ph1, m1, ev2, ph2, m2, terms=True, **kw)["orient"]
        Cz, _ = rf.zoomout(C, ph1, ph2, m2, 50, step=3)
        p12 = cv.pointmap_12_from_fmap(Cz, ph1, ph2)
        res[name] = (e_true, _err(mirror, p12, vts, vts, 20), _err(mirror, p12, vts, vts_sym, 20))
    # the true map (a reflection) anti-commutes with the preserving operators, commutes with the reversing ones
    assert res["preserving"][0] > 1.0 > 1e3 * res["reversing"][0]
    # so the reversing term finds it (measured error 0.00), the preserving one its left-right
    # flip (measured 65 from the truth, 2.3 from the symmetric ground truth)
    assert res["reversing"][1] < 1.0
    assert res["preserving"][1] > 30.0 and res["preserving"][2] < 5.0


def test_faust_landmark_heat_kernel_maps_beat_wks_alone(faust):
    a, b = "tr_reg_002", "tr_reg_007"  # the first test pair; WKS alone flips it
    sa, sb = faust.shape(a), faust.shape(b)
    va, vb = faust.correspondence(a), faust.correspondence(b)
    ev1, ph1, m1 = _basis(sa, 100)
    ev2, ph2, m2 = _basis(sb, 100)
    w1 = de.normalize_descriptors(de.wks(ev1, ph1, 100), m1)[:, ::5]
    w2 = de.normalize_descriptors(de.wks(ev2, ph2, 100), m2)[:, ::5]
    pairs = np.c_[va[FAUST_LANDMARKS], vb[FAUST_LANDMARKS]]
    factors = np.geomspace(0.01, 1.0, 10)
    h1 = de.heat_kernel_maps(ev1, ph1, pairs[:, 0], de.relative_times(ev1, factors))
    h2 = de.heat_kernel_maps(ev2, ph2, pairs[:, 1], de.relative_times(ev2, factors))

    def pipeline(d1, d2, fast=False):
        C = fm.fit_functional_map(d1, d2, ev1, ph1, m1, ev2, ph2, m2, 20, 20)
        if fast:
            Cz, _ = rf.fast_zoomout(C, ph1, ph2, m2, 100, step=2, n_samples=1000, vertices2=sb.vertices)
        else:
            Cz, _ = rf.zoomout(C, ph1, ph2, m2, 100, step=2)
        return _err(sb, cv.pointmap_12_from_fmap(Cz, ph1, ph2), va, vb)

    e_wks = pipeline(w1, w2)
    d1, d2 = np.c_[w1, h1], np.c_[w2, h2]
    e_lm = pipeline(d1, d2)
    e_lm_fast = pipeline(d1, d2, fast=True)
    assert e_wks > 15.0  # measured 45: a left/right flip
    assert e_lm < 4.0  # measured 1.9
    assert abs(e_lm_fast - e_lm) < 1.0
    # Eq. 8: matching the heat kernel maps directly is coarser but right
    p12 = rf.hkm_pointmap(ev2, ph2, ev1, ph1, pairs[:, ::-1], np.geomspace(0.003, 0.3, 10), relative=True)
    assert _err(sb, p12, va, vb) < 10.0  # measured 4.8


def test_smoothed_curvature_keeps_constants_and_smooths_spikes():
    from ilc.spectral.descriptors import relative_times, smoothed_curvature

    from .conftest import icosphere
    from ilc.shape import Shape

    v, f = icosphere(3)
    s = Shape(v, f)
    ev, ph = s.eigenbasis(30)
    m = np.asarray(s.laplacian[1].diagonal()).ravel()
    t = relative_times(ev, (0.001, 0.01))
    const = smoothed_curvature(np.full(s.n_vertices, 2.0), ev, ph, m, t)
    np.testing.assert_allclose(const, 2.0, rtol=1e-6)
    spike = np.zeros(s.n_vertices)
    spike[:5] = 1.0
    sm = smoothed_curvature(spike, ev, ph, m, t, clip_percentile=100.0)
    assert sm.shape == (s.n_vertices, 2)
    assert np.ptp(sm[:, 1]) < np.ptp(sm[:, 0]) < 1.0  # wider kernel, flatter result
