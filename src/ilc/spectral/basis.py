"""Laplace-Beltrami eigenbasis of a mesh (generalised eigenproblem L phi = lambda M phi)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.linalg as la
import scipy.sparse.linalg as sla

from ..errors import InvalidArgumentError


def laplacian_eigenbasis(L: sp.spmatrix, M: sp.spmatrix, k: int, seed: int = 0, precision: str = "double"):
    """Smallest ``k`` eigenpairs of ``L phi = lambda M phi``.

    Parameters
    ----------
    L : (n, n) sparse, symmetric positive semi-definite stiffness matrix
    M : (n, n) sparse, diagonal positive mass matrix
    k : int
        Number of eigenpairs.
    seed : int
        Seeds the Lanczos start vector, so the basis (signs included) is reproducible. Where
        ``n <= DENSE_FACTOR * k`` the problem is solved densely instead (LAPACK, deterministic;
        faster there, see :data:`DENSE_FACTOR`).
    precision : {"double", "single"}
        "single": the dense solve in float32 (about half the time: 0.042-0.048 s against
        0.080-0.083 s on a 695-vertex copy of tr_reg_000, k = 130, single threaded),
        eigenvalues good to ~1e-7 of the largest eigenvalue of the matrix only. For start
        blocks that are refined afterwards (the two-grid bases of ``--turbo``), not for bases
        used as they are. ARPACK ignores it.

    Returns
    -------
    evals : (k,) float64, ascending (first ~0)
    evecs : (n, k) float64, M-orthonormal
    """
    dtype = _precision_dtype(precision)
    n = L.shape[0]
    if n <= DENSE_FACTOR * k:
        return _dense_eigenbasis(L, M, k, dtype)
    v0 = np.random.default_rng(seed).standard_normal(n)
    # shift-invert around a small negative sigma: L - sigma M is positive definite
    sigma = -1e-8 * abs(L.diagonal()).mean()
    # A Krylov subspace of 1.5 k (ARPACK's default is 2k + 1) is 25-60 % faster at k = 100,
    # but it can skip copies of a multiple eigenvalue (it did on an icosphere). Sylvester's
    # law of inertia tells: the number of negative pivots of L - s M is the number of
    # eigenvalues below s. If more lie below the largest one found than were found,
    # solve again with the default subspace.
    ncv = min(n - 1, max(k + 20, int(1.5 * k)))
    evals, evecs = sla.eigsh(L, k=k, M=M, sigma=sigma, which="LM", v0=v0, ncv=ncv)
    top = float(np.max(evals))
    if ncv < min(n - 1, 2 * k + 1) and eigenvalues_below(L, M, top + 1e-6 * abs(top) + 1e-12) > k:
        evals, evecs = sla.eigsh(L, k=k, M=M, sigma=sigma, which="LM", v0=v0)
    order = np.argsort(evals)
    evals, evecs = evals[order], evecs[:, order]
    evals[0] = max(evals[0], 0.0)
    return evals, evecs


#: :func:`laplacian_eigenbasis` solves densely where ``n <= DENSE_FACTOR * k``. Measured single
#: threaded, k = 130: 0.047 s against ARPACK's 0.145 s at 500 vertices, 0.073 / 0.105 at 700,
#: 0.10 / 0.12 at 850; k = 60: 0.033 / 0.060 at 500 but 0.048 / 0.042 at 700.
DENSE_FACTOR = 6


def _dense_eigenbasis(L: sp.spmatrix, M: sp.spmatrix, k: int, dtype=np.float64):
    """:func:`laplacian_eigenbasis` by LAPACK on the dense ``M^-1/2 L M^-1/2`` (small meshes),
    solved in ``dtype``; float64 results."""
    r = 1.0 / np.sqrt(np.asarray(M.diagonal()).ravel())
    A = (L.toarray() * r[:, None]) * r[None, :]
    k = min(k, A.shape[0])
    evals, U = la.eigh((0.5 * (A + A.T)).astype(dtype, copy=False), subset_by_index=[0, k - 1], driver="evr",
                       check_finite=False)
    evals = evals.astype(np.float64)
    evals[0] = max(evals[0], 0.0)
    return evals, U.astype(np.float64) * r[:, None]


def eigenvalues_below(L: sp.spmatrix, M: sp.spmatrix, s: float) -> int:
    """Number of eigenvalues of ``L phi = lambda M phi`` below ``s`` (Sylvester's law of inertia).

    Counts the negative pivots of a symmetric (diagonal-pivoting) LU factorisation of ``L - s M``.
    """
    A = (L - s * M).tocsc()
    lu = sla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    return int(np.count_nonzero(lu.U.diagonal() < 0))


#: :func:`facing_neighbors`: a neighbour counts only where its normal and the query's make a
#: cosine above this, and it is looked for among this many nearest points
FACING_MIN_DOT = 0.5
FACING_CANDIDATES = 16


def facing_neighbors(points: np.ndarray, queries: np.ndarray, k: int, point_normals: np.ndarray | None = None,
                     query_normals: np.ndarray | None = None, *, tree=None,
                     min_dot: float = FACING_MIN_DOT, candidates: int = FACING_CANDIDATES):
    """The ``k`` nearest ``points`` (3D) of each query, only those that face the same way.

    Two parts of a surface that touch or nearly touch (a hand on a thigh, a crouching figure's
    knees against its chest) face opposite ways, and a plain nearest-point search mixes them: on
    the crouching TOSCA_r victoria21, the full mesh's eigenvectors carried to its 700-vertex copy
    that way had Rayleigh quotients on the copy up to 21x their eigenvalues among the first 30
    (median deviation 42 %); keeping only neighbours whose normal makes a cosine above
    ``min_dot`` with the query's, 1.2x at most (6 %). With normals, each query takes the
    ``k`` nearest facing points among its ``candidates`` nearest, and its nearest point where
    none faces its way.

    Parameters
    ----------
    points : (n, 3) array
    queries : (q, 3) array
    k : int
    point_normals, query_normals : (n, 3), (q, 3) unit normals, optional
        Without them, the plain ``k`` nearest points.
    tree : scipy.spatial.cKDTree over ``points``, optional

    Returns
    -------
    dist, idx : (q, k) float64, int64
        Distances and indices of the neighbours, nearest first; where fewer than ``k`` face the
        query's way, the missing ones have ``dist = inf`` (and ``idx`` of the nearest point).
    """
    from scipy.spatial import cKDTree

    pts = np.asarray(points, dtype=np.float64)
    qs = np.asarray(queries, dtype=np.float64)
    tree = tree if tree is not None else cKDTree(pts)
    k = int(min(max(1, k), len(pts)))
    if point_normals is None or query_normals is None:
        dist, idx = tree.query(qs, k=k)
        return dist.reshape(len(qs), k), np.asarray(idx, dtype=np.int64).reshape(len(qs), k)
    c = int(min(max(k, candidates), len(pts)))
    dist, idx = tree.query(qs, k=c)
    dist, idx = dist.reshape(len(qs), c), np.asarray(idx, dtype=np.int64).reshape(len(qs), c)
    facing = np.einsum("qcd,qd->qc", np.asarray(point_normals)[idx], np.asarray(query_normals)) > min_dot
    facing[~facing.any(axis=1), 0] = True  # nothing faces this way: the nearest point
    order = np.argsort(~facing, axis=1, kind="stable")[:, :k]  # facing ones first, nearest first
    rows = np.arange(len(qs))[:, None]
    d, i = dist[rows, order], idx[rows, order]
    d[~facing[rows, order]] = np.inf
    return d, np.where(np.isfinite(d), i, idx[:, :1])


def interpolation_matrix(points: np.ndarray, queries: np.ndarray, n_neighbors: int = 4, *,
                         point_normals: np.ndarray | None = None,
                         query_normals: np.ndarray | None = None) -> sp.csr_matrix:
    """Inverse-square-distance weights of the ``n_neighbors`` nearest ``points`` of each query.

    Parameters
    ----------
    points : (n, 3) array
        Where values are known (e.g. the vertices of a decimated copy).
    queries : (q, 3) array
        Where they are wanted (e.g. the vertices of the full mesh).
    n_neighbors : int
    point_normals, query_normals : (n, 3), (q, 3) unit normals, optional
        With both, only neighbours facing the query's way (:func:`facing_neighbors`): values
        are not carried between touching parts of a surface.

    Returns
    -------
    (q, n) sparse CSR, rows summing to 1: ``P @ f`` interpolates ``f`` given at ``points``.
    A query on a point takes that point's value.
    """
    dist, idx = facing_neighbors(points, queries, n_neighbors, point_normals, query_normals)
    kn = dist.shape[1]
    finite = np.isfinite(dist)
    # a floor far below the spacing: a query on a point takes its value (weight ~1e18 x the others)
    spacing = float(np.median(np.where(finite, dist, 0.0).max(axis=1))) if dist.size else 1.0
    floor = 1e-9 * max(spacing, 1e-300)
    w = np.where(finite, 1.0 / np.maximum(np.where(finite, dist, 1.0), floor) ** 2, 0.0)
    w /= w.sum(axis=1, keepdims=True)
    return sp.csr_matrix((w.ravel(), idx.ravel(), np.arange(0, kn * len(w) + 1, kn)), shape=(len(w), len(points)))


def refined_eigenbasis(L: sp.spmatrix, M: sp.spmatrix, start: np.ndarray, k: int, steps: int = 2,
                       max_steps: int = 4, tol: float | None = 0.02, shift: float | None = None,
                       residual: bool = True, precision: str = "double"):
    """Smallest ``k`` eigenpairs of ``L phi = lambda M phi`` by subspace iteration from ``start``.

    A two-grid eigensolver: ``start`` holds ``m > k`` approximations of the first eigenvectors,
    for instance a decimated copy's eigenvectors interpolated to this mesh
    (:func:`interpolation_matrix`). Each step applies ``(L - sigma M)^-1 M`` to the block (one
    sparse factorisation, block solves) and takes the Rayleigh-Ritz pairs of the span (the start's
    own Rayleigh-Ritz pairs first, which also set the shift). Error in
    eigenvector ``i`` shrinks by about ``lambda_i / lambda_(m+1)`` per step, so ``m`` should be
    ~1.3 k. Cost on a 5k-vertex mesh, ``k = 100``, ``m = 130``, two steps, single thread:
    ~0.25 s, against ~0.45 s for :func:`laplacian_eigenbasis` (ARPACK), whose time goes to its
    one-vector-at-a-time orthogonalisation, not to the solves (measured).

    ``tol``: after ``steps`` steps, more are taken (up to ``max_steps``) while the largest
    relative residual ``|L x - lambda M x|_(M^-1) / lambda`` of the ``k`` pairs exceeds it;
    None: exactly ``steps`` steps.

    Parameters
    ----------
    L : (n, n) sparse, symmetric positive semi-definite
    M : (n, n) sparse, diagonal positive
    start : (n, m) array, m >= k
    k : int
    steps, max_steps : int
        At least one step.
    tol : float or None
    shift : float, optional
        An estimate of the first non-zero eigenvalue (e.g. the decimated copy's). Given, the
        start's own Rayleigh-Ritz pairs are not computed: the first step's span is the same
        either way, they only set the shift (saves ~25 ms a shape at 5k vertices, m = 130).
    residual : bool
        False (with ``tol`` None only): the residual is not computed and nan is returned
        (one sparse product and a block norm: ~13 ms a shape at 5k vertices, k = 100, measured).
    precision : {"double", "single"}
        "single": the factorisation, the block solves and the Rayleigh-Ritz products in float32
        (the small eigenproblem and the result in float64). The solves take half the time
        (23 ms against 47 ms for 130 vectors on tr_reg_000, single threaded; the products 9
        against 18 ms); the solved block differs by ~2e-5 of its largest entry, far below the
        error of a start the steps refine (~1e-2). For few steps from a good start only.

    Returns
    -------
    evals : (k,) float64, ascending (first clipped at 0)
    evecs : (n, k) float64, M-orthonormal
    residual : float
        The largest relative residual of the ``k`` pairs returned (the first, ~0, excluded);
        nan where ``residual`` is False and ``tol`` None.
    """
    dtype = _precision_dtype(precision)
    X = np.asarray(start, dtype=np.float64)
    m = X.shape[1]
    if not 1 <= k <= m or steps < 1:
        raise InvalidArgumentError(f"need 1 <= k <= start.shape[1] and steps >= 1, got k={k}, m={m}, steps={steps}")
    mass = np.asarray(M.diagonal()).ravel()
    L_solve, mass_solve = _in_precision(L, mass, dtype)

    def worst(w, V):
        lam = np.maximum(w[:k], 0.0)
        R = L @ V[:, :k] - (mass[:, None] * V[:, :k]) * lam
        res = np.sqrt(np.einsum("ij,ij->j", R, R / mass[:, None]))
        scale = np.maximum(lam, lam[1] if k > 1 else 1.0)
        return float(np.max((res / scale)[1:])) if k > 1 else 0.0

    if shift is None:
        w, V = _ritz(L_solve, mass_solve, X)
        shift = float(w[1]) if m > 1 else 0.0
    else:
        V = X
    lu = _shifted_factor(L, M, shift, dtype)

    done = 0
    while True:
        w, V = _ritz(L_solve, mass_solve, _solve_block(lu, mass, V, dtype))
        done += 1
        if done >= steps:
            if tol is None and not residual:
                res = float("nan")
                break
            res = worst(w, V)
            if tol is None or res <= tol or done >= max_steps:
                break
    evals = w[:k].copy()
    evals[0] = max(evals[0], 0.0)
    return evals, V[:, :k], res


def nested_refined_eigenbases(L: sp.spmatrix, M: sp.spmatrix, blocks, ks, shift: float,
                              precision: str = "double", last_steps: int = 1) -> list[np.ndarray]:
    """Nested bases by one step of subspace iteration each: the ``i``-th from the start
    ``[blocks[0], ..., blocks[i]]``, sharing one factorisation and the blocks solved before.

    The first basis is exactly :func:`refined_eigenbasis` ``(L, M, blocks[0], ks[0], steps=1,
    tol=None, shift=shift, residual=False, precision=precision)``'s; each next one is the one
    step from the larger start, at the cost of solving only the added block (and a larger
    Rayleigh-Ritz). Used for a map chosen on ``ks[0]`` eigenfunctions and refined further on
    ``ks[-1]`` (``k_polish``), without changing the first basis. ``last_steps`` > 1: that many
    steps for the last basis (its ``ks[-1]`` vectors solved again on the same factorisation,
    then Rayleigh-Ritz); the others keep their one step.

    Parameters
    ----------
    L, M : as in :func:`refined_eigenbasis`
    blocks : sequence of (n, m_i) arrays
    ks : sequence of int, ascending, ``ks[i] <= m_0 + ... + m_i``
    shift, precision : as in :func:`refined_eigenbasis`
    last_steps : int, >= 1
        Subspace-iteration steps of the last basis.

    Returns
    -------
    list of (n, ks[i]) float64, M-orthonormal
    """
    dtype = _precision_dtype(precision)
    if len(blocks) != len(ks) or not len(ks):
        raise InvalidArgumentError("need one k per block, at least one")
    if int(last_steps) != last_steps or last_steps < 1:
        raise InvalidArgumentError(f"last_steps must be a whole number >= 1, got {last_steps!r}")
    sizes = np.cumsum([np.shape(b)[1] for b in blocks])
    if any(not 1 <= k <= m for k, m in zip(ks, sizes)) or list(ks) != sorted(ks):
        raise InvalidArgumentError(f"need ascending 1 <= ks[i] <= the start's size, got ks={list(ks)}, "
                                   f"sizes={sizes.tolist()}")
    mass = np.asarray(M.diagonal()).ravel()
    L_solve, mass_solve = _in_precision(L, mass, dtype)
    lu = _shifted_factor(L, M, shift, dtype)
    solved, out = [], []
    for block, k in zip(blocks, ks):
        solved.append(_solve_block(lu, mass, np.asarray(block, dtype=np.float64), dtype))
        if len(solved) == 1:
            out.append(_ritz(L_solve, mass_solve, solved[0])[1][:, :k])
        else:  # the later bases: only the k vectors kept, combined in the solves' precision
            out.append(_ritz(L_solve, mass_solve, np.hstack(solved), keep=k, combine=dtype)[1])
    for _ in range(last_steps - 1):  # more steps for the last basis alone, on the same factor
        out[-1] = _ritz(L_solve, mass_solve, _solve_block(lu, mass, out[-1], dtype), keep=ks[-1], combine=dtype)[1]
    return out


def _precision_dtype(precision: str):
    """The dtype of a ``precision`` argument ("double" or "single"); anything else refused."""
    if precision not in ("double", "single"):
        raise InvalidArgumentError(f"precision must be 'double' or 'single', got {precision!r}")
    return np.float32 if precision == "single" else np.float64


def _in_precision(L, mass, dtype):
    """``L`` and the mass diagonal in the precision of the solves (as given for float64)."""
    return (L if dtype == np.float64 else L.astype(dtype)), mass.astype(dtype)


def _shifted_factor(L, M, shift: float, dtype):
    """Sparse factorisation of ``L - sigma M`` for the subspace steps, ``sigma = -shift``."""
    # shift by about the first non-zero eigenvalue: L - sigma M is positive definite, and the
    # constant direction is not amplified ~1e8 times over the others (it would swamp the block)
    sigma = -max(float(shift), 1e-8 * abs(L.diagonal()).mean())
    # SymmetricMode with a minimum-degree ordering of A + A^T: the fill of a Cholesky factor
    return sla.splu((L - sigma * M).tocsc().astype(dtype), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                    options={"SymmetricMode": True})


def _solve_block(lu, mass, X, dtype):
    """One subspace step's solves: ``(L - sigma M)^-1 M X`` by the factor ``lu``, in ``dtype``."""
    return lu.solve((mass[:, None] * X).astype(dtype, copy=False))


def _ritz(L_solve, mass_solve, Y, keep: int | None = None, combine=np.float64):
    """Rayleigh-Ritz pairs of the span of ``Y``, ascending: products in ``Y``'s precision, the
    small problem in float64, the first ``keep`` (default all) vectors combined in ``combine``
    and returned in float64."""
    Y = Y / np.sqrt(np.maximum(np.einsum("ij,ij->j", Y, mass_solve[:, None] * Y), 1e-30))
    A = (Y.T @ (L_solve @ Y)).astype(np.float64)
    B = (Y.T @ (mass_solve[:, None] * Y)).astype(np.float64)
    w, U = la.eigh(0.5 * (A + A.T), 0.5 * (B + B.T))
    U = U if keep is None else U[:, :keep]
    V = Y.astype(combine, copy=False) @ U.astype(combine, copy=False)
    return w, V.astype(np.float64, copy=False)
