"""Smoothing of a dense point map on the target surface (the last step of :func:`ilc.correspond`).

A map from spectral nearest neighbours is right in the large but jitters at the scale of a few
vertices: neighbouring source vertices land on target vertices a little too far apart or too
close, because the embedding of ~100 eigenfunctions cannot separate neighbouring vertices
exactly. :func:`smooth_point_map` takes Jacobi steps on the map's Dirichlet energy: each source
vertex's image moves to the target vertex nearest to the cotangent-weighted mean of its source
neighbours' images, looked for among the current image and its target neighbours only, so an
image moves by at most one edge per step and cannot jump across a gap (between two fingers, or
two legs) to a part that merely lies close in space. All images move at once, so some end up
swinging between two vertices; the iteration stops when the number of moves stalls (after
~6-10 steps on the benchmark shapes) or after ``iterations`` steps.

Measured: docs/measurements.md, "Smoothing the final map" (turbo's full lists with
``benchmarks/correspondence.py``, the accurate pipeline's maps with ``benchmarks/map_smoothing.py``).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .errors import InvalidArgumentError
from .shape import Shape

__all__ = ["smooth_point_map", "STALL_SHARE"]

#: :func:`smooth_point_map` stops after a step that moves more than this share of the images the
#: step before moved (measured on turbo's TOSCA_r cat0 -> cat1 map, images moved per step: 1615,
#: 1225, 988, ... 675, 669, 667, 664, 664, ...: the last ~660 swing between two vertices each step,
#: and the error swings with them, 1.971 / 1.982 x100)
STALL_SHARE = 0.95


def smooth_point_map(source: Shape, target: Shape, point_map, iterations: int = 20) -> np.ndarray:
    """The map ``point_map`` after up to ``iterations`` smoothing steps on ``target``.

    Each step: ``x_i = sum_j w_ij y[T(j)]`` over the source neighbours ``j`` of vertex ``i``
    (``w_ij``: the source's intrinsic-Delaunay cotangent weights, ``Shape.laplacian``, normalised
    per row), then ``T(i)`` becomes whichever of ``T(i)`` and its target neighbours lies nearest
    to ``x_i`` (Euclidean). Stops early where no image moves or where a step moves more than
    ``STALL_SHARE`` of the images the step before moved.

    Parameters
    ----------
    source, target : Shape
    point_map : (n_source,) int
        Target vertex of each source vertex.
    iterations : int
        At most this many steps; 0 returns the map unchanged.

    Returns
    -------
    (n_source,) int64
    """
    q = np.asarray(point_map)
    if not np.issubdtype(q.dtype, np.integer) or q.shape != (source.n_vertices,) \
            or (len(q) and (q.min() < 0 or q.max() >= target.n_vertices)):
        raise InvalidArgumentError(f"point_map must hold {source.n_vertices} integer target vertex indices "
                                   f"in [0, {target.n_vertices})")
    if not isinstance(iterations, (int, np.integer)) or iterations < 0:
        raise InvalidArgumentError(f"iterations must be a whole number >= 0, got {iterations!r}")
    q = q.astype(np.int64, copy=True)
    if iterations == 0:
        return q
    weights = source.memo("smoothing_weights", None, lambda: _neighbour_weights(source))
    ring = target.memo("closed_one_ring", None, lambda: _closed_one_ring(target))
    y = target.vertices
    last = None
    for _ in range(iterations):
        stepped = _step(weights, ring, y, q)
        moved = int(np.count_nonzero(stepped != q))
        q = stepped
        # all images moving together can swing a few back and forth for ever (a Jacobi
        # iteration): stop once a step moves hardly fewer images than the one before
        if moved == 0 or (last is not None and moved > STALL_SHARE * last):
            break
        last = moved
    return q


def _neighbour_weights(shape: Shape) -> sp.csr_matrix:
    """Row-normalised non-negative off-diagonal weights of the shape's Laplacian (its cotangent
    weights; the intrinsic Delaunay Laplacian has no negative ones, others are clipped). A vertex
    without neighbours keeps its own image (weight 1 on itself)."""
    L = sp.csr_matrix(shape.laplacian[0])
    W = -(L - sp.diags(L.diagonal()))
    W.data = np.maximum(W.data, 0.0)
    W.eliminate_zeros()
    total = np.asarray(W.sum(axis=1)).ravel()
    lonely = total <= 0
    W = W + sp.diags(lonely.astype(float))
    total[lonely] = 1.0
    return sp.csr_matrix(sp.diags(1.0 / total) @ W)


def _closed_one_ring(shape: Shape) -> sp.csr_matrix:
    """(n, n) sparse pattern of each vertex and its edge neighbours (CSR, the vertex itself included)."""
    A = sp.csr_matrix(shape.adjacency, dtype=np.int8) + sp.eye(shape.n_vertices, dtype=np.int8, format="csr")
    A.sort_indices()
    return A


def _step(weights: sp.csr_matrix, ring: sp.csr_matrix, y: np.ndarray, q: np.ndarray) -> np.ndarray:
    """One smoothing step (see :func:`smooth_point_map`); ties go to the lowest vertex index."""
    target_mean = weights @ y[q]
    start = ring.indptr[q]
    count = ring.indptr[q + 1] - start
    owner = np.repeat(np.arange(len(q)), count)
    first = np.cumsum(count) - count
    candidates = ring.indices[np.arange(count.sum()) - np.repeat(first - start, count)]
    diff = y[candidates] - target_mean[owner]
    d = np.einsum("ij,ij->i", diff, diff)
    best = np.minimum.reduceat(d, first)
    hit = np.flatnonzero(d <= np.repeat(best, count))
    # hit is sorted and so is owner: the first hit of each owner is where the owner changes
    first_hit = np.r_[True, owner[hit[1:]] != owner[hit[:-1]]]
    return candidates[hit[first_hit]].astype(np.int64)
