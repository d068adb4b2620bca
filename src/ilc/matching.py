"""Landmark matching between two shapes: partial assignments scored by intrinsic cues.

The paper pairs landmark i of A with landmark i of B; that is right for all five
landmarks in 2-5 % of FAUST pairs (our measurement). Here every injective
assignment of 3..``max_pairs`` candidates of A to candidates of B is scored by

- ``o``, orientation: at each matched landmark, the directions (log map angles)
  towards the other matched landmarks must agree up to one rotation. A
  reflection negates the angles and no rotation absorbs it, so a mirrored
  assignment scores badly (pairwise distances cannot tell it apart);
- ``c``, descriptors: heat kernel signatures of the two points (unit-area scale);
- ``g``, geodesic distortion: pairwise distances among the matched landmarks;
- ``s``, landmark score: distance to the Karcher means, relative to sqrt(area).

The matcher proposes; the dense-map verification in :mod:`ilc.pipeline`
disposes (it compares the maps each hypothesis leads to, and "no landmarks").
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from itertools import combinations, permutations

import numpy as np

from .errors import InvalidArgumentError
from .geodesics import geodesic_distance, log_map
from .landmarks import ordered_landmarks
from .shape import Shape

# unit-area HKS times: from a few cm to the scale of a limb on a 1 m^2 body
HKS_TIMES = np.geomspace(2e-3, 2e-1, 8)


@dataclass
class LandmarkCandidates:
    """Candidate landmarks of one shape and the intrinsic quantities matching needs.

    Attributes
    ----------
    indices : (c,) int64
        Candidate vertices, in landmark order.
    scores : (c,) float64
        Distance-to-means score / sqrt(area).
    geodesic : (c, c) float64
        Pairwise geodesic distances / sqrt(area).
    angles : (c, c) float64
        ``angles[i, j]``: direction of candidate j in the log map at candidate i (radians).
    hks : (c, t) float64
        Log heat kernel signature at unit area, ``HKS_TIMES``.
    """

    indices: np.ndarray
    scores: np.ndarray
    geodesic: np.ndarray
    angles: np.ndarray
    hks: np.ndarray


def unit_area_hks(shape: Shape, vertices: np.ndarray, times=HKS_TIMES, k: int = 60) -> np.ndarray:
    """log HKS at some vertices, computed as if the shape had unit area (scale invariant).

    Returns
    -------
    (len(vertices), len(times)) float64
    """
    from .spectral.descriptors import hks

    evals, evecs = shape.eigenbasis(min(k, shape.n_vertices - 2))
    area = shape.area
    # rescaling to unit area multiplies eigenvalues by the area and eigenvectors by sqrt(area)
    h = hks(evals * area, evecs[vertices] * np.sqrt(area), np.asarray(times))
    return np.log(np.maximum(h, 1e-12))


def landmark_candidates(shape: Shape, n: int = 7, seed: int = 0, indices=None) -> LandmarkCandidates:
    """Compute the candidate set of one shape (its first ``n`` ordered landmarks by default).

    Parameters
    ----------
    n : int
        Number of candidates; more than the 5 landmarks, so that a point found on
        one shape but ranked 6th on the other still has a partner.
    indices : (c,) int, optional
        Use these vertices instead of detecting landmarks.
    """
    if indices is None:
        # kept on the shape: a benchmark matches each shape against several others
        def detect():
            lm = ordered_landmarks(shape, n=n, seed=seed)
            return _candidates(shape, lm.indices, lm.scores / shape.sqrt_area)

        return shape.memo("landmark_candidates", (n, seed), detect)
    idx = np.asarray([shape.check_vertex(v, "landmark") for v in np.ravel(indices)], dtype=np.int64)
    return _candidates(shape, idx, np.full(len(idx), np.nan))


def _candidates(shape: Shape, idx: np.ndarray, scores: np.ndarray) -> LandmarkCandidates:
    c = len(idx)
    geo = np.zeros((c, c))
    ang = np.zeros((c, c))
    for i, v in enumerate(idx):
        geo[i] = geodesic_distance(shape, int(v))[idx] / shape.sqrt_area
        lg = log_map(shape, int(v))[idx]
        ang[i] = np.arctan2(lg[:, 1], lg[:, 0])
    geo = 0.5 * (geo + geo.T)
    return LandmarkCandidates(idx, scores, geo, ang, unit_area_hks(shape, idx))


@dataclass
class MatchHypothesis:
    """One assignment of candidates of A to candidates of B.

    Attributes
    ----------
    pairs : (p, 2) int64
        Vertex pairs (vertex of A, vertex of B).
    slots : (p, 2) int64
        The same as positions in the two candidate lists.
    cost : float
        Weighted cue cost (lower is better).
    cues : dict
        The separate cue values (``orientation``, ``descriptor``, ``geodesic``, ``score``).
    """

    pairs: np.ndarray
    slots: np.ndarray
    cost: float
    cues: dict = field(default_factory=dict)

    def mirrored_cost(self) -> float:
        return float(self.cues.get("orientation_mirror", np.nan))


DEFAULT_WEIGHTS = {"orientation": 1.0, "descriptor": 1.5, "geodesic": 2.0, "score": 2.0, "size": 0.05}

#: How many self-assignments :func:`symmetric_pairs` takes its 2-cycles from
#: (``benchmarks/symmetric_pairs.py``: of the 152 / 200 mirror pairs among the TOSCA_r / FAUST_r
#: candidates, 3 found 113 / 196, with 8 / 0 wrong ones; 8 finds 135 / 200, with 10 / 0 wrong).
#: Shapes with every pair found: 43 -> 65 of 76 / 96 -> 100 of 100.
SYMMETRY_ASSIGNMENTS = 8


@lru_cache(maxsize=32)
def _assignments(na: int, nb: int, p: int):
    """All injective assignments of p of A's slots to p of B's slots, shape (h, p, 2), read-only
    (kept: every match of two 7-candidate sets asks for the same ~90k rows)."""
    a = np.asarray(list(combinations(range(na), p)), dtype=np.int64).reshape(-1, p)
    b = np.asarray(list(permutations(range(nb), p)), dtype=np.int64).reshape(-1, p)
    out = np.empty((len(a), len(b), p, 2), dtype=np.int64)
    out[..., 0] = a[:, None, :]
    out[..., 1] = b[None, :, :]
    out = out.reshape(-1, p, 2)
    out.flags.writeable = False
    return out


def _orientation_cost(theta_a: np.ndarray, theta_b: np.ndarray, sign: float = 1.0) -> np.ndarray:
    """Mean circular misfit of directions after the best rotation at each landmark.

    theta_a, theta_b : (h, p, p) angles of landmark j seen from landmark i.
    Returns (h,) in [0, 1]: 0 when, at every landmark, the directions agree up to a rotation.
    """
    p = theta_a.shape[1]
    diff = np.exp(1j * (theta_b - sign * theta_a))
    off = ~np.eye(p, dtype=bool)
    mean_rot = np.abs((diff * off).sum(axis=2)) / (p - 1)
    return 1.0 - mean_rot.mean(axis=1)


def score_assignments(ca: LandmarkCandidates, cb: LandmarkCandidates, slots: np.ndarray, weights=None):
    """Cue costs of many assignments of the same size.

    The orientation cue is :func:`_orientation_cost` (and its mirror), computed from tables
    over candidate pairs rather than per assignment.

    Parameters
    ----------
    slots : (h, p, 2) int
        Candidate positions (A, B) of each pair of each assignment.

    Returns
    -------
    cost : (h,) float64
    cues : dict of (h,) float64
    """
    w = dict(DEFAULT_WEIGHTS, **(weights or {}))
    ia, ib = slots[..., 0], slots[..., 1]
    p = slots.shape[1]
    # every cue from tables over candidate pairs (a, b) -> q = a * nb + b, gathered per assignment:
    # the matcher scores up to ~90k assignments of 5 pairs (7 candidates each), and gathering the
    # angles and distances of both shapes separately, then combining them, was most of its time
    na, nb = len(ca.indices), len(cb.indices)
    q = ia * nb + ib
    za, zb = np.exp(1j * ca.angles), np.exp(1j * cb.angles)
    # rot[(a, b), (a', b')]: the rotation that takes direction a -> a' at a onto b -> b' at b
    rot = (zb[None, :, None, :] * np.conj(za)[:, None, :, None]).reshape(na * nb, na * nb)
    rot_mirror = (zb[None, :, None, :] * za[:, None, :, None]).reshape(na * nb, na * nb)
    np.fill_diagonal(rot, 0.0)  # within an assignment q_i == q_j only where i == j
    np.fill_diagonal(rot_mirror, 0.0)
    # (h, p, p) flat positions (q_i, q_j) in the tables: np.take on them is ~8x faster than
    # indexing with the two index arrays (the same entries, so the same sums)
    pq = q[:, :, None] * np.int64(na * nb) + q[:, None, :]
    o = 1.0 - (np.abs(np.take(rot, pq).sum(axis=2)) / (p - 1)).mean(axis=1)
    o_mirror = 1.0 - (np.abs(np.take(rot_mirror, pq).sum(axis=2)) / (p - 1)).mean(axis=1)
    misfit = np.abs(ca.geodesic[:, None, :, None] - cb.geodesic[None, :, None, :]).reshape(na * nb, na * nb)
    g = np.take(misfit, pq).sum(axis=(1, 2)) / (p * (p - 1))
    hks = (np.linalg.norm(ca.hks[:, None, :] - cb.hks[None, :, :], axis=2) / np.sqrt(ca.hks.shape[1])).ravel()
    c = hks[q].mean(axis=1)
    if np.all(np.isfinite(ca.scores)) and np.all(np.isfinite(cb.scores)):
        s = np.abs(ca.scores[:, None] - cb.scores[None, :]).ravel()[q].mean(axis=1)
    else:
        s = np.zeros(len(slots))
    cost = w["orientation"] * o + w["descriptor"] * c + w["geodesic"] * g + w["score"] * s - w["size"] * p
    return cost, {"orientation": o, "orientation_mirror": o_mirror, "descriptor": c, "geodesic": g, "score": s}


def match_candidates(
    ca: LandmarkCandidates,
    cb: LandmarkCandidates,
    min_pairs: int = 3,
    max_pairs: int = 5,
    top: int = 10,
    weights=None,
) -> list[MatchHypothesis]:
    """Best partial assignments between two candidate sets, lowest cost first.

    Hypotheses that are sub-assignments of a better one are dropped, so the
    list holds alternatives rather than variations of the winner.
    """
    na, nb = len(ca.indices), len(cb.indices)
    if min(na, nb) < min_pairs:
        return []
    found = []  # (cost, size index, row): the cue dicts are only built for the kept hypotheses
    scored = []
    for p in range(min_pairs, min(max_pairs, na, nb) + 1):
        slots = _assignments(na, nb, p)
        cost, cues = score_assignments(ca, cb, slots, weights)
        scored.append((slots, cues))
        found.extend((float(cost[h]), len(scored) - 1, int(h)) for h in np.argsort(cost)[: 50 * top])
    found.sort(key=lambda t: t[0])
    out: list[MatchHypothesis] = []
    kept_sets: list[frozenset] = []
    for cost, size, h in found:
        slots, cues = scored[size]
        sl = np.array(slots[h])
        pair_set = frozenset(zip(sl[:, 0].tolist(), sl[:, 1].tolist()))
        if any(pair_set <= k or k <= pair_set for k in kept_sets):
            continue
        pairs = np.stack([ca.indices[sl[:, 0]], cb.indices[sl[:, 1]]], axis=1)
        out.append(MatchHypothesis(pairs=pairs, slots=sl, cost=cost, cues={k: float(v[h]) for k, v in cues.items()}))
        kept_sets.append(pair_set)
        if len(out) == top:
            break
    return out


@dataclass
class LandmarkMatch:
    """Result of :func:`match_landmarks`.

    Attributes
    ----------
    pairs : (p, 2) int64
        (vertex of A, vertex of B), best hypothesis.
    pair_confidence : (p,) float64
        Per pair, in [0, 1]: how much better the best hypothesis is than the best
        one that does not contain this pair.
    confidence : float
        Overall, in [0, 1]: margin of the best hypothesis over the runner-up.
    hypotheses : list of MatchHypothesis
        Alternatives, best first.
    candidates : (LandmarkCandidates, LandmarkCandidates)
    """

    pairs: np.ndarray
    pair_confidence: np.ndarray
    confidence: float
    hypotheses: list
    candidates: tuple


def _confidence(gap: float, scale: float = 0.05) -> float:
    return float(1.0 - np.exp(-max(gap, 0.0) / scale))


def match_landmarks(
    shape_a: Shape,
    shape_b: Shape,
    n_candidates: int = 7,
    min_pairs: int = 3,
    max_pairs: int = 5,
    seed: int = 0,
    weights=None,
    top: int = 10,
) -> LandmarkMatch:
    """Match landmarks of two shapes (partial assignment of candidate sets).

    Parameters
    ----------
    shape_a, shape_b : Shape
    n_candidates : int
        Candidates detected on each shape (ordered landmarks).
    min_pairs, max_pairs : int
        Sizes of the assignments considered.

    Returns
    -------
    LandmarkMatch
    """
    if min_pairs < 3:
        raise InvalidArgumentError("at least 3 pairs are needed for the orientation cue")
    ca = landmark_candidates(shape_a, n=n_candidates, seed=seed)
    cb = landmark_candidates(shape_b, n=n_candidates, seed=seed)
    hyps = match_candidates(ca, cb, min_pairs, max_pairs, top=top, weights=weights)
    if not hyps:
        return LandmarkMatch(np.zeros((0, 2), np.int64), np.zeros(0), 0.0, [], (ca, cb))
    best = hyps[0]
    runner = hyps[1].cost if len(hyps) > 1 else best.cost + 1.0
    conf = []
    for pair in best.slots:
        without = [h.cost for h in hyps[1:] if not any((s == pair).all() for s in h.slots)]
        conf.append(_confidence((min(without) if without else best.cost + 1.0) - best.cost))
    return LandmarkMatch(best.pairs, np.asarray(conf), _confidence(runner - best.cost), hyps, (ca, cb))


def _self_permutations(cands: LandmarkCandidates, min_pairs: int, max_pairs: int, weights=None):
    """Slot permutations (dict slot -> slot) of the best non-trivial assignments of a candidate
    set to itself, best first: those that move at least two candidates."""
    for h in match_candidates(cands, cands, min_pairs, max_pairs, top=50, weights=weights):
        if (h.slots[:, 0] != h.slots[:, 1]).sum() >= 2:
            yield {int(a): int(b) for a, b in h.slots}


def self_symmetry(cands: LandmarkCandidates, min_pairs: int = 3, max_pairs: int = 5, weights=None) -> dict:
    """The candidate permutation of a shape's own best non-trivial symmetry.

    Matches a candidate set against itself and keeps the best assignment that moves
    at least two candidates (on a body: the hands or the feet swapped; checked against
    the symmetric ground truth in the tests). Its permutation is shared by the
    left/right mirror and by the orientation-preserving "turn" (left/right and
    front/back swapped), the near-isometry that the orientation cue cannot rule out;
    composing an assignment with it proposes the alternative that the verification
    then judges. Not every shape has such a symmetry; the result is only a proposal.

    Returns
    -------
    dict slot -> slot (candidate positions); empty when the shape shows no symmetry.
    """
    return next(_self_permutations(cands, min_pairs, max_pairs, weights), {})


def symmetric_pairs(cands: LandmarkCandidates, n_assignments: int = SYMMETRY_ASSIGNMENTS,
                    weights=None) -> list[tuple[int, int]]:
    """Disjoint pairs of candidate slots that a symmetry of the shape exchanges.

    The 2-cycles (i <-> j) of the best ``n_assignments`` non-trivial assignments of the
    candidate set to itself that have any, best assignment first, keeping only pairs
    disjoint from those already taken. On a body: the two hands, the two feet. The best
    assignment alone often swaps only one of them (the other pair is then a fixed point
    of it), hence the union; on TOSCA_r the second pair often first appears in the 4th to
    8th assignment (:data:`SYMMETRY_ASSIGNMENTS`).

    Returns
    -------
    list of (i, j) slot pairs, i < j
    """
    taken: set[int] = set()
    pairs: list[tuple[int, int]] = []
    found = 0
    for perm in _self_permutations(cands, 2, 5, weights):
        cycles = [(i, j) for i, j in perm.items() if i < j and perm.get(j) == i]
        if not cycles:
            continue
        for i, j in cycles:
            if i not in taken and j not in taken:
                pairs.append((i, j))
                taken.update((i, j))
        found += 1
        if found == n_assignments:
            break
    return pairs


def swap_by_symmetry(hypothesis: MatchHypothesis, cands_b: LandmarkCandidates, permutation: dict) -> np.ndarray | None:
    """Vertex pairs of ``hypothesis`` with B's side moved by B's symmetry ``permutation``.

    Candidates the permutation does not move are kept. Returns None when nothing moves
    or the result would pair one B candidate twice.
    """
    sb = np.array([permutation.get(int(s), int(s)) for s in hypothesis.slots[:, 1]])
    if np.array_equal(sb, hypothesis.slots[:, 1]) or len(set(sb.tolist())) < len(sb):
        return None
    return np.stack([hypothesis.pairs[:, 0], cands_b.indices[sb]], axis=1)
