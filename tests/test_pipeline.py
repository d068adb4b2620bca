from dataclasses import replace

import numpy as np
import pytest

from ilc.datasets import example_collection
from ilc.errors import InvalidArgumentError, InvalidShapeError
from ilc.evaluation import GroundTruthDistances, landmark_pair_correct, map_error
from ilc.pipeline import PipelineConfig, correspond


#: the decimated copies (``coarse_vertices``, an option; the default runs at full resolution)
COARSE = {"coarse_vertices": 1500}


# The pipeline without its reverse check (the forward run, where the verification energy, repair,
# coverage, product gate and "none" challenger act): the tests of those features run it, which saves
# the reverse run's ~10 s each; the reverse check has tests of its own, and the veto test keeps the
# default to check that the reverse check does not undo the veto's fixes.
ONE_WAY = PipelineConfig(reverse_check=False)
# the landmark weight before the default became 5: the failures some tests show were measured at it
WEIGHT_10 = {"landmark_weight": 10.0}


@pytest.fixture(scope="module")
def example():
    col = example_collection()
    return col, col.shape("tr_reg_000"), col.shape("tr_reg_001")


@pytest.fixture(scope="module")
def auto(example):
    _, a, b = example
    return correspond(a, b)


@pytest.fixture(scope="module")
def checked(example):
    """The default with the reverse check on every pair (this pair's forward map scores below
    ``reverse_below``, so the default leaves the check out)."""

    _, a, b = example
    return correspond(a, b, config=PipelineConfig(reverse_below=None))


@pytest.fixture(scope="module")
def forward(example):
    """The default without the reverse check (the forward run alone)."""

    _, a, b = example
    return correspond(a, b, config=PipelineConfig(reverse_check=False))


def _map_error(col, point_map, cache_dir):
    b = col.shape("tr_reg_001")
    gt = GroundTruthDistances(b, col.correspondence("tr_reg_001"), "example-tr_reg_001", cache_dir)
    return 100 * map_error(point_map, col.correspondence("tr_reg_000"), gt)


def test_auto_map_is_accurate_and_complete(example, auto, tmp_path_factory):
    col, a, b = example
    assert auto.point_map.shape == (a.n_vertices,)
    assert auto.point_map.min() >= 0 and auto.point_map.max() < b.n_vertices
    err = _map_error(col, auto.point_map, tmp_path_factory.mktemp("gt"))
    assert err < 3.0  # x100 sqrt(area); measured 1.31 on this pair (1.38 without the polish)
    assert set(auto.timings) >= {"spectra", "landmarks", "init", "verification", "refine"}
    # a map as good as this one (energy below reverse_below) is returned without the reverse run
    assert auto.energy["energy"] < PipelineConfig().reverse_below
    assert auto.reverse["skipped"] and not auto.reverse["kept"] and "reverse" not in auto.timings
    if auto.direction == "forward":  # a reverse map names the reverse run's hypothesis
        assert auto.hypothesis in {h["name"] for h in auto.hypotheses}
    assert 0 <= auto.energy["flipped"] < 0.3


def test_coarse_option_chooses_on_decimated_copies_and_refines_on_the_full_meshes(example, auto, tmp_path_factory):
    """With ``coarse_vertices`` steps 1-8 run on copies of ~1500 vertices; the map, its
    functional map and the landmark pairs are on the full meshes: the fine ZoomOut reaches far
    more target vertices than the ~1500 a map carried over from the copies could, and the map is
    as accurate as the full-resolution default's here. User-given pairs move to the copies."""
    col, a, b = example
    assert auto.resolution is None and "fine" not in auto.timings  # the default: full resolution
    corr = correspond(a, b, config=PipelineConfig(**COARSE))
    ns, nt = corr.resolution
    assert 1000 < ns < 2250 and 1000 < nt < 2250
    assert {"decimate", "fine"} <= set(corr.timings)
    assert corr.fmap.shape == (150, 150) and corr.point_map.shape == (a.n_vertices,)
    assert len(np.unique(corr.point_map)) > 3000
    assert corr.landmark_pairs.max() < min(a.n_vertices, b.n_vertices)
    np.testing.assert_array_equal(corr.landmark_pairs[:, 1], corr.point_map[corr.landmark_pairs[:, 0]])
    d = tmp_path_factory.mktemp("gtc")
    assert _map_error(col, corr.point_map, d) < _map_error(col, auto.point_map, d) + 0.2
    # the fine ZoomOut's bases are the two-grid ones, kept apart from the exact (cached) basis,
    # and span what ARPACK's do
    two_grid = a.__dict__["_memo"]["two_grid_eigenbasis"][(150, ns, 2, False, False)]
    _, exact = a.eigenbasis(150)
    mass = a.laplacian[1].diagonal()
    assert two_grid.shape == exact.shape and not np.allclose(np.abs(two_grid), np.abs(exact), atol=1e-6)
    overlap = np.linalg.svd(exact[:, :100].T @ (mass[:, None] * two_grid[:, :100]), compute_uv=False)
    assert np.sort(overlap)[5] > 0.99
    given = correspond(a, b, landmarks=corr.landmark_pairs, config=PipelineConfig(**COARSE))
    assert given.hypothesis == "given" and given.resolution == corr.resolution
    assert _map_error(col, given.point_map, d) < 3.0


def test_turbo_chooses_on_small_copies_and_stays_accurate(example, auto, tmp_path_factory):
    """``TURBO``: copies of ~700 vertices with the full meshes' eigenpairs, the reverse check only
    where the forward map scores high, no repair round, one subspace step for the full meshes'
    bases, grid samples for the fine ZoomOut; the map is on the full meshes and close to the default's on this pair (measured 1.24 against
    1.31 before the final smoothing, 1.27 unsmoothed and 1.23 smoothed since the second fit; 1.26 with the copies' own eigenpairs)."""
    from ilc.pipeline import TURBO, decimated_copy, reverse_skipped

    col, a, b = example
    corr = correspond(a, b, config=PipelineConfig(**TURBO))
    ns, nt = corr.resolution
    assert 500 < ns < 1000 and 500 < nt < 1000
    # the reverse check only above turbo's thresholds (reverse_below, reverse_below_product)
    assert "repair" not in corr.timings and corr.reverse is not None
    assert corr.reverse["skipped"] == ("reverse" not in corr.timings)
    assert corr.reverse["skipped"] == reverse_skipped(corr, PipelineConfig(**TURBO))
    assert {"decimate", "fine"} <= set(corr.timings) and corr.fmap.shape == (130, 130)  # k_polish
    assert corr.point_map.shape == (a.n_vertices,) and len(np.unique(corr.point_map)) > 3000
    # the fine bases: one step from the copies' eigenvectors (nested: k_final for the choice,
    # k_polish for the last ZoomOut), kept under their own key, and the copies the choice was
    # made on carry the first (copy_spectrum="fine")
    # (their start block, the plain copy's eigenvectors, solved in float32 and not kept on it)
    assert (100, 130, ns, 1, False) in a.__dict__["_memo"]["nested_two_grid_eigenbases"]
    assert decimated_copy(a, PipelineConfig(**TURBO)).__dict__.get("_eigenbasis") is None
    carried = list(a.__dict__["_memo"]["coarse_copy_fine_spectrum"].values())
    assert len(carried) == 1 and carried[0].eigenbasis_given and carried[0].n_vertices == ns
    d = tmp_path_factory.mktemp("gtt")
    assert _map_error(col, corr.point_map, d) < _map_error(col, auto.point_map, d) + 0.5
    assert len(corr.landmark_pairs) >= 3
    # the user's pairs go to the carrying copies (along the surface) and are reported as given
    given = correspond(a, b, landmarks=corr.landmark_pairs, config=PipelineConfig(**TURBO))
    assert given.hypothesis == "given" and given.resolution == corr.resolution
    assert _map_error(col, given.point_map, d) < 3.0
    assert np.array_equal(given.landmark_pairs[:, 0], corr.landmark_pairs[: len(given.landmark_pairs), 0])


def test_final_map_is_smoothed_after_every_choice(example, tmp_path_factory):
    """``smooth_iterations``: the returned map is the unsmoothed pipeline's map smoothed
    (:func:`ilc.smoothing.smooth_point_map`), every choice and the energy the same, the landmark
    pairs' images read off the smoothed map, and the error lower (turbo, the shipped pair:
    measured 1.27 -> 1.23); a negative count is refused."""
    from ilc.pipeline import TURBO, smoothed_map
    from ilc.smoothing import smooth_point_map

    col, a, b = example
    raw = correspond(a, b, config=PipelineConfig(**TURBO, smooth_iterations=0))
    corr = correspond(a, b, config=PipelineConfig(**TURBO))
    assert np.array_equal(corr.point_map, smooth_point_map(a, b, raw.point_map, 20))
    assert np.array_equal(corr.point_map, smoothed_map(a, b, raw.point_map, PipelineConfig(**TURBO)))
    assert not np.array_equal(corr.point_map, raw.point_map)
    assert corr.hypothesis == raw.hypothesis and corr.energy == raw.energy and np.array_equal(corr.fmap, raw.fmap)
    assert np.array_equal(corr.landmark_pairs[:, 0], raw.landmark_pairs[:, 0])
    assert np.array_equal(corr.landmark_pairs[:, 1], corr.point_map[corr.landmark_pairs[:, 0]])
    assert "smooth" in corr.timings
    d = tmp_path_factory.mktemp("gts")
    assert _map_error(col, corr.point_map, d) < _map_error(col, raw.point_map, d)
    with pytest.raises(InvalidArgumentError):
        correspond(a, b, config=PipelineConfig(**TURBO, smooth_iterations=-1))


def test_close_calls_are_computed_again_with_the_escalation_settings(example, monkeypatch):
    """``escalate``: where the first run's choice is a close call, the returned map is the second
    setting's own map (here turbo without the smoothing, so the two differ), marked ``escalated``,
    with the first run's timings and the second run's seconds under "escalate"; where it is not,
    the first run's map is returned untouched. Bad settings are refused before any work."""
    import ilc.pipeline as pipeline
    from ilc.pipeline import TURBO

    _, a, b = example
    first = correspond(a, b, config=PipelineConfig(**TURBO))
    second = correspond(a, b, config=PipelineConfig(**TURBO, smooth_iterations=0))
    settings = PipelineConfig(**TURBO, escalate={**TURBO, "smooth_iterations": 0})
    monkeypatch.setattr(pipeline, "_escalates", lambda corr: False)
    kept = correspond(a, b, config=settings)
    assert not kept.escalated and np.array_equal(kept.point_map, first.point_map) and "escalate" not in kept.timings
    monkeypatch.setattr(pipeline, "_escalates", lambda corr: True)
    again = correspond(a, b, config=settings)
    assert again.escalated and np.array_equal(again.point_map, second.point_map)
    assert not np.array_equal(again.point_map, first.point_map)
    assert again.timings["escalate"] > 0 and "smooth" in again.timings  # the first run's stages kept
    for bad in ({"no_such_setting": 1}, {"smooth_iterations": -1}, [("k_final", 50)]):
        with pytest.raises(InvalidArgumentError, match="escalate|smooth_iterations"):
            correspond(a, b, config=PipelineConfig(**TURBO, escalate=bad))


def test_sign_starts_find_the_flipped_eigenfunctions_and_join_the_hypotheses(example, tmp_path_factory):
    """``sign_inits``: on a shape against itself with the signs of some of its first eigenfunctions
    flipped, the kept diagonal start is the one that flips them back (the identity map); on the
    example pair the start joins the hypotheses as "signs-0" and the map stays accurate."""
    from ilc.pipeline import TURBO, _energy_terms, _sign_starts, _spectrum
    from ilc.verify import DistortionProbe

    col, a, b = example
    cfg = PipelineConfig(**TURBO, sign_inits=4, sign_keep=2)
    ss = _spectrum(a, cfg)
    flips = np.ones(ss.evecs.shape[1])
    flips[[2, 4]] = -1.0
    st = replace(ss, evecs=ss.evecs * flips)
    starts = _sign_starts(a, a, st, ss, DistortionProbe.build(a, cfg.probe_samples), _energy_terms(ss, st, cfg), 0, cfg)
    assert len(starts) == 2 and starts[0].shape == (5, 5)
    assert np.array_equal(np.diag(starts[0]), flips[:5])
    corr = correspond(a, b, config=cfg)
    assert "signs-0" in [h["name"] for h in corr.hypotheses] and "signs-1" in [h["name"] for h in corr.hypotheses]
    assert _map_error(col, corr.point_map, tmp_path_factory.mktemp("gt")) < 2.5
    for bad in (-1, 9, 2.5):
        with pytest.raises(InvalidArgumentError, match="sign_inits"):
            correspond(a, b, config=PipelineConfig(**TURBO, sign_inits=bad))
    for bad in ((15,), (15, 0), "15, 300", (15.0, 300)):
        with pytest.raises(InvalidArgumentError, match="sign_screen"):
            correspond(a, b, config=PipelineConfig(**TURBO, sign_inits=3, sign_screen=bad))


def _hairpin(step: float = 0.02, width: float = 0.2, radius: float = 0.05):
    """A strip folded back on itself: a bottom plate (z = 0, x from 0 to 1), a half-turn of
    ``radius`` at x = 1, a top plate (z = 2 radius) back to x = 0. Returns (vertices, faces, u):
    ``u`` is each vertex's arc length along the strip (the top plate has u > 1 + pi radius)."""
    length = 2.0 + np.pi * radius
    us = np.linspace(0.0, length, int(round(length / step)) + 1)
    ws = np.linspace(0.0, width, int(round(width / step)) + 1)
    theta = np.clip((us - 1.0) / radius, 0.0, np.pi)
    x = np.where(us <= 1.0, us, np.where(theta < np.pi, 1.0 + radius * np.sin(theta), 1.0 - (us - 1.0 - np.pi * radius)))
    z = radius * (1.0 - np.cos(theta))
    U, W = np.meshgrid(np.arange(len(us)), np.arange(len(ws)), indexing="ij")
    v = np.c_[x[U.ravel()], ws[W.ravel()], z[U.ravel()]]
    idx = np.arange(len(v)).reshape(len(us), len(ws))
    p, q, r, t = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return v, np.concatenate([np.c_[p, q, r], np.c_[p, r, t]]), us[U.ravel()]


def test_surface_snap_keeps_a_vertex_on_its_own_part():
    """Given vertices move to a decimated copy along the full mesh's surface: where the copy has
    no vertex near a point of the top plate of a folded strip, the nearest copy vertex in 3D is on
    the bottom plate just below (0.1 away in 3D, ~2 along the surface); the surface snap keeps
    the top plate."""
    from ilc.multires import _snap, surface_snap
    from ilc.shape import Shape

    v, f, u = _hairpin()
    full = Shape(v, f, name="hairpin")
    radius = 0.05
    top_far = (u > 1.0 + np.pi * radius) & (v[:, 0] < 0.5)  # the part of the top plate the copy lacks
    keep = np.flatnonzero(~top_far)
    renumber = np.full(len(v), -1)
    renumber[keep] = np.arange(len(keep))
    faces = renumber[f[np.all(~top_far[f], axis=1)]]
    copy = Shape(v[keep], faces, name="hairpin copy")
    query = np.flatnonzero(top_far & (v[:, 0] < 0.1) & (np.abs(v[:, 1] - 0.1) < 1e-9))
    assert len(query) >= 2
    nearest = keep[_snap(copy, full, query, False)]
    along = keep[surface_snap(copy, full, query)]
    assert np.all(v[nearest, 2] < 1e-9)  # the 3D nearest: the bottom plate
    assert np.all(v[along, 2] > radius)  # along the surface: the top plate, where the copy resumes
    assert np.all(np.abs(v[along, 0] - 0.5) < 0.05)
    assert np.array_equal(surface_snap(full, full, query), query)  # a copy that is the mesh itself


def test_given_pairs_on_thin_parts_reach_the_copies_along_the_surface(tosca, tmp_path_factory):
    """TOSCA_r victoria1 -> victoria25 given 5 right pairs (the source's first 5 landmarks and their
    ground-truth images): a fingertip's nearest vertex on the ~700-vertex copy in 3D lies on the
    other side of the hand, and turbo's map was 13.7 x100 that way (``given_snap="nearest"``,
    before); 2.1 along the surface (``benchmarks/given_landmarks.py --collection TOSCA_r --pairs
    victoria1:victoria25``)."""
    import ilc
    from ilc.evaluation import carry_points
    from ilc.pipeline import TURBO

    a, b = tosca.shape("victoria1"), tosca.shape("victoria25")
    va, vb = tosca.correspondence("victoria1"), tosca.correspondence("victoria25")
    landmarks = ilc.ordered_landmarks(a, n=5).indices
    pairs = np.c_[landmarks, carry_points(a, va, vb, landmarks)]
    gt = GroundTruthDistances(b, vb, "test-victoria25", tmp_path_factory.mktemp("gt_given"))
    corr = correspond(a, b, landmarks=pairs, config=PipelineConfig(**TURBO))
    assert 100 * map_error(corr.point_map, va, gt) < 3.0
    assert np.array_equal(corr.landmark_pairs[:, 0], pairs[:, 0])
    with pytest.raises(InvalidArgumentError, match="given_snap"):
        correspond(a, b, landmarks=pairs, config=PipelineConfig(**TURBO, given_snap="closest"))


def test_reoriented_fit_mends_the_chosen_map_and_keeps_the_choice(tosca, tmp_path_factory):
    """TOSCA_r horse15 -> horse17 with turbo: the chosen landmark set's map fitted again with the
    landmarks' heat kernel maps in the orientation term (``reorient_landmarks``) scores lower and
    is kept; the hypothesis stays the same (measured 5.27 -> 2.41 x100, full lists
    ``benchmarks/results/*.turbo_reorient_product.jsonl``). A product-form pair: with
    ``reorient_forms=["sum"]`` the second fit is not made."""
    from ilc.pipeline import TURBO

    a, b = tosca.shape("horse15"), tosca.shape("horse17")
    gt = GroundTruthDistances(b, tosca.correspondence("horse17"), "test-horse17", tmp_path_factory.mktemp("gt_ro"))
    error = lambda corr: 100 * map_error(corr.point_map, tosca.correspondence("horse15"), gt)  # noqa: E731
    cfg = PipelineConfig(**TURBO)
    assert cfg.reorient_landmarks > 0
    plain = correspond(a, b, config=replace(cfg, reorient_landmarks=0.0))
    corr = correspond(a, b, config=cfg)
    assert "reoriented" in corr.repairs and "reoriented" not in plain.repairs
    assert corr.hypothesis == plain.hypothesis and corr.energy_form == "product"
    assert error(plain) > 4.0 and error(corr) < 3.5
    assert corr.score < plain.score
    sum_only = correspond(a, b, config=replace(cfg, reorient_forms=("sum",)))
    assert np.array_equal(sum_only.point_map, plain.point_map)
    with pytest.raises(InvalidArgumentError, match="reorient_keep"):
        correspond(a, b, config=replace(cfg, reorient_keep="sometimes"))
    with pytest.raises(InvalidArgumentError, match="reorient_forms"):
        correspond(a, b, config=replace(cfg, reorient_forms="product"))


def test_coarse_copy_is_kept_and_skipped_where_it_cannot_help(example, sphere_shape, monkeypatch):
    import ilc.meshops
    from ilc.pipeline import coarse_copy
    from ilc.shape import Shape

    _, a, _ = example
    cfg = PipelineConfig(**COARSE)
    c = coarse_copy(a, cfg)
    assert c is not a and c is coarse_copy(a, cfg) and abs(c.n_vertices - 1500) < 100
    assert c.n_vertices - len(c.edges) + len(c.faces) == 2  # closed and manifold, no holes
    assert coarse_copy(a) is a  # the default: no copies
    assert sphere_shape.n_vertices < 1500 * 1.5 and coarse_copy(sphere_shape, cfg) is sphere_shape

    def broken(*args, **kw):
        raise RuntimeError("decimator failed")

    monkeypatch.setattr(ilc.meshops, "decimate", broken)
    fresh = Shape(a.vertices, a.faces, name="fresh")
    assert coarse_copy(fresh, cfg) is fresh  # a failed decimation: the mesh as given


def test_turbo_polish_refines_on_nested_fine_bases_after_the_choice(example, tmp_path_factory):
    """:data:`TURBO`'s ``k_polish``, with copies that carry the full meshes' spectrum: the choice on the copies
    runs at ``k_final`` without a polish of its own (``copy_config``), the copies carry the first
    of two nested fine bases (one float32 solve, ``_nested_fine_eigenbases``) and the fine
    ZoomOut goes on to ``k_polish`` on the second; the map stays accurate."""
    from ilc.multires import copy_config
    from ilc.pipeline import COARSE_FAST, TURBO, coarse_copy

    col, a, b = example
    cfg = PipelineConfig(**TURBO)
    assert (cfg.k_polish, cfg.fine_k0, cfg.fine_step, cfg.fine_search) == (130, 50, 20, "cells")
    assert copy_config(cfg).k_polish is None and copy_config(cfg).k_final == cfg.k_final
    coarse_fast = PipelineConfig(**{**COARSE_FAST, "k_polish": 150})
    assert copy_config(coarse_fast) is coarse_fast  # copies with their own spectrum: as recorded
    corr = correspond(a, b, config=cfg)
    assert corr.fmap.shape == (130, 130) and "polish" not in corr.timings
    ns = corr.resolution[0]
    first, second = a.__dict__["_memo"]["nested_two_grid_eigenbases"][(100, 130, ns, 1, False)]
    assert first.shape == (a.n_vertices, 100) and second.shape == (a.n_vertices, 130)
    carried = coarse_copy(a, cfg)
    assert carried.eigenbasis(100)[1].shape == (ns, 100)
    with pytest.raises(InvalidArgumentError):  # the copy carries k_final eigenpairs only
        carried.eigenbasis(130)
    M = a.laplacian[1].diagonal()
    _, V = a.eigenbasis(160)

    def outside(B):  # per vector: the share of its norm outside the exact first 160
        return 1 - np.sqrt(((V.T @ (M[:, None] * B)) ** 2).sum(axis=0))

    # measured: 0.0019 / 0.0037 on average, at most 1.2e-4 / 0.9e-4 over the first 30
    assert outside(first).mean() < 0.005 and outside(second).mean() < 0.008
    assert outside(second)[:30].max() < 0.002
    d = tmp_path_factory.mktemp("gtp")
    assert _map_error(col, corr.point_map, d) < 1.5
    with pytest.raises(InvalidArgumentError, match="fine_search"):
        correspond(a, b, config=replace(cfg, fine_search="kdtree"))


def test_copy_spectrum_fine_gives_the_copy_the_full_meshes_eigenpairs(example):
    """``copy_spectrum="fine"``: the decimated copy the choice is made on takes the full mesh's
    eigenpairs (its fine ZoomOut's two-grid basis, carried to the copy's vertices) instead of its
    own. Measured on this shape at ~700 vertices: the copy's own eigenvalues are off by 10 %
    (median of the first 100), the carried ones by 0.8 %; the carried vectors span what the full
    mesh's exact ones do (the first 30: smallest overlap 0.999, the copy's own 0.70)."""
    from ilc.pipeline import TURBO, coarse_copy
    from ilc.spectral.basis import interpolation_matrix

    _, a, _ = example
    cfg = PipelineConfig(**{**TURBO, "copy_spectrum": "fine"})
    carried = coarse_copy(a, cfg)
    own = coarse_copy(a, replace(cfg, copy_spectrum="own"))
    assert carried is coarse_copy(a, cfg) and carried is not own
    assert carried.eigenbasis_given and not own.eigenbasis_given
    assert carried.vertices is own.vertices and 500 < carried.n_vertices < 1000
    ev_c, V_c = carried.eigenbasis(100)
    ev_o, V_o = own.eigenbasis(100)
    ev, V = a.eigenbasis(100)
    mass = carried.laplacian[1].diagonal()
    np.testing.assert_allclose(V_c.T @ (mass[:, None] * V_c), np.eye(100), atol=1e-8)
    err_c = np.median(np.abs(ev_c[1:] - ev[1:]) / ev[1:])
    err_o = np.median(np.abs(ev_o[1:] - ev[1:]) / ev[1:])
    assert err_c < 0.02 and err_c < err_o / 4
    X = interpolation_matrix(a.vertices, carried.vertices) @ V[:, :30]
    X = np.linalg.solve(np.linalg.cholesky(X.T @ (mass[:, None] * X)), X.T).T

    def overlap(B):
        return np.linalg.svd(X.T @ (mass[:, None] * B[:, :30]), compute_uv=False).min()

    assert overlap(V_c) > 0.99 > 0.9 > overlap(V_o)
    # a fine basis of another size from the carrying copy starts from the copy's own eigenpairs
    # (the carried ones are too few to start from)
    from ilc.multires import _fine_eigenbasis

    V60 = _fine_eigenbasis(a, carried, 60, cfg)
    M = a.laplacian[1].diagonal()
    assert V60.shape == (a.n_vertices, 60)
    assert np.sort(np.linalg.svd(V[:, :40].T @ (M[:, None] * V60), compute_uv=False))[3] > 0.99


def test_carried_eigenvectors_stay_smooth_where_parts_touch(tosca):
    """The crouching victoria21 (knees against the chest, hands on the legs): the full mesh's
    eigenvectors carried to its ~700-vertex copy by plain nearest neighbours mix the touching
    parts (Rayleigh quotients on the copy up to ~20x the eigenvalues among the first 30); with
    facing neighbours (``facing_neighbors=True``, an option) they stay near them."""
    from ilc.pipeline import TURBO, coarse_copy

    shape = tosca.shape("victoria21")

    def deviation(facing):
        copy = coarse_copy(shape, PipelineConfig(**{**TURBO, "facing_neighbors": facing}))
        evals, V = copy.eigenbasis(31)
        L, _ = copy.laplacian
        r = np.einsum("ij,ij->j", V, L @ V)[1:] / evals[1:]  # V is mass-orthonormal on the copy
        return np.median(np.abs(r - 1)), np.max(np.abs(r - 1))

    plain, facing = deviation(False), deviation(True)
    assert plain[0] > 0.25 and plain[1] > 5
    assert facing[0] < 0.15 and facing[1] < 3


def test_returned_landmark_pairs_are_right(example, auto):
    col, a, b = example
    ok = landmark_pair_correct(a, b, auto.landmark_pairs, col.correspondence("tr_reg_000"),
                               col.correspondence("tr_reg_001"), 0.1)
    assert len(ok) >= 4 and ok.mean() >= 0.8


def test_rank_order_landmarks_are_worse_than_auto(example, auto, tmp_path_factory):
    col, a, b = example
    rank = correspond(a, b, landmarks="rank")
    d = tmp_path_factory.mktemp("gt2")
    assert _map_error(col, rank.point_map, d) > _map_error(col, auto.point_map, d)


def test_polish_refines_the_chosen_map_only(example, forward, tmp_path_factory):
    """The default continues the chosen map's ZoomOut to k_polish eigenfunctions: the same
    hypothesis as without the polish, a larger functional map, and a map at least as good
    (measured on this pair: 1.38 -> 1.31). The forward run, without the reverse check."""

    col, a, b = example
    auto = forward
    plain = correspond(a, b, config=PipelineConfig(reverse_check=False, k_polish=None))
    assert auto.fmap.shape == (150, 150) and plain.fmap.shape == (100, 100)
    assert auto.hypothesis == plain.hypothesis and auto.repairs == plain.repairs
    assert "polish" in auto.timings and "polish" not in plain.timings
    d = tmp_path_factory.mktemp("gtp")
    assert _map_error(col, auto.point_map, d) <= _map_error(col, plain.point_map, d) + 0.02
    assert not np.array_equal(auto.point_map, plain.point_map)


def test_bijective_polish_refines_the_chosen_map_only(example, forward, tmp_path_factory):
    """polish="bijective" polishes the same chosen map (same hypothesis and repairs) to a map of
    the same size and about the same error as the default polish."""
    col, a, b = example
    bij = correspond(a, b, config=PipelineConfig(reverse_check=False, polish="bijective"))
    assert bij.fmap.shape == forward.fmap.shape == (150, 150)
    assert bij.hypothesis == forward.hypothesis and bij.repairs == forward.repairs
    assert not np.array_equal(bij.point_map, forward.point_map)
    d = tmp_path_factory.mktemp("gtb")
    assert _map_error(col, bij.point_map, d) <= _map_error(col, forward.point_map, d) + 0.1


@pytest.mark.parametrize("remesh", ["decimated", "half-fine"])
def test_map_across_resolutions(example, remesh, tmp_path_factory):
    """The target at another resolution and connectivity (as in benchmarks/cross_resolution.py):
    decimated to half the vertices, or half its faces subdivided (two resolutions in one mesh);
    the map stays about as accurate (measured 1.4-1.8 on such FAUST_r pairs)."""
    from scipy.spatial import cKDTree

    from ilc.meshops import decimate, subdivide
    from ilc.shape import Shape

    col, a, b = example
    vts_b = col.correspondence("tr_reg_001")
    if remesh == "decimated":
        v, f = decimate(b.vertices, b.faces, 2500)
        vts = cKDTree(v).query(b.vertices[vts_b])[1]  # nearest decimated vertex as ground truth
    else:
        x = b.vertices[b.faces].mean(axis=1)[:, 0]
        v, f = subdivide(b.vertices, b.faces, x > np.median(x))
        vts = vts_b  # the original vertices come first, in order
    target = Shape(v, f, name=f"tr_reg_001-{remesh}")
    assert abs(target.n_vertices - b.n_vertices) > 2000
    corr = correspond(a, target)
    assert corr.point_map.shape == (a.n_vertices,) and corr.point_map.max() < target.n_vertices
    gt = GroundTruthDistances(target, vts, f"example-{remesh}", tmp_path_factory.mktemp("gtx"))
    assert 100 * map_error(corr.point_map, col.correspondence("tr_reg_000"), gt) < 3.0


@pytest.mark.parametrize("method", ["icp", "fmap", "fast_zoomout", "hkm"])
def test_other_methods_run_and_map_sensibly(example, method, tmp_path_factory):
    col, a, b = example
    vts_a, vts_b = col.correspondence("tr_reg_000"), col.correspondence("tr_reg_001")
    pairs = np.stack([vts_a[[100, 1500, 2500, 3500, 4500]], vts_b[[100, 1500, 2500, 3500, 4500]]], axis=1)
    corr = correspond(a, b, method=method, landmarks=pairs)
    assert corr.hypothesis == "given"
    assert corr.resolution is None
    err = _map_error(col, corr.point_map, tmp_path_factory.mktemp("gt3"))
    assert err < 12.0, (method, err)


def test_bad_arguments(example):
    _, a, b = example
    with pytest.raises(InvalidArgumentError):
        correspond(a, b, method="magic")
    with pytest.raises(InvalidArgumentError):
        correspond(a, b, landmarks="sometimes")
    with pytest.raises(InvalidArgumentError):
        correspond(a, b, landmarks=np.array([[0, b.n_vertices + 5]]))
    with pytest.raises(InvalidArgumentError):
        correspond(a, b, method="hkm", landmarks="none")
    with pytest.raises(InvalidArgumentError):
        correspond(a, b, config=PipelineConfig(polish="magic"))
    with pytest.raises(InvalidArgumentError):
        correspond(a, b, config=PipelineConfig(fine_basis="magic", **COARSE))
    with pytest.raises(InvalidArgumentError):
        correspond(a, b, config=PipelineConfig(fine_steps=0, **COARSE))
    with pytest.raises(InvalidArgumentError):
        correspond(a, b, config=PipelineConfig(refine_sampling="random"))
    with pytest.raises(InvalidArgumentError):
        correspond(a, b, config=PipelineConfig(copy_spectrum="borrowed", **COARSE))
    with pytest.raises(InvalidArgumentError, match="polish_steps"):
        correspond(a, b, config=PipelineConfig(polish_steps=0))
    for tie in ((0.05,), (0.05, 1.0), (-0.1, 0.8), "close"):
        with pytest.raises(InvalidArgumentError, match="turned_round_tiebreak"):
            correspond(a, b, config=PipelineConfig(turned_round_tiebreak=tie))
    for part in ((0.8, 0.5), (0.0, 0.5, 1.2), (0.8, 1.5, 1.2), (0.8, 0.5, -1), "limb"):
        with pytest.raises(InvalidArgumentError, match="veto_partial"):
            correspond(a, b, config=PipelineConfig(veto_partial=part))
    from ilc import Shape

    from .conftest import icosphere

    tiny = Shape(*icosphere(1), name="tiny")  # 42 vertices: fewer than the basis's 100 eigenfunctions
    for pair in ((tiny, b), (a, tiny)):
        with pytest.raises(InvalidShapeError, match="tiny: 42 vertices"):
            correspond(*pair)
    correspond(tiny, tiny, config=PipelineConfig(k_final=30, k_polish=None, k_verify=20))  # fine with a smaller basis


@pytest.mark.parametrize("pair", [("tr_reg_002", "tr_reg_003"), ("tr_reg_042", "tr_reg_048")])
def test_verification_rejects_the_turned_round_map(faust, pair, tmp_path_factory):
    """Pairs where distortion + turned-over triangles alone chose a map with left/right and
    front/back swapped (error ~53, benchmarks/results/FAUST_r.w*.jsonl); the descriptor term
    of the verification energy must reject it."""
    a, b = faust.shape(pair[0]), faust.shape(pair[1])
    corr = correspond(a, b, config=ONE_WAY)
    gt = GroundTruthDistances(b, faust.correspondence(pair[1]), f"test-{pair[1]}", tmp_path_factory.mktemp("gt4"))
    err = 100 * map_error(corr.point_map, faust.correspondence(pair[0]), gt)
    assert err < 5.0, err
    assert np.isfinite(corr.energy["descriptor"])

    old = PipelineConfig(reverse_check=False, descriptor_weight=0.0, curvature_weight=0.0, coverage_weight=0.0, symmetry_swaps=0,
                         recheck=2, recheck_margin=0.25, relocate_swaps=False, repair_rounds=0, **WEIGHT_10)
    turned = correspond(a, b, config=old)
    assert 100 * map_error(turned.point_map, faust.correspondence(pair[0]), gt) > 40  # the failure it fixes


def test_repair_proposals_exchange_symmetric_images(example, auto):
    """Each proposal differs from the plain images of the source candidates at one symmetric pair
    (or at all of them), where the two images are exchanged."""
    from ilc.matching import landmark_candidates, symmetric_pairs
    from ilc.pipeline import _repair_proposals

    _, a, _ = example
    ca = landmark_candidates(a, n=7)
    sym = symmetric_pairs(ca)
    props = dict(_repair_proposals(a, ca, auto.point_map))
    plain = props.pop("relocated")
    np.testing.assert_array_equal(plain[:, 1], auto.point_map[ca.indices])
    assert len(props) == len(sym) + (len(sym) > 1)
    for i, j in sym:
        p = props[f"swap {i}-{j}"]
        np.testing.assert_array_equal(p[:, 0], plain[:, 0])
        assert p[i, 1] == plain[j, 1] and p[j, 1] == plain[i, 1]
        others = np.setdiff1d(np.arange(len(plain)), [i, j])
        np.testing.assert_array_equal(p[others, 1], plain[others, 1])
    if len(sym) > 1:
        moved = props["swap all"][:, 1] != plain[:, 1]
        assert moved.sum() == 2 * len(sym) or len(np.unique(plain[:, 1])) < len(plain)
    assert not _repair_proposals(a, ca, auto.point_map, relocated=False)[0][0] == "relocated"
    one = symmetric_pairs(ca, n_assignments=1)  # PipelineConfig.symmetry_assignments reaches here
    assert len(_repair_proposals(a, ca, auto.point_map, assignments=1)) == 1 + len(one) + (len(one) > 1)


@pytest.mark.parametrize("pair", [("tr_reg_055", "tr_reg_061"), ("tr_reg_057", "tr_reg_065")])
def test_repair_fixes_a_limb_sent_to_its_mirror_partner(faust, pair, tmp_path_factory):
    """Pairs where the refined map sent the hands or feet (or the whole body) to their mirror
    partners (error ~55 / ~30 without the swaps; benchmarks/results/FAUST_r.auto_norepair.jsonl):
    the repair round exchanges the landmark images and keeps the better map. Checked with the
    energy the repair was built with (no curvature term, which now gets these two right
    before any repair; the landmark weight of then, 10: at 5 the no-curvature map of
    tr_reg_057 -> tr_reg_065 needs no repair) against the configuration before it (no repair,
    no recheck guard), and the default checked to stay right."""

    a, b = faust.shape(pair[0]), faust.shape(pair[1])
    gt = GroundTruthDistances(b, faust.correspondence(pair[1]), f"test-{pair[1]}", tmp_path_factory.mktemp("gt5"))
    error = lambda corr: 100 * map_error(corr.point_map, faust.correspondence(pair[0]), gt)  # noqa: E731
    assert error(correspond(a, b, config=ONE_WAY)) < 5.0
    before = dict(reverse_check=False, curvature_weight=0.0, coverage_weight=0.0, **WEIGHT_10)
    corr = correspond(a, b, config=PipelineConfig(**before))
    assert corr.repairs and all(r.startswith("swap") for r in corr.repairs)
    assert error(corr) < 5.0
    plain = correspond(a, b, config=PipelineConfig(**before, repair_rounds=0, relocate_swaps=False, recheck_guard=False))
    assert not plain.repairs
    assert error(plain) > 20  # the failure it fixes


@pytest.mark.parametrize("pair", [("tr_reg_052", "tr_reg_087"), ("tr_reg_032", "tr_reg_096")])
def test_curvature_term_rejects_the_turned_round_map(faust, pair, tmp_path_factory):
    """Pairs where the body turned round (error ~52) beat the right map on distortion, turned
    triangles and WKS (benchmarks/results/FAUST_r.auto_nocurv.jsonl); the smoothed mean curvature
    residual of the verification energy must reject it. Both maps at the landmark weight the
    term was measured with (10); at 5 the map without it is right on tr_reg_052 -> tr_reg_087,
    and tr_reg_032 -> tr_reg_096 is the close call of the test below."""

    a, b = faust.shape(pair[0]), faust.shape(pair[1])
    gt = GroundTruthDistances(b, faust.correspondence(pair[1]), f"test-{pair[1]}", tmp_path_factory.mktemp("gt6"))
    corr = correspond(a, b, config=PipelineConfig(reverse_check=False, **WEIGHT_10))
    assert np.isfinite(corr.energy["curvature"])
    assert 100 * map_error(corr.point_map, faust.correspondence(pair[0]), gt) < 5.0
    without = correspond(a, b, config=PipelineConfig(reverse_check=False, curvature_weight=0.0, coverage_weight=0.0, **WEIGHT_10))
    assert np.isnan(without.energy["curvature"])
    assert 100 * map_error(without.point_map, faust.correspondence(pair[0]), gt) > 40  # the failure it fixes


def test_a_close_call_shows_the_right_map_among_the_alternatives(faust, tmp_path_factory):
    """FAUST_r tr_reg_032 -> tr_reg_096 at the default landmark weight (5), without the curvature
    tie-break: the refined map without landmarks, the body turned round (~52), wins the recheck
    by < 1 % of the score (benchmarks/results/FAUST_r.auto_lw5.w*.jsonl; at 10 the forward map
    was right). The failure is not hidden: the right map is the first alternative, scored within
    2 % and sending most vertices elsewhere, and its map is returned in ``alternative_maps``.
    With the tie-break (the default) the two change places."""

    a, b = faust.shape("tr_reg_032"), faust.shape("tr_reg_096")
    gt = GroundTruthDistances(b, faust.correspondence("tr_reg_096"), "test-tr_reg_096", tmp_path_factory.mktemp("gt6b"))
    error = lambda point_map: 100 * map_error(point_map, faust.correspondence("tr_reg_032"), gt)  # noqa: E731
    corr = correspond(a, b, config=replace(ONE_WAY, turned_round_tiebreak=None))
    assert corr.hypothesis == "none" and error(corr.point_map) > 40
    rival = corr.alternatives[0]
    assert rival["score"] < 1.02 * corr.score and rival["disagreement"] > 0.5
    assert error(corr.alternative_maps[0][1]) < 5.0
    mended = correspond(a, b, config=ONE_WAY)
    assert error(mended.point_map) < 5.0 and mended.repairs == ["curvature tie-break"]
    turned = [i for i, alt in enumerate(mended.alternatives) if alt["name"] == "none"]
    assert turned and error(mended.alternative_maps[turned[0]][1]) > 40


@pytest.mark.parametrize("pair", [("michael13", "michael7"), ("michael10", "michael9")])
def test_product_energy_keeps_the_map_right_in_every_part(tosca, pair, tmp_path_factory):
    """TOSCA_r pairs where the weighted-sum energy kept a map with a limb pair wrong
    (error ~15, benchmarks/results/TOSCA_r.auto_nocov.jsonl): its curvature and WKS residuals were a
    little lower, while the right map stretched distances less; the product energy compares
    the terms in proportion and keeps the right one (TOSCA_r.auto_product.jsonl)."""

    a, b = tosca.shape(pair[0]), tosca.shape(pair[1])
    gt = GroundTruthDistances(b, tosca.correspondence(pair[1]), f"test-{pair[1]}", tmp_path_factory.mktemp("gt8"))
    error = lambda corr: 100 * map_error(corr.point_map, tosca.correspondence(pair[0]), gt)  # noqa: E731
    corr = correspond(a, b, config=PipelineConfig(reverse_check=False, energy_form="product"))
    assert error(corr) < 3.0 and corr.energy_form == "product"
    assert 0 < corr.energy["uncovered"] < 1
    # the failure it fixes: the sum as it was (no coverage term, no product gate)
    assert error(correspond(a, b, config=PipelineConfig(reverse_check=False, coverage_weight=0.0, product_gate=None, distortion_veto=None))) > 10


@pytest.mark.parametrize("collection,pair", [("faust", ("tr_reg_007", "tr_reg_008")),
                                             ("tosca", ("michael13", "michael7"))])
def test_coverage_term_keeps_the_map_right_in_every_part(request, collection, pair, tmp_path_factory):
    """Pairs where the sum without the coverage term kept a map with a part sent to the
    wrong place (error 27.1 / 14.3, benchmarks/results/*.auto_nocov.jsonl); with the
    uncovered share of the target in the sum (weight 1, half of it on the cheap maps) the
    default keeps the right one (*.auto_cov.jsonl: 2.5 / 0.9)."""

    col = request.getfixturevalue(collection)
    a, b = col.shape(pair[0]), col.shape(pair[1])
    gt = GroundTruthDistances(b, col.correspondence(pair[1]), f"test-{pair[1]}", tmp_path_factory.mktemp("gt9"))
    error = lambda corr: 100 * map_error(corr.point_map, col.correspondence(pair[0]), gt)  # noqa: E731
    corr = correspond(a, b, config=ONE_WAY)
    assert error(corr) < 4.0 and corr.energy_form == "sum"
    assert error(correspond(a, b, config=PipelineConfig(reverse_check=False, coverage_weight=0.0, product_gate=None, distortion_veto=None))) > 10


@pytest.mark.parametrize("pair", [("cat2", "cat4"), ("cat1", "cat7")])
def test_product_gate_verifies_dissimilar_shapes_with_the_product(tosca, pair, tmp_path_factory):
    """Cat pairs whose every cheap map leaves a curvature residual above ``product_gate``: the
    sum kept a map wrong in a part (8.2 / 7.5, benchmarks/results/TOSCA_r.auto_cov.jsonl, no gate); the
    gate switches the pair to the product energy, which keeps a better one (3.2 / 4.5). The
    failure is shown at the landmark weight of then (10): at 5 the sum gets cat1 -> cat7 to 4.9."""

    a, b = tosca.shape(pair[0]), tosca.shape(pair[1])
    gt = GroundTruthDistances(b, tosca.correspondence(pair[1]), f"test-{pair[1]}", tmp_path_factory.mktemp("gt10"))
    error = lambda corr: 100 * map_error(corr.point_map, tosca.correspondence(pair[0]), gt)  # noqa: E731
    corr = correspond(a, b, config=ONE_WAY)
    assert corr.energy_form == "product"
    first = [h["curvature"] for h in corr.hypotheses if not h["name"].startswith("relocated")]
    assert min(first) > PipelineConfig().product_gate  # the hypotheses before the re-placed ones
    assert error(corr) < 5.0
    without = correspond(a, b, config=PipelineConfig(reverse_check=False, product_gate=None, **WEIGHT_10))
    assert without.energy_form == "sum" and error(without) > 7.0


@pytest.mark.parametrize("collection,pair,off", [
    ("tosca", ("michael14", "michael2"), {"distortion_veto": None}),
    ("tosca", ("michael10", "michael9"), {"distortion_veto": None}),
    ("faust", ("tr_reg_023", "tr_reg_048"), {"veto_depth": 3}),
    ("tosca", ("michael6", "michael7"), {"veto_flip_tier": None, "veto_partial": None}),
])
def test_distortion_veto_replaces_a_map_with_a_limb_mirrored(request, collection, pair, off, tmp_path_factory):
    """Pairs where the energy kept a refined map with a limb pair exchanged (15.7 / 15.4 / 23.0,
    benchmarks/results/*.auto_noveto.jsonl): a contender of the recheck keeps distances clearly
    better, and the veto picks it (< 5); on tr_reg_023 -> 048 that contender is the 4th or 5th
    verified hypothesis, seen only by the veto (``veto_depth``); on michael6 -> michael7 (15.1,
    TOSCA_r.auto_notier.jsonl) the right map has 0.72 of the distortion and half the turned
    triangles (``veto_flip_tier``; it differs from the kept map in that limb only, so the partial
    tier, ``veto_partial``, would take it too, and both are off in the failing arm). The default arm, reverse check included, also checks that
    the reverse map does not undo the fix (under the previous reverse rule without its
    ``reverse_guard`` it undid the michael fixes, a limb mirrored again,
    benchmarks/results/TOSCA_r.auto.jsonl)."""

    col = request.getfixturevalue(collection)
    a, b = col.shape(pair[0]), col.shape(pair[1])
    gt = GroundTruthDistances(b, col.correspondence(pair[1]), f"test-{pair[1]}", tmp_path_factory.mktemp("gt11"))
    error = lambda corr: 100 * map_error(corr.point_map, col.correspondence(pair[0]), gt)  # noqa: E731
    assert error(correspond(a, b)) < 5.0
    assert error(correspond(a, b, config=PipelineConfig(reverse_check=False, **off))) > 10.0


def test_no_landmarks_map_is_always_rechecked(tosca, tmp_path_factory):
    """dog0 -> dog5: the "none" hypothesis ranks 6th on its cheap map (outside the recheck),
    but its refined map scores lowest and keeps distances best; before it was always refined
    the landmarks made the map worse (3.2 against 1.1 without landmarks,
    benchmarks/results/TOSCA_r.auto_nochallenger.jsonl). The failure is shown with the symmetric
    pairs of 3 self-assignments: with the default 8 a swapped landmark set mends it too."""

    a, b = tosca.shape("dog0"), tosca.shape("dog5")
    gt = GroundTruthDistances(b, tosca.correspondence("dog5"), "test-dog5", tmp_path_factory.mktemp("gt12"))
    error = lambda corr: 100 * map_error(corr.point_map, tosca.correspondence("dog0"), gt)  # noqa: E731
    corr = correspond(a, b, config=ONE_WAY)
    assert corr.hypothesis == "none" and error(corr) < 2.0
    unchecked = PipelineConfig(reverse_check=False, recheck_none=False, symmetry_assignments=3)
    assert error(correspond(a, b, config=unchecked)) > 2.5


def test_no_landmarks_mode_is_the_none_candidate_of_auto(example, forward):
    """landmarks="none" runs exactly the "none" hypothesis of auto: the same cheap map (the
    sampled ZoomOut to k_verify), so refined the same way it gives the same dense map. Before,
    the single hypothesis was refined from its 20x20 map instead, and a pair where auto kept
    "none" could count as made worse by landmarks on that difference alone (TOSCA_r dog2 -> dog7:
    11.19 against 10.45)."""

    from ilc.pipeline import select_hypothesis

    _, a, b = example
    cfg = PipelineConfig(reverse_check=False)
    alone = select_hypothesis(a, b, "none", config=cfg)
    among = select_hypothesis(a, b, "auto", config=cfg)
    i = [h["name"] for h in among.hypotheses].index("none")
    assert alone.fmap.shape == (cfg.k_verify, cfg.k_verify)
    assert np.array_equal(alone.maps[0], among.maps[i])
    if forward.hypothesis == "none" and not forward.repairs:
        assert np.array_equal(correspond(a, b, landmarks="none", config=cfg).point_map, forward.point_map)


def test_alternatives_show_the_rival_maps(forward):
    """The refined rivals of the kept map come with their scores and how much they disagree
    with it: on the shipped pair the landmark sets converge to the kept map (no landmarks),
    and the one with two images exchanged sends a part of the body elsewhere and scores worse
    (the forward run)."""
    auto = forward
    alts = auto.alternatives
    assert len(alts) >= 2
    scores = [a["score"] for a in alts]
    assert scores == sorted(scores) and scores[0] >= auto.score
    assert all(0.0 <= a["disagreement"] <= 1.0 and set(a["energy"]) >= {"energy", "distortion"} for a in alts)
    assert min(a["disagreement"] for a in alts) < 0.05
    other = max(alts, key=lambda a: a["disagreement"])
    assert other["disagreement"] > 0.1 and other["score"] > 1.1 * auto.score


def test_alternative_maps_are_the_rival_maps_in_order(example, forward):
    """``alternative_maps`` holds the rivals' own maps, in the order of ``alternatives``: each map
    has the probe distortion its entry reports (the selection's probe, recomputed here)."""
    from ilc.pipeline import _selection_probe, select_hypothesis

    _, a, b = example
    assert len(forward.alternative_maps) == len(forward.alternatives) >= 2
    cfg = PipelineConfig(reverse_check=False)
    probe = _selection_probe(a, select_hypothesis(a, b, "auto", 0, cfg), cfg)
    for alt, (C, p2p) in zip(forward.alternatives, forward.alternative_maps):
        assert C.shape == (cfg.k_final, cfg.k_final) and p2p.shape == (a.n_vertices,) and p2p.dtype == np.int64
        assert probe.distortion(b, p2p) == pytest.approx(alt["energy"]["distortion"], rel=1e-9)


def _stubbed_veto(monkeypatch, distortion: dict):
    """(entry, veto): refined-contender tuples named by their key in ``distortion`` (their stubbed
    guard distortion) with a share of turned triangles, and the veto over them."""
    import ilc.pipeline as pipeline

    monkeypatch.setattr(pipeline, "_guard_distortion", lambda s, t, p2p, c: distortion[p2p])

    def entry(name, flipped, probe=None):  # probe: the verification probe's distortion (default: the guard's)
        return (None, name, {"flipped": flipped, "distortion": distortion[name] if probe is None else probe},
                {"name": name}, None)

    return entry, lambda rivals, kept, cfg: pipeline._distortion_veto(None, None, rivals, kept, 0, cfg)


def test_distortion_veto_needs_clearly_lower_distortion_and_no_more_flips(monkeypatch):
    """The veto's rule on its own (distortions stubbed): a rival replaces the kept map only with
    distortion <= distortion_veto x the kept one's and no larger share of turned triangles (a
    mirror keeps distances but turns them over); among several, the lowest distortion wins."""

    cfg = PipelineConfig(distortion_veto=0.8, veto_partial=None)
    entry, veto = _stubbed_veto(monkeypatch, {"kept": 0.05, "mirror": 0.02, "close": 0.042, "clear": 0.039,
                                              "clearer": 0.03})
    kept = entry("kept", 0.10)
    assert veto([kept, entry("mirror", 0.9)], kept, cfg) is kept
    assert veto([kept, entry("close", 0.05)], kept, cfg) is kept
    clear = entry("clear", 0.10)
    assert veto([kept, clear], kept, cfg) is clear
    clearer = entry("clearer", 0.08)
    assert veto([clear, kept, clearer], kept, cfg) is clearer


def test_distortion_veto_goes_further_where_far_fewer_triangles_turn(monkeypatch):
    """``veto_flip_tier``: a rival with distortion between distortion_veto and the tier's share of
    the kept map's replaces it only if it also turns at most the tier's share of its triangles
    over (michael6 -> michael7: 0.72 of the distortion, half the turned triangles)."""

    cfg = PipelineConfig(distortion_veto=0.65, veto_flip_tier=(0.8, 0.6), veto_partial=None)
    entry, veto = _stubbed_veto(monkeypatch, {"kept": 0.05, "limb": 0.036, "turned": 0.036, "far": 0.042})
    kept = entry("kept", 0.12)
    assert veto([kept, entry("turned", 0.11)], kept, cfg) is kept
    assert veto([kept, entry("far", 0.06)], kept, cfg) is kept
    limb = entry("limb", 0.06)
    assert veto([kept, limb], kept, cfg) is limb
    assert veto([kept, limb], kept, PipelineConfig(distortion_veto=0.65, veto_flip_tier=None, veto_partial=None)) is kept


def test_distortion_veto_goes_further_for_a_rival_that_differs_in_part_only(monkeypatch):
    """``veto_partial``: a rival that sends at most the tier's share of the probed vertices
    elsewhere (a limb, not the body turned round, which keeps distances as well as the right
    map) replaces the kept map at the tier's larger distortion share, even turning a few more
    triangles over, but not far more; a turned-round rival at that distortion does not."""
    import ilc.pipeline as pipeline

    cfg = PipelineConfig(distortion_veto=0.65, veto_flip_tier=(0.8, 0.6), veto_partial=(0.8, 0.5, 1.2))
    entry, veto = _stubbed_veto(monkeypatch, {"kept": 0.05, "limb": 0.038, "turned": 0.038, "flippy": 0.038,
                                              "near": 0.042})
    share = {"limb": 0.25, "turned": 0.9, "flippy": 0.25, "near": 0.25}
    monkeypatch.setattr(pipeline, "_disagreement", lambda s, t, a, b, seed, radius: share[a])
    kept = entry("kept", 0.12)
    limb = entry("limb", 0.13)  # 0.76 of the distortion, a few more triangles turned
    assert veto([kept, limb], kept, cfg) is limb
    assert veto([kept, entry("turned", 0.12)], kept, cfg) is kept
    assert veto([kept, entry("flippy", 0.15)], kept, cfg) is kept  # 1.25x the turned triangles
    assert veto([kept, entry("near", 0.12)], kept, cfg) is kept  # 0.84 of the distortion
    assert veto([kept, entry("limb", 0.13, probe=0.046)], kept, cfg) is kept  # screened out: 0.92 on the probe
    assert veto([kept, limb], kept, replace(cfg, veto_partial=None)) is kept


def test_turned_round_tiebreak_lets_curvature_decide_only_between_a_map_and_its_turned_body(monkeypatch):
    """``turned_round_tiebreak`` on its own (disagreements stubbed): a rival replaces the kept map
    only where it sends most probed vertices elsewhere (the body turned round), scores within
    the margin of it either way, and has the lower curvature residual; among several such
    rivals, the lowest curvature wins."""
    import ilc.pipeline as pipeline

    disagreement = {"turned": 0.99, "lowest": 0.95, "limb": 0.3}
    monkeypatch.setattr(pipeline, "_disagreement", lambda s, t, a, b, seed, radius: disagreement[a])

    def entry(name, score, curvature):
        return (None, name, {"curvature": curvature}, {"name": name}, score)

    cfg = PipelineConfig(turned_round_tiebreak=(0.05, 0.8))

    def tiebreak(rivals, kept, config=cfg):
        return pipeline._turned_round_tiebreak(None, None, rivals, kept, 0, config)

    kept = entry("kept", 1.00, 0.024)
    turned = entry("turned", 0.995, 0.022)
    assert tiebreak([turned], kept) is turned
    assert tiebreak([entry("turned", 1.04, 0.022)], kept)[1] == "turned"  # within the margin above
    assert tiebreak([entry("turned", 1.06, 0.022)], kept) is kept  # a clear loss on the energy
    assert tiebreak([entry("turned", 0.90, 0.022)], kept) is kept  # a clear win the guards refused
    assert tiebreak([entry("turned", 1.0, 0.026)], kept) is kept  # curvature prefers the kept map
    assert tiebreak([entry("limb", 1.0, 0.010)], kept) is kept  # not a turned body: the energy's call
    lowest = entry("lowest", 1.01, 0.018)
    assert tiebreak([turned, lowest], kept) is lowest
    assert tiebreak([entry("turned", 1.0, float("nan"))], kept) is kept
    # the product form: the margin is on the ratio
    assert tiebreak([entry("turned", 1.03e-5, 0.022)], entry("kept", 1e-5, 0.024),
                    replace(cfg, energy_form="product"))[1] == "turned"


@pytest.mark.parametrize("pipeline, pair", [("turbo", ("tr_reg_006", "tr_reg_032")),
                                            ("accurate", ("tr_reg_032", "tr_reg_096"))])
def test_turned_round_tiebreak_turns_a_turned_body_back(faust, pipeline, pair, tmp_path_factory):
    """The two FAUST_r maps the tie-break mends on the full lists. tr_reg_006 -> tr_reg_032 under
    ``TURBO``: the kept map is the body turned round (error ~54) and its turned rival, the right
    map, scores 0.5 % lower but is kept out by the guards; with the tie-break its lower curvature
    residual wins (``*.turbo_polish.jsonl`` against ``*.turbo_tiebreak.jsonl``). tr_reg_032 ->
    tr_reg_096 under the default: the forward run's map turns back, and the reverse check then
    keeps the reverse run's, the same map (``*.auto_tiebreak.jsonl``)."""
    from ilc.pipeline import TURBO

    settings = TURBO if pipeline == "turbo" else {}
    a, b = faust.shape(pair[0]), faust.shape(pair[1])
    gt = GroundTruthDistances(b, faust.correspondence(pair[1]), f"test-{pair[1]}", tmp_path_factory.mktemp("gt"))
    vts = faust.correspondence(pair[0])
    without = correspond(a, b, config=PipelineConfig(**settings, turned_round_tiebreak=None))
    assert 100 * map_error(without.point_map, vts, gt) > 40  # the failure it fixes
    corr = correspond(a, b, config=PipelineConfig(**settings))  # on by default
    assert 100 * map_error(corr.point_map, vts, gt) < 5
    if pipeline == "turbo":
        assert corr.repairs == ["curvature tie-break"]
        assert any(alt["name"] == without.hypothesis and alt["disagreement"] > 0.8 for alt in corr.alternatives)


def test_partial_veto_puts_a_limb_right(tosca, tmp_path_factory):
    """TOSCA_r michael8 -> michael9 under ``TURBO``, one of the two maps the partial veto mends on
    the full lists: without it the energy keeps a map with a leg wrong (error ~15), while a
    refined rival that differs from it in that limb only keeps distances clearly better; with it
    (the default) that rival is kept (``*.turbo_tiebreak.jsonl`` against ``*.turbo_vpartial.jsonl``)."""
    from ilc.pipeline import TURBO

    a, b = tosca.shape("michael8"), tosca.shape("michael9")
    gt = GroundTruthDistances(b, tosca.correspondence("michael9"), "test-michael9", tmp_path_factory.mktemp("gt"))
    vts = tosca.correspondence("michael8")
    without = correspond(a, b, config=PipelineConfig(**TURBO, veto_partial=None))
    assert 100 * map_error(without.point_map, vts, gt) > 10  # the failure it fixes
    corr = correspond(a, b, config=PipelineConfig(**TURBO))  # on by default
    assert 100 * map_error(corr.point_map, vts, gt) < 3
    assert corr.hypothesis != without.hypothesis
    # the kept map was a partial rival of the map kept without the rule: one limb elsewhere
    assert any(alt["name"] == without.hypothesis and alt["disagreement"] <= 0.5 for alt in corr.alternatives)


def test_swap_guard_holds_back_a_whole_mirror_only_when_asked():
    """``guard_swap_all``: "swap all" (every symmetric pair's images exchanged, the body turned
    round) passes the recheck's swap guard like "swapped-i" unless asked; one exchanged limb
    pair always has to pass it."""
    from ilc.pipeline import _is_swap

    on, off = PipelineConfig(guard_swap_all=True), PipelineConfig()
    assert _is_swap("relocated, swap all", on) and not _is_swap("relocated, swap all", off)
    for cfg in (on, off):
        assert _is_swap("relocated, swap 0-1", cfg)
        assert not _is_swap("swapped-1", cfg) and not _is_swap("relocated", cfg)


def test_a_turned_round_body_is_not_kept_by_the_swap_guard(faust, tmp_path_factory):
    """FAUST_r tr_reg_001 -> tr_reg_042 under ``TURBO`` (a held-out pair, outside the test list):
    the verification picks the right map, "relocated, swap all"; with the swap guard on it, the
    recheck keeps the plain map, the body turned round (error ~52), since the two keep
    distances about equally well; without it (the default) the right map stays, and the
    turned body is among its rivals."""
    from ilc.pipeline import TURBO

    a, b = faust.shape("tr_reg_001"), faust.shape("tr_reg_042")
    gt = GroundTruthDistances(b, faust.correspondence("tr_reg_042"), "test-tr_reg_042", tmp_path_factory.mktemp("gt"))
    vts = faust.correspondence("tr_reg_001")
    guarded = correspond(a, b, config=PipelineConfig(**TURBO, guard_swap_all=True))
    assert 100 * map_error(guarded.point_map, vts, gt) > 40  # the failure it fixes
    corr = correspond(a, b, config=PipelineConfig(**TURBO))
    assert 100 * map_error(corr.point_map, vts, gt) < 5
    assert corr.hypothesis.endswith("swap all")
    assert any(alt["name"] == guarded.hypothesis and alt["disagreement"] > 0.8 for alt in corr.alternatives)


def test_duplicate_contenders_are_refined_once(sphere_shape):
    """A contender whose verification map sends all but a sliver of the probed vertices where a
    higher-ranked one's does is dropped before refinement; a map differing on a part (a limb
    sent elsewhere) is kept, and ``duplicate_share=None`` keeps everything."""
    from ilc.pipeline import FAST, PipelineConfig, _distinct_contenders

    shape = sphere_shape
    n = shape.n_vertices
    identity = np.arange(n)
    far = int(np.argmax(np.linalg.norm(shape.vertices - shape.vertices[0], axis=1)))
    sliver = identity.copy()
    sliver[:3] = far  # 3 of n vertices moved: under 2 % of any probe
    part = identity.copy()
    part[: n // 5] = far  # a fifth of the shape sent to one far point
    close = [(0, {"p2p": identity}), (1, {"p2p": sliver}), (2, {"p2p": part}), (3, {"p2p": part.copy()})]
    kept = _distinct_contenders(shape, shape, close, 0, PipelineConfig(**FAST))
    assert [i for i, _ in kept] == [0, 2]
    assert len(_distinct_contenders(shape, shape, close, 0, PipelineConfig())) == 4  # off by default
    # the test needs a clear margin too: moving a fifth of the vertices is not a duplicate even
    # at a share of 10 %, and is one at 50 %
    assert [i for i, _ in _distinct_contenders(shape, shape, close, 0, PipelineConfig(duplicate_share=0.1))] == [0, 2]
    assert [i for i, _ in _distinct_contenders(shape, shape, close, 0, PipelineConfig(duplicate_share=0.5))] == [0]


def test_recheck_fill_refines_the_best_distinct_maps(sphere_shape):
    """``recheck_fill``: a duplicate among the best ``recheck`` hypotheses makes room for the
    next distinct one (if it scores within ``recheck_fill`` of the best) instead of leaving the
    recheck a contender short; hypotheses beyond ``recheck_margin`` stay out either way."""
    from ilc.pipeline import _recheck_contenders

    shape = sphere_shape
    n = shape.n_vertices
    identity = np.arange(n)
    far = int(np.argmax(np.linalg.norm(shape.vertices - shape.vertices[0], axis=1)))
    sliver = identity.copy()
    sliver[:3] = far
    part, other = identity.copy(), identity.copy()
    part[: n // 5] = far
    other[-(n // 5):] = 0
    ranked = [{"name": "a", "score": 1.0, "p2p": identity}, {"name": "b", "score": 1.1, "p2p": sliver},
              {"name": "c", "score": 1.2, "p2p": part}, {"name": "d", "score": 1.3, "p2p": other},
              {"name": "e", "score": 2.5, "p2p": other[::-1].copy()}]
    cfg = PipelineConfig(duplicate_share=0.02, recheck=2, veto_depth=3)

    def names(c):
        return [(i, r["name"]) for i, r in _recheck_contenders(shape, shape, ranked, 0, c)]

    assert names(cfg) == [(0, "a"), (2, "c")]  # the duplicate "b" dropped: one chosen from, one for the veto
    assert names(replace(cfg, recheck_fill=1.0)) == [(0, "a"), (1, "c"), (2, "d")]
    assert names(replace(cfg, recheck_fill=1.0, veto_depth=5)) == [(0, "a"), (1, "c"), (2, "d")]  # "e": > 2x
    # below the first three places only within recheck_fill of the best's score
    assert names(replace(cfg, recheck_fill=0.25)) == [(0, "a"), (1, "c")]
    for bad in (True, -0.1, "0.05"):
        with pytest.raises(InvalidArgumentError, match="recheck_fill"):
            correspond(shape, shape, config=replace(cfg, recheck_fill=bad))


def test_a_duplicate_no_longer_keeps_the_right_map_out_of_the_recheck(tosca, tmp_path_factory):
    """TOSCA_r victoria1 -> victoria25 under ``TURBO``: the right map ("relocated, swap 2-3",
    its five landmark pairs right) ranks fourth on the copies, behind a duplicate of the first;
    without ``recheck_fill`` it is not refined and a map with a limb mirrored stays."""
    from ilc.pipeline import TURBO

    a, b = tosca.shape("victoria1"), tosca.shape("victoria25")
    gt = GroundTruthDistances(b, tosca.correspondence("victoria25"), "test-victoria25", tmp_path_factory.mktemp("gt"))
    vts = tosca.correspondence("victoria1")
    unfilled = correspond(a, b, config=PipelineConfig(**{**TURBO, "recheck_fill": None}))
    assert 100 * map_error(unfilled.point_map, vts, gt) > 10
    corr = correspond(a, b, config=PipelineConfig(**TURBO))
    assert 100 * map_error(corr.point_map, vts, gt) < 4
    assert corr.hypothesis == "relocated, swap 2-3"


def test_a_rival_held_back_by_the_guard_does_not_start_the_reverse_run(faust, tmp_path_factory):
    """FAUST_r tr_reg_060 -> tr_reg_063 under ``TURBO`` with the recheck filled without a
    margin (``recheck_fill=1.0``): the "relocated, swap 2-3" it brings in scores lower than the
    kept map but fails the swap guard (``refused`` among the alternatives); counted as a close
    call it starts the reverse run, whose map (a limb exchanged) the reverse check then keeps."""
    from ilc.pipeline import TURBO

    a, b = faust.shape("tr_reg_060"), faust.shape("tr_reg_063")
    gt = GroundTruthDistances(b, faust.correspondence("tr_reg_063"), "test-tr_reg_063", tmp_path_factory.mktemp("gt"))
    vts = faust.correspondence("tr_reg_060")
    filled = {**TURBO, "recheck_fill": 1.0}
    corr = correspond(a, b, config=PipelineConfig(**filled))
    assert 100 * map_error(corr.point_map, vts, gt) < 3 and corr.reverse["skipped"]
    held = [alt for alt in corr.alternatives if alt["refused"]]
    assert held and all(alt["score"] < corr.score for alt in held)
    counted = correspond(a, b, config=PipelineConfig(**{**filled, "reverse_close_call_refused": True}))
    assert not counted.reverse["skipped"] and 100 * map_error(counted.point_map, vts, gt) > 10
    # turbo's own margin (0.05) leaves that rival out, and the right map stays either way
    assert 100 * map_error(correspond(a, b, config=PipelineConfig(**TURBO)).point_map, vts, gt) < 3


def test_none_discount_does_not_grow_with_the_coverage_term():
    """The "none" hypothesis is discounted by a share of its energy without the coverage part:
    two maps differing only in their uncovered share get the same discount."""
    from ilc.pipeline import PipelineConfig, _ranking

    cfg = PipelineConfig(coverage_weight=1.0, none_prior=0.05)
    low, high = {"energy": 0.5, "uncovered": 0.1}, {"energy": 0.7, "uncovered": 0.3}
    discount = lambda e: e["energy"] - _ranking("none", e, cfg)  # noqa: E731
    assert discount(low) == pytest.approx(discount(high)) == pytest.approx(0.05 * 0.4)
    assert _ranking("landmarks-0", high, cfg) == 0.7
    # on a cheap map the coverage part has its verification weight (half by default)
    assert _ranking("none", high, cfg, cheap=True) == pytest.approx(0.7 - 0.05 * (0.7 - 0.15))


def test_reversed_map_inverts_a_map(example, tmp_path_factory):
    """The ground-truth map tr_reg_001 -> tr_reg_000 (each vertex to the partner of its nearest
    ground-truth point), turned round through its functional map, is a good tr_reg_000 ->
    tr_reg_001 map; the input map itself, read the wrong way, is not."""
    from scipy.spatial import cKDTree

    from ilc.pipeline import reversed_map

    col, a, b = example
    vts_a, vts_b = col.correspondence("tr_reg_000"), col.correspondence("tr_reg_001")
    p2p_ba = vts_a[cKDTree(b.vertices[vts_b]).query(b.vertices)[1]]
    C, p2p_ab = reversed_map(a, b, p2p_ba, 100)
    assert C.shape == (100, 100) and p2p_ab.shape == (a.n_vertices,) and p2p_ab.max() < b.n_vertices
    d = tmp_path_factory.mktemp("gtr")
    assert _map_error(col, p2p_ab, d) < 3.0
    assert _map_error(col, p2p_ba[: a.n_vertices] % b.n_vertices, d) > 10.0


def test_reverse_check_keeps_the_lower_scoring_direction(example, checked, forward, tmp_path_factory):
    """The reverse map, turned round, is kept only where it scores lower than the forward map in
    the reverse check's energy, by the margin; otherwise the forward map is returned untouched."""

    col, a, b = example
    auto = checked
    check = auto.reverse
    assert "reverse" in auto.timings and set(check) >= {"kept", "hypothesis", "forward_ratio", "arbiter_ratio"}
    cfg = PipelineConfig()
    assert check["kept"] == (check["arbiter_ratio"] < 1 - cfg.reverse_margin and check["forward_ratio"] < 1)
    assert np.isnan(check["reverse_ratio"]) and np.isnan(check["distortion_ratio"])  # the previous rule's
    assert (auto.direction == "reverse") == check["kept"] and 0 <= check["disagreement"] <= 1
    assert forward.direction == "forward" and forward.reverse is None and "reverse" not in forward.timings
    assert len(auto.alternative_maps) == len(auto.alternatives)
    assert all(p2p.shape == (a.n_vertices,) and p2p.max() < b.n_vertices for _, p2p in auto.alternative_maps)
    if check["kept"]:
        assert auto.hypothesis == f"reverse: {check['hypothesis']}"
        assert all(x["name"].startswith("reverse: ") for x in auto.alternatives)
    else:
        assert np.array_equal(auto.point_map, forward.point_map) and auto.hypothesis == forward.hypothesis
    d = tmp_path_factory.mktemp("gtrev")
    assert _map_error(col, auto.point_map, d) <= _map_error(col, forward.point_map, d) + 0.1


@pytest.mark.parametrize("pair, rule", [(("david11", "david6"), "arbiter"), (("victoria1", "victoria21"), "ratios")])
def test_reverse_direction_fixes_a_pair_the_forward_one_gets_wrong(tosca, pair, rule, tmp_path_factory):
    """Pairs where the forward pipeline keeps a wrong map (15.2 / 50.9: a limb exchanged, the
    crouching target half mirrored), while the pipeline run target -> source finds the right
    one (2.0 / 4.2). The default rule keeps it because it scores lower in the forward
    direction's product energy (``reverse_weights``; arbiter ratio 0.74 on david11 -> david6);
    the previous rule (``reverse_weights=None``, run on the other pair) because it scores lower
    in both directions' energies. david11 -> david6 with the symmetric pairs of 3 self-assignments:
    with the default 8 the forward run already mends the limb (1.93, `*.auto_symmetry8.jsonl`)."""

    a, b = tosca.shape(pair[0]), tosca.shape(pair[1])
    gt = GroundTruthDistances(b, tosca.correspondence(pair[1]), f"test-{pair[1]}", tmp_path_factory.mktemp("gt13"))
    error = lambda corr: 100 * map_error(corr.point_map, tosca.correspondence(pair[0]), gt)  # noqa: E731
    cfg = PipelineConfig(symmetry_assignments=3) if rule == "arbiter" else PipelineConfig(reverse_weights=None)
    corr = correspond(a, b, config=cfg)
    assert corr.direction == "reverse" and corr.hypothesis.startswith("reverse: ") and corr.reverse["kept"]
    if rule == "arbiter":
        assert corr.reverse["arbiter_ratio"] < 1 - cfg.reverse_margin and corr.reverse["forward_ratio"] < 1
        assert np.isnan(corr.reverse["reverse_ratio"])
    else:
        assert corr.reverse["forward_ratio"] < 1 and corr.reverse["reverse_ratio"] < 1
        assert np.isnan(corr.reverse["arbiter_ratio"])
    assert error(corr) < 6.0
    assert error(correspond(a, b, config=replace(cfg, reverse_check=False))) > 10.0


def test_refined_maps_of_a_product_pair_are_scored_with_the_refined_exponents():
    """With ``refined_product_weights`` set, the product gate's pairs rank their refined maps by
    them; a pair the sum verifies, or the option off (the default), keeps the selection's energy."""
    from types import SimpleNamespace

    from ilc.pipeline import PRODUCT_WEIGHTS, REVERSE_WEIGHTS, _refine_config

    cfg = PipelineConfig(refined_product_weights=dict(REVERSE_WEIGHTS))
    product = _refine_config(cfg, SimpleNamespace(energy_form="product"))
    assert product.energy_form == "product" and product.product_weights == REVERSE_WEIGHTS
    assert _refine_config(cfg, SimpleNamespace(energy_form="sum")) == cfg
    off = _refine_config(PipelineConfig(), SimpleNamespace(energy_form="product"))
    assert off.energy_form == "product" and off.product_weights == PRODUCT_WEIGHTS


def test_fine_eigenbasis_is_two_grid_and_falls_back_to_arpack(monkeypatch):
    """The fine ZoomOut's basis: the two-grid one (spanning ARPACK's), ARPACK's itself where asked,
    where the residual stays high, or where the start block breaks the Rayleigh-Ritz step."""
    import ilc.spectral.basis
    from ilc.multires import _fine_eigenbasis
    from ilc.shape import Shape

    from .conftest import icosphere

    coarse = Shape(*icosphere(2), name="coarse")

    def fine():
        return Shape(*icosphere(3), name="fine")

    a = fine()
    exact = a.eigenbasis(16)[1]
    two_grid = _fine_eigenbasis(a, coarse, 16, PipelineConfig())
    assert two_grid is _fine_eigenbasis(a, coarse, 16, PipelineConfig())  # kept on the shape
    mass = a.laplacian[1].diagonal()
    assert np.linalg.svd(exact.T @ (mass[:, None] * two_grid), compute_uv=False).min() > 0.999
    assert not np.array_equal(two_grid, exact)
    np.testing.assert_array_equal(_fine_eigenbasis(a, coarse, 16, PipelineConfig(fine_basis="arpack")), exact)
    np.testing.assert_array_equal(_fine_eigenbasis(a, a, 16, PipelineConfig()), exact)  # no copy

    def high_residual(L, M, start, k, **kw):
        return np.zeros(k), start[:, :k], 1.0

    def broken(*args, **kw):
        raise np.linalg.LinAlgError("B is not positive definite")

    for replacement in (high_residual, broken):
        monkeypatch.setattr(ilc.spectral.basis, "refined_eigenbasis", replacement)
        b = fine()
        np.testing.assert_array_equal(_fine_eigenbasis(b, coarse, 16, PipelineConfig()), b.eigenbasis(16)[1])


def test_fine_map_searches_cells_on_large_meshes(monkeypatch):
    """``--coarse``'s last map uses the approximate cell search where both meshes are larger than
    ``CELL_SEARCH_ABOVE`` vertices, the exact one below; either way a map onto the full target."""
    import ilc.multires as pl
    import ilc.spectral.refine as rf
    from ilc.shape import Shape

    from .conftest import icosphere

    seen = []
    real = rf.fast_zoomout

    def spy(*args, final_method="auto", **kw):
        seen.append(final_method)
        return real(*args, final_method=final_method, **kw)

    monkeypatch.setattr(rf, "fast_zoomout", spy)
    fine_a, fine_b = Shape(*icosphere(3), name="a"), Shape(*icosphere(3), name="b")
    copy_a, copy_b = Shape(*icosphere(2), name="ca"), Shape(*icosphere(2), name="cb")
    identity = np.arange(copy_a.n_vertices)
    cfg = PipelineConfig(k_final=40, k_polish=None)
    for limit, expected in ((10_000, "auto"), (100, "cells")):
        monkeypatch.setattr(pl, "CELL_SEARCH_ABOVE", limit)
        _, p2p = pl._fine_map(fine_a, fine_b, copy_a, copy_b, identity, "zoomout", 0, cfg)
        assert seen[-1] == expected
        assert p2p.shape == (fine_a.n_vertices,) and p2p.max() < fine_b.n_vertices
        assert np.mean(p2p == np.arange(fine_a.n_vertices)) > 0.9  # the identity, carried over


def test_reverse_check_is_left_out_below_reverse_below(example):
    """``reverse_below``: no reverse run where the forward map's (sum-form) energy is below it, the
    forward map returned as it is; at or above it the check runs as without the option."""
    from types import SimpleNamespace

    from ilc.pipeline import COARSE_FAST, reverse_skipped

    _, a, b = example
    cfg = PipelineConfig(**{**COARSE_FAST, "reverse_below": None})
    one_way = correspond(a, b, config=replace(cfg, reverse_check=False))
    checked = correspond(a, b, config=cfg)
    e = one_way.energy["energy"]
    assert one_way.energy_form == "sum" and checked.reverse["skipped"] is False
    skipped = correspond(a, b, config=replace(cfg, reverse_below=1.01 * e))
    assert skipped.reverse["skipped"] and not skipped.reverse["kept"] and "reverse" not in skipped.timings
    assert skipped.direction == "forward" and np.array_equal(skipped.point_map, one_way.point_map)
    run = correspond(a, b, config=replace(cfg, reverse_below=0.99 * e))
    assert not run.reverse["skipped"] and "reverse" in run.timings
    assert np.array_equal(run.point_map, checked.point_map) and run.direction == checked.direction
    # a pair scored in the product form (energies on another scale) has its own threshold,
    # reverse_below_product, None by default: the check on every such pair
    product = SimpleNamespace(energy_form="product", energy={"energy": 1e-6})
    assert not reverse_skipped(product, PipelineConfig(reverse_below=1.0))
    assert reverse_skipped(product, PipelineConfig(reverse_below=None, reverse_below_product=2e-6))
    assert not reverse_skipped(product, PipelineConfig(reverse_below=1.0, reverse_below_product=5e-7))
    sum_form = SimpleNamespace(energy_form="sum", energy={"energy": 0.5})
    assert not reverse_skipped(sum_form, PipelineConfig(reverse_below=None, reverse_below_product=1.0))
    # reverse_close_call: below the threshold too where a rival scored within the margin and
    # sends more than the share of the vertices elsewhere (close_call)
    from ilc.pipeline import close_call

    rival = {"score": 0.52, "disagreement": 0.3}
    close = SimpleNamespace(energy_form="sum", energy={"energy": 0.5}, score=0.5, alternatives=[rival])
    assert close_call(close) and not close_call(close, margin=0.03) and not close_call(close, share=0.4)
    far = SimpleNamespace(energy_form="sum", energy={"energy": 0.5}, score=0.5,
                          alternatives=[{"score": 0.6, "disagreement": 0.9}, {"score": 0.51, "disagreement": 0.01}])
    assert not close_call(far)
    gated = PipelineConfig(reverse_below=0.6, reverse_close_call=(0.05, 0.2))
    assert not reverse_skipped(close, gated) and reverse_skipped(far, gated)
    assert reverse_skipped(close, replace(gated, reverse_close_call=None))
    # the product form compares ratios
    prod = SimpleNamespace(energy_form="product", energy={"energy": 1e-5}, score=1e-5,
                           alternatives=[{"score": 1.04e-5, "disagreement": 0.5}])
    assert close_call(prod)
    assert not close_call(SimpleNamespace(**{**vars(prod), "alternatives": [{"score": 2e-5, "disagreement": 0.5}]}))
    # a rival a guard held back (refused) counts unless asked not to (reverse_close_call_refused)
    held = SimpleNamespace(energy_form="sum", energy={"energy": 0.5}, score=0.5,
                           alternatives=[{"score": 0.45, "disagreement": 0.3, "refused": True}])
    assert close_call(held) and not close_call(held, refused=False)
    assert not reverse_skipped(held, gated) and reverse_skipped(held, replace(gated, reverse_close_call_refused=False))
    assert reverse_skipped(SimpleNamespace(energy_form="sum", energy={"energy": 0.5}), PipelineConfig(reverse_below=0.6))
    assert not reverse_skipped(SimpleNamespace(energy_form="sum", energy={"energy": 0.01}), PipelineConfig(reverse_below=None))
