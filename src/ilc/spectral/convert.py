"""Conversions between functional maps and point maps, and the nearest-neighbour search behind them.

Conventions (those of pyFM): shape 1 is the source, shape 2 the target.

* ``C12`` (k2, k1) maps coefficients of functions on shape 1 (in
  ``evecs1[:, :k1]``) to coefficients on shape 2 (in ``evecs2[:, :k2]``).
* ``p2p_21`` (n2,) gives for each vertex of shape 2 a vertex of shape 1. It
  *pulls back* functions: ``f2 = f1[p2p_21]``, hence
  ``C12 = Phi2^T M2 Phi1[p2p_21]``.
* ``p2p_12`` (n1,) is the forward map, source vertex -> target vertex (what the
  product reports).

Spectral embedding: the indicator of vertex ``x`` on shape 1 has
coefficients ``m1_x Phi1[x]``; ``C12`` carries them to the coefficients
``m2_y Phi2[y]`` of the indicator of its preimage ``y``. Vertex areas scale
with the shape, so ``C12 Phi1[x]^T ~ r Phi2[y]^T`` with ``r = area2 / area1``.
The source points thus sit at the rows of ``Phi1[:, :k1] @ C12.T`` and the
target points at the rows of ``r * Phi2[:, :k2]``, both in R^k2:
:func:`pointmap_from_fmap` matches each target row to its nearest source
row, :func:`pointmap_12_from_fmap` each source row to its nearest target row
(same embedding, queried the other way). ``r`` is read off the constant
first eigenvectors (``phi_0 = +-1 / sqrt(area)``), so no mass matrix is
needed; it is 1 when a first column is not constant (a custom basis). This
is the same as working in unit-area bases, and matters: areas within a
FAUST_r pair differ by up to 30 %, and without ``r`` the ZoomOut error of
such a pair grows by half (x100: 1.6 -> 2.6).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..errors import InvalidArgumentError

__all__ = [
    "nearest_neighbors",
    "basis_area",
    "area_ratio",
    "pointmap_from_fmap",
    "pointmap_12_from_fmap",
    "fmap_from_pointmap",
    "invert_pointmap",
]

# Measured single-threaded (OpenBLAS, FAUST_r 5k x 5k vertices, best of 5):
#   dim       6      10      20      30      60     100
#   gemm    15 ms   14 ms   17 ms   21 ms   32 ms   48 ms
#   kdtree   8 ms   36 ms  270 ms  460 ms  0.96 s  1.7 s
# so the tree is only used for very low dimensions, where it wins.
_TREE_MAX_DIM = 6
_BLOCK_BYTES = 8 << 20


def nearest_neighbors(database, queries, method: str = "auto", probes: int = 8, seed: int = 0) -> np.ndarray:
    """Index of the nearest database row (Euclidean) for each query row.

    Parameters
    ----------
    database : (n, d) array
    queries : (q, d) array
    method : {"auto", "gemm", "kdtree", "cells"}
        ``gemm``: brute force in float32 by blocks, using
        ``|a - b|^2 = |a|^2 - 2 (a.b - |b|^2 / 2)``: one GEMM per block of
        queries, with ``-|b|^2 / 2`` folded in as an extra coordinate, then
        ``argmax`` per row (``|a|^2`` does not change the winner).
        Exact up to float32 rounding: near-ties may resolve differently
        from a float64 search. ``kdtree``: scipy cKDTree, exact.
        ``auto`` uses the tree only for d <= 6, else ``gemm`` (both exact).
        ``cells`` (approximate, for large sets): the database is split into the Voronoi cells of
        ``2 sqrt(n)`` random rows, and each query is compared with the members of the ``probes``
        cells whose centres are nearest to it, cell by cell in GEMMs. Measured on the final
        ZoomOut map of subdivided FAUST_r pairs (100 dimensions): the same index as ``gemm``
        for 99.9 % of 20k queries (0.33 s against 1.34 s) and 99.87 % of 80k (1.3 s against
        31 s), the others within 0.011 sqrt(area) of it in 3D (a neighbouring vertex).
    probes, seed : int
        Cells searched per query, and the seed of the cell centres (``cells`` only).

    Returns
    -------
    (q,) int64
    """
    db = np.asarray(database)
    qs = np.asarray(queries)
    if db.ndim != 2 or qs.ndim != 2 or db.shape[1] != qs.shape[1]:
        raise InvalidArgumentError(f"database and queries must be (n, d) and (q, d), got {db.shape}, {qs.shape}")
    if len(db) == 0:
        raise InvalidArgumentError("empty database")
    if method == "auto":
        method = "kdtree" if db.shape[1] <= _TREE_MAX_DIM else "gemm"
    if method == "kdtree":
        from scipy.spatial import cKDTree

        return np.asarray(cKDTree(db).query(qs, k=1)[1], dtype=np.int64)
    if method == "cells":
        return _nearest_by_cells(db, qs, probes, seed)
    if method != "gemm":
        raise InvalidArgumentError(f"method must be auto, gemm, kdtree or cells, got {method!r}")
    n = len(db)
    a, bt = _augmented(db, qs)
    # argmax of a.b - |b|^2 / 2  ==  argmin of |a - b|^2
    block = int(max(16, min(len(qs), _BLOCK_BYTES // (4 * n))))
    out = np.empty(len(qs), dtype=np.int64)
    buf = np.empty((block, n), dtype=np.float32)
    for s in range(0, len(qs), block):
        e = min(len(qs), s + block)
        score = np.matmul(a[s:e], bt, out=buf[: e - s])
        out[s:e] = np.argmax(score, axis=1)
    return out


def _augmented(db: np.ndarray, qs: np.ndarray):
    """float32 ``(q, d + 1)`` queries and ``(d + 1, n)`` database whose product is ``a.b - |b|^2 / 2``."""
    n, d = db.shape
    # centre both sets on the database mean: smaller numbers, less float32 cancellation
    centre = db.mean(axis=0)
    dbc = db - centre
    b = np.empty((n, d + 1), dtype=np.float32)
    b[:, :d] = dbc
    b[:, d] = -0.5 * np.einsum("ij,ij->i", dbc, dbc)
    a = np.empty((len(qs), d + 1), dtype=np.float32)
    a[:, :d] = qs - centre
    a[:, d] = 1.0
    return a, np.ascontiguousarray(b.T)


def _nearest_by_cells(db: np.ndarray, qs: np.ndarray, probes: int, seed: int) -> np.ndarray:
    """``nearest_neighbors(method="cells")``: exact search within the ``probes`` nearest cells."""
    n = len(db)
    n_cells = int(min(n, max(1, 2 * np.sqrt(n))))
    probes = int(min(max(1, probes), n_cells))
    if n_cells <= probes:  # every cell searched: the brute force is the same work
        return nearest_neighbors(db, qs, "gemm")
    centres = db[np.sort(np.random.default_rng(seed).choice(n, size=n_cells, replace=False))]
    member_cell = nearest_neighbors(centres, db, "gemm")
    # the probes nearest centres of each query, by blocks of queries
    a, ct = _augmented(centres, qs)
    block = int(max(16, min(len(qs), _BLOCK_BYTES // (4 * n_cells))))
    probed = np.empty((len(qs), probes), dtype=np.int64)
    for s in range(0, len(qs), block):
        score = a[s : s + block] @ ct
        probed[s : s + block] = np.argpartition(-score, probes - 1, axis=1)[:, :probes]
    # for each cell, the queries probing it and its members; one GEMM per cell
    cell_q = probed.ravel()
    order = np.argsort(cell_q, kind="stable")
    query_of = np.repeat(np.arange(len(qs)), probes)[order]
    q_start = np.searchsorted(cell_q[order], np.arange(n_cells + 1))
    members = np.argsort(member_cell, kind="stable")
    m_start = np.searchsorted(member_cell[members], np.arange(n_cells + 1))
    a, bt = _augmented(db, qs)
    best = np.full(len(qs), -np.inf, dtype=np.float32)
    out = np.zeros(len(qs), dtype=np.int64)
    for j in range(n_cells):
        q, m = query_of[q_start[j] : q_start[j + 1]], members[m_start[j] : m_start[j + 1]]
        if len(q) == 0 or len(m) == 0:
            continue
        score = a[q] @ bt[:, m]
        k = np.argmax(score, axis=1)
        value = score[np.arange(len(q)), k]
        better = value > best[q]  # each query probes a cell once, so q has no repeats
        best[q[better]] = value[better]
        out[q[better]] = m[k[better]]
    return out


def basis_area(evecs) -> float | None:
    """Area implied by a constant first eigenvector (``phi_0 = +-1/sqrt(area)``), else None.

    Parameters
    ----------
    evecs : (n, k) array (rows may be a subset of the vertices)
    """
    col = np.asarray(evecs[:, 0], dtype=np.float64)
    mean = float(np.mean(col))
    # 1e-4: bases refined in float32 (refined_eigenbasis, precision="single") keep ripples of
    # ~1e-5 on the constant vector; ARPACK's are ~1e-8. Taken as not constant, the area ratio
    # would be dropped (FAUST_r turbo maps 0.05 worse on average, two bodies turned round).
    if mean == 0.0 or float(np.max(np.abs(col - mean))) > 1e-4 * abs(mean):
        return None
    return 1.0 / (mean * mean)


def area_ratio(evecs1, evecs2) -> float:
    """``area2 / area1`` from the constant first eigenvectors; 1 if either is not constant."""
    a1, a2 = basis_area(evecs1), basis_area(evecs2)
    return 1.0 if a1 is None or a2 is None else a2 / a1


def _check_fmap(C12, evecs1, evecs2):
    C = np.asarray(C12, dtype=np.float64)
    if C.ndim != 2:
        raise InvalidArgumentError(f"C12 must be a (k2, k1) matrix, got shape {C.shape}")
    k2, k1 = C.shape
    if evecs1.shape[1] < k1 or evecs2.shape[1] < k2:
        raise InvalidArgumentError(
            f"C12 is {k2}x{k1} but only {evecs1.shape[1]} source / {evecs2.shape[1]} target eigenvectors are given"
        )
    return C, k1, k2


def pointmap_from_fmap(C12, evecs1, evecs2, method: str = "auto") -> np.ndarray:
    """Point map ``p2p_21`` (target -> source) from ``C12``: nearest neighbours in the spectral embedding.

    ``p2p_21[y] = argmin_x || r Phi2[y, :k2] - C12 Phi1[x, :k1]^T ||`` with
    ``r = area2 / area1`` (see the module docstring; 1 for equal areas).

    Parameters
    ----------
    C12 : (k2, k1) array
    evecs1 : (n1, >=k1) array
        Source eigenvectors; the rows may be a subset of the vertices (the
        result then indexes that subset).
    evecs2 : (n2, >=k2) array
        Target eigenvectors (rows may be a subset likewise).
    method : see :func:`nearest_neighbors`

    Returns
    -------
    p2p_21 : (n2,) int64, values in [0, n1)
    """
    C, k1, k2 = _check_fmap(C12, evecs1, evecs2)
    emb1 = np.asarray(evecs1[:, :k1]) @ C.T  # (n1, k2)
    emb2 = area_ratio(evecs1, evecs2) * np.asarray(evecs2[:, :k2])
    return nearest_neighbors(emb1, emb2, method)


def pointmap_12_from_fmap(C12, evecs1, evecs2, method: str = "auto", adjoint: bool = True) -> np.ndarray:
    """Forward point map ``p2p_12`` (source -> target) from ``C12``.

    ``adjoint=True`` (default): the transpose serves as the map back,
    ``C21 = C12^T / r`` (exact for a scaled isometry, where
    ``C12 = sqrt(r) Q`` with ``Q`` orthonormal), and
    ``p2p_12[x] = argmin_y || Phi1[x, :k1] - Phi2[y, :k2] C12 ||``: each
    source vertex goes to the target vertex whose pulled-back (smoothed)
    source coordinates are closest to its own.
    ``adjoint=False``: the embedding of :func:`pointmap_from_fmap` queried the
    other way, ``p2p_12[x] = argmin_y || C12 Phi1[x, :k1]^T - r Phi2[y, :k2] ||``.
    After ZoomOut 20 -> 100 on 9 FAUST_r pairs the adjoint was a little more
    accurate on 8 of them (mean error x100 2.18 vs 2.24).

    Returns
    -------
    p2p_12 : (n1,) int64, values in [0, n2)
    """
    C, k1, k2 = _check_fmap(C12, evecs1, evecs2)
    if adjoint:
        emb2 = np.asarray(evecs2[:, :k2]) @ C  # (n2, k1)
        return nearest_neighbors(emb2, np.asarray(evecs1[:, :k1]), method)
    emb1 = np.asarray(evecs1[:, :k1]) @ C.T
    emb2 = area_ratio(evecs1, evecs2) * np.asarray(evecs2[:, :k2])
    return nearest_neighbors(emb2, emb1, method)


def fmap_from_pointmap(p2p_21, evecs1, evecs2, M2=None, k1: int | None = None, k2: int | None = None) -> np.ndarray:
    """Functional map ``C12`` (k2, k1) induced by a point map ``p2p_21``.

    With the target mass ``M2``: ``C12 = Phi2^T M2 Phi1[p2p_21]`` (the exact
    projection of the pulled-back basis). Without it, the least-squares fit
    ``argmin_C || Phi2 C - Phi1[p2p_21] ||``, which also works when the rows of
    ``evecs2`` (and ``p2p_21``) are a sample of the target vertices.

    Parameters
    ----------
    p2p_21 : (n2,) int array, or (n2, n1) sparse matrix (soft / precise map)
    evecs1 : (n1, >=k1) array
    evecs2 : (n2, >=k2) array
    M2 : (n2, n2) sparse mass matrix or (n2,) vertex areas, optional
    k1, k2 : int, optional
        Default: all columns given.

    Returns
    -------
    C12 : (k2, k1) float64
    """
    k1 = evecs1.shape[1] if k1 is None else int(k1)
    k2 = evecs2.shape[1] if k2 is None else int(k2)
    if k1 > evecs1.shape[1] or k2 > evecs2.shape[1]:
        raise InvalidArgumentError(f"k1={k1}, k2={k2} exceed the eigenvectors given")
    phi1 = np.asarray(evecs1[:, :k1])
    phi2 = np.asarray(evecs2[:, :k2])
    if sp.issparse(p2p_21):
        pulled = np.asarray(p2p_21 @ phi1)
    else:
        p2p = np.asarray(p2p_21)
        if p2p.ndim != 1 or len(p2p) != phi2.shape[0]:
            raise InvalidArgumentError(f"p2p_21 must have {phi2.shape[0]} entries, got shape {p2p.shape}")
        pulled = phi1[p2p]
    if M2 is None:
        return _least_squares(phi2, pulled)
    m2 = np.asarray(M2.diagonal() if sp.issparse(M2) else M2, dtype=np.float64).ravel()
    if m2.shape[0] != phi2.shape[0]:
        raise InvalidArgumentError("M2 does not match evecs2 (use M2=None for sampled vertices)")
    return phi2.T @ (m2[:, None] * pulled)


def _least_squares(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``argmin_X ||A X - B||`` for a tall, well-conditioned ``A`` (sampled eigenvectors).

    Normal equations with a Cholesky factorisation: 6x faster than ``lstsq``'s SVD at
    (2000, 100) (measured: 1.7 ms vs 10 ms), and ZoomOut calls it every iteration. Falls
    back to ``lstsq`` when ``A^T A`` is far from well-conditioned (squaring the condition
    number would cost accuracy).
    """
    import scipy.linalg as sla

    G = A.T @ A
    try:
        c, low = sla.cho_factor(G, check_finite=False)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(A, B, rcond=None)[0]
    d = np.abs(np.diag(c))
    if d.min() < 1e-6 * d.max():  # cond(G) > 1e12
        return np.linalg.lstsq(A, B, rcond=None)[0]
    return sla.cho_solve((c, low), A.T @ B, check_finite=False)


def invert_pointmap(p2p_21, n1: int, embedding1=None) -> np.ndarray:
    """A forward map ``p2p_12`` (n1,) from ``p2p_21`` (n2,), for when no functional map is at hand.

    Vertices of shape 1 that are some ``p2p_21[y]`` take one such ``y``; the
    others take the image of their nearest hit source vertex in
    ``embedding1`` (n1, d) (e.g. vertex positions or eigenvectors), or of the
    next hit vertex in index order if none is given.
    Prefer :func:`pointmap_12_from_fmap` when ``C12`` is known.

    Returns
    -------
    (n1,) int64
    """
    p2p = np.asarray(p2p_21, dtype=np.int64)
    out = np.full(n1, -1, dtype=np.int64)
    out[p2p] = np.arange(len(p2p))
    hit = np.flatnonzero(out >= 0)
    miss = np.flatnonzero(out < 0)
    if len(miss):
        if embedding1 is None:
            out[miss] = out[hit[np.clip(np.searchsorted(hit, miss), 0, len(hit) - 1)]]
        else:
            e1 = np.asarray(embedding1, dtype=np.float64)
            nn = nearest_neighbors(e1[hit], e1[miss])
            out[miss] = out[hit[nn]]
    return out
