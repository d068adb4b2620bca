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


def default_cache_dir():
    """Where derived evaluation data is cached: ``$ILC_CACHE`` or ``~/.cache/ilc``."""
    import os
    from pathlib import Path

    return Path(os.environ.get("ILC_CACHE", Path.home() / ".cache" / "ilc"))


class GroundTruthDistances:
    """Geodesic distances from every ground-truth point of a shape to all its vertices, cached.

    Evaluating a map needs d_B(T(A.vts[k]), B.vts[k]) for 5000 k: one heat solve per
    distinct ground-truth vertex (about 5 s per 5k shape). They are computed once per
    shape and kept on disk as float16 (about 50 MB per shape; 1e-3 relative precision,
    well below the errors measured), so that many maps onto the same shape cost nothing.

    Parameters
    ----------
    shape : Shape
    vts : (k,) int
        The shape's ground-truth points.
    key : str
        Cache file name (e.g. "FAUST_r-tr_reg_001").
    cache_dir : path, optional
    """

    def __init__(self, shape: Shape, vts: np.ndarray, key: str, cache_dir=None):
        from pathlib import Path

        self.shape = shape
        self.vts = np.asarray(vts, dtype=np.int64)
        self.unique, self.row_of = np.unique(self.vts, return_inverse=True)
        cache_dir = Path(cache_dir) if cache_dir is not None else default_cache_dir()
        cache_dir.mkdir(parents=True, exist_ok=True)
        path = cache_dir / f"gtdist-{key}-{shape.n_vertices}-{len(self.unique)}.npy"
        if path.exists():
            self.table = np.load(path, mmap_mode="r")
        else:
            table = np.empty((len(self.unique), shape.n_vertices), dtype=np.float16)
            for i, v in enumerate(self.unique):
                table[i] = geodesic_distance(shape, int(v))
            from .io import atomic_output

            # a unique temporary name (mkstemp): parallel test workers may fill the same cache
            with atomic_output(path, suffix=".npy") as tmp:
                np.save(tmp, table)
            self.table = table

    def errors(self, predicted: np.ndarray) -> np.ndarray:
        """Geodesic distance / sqrt(area) from ``predicted[k]`` to ground-truth point k, shape (k,)."""
        pred = np.asarray(predicted, dtype=np.int64)
        return self.table[self.row_of, pred].astype(np.float64) / self.shape.sqrt_area


def is_flipped(point_map: np.ndarray, vts_a: np.ndarray, sym_vts_b: np.ndarray, gt_b: "GroundTruthDistances") -> bool:
    """Whether a map A -> B is closer to the left-right mirrored ground truth than to the true one.

    Compared on the ground-truth points whose mirrored partner is itself a
    ground-truth point of B (85-96 % of them on FAUST_r / TOSCA_r), where the
    cached distances give both errors.
    """
    pred = np.asarray(point_map)[vts_a]
    pos = np.searchsorted(gt_b.unique, sym_vts_b)
    pos = np.minimum(pos, len(gt_b.unique) - 1)
    ok = gt_b.unique[pos] == sym_vts_b
    if not ok.any():
        return False
    err = gt_b.table[gt_b.row_of[ok], pred[ok]].astype(np.float64).mean()
    err_sym = gt_b.table[pos[ok], pred[ok]].astype(np.float64).mean()
    return bool(err_sym < err)


def map_error(point_map: np.ndarray, vts_a: np.ndarray, gt_b: "GroundTruthDistances") -> float:
    """Mean geodesic error of a map A -> B over the ground-truth points, / sqrt(area of B)."""
    return float(gt_b.errors(np.asarray(point_map)[vts_a]).mean())
