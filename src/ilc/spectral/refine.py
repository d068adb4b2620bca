"""Map refinement: spectral ICP, ZoomOut and its sampled variant, and heat-kernel-map matching (Eq. 8).

Conventions of :mod:`ilc.spectral.convert`: ``C12`` is (k2, k1), ``p2p_21``
maps each target vertex to a source vertex. Use
:func:`ilc.spectral.convert.pointmap_12_from_fmap` on the returned ``C12``
for the forward (source -> target) map.
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidArgumentError
from .convert import area_ratio, fmap_from_pointmap, nearest_neighbors, pointmap_from_fmap
from .descriptors import heat_kernel_maps, relative_times
from .fmap import _mass_diag

__all__ = [
    "icp_refine",
    "zoomout",
    "fast_zoomout",
    "bijective_zoomout",
    "farthest_point_sampling",
    "grid_sampling",
    "hkm_pointmap",
]


def _pair(k, name: str) -> tuple[int, int]:
    """(k1, k2) from an int or a pair."""
    if np.ndim(k) == 0:
        return int(k), int(k)
    if len(k) != 2:
        raise InvalidArgumentError(f"{name} must be an int or a pair (k1, k2), got {k!r}")
    return int(k[0]), int(k[1])


def _orthogonalize(C: np.ndarray) -> np.ndarray:
    """Closest matrix with orthonormal rows or columns (U V^T of the SVD)."""
    U, _, Vt = np.linalg.svd(C, full_matrices=False)
    return U @ Vt


def icp_refine(C12, evecs1, evecs2, n_iter: int = 10, M2=None, tol: float = 1e-10):
    """Spectral ICP (Ovsjanikov et al. 2012): alternate a point map and the nearest orthonormal map.

    Each iteration: ``p2p_21 = NN(C12)``, ``C = fmap_from_pointmap(p2p_21)``,
    then ``C12 = sqrt(r) U V^T`` from the SVD of ``C``: the nearest
    orthonormal matrix (the map of an isometry between unit-area shapes),
    times ``sqrt(r)``, ``r = area2 / area1`` read off the constant first
    eigenvectors (:func:`ilc.spectral.convert.area_ratio`).

    Parameters
    ----------
    C12 : (k2, k1) array
    evecs1 : (n1, >=k1) array
    evecs2 : (n2, >=k2) array
    n_iter : int
    M2 : (n2, n2) sparse or (n2,) array, optional
        Target mass: ``C = Phi2^T M2 Phi1[p2p]``; least squares without it.
    tol : float
        Stop when ``||C_new - C||_F / sqrt(k)`` falls below it.

    Returns
    -------
    C12 : (k2, k1) float64
    p2p_21 : (n2,) int64, from the final ``C12``
    """
    C = np.asarray(C12, dtype=np.float64)
    k2, k1 = C.shape
    scale = np.sqrt(area_ratio(evecs1, evecs2))
    for _ in range(int(n_iter)):
        p2p = pointmap_from_fmap(C, evecs1, evecs2)
        C_new = scale * _orthogonalize(fmap_from_pointmap(p2p, evecs1, evecs2, M2, k1, k2))
        delta = np.linalg.norm(C_new - C) / (scale * np.sqrt(min(k1, k2)))
        C = C_new
        if delta < tol:
            break
    return C, pointmap_from_fmap(C, evecs1, evecs2)


def _schedule(k_start: tuple[int, int], k_final: tuple[int, int], step: tuple[int, int]):
    """Sizes (k1, k2) visited by ZoomOut after the start, ending exactly at k_final."""
    (a1, a2), (f1, f2), (s1, s2) = k_start, k_final, step
    if s1 < 1 or s2 < 1:
        raise InvalidArgumentError(f"step must be >= 1, got {step}")
    if f1 < a1 or f2 < a2:
        raise InvalidArgumentError(f"k_final {k_final} is smaller than the starting size {k_start}")
    out = []
    while (a1, a2) != (f1, f2):
        a1, a2 = min(f1, a1 + s1), min(f2, a2 + s2)
        out.append((a1, a2))
    return out


def _check_sizes(k_final, evecs1, evecs2):
    f1, f2 = k_final
    if f1 > evecs1.shape[1] or f2 > evecs2.shape[1]:
        raise InvalidArgumentError(
            f"k_final {k_final} needs {f1} source / {f2} target eigenvectors, "
            f"{evecs1.shape[1]} / {evecs2.shape[1]} given"
        )


def zoomout(C12, evecs1, evecs2, M2, k_final, step=1):
    """ZoomOut (Melzi et al. 2019): grow the functional map by alternating point maps and projections.

    From ``C12`` (k2, k1), repeat: ``p2p_21 = NN(C12)`` in the current
    embedding, then ``C12 = Phi2[:, :k2']^T M2 Phi1[p2p_21, :k1']`` one
    ``step`` larger, until ``k_final``; the point map of the final ``C12``
    is returned with it.

    Parameters
    ----------
    C12 : (k2, k1) array
        Initial map (typically 20-30 on a side).
    evecs1 : (n1, >=k1_final) array
    evecs2 : (n2, >=k2_final) array
    M2 : (n2, n2) sparse or (n2,) array
        Target mass matrix (vertex areas).
    k_final : int or (k1, k2)
    step : int or (int, int)
        Growth per iteration (1 in the paper; larger is faster and a little
        less accurate). 20 -> 100 on a 5k-vertex pair, single-threaded:
        3.2 s with step 1, 1.5 s with step 2 (the nearest-neighbour search
        dominates: :func:`ilc.spectral.convert.pointmap_from_fmap`).

    Returns
    -------
    C12 : (k2_final, k1_final) float64
    p2p_21 : (n2,) int64
    """
    C = np.asarray(C12, dtype=np.float64)
    k2, k1 = C.shape
    kf = _pair(k_final, "k_final")
    _check_sizes(kf, evecs1, evecs2)
    for n1, n2 in _schedule((k1, k2), kf, _pair(step, "step")):
        p2p = pointmap_from_fmap(C, evecs1, evecs2)
        C = fmap_from_pointmap(p2p, evecs1, evecs2, M2, n1, n2)
    return C, pointmap_from_fmap(C, evecs1, evecs2)


def farthest_point_sampling(points, n_samples: int, seed: int = 0) -> np.ndarray:
    """Euclidean farthest-point sample of the rows of ``points``.

    Parameters
    ----------
    points : (n, d) array
        Vertex positions (or any embedding).
    n_samples : int
    seed : int
        Picks the first point.

    Returns
    -------
    (min(n_samples, n),) int64, distinct indices
    """
    X = np.asarray(points, dtype=np.float64)
    n = len(X)
    s = min(int(n_samples), n)
    if s < 1:
        raise InvalidArgumentError(f"n_samples must be >= 1, got {n_samples}")
    out = np.empty(s, dtype=np.int64)
    # squared distances summed coordinate by coordinate into preallocated buffers: no (n, d)
    # temporary per step, 2.5x faster (3000 of 5000 vertices: 0.26 -> 0.09 s), and the same
    # samples as the row-wise einsum it replaced (compared on shapes of both collections)
    cols = np.ascontiguousarray(X.T)
    d = np.full(n, np.inf)
    diff = np.empty(n)
    dist = np.empty(n)
    first = np.random.default_rng(seed).integers(n)
    for i in range(s):
        out[i] = first if i == 0 else int(np.argmax(d))
        x = X[out[i]]
        np.subtract(cols[0], x[0], out=dist)
        np.multiply(dist, dist, out=dist)
        for c in range(1, X.shape[1]):
            np.subtract(cols[c], x[c], out=diff)
            np.multiply(diff, diff, out=diff)
            dist += diff
        np.minimum(d, dist, out=d)
    return out


def grid_sampling(points, n_samples: int, seed: int = 0) -> np.ndarray:
    """About ``n_samples`` well-spread rows of ``points``: one per occupied cell of a cubic grid.

    The cell size is found by bisection so that the occupied cells number ``n_samples`` within
    2 % (or as close as 24 halvings get); each cell contributes the point nearest its centre,
    so every point lies within one cell diagonal of a sample. A spread close to
    :func:`farthest_point_sampling`'s (on a FAUST_r shape the same mean distance to the nearest
    sample, a largest one 1.5x as long) at a fraction of its cost: ~16 ms against 60-140 ms for
    2000 or 3000 of 5000 vertices, single thread (the farthest-point loop runs one numpy pass
    per sample).

    Parameters
    ----------
    points : (n, 3) array
    n_samples : int
    seed : int
        Shifts the grid (a seeded offset within one cell).

    Returns
    -------
    (m,) int64, sorted distinct indices, ``m`` within ~2 % of ``min(n_samples, n)``
    """
    X = np.asarray(points, dtype=np.float64)
    n = len(X)
    s = min(int(n_samples), n)
    if s < 1:
        raise InvalidArgumentError(f"n_samples must be >= 1, got {n_samples}")
    if s == n:
        return np.arange(n, dtype=np.int64)
    lo_corner = X.min(axis=0)
    extent = float(np.max(X.max(axis=0) - lo_corner)) or 1.0
    offset = np.random.default_rng(seed).random(X.shape[1])

    def cells(h):
        u = (X - lo_corner) / h + offset
        cell = np.floor(u)
        q = cell.astype(np.int64)
        q -= q.min(axis=0)
        return np.ravel_multi_index(q.T, q.max(axis=0) + 1), u - cell

    lo, hi = extent * 1e-4, extent  # cell sizes giving too many / too few samples
    best = None
    for _ in range(24):
        h = np.sqrt(lo * hi)
        key, frac = cells(h)
        count = len(np.unique(key))
        if best is None or abs(count - s) < abs(best[2] - s):
            best = (key, frac, count)
        if abs(count - s) <= 0.02 * s:
            break
        lo, hi = (h, hi) if count > s else (lo, h)
    key, frac, _ = best
    d = np.einsum("ij,ij->i", frac - 0.5, frac - 0.5)  # squared distance to the cell's centre / h^2
    order = np.lexsort((d, key))  # by cell, nearest to the centre first
    sorted_keys = key[order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = sorted_keys[1:] != sorted_keys[:-1]
    return np.sort(order[first])


def fast_zoomout(
    C12,
    evecs1,
    evecs2,
    M2,
    k_final,
    step=1,
    n_samples: int = 1000,
    seed: int = 0,
    samples=None,
    vertices2=None,
    source_samples=None,
    final_method: str = "auto",
):
    """Sampled ZoomOut (Melzi et al. 2019, Sec. 4.3): the iterations only see a sample of the target.

    Each iteration matches only the sampled target vertices (to all source
    vertices, or to ``source_samples``) and fits the larger map by least
    squares on those rows; the full point map is computed once, at the end.
    Cost per iteration ~ ``n_samples / n2`` of :func:`zoomout`'s. Measured on
    FAUST_r (5k vertices, 20 -> 100, step 1, single-threaded): 1.0 s with 1000
    farthest-point samples (0.65 s with 500) against 3.2 s for
    :func:`zoomout`, with errors within a few percent of it when the initial
    map is right. The sample matters: on 9 FAUST_r pairs (500 samples,
    step 2) the mean error x100 was 1.83 with a Euclidean farthest-point
    sample, 4.56 with a uniform random one (full ZoomOut: 1.69). Pass
    ``vertices2`` or ``samples``; the random draw is only a fallback.

    Parameters
    ----------
    C12, evecs1, evecs2, M2, k_final, step
        As in :func:`zoomout` (``M2`` is not needed by the sampled fits and is
        accepted for symmetry).
    n_samples : int
        Target vertices used when ``samples`` is not given.
    seed : int
        Seeds the sample (start of the farthest-point sampling, or the random draw).
    samples : (s,) int array, optional
        Target vertices to use (e.g. a geodesic farthest-point sample).
    vertices2 : (n2, 3) array, optional
        Target vertex positions: draw a Euclidean farthest-point sample of
        ``n_samples`` (recommended). Without ``samples`` or ``vertices2`` the
        sample is a seeded uniform draw (worse, see above).
    source_samples : (s1,) int array, optional
        Restrict the source side of the search too (faster, coarser maps).
    final_method : str
        The nearest-neighbour search of the final map on all vertices
        (:func:`ilc.spectral.convert.nearest_neighbors`; "cells" for large meshes).

    Returns
    -------
    C12 : (k2_final, k1_final) float64
    p2p_21 : (n2,) int64, on all target vertices
    """
    del M2  # the sampled fits are least squares; kept for the zoomout signature
    C = np.asarray(C12, dtype=np.float64)
    k2, k1 = C.shape
    kf = _pair(k_final, "k_final")
    _check_sizes(kf, evecs1, evecs2)
    n2 = evecs2.shape[0]
    if samples is None and vertices2 is not None:
        samples = farthest_point_sampling(vertices2, n_samples, seed)
    elif samples is None:
        samples = np.random.default_rng(seed).choice(n2, size=min(int(n_samples), n2), replace=False)
    sub2 = _sample_rows(samples, n2, kf[1], "samples")
    e2 = np.ascontiguousarray(evecs2[sub2, : kf[1]])
    rows1 = slice(None) if source_samples is None else np.asarray(source_samples, dtype=np.int64)
    e1 = np.ascontiguousarray(evecs1[rows1, : kf[0]])
    for m1, m2 in _schedule((k1, k2), kf, _pair(step, "step")):
        p2p = pointmap_from_fmap(C, e1, e2)  # (s,) indices into e1 rows
        C = fmap_from_pointmap(p2p, e1, e2, None, m1, m2)
    return C, pointmap_from_fmap(C, evecs1, evecs2, final_method)


def _sample_rows(samples, n: int, k: int, name: str):
    """Sorted distinct vertex indices of a sample (None passes through), checked: in range and
    at least ``k`` of them, the functions a least-squares fit on those rows determines."""
    if samples is None:
        return None
    rows = np.unique(np.asarray(samples, dtype=np.int64))
    if rows.size and (rows.min() < 0 or rows.max() >= n):
        raise InvalidArgumentError(f"{name} must be vertex indices in [0, {n})")
    if len(rows) < k:
        raise InvalidArgumentError(f"{len(rows)} {name} cannot fit a map with {k} functions")
    return rows


def bijective_zoomout(C12, evecs1, evecs2, M1, M2, k_final, step=1, C21=None, samples1=None, samples2=None):
    """ZoomOut of both directions at once, each point map pulled towards the inverse of the other.

    The maps ``p2p_21`` (shape 2 -> 1) and ``p2p_12`` are nearest neighbours in one joint
    embedding of unit-area bases (``Phi_i`` scaled by ``sqrt(area_i)``)::

        G1 = [Phi1 C12^T, Phi1]      (n1, k2 + k1)
        G2 = [Phi2, Phi2 C21^T]      (n2, k2 + k1)

    ``p2p_21[y] = argmin_x |G2[y] - G1[x]|^2``: the first block is ZoomOut's own term, the
    second asks ``x`` to be where ``p2p_12`` would send ``y`` back, i.e. that
    ``p2p_12(p2p_21(y)) = y`` (the bijectivity term of discrete functional-map optimisation,
    Ren et al. 2021, written here as one stacked search); ``p2p_12`` is the same search the
    other way. Then both maps grow by ``step`` (``C12 = Phi2^T M2 Phi1[p2p_21]``,
    ``C21 = Phi1^T M1 Phi2[p2p_12]``), as in :func:`zoomout`. The aim: a map that folds two
    regions onto one cannot be inverted, so the reverse term pulls it apart. As the pipeline's
    polish it gained ~1 % on TOSCA_r samples (``ilc.pipeline.PipelineConfig``, ``polish``).

    Parameters
    ----------
    C12 : (k2, k1) array
        Initial map (functions on 1 -> functions on 2; ``Phi2 C12 ~ Phi1[p2p_21]``).
    evecs1 : (n1, >=k1_final) array
    evecs2 : (n2, >=k2_final) array
    M1, M2 : sparse mass matrices or (n,) vertex areas
        The bases' mass matrices (the areas scale them to unit area; the projections use them
        when the iterations see every vertex).
    k_final : int or (k1, k2)
    step : int or (int, int)
    C21 : (k1, k2) array, optional
        Initial map of the other direction; default the adjoint ``C12^T / r``,
        ``r = area2 / area1`` (exact for a scaled isometry).
    samples1, samples2 : int arrays, optional
        Vertices whose images the iterations compute (the other shape's every vertex is a
        candidate); the maps are then fitted by least squares on those rows, as in
        :func:`fast_zoomout`. The final maps cover every vertex.

    Returns
    -------
    C12 : (k2_final, k1_final) float64
    C21 : (k1_final, k2_final) float64
    p2p_21 : (n2,) int64
    p2p_12 : (n1,) int64
    """
    C = np.asarray(C12, dtype=np.float64)
    k2, k1 = C.shape
    kf = _pair(k_final, "k_final")
    _check_sizes(kf, evecs1, evecs2)
    n1, n2 = evecs1.shape[0], evecs2.shape[0]
    m1, m2 = _mass(M1, n1), _mass(M2, n2)
    s1, s2 = np.sqrt(m1.sum()), np.sqrt(m2.sum())
    # unit-area bases: C~12 = (s1 / s2) C12, C~21 = (s2 / s1) C21; for an isometry C~21 = C~12^T
    Ct12 = (s1 / s2) * C
    if C21 is None:
        Ct21 = Ct12.T.copy()
    else:
        Ct21 = (s2 / s1) * np.asarray(C21, dtype=np.float64)
        if Ct21.shape != (k1, k2):
            raise InvalidArgumentError(f"C21 must be ({k1}, {k2}) to match C12, got {Ct21.shape}")
    rows1 = _sample_rows(samples1, n1, kf[0], "samples1")
    rows2 = _sample_rows(samples2, n2, kf[1], "samples2")
    phi1 = s1 * np.asarray(evecs1[:, : kf[0]], dtype=np.float64)
    phi2 = s2 * np.asarray(evecs2[:, : kf[1]], dtype=np.float64)
    m1, m2 = m1 / m1.sum(), m2 / m2.sum()

    def embeddings(A12, A21):
        b2, b1 = A12.shape
        g1 = np.hstack([phi1[:, :b1] @ A12.T, phi1[:, :b1]])
        g2 = np.hstack([phi2[:, :b2], phi2[:, :b2] @ A21.T])
        return g1, g2

    def fit(p2p, phi_from, phi_to, rows, mass, a, b):
        # C (b, a): functions on the "from" shape of p2p's values -> the "to" shape
        if rows is None:
            return fmap_from_pointmap(p2p, phi_from, phi_to, mass, a, b)
        return fmap_from_pointmap(p2p, phi_from, phi_to[rows], None, a, b)

    for a1, a2 in _schedule((k1, k2), kf, _pair(step, "step")):
        g1, g2 = embeddings(Ct12, Ct21)
        q2 = g2 if rows2 is None else g2[rows2]
        q1 = g1 if rows1 is None else g1[rows1]
        p21 = nearest_neighbors(g1, q2)
        p12 = nearest_neighbors(g2, q1)
        Ct12 = fit(p21, phi1, phi2, rows2, m2, a1, a2)
        Ct21 = fit(p12, phi2, phi1, rows1, m1, a2, a1)
    g1, g2 = embeddings(Ct12, Ct21)
    p2p_21 = nearest_neighbors(g1, g2)
    p2p_12 = nearest_neighbors(g2, g1)
    return (s2 / s1) * Ct12, (s1 / s2) * Ct21, p2p_21, p2p_12


def _mass(M, n: int) -> np.ndarray:
    """Vertex areas (n,) of a mass matrix or an array (:func:`ilc.spectral.fmap._mass_diag`), positive."""
    m = _mass_diag(M, n)
    if not np.all(m > 0):
        raise InvalidArgumentError("mass must hold positive vertex areas")
    return m


def hkm_pointmap(
    evals1, evecs1, evals2, evecs2, pairs, times, normalize: str = "source", relative: bool = False
) -> np.ndarray:
    """Point map from heat kernel maps at matched landmarks (paper Eq. 8).

    ``p2p_21[y] = argmin_x || Phi_p(x) - Phi_q(y) ||`` where ``Phi_p(x)``
    stacks ``k_t(p_j, x)`` over the landmark pairs ``(p_j, q_j)`` and the times.

    Parameters
    ----------
    evals1, evecs1 : (K1,), (n1, K1) arrays
        Source eigenbasis (all columns given are used).
    evals2, evecs2 : (K2,), (n2, K2) arrays
    pairs : (p, 2) int array
        Column 0 a source vertex, column 1 its target vertex.
    times : (t,) array, or a pair of arrays (times1, times2)
        Diffusion times (length^2). One array is used on both shapes; give
        per-shape times, or ``relative=True``, when the shapes differ in size.
        On FAUST_r, 10 relative times ``np.geomspace(0.003, 0.3, 10)`` with 5
        correct landmark pairs gave a mean error (x100) of ~6.
    normalize : {"source", "trace", "none"}
        ``source``: divide each map by its value at the landmark,
        ``k_t(p, x) / k_t(p, p)`` (dimensionless, 1 at the landmark, robust
        to scale and resolution); ``trace``: divide by the heat trace;
        ``none``: raw kernels as in Eq. 8.
    relative : bool
        ``times`` are multiples of ``1 / lambda_1`` of each shape
        (:func:`ilc.spectral.descriptors.relative_times`).

    Returns
    -------
    p2p_21 : (n2,) int64
        Swap the shapes (and the columns of ``pairs``) for the forward map.
    """
    pr = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if len(pr) == 0:
        raise InvalidArgumentError("pairs is empty")
    if isinstance(times, (tuple, list)) and len(times) == 2 and np.ndim(times[0]) == 1:
        t1, t2 = times
    else:
        t1 = t2 = times
    if relative:
        t1, t2 = relative_times(evals1, t1), relative_times(evals2, t2)
    if normalize not in ("source", "trace", "none"):
        raise InvalidArgumentError(f"normalize must be source, trace or none, got {normalize!r}")
    scaled = normalize == "trace"
    h1 = heat_kernel_maps(evals1, evecs1, pr[:, 0], t1, scaled=scaled)
    h2 = heat_kernel_maps(evals2, evecs2, pr[:, 1], t2, scaled=scaled)
    if h1.shape[1] != h2.shape[1]:
        raise InvalidArgumentError("times1 and times2 must have the same length")
    if normalize == "source":
        nt = h1.shape[1] // len(pr)
        src1 = np.repeat(pr[:, 0], nt)
        src2 = np.repeat(pr[:, 1], nt)
        h1 = h1 / h1[src1, np.arange(h1.shape[1])][None, :]
        h2 = h2 / h2[src2, np.arange(h2.shape[1])][None, :]
    return nearest_neighbors(h1, h2)
