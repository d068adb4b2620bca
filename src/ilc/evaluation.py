"""Ground-truth evaluation: map errors, symmetry flips, landmark correctness.

Conventions follow the benchmark data (``shared/data/README.md``): for a pair
(A, B) the ground truth is ``A.vts[k] <-> B.vts[k]``; errors are geodesic
distances on B divided by sqrt(area of B).
"""

from __future__ import annotations

import numpy as np

from .geodesics import geodesic_distance
from .shape import Shape


def carry_points(shape_a: Shape, vts_a: np.ndarray, vts_b: np.ndarray, vertices_a) -> np.ndarray:
    """Ground-truth images on B of vertices of A.

    A vertex of A that is not a template point is represented by the
    template point geodesically nearest to it on A.

    Returns
    -------
    (k,) int64
        Vertices of B.
    """
    out = []
    for v in np.asarray(vertices_a).ravel():
        d = geodesic_distance(shape_a, int(v))
        out.append(int(vts_b[int(np.argmin(d[vts_a]))]))
    return np.asarray(out, dtype=np.int64)


def landmark_set_repeatability(
    shape_a: Shape,
    landmarks_a,
    shape_b: Shape,
    landmarks_b,
    vts_a: np.ndarray,
    vts_b: np.ndarray,
    first: int = 4,
    tol: float = 0.05,
) -> float:
    """Share of A's first landmarks whose true image lies near some landmark of B.

    Parameters
    ----------
    first : int
        How many of A's landmarks are checked (the issue's measure: 4).
    tol : float
        Radius on B, x sqrt(area of B).

    Returns
    -------
    float in [0, 1]
    """
    la = np.asarray(landmarks_a)[:first]
    images = carry_points(shape_a, vts_a, vts_b, la)
    d_to_set = geodesic_distance(shape_b, np.asarray(landmarks_b))
    return float(np.mean(d_to_set[images] <= tol * shape_b.sqrt_area))


def landmark_pair_correct(
    shape_a: Shape, shape_b: Shape, pairs: np.ndarray, vts_a: np.ndarray, vts_b: np.ndarray, tol: float = 0.05
) -> np.ndarray:
    """Whether each landmark pair (a, b) is right: b within ``tol`` sqrt(area) of a's true image.

    Returns
    -------
    (k,) bool
    """
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if len(pairs) == 0:
        return np.zeros(0, dtype=bool)
    images = carry_points(shape_a, vts_a, vts_b, pairs[:, 0])
    out = []
    for img, b in zip(images, pairs[:, 1]):
        out.append(geodesic_distance(shape_b, int(b))[img] <= tol * shape_b.sqrt_area)
    return np.asarray(out, dtype=bool)


def geodesic_error(
    shape_b: Shape, point_map: np.ndarray, vts_a: np.ndarray, vts_b: np.ndarray, symmetric_vts_b=None
):
    """Per-template-point geodesic error of a map A -> B, / sqrt(area of B).

    Parameters
    ----------
    point_map : (n_A,) int
        Image on B of every vertex of A.
    vts_a, vts_b : (k,) int
        Template points on A and B (ground truth).
    symmetric_vts_b : (k,) int, optional
        If given, the error against the mirrored ground truth is returned too.

    Returns
    -------
    errors : (k,) float64
    errors_sym : (k,) float64, only when ``symmetric_vts_b`` is given
    """
    pred = np.asarray(point_map)[vts_a]
    err = _pairwise_geodesic(shape_b, pred, np.asarray(vts_b)) / shape_b.sqrt_area
    if symmetric_vts_b is None:
        return err
    err_sym = _pairwise_geodesic(shape_b, pred, np.asarray(symmetric_vts_b)) / shape_b.sqrt_area
    return err, err_sym


def _pairwise_geodesic(shape: Shape, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """d(x_i, y_i) on ``shape`` for many pairs, one heat solve per distinct ``y``."""
    out = np.empty(len(x))
    order = np.argsort(y, kind="stable")
    ys = y[order]
    bounds = np.nonzero(np.diff(ys))[0] + 1
    for group in np.split(order, bounds):
        d = geodesic_distance(shape, int(y[group[0]]))
        out[group] = d[x[group]]
    return out
