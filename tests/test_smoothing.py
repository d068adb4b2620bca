import numpy as np
import pytest
import scipy.sparse as sp

from ilc.datasets import example_collection
from ilc.errors import InvalidArgumentError
from ilc.smoothing import smooth_point_map


@pytest.fixture(scope="module")
def body():
    return example_collection().shape("tr_reg_000")


def _jittered(shape, share: float, seed: int = 0) -> np.ndarray:
    """The identity map with ``share`` of the images moved to a random neighbour (vertex-scale noise)."""
    rng = np.random.default_rng(seed)
    A = sp.csr_matrix(shape.adjacency)
    p2p = np.arange(shape.n_vertices)
    for i in np.flatnonzero(rng.random(shape.n_vertices) < share):
        p2p[i] = rng.choice(A.indices[A.indptr[i]:A.indptr[i + 1]])
    return p2p


def test_identity_stays_and_jitter_goes(body):
    """The identity map stays (almost) as it is; vertex-scale jitter on it is removed, and the
    smoothed map is closer to the identity than the jittered one."""
    same = smooth_point_map(body, body, np.arange(body.n_vertices))
    assert np.mean(same == np.arange(body.n_vertices)) > 0.99
    noisy = _jittered(body, 0.3)
    smoothed = smooth_point_map(body, body, noisy)
    off_before = np.linalg.norm(body.vertices[noisy] - body.vertices, axis=1).mean()
    off_after = np.linalg.norm(body.vertices[smoothed] - body.vertices, axis=1).mean()
    assert off_after < 0.5 * off_before
    assert np.mean(smoothed == np.arange(body.n_vertices)) > 0.9 > np.mean(noisy == np.arange(body.n_vertices))


def test_an_image_moves_one_edge_a_step_and_zero_steps_change_nothing(body):
    noisy = _jittered(body, 0.3, seed=1)
    one = smooth_point_map(body, body, noisy, iterations=1)
    A = sp.csr_matrix(body.adjacency)
    moved = np.flatnonzero(one != noisy)
    assert len(moved) > 0
    assert all(A[noisy[i], one[i]] for i in moved)  # each moved image went to a neighbour of its old one
    assert np.array_equal(smooth_point_map(body, body, noisy, iterations=0), noisy)
    assert smooth_point_map(body, body, noisy).dtype == np.int64


def test_bad_maps_are_refused(body):
    n = body.n_vertices
    with pytest.raises(InvalidArgumentError):
        smooth_point_map(body, body, np.arange(n - 1))
    with pytest.raises(InvalidArgumentError):
        smooth_point_map(body, body, np.full(n, n))
    with pytest.raises(InvalidArgumentError):
        smooth_point_map(body, body, np.arange(n), iterations=-1)
    with pytest.raises(InvalidArgumentError):  # indices, not positions: no silent rounding
        smooth_point_map(body, body, np.arange(n) + 0.5)
    with pytest.raises(InvalidArgumentError):
        smooth_point_map(body, body, np.arange(n), iterations=2.5)
