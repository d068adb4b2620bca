"""Area-weighted Karcher means (p=2) and geometric medians (p=1) on a mesh.

The log/exp iteration of the paper (Eq. 2, 3, 5; Algorithm 2)::

    v = sum_i w_i log_x(y_i) / sum_i w_i          (p = 2)
    v = sum_i (w_i / d_i) log_x(y_i) / sum_i (w_i / d_i)   (p = 1, Weiszfeld)
    x <- exp_x(tau v)

with the energy ``E(x) = 1/2 sum_i w_i d(x, y_i)^p / sum_i w_i``. The log map
comes from the vector heat method at a vertex, so the iterate is kept at the
vertex nearest to ``exp_x(tau v)``; the last step is reported as a surface
position too. A step that would raise the energy is halved (never accepted),
and the iteration stops when ``|v|`` falls below a third of the local edge
length (the paper's rule) or when the step lands back on the same vertex.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import InvalidArgumentError
from .geodesics import exp_map, geodesic_distance, log_map
from .shape import Shape


@dataclass
class KarcherResult:
    """One run of the log/exp iteration.

    Attributes
    ----------
    vertex : int
        The mean, as a vertex of the shape.
    position : (3,) float64
        The mean as a surface point: ``exp`` of the last update from ``vertex``.
    energy : float
        E at ``vertex`` (units of the shape, squared for p=2).
    iterations : int
        Log maps evaluated.
    converged : bool
        The stopping rule was met (not the iteration cap).
    start : int
        Start vertex.
    path : list of int
        Vertices visited, start first.
    """

    vertex: int
    position: np.ndarray
    energy: float
    iterations: int
    converged: bool
    start: int
    path: list = field(default_factory=list)


def _prepare_sites(shape: Shape, sites, weights):
    if sites is None:
        sites = np.arange(shape.n_vertices)
    else:
        sites = np.asarray(sites, dtype=np.int64).ravel()
        if sites.size == 0:
            raise InvalidArgumentError("sites must not be empty")
        if sites.min() < 0 or sites.max() >= shape.n_vertices:
            raise InvalidArgumentError(f"site indices must be in 0..{shape.n_vertices - 1}")
    if weights is None:
        weights = shape.vertex_areas[sites]
    else:
        weights = np.asarray(weights, dtype=np.float64).ravel()
        if weights.shape != sites.shape:
            raise InvalidArgumentError(
                f"weights must have one value per site ({len(sites)}), got {weights.shape}"
            )
        if not np.all(np.isfinite(weights)) or np.any(weights < 0) or weights.sum() <= 0:
            raise InvalidArgumentError("weights must be finite, non-negative, not all zero")
    return sites, weights / weights.sum()


def _energy_and_step(logs: np.ndarray, w: np.ndarray, p: int) -> tuple[float, np.ndarray]:
    d = np.linalg.norm(logs, axis=1)
    energy = 0.5 * float(np.dot(w, d**p))
    if p == 2:
        v = w @ logs
    else:
        # Weiszfeld weights; a site at the iterate itself exerts no pull
        a = np.where(d > 1e-12, w / np.maximum(d, 1e-12), 0.0)
        v = (a @ logs) / max(a.sum(), 1e-300)
    return energy, v


def karcher_mean(
    shape: Shape,
    sites=None,
    weights=None,
    p: int = 2,
    start: int | None = None,
    seed: int = 0,
    tau: float = 1.0,
    tol: float = 1.0 / 3.0,
    max_iter: int = 50,
) -> KarcherResult:
    """Weighted Karcher mean (p=2) or geometric median (p=1) by the log/exp iteration.

    Parameters
    ----------
    shape : Shape
    sites : (k,) int, optional
        Vertices y_i to average (default: all vertices).
    weights : (k,) float, optional
        rho(y_i); default: vertex dual areas (paper Eq. 5), which makes the
        result insensitive to vertex density.
    p : {1, 2}
        2: Karcher mean; 1: geometric median.
    start : int, optional
        Start vertex; default: drawn with ``seed``.
    seed : int
        Seeds the start vertex when ``start`` is None.
    tau : float
        Initial step size (the paper's tau = 1).
    tol : float
        Stop when ``|v|`` < ``tol`` x the mean edge length at the iterate.
    max_iter : int
        Cap on log-map evaluations.

    Returns
    -------
    KarcherResult
    """
    if p not in (1, 2):
        raise InvalidArgumentError(f"p must be 1 (geometric median) or 2 (Karcher mean), got {p}")
    if not tau > 0:
        raise InvalidArgumentError(f"tau must be positive, got {tau}")
    sites, w = _prepare_sites(shape, sites, weights)
    if start is None:
        start = int(np.random.default_rng(seed).integers(shape.n_vertices))
    x = shape.check_vertex(start, "start")

    logs = log_map(shape, x)[sites]
    energy, v = _energy_and_step(logs, w, p)
    iterations, converged, path = 1, False, [x]
    step = tau
    position = shape.vertices[x].copy()
    while iterations < max_iter:
        if np.linalg.norm(v) < tol * shape.local_edge_length[x]:
            converged = True
            break
        moved = False
        while iterations < max_iter:
            target = exp_map(shape, x, step * v)
            if target.vertex == x:
                break
            new_logs = log_map(shape, target.vertex)[sites]
            iterations += 1
            new_energy, new_v = _energy_and_step(new_logs, w, p)
            if new_energy <= energy:
                x, logs, energy, v = target.vertex, new_logs, new_energy, new_v
                path.append(x)
                moved = True
                step = tau
                break
            step *= 0.5
            if step * np.linalg.norm(v) < tol * shape.local_edge_length[x]:
                break
        if not moved:
            # no vertex in the descent direction lowers E: x is a minimum at mesh resolution
            converged = True
            break
    if np.linalg.norm(v) > 0:
        position = exp_map(shape, x, v * (1.0 if p == 2 else 1.0)).position
    return KarcherResult(
        vertex=x,
        position=np.asarray(position),
        energy=energy,
        iterations=iterations,
        converged=converged,
        start=int(start),
        path=path,
    )


def geometric_median(shape: Shape, sites=None, weights=None, **kwargs) -> KarcherResult:
    """Weighted geometric median (p=1); see :func:`karcher_mean` for the parameters."""
    return karcher_mean(shape, sites, weights, p=1, **kwargs)


def farthest_point_sampling(shape: Shape, k: int, first: int) -> np.ndarray:
    """``k`` vertices spread over the surface by geodesic farthest-point sampling.

    Parameters
    ----------
    first : int
        The first sample; each next one is the vertex farthest from those chosen.

    Returns
    -------
    (k,) int64
    """
    k = min(int(k), shape.n_vertices)
    chosen = [shape.check_vertex(first, "first sample")]
    nearest = geodesic_distance(shape, chosen[0])
    for _ in range(1, k):
        nxt = int(np.argmax(nearest))
        chosen.append(nxt)
        nearest = np.minimum(nearest, geodesic_distance(shape, nxt))
    return np.asarray(chosen, dtype=np.int64)


@dataclass
class KarcherMinima:
    """Distinct minima found by a multi-start run.

    Attributes
    ----------
    vertices : (k,) int64
        One vertex per distinct minimum, lowest energy first.
    positions : (k, 3) float64
    energies : (k,) float64
        E at each minimum, from heat-method distances (robust to a bad log map).
    counts : (k,) int64
        How many starts ended in each minimum.
    distances : (k, n) float64
        Geodesic distance from each minimum to every vertex.
    runs : list of KarcherResult
        Every run, in start order.
    """

    vertices: np.ndarray
    positions: np.ndarray
    energies: np.ndarray
    counts: np.ndarray
    distances: np.ndarray
    runs: list

    def __len__(self) -> int:
        return len(self.vertices)


def karcher_means(
    shape: Shape,
    n_starts: int = 10,
    p: int = 2,
    seed: int = 0,
    starts: str | np.ndarray = "fps",
    sites=None,
    weights=None,
    merge_radius: float = 0.05,
    **kwargs,
) -> KarcherMinima:
    """Run the log/exp iteration from several starts and group the minima found.

    Parameters
    ----------
    n_starts : int
        Number of starts (the paper uses 10).
    starts : {"fps", "random"} or (k,) int
        "fps": geodesic farthest-point samples anchored at an extremity (the
        vertex farthest from vertex 0), so every part of the surface seeds a
        run and the result does not depend on ``seed``; "random": vertices
        drawn with ``seed`` (the paper's recipe); or explicit start vertices.
    merge_radius : float
        Two end points closer than ``merge_radius * sqrt(area)`` (geodesically)
        are the same minimum.
    **kwargs
        Passed on to :func:`karcher_mean` (tau, tol, max_iter).

    Returns
    -------
    KarcherMinima
    """
    rng = np.random.default_rng(seed)
    if isinstance(starts, str):
        if starts == "fps":
            # anchored at the vertex farthest from vertex 0 (an extremity): the starts,
            # and so the minima, do not depend on the seed
            anchor = int(np.argmax(geodesic_distance(shape, 0)))
            start_vertices = farthest_point_sampling(shape, n_starts, anchor)
        elif starts == "random":
            start_vertices = rng.choice(shape.n_vertices, size=min(n_starts, shape.n_vertices), replace=False)
        else:
            raise InvalidArgumentError(f"starts must be 'fps', 'random' or vertex indices, got {starts!r}")
    else:
        start_vertices = np.asarray([shape.check_vertex(s, "start") for s in np.ravel(starts)])
    if len(start_vertices) == 0:
        raise InvalidArgumentError("at least one start is needed")
    runs = [karcher_mean(shape, sites, weights, p=p, start=int(s), **kwargs) for s in start_vertices]

    # Rank the end points by their energy recomputed from heat-method distances: a
    # vector-heat log map can be wrong at a vertex of a badly shaped mesh (we saw
    # |log| off by 0.7 m next to slivers of a decimated mesh), which makes a bad
    # end point look like the best minimum. One heat solve per distinct end point.
    site_idx, w = _prepare_sites(shape, sites, weights)
    fields: dict[int, np.ndarray] = {}
    heat_energy: dict[int, float] = {}
    for r in runs:
        if r.vertex not in fields:
            fields[r.vertex] = geodesic_distance(shape, r.vertex)
            heat_energy[r.vertex] = 0.5 * float(w @ fields[r.vertex][site_idx] ** p)
    order = sorted(range(len(runs)), key=lambda i: (heat_energy[runs[i].vertex], runs[i].vertex))
    radius = merge_radius * shape.sqrt_area
    reps: list[int] = []
    counts: list[int] = []
    for i in order:
        vtx = runs[i].vertex
        for j, rep in enumerate(reps):
            if fields[runs[rep].vertex][vtx] < radius:
                counts[j] += 1
                break
        else:
            reps.append(i)
            counts.append(1)
    rep_dist = [fields[runs[i].vertex] for i in reps]
    return KarcherMinima(
        vertices=np.asarray([runs[i].vertex for i in reps], dtype=np.int64),
        positions=np.asarray([runs[i].position for i in reps]),
        energies=np.asarray([heat_energy[runs[i].vertex] for i in reps]),
        counts=np.asarray(counts, dtype=np.int64),
        distances=np.stack(rep_dist),
        runs=runs,
    )
