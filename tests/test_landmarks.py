import numpy as np
import pytest

from ilc.errors import InvalidArgumentError
from ilc.evaluation import landmark_set_repeatability
from ilc.geodesics import geodesic_distance
from ilc.landmarks import mean_weights, ordered_landmarks, score_peaks
from ilc.meshops import subdivide
from ilc.shape import Shape


def test_star_tips_found_in_order(star_shape):
    """A starfish: the five landmarks are its five arm tips, in descending score."""
    s = star_shape
    lm = ordered_landmarks(s, n=5)
    assert len(lm) == 5
    angles = np.degrees(np.arctan2(s.vertices[lm.indices, 1], s.vertices[lm.indices, 0])) % 360
    np.testing.assert_allclose(np.sort(np.round(angles / 72) % 5), [0, 1, 2, 3, 4])
    tip_radius = np.linalg.norm(s.vertices[lm.indices, :2], axis=1)
    assert np.all(tip_radius > 1.8)  # at the ends of the arms, not on the disk
    assert np.all(np.diff(lm.scores) <= 0)
    assert np.all((lm.margins >= 0) & (lm.margins <= 1))


def test_spacing_test_holds(star_shape):
    lm = ordered_landmarks(star_shape, n=5)
    for i, v in enumerate(lm.indices):
        d = geodesic_distance(star_shape, int(v))
        for j in range(i):  # every later landmark is at least its own score away from earlier ones
            assert d[lm.indices[j]] >= lm.scores[i] - 1e-9


def test_same_seed_same_answer_and_random_starts_seeded(star_shape):
    a = ordered_landmarks(star_shape, seed=1, starts="random")
    b = ordered_landmarks(star_shape, seed=1, starts="random")
    np.testing.assert_array_equal(a.indices, b.indices)
    assert [r.start for r in a.karcher.runs] == [r.start for r in b.karcher.runs]
    c = ordered_landmarks(star_shape, seed=2, starts="random")
    assert [r.start for r in a.karcher.runs] != [r.start for r in c.karcher.runs]


def test_mean_weights():
    w = mean_weights(np.array([1.0, 1.001, 1.2]))
    assert np.isclose(w.sum(), 1) and w[0] > w[1] > 0 and w[2] < 1e-3
    np.testing.assert_allclose(mean_weights(np.array([1.0, 2.0]), "mean"), [0.5, 0.5])
    np.testing.assert_allclose(mean_weights(np.array([2.0, 1.0]), "lowest"), [0, 1])
    with pytest.raises(InvalidArgumentError):
        mean_weights(np.array([1.0]), "median")


def test_peaks_merge_small_bumps(sphere_shape):
    z = sphere_shape.vertices[:, 2]
    score = z + 0.001 * np.sin(40 * sphere_shape.vertices[:, 0])  # one peak with ripples
    peaks, regions = score_peaks(sphere_shape, score, depth=0.1)
    assert len(peaks) == 1 and z[peaks[0]] > 0.99
    assert np.all(score[regions[0]] >= score[peaks[0]] - 0.1)


def test_bad_arguments(star_shape):
    with pytest.raises(InvalidArgumentError):
        ordered_landmarks(star_shape, n=0)
    with pytest.raises(InvalidArgumentError):
        ordered_landmarks(star_shape, aggregate="nope")


# ---------------------------------------------------------------- real data
def _rotation(seed):
    q, _ = np.linalg.qr(np.random.default_rng(seed).standard_normal((3, 3)))
    return q * np.sign(np.linalg.det(q))


def test_faust_seed_stable_and_invariant(faust):
    s = faust.shape("tr_reg_010")
    base = ordered_landmarks(s, seed=0)
    assert len(base) == 5
    for seed in (1, 2):
        np.testing.assert_array_equal(ordered_landmarks(s, seed=seed).indices, base.indices)
    moved = Shape(0.37 * s.vertices @ _rotation(0).T - 2.0, s.faces)
    np.testing.assert_array_equal(ordered_landmarks(moved).indices, base.indices)


def test_faust_landmarks_are_limb_tips_repeated_across_poses(faust):
    a, b = "tr_reg_000", "tr_reg_005"  # same person, different poses
    sa, sb = faust.shape(a), faust.shape(b)
    la, lb = ordered_landmarks(sa), ordered_landmarks(sb)
    rep = landmark_set_repeatability(sa, la.indices, sb, lb.indices, faust.correspondence(a), faust.correspondence(b))
    assert rep >= 0.75
    # the first four are far from the means: all beyond 0.3 sqrt(area)
    assert np.all(la.scores[:4] > 0.3 * sa.sqrt_area)


def test_faust_density_insensitive(faust):
    s = faust.shape("tr_reg_020")
    base = ordered_landmarks(s).indices
    x = s.vertices[s.faces].mean(axis=1)[:, 0]
    dense = Shape(*subdivide(s.vertices, s.faces, x > np.median(x)))
    got = ordered_landmarks(dense).indices
    d = geodesic_distance(dense, got)
    assert d[base].max() <= 0.05 * s.sqrt_area


def test_large_mesh_goes_through_coarse_level(faust):
    s = faust.shape("tr_reg_030")
    fine = Shape(*subdivide(s.vertices, s.faces))  # ~20k vertices
    lm_fine = ordered_landmarks(fine, coarse_above=10000, coarse_vertices=5000)
    lm = ordered_landmarks(s)
    d = geodesic_distance(fine, lm_fine.indices)
    assert d[lm.indices[:4]].max() <= 0.05 * s.sqrt_area  # old vertices keep indices in `fine`
    assert lm_fine.score.shape == (fine.n_vertices,)
