"""Geodesic distances, log maps and exp maps: thin, typed wrappers over potpourri3d.

Distances come from the heat method (Crane et al. 2013), log maps from the
vector heat method (Sharp et al. 2019), exp maps from potpourri3d's geodesic
tracer (straightest geodesics across faces). Every solver is built once per
shape and cached on it.
"""

from __future__ import annotations

import contextlib
import os
import sys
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


@contextlib.contextmanager
def _native_stderr_silenced():
    """Send file descriptor 2 to /dev/null for the duration (messages printed by C++ code,
    which writes to the descriptor whatever ``sys.stderr`` is)."""
    fd = 2
    try:
        sys.stderr.flush()
        saved = os.dup(fd)
    except (AttributeError, OSError, ValueError):  # no descriptor 2: nothing to silence
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
            try:
                yield
            finally:
                os.dup2(saved, fd)
    finally:
        os.close(saved)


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
    while True:
        # the first call factorises the solver; where that fails, the C++ side prints a line
        # to stderr before raising, which would break --quiet and --json runs
        first = not shape.__dict__.get("_vh_factorised")
        try:
            with _native_stderr_silenced() if first else contextlib.nullcontext():
                out = np.asarray(shape.vector_heat_solver.compute_log_map(v, "VectorHeat"))
            shape.__dict__["_vh_factorised"] = True
            return out
        except ValueError as exc:
            if "factorization" not in str(exc) or not _next_vector_heat_solver(shape):
                raise


def _next_vector_heat_solver(shape: Shape) -> bool:
    """Replace a vector heat solver whose connection Laplacian failed to factorise; False if none is left.

    The intrinsic-Delaunay connection Laplacian fails to factorise on a few meshes (TOSCA_r
    victoria7). First fallback: the same solver on the vertices moved at random by 1e-6 of the
    median edge length, which factorises there and keeps the log maps as accurate as on the
    other shapes (median |length - heat-method distance| / sqrt(area) 0.005-0.03 from four base
    vertices). Last: the plain cotan connection Laplacian, which also factorises but whose log
    maps drift far from the base point there (0.04-0.35).
    """
    import potpourri3d as pp3d

    step = shape.__dict__.get("_vh_fallback")
    if step is None:
        edges = shape.vertices[shape.faces[:, [1, 2, 0]]] - shape.vertices[shape.faces]
        scale = 1e-6 * float(np.median(np.linalg.norm(edges, axis=2)))
        moved = shape.vertices + scale * np.random.default_rng(0).standard_normal(shape.vertices.shape)
        solver, step = pp3d.MeshVectorHeatSolver(moved, shape.faces), "moved"
    elif step == "moved":
        solver = pp3d.MeshVectorHeatSolver(shape.vertices, shape.faces, use_intrinsic_delaunay=False)
        step = "plain"
    else:
        return False
    shape.__dict__.update(vector_heat_solver=solver, _vh_fallback=step)
    shape.__dict__.pop("tangent_frames", None)
    return True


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
