"""Dense correspondence between two shapes: ``correspond(source, target) -> Correspondence``.

The steps, each timed in ``Correspondence.timings``:

1. Spectra: Laplace-Beltrami eigenbases (robust Laplacian), WKS descriptors.
2. Landmark hypotheses: "none" (WKS only) and, with ``landmarks="auto"``, the
   best few assignments of :func:`ilc.matching.match_landmarks`, the same
   assignments moved by the target's own symmetry ("swapped-i"), and the
   landmarks re-placed with the best map so far ("relocated"), also with the
   images of symmetric source landmarks exchanged ("relocated, swap i-j"); or
   the pairs the user gives.
3. For every hypothesis a cheap dense map: functional map (Eq. 1: WKS + heat
   kernel maps at the landmarks, Laplacian commutativity, orientation term),
   then a sampled ZoomOut to a medium basis. A single hypothesis ("none", "rank",
   given pairs) takes the same cheap map, so ``landmarks="none"`` is exactly the
   "none" candidate of ``"auto"``.
4. Verification without ground truth (:mod:`ilc.verify`): geodesic distortion
   on sample pairs, the share of triangles turned over, the share of the target
   left uncovered, and how well the map carries the wave kernel signatures and the
   mean curvature smoothed at a few scales (the term that tells a body from the same
   body turned round), weighted and summed; where no map can make the curvature
   residual small (shapes that differ in parts) the pair is scored by the weighted
   product of the terms instead (``PipelineConfig.product_gate``). The best
   few are refined and scored again;
   the lowest energy wins, so a wrong landmark set only wins if it also looks
   like a better map ("no landmarks" is always a candidate), and a refined map that
   overturns the verification's choice must keep distances about as well.
5. Refinement of the winner (``method``): ZoomOut, fast ZoomOut, ICP, none, or
   direct heat-kernel-map matching (Eq. 8). Then a repair round: the refined map's
   landmark images with one symmetric pair (or all) exchanged are fitted and refined
   again, and replace the map if their energy is lower (a limb sent to its mirror
   partner, or the body turned round, is fixed this way). Last the distortion veto: a
   refined contender of step 4 (the first ``veto_depth``) that keeps geodesic distances
   clearly better than the kept map, and turns no more triangles over, replaces it
   (limbs exchanged that the WKS and curvature terms cannot see). For the ZoomOut
   methods the kept map's ZoomOut then goes on to ``k_polish`` eigenfunctions (after
   every choice, so it refines the map without changing which one is kept).
6. Landmark pairs reported: each source landmark and its image under the final
   map, with a confidence (agreement with a detected target landmark).
7. With ``landmarks="auto"`` and the ZoomOut methods, the reverse check
   (:func:`reverse_check`): steps 1-6 run target -> source too, that map is turned round,
   and it replaces the forward map where it scores lower in the reverse check's product
   energy (``PipelineConfig.reverse_weights``; the two directions find and match landmarks
   with the roles exchanged, and fail on different pairs). Left out where the forward map
   already scores below ``PipelineConfig.reverse_below`` (``reverse_below_product`` where it is
   scored in the product form; :func:`reverse_skipped`).
8. Optionally (``PipelineConfig.coarse_vertices``, ``ilc match --coarse``), for the ZoomOut
   methods steps 1-7 run on decimated copies of the two shapes and the chosen map is then
   carried to the full meshes and refined there by ZoomOut (:func:`_fine_map`): faster. With
   ``PipelineConfig.copy_spectrum="fine"`` (``ilc match --turbo``) the copies carry the full
   meshes' eigenpairs instead of their own.

Internally the target is pyFM's "shape 1" and the source "shape 2", so the
pull-back point map ``p2p_21`` of :mod:`ilc.spectral` is the source -> target map.

The settings (:class:`PipelineConfig` and the presets) live in :mod:`ilc.config`, step 8's copies
and the carrying between resolutions in :mod:`ilc.multires`; both are importable from here.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from .config import (COARSE_FAST, COARSE_VERTICES, COPY_SPECTRA, ENERGY_KEYS, FAST, FINE_BASES, FINE_SEARCHES,
                     GIVEN_SNAPS, METHODS, POLISHES, PRODUCT_WEIGHTS, REFINE_SAMPLINGS, REORIENT_KEEPS,
                     REORIENT_STAGES, REVERSE_WEIGHTS, REVERSIBLE, TURBO, PipelineConfig)
from .errors import InvalidArgumentError, InvalidShapeError
from .matching import SYMMETRY_ASSIGNMENTS
from .multires import (_copy_basis_is_start_only, _fine_basis_size, _fine_k, _fine_map,
                       _refine_samples, _snap, _zoomout_to, coarse_copy, copy_config, decimated_copy,
                       lift_map, surface_snap, wants_coarse_copy)
from .shape import Shape

#: the public names; the settings (:mod:`ilc.config`) and the copies (:mod:`ilc.multires`) are
#: importable from here as before
__all__ = [
    "correspond", "Correspondence", "PipelineConfig", "Selection", "select_hypothesis", "refine_map", "smoothed_map",
    "reverse_check", "reversed_map", "reverse_skipped", "close_call", "close_rivals",
    "METHODS", "REVERSIBLE", "POLISHES", "REFINE_SAMPLINGS", "COPY_SPECTRA", "ENERGY_KEYS", "FINE_BASES",
    "FINE_SEARCHES", "GIVEN_SNAPS", "REORIENT_KEEPS", "REORIENT_STAGES", "PRODUCT_WEIGHTS", "REVERSE_WEIGHTS", "COARSE_VERTICES",
    "FAST", "COARSE_FAST", "TURBO",
    "coarse_copy", "decimated_copy", "wants_coarse_copy", "lift_map",
]

@dataclass
class Correspondence:
    """A dense map from a source shape to a target shape.

    Attributes
    ----------
    point_map : (n_source,) int64
        Target vertex of each source vertex (smoothed last, ``PipelineConfig.smooth_iterations``).
    fmap : (k_source, k_target) float64
        Functional map taking target functions (coefficients in the target's
        first k eigenfunctions) to source functions: ``f_target o T`` has
        coefficients ``fmap @ a`` where ``f_target = Phi_target a``.
    landmark_pairs : (p, 2) int64
        (source vertex, target vertex): the source landmarks and their images.
    pair_confidence : (p,) float64
    confidence : float
        Confidence of the chosen hypothesis, from the energy margin over the runner-up
        (``1 - exp(-gap / 0.01)``; with the product energy the gap is relative, 5 % counting
        as 0.01).
    hypothesis : str
        "none", "landmarks-0", ... or "given"; "reverse: <name>" where the reverse check kept
        the map computed target -> source (``direction``).
    energy : dict
        Verification energy of the chosen map and its terms (``ENERGY_KEYS``).
    hypotheses : list of dict
        Every hypothesis of the forward run with its pairs and energy.
    method : str
    timings : dict of float, seconds per stage
    repairs : list of str
        Repairs accepted after refinement, in order ("relocated", "swap 2-3", "swap all"):
        the final map comes from the landmark set they describe (see ``repair_rounds``);
        "reoriented" first where the chosen map's second fit was kept (``reorient_landmarks``).
    energy_form : str
        The energy that chose the map: "sum" or "product" (configured, or switched to by
        ``product_gate``).
    alternatives : list of dict
        The other refined maps the choice was made among (recheck, veto and "none"
        contenders), best first: ``name``, ``energy`` (their terms, as ``energy``), ``score``
        (the ranking energy, against ``score`` of the chosen map) and ``disagreement``: the
        share of sampled source vertices that map more than 0.05 sqrt(target area) away
        (Euclidean) from where the chosen map sends them, both maps at ``k_final``. A rival
        that scores almost as well and disagrees on a large part of the shape means the
        choice was a close call. ``refused``: True where the rival scored lower but a
        distortion guard held it back (``PipelineConfig.swap_guard``, ``recheck_guard``, the
        guard on "none"'s challenge, ``recheck_none``).
    alternative_maps : sequence of (fmap, point_map)
        The maps of ``alternatives``, in the same order: functional map (target functions ->
        source functions, at ``k_final``) and (n_source,) int64 point map source -> target,
        neither polished. Where ``direction`` is "reverse", the reverse run's maps turned round
        (:func:`reversed_map`, each when first read). Empty where there were no rivals, and where the choice was
        made on decimated copies (``resolution``): their maps are between the copies.
    score : float
        Ranking energy of the chosen map at ``k_final`` (before the polish; the "none"
        discount included), comparable with the alternatives' ``score``.
    direction : str
        "forward": the map was computed source -> target; "reverse": it is the map computed
        target -> source turned round (see ``reverse_check``), ``hypothesis`` reads "reverse:
        <its hypothesis>", and ``score`` and ``alternatives`` are the reverse run's (its energy,
        disagreement on target vertices).
    reverse : dict or None
        The reverse check (:func:`reverse_check`; None where it did not run): ``kept``,
        ``skipped`` (True where the forward map scored below ``reverse_below`` and no reverse
        run was made; the other entries are then None / NaN), the reverse run's
        ``hypothesis``, ``arbiter_ratio`` (the turned reverse map's ``reverse_weights`` energy over the forward map's) and ``forward_ratio`` (the same in
        the selection's energy; kept where the first is < 1 - ``reverse_margin`` and the second
        < 1), ``disagreement`` between the two maps (as in ``alternatives``); and, with
        ``reverse_weights=None`` (the previous rule, see :func:`reverse_check`),
        ``reverse_ratio`` and ``distortion_ratio`` (NaN otherwise, ``arbiter_ratio`` NaN then).
    resolution : tuple of int or None
        (source vertices, target vertices) of the decimated copies that steps 1-7 ran on
        (``PipelineConfig.coarse_vertices``); then ``hypotheses``, ``energy``, ``score``,
        ``alternatives`` and ``reverse`` describe the maps between those copies, while
        ``point_map``, ``fmap`` and ``landmark_pairs`` are on the full meshes. None where every
        step ran at full resolution.
    escalated : bool
        True where the first run's choice was a close call and the pair was computed again with
        ``PipelineConfig.escalate``: every other field then describes that second run, but
        ``timings``, which keeps the first run's stages and adds "escalate", the second run's
        seconds.
    """

    point_map: np.ndarray
    fmap: np.ndarray
    landmark_pairs: np.ndarray
    pair_confidence: np.ndarray
    confidence: float
    hypothesis: str
    energy: dict
    hypotheses: list = field(default_factory=list)
    method: str = "zoomout"
    timings: dict = field(default_factory=dict)
    repairs: list = field(default_factory=list)
    energy_form: str = "sum"
    alternatives: list = field(default_factory=list)
    alternative_maps: list = field(default_factory=list, repr=False)
    score: float = float("nan")
    direction: str = "forward"
    reverse: dict | None = None
    resolution: tuple | None = None
    escalated: bool = False

    @property
    def seconds(self) -> float:
        return float(sum(self.timings.values()))


class _Timer:
    def __init__(self):
        self.t = {}

    def __call__(self, name):
        timer = self

        class _Ctx:
            def __enter__(self):
                self.t0 = time.perf_counter()

            def __exit__(self, *a):
                timer.t[name] = timer.t.get(name, 0.0) + time.perf_counter() - self.t0

        return _Ctx()


@dataclass
class _Spectrum:
    evals: np.ndarray
    evecs: np.ndarray
    mass: np.ndarray
    wks: np.ndarray
    curvature: np.ndarray | None = None


def _spectrum(shape: Shape, cfg: PipelineConfig) -> _Spectrum:
    from .spectral.descriptors import normalize_descriptors, relative_times, smoothed_curvature, wks

    if cfg.k_polish is not None and cfg.k_polish > cfg.k_final:
        shape.eigenbasis(min(cfg.k_polish, shape.n_vertices - 1))  # one solve; the polish slices it later
    evals, evecs = shape.eigenbasis(cfg.k_final)
    _, M = shape.laplacian
    mass = np.asarray(M.diagonal()).ravel()
    desc = wks(evals, evecs, cfg.n_wks)[:, :: cfg.wks_stride]
    curv = None
    if _weights(cfg).get("curvature", 0) > 0:  # the weight of the configured energy form
        times = relative_times(evals, cfg.curvature_times)
        curv = normalize_descriptors(smoothed_curvature(shape.mean_curvature, evals, evecs, mass, times), mass)
    return _Spectrum(evals, evecs, mass, normalize_descriptors(desc, M), curv)


def _hkm(spec: _Spectrum, vertices: np.ndarray, cfg: PipelineConfig) -> np.ndarray:
    from .spectral.descriptors import heat_kernel_maps, normalize_descriptors, relative_times

    times = relative_times(spec.evals, cfg.hkm_factors)
    d = heat_kernel_maps(spec.evals, spec.evecs, vertices, times)
    return normalize_descriptors(d, spec.mass)


def _init_fmap(target, source, st, ss, pairs, cfg: PipelineConfig, orient_cache: dict,
               orient_landmarks: float = 0.0) -> np.ndarray:
    """Functional map (k_init) from WKS, plus heat kernel maps at ``pairs`` (source, target).

    ``orient_landmarks`` > 0: the heat kernel maps' orientation operators join the WKS ones in
    the orientation term, each with this weight (the WKS operators have weight 1).
    """
    from .spectral.fmap import fit_functional_map, multiplicative_operators
    from .spectral.operators import spectral_orientation_operators

    k = cfg.k_init
    d1, d2 = st.wks, ss.wks
    weights = np.ones(d1.shape[1])
    dcomm = None
    if cfg.w_dcomm > 0:
        # the WKS operators are the same for every hypothesis: computed once per pair
        if "dcomm_wks" not in orient_cache:
            orient_cache["dcomm_wks"] = (multiplicative_operators(st.wks, st.evecs[:, :k], st.mass),
                                         multiplicative_operators(ss.wks, ss.evecs[:, :k], ss.mass))
        dcomm = orient_cache["dcomm_wks"]
    landmark_hkm = None  # (target, source) heat kernel maps at the pairs
    if pairs is not None and len(pairs):
        # heat kernel maps at one side's landmarks (and their operators), kept per pair: the
        # relocated and repair proposals all share the source side (the target side changes)
        side = orient_cache.setdefault("landmark_side", {})

        def at(spec, which, vertices):
            key = (which, tuple(int(v) for v in vertices))
            if key not in side:
                h = _hkm(spec, vertices, cfg)
                side[key] = (h, multiplicative_operators(h, spec.evecs[:, :k], spec.mass) if dcomm is not None else None)
            return side[key]

        h1, g1 = at(st, "target", pairs[:, 1])
        h2, g2 = at(ss, "source", pairs[:, 0])
        landmark_hkm = (h1, h2)
        d1, d2 = np.hstack([d1, h1]), np.hstack([d2, h2])
        weights = np.concatenate([weights, np.full(h1.shape[1], cfg.landmark_weight)])
        if dcomm is not None:
            dcomm = (np.concatenate([dcomm[0], g1]), np.concatenate([dcomm[1], g2]))
    ops = orient_weights = None
    if cfg.w_orient > 0:
        if "wks" not in orient_cache:
            o1 = spectral_orientation_operators(target.vertices, target.faces, st.evecs[:, :k], st.wks)
            o2 = spectral_orientation_operators(source.vertices, source.faces, ss.evecs[:, :k], ss.wks)
            orient_cache["wks"] = (o1, o2)
        ops = orient_cache["wks"]
        orient_weights = np.ones(st.wks.shape[1])
        if orient_landmarks > 0 and landmark_hkm is not None:
            h1, h2 = landmark_hkm
            l1 = spectral_orientation_operators(target.vertices, target.faces, st.evecs[:, :k], h1)
            l2 = spectral_orientation_operators(source.vertices, source.faces, ss.evecs[:, :k], h2)
            ops = (np.concatenate([ops[0], l1]), np.concatenate([ops[1], l2]))
            orient_weights = np.concatenate([orient_weights, np.full(h1.shape[1], orient_landmarks)])
    return fit_functional_map(
        d1, d2, st.evals, st.evecs, st.mass, ss.evals, ss.evecs, ss.mass, k, k,
        w_desc=1.0, w_lap=cfg.w_lap, w_dcomm=cfg.w_dcomm, w_orient=cfg.w_orient,
        orient_ops=ops, desc_weights=weights, orient_weights=orient_weights,
        dcomm_ops=dcomm,
    )


def _cheap_map(source: Shape, C, st: _Spectrum, ss: _Spectrum, seed: int, cfg: PipelineConfig):
    """The verification's map of a 20x20 map: sampled ZoomOut to ``k_verify`` (Euclidean
    farthest-point samples where ``verify_fps``, else a seeded random draw)."""
    from .spectral.refine import fast_zoomout

    samples = _refine_samples(source, cfg.verify_samples, seed) if cfg.verify_fps else None
    return fast_zoomout(C, st.evecs, ss.evecs, None, cfg.k_verify, step=cfg.zoomout_step,
                        n_samples=cfg.verify_samples, seed=seed, samples=samples)


def _ranking(name: str, energy: dict, cfg: PipelineConfig, cheap: bool = False) -> float:
    """Energy used to rank hypotheses: "none" gets the ``none_prior`` discount.

    In the sum the discount is a share of the energy without its coverage part: the
    uncovered share adds about the same to every map of a pair, and a discount growing
    with it let a turned-round "none" map win (FAUST_r tr_reg_032 -> tr_reg_096).
    """
    if name != "none":
        return energy["energy"]
    if cfg.energy_form == "product":
        return energy["energy"] * (1.0 - cfg.none_prior)
    coverage = _weights(cfg, cheap)["uncovered"] * energy["uncovered"]
    return energy["energy"] - cfg.none_prior * (energy["energy"] - coverage)


def _energy(source: Shape, target: Shape, point_map, probe, descriptors, cfg: PipelineConfig,
            cheap: bool = False) -> dict:
    """:func:`ilc.verify.map_energy` with the configured weights; ``descriptors`` from :func:`_energy_terms`.

    ``cheap``: a verification map (k_verify), see :func:`_weights`.
    """
    from .verify import map_energy

    wks, curvature = descriptors
    return map_energy(source, target, point_map, probe, _weights(cfg, cheap), wks, curvature, cfg.coverage_radius,
                      cfg.energy_form)


def _weights(cfg: PipelineConfig, cheap: bool = False) -> dict:
    """The weights of the configured energy form (sum: the distortion has weight 1; on a
    ``cheap`` verification map the coverage weight scaled by ``verification_coverage_factor``)."""
    if cfg.energy_form == "product":
        return dict(cfg.product_weights)
    if cfg.energy_form != "sum":
        raise InvalidArgumentError(f"energy_form must be 'sum' or 'product', got {cfg.energy_form!r}")
    coverage = cfg.coverage_weight * (cfg.verification_coverage_factor if cheap else 1.0)
    return {"distortion": 1.0, "flipped": cfg.flip_weight, "uncovered": coverage,
            "descriptor": cfg.descriptor_weight, "curvature": cfg.curvature_weight}


def _energy_terms(ss: _Spectrum, st: _Spectrum, cfg: PipelineConfig):
    """(WKS tuple, curvature tuple) of the verification energy (None where weighted 0)."""
    w = _weights(cfg)
    wks = (ss.wks, st.wks, ss.mass, st.mass) if w.get("descriptor", 0) > 0 else None
    curv = (ss.curvature, st.curvature, ss.mass, st.mass) if w.get("curvature", 0) > 0 else None
    return wks, curv


def _per_candidates(shape: Shape, fn, cands, **kwargs):
    """``fn(cands, **kwargs)`` for a candidate set of ``shape``, computed once per set and keyword
    values and kept on the shape (each shape is the source of some pairs and the target of others
    in a benchmark)."""
    key = (tuple(int(v) for v in cands.indices), tuple(sorted(kwargs.items())))
    return shape.memo(fn.__name__, key, lambda: fn(cands, **kwargs))


def _reported_pairs(source: Shape, target: Shape, point_map, selection) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_pairs_from_map` for the first five source landmarks of ``selection`` (none without landmarks)."""
    if selection.source_landmarks is None:
        return np.zeros((0, 2), np.int64), np.zeros(0)
    return _pairs_from_map(source, target, point_map, selection.source_landmarks[:5], selection.target_candidates)


def _polishes(cfg: PipelineConfig, C, method: str) -> bool:
    """Whether the kept map of ``method`` (functional map ``C``) is polished to ``k_polish``."""
    return cfg.k_polish is not None and cfg.k_polish > C.shape[0] and method in ("zoomout", "fast_zoomout")


def _pairs_from_map(source, target, point_map, source_landmarks, target_candidates):
    """Source landmarks and their images; confidence from agreement with a target candidate."""
    from .geodesics import geodesic_distance

    src = np.asarray(source_landmarks, dtype=np.int64)
    img = np.asarray(point_map)[src]
    if target_candidates is not None and len(target_candidates):
        d = geodesic_distance(target, np.asarray(target_candidates))[img] / target.sqrt_area
        conf = np.exp(-((d / 0.05) ** 2))
    else:
        conf = np.full(len(src), np.nan)
    return np.stack([src, img], axis=1), conf


@dataclass
class Selection:
    """The verified starting point of a correspondence (output of :func:`select_hypothesis`).

    Attributes
    ----------
    fmap : (k_verify, k_verify) float64
        Functional map of the chosen hypothesis (target -> source functions) after the cheap
        map's sampled ZoomOut, also where there was a single hypothesis.
    pairs : (p, 2) int64 or None
        Its landmark pairs (source vertex, target vertex).
    name : str
    energy : dict
    confidence : float
    hypotheses : list of dict
    source_landmarks, target_candidates : (c,) int64 or None
    spectra : (target spectrum, source spectrum)
    maps : list of (n_source,) int64
        The cheap (verification) map of each hypothesis (for diagnostics).
    """

    fmap: np.ndarray
    pairs: np.ndarray | None
    name: str
    energy: dict
    confidence: float
    hypotheses: list
    source_landmarks: np.ndarray | None
    target_candidates: np.ndarray | None
    spectra: tuple
    maps: list = field(default_factory=list)
    ranked: list = field(default_factory=list)
    probe: object = None
    descriptors: tuple = (None, None)
    source_candidates: object = None
    operators: dict = field(default_factory=dict)
    energy_form: str = "sum"


def select_hypothesis(source: Shape, target: Shape, landmarks="auto", seed: int = 0,
                      config: PipelineConfig | None = None, timer=None) -> Selection:
    """Steps 1-4 of the pipeline: spectra, landmark hypotheses, cheap maps, verification.

    See :func:`correspond` for the parameters.
    """
    from .matching import match_landmarks, self_symmetry, swap_by_symmetry
    from .verify import DistortionProbe

    cfg = config or PipelineConfig()
    timer = timer or _Timer()
    with timer("spectra"):
        st, ss = _spectrum(target, cfg), _spectrum(source, cfg)

    hyps: list[tuple[str, np.ndarray | None]] = []
    source_landmarks = target_candidates = source_candidates = None
    if isinstance(landmarks, str):
        if landmarks == "none":
            hyps.append(("none", None))
        elif landmarks in ("auto", "rank"):
            with timer("landmarks"):
                match = match_landmarks(source, target, n_candidates=cfg.n_candidates, seed=seed)
            ca, cb = match.candidates
            source_landmarks, target_candidates = ca.indices, cb.indices
            if landmarks == "rank":
                p = min(5, len(ca.indices), len(cb.indices))
                hyps.append(("rank", np.stack([ca.indices[:p], cb.indices[:p]], axis=1)))
            else:
                source_candidates = ca
                hyps.append(("none", None))
                for i, h in enumerate(match.hypotheses[: cfg.n_hypotheses]):
                    hyps.append((f"landmarks-{i}", h.pairs))
                if cfg.symmetry_swaps > 0:
                    perm = _per_candidates(target, self_symmetry, cb)
                    for i, h in enumerate(match.hypotheses[: cfg.symmetry_swaps]):
                        swapped = swap_by_symmetry(h, cb, perm)
                        if swapped is not None and not any(np.array_equal(p, swapped) for _, p in hyps):
                            hyps.append((f"swapped-{i}", swapped))
        else:
            raise InvalidArgumentError(
                f"landmarks must be 'auto', 'none', 'rank' or an array of pairs, got {landmarks!r}"
            )
    else:
        pairs = _given_pairs(source, target, landmarks)
        hyps.append(("given", pairs))
        source_landmarks = pairs[:, 0]

    orient_cache: dict = {}
    results = []
    verify = len(hyps) > 1
    probe = None
    descriptors = _energy_terms(ss, st, cfg)
    # curvature_in_verification=False scores the cheap maps without the curvature term
    verify_terms = descriptors if cfg.curvature_in_verification else (descriptors[0], None)
    if verify:
        with timer("verification"):
            probe = DistortionProbe.build(source, cfg.probe_samples)

    def evaluate(name, pairs, C=None):
        if C is None:
            with timer("init"):
                C = _init_fmap(target, source, st, ss, pairs, cfg, orient_cache)
        with timer("verification"):
            # The cheap map, also where there is nothing to verify: a single hypothesis
            # ("none", "rank", given pairs) is refined from the same map as that hypothesis
            # among auto's candidates, so landmarks="none" returns exactly auto's "none" map.
            C, p2p = _cheap_map(source, C, st, ss, seed, cfg)
            if not verify:
                nan = float("nan")
                return {"name": name, "pairs": pairs, "C": C, "p2p": p2p, "energy": nan, "distortion": nan,
                        "flipped": nan, "uncovered": nan, "descriptor": nan, "curvature": nan, "score": nan}
            energy = _energy(source, target, p2p, probe, verify_terms, cfg, cheap=True)
        return {"name": name, "pairs": pairs, "C": C, "p2p": p2p, **energy,
                "score": _ranking(name, energy, cfg, cheap=True)}

    for name, pairs in hyps:
        results.append(evaluate(name, pairs))
    if verify and cfg.energy_form == "sum" and cfg.product_gate is not None:
        residuals = np.array([r["curvature"] for r in results])  # nan where the curvature is off
        if np.all(np.isfinite(residuals)) and residuals.min() > cfg.product_gate:
            # every map leaves a high curvature residual: the shapes differ in parts, the
            # heavily weighted curvature term of the sum cannot tell the maps apart, and
            # the product (terms in proportion, coverage) decides this pair, refined maps too
            from .verify import combine_energy

            cfg = replace(cfg, energy_form="product")
            for r in results:
                r["energy"] = combine_energy(r, cfg.product_weights, "product")
                r["score"] = _ranking(r["name"], r, cfg, cheap=True)
    if verify and cfg.sign_inits > 0 and source_candidates is not None:
        # landmark-free starts of another kind: the first eigenfunctions matched up to sign
        with timer("verification"):
            starts = _sign_starts(source, target, st, ss, probe, verify_terms, seed, cfg)
        for i, C0 in enumerate(starts):
            results.append(evaluate(f"signs-{i}", None, C0))
    if verify and cfg.relocate_landmarks and source_candidates is not None:
        # re-place the landmarks with the best map so far: its images of the source
        # candidates are often better partners than any detected target point
        best = min(results, key=lambda r: r["score"])
        for name, pairs in _repair_proposals(source, source_candidates, best["p2p"], swaps=cfg.relocate_swaps,
                                              assignments=cfg.symmetry_assignments):
            results.append(evaluate(name if name == "relocated" else f"relocated, {name}", pairs))

    order = sorted(range(len(results)), key=lambda i: results[i]["score"]) if verify else [0]
    best = results[order[0]]
    if verify and len(order) > 1:
        if cfg.energy_form == "product":  # only the ratio of two products means anything
            margin = (results[order[1]]["energy"] / max(best["energy"], 1e-300) - 1.0) / 0.05
        else:
            margin = (results[order[1]]["energy"] - best["energy"]) / 0.01
        confidence = float(1 - np.exp(-max(margin, 0.0)))
    else:
        confidence = float("nan")
    report = [
        {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in r.items() if k not in ("C", "p2p", "score")}
        for r in results
    ]
    return Selection(
        fmap=best["C"],
        pairs=best["pairs"],
        name=best["name"],
        energy={k: best[k] for k in ENERGY_KEYS},
        confidence=confidence,
        hypotheses=report,
        source_landmarks=source_landmarks,
        target_candidates=target_candidates,
        spectra=(st, ss),
        maps=[r["p2p"] for r in results],
        ranked=[results[i] for i in order],
        probe=probe,
        descriptors=descriptors,
        source_candidates=source_candidates,
        operators=orient_cache,
        energy_form=cfg.energy_form,
    )


def _sign_starts(source: Shape, target: Shape, st, ss, probe, terms, seed: int, cfg: PipelineConfig) -> list:
    """The ``sign_keep`` best diagonal starts ``diag(1, +-1, ..., +-1)`` over the first
    ``sign_inits`` non-constant eigenfunctions (``PipelineConfig.sign_inits``).

    Near-isometric shapes share their first eigenfunctions up to sign (where the eigenvalues
    are apart), so one of the ``2 ** sign_inits`` sign patterns, carried up by ZoomOut, is the
    map; each is screened by a short sampled ZoomOut (``sign_screen``: eigenfunctions, target
    samples) and the cheap energy, and the lowest ``sign_keep`` become hypotheses.

    Returns
    -------
    list of (sign_inits + 1, sign_inits + 1) float64
    """
    from itertools import product

    from .spectral.refine import fast_zoomout

    s = min(cfg.sign_inits, st.evecs.shape[1] - 1, ss.evecs.shape[1] - 1)
    k, n = cfg.sign_screen
    samples = _refine_samples(source, n, seed)
    scored = []
    for signs in product((1.0, -1.0), repeat=s):
        C0 = np.diag([1.0, *signs])
        _, p2p = fast_zoomout(C0, st.evecs, ss.evecs, None, max(k, s + 1), step=cfg.zoomout_step,
                              n_samples=n, seed=seed, samples=samples)
        scored.append((_energy(source, target, p2p, probe, terms, cfg, cheap=True)["energy"], len(scored), C0))
    scored.sort(key=lambda t: t[:2])
    return [C0 for _, _, C0 in scored[: cfg.sign_keep]]


def _repair_proposals(source: Shape, source_candidates, point_map: np.ndarray,
                      relocated: bool = True, swaps: bool = True,
                      assignments: int = SYMMETRY_ASSIGNMENTS) -> list[tuple[str, np.ndarray]]:
    """Landmark sets proposed by a dense map: the images of the source candidates (``relocated``),
    and (``swaps``) the same with the images of each symmetric pair of candidates, and of all
    of them, exchanged."""
    from .matching import symmetric_pairs

    src = np.asarray(source_candidates.indices, dtype=np.int64)
    img = np.asarray(point_map)[src]
    out = [("relocated", np.stack([src, img], axis=1))] if relocated else []
    sym = _per_candidates(source, symmetric_pairs, source_candidates, n_assignments=assignments) if swaps else []
    swapped_all = img.copy()
    for i, j in sym:
        im = img.copy()
        im[[i, j]] = img[[j, i]]
        swapped_all[[i, j]] = img[[j, i]]
        out.append((f"swap {i}-{j}", np.stack([src, im], axis=1)))
    if len(sym) > 1:
        out.append(("swap all", np.stack([src, swapped_all], axis=1)))
    return out


def _is_swap(name: str, cfg: PipelineConfig) -> bool:
    """Whether a hypothesis exchanges the images of symmetric landmarks ("relocated, swap 0-1")
    and so has to pass the swap guard (``"swap all"`` only with ``guard_swap_all``)."""
    if name.endswith("swap all") and not cfg.guard_swap_all:
        return False
    return "swap " in name


def _passes_guard(source: Shape, target: Shape, proposal, reference, cfg: PipelineConfig) -> bool:
    """Whether a map with exchanged landmark images keeps distances about as well as the map it replaces.

    Measured with ``guard_samples`` probe points (more than the verification's): a map that
    sends a limb to its mirror partner *wrongly* often scores a slightly lower energy (fewer
    turned triangles, a smaller descriptor residual) but stretches distances more.
    """
    if cfg.swap_guard is None:
        return True
    return (_guard_distortion(source, target, proposal, cfg)
            <= (1 + cfg.swap_guard) * _guard_distortion(source, target, reference, cfg))


def _selection_probe(source: Shape, selection, cfg: PipelineConfig):
    """The verification's distortion probe of ``selection`` (built on ``source`` where it has none)."""
    from .verify import DistortionProbe

    return selection.probe or DistortionProbe.build(source, cfg.probe_samples)


def _guard_distortion(source: Shape, target: Shape, point_map, cfg: PipelineConfig) -> float:
    """Geodesic distortion of a map on ``guard_samples`` probe points (kept on the source)."""
    from .verify import DistortionProbe

    probe = source.memo("guard_probe", cfg.guard_samples, lambda: DistortionProbe.build(source, cfg.guard_samples))
    return probe.distortion(target, point_map)


def _arbiter_energy(source: Shape, target: Shape, point_map, probe, selection, cfg: PipelineConfig) -> float:
    """The reverse check's energy of a source -> target map: the product of its terms with
    exponents ``cfg.reverse_weights`` (curvature residual from the selection's descriptors)."""
    from .verify import map_energy

    return map_energy(source, target, point_map, probe, cfg.reverse_weights, None, selection.descriptors[1],
                      cfg.coverage_radius, "product")["energy"]


#: ``veto_partial`` screens its rivals by the distortion on the verification's probe points (in
#: their energy, free) before the guard distortion (~0.06 s a map): on both full
#: lists (``*.turbo_novpartial.jsonl``'s ``forward_rivals``) the two rivals it lets through had
#: 0.73 / 0.74 of the kept map's there, and 9 of the 426 forward rivals it screens at most this share
PARTIAL_VETO_SCREEN = 0.9


def _distortion_veto(source, target, done, best, seed: int, cfg: PipelineConfig):
    """A refined contender that keeps distances clearly better than the kept map replaces it.

    ``done``: (C, p2p, energy, hypothesis, score) of the refined contenders; ``best``: the
    kept map after the repair, in the same form (skipped if among them). A contender replaces
    ``best`` where its guard distortion is at most ``distortion_veto`` times best's and it
    turns no more triangles over (a mirror keeps distances as well as the right map but
    reverses orientation); at ``veto_flip_tier[0]`` where it turns at most ``veto_flip_tier[1]``
    of best's over; at ``veto_partial[0]`` where it differs from best in part only (at most
    ``veto_partial[1]`` of the probed vertices sent elsewhere, :func:`_disagreement`), turns at
    most ``veto_partial[2]`` times best's triangles over and has at most
    :data:`PARTIAL_VETO_SCREEN` of its distortion on the verification's probe points. The most
    distortion-reducing one wins.
    """
    flips = best[2]["flipped"]

    def share(d):
        s = 0.0
        if d[2]["flipped"] <= flips:
            s = cfg.distortion_veto
            if cfg.veto_flip_tier is not None and d[2]["flipped"] <= cfg.veto_flip_tier[1] * flips:
                s = max(s, cfg.veto_flip_tier[0])
        part = cfg.veto_partial
        if (part is not None and part[0] > s and d[2]["flipped"] <= part[2] * flips
                and d[2]["distortion"] <= PARTIAL_VETO_SCREEN * best[2]["distortion"]
                and _disagreement(source, target, d[1], best[1], seed, 0.05) <= part[1]):
            s = part[0]
        return s

    # the shares first: they are free, a guard distortion costs ~0.06 s a map
    rivals = [(s, d) for d in done if d is not best and (s := share(d)) > 0]
    if not rivals:
        return best
    d_best = _guard_distortion(source, target, best[1], cfg)
    better = [(g, d) for s, d in rivals if (g := _guard_distortion(source, target, d[1], cfg)) <= s * d_best]
    return min(better, key=lambda x: x[0])[1] if better else best


def _turned_round_tiebreak(source, target, rivals, kept, seed: int, cfg: PipelineConfig):
    """A refined rival that is the kept map's body turned round and scores within a hair of it
    takes its place where its mean-curvature residual is lower (``turned_round_tiebreak``).

    ``rivals`` and ``kept``: (C, p2p, energy, hypothesis, score), as in :func:`_distortion_veto`.
    A rival counts as turned round where it sends more than ``share`` of the
    :func:`_vertex_probe` vertices more than 0.05 sqrt(area) away from the kept map's images
    (:func:`_disagreement`, the ``alternatives``' figure), and as a tie where its score is within
    ``margin`` of the kept one's either way (:func:`_relative_score`). The summed energy is then
    no judge: its distortion, coverage and turned-triangle terms are nearly blind to a body
    turned round, and the curvature residual is the one term that tells it from the right map
    (lower for the right map in 37 of 37 FAUST_r and 29 of 30 TOSCA_r pairs,
    ``benchmarks/energy_terms.py``).
    """
    margin, share = cfg.turned_round_tiebreak
    curvature = kept[2].get("curvature", np.nan)
    if not np.isfinite(curvature):
        return kept
    ties = [d for d in rivals if abs(_relative_score(d[4], kept[4], cfg.energy_form)) < margin
            and np.isfinite(d[2].get("curvature", np.nan))
            and _disagreement(source, target, d[1], kept[1], seed, 0.05) > share]
    best = min(ties, key=lambda d: d[2]["curvature"], default=None)
    return best if best is not None and best[2]["curvature"] < curvature else kept


def _take_rival(pick, kept, rivals):
    """The refined rival ``pick`` kept instead of ``kept`` (both (C, p2p, energy, hypothesis,
    score)): its functional map, point map and hypothesis entry, and the rivals with ``kept`` in
    its place."""
    C, p2p, energy, r, _ = pick
    chosen = {"name": r["name"], "pairs": r["pairs"], "energy": energy}
    return C, p2p, chosen, [d for d in rivals if d is not pick] + [kept]


def _relative_score(score: float, kept: float, form: str) -> float:
    """How much higher ``score`` is than ``kept``: a ratio less one in the product form, a
    difference over ``|kept|`` in the sum form (negative: lower)."""
    if form == "product":
        return score / max(kept, 1e-300) - 1
    return (score - kept) / max(abs(kept), 1e-12)


def _vertex_probe(source: Shape, seed: int) -> np.ndarray:
    """300 random source vertices (fixed per seed, kept on the shape) to compare two maps on."""
    return source.memo("duplicate_probe", seed,
                       lambda: np.random.default_rng(seed).choice(source.n_vertices, min(300, source.n_vertices),
                                                                  replace=False))


def _disagreement(source: Shape, target: Shape, p2p_a, p2p_b, seed: int, radius: float) -> float:
    """Share of the :func:`_vertex_probe` vertices that two maps send more than ``radius`` x
    sqrt(target area) apart (Euclidean)."""
    probe = _vertex_probe(source, seed)
    X = target.vertices / target.sqrt_area
    far = np.linalg.norm(X[np.asarray(p2p_a)[probe]] - X[np.asarray(p2p_b)[probe]], axis=1) > radius
    return float(far.mean())


def _recheck_contenders(source: Shape, target: Shape, ranked, seed: int, cfg: PipelineConfig):
    """The verified hypotheses the refined recheck refines: (place, hypothesis) pairs, best
    first; the energy chooses among those placed below ``recheck``, the veto sees the rest.

    The hypotheses ranked within ``recheck_margin`` of the best, without duplicates
    (:func:`_distinct_contenders`): the first ``max(recheck, veto_depth)`` of them, placed by
    rank, or with ``recheck_fill`` the first that many distinct ones, placed in that order
    (those ranked below that depth only within ``recheck_fill`` of the best's score).
    ``ranked``: the verification's hypotheses, best first (each with ``score`` and ``p2p``).
    """
    depth = max(cfg.recheck, cfg.veto_depth if cfg.distortion_veto is not None else 0)
    fill = cfg.recheck_fill is not None
    best = ranked[0]["score"]
    close = [(i, r) for i, r in enumerate(ranked if fill else ranked[:depth])
             if r["score"] <= (1 + cfg.recheck_margin) * best
             and (i < depth or r["score"] <= (1 + cfg.recheck_fill) * best)]
    close = _distinct_contenders(source, target, close, seed, cfg)
    if fill:
        close = list(enumerate(r for _, r in close[:depth]))
    return close


def _distinct_contenders(source: Shape, target: Shape, close, seed: int, cfg: PipelineConfig):
    """``close`` (rank, hypothesis) without those whose verification map duplicates a
    higher-ranked one's (see ``duplicate_share``): refining the same map twice costs a
    ZoomOut and can only return the same map."""
    if cfg.duplicate_share is None or len(close) < 2 or any(r.get("p2p") is None for _, r in close):
        return close
    kept = []
    for i, r in close:
        if all(_disagreement(source, target, r["p2p"], q["p2p"], seed, cfg.duplicate_radius) >= cfg.duplicate_share
               for _, q in kept):
            kept.append((i, r))
    return kept


def _alternatives(source: Shape, target: Shape, p2p, rivals, seed: int, refused=(), radius: float = 0.05):
    """The refined rivals of the kept map ``p2p``, best first: :attr:`Correspondence.alternatives`
    and :attr:`Correspondence.alternative_maps`; ``refused``: the rivals a guard held back."""
    ranked = sorted(rivals, key=lambda d: d[4])
    held = {id(d) for d in refused}
    alternatives = []
    for rival in ranked:
        _, p2p_r, e, r, score = rival
        alternatives.append({"name": r["name"], "energy": {k: float(v) for k, v in e.items()}, "score": float(score),
                             "disagreement": _disagreement(source, target, p2p_r, p2p, seed, radius),
                             "refused": id(rival) in held})
    return alternatives, [(C_r, np.asarray(p2p_r, dtype=np.int64)) for C_r, p2p_r, *_ in ranked]


class _TurnedMaps(Sequence):
    """The reverse run's rival maps turned round to source -> target (:func:`reversed_map`), each
    computed when first read: ~0.1 s a map (a nearest-neighbour search), which a pipeline run whose
    caller never looks at them should not pay."""

    def __init__(self, source: Shape, target: Shape, maps):
        self._shapes = (source, target)
        self._maps = list(maps)
        self._turned: dict[int, tuple] = {}

    def __len__(self) -> int:
        return len(self._maps)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        i = range(len(self))[i]  # negative indices; IndexError ends iteration
        if i not in self._turned:
            C_r, p2p_r = self._maps[i]
            C, p2p = reversed_map(*self._shapes, p2p_r, C_r.shape[0])
            self._turned[i] = (C, np.asarray(p2p, dtype=np.int64))
        return self._turned[i]


def _repair(source, target, selection, C, p2p, score, run, probe, cfg: PipelineConfig):
    """Rounds of :func:`_repair_proposals` on the kept map; a proposal replaces it if it scores lower.

    A map that is right in the large but sends one limb to its mirror partner (the left
    hand to the right hand) keeps the wrong pair among its landmark images; exchanging
    the two images and fitting again gives the map a chance to correct that part, which
    ZoomOut alone cannot (it only refines locally).
    """
    st, ss = selection.spectra
    energy = None
    accepted: list[str] = []
    for _ in range(cfg.repair_rounds):
        best = None
        for name, pairs in _repair_proposals(source, selection.source_candidates, p2p, cfg.repair_relocate,
                                              assignments=cfg.symmetry_assignments):
            C0 = _init_fmap(target, source, st, ss, pairs, cfg, selection.operators)
            C_r, p2p_r = run(C0, pairs)
            e = _energy(source, target, p2p_r, probe, selection.descriptors, cfg)
            if best is None or e["energy"] < best[3]["energy"]:
                best = (name, C_r, p2p_r, e)
        if best is None or best[3]["energy"] >= score:
            break
        if not _passes_guard(source, target, best[2], p2p, cfg):
            break
        name, C, p2p, energy = best
        score = energy["energy"]
        accepted.append(name)
    return C, p2p, energy, accepted


#: the refinements that refit a 20x20 map and refine it again (the repair round, the second fit);
#: "fmap" keeps the cheap map and "hkm" does not use the functional map
_REFITTING = ("zoomout", "fast_zoomout", "icp")


def _reorients(cfg: PipelineConfig, selection: Selection, hypothesis: dict, method: str) -> bool:
    """Whether :func:`_reorient` runs on ``hypothesis`` (it needs landmark pairs): in the energy
    forms ``reorient_forms`` (the refined maps' form: the product gate may have switched the
    pair), and always where nothing was verified (given or rank-order pairs: no form was chosen)."""
    pairs = hypothesis["pairs"]
    verified = len(selection.hypotheses) > 1
    return cfg.reorient_landmarks > 0 and pairs is not None and len(pairs) > 0 \
        and method in _REFITTING and (cfg.energy_form in cfg.reorient_forms or not verified)


def _reorient(source, target, selection, C, p2p, chosen, run, probe, seed: int, cfg: PipelineConfig):
    """The chosen hypothesis's map fitted again with its landmarks' orientation operators.

    The 20x20 map of the chosen landmark pairs is fitted again with the heat kernel maps at the
    landmarks in the orientation term too (weight ``reorient_landmarks`` each) and refined like
    the chosen map. Only the chosen map is fitted again: the choice among hypotheses stays what
    the energies with the WKS operators alone made it. ``reorient_keep`` "always" keeps the new
    map, "lower" only where it scores lower. Returns (C, p2p, energy of the new map or None).
    """
    st, ss = selection.spectra
    C0 = _init_fmap(target, source, st, ss, chosen["pairs"], cfg, selection.operators,
                    orient_landmarks=cfg.reorient_landmarks)
    C_r, p2p_r = run(_cheap_map(source, C0, st, ss, seed, cfg)[0], chosen["pairs"])
    e = _energy(source, target, p2p_r, probe, selection.descriptors, cfg)
    lower = _ranking(chosen["name"], e, cfg) < _ranking(chosen["name"], chosen["energy"], cfg)
    if cfg.reorient_keep == "always" or lower:
        return C_r, p2p_r, e
    return C, p2p, None


def _polish(source: Shape, target: Shape, C, method: str, source_mass, seed: int, cfg: PipelineConfig):
    """The chosen map's ZoomOut continued from ``C`` (k_final) to ``k_polish`` eigenfunctions
    (sampled like the refinement; fully only for "zoomout" with ``sampled_refine`` off)."""
    k = min(cfg.k_polish, source.n_vertices - 1, target.n_vertices - 1)
    _, et = target.eigenbasis(k)
    _, es = source.eigenbasis(k)
    if cfg.polish == "bijective":
        return _bijective_to(source, target, C, et, es, k, seed, cfg,
                             sampled=cfg.sampled_refine or method == "fast_zoomout")
    return _zoomout_to(source, target, C, et, es, source_mass, k, seed, cfg,
                       sampled=cfg.sampled_refine or method == "fast_zoomout")


def _bijective_to(source: Shape, target: Shape, C, target_evecs, source_evecs, k: int, seed: int,
                  cfg: PipelineConfig, sampled: bool):
    """:func:`ilc.spectral.refine.bijective_zoomout` from ``C`` to ``k`` eigenfunctions, the
    reverse map started from the adjoint; the iterations see ``refine_samples`` farthest-point
    samples of each shape where ``sampled``, the final map every vertex."""
    from .spectral.refine import bijective_zoomout

    rows_t = _refine_samples(target, cfg.refine_samples, seed) if sampled else None
    rows_s = _refine_samples(source, cfg.refine_samples, seed) if sampled else None
    C_st, _, p2p_st, _ = bijective_zoomout(C, target_evecs, source_evecs, target.laplacian[1],
                                           source.laplacian[1], k, step=cfg.zoomout_step,
                                           samples1=rows_t, samples2=rows_s)
    return C_st, p2p_st


def _refine_config(cfg: PipelineConfig, selection: Selection) -> PipelineConfig:
    """The configuration the refined maps of ``selection`` are scored in: its energy form (the
    product gate may have switched the pair), and for a product-form pair the exponents
    ``refined_product_weights`` where they are set."""
    if selection.energy_form != cfg.energy_form:
        cfg = replace(cfg, energy_form=selection.energy_form)
    if cfg.energy_form == "product" and cfg.refined_product_weights is not None:
        cfg = replace(cfg, product_weights=dict(cfg.refined_product_weights))
    return cfg


def refine_map(source: Shape, target: Shape, selection: Selection, method: str = "zoomout", seed: int = 0,
               config: PipelineConfig | None = None, timer=None) -> Correspondence:
    """Step 5-6: refine the selected map with ``method`` (repair, veto, polish) and report landmark pairs."""
    from .spectral.convert import pointmap_from_fmap
    from .spectral.refine import fast_zoomout, hkm_pointmap, icp_refine

    cfg = _refine_config(config or PipelineConfig(), selection)
    timer = timer or _Timer()
    if method not in METHODS:
        raise InvalidArgumentError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    st, ss = selection.spectra
    chosen = {"name": selection.name, "pairs": selection.pairs, "energy": selection.energy}

    def run(C, pairs):
        if method == "zoomout":
            return _zoomout_to(source, target, C, st.evecs, ss.evecs, ss.mass, cfg.k_final, seed, cfg,
                               sampled=cfg.sampled_refine)
        if method == "fast_zoomout":
            return fast_zoomout(C, st.evecs, ss.evecs, None, cfg.k_final, step=cfg.zoomout_step,
                                n_samples=cfg.verify_samples, seed=seed)
        if method == "icp":
            k = C.shape[0]
            return icp_refine(C, st.evecs[:, :k], ss.evecs[:, :k], M2=ss.mass)
        if method == "fmap":
            k = C.shape[0]
            return C, pointmap_from_fmap(C, st.evecs[:, :k], ss.evecs[:, :k])
        if pairs is None or len(pairs) == 0:
            raise InvalidArgumentError("method 'hkm' needs landmark pairs, but no landmarks were used")
        from .spectral.descriptors import relative_times

        times = (relative_times(st.evals, cfg.hkm_factors), relative_times(ss.evals, cfg.hkm_factors))
        return C, hkm_pointmap(st.evals, st.evecs, ss.evals, ss.evecs, pairs[:, ::-1], times)

    with timer("refine"):
        ranked = selection.ranked
        probe = _selection_probe(source, selection, cfg)
        # the energy chooses among the first ``recheck`` contenders; the veto looks deeper
        close = _recheck_contenders(source, target, ranked, seed, cfg)
        challengers = []
        if cfg.recheck_none and not any(r["name"] == "none" for _, r in close):
            challengers = [r for r in ranked if r["name"] == "none"]
        if len(close) + len(challengers) > 1 and method != "hkm":
            # refine the close contenders and verify again: refined maps are cleaner, so the
            # energy separates a right map from a partly mirrored one better
            def refined(r):
                C_r, p2p_r = run(r["C"], r["pairs"])
                e = _energy(source, target, p2p_r, probe, selection.descriptors, cfg)
                if cfg.reorient_stage == "contenders" and _reorients(cfg, selection, r, method):
                    C_r, p2p_r, e2 = _reorient(source, target, selection, C_r, p2p_r, {**r, "energy": e}, run,
                                               probe, seed, cfg)
                    e = e2 if e2 is not None else e
                return C_r, p2p_r, e, r, _ranking(r["name"], e, cfg)

            done, deep = [], []
            for i, r in close:
                (done if i < cfg.recheck else deep).append(refined(r))
            refused = []  # the maps a guard held back although they scored lower
            best = min(done, key=lambda d: d[4])
            plain = [d for d in done if not _is_swap(d[3]["name"], cfg)]
            if _is_swap(best[3]["name"], cfg) and plain:
                ref = min(plain, key=lambda d: d[4])
                if not _passes_guard(source, target, best[1], ref[1], cfg):
                    refused.append(best)
                    best = ref
            if cfg.recheck_guard and best is not done[0]:
                # overturning the verification's choice: only with distances kept about as well
                # (a map with one limb pair exchanged can score lower on the descriptor terms)
                if not _passes_guard(source, target, best[1], done[0][1], cfg):
                    refused.append(best)
                    best = done[0]
            for r in challengers:
                # "no landmarks" ranked low on its cheap map: its refined map may still be the best
                challenger = refined(r)
                deep.append(challenger)
                if challenger[4] < best[4]:
                    if _passes_guard(source, target, challenger[1], best[1], cfg):
                        best = challenger
                    else:
                        refused.append(challenger)
            rivals = [d for d in done + deep if d is not best]
            C, p2p, energy, r, _ = best
            chosen = {"name": r["name"], "pairs": r["pairs"], "energy": energy}
        else:
            rivals, refused = [], []
            C, p2p = run(selection.fmap, selection.pairs)
            # the user gets a ground-truth-free quality figure for every map
            chosen["energy"] = _energy(source, target, p2p, probe, selection.descriptors, cfg)
    repairs: list[str] = []
    if _reorients(cfg, selection, chosen, method) and not (cfg.reorient_stage == "contenders" and rivals):
        with timer("refine"):
            C, p2p, reoriented = _reorient(source, target, selection, C, p2p, chosen, run, probe, seed, cfg)
            if reoriented is not None:
                chosen = {**chosen, "energy": reoriented}
                repairs.append("reoriented")
    if cfg.repair_rounds > 0 and selection.source_candidates is not None and method in _REFITTING:
        with timer("repair"):
            C, p2p, repaired_energy, repaired = _repair(
                source, target, selection, C, p2p, _ranking(chosen["name"], chosen["energy"], cfg),
                run, probe, cfg,
            )
            if repaired:
                chosen["energy"] = repaired_energy
                repairs += repaired
    # the veto after the repair: a map the repair can fix (one limb pair exchanged) is fixed
    # there; a contender replacing it before would be a turned-round body as often
    rules = []
    if cfg.distortion_veto is not None:
        rules.append((_distortion_veto, []))
    if cfg.turned_round_tiebreak is not None:
        rules.append((_turned_round_tiebreak, ["curvature tie-break"]))
    for rule, label in rules:
        if not rivals:
            break
        with timer("refine"):
            kept = (C, p2p, chosen["energy"], chosen, _ranking(chosen["name"], chosen["energy"], cfg))
            pick = rule(source, target, rivals, kept, seed, cfg)
            if pick is not kept:
                C, p2p, chosen, rivals = _take_rival(pick, kept, rivals)
                repairs = list(label)
    kept_score = _ranking(chosen["name"], chosen["energy"], cfg)
    alternatives, alternative_maps = _alternatives(source, target, p2p, rivals, seed, refused)
    if _polishes(cfg, C, method):
        with timer("polish"):
            C, p2p = _polish(source, target, C, method, ss.mass, seed, cfg)
            chosen = {**chosen, "energy": _energy(source, target, p2p, probe, selection.descriptors, cfg)}
    point_map = np.asarray(p2p, dtype=np.int64)
    with timer("landmark_pairs"):
        lp, conf = _reported_pairs(source, target, point_map, selection)
    return Correspondence(
        point_map=point_map,
        fmap=C,
        landmark_pairs=lp,
        pair_confidence=conf,
        confidence=selection.confidence,
        hypothesis=chosen["name"],
        energy=chosen["energy"],
        hypotheses=selection.hypotheses,
        method=method,
        timings=dict(timer.t),
        repairs=repairs,
        energy_form=cfg.energy_form,
        alternatives=alternatives,
        alternative_maps=alternative_maps,
        score=kept_score,
    )


def reversed_map(source: Shape, target: Shape, point_map_ts, k: int):
    """A source -> target map from a target -> source map, through its functional map.

    ``Phi_t^T M_t Phi_s[p2p_ts]`` carries source functions to the target; its transpose,
    scaled by ``area_s / area_t`` (an isometry between shapes of different area), carries
    target functions to the source, the pipeline's convention, and gives the point map by
    the spectral nearest neighbour (:func:`ilc.spectral.convert.pointmap_from_fmap`).

    Parameters
    ----------
    source, target : Shape
    point_map_ts : (n_target,) int
        Source vertex of each target vertex.
    k : int
        Eigenfunctions on each side.

    Returns
    -------
    C : (k, k) float64
        Target functions -> source functions.
    point_map : (n_source,) int64
        Target vertex of each source vertex.
    """
    from .spectral.convert import fmap_from_pointmap, pointmap_from_fmap

    _, es = source.eigenbasis(k)
    _, et = target.eigenbasis(k)
    C = fmap_from_pointmap(point_map_ts, es, et, target.laplacian[1]).T * (source.area / target.area)
    return C, pointmap_from_fmap(C, et, es)


def reverse_skipped(corr: Correspondence, config: PipelineConfig | None = None) -> bool:
    """Whether :func:`reverse_check` leaves ``corr`` as it is without a reverse run: its energy is
    below ``reverse_below`` (sum form) or ``reverse_below_product`` (product form): a map that
    keeps distances, covers the target and turns few triangles, which the reverse map seldom
    beats (measured: see ``PipelineConfig.reverse_below``, :data:`COARSE_FAST` and :data:`TURBO`),
    unless the choice was a close call (``reverse_close_call``, :func:`close_call`)."""
    cfg = config or PipelineConfig()
    below = cfg.reverse_below if corr.energy_form == "sum" else cfg.reverse_below_product
    if below is None or float(corr.energy["energy"]) >= below:
        return False
    return cfg.reverse_close_call is None or not close_call(corr, *cfg.reverse_close_call,
                                                            refused=cfg.reverse_close_call_refused)


def close_call(corr: Correspondence, margin: float = 0.05, share: float = 0.2, refused: bool = True) -> bool:
    """Whether the choice of ``corr`` was a close call: one of its ``alternatives`` scores within
    ``margin`` of its ``score`` (relative: a ratio in the product form, a difference over
    ``|score|`` in the sum form) and sends more than ``share`` of the sampled vertices elsewhere
    (``disagreement``). On turbo's full-list maps (``benchmarks/correspondence.py --report``,
    ``*.report_turbo_fine.txt``) it flagged 24 of 284 TOSCA_r maps, 10 of the 37 with error > 5."""
    return bool(close_rivals(corr, margin, share, refused))


def close_rivals(corr: Correspondence, margin: float = 0.05, share: float = 0.2, refused: bool = True) -> list[dict]:
    """The ``alternatives`` of ``corr`` that make its choice a close call (:func:`close_call`)."""
    s = float(corr.score)
    return [alt for alt in corr.alternatives
            if _relative_score(alt["score"], s, corr.energy_form) < margin and alt["disagreement"] > share
            and (refused or not alt.get("refused", False))]


def reverse_check(source: Shape, target: Shape, selection: Selection, corr: Correspondence,
                  method: str = "zoomout", seed: int = 0, config: PipelineConfig | None = None,
                  reverse_selection: Selection | None = None, timer=None,
                  reverse_run: Correspondence | None = None) -> Correspondence:
    """Step 7 (``reverse_check``): the map computed target -> source, turned round, against ``corr``.

    The reverse run's final map is turned round (:func:`reversed_map`, at the size of its
    functional map) and both maps are scored in the forward direction by the product
    ``prod_t (term_t + 1e-3) ** reverse_weights[t]`` (:func:`_arbiter_energy`; the default
    weights distortion 1, flipped 0.5, uncovered 1, curvature 0.5); the reverse map is kept
    where ``arbiter_ratio`` (its energy over the forward map's) is below ``1 - reverse_margin``
    and it does not score higher in the forward selection energy either (``forward_ratio`` <
    1). The product weights distortion and coverage more, and curvature and turned triangles
    less, than the selection's energies; chosen on 62 TOSCA_r pairs with
    ``benchmarks/reverse_rule.py`` (see ``PipelineConfig.reverse_weights``). Alone it kept a
    FAUST_r body turned round (tr_reg_006 -> tr_reg_032, 2.9 -> 54.2, forward_ratio 1.05),
    which the selection energy's curvature term sees: hence the second condition.

    ``reverse_weights=None`` restores the previous rule: ``forward_ratio = E_st(reverse map
    turned) / E_st(forward map)`` and ``reverse_ratio = E_ts(reverse map) / E_ts(forward map
    turned)``, each direction's own energy; the reverse map kept where both are below 1, their
    product below ``1 - reverse_margin``, and it passes ``reverse_guard`` (distortion on probe
    points). There the turned map is once the contender and once the incumbent, because
    turning a map round lowers its energy a little by itself (it scored lower in 43 of the
    first 59 TOSCA_r pairs in the forward selection energy alone, often on the same map).

    Parameters
    ----------
    selection, corr : the forward run's :func:`select_hypothesis` and :func:`refine_map` results
    reverse_selection : Selection, optional
        ``select_hypothesis(target, source, "auto", seed, config)``, where the caller already
        has it (the benchmark refines it with several methods).
    reverse_run : Correspondence, optional
        ``refine_map(target, source, reverse_selection, method, seed, config)``, where the
        caller already has it (``benchmarks/candidate_maps.py`` keeps its rival maps).

    Returns
    -------
    Correspondence
        ``corr`` with ``reverse`` filled in, or the reverse map turned round
        (``direction="reverse"``; ``score`` and ``alternatives`` those of the reverse run,
        in its energy).
    """
    cfg = config or PipelineConfig()
    timer = timer or _Timer()
    if reverse_skipped(corr, cfg):
        nan = float("nan")
        check = {"kept": False, "skipped": True, "hypothesis": None, "forward_ratio": nan, "reverse_ratio": nan,
                 "arbiter_ratio": nan, "distortion_ratio": nan, "disagreement": nan}
        return replace(corr, reverse=check, timings={**corr.timings, **timer.t})
    with timer("reverse"):
        sel_r = reverse_selection or select_hypothesis(target, source, "auto", seed, cfg)
        rev = reverse_run if reverse_run is not None else refine_map(target, source, sel_r, method, seed, cfg)
        k = rev.fmap.shape[0]
        C, p2p = reversed_map(source, target, rev.point_map, k)
        cfg_f = _refine_config(cfg, selection)  # corr.energy's: the reverse map's is reported in it
        probe_f = _selection_probe(source, selection, cfg)
        energy = _energy(source, target, p2p, probe_f, selection.descriptors, cfg_f)
        cfg_sel = replace(cfg, energy_form=selection.energy_form)
        if cfg_sel == cfg_f:
            forward_ratio = energy["energy"] / corr.energy["energy"]
        else:  # refined_product_weights: forward_ratio stays in the selection's energy
            forward_ratio = (_energy(source, target, p2p, probe_f, selection.descriptors, cfg_sel)["energy"]
                             / _energy(source, target, corr.point_map, probe_f, selection.descriptors, cfg_sel)["energy"])
        nan = float("nan")
        reverse_ratio = arbiter_ratio = distortion_ratio = nan
        if cfg.reverse_weights is not None:
            arbiter_ratio = (_arbiter_energy(source, target, p2p, probe_f, selection, cfg)
                             / _arbiter_energy(source, target, corr.point_map, probe_f, selection, cfg))
            # and not worse in the selection's energy: the product alone kept a FAUST_r body
            # turned round (tr_reg_006 -> tr_reg_032 2.9 -> 54.2, forward_ratio 1.05), which the
            # curvature term of that energy sees
            take = arbiter_ratio < 1 - cfg.reverse_margin and forward_ratio < 1
        else:
            _, p2p_ts = reversed_map(target, source, corr.point_map, k)
            probe_r = _selection_probe(target, sel_r, cfg)
            cfg_r = _refine_config(cfg, sel_r)
            energy_ts = _energy(target, source, p2p_ts, probe_r, sel_r.descriptors, cfg_r)
            reverse_ratio = rev.energy["energy"] / energy_ts["energy"]
            product = forward_ratio * reverse_ratio
            take = forward_ratio < 1 and reverse_ratio < 1 and product < 1 - cfg.reverse_margin
            distortion_ratio = (_guard_distortion(source, target, p2p, cfg) / _guard_distortion(source, target, corr.point_map, cfg)
                                if take or cfg.reverse_guard is None else nan)
            if take and cfg.reverse_guard is not None:
                # the energy prefers a limb mirrored now and then (the veto's case): a reverse map
                # that stretches distances must win the energy by far
                take = distortion_ratio <= cfg.reverse_guard[0] or product < cfg.reverse_guard[1]
        check = {"kept": bool(take), "skipped": False, "hypothesis": rev.hypothesis, "forward_ratio": float(forward_ratio),
                 "reverse_ratio": float(reverse_ratio), "arbiter_ratio": float(arbiter_ratio),
                 "distortion_ratio": float(distortion_ratio),
                 "disagreement": _disagreement(source, target, p2p, corr.point_map, seed, 0.05)}
        if take:
            point_map = np.asarray(p2p, dtype=np.int64)
            lp, conf = _reported_pairs(source, target, point_map, selection)
    timings = {**corr.timings, **timer.t}
    if not take:
        return replace(corr, reverse=check, timings=timings)
    alternatives = [{**a, "name": f"reverse: {a['name']}"} for a in rev.alternatives]
    return replace(corr, point_map=point_map, fmap=C, landmark_pairs=lp, pair_confidence=conf,
                   hypothesis=f"reverse: {rev.hypothesis}", energy=energy, repairs=list(rev.repairs),
                   alternatives=alternatives, alternative_maps=_TurnedMaps(source, target, rev.alternative_maps),
                   score=rev.score, direction="reverse", reverse=check, timings=timings)


def _given_pairs(source: Shape, target: Shape, landmarks) -> np.ndarray:
    """User-given landmark pairs as a checked (p, 2) int64 array (source vertex, target vertex)."""
    pairs = np.asarray(landmarks, dtype=np.int64).reshape(-1, 2)
    if len(pairs) == 0:
        raise InvalidArgumentError("the landmark pair array is empty")
    for a, b in pairs:
        source.check_vertex(a, "source landmark")
        target.check_vertex(b, "target landmark")
    return pairs


def correspond(
    source: Shape,
    target: Shape,
    method: str = "zoomout",
    landmarks="auto",
    seed: int = 0,
    config: PipelineConfig | None = None,
) -> Correspondence:
    """Dense point-to-point map from ``source`` to ``target``.

    Parameters
    ----------
    source, target : Shape
    method : {"zoomout", "fast_zoomout", "icp", "fmap", "hkm"}
        Refinement of the chosen hypothesis: ZoomOut to ``k_final`` (default),
        the sampled fast ZoomOut, spectral ICP at ``k_verify``, none (the
        cheap map's own point map, ``k_verify``), or direct heat-kernel-map matching
        from the landmark pairs (paper Eq. 8; needs landmarks).
    landmarks : "auto", "none", "rank" or (p, 2) int array
        "auto": match landmarks and verify (recommended); "none": no
        landmarks; "rank": landmark i of the source with landmark i of the
        target (the paper's use, kept for comparison); an array: these
        (source vertex, target vertex) pairs, used as given (on decimated copies: their
        vertices nearest along the surface, ``PipelineConfig.given_snap``; ``landmark_pairs``
        then reports the given source vertices with their images).
    seed : int
    config : PipelineConfig, optional

    Returns
    -------
    Correspondence
        For the ZoomOut methods on meshes larger than ``coarse_factor * coarse_vertices``,
        the map is chosen on decimated copies and refined on the full meshes
        (``Correspondence.resolution``). The point map is smoothed last
        (:func:`smoothed_map`); ``fmap``, ``energy`` and ``score`` are those of the map before.
        With ``escalate`` set and a close call (:func:`close_call`), the map of a second run with
        those settings (``Correspondence.escalated``).

    Raises
    ------
    InvalidShapeError
        A mesh with no more than ``k_final`` vertices (the basis would not fit).
    InvalidArgumentError
        An unknown method, landmark mode or configuration value; landmark pairs out of range.
    """
    cfg = config or PipelineConfig()
    _check_config(cfg, method)
    corr = _correspond_checked(source, target, method, landmarks, seed, cfg)
    if cfg.escalate is None or not _escalates(corr):
        return corr
    again = correspond(source, target, method, landmarks, seed, config=_escalation_config(cfg))
    return replace(again, escalated=True, timings={**corr.timings, "escalate": again.seconds})


def _escalation_config(cfg: PipelineConfig) -> PipelineConfig:
    """The settings of the second run (``PipelineConfig.escalate``), which does not escalate again."""
    return PipelineConfig(**{**cfg.escalate, "escalate": None})


def _escalates(corr: Correspondence) -> bool:
    """Whether ``PipelineConfig.escalate`` computes the pair again: the choice was a close call."""
    return close_call(corr)


def _correspond_checked(source: Shape, target: Shape, method: str, landmarks, seed: int,
                        cfg: PipelineConfig) -> Correspondence:
    """:func:`correspond` after its settings were checked, without the escalation."""
    for shape, role in ((source, "source"), (target, "target")):
        if shape.n_vertices <= cfg.k_final:  # said here, not as a failed eigensolve deep inside
            raise InvalidShapeError(f"{shape.name or role}: {shape.n_vertices} vertices; a dense map needs more than "
                                    f"{cfg.k_final} (the {cfg.k_final} eigenfunctions of PipelineConfig.k_final)")
    timer = _Timer()
    if method in REVERSIBLE and cfg.coarse_vertices is not None:
        with timer("decimate"):
            cs, ct = decimated_copy(source, cfg), decimated_copy(target, cfg)
        if cs is not source or ct is not target:
            # one solve on each copy for its own use and the fine basis (unless it only starts it)
            if cfg.fine_basis == "two_grid" and not _copy_basis_is_start_only(cfg):
                k = _fine_k(source, target, cfg)
                with timer("spectra"):
                    for full, copy in ((source, cs), (target, ct)):
                        if copy is not full:
                            copy.eigenbasis(_fine_basis_size(copy, k))
            if cfg.copy_spectrum == "fine":
                with timer("spectra"):  # the full meshes' bases, solved now instead of in "fine"
                    cs, ct = coarse_copy(source, cfg), coarse_copy(target, cfg)
            given, pairs = landmarks, None
            if not isinstance(landmarks, str):  # the user's pairs, moved to the copies' vertices
                pairs = _given_pairs(source, target, landmarks)
                if cfg.given_snap == "surface":
                    snap = surface_snap
                else:
                    def snap(copy, full, vertices):
                        return _snap(copy, full, vertices, cfg.facing_neighbors)
                given = np.stack([snap(cs, source, pairs[:, 0]), snap(ct, target, pairs[:, 1])], axis=1)
            corr = _correspond(cs, ct, method, given, seed, copy_config(cfg), timer)
            with timer("fine"):
                C, point_map = _fine_map(source, target, cs, ct, corr.point_map, method, seed, cfg)
                point_map = np.asarray(point_map, dtype=np.int64)
                if len(corr.landmark_pairs):  # the user's own source vertices where pairs were given
                    src = pairs[: len(corr.landmark_pairs), 0] if pairs is not None else \
                        _snap(source, cs, corr.landmark_pairs[:, 0], cfg.facing_neighbors)
                    lp = np.stack([src, point_map[src]], axis=1)
                else:
                    lp = np.zeros((0, 2), np.int64)
            point_map, lp = _smooth_final(source, target, point_map, lp, cfg, timer)
            return replace(corr, point_map=point_map, fmap=C, landmark_pairs=lp, timings=dict(timer.t),
                           resolution=(cs.n_vertices, ct.n_vertices), alternative_maps=[])
    corr = _correspond(source, target, method, landmarks, seed, cfg, timer)
    point_map, lp = _smooth_final(source, target, corr.point_map, corr.landmark_pairs, cfg, timer)
    return replace(corr, point_map=point_map, landmark_pairs=lp, timings=dict(timer.t))


def _smooth_final(source: Shape, target: Shape, point_map, landmark_pairs, cfg: PipelineConfig, timer):
    """Step 10: the final map smoothed (:func:`smoothed_map`), and the landmark pairs' images
    read off it; both as given where ``smooth_iterations`` is 0."""
    if cfg.smooth_iterations == 0:
        return point_map, landmark_pairs
    with timer("smooth"):
        point_map = smoothed_map(source, target, point_map, cfg)
    if len(landmark_pairs):
        landmark_pairs = np.stack([landmark_pairs[:, 0], point_map[landmark_pairs[:, 0]]], axis=1)
    return point_map, landmark_pairs


def smoothed_map(source: Shape, target: Shape, point_map, config: PipelineConfig | None = None) -> np.ndarray:
    """The last step of :func:`correspond`: ``point_map`` (source -> target, full meshes) after
    ``smooth_iterations`` steps of :func:`ilc.smoothing.smooth_point_map` (unchanged where 0).
    For callers that run the steps themselves (the benchmarks)."""
    from .smoothing import smooth_point_map

    cfg = config or PipelineConfig()
    return smooth_point_map(source, target, point_map, cfg.smooth_iterations)


#: the fields of :class:`PipelineConfig` that name one of a few settings, with those settings
_CHOICES = (("polish", POLISHES), ("fine_basis", FINE_BASES), ("fine_search", FINE_SEARCHES),
            ("refine_sampling", REFINE_SAMPLINGS), ("given_snap", GIVEN_SNAPS), ("reorient_keep", REORIENT_KEEPS),
            ("reorient_stage", REORIENT_STAGES), ("copy_spectrum", COPY_SPECTRA))
#: the whole-number fields of :class:`PipelineConfig` checked up front, with their least and most
#: values (None: no most; ``sign_inits``: 2 ** sign_inits starts are screened)
_COUNTS = (("fine_steps", 1, None), ("polish_steps", 1, None), ("smooth_iterations", 0, None), ("sign_inits", 0, 8),
           ("sign_keep", 1, None))


def _check_config(cfg: PipelineConfig, method: str) -> None:
    """The :class:`InvalidArgumentError` of :func:`correspond` for a bad setting or method, raised
    before any work."""
    for name, choices in _CHOICES:
        value = getattr(cfg, name)
        if value not in choices:
            raise InvalidArgumentError(f"{name} must be one of {', '.join(choices)}, got {value!r}")
    for name, least, most in _COUNTS:
        value = getattr(cfg, name)
        if not isinstance(value, (int, np.integer)) or value < least or (most is not None and value > most):
            limits = f">= {least}" if most is None else f"from {least} to {most}"
            raise InvalidArgumentError(f"{name} must be a whole number {limits}, got {value!r}")
    if isinstance(cfg.reorient_forms, str) or not set(cfg.reorient_forms) <= {"sum", "product"}:
        raise InvalidArgumentError(f"reorient_forms must be a list of 'sum' and/or 'product', got {cfg.reorient_forms!r}")
    if not cfg.reorient_landmarks >= 0:
        raise InvalidArgumentError(f"reorient_landmarks must be >= 0, got {cfg.reorient_landmarks!r}")
    fill = cfg.recheck_fill
    if fill is not None and (isinstance(fill, bool) or not isinstance(fill, (int, float, np.number)) or not fill >= 0):
        raise InvalidArgumentError(f"recheck_fill must be None or a score margin >= 0, got {fill!r}")
    screen = cfg.sign_screen
    if (not isinstance(screen, (tuple, list)) or len(screen) != 2
            or not all(isinstance(x, (int, np.integer)) and x >= 1 for x in screen)):
        raise InvalidArgumentError(f"sign_screen must be (eigenfunctions, samples), two whole numbers >= 1, got {screen!r}")
    tie = cfg.turned_round_tiebreak
    if tie is not None and (not isinstance(tie, (tuple, list)) or len(tie) != 2
                            or not all(isinstance(x, (int, float, np.number)) for x in tie)
                            or not (tie[0] >= 0 and 0 <= tie[1] < 1)):
        raise InvalidArgumentError("turned_round_tiebreak must be None or (score margin >= 0, share of vertices "
                                   f"in [0, 1)), got {tie!r}")
    part = cfg.veto_partial
    if part is not None and (not isinstance(part, (tuple, list)) or len(part) != 3
                             or not all(isinstance(x, (int, float, np.number)) for x in part)
                             or not (0 < part[0] <= 1 and 0 <= part[1] <= 1 and part[2] >= 0)):
        raise InvalidArgumentError("veto_partial must be None or (distortion share in (0, 1], share of vertices "
                                   f"in [0, 1], turned-triangle ratio >= 0), got {part!r}")
    if cfg.escalate is not None:
        if not isinstance(cfg.escalate, dict):
            raise InvalidArgumentError(f"escalate must be None or a dict of PipelineConfig settings, got {cfg.escalate!r}")
        try:
            again = _escalation_config(cfg)
        except TypeError as e:
            raise InvalidArgumentError(f"escalate: {e}") from None
        _check_config(again, method)
    if method not in METHODS:
        raise InvalidArgumentError(f"method must be one of {', '.join(METHODS)}, got {method!r}")


def _correspond(source: Shape, target: Shape, method: str, landmarks, seed: int, cfg: PipelineConfig,
                timer) -> Correspondence:
    """Steps 1-7 of :func:`correspond` on the shapes as given."""
    sel = select_hypothesis(source, target, landmarks, seed, cfg, timer)
    corr = refine_map(source, target, sel, method, seed, cfg, timer)
    if cfg.reverse_check and isinstance(landmarks, str) and landmarks == "auto" and method in REVERSIBLE:
        corr = reverse_check(source, target, sel, corr, method, seed, cfg, timer=timer)
    return replace(corr, timings=dict(timer.t))
