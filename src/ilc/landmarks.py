"""Ordered intrinsic landmarks (paper Algorithm 3, Eq. 4), made stable.

1. Karcher means from several farthest-point starts (:func:`ilc.karcher.karcher_means`).
2. Every vertex is scored by its geodesic distance to the set of means:
   ``D[v] = sum_k a_k d(v, m_k)`` with weights ``a_k`` over the distinct minima
   (see ``aggregate``).
3. Candidates are the peaks of ``D`` (persistent maxima), each placed at the
   centre of its top region; a candidate is accepted in descending score when,
   for every landmark already accepted, ``d(v, l) >= D[v]`` (the spacing test
   of Algorithm 3, line 12).

Why not exactly the paper: with random site samples, every distinct minimum
weighted by how often it was hit, and every vertex a candidate, two seeds agree
on all five landmarks for 14.5 % of FAUST shapes (our measurement). All
vertices are sites (no sampling), starts are farthest-point samples (each part
of the surface seeds a run), the minima are weighted by their energy (a
minimum found by one start only, or not at all, changes the score little) and
candidates are peaks of the score, not points halfway up an arm, placed
at the centre of the peak's top rather than at its arg-max vertex.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InvalidArgumentError
from .geodesics import geodesic_distance
from .karcher import KarcherMinima, karcher_means
from .shape import Shape

AGGREGATES = ("softmin", "mean", "lowest")


@dataclass
class Landmarks:
    """Ordered landmarks of one shape.

    Attributes
    ----------
    indices : (n,) int64
        Landmark vertices, in order (0-based, into ``shape.vertices``).
    scores : (n,) float64
        Distance-to-means score of each landmark (units of the shape).
    margins : (n,) float64
        Confidence of set membership: ``(score - s_next) / score`` where
        ``s_next`` is the score of the candidate that would come next (the
        (n+1)-th landmark). Near 0: a near-tie decides whether it is in the set.
    order_margins : (n,) float64
        ``(score_i - score_{i+1}) / score_i``: how safe the rank is (last: the
        membership margin).
    karcher : KarcherMinima
        The distinct minima found (vertices, energies, counts).
    mean_weights : (k,) float64
        Weight of each minimum in the score.
    score : (n_vertices,) float64
        The score field ``D`` on every vertex.
    positions : (n, 3) float64
        Landmark coordinates.
    """

    indices: np.ndarray
    scores: np.ndarray
    margins: np.ndarray
    order_margins: np.ndarray
    karcher: KarcherMinima
    mean_weights: np.ndarray
    score: np.ndarray
    positions: np.ndarray

    def __len__(self) -> int:
        return len(self.indices)


def mean_weights(energies: np.ndarray, aggregate: str = "softmin", temperature: float = 0.02) -> np.ndarray:
    """Weights of distinct Karcher minima in the landmark score.

    Parameters
    ----------
    energies : (k,) float64
    aggregate : {"softmin", "mean", "lowest"}
        "softmin": ``exp(-(E_k - E_min) / (temperature E_min))``, normalised, so
        minima of nearly equal energy share the weight and a clearly worse one
        (a few percent higher) hardly counts; "mean": all distinct minima
        equally (the paper's set); "lowest": only the global minimum.
    """
    e = np.asarray(energies, dtype=np.float64)
    if aggregate == "softmin":
        w = np.exp(-(e - e.min()) / (temperature * max(e.min(), 1e-300)))
    elif aggregate == "mean":
        w = np.ones_like(e)
    elif aggregate == "lowest":
        w = (e == e.min()).astype(np.float64)
    else:
        raise InvalidArgumentError(f"aggregate must be one of {', '.join(AGGREGATES)}, got {aggregate!r}")
    return w / w.sum()


def score_peaks(shape: Shape, score: np.ndarray, depth: float):
    """Peaks of a score field that stand out by at least ``depth``, with their top regions.

    A peak is a maximum of ``score`` whose superlevel component survives
    ``depth`` below it before merging with a higher peak (0-dimensional
    persistence of superlevel sets): small bumps on the flank of a limb tip or
    near-tied maxima on one head are one peak, not several.

    Parameters
    ----------
    score : (n,) float64
    depth : float
        Persistence threshold and region depth, in the units of ``score``.

    Returns
    -------
    peaks : (k,) int64
        Peak vertices, highest first.
    regions : list of (r,) int64
        For each peak, the connected set of vertices around it with
        ``score >= score[peak] - depth``.
    """
    adj = shape.adjacency
    indptr, indices = adj.indptr.tolist(), adj.indices.tolist()
    order = np.argsort(-score, kind="stable").tolist()
    sc = score.tolist()
    # union-find on plain lists: this loop is the hot part, numpy scalars would be 3x slower
    parent = [-1] * shape.n_vertices
    top_of = {}  # root -> highest vertex of its component
    persistence = {}

    def find(x):
        root = x
        while parent[root] != root:
            root = parent[root]
        while parent[x] != root:
            parent[x], x = root, parent[x]
        return root

    for v in order:
        parent[v] = v
        top_of[v] = v
        rv = v
        for u in indices[indptr[v] : indptr[v + 1]]:
            if parent[u] < 0:
                continue
            ru = find(u)
            if ru == rv:
                continue
            bu, bv = top_of[ru], top_of[rv]
            # the component with the lower peak dies here
            hi, lo = (ru, rv) if sc[bu] >= sc[bv] else (rv, ru)
            dying = top_of[lo]
            if dying != v:
                persistence[dying] = sc[dying] - sc[v]
            parent[lo] = hi
            rv = hi
    top = top_of[find(order[0])]
    persistence[top] = np.inf
    peaks = np.asarray([p for p in order if persistence.get(p, -1.0) >= depth], dtype=np.int64)

    regions = []
    for p in peaks:
        level = score[p] - depth
        keep = np.nonzero(score >= level)[0]
        sub = adj[keep][:, keep]
        from scipy.sparse.csgraph import connected_components

        _, lab = connected_components(sub, directed=False)
        local = np.searchsorted(keep, p)
        regions.append(keep[lab == lab[local]])
    return peaks, regions


def region_center(shape: Shape, score: np.ndarray, region: np.ndarray, level: float) -> int:
    """The vertex of ``region`` nearest its centroid, weighted by area x height above ``level``.

    The weights vanish at the region's border, so the centre moves continuously
    when the score changes a little (a different seed, another pose), unlike
    the arg-max vertex, which jumps between near-tied maxima.
    """
    w = shape.vertex_areas[region] * np.maximum(score[region] - level, 0.0)
    if w.sum() <= 0:
        return int(region[np.argmax(score[region])])
    c = (w[:, None] * shape.vertices[region]).sum(axis=0) / w.sum()
    return int(region[np.argmin(np.linalg.norm(shape.vertices[region] - c, axis=1))])


def select_spaced(shape: Shape, candidates: np.ndarray, cand_scores: np.ndarray, n: int):
    """Greedy selection of Algorithm 3: highest score first, spacing test ``d(v, l) >= D[v]``.

    Parameters
    ----------
    candidates : (k,) int
        Candidate vertices, sorted by descending ``cand_scores``.
    cand_scores : (k,) float

    Returns
    -------
    chosen : list of int
        Positions in ``candidates`` of up to ``n`` accepted candidates, in order.
    next_score : float
        Score of the candidate that would be accepted after them (0 if none).
    """
    cand = np.asarray(candidates, dtype=np.int64)
    alive = np.ones(len(cand), dtype=bool)
    chosen: list[int] = []
    next_score = 0.0
    for _ in range(n + 1):
        live = np.nonzero(alive)[0]
        if len(live) == 0:
            break
        i = int(live[0])
        if len(chosen) == n:
            next_score = float(cand_scores[i])
            break
        chosen.append(i)
        d = geodesic_distance(shape, int(cand[i]))
        alive &= d[cand] >= cand_scores
        alive[i] = False
    return chosen, next_score


def ordered_landmarks(
    shape: Shape,
    n: int = 5,
    seed: int = 0,
    n_starts: int = 10,
    p: int = 2,
    starts: str = "fps",
    aggregate: str = "softmin",
    peak_depth: float = 0.03,
    coarse_above: int | None = 30000,
    coarse_vertices: int = 8000,
) -> Landmarks:
    """Ordered intrinsic landmarks: the points farthest from the set of Karcher means.

    Parameters
    ----------
    shape : Shape
    n : int
        Number of landmarks (the paper: 3 to 5). Fewer are returned when the
        spacing test admits fewer.
    seed : int
        Seeds the first farthest-point start. Same seed, same landmarks.
    n_starts : int
        Karcher-mean starts (the paper: 10).
    p : {1, 2}
        2: Karcher means, 1: geometric medians.
    starts : {"fps", "random"}
    aggregate : {"softmin", "mean", "lowest"}
        How the distinct minima enter the score (:func:`mean_weights`).
    peak_depth : float
        Candidates are the peaks of the score that stand out by this much
        (x sqrt(area)); each is placed at the centre of its top region (the
        vertices within ``peak_depth`` of the peak score). 0: every vertex is
        a candidate and stays where it is (the paper).
    coarse_above : int or None
        Shapes with more vertices are decimated to ``coarse_vertices`` first,
        the landmarks found there and lifted back to the nearest original
        vertex (a 250k-vertex mesh in seconds instead of minutes). None: never.
    coarse_vertices : int

    Returns
    -------
    Landmarks
    """
    if int(n) != n or n < 1:
        raise InvalidArgumentError(f"n must be a positive integer, got {n}")
    if n_starts < 1:
        raise InvalidArgumentError(f"n_starts must be positive, got {n_starts}")
    if coarse_above is not None and shape.n_vertices > coarse_above:
        return _landmarks_via_coarse(shape, n, seed, n_starts, p, starts, aggregate, peak_depth, coarse_vertices)

    minima = karcher_means(shape, n_starts=n_starts, p=p, seed=seed, starts=starts)
    weights = mean_weights(minima.energies, aggregate)
    score = weights @ minima.distances
    if peak_depth > 0:
        depth = peak_depth * shape.sqrt_area
        peaks, regions = score_peaks(shape, score, depth)
        cand_scores = score[peaks]
        candidates = np.asarray(
            [region_center(shape, score, r, score[p] - depth) for p, r in zip(peaks, regions)], dtype=np.int64
        )
    else:
        candidates = np.argsort(-score, kind="stable")
        cand_scores = score[candidates]
    chosen, next_score = select_spaced(shape, candidates, cand_scores, int(n))
    idx = candidates[chosen]
    s = cand_scores[chosen]
    margins = (s - next_score) / s
    following = np.append(s[1:], next_score)
    return Landmarks(
        indices=idx,
        scores=s,
        margins=margins,
        order_margins=(s - following) / s,
        karcher=minima,
        mean_weights=weights,
        score=score,
        positions=shape.vertices[idx].copy(),
    )


def _landmarks_via_coarse(shape, n, seed, n_starts, p, starts, aggregate, peak_depth, coarse_vertices):
    from .meshops import decimate

    cv, cf = decimate(shape.vertices, shape.faces, coarse_vertices)
    coarse = Shape(cv, cf, name=f"{shape.name} (decimated)")
    lm = ordered_landmarks(
        coarse, n, seed, n_starts, p, starts, aggregate, peak_depth, coarse_above=None
    )
    lift = shape.nearest_vertex(coarse.vertices)  # coarse vertex -> nearest fine vertex
    k = lm.karcher
    minima = KarcherMinima(
        vertices=lift[k.vertices],
        positions=k.positions,
        energies=k.energies,
        counts=k.counts,
        distances=np.empty((len(k.vertices), 0)),
        runs=k.runs,
    )
    # the score field is carried to every fine vertex from its nearest coarse vertex
    from scipy.spatial import cKDTree

    nearest_coarse = cKDTree(coarse.vertices).query(shape.vertices)[1]
    idx = lift[lm.indices]
    return Landmarks(
        indices=idx,
        scores=lm.scores,
        margins=lm.margins,
        order_margins=lm.order_margins,
        karcher=minima,
        mean_weights=lm.mean_weights,
        score=lm.score[nearest_coarse],
        positions=shape.vertices[idx].copy(),
    )
