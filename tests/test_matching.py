import numpy as np
import pytest

from ilc.datasets import example_collection
from ilc.evaluation import landmark_pair_correct
from ilc.matching import (
    _orientation_cost,
    landmark_candidates,
    match_candidates,
    match_landmarks,
)
from ilc.shape import Shape


@pytest.fixture(scope="module")
def example():
    col = example_collection()
    return col, col.shape("tr_reg_000"), col.shape("tr_reg_001")


def test_orientation_cue_separates_a_mirror():
    rng = np.random.default_rng(0)
    theta = rng.uniform(-np.pi, np.pi, (1, 4, 4))
    rotated = theta + rng.uniform(-np.pi, np.pi, (1, 4, 1))  # one rotation per landmark
    assert _orientation_cost(theta, rotated)[0] < 1e-9
    assert _orientation_cost(-theta, rotated, sign=-1.0)[0] < 1e-9
    assert _orientation_cost(theta, -rotated)[0] > 0.1  # a reflection is not a rotation


def test_identical_candidates_match_themselves(example):
    _, a, _ = example
    ca = landmark_candidates(a, n=6)
    hyps = match_candidates(ca, ca, 3, 5, top=3)
    best = hyps[0]
    np.testing.assert_array_equal(best.pairs[:, 0], best.pairs[:, 1])
    assert len(best.pairs) == 5
    assert best.cues["orientation"] < 1e-6


def test_mirrored_copy_is_not_matched_to_itself(example):
    """On a mirror image, the identity assignment keeps distances but reverses orientation."""
    _, a, _ = example
    mirror = Shape(a.vertices * [-1, 1, 1], a.faces[:, ::-1])
    ca = landmark_candidates(a, n=6)
    cm = landmark_candidates(mirror, indices=ca.indices)
    slots = np.stack([np.arange(5), np.arange(5)], axis=1)[None]
    from ilc.matching import score_assignments

    _, cues = score_assignments(ca, cm, slots)
    assert cues["geodesic"][0] < 0.01  # distances cannot tell
    assert cues["orientation"][0] > cues["orientation_mirror"][0] + 0.05  # orientation can


def test_score_assignments_tables_equal_the_per_assignment_cues():
    """The cues of :func:`score_assignments`, computed from tables over candidate pairs, are the
    per-assignment formulas: orientation (:func:`_orientation_cost`, and the mirror), mean
    geodesic misfit, HKS and score distances; on random candidate sets of unequal sizes."""
    from ilc.matching import LandmarkCandidates, _assignments, score_assignments

    rng = np.random.default_rng(3)

    def cands(n):
        g = rng.random((n, n))
        return LandmarkCandidates(np.arange(n), rng.random(n), g + g.T, rng.uniform(-np.pi, np.pi, (n, n)),
                                  rng.random((n, 4)))

    ca, cb = cands(6), cands(5)
    for p in (3, 4):
        slots = _assignments(6, 5, p)
        ia, ib = slots[..., 0], slots[..., 1]
        ta, tb = ca.angles[ia[:, :, None], ia[:, None, :]], cb.angles[ib[:, :, None], ib[:, None, :]]
        ga, gb = ca.geodesic[ia[:, :, None], ia[:, None, :]], cb.geodesic[ib[:, :, None], ib[:, None, :]]
        _, cues = score_assignments(ca, cb, slots)
        np.testing.assert_allclose(cues["orientation"], _orientation_cost(ta, tb), atol=1e-12)
        np.testing.assert_allclose(cues["orientation_mirror"], _orientation_cost(ta, tb, sign=-1.0), atol=1e-12)
        # the diagonal of a random "distance" matrix is not 0 here: the i == j terms count too
        np.testing.assert_allclose(cues["geodesic"], np.abs(ga - gb).sum(axis=(1, 2)) / (p * (p - 1)), atol=1e-12)
        hks = np.linalg.norm(ca.hks[ia] - cb.hks[ib], axis=2).mean(axis=1) / 2.0
        np.testing.assert_allclose(cues["descriptor"], hks, atol=1e-12)
        np.testing.assert_allclose(cues["score"], np.abs(ca.scores[ia] - cb.scores[ib]).mean(axis=1), atol=1e-12)


def test_match_landmarks_on_example_pair(example):
    col, a, b = example
    m = match_landmarks(a, b)
    assert m.pairs.shape[1] == 2 and len(m.pairs) >= 3
    assert len(set(m.pairs[:, 0])) == len(m.pairs) and len(set(m.pairs[:, 1])) == len(m.pairs)
    right = landmark_pair_correct(a, b, m.pairs, col.correspondence("tr_reg_000"), col.correspondence("tr_reg_001"), 0.1)
    assert right.mean() >= 0.75
    assert np.all((m.pair_confidence >= 0) & (m.pair_confidence <= 1))
    assert len(m.hypotheses) >= 2 and m.hypotheses[0].cost <= m.hypotheses[1].cost


def test_self_symmetry_swaps_left_and_right(example):
    """The shape's own best non-trivial assignment is its left/right swap (checked with .sym.vts)."""
    from ilc.matching import self_symmetry, swap_by_symmetry

    col, _, b = example
    cb = landmark_candidates(b, n=7)
    perm = self_symmetry(cb)
    moved = [(s, t) for s, t in perm.items() if s != t]
    assert len(moved) >= 2
    pairs = np.array([[cb.indices[s], cb.indices[t]] for s, t in moved])
    vts, sym = col.correspondence("tr_reg_001"), col.correspondence("tr_reg_001", symmetric=True)
    # a moved candidate's partner lies near its mirror image
    assert landmark_pair_correct(b, b, pairs, vts, sym, 0.1).mean() >= 0.75
    identity = match_candidates(cb, cb, 3, 5, top=1)[0]
    swapped = swap_by_symmetry(identity, cb, perm)
    assert swapped is not None and not np.array_equal(swapped, identity.pairs)
    np.testing.assert_array_equal(swapped[:, 0], identity.pairs[:, 0])


def test_symmetric_pairs_are_mirror_partners(example):
    """Both the hands and the feet are found as exchanged pairs (one assignment alone often swaps only one)."""
    from ilc.matching import symmetric_pairs

    col, _, b = example
    cb = landmark_candidates(b, n=7)
    pairs = symmetric_pairs(cb)
    slots = [s for p in pairs for s in p]
    assert len(pairs) >= 2 and len(set(slots)) == len(slots)
    assert all(i < j for i, j in pairs)
    vts, sym = col.correspondence("tr_reg_001"), col.correspondence("tr_reg_001", symmetric=True)
    verts = np.array([[cb.indices[i], cb.indices[j]] for i, j in pairs])
    assert landmark_pair_correct(b, b, verts, vts, sym, 0.1).all()


def test_symmetric_pairs_find_both_limb_pairs_on_tosca(tosca):
    """On michael7 the best three self-assignments all swap the hands only; the feet, the pair the
    repair must exchange on michael7 -> michael9 (legs mapped to their mirror partners), first
    appear further down, hence the default of eight."""
    from ilc.matching import SYMMETRY_ASSIGNMENTS, symmetric_pairs

    shape = tosca.shape("michael7")
    cands = landmark_candidates(shape, n=7)
    vts, sym = tosca.correspondence("michael7"), tosca.correspondence("michael7", symmetric=True)
    pairs = symmetric_pairs(cands)
    assert SYMMETRY_ASSIGNMENTS == 8 and len(pairs) == 2
    verts = np.array([[cands.indices[i], cands.indices[j]] for i, j in pairs])
    # the feet candidates sit 0.08-0.1 sqrt(area) from each other's mirror image
    assert landmark_pair_correct(shape, shape, verts, vts, sym, 0.15).all()
    assert len(symmetric_pairs(cands, n_assignments=3)) == 1


def test_assignment_table_holds_every_injective_assignment_once():
    from itertools import combinations, permutations
    from math import comb, perm

    from ilc.matching import _assignments

    for na, nb, p in ((4, 5, 3), (7, 7, 5), (3, 3, 3)):
        table = _assignments(na, nb, p)
        assert table.shape == (comb(na, p) * perm(nb, p), p, 2)
        rows = {tuple(map(tuple, t)) for t in table.tolist()}
        assert len(rows) == len(table)
        expected = {tuple(zip(a, b)) for a in combinations(range(na), p) for b in permutations(range(nb), p)}
        assert rows == expected
        assert not table.flags.writeable  # kept and shared between calls
