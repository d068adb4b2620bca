"""Geodesic distances, log maps and exp maps: thin, typed wrappers over potpourri3d.

Distances come from the heat method (Crane et al. 2013), log maps from the
vector heat method (Sharp et al. 2019), exp maps from potpourri3d's geodesic
tracer (straightest geodesics across faces). Every solver is built once per
shape and cached on it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InvalidArgumentError
from .shape import Shape


def geodesic_distance(shape: Shape, sources) -> np.ndarray:
    """Heat-method geodesic distance from a vertex or a set of vertices.

    Parameters
    ----------
    shape : Shape
    sources : int or sequence of int
        One source vertex, or several (distance to the nearest of them).

    Returns
    -------
    (n,) float64
        Distance of every vertex to the source(s), in the units of the shape.
    """
    if np.ndim(sources) == 0:
        return np.asarray(shape.heat_solver.compute_distance(shape.check_vertex(sources, "source")))
    src = [shape.check_vertex(s, "source") for s in np.asarray(sources).ravel()]
    if not src:
        raise InvalidArgumentError("at least one source vertex is needed")
    if len(src) == 1:
        return np.asarray(shape.heat_solver.compute_distance(src[0]))
    return np.asarray(shape.heat_solver.compute_distance_multisource(src))


def geodesic_distances(shape: Shape, sources) -> np.ndarray:
    """Distances from each of several vertices separately.

    Returns
    -------
    (k, n) float64
        Row i holds the distances from ``sources[i]``.
    """
    return np.stack([geodesic_distance(shape, int(s)) for s in np.asarray(sources).ravel()])


def log_map(shape: Shape, vertex: int) -> np.ndarray:
    """Logarithmic map at a vertex, for every vertex of the shape.

    Parameters
    ----------
    shape : Shape
    vertex : int
        The base point x.

    Returns
    -------
    (n, 2) float64
        ``log_x(y)`` for every vertex y, in the tangent frame of ``vertex``
        (``shape.tangent_frames``); its length approximates the geodesic distance.

    Notes
    -----
    Uses the vector heat method's original strategy ("VectorHeat"). potpourri3d's
    default ("AffineLocal") is more accurate very near x but its lengths drift far
    from the geodesic distance away from x (27-33 % mean relative deviation on a
    FAUST_r shape, against 1-3 % for "VectorHeat"); a Karcher mean needs the whole
    surface, so the latter is used.
    """
    v = shape.check_vertex(vertex)
    try:
        return np.asarray(shape.vector_heat_solver.compute_log_map(v, "VectorHeat"))
    except ValueError as exc:
        # The intrinsic-Delaunay connection Laplacian fails to factorise on a few meshes
        # (TOSCA_r victoria7); the plain one works there. Rebuild once and retry.
        if "factorization" not in str(exc) or shape.__dict__.get("_vh_plain"):
            raise
        import potpourri3d as pp3d

        shape.__dict__["vector_heat_solver"] = pp3d.MeshVectorHeatSolver(
            shape.vertices, shape.faces, use_intrinsic_delaunay=False
        )
        shape.__dict__["_vh_plain"] = True
        shape.__dict__.pop("tangent_frames", None)
        return np.asarray(shape.vector_heat_solver.compute_log_map(v, "VectorHeat"))


def tangent_to_3d(shape: Shape, vertex: int, vectors: np.ndarray) -> np.ndarray:
    """Express 2-D tangent vectors at ``vertex`` in 3-D world coordinates.

    Parameters
    ----------
    vectors : (2,) or (k, 2)

    Returns
    -------
    (3,) or (k, 3)
    """
    bx, by, _ = shape.tangent_frames
    vec = np.asarray(vectors, dtype=np.float64)
    return vec[..., 0, None] * bx[vertex] + vec[..., 1, None] * by[vertex]


@dataclass(frozen=True)
class SurfacePoint:
    """A point on the surface reached by an exp map.

    Attributes
    ----------
    position : (3,) float64
        Where the geodesic ends.
    vertex : int
        The vertex nearest to ``position`` (what vertex-based solvers use next).
    path : (k, 3) float64
        The traced polyline, start to end.
    """

    position: np.ndarray
    vertex: int
    path: np.ndarray


def exp_map(shape: Shape, vertex: int, tangent: np.ndarray) -> SurfacePoint:
    """Exponential map: walk the straightest geodesic from ``vertex`` along ``tangent``.

    Parameters
    ----------
    vertex : int
        Start vertex x.
    tangent : (2,) float64
        Tangent vector in the frame of ``vertex`` (the frame of :func:`log_map`);
        its length is the distance walked.

    Returns
    -------
    SurfacePoint
        ``exp_x(tangent)``, with its nearest vertex. A zero vector returns x.
    """
    v = shape.check_vertex(vertex)
    t = np.asarray(tangent, dtype=np.float64).reshape(2)
    if not np.all(np.isfinite(t)):
        raise InvalidArgumentError("tangent vector must be finite")
    if np.linalg.norm(t) == 0.0:
        p = shape.vertices[v].copy()
        return SurfacePoint(p, v, p[None, :])
    path = np.asarray(shape.geodesic_tracer.trace_geodesic_from_vertex(v, tangent_to_3d(shape, v, t)))
    end = path[-1]
    return SurfacePoint(end, int(shape.nearest_vertex(end)[0]), path)
