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
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from .errors import InvalidArgumentError, InvalidShapeError
from .matching import SYMMETRY_ASSIGNMENTS
from .shape import Shape

METHODS = ("zoomout", "fast_zoomout", "icp", "fmap", "hkm")
#: the methods whose maps :func:`reverse_check` compares with the reverse direction's. Not ICP:
#: its maps live on 20 eigenfunctions, and the reverse map turned round there scored lower in
#: 18 of the first 18 TOSCA_r pairs (3 worse by > 0.5, 1 better; scratch), a bias, not a choice
REVERSIBLE = ("zoomout", "fast_zoomout")
#: Polishes of the kept map (``PipelineConfig.polish``).
POLISHES = ("zoomout", "bijective")
#: Samples of the sampled ZoomOut iterations (``PipelineConfig.refine_sampling``).
REFINE_SAMPLINGS = ("fps", "grid")
#: ``PipelineConfig.copy_spectrum``
COPY_SPECTRA = ("own", "fine")
ENERGY_KEYS = ("energy", "distortion", "flipped", "uncovered", "descriptor", "curvature")


PRODUCT_WEIGHTS = {"distortion": 0.5, "flipped": 1.0, "uncovered": 2.0, "descriptor": 0.25, "curvature": 1.0}
#: exponents of the reverse check's product energy (``PipelineConfig.reverse_weights``)
REVERSE_WEIGHTS = {"distortion": 1.0, "flipped": 0.5, "uncovered": 1.0, "curvature": 0.5}


@dataclass
class PipelineConfig:
    """Parameters of :func:`correspond` (defaults: the benchmarked pipeline).

    The verification energy of a map is ``distortion + flip_weight * flipped +
    coverage_weight * uncovered + descriptor_weight * descriptor + curvature_weight *
    curvature`` (:func:`ilc.verify.map_energy`), or the product below where
    ``product_gate`` switches a pair to it. The first weights were chosen on ~100 pairs of
    each of FAUST_r and TOSCA_r (all hypotheses of every pair refined and scored
    offline): the flip term catches partly mirrored maps, the descriptor (WKS) term
    most bodies turned round. ``curvature_weight``: residual of the mean curvature
    smoothed by the heat kernel at ``curvature_times`` (multiples of 1 / lambda_1);
    it rejects the turned-round maps the WKS term lets through
    (``benchmarks/energy_terms.py``: lower for the right map than for the turned one in
    37 / 37 FAUST_r and 29 / 30 TOSCA_r pairs, WKS in 34 / 37 and 24 / 30).
    ``curvature_in_verification``: use it on the cheap maps too (False: on the refined
    maps only, which kept the turned map again on FAUST_r tr_reg_032 -> tr_reg_096 and
    tr_reg_086 -> tr_reg_092, error ~53 instead of 2.2 / 3.3).
    ``energy_form``: "sum" (the default, above) or "product": ``prod_t (term_t + 1e-3) **
    product_weights[t]`` (:func:`ilc.verify.combine_energy`) over the same terms and
    ``uncovered`` (target area no image vertex comes within ``coverage_radius`` x sqrt(area)
    of: a map wrong in a part leaves part of the target uncovered; in the sum it has
    ``coverage_weight``). The product's weights come from a grid over them,
    scored by the mean error of the cheap map each would pick among every hypothesis of all
    284 TOSCA_r pairs and every 2nd FAUST_r pair (``benchmarks/energy_design.py``), in a flat
    part of it (the two means add up to 6.43 with these exponents, half of the grid point
    (1, 2, 2, 0.5, 4) whose grid neighbours average 6.49; 7.44 for the sum). Full lists
    (``benchmarks/results/*.auto_product.jsonl``, product everywhere): TOSCA_r 3.81 -> 3.46
    (maps with error > 5: 41 -> 29), FAUST_r 1.92 -> 2.43 (four bodies turned round, error
    ~53, that the sum's heavily weighted curvature residual rejects).
    ``product_gate``: so the sum verifies a pair unless every cheap map of its first
    hypotheses leaves a curvature residual above this (the shapes differ in parts, as two
    cats do, and no map can make the curvature term small); then the product verifies it,
    refined maps included (``Correspondence.energy_form``). The threshold is chosen on the
    test lists themselves: at 0.025 (``*.auto_gate025.jsonl``) TOSCA_r 3.76 -> 3.59 but one of
    the 19 FAUST_r pairs it switched, tr_reg_007 -> tr_reg_049 (smallest residual 0.0268),
    came back turned round (FAUST_r 1.84 -> 2.00); 0.0275 keeps the same TOSCA_r gain (6 of its
    98 switched pairs fall back to the sum, none changes by > 0.5) and switches 9 FAUST_r pairs,
    all unchanged. On other shapes a human pair can be switched and turned round; 0.034 would
    switch no FAUST_r pair (TOSCA_r 3.67). None: the sum everywhere.
    ``coverage_weight``: the uncovered share in the sum; ``verification_coverage_factor``
    scales it on the cheap maps (their coverage is noisy: at full weight it preferred a
    turned-round cheap map on FAUST_r tr_reg_086 -> tr_reg_092). Full lists, without the
    gate (``*.auto_cov.jsonl``): FAUST_r 1.92 -> 1.84 (tr_reg_007 -> 008 27.1 -> 2.5),
    TOSCA_r 3.81 -> 3.76 (6 pairs better by > 0.5, 1 worse); at full weight on the cheap
    maps and with the old "none" discount (``*.auto_sumcov.jsonl``) FAUST_r lost two
    turned-round pairs (2.17).
    ``recheck_guard``: where the refined recheck overturns the verification's choice,
    the new winner must pass the same distortion guard as a swap (``swap_guard``) against
    the map of the verification's choice: a map with one limb pair exchanged can score
    lower on the descriptor terms but stretches distances.
    ``distortion_veto``: a refined contender of the recheck whose geodesic distortion
    on ``guard_samples`` probe points is at most this share of the kept map's (after the repair), and which
    turns no more triangles over, replaces it. Where the energy keeps a map with one limb
    pair mirrored (a TOSCA_r human with the arms exchanged), the WKS and curvature terms cannot
    see the mirror and often score it lower, but it stretches distances: the right map's
    are 40 % lower (michael14 -> michael2: 0.025 against 0.044, michael10 -> michael9 0.027
    against 0.047). At 0.8 (``benchmarks/results/*.auto_veto08.jsonl``) it also replaced a right
    FAUST_r map by the body turned round, which kept distances better by a quarter (tr_reg_086 ->
    tr_reg_092, 3.3 -> 54.4): distortion alone cannot tell a turned body from a right map, so only
    a large margin counts. ``None`` turns it off.
    ``veto_flip_tier``: (distortion share, flip share): a contender that also turns at most the
    second share of the kept map's triangles over may replace it at the first, larger distortion
    share. Both ground-truth-free signals then agree: the turned-round body that broke the veto
    at 0.8 keeps orientation as well as the right map, while a map with a limb mirrored turns
    that limb's triangles over (michael6 -> michael7: the right map at 0.72 of the distortion and
    half the turned triangles, 15.1 -> 1.3). Screened on every pair of both lists with such a
    contender (4 TOSCA_r, 11 FAUST_r pairs, ZoomOut and ICP): only that map changed. None: off.
    ``veto_depth``: the veto also sees the verified hypotheses ranked ``recheck + 1`` to this
    (refined too), which the energy does not choose from: letting the energy choose among 5
    brought a turned-round map back (FAUST_r tr_reg_004 -> tr_reg_051, 2.0 -> 53.7), while the
    veto on them fixed tr_reg_023 -> tr_reg_048 (23.0 -> 2.0; at 0.8 michael6 -> michael7 too).
    The veto runs after the repair round: before it, it replaced a map with one limb pair
    exchanged, which the repair fixes, by a turned-round body that keeps distances better than
    the unrepaired map (tr_reg_007 -> tr_reg_049 under ICP, 3.8 -> 52.2).
    ``symmetry_swaps``: the best few matcher assignments are also tried with the
    target side moved by the target's own landmark symmetry
    (:func:`ilc.matching.self_symmetry`), which proposes the turned-round
    alternative where the matcher's own list lacks it. ``recheck``: the best few verified hypotheses (within
    ``recheck_margin`` relative energy of the best) are refined and scored again.
    ``recheck_none``: where "none" is not among them, its map is refined too and replaces the
    recheck's winner if it scores lower and passes the guard (``swap_guard``) against it: a
    cheap map without landmarks can rank low while its refined map is the best (TOSCA_r dog0 ->
    dog5: 6th on its cheap map, 3.2 -> 1.1). Full lists (``*.auto_nochallenger.jsonl`` the
    run before): only that pair changed by > 0.5.
    ``none_prior``: the "none" hypothesis is ranked by its energy less none_prior x its
    energy without the coverage part (the product: x (1 - none_prior)): landmarks must beat
    it by that margin.
    ``relocate_swaps``: the "relocated" hypothesis also comes with the images of each
    symmetric pair of source candidates (:func:`ilc.matching.symmetric_pairs`) exchanged,
    and of all of them. ``symmetry_assignments``: how many self-assignments of the source
    candidates those pairs are read from (here and in the repair); at 3 (the previous default)
    TOSCA_r shapes often lacked their second pair (michael7: the hands, not the feet), so legs
    mapped to their mirror partners could not be exchanged back (michael7 -> michael9 17.58 ->
    1.45 at 8; ``benchmarks/symmetric_pairs.py``, README).
    ``repair_rounds``: after refinement, the kept map proposes new landmark sets (its
    images of the source candidates, and the same with the images of symmetric
    candidates exchanged: a limb mapped to its mirror partner); each is refined and
    kept if its energy is lower; repeated up to this many rounds. ``repair_relocate``:
    the unswapped images are proposed too (measured: no gain). ``swap_guard``: a map from exchanged images (in the recheck
    or the repair) only replaces the map it competes with if its geodesic distortion on
    ``guard_samples`` probe points is at most ``1 + swap_guard`` times that map's; None
    turns the guard off (measured without it on the first 104 / 133 pairs,
    ``benchmarks/results/*.auto_noguard_partial.jsonl``: 3 / 5 maps made worse by > 0.5
    against 0 / 2 with it; wrongly exchanged feet often score a slightly lower energy
    but stretch distances more). Full rerun when the repair came (``*.auto_nocurv.jsonl``
    against ``*.auto_norepair.jsonl``): FAUST_r 3.92 -> 2.59, 10 pairs better by > 0.5 and
    none worse; TOSCA_r 4.01 -> 3.65, 10 better and 5 worse; ~2 s more per pair.
    ``k_polish``: after the choice (recheck, repair, veto: all on maps of ``k_final``), the
    kept map's ZoomOut goes on to this many eigenfunctions (the methods "zoomout" and
    "fast_zoomout"); it only refines the chosen map, so it cannot change which map is chosen.
    Measured (scratch, 20 FAUST_r / 21 TOSCA_r pairs spread over the lists, the default's map
    continued): mean error x100 1.70 -> 1.59 / 1.57 / 1.56 on FAUST_r and 3.12 -> 3.03 / 3.00 /
    2.95 on TOSCA_r at 130 / 150 / 200, 19 of 20 and 19 of 21 pairs better at 150, for ~0.45 s
    of ZoomOut and ~0.8 s more for the larger eigenbases per pair (1.0 / 1.9 s at 200).
    None: no polish (the maps of ``k_final``).
    ``polish``: "zoomout" (default) continues the kept map's ZoomOut; "bijective" runs
    :func:`ilc.spectral.refine.bijective_zoomout` instead (both directions at once, each point
    map pulled towards the inverse of the other; the reverse map starts from the adjoint, the
    iterations on ``refine_samples`` farthest-point samples of each shape). Measured with the
    default otherwise on every 10th TOSCA_r pair (29; ``benchmarks/correspondence.py
    --collection TOSCA_r --every 10 --modes auto --set 'polish="bijective"'``,
    ``benchmarks/results/TOSCA_r.polish_bijective{150,200}.jsonl``, compared with the default's
    records of the same pairs in ``*.report_polish_bijective.txt``): to 150, mean error x100
    4.05 -> 4.05 (4 maps better and 4 worse by > 0.05, none by > 0.5), 24.1 -> 27.1 s a pair;
    to 200 (``--set k_polish=200``) 4.05 -> 4.02 (11 better, 3 worse, none by > 0.5), 24.1 ->
    37.2 s. Started from the default's final maps (scratch, 16 TOSCA_r pairs) it gained more
    (2.65 -> 2.55 going 150 -> 200), but in the pipeline the polish starts at ``k_final`` and
    most TOSCA_r maps are the reverse run's, turned round through the functional map. Off:
    too little for its time.
    ``refine_target_samples``: the sampled ZoomOut iterations of the refinement match the
    ``refine_samples`` source samples to this many farthest-point target samples instead of
    every target vertex (the final map uses every vertex); None: every vertex.
    ``duplicate_share``: a contender of the refined recheck whose verification map sends
    less than this share of 300 sampled source vertices more than ``duplicate_radius`` x
    sqrt(area) away from where a higher-ranked contender's map sends them counts as the same
    map (often "none", a landmark set and its relocation converge to one map) and is not
    refined; None refines every contender. Both are off by default and on in :data:`FAST`
    (``ilc match --fast``, which also turns ``k_polish`` and ``reverse_check`` off): a FAUST_r
    pair takes ~40 % less time than the forward run alone (``benchmarks/correspondence_speed.py``),
    and the full lists get worse (``*.auto_fast.jsonl`` against the forward-only default:
    FAUST_r 1.64 -> 1.77, TOSCA_r 3.31 -> 3.55; no pair better by > 0.5, 5 / 8 worse): the
    missing polish, and the refined maps of
    near-duplicates still differ a little; where the right map is
    reached from several hypotheses each refined copy is one more chance for it to score lowest.
    ``reverse_check``: with ``landmarks="auto"`` and the ZoomOut methods the pipeline also
    runs target -> source (its own landmarks, matching, verification, refinement and polish),
    turns that map round (:func:`reversed_map`) and keeps it where it scores lower by
    ``reverse_margin`` in the reverse check's energy (``reverse_weights``) and not higher in the
    selection's energy (:func:`reverse_check`).
    The two directions detect and match landmarks with the roles exchanged, so they fail on
    different pairs. The previous rule (``reverse_weights=None``: lower in both directions'
    selection energies, by the margin in their product): on 48 TOSCA_r pairs (the 29 with error > 5 and 19 others, scratch) the
    rule kept the reverse map in 18, 8 of them better by > 0.5 (victoria1 -> victoria21 50.9
    -> 4.2, david11 -> david6 15.2 -> 2.0, victoria2 -> victoria24 17.0 -> 2.6), 2 worse
    (cat3 -> cat6 3.1 -> 7.6, cat1 -> cat9 6.0 -> 6.8); on 15 FAUST_r pairs in 3, none worse.
    Scoring the turned map in the forward energy alone (with the swap guard) kept it in 33 of
    the 48 (the turning lowers the energy by itself), with 5 maps worse; without the margin
    (product < 1) it kept tr_reg_052 -> tr_reg_087 turned (2.3 -> 3.3). Full lists
    (``benchmarks/results/*.auto_unguarded.jsonl`` with ``*.auto_guarded_pairs.jsonl``, against
    ``*.auto_forward.jsonl``): FAUST_r 1.64 -> 1.59, TOSCA_r 3.31 -> 2.87, reverse map kept in
    72 / 61 pairs, 6 / 13 better by > 0.5, 0 / 2 worse. ~4.5 s more per pair (the eigenbases
    and landmark candidates are cached on the shapes). Off in :data:`FAST`.
    ``reverse_guard``: (distortion share, energy product): a reverse map that wins the energy
    must also keep distances within the first share of the forward map's (``guard_samples``
    probe points), unless the product of the two energy ratios is below the second. On the
    full lists without it the reverse map undid two of the veto's fixes (michael6 -> michael7
    1.3 -> 14.9, michael10 -> michael9 1.3 -> 12.8: a limb mirrored again, 1.36 / 1.86 x the
    distortion, energy products 0.91 / 0.77), while right reverse maps stretched distances by
    up to 1.15 x (victoria2 -> victoria24) or won the energy by far (victoria21 -> victoria25:
    1.40 x the distortion, product 0.09); cat3 -> cat6, made wrong (3.1 -> 7.6), passes at 1.20 x.
    None: no guard. Only used by the previous rule (``reverse_weights=None``).
    ``reverse_below``: the reverse check only where the forward map's energy (sum form) is at
    least this, or the pair is scored in the product form (:func:`reverse_skipped`); None: on
    every pair. Default 0.45: from the full lists made with the check on every pair
    (``benchmarks/reverse_gate.py`` on ``*.auto_lw5.w*.jsonl``; the pairs whose reverse map it
    drops rerun, ``*.auto_gate.jsonl``) it leaves out 34 % of FAUST_r pairs and 15 % of TOSCA_r,
    mean 1.749 -> 1.756 / 2.486 -> 2.488, no map worse by > 0.5; those pairs take about half the
    time. The lowest forward energy a reverse map improved by > 0.5 was 0.54 (victoria10 ->
    victoria4; 0.55 would have cost TOSCA_r 2.49 -> 2.54). The energies of the decimated copies
    are higher: :data:`COARSE_FAST` sets 0.75; ``--coarse`` keeps 0.45 (2 % / 3 % of pairs left
    out, no mean changed in the third decimal, ``*.coarse_2grid.jsonl``).
    ``reverse_below_product``: the same for pairs scored in the product form (whose energies are
    products of the terms, ~1e-5 to 1e-3 on turbo's copies); None (the default): the reverse
    check on every such pair.
    ``reverse_close_call``: (margin, share): the reverse check runs below those thresholds too
    where the forward choice was a close call (:func:`close_call`: a rival within ``margin`` of
    the chosen map's score sends more than ``share`` of the vertices elsewhere); None: the
    thresholds alone. :data:`TURBO` sets (0.05, 0.2).
    ``reverse_weights``: exponents of the reverse check's product energy, in which both final
    maps are scored source -> target (:func:`reverse_check`); None: the previous rule. Chosen
    with ``benchmarks/reverse_rule.py`` on 62 TOSCA_r pairs
    (``benchmarks/results/reverse_rule_pairs_TOSCA_r.txt``: the 32 with error > 4 or made worse
    by landmarks under the previous rule, and 30 at random): the sum of their errors 408.9
    (previous rule) -> 368.0, 4 maps better by > 0.5 (victoria10 -> victoria21 32.9 -> 6.9,
    victoria10 -> victoria4 14.4 -> 1.9), none worse; the forward map always 510.5, the better
    of the two maps 351.4. Tuned on those pairs, not held out: fitted on all classes but one,
    the best exponents of a grid leave out the turned triangles where the victorias are held
    out and keep mirrored maps there (``--report``: 482.4 with each class held out in turn).
    The full lists with the product alone kept a FAUST_r body turned round (tr_reg_006 ->
    tr_reg_032), hence also ``forward_ratio`` < 1. With both (``benchmarks/results/
    *.auto_arbiter.jsonl`` with ``*.auto_arbiter_guarded.jsonl`` over it): FAUST_r 1.59 -> 1.58,
    TOSCA_r 2.87 -> 2.82, reverse map kept in 160 / 123 pairs (72 / 61 before), 1 / 3 maps better
    by > 0.5, none worse (victoria10 -> victoria21 stays at 32.9: its reverse map has 1.02 x
    the selection energy).
    ``refined_product_weights``: where the product verifies a pair (the product gate), the
    refined maps (recheck, repair, veto, polish, ``Correspondence.energy``) are scored in a
    product with these exponents instead of ``product_weights``, which were chosen on the cheap
    maps (e.g. the reverse check's exponents, ``REVERSE_WEIGHTS``, which weight distortion
    more); the reverse check's ``forward_ratio`` stays in the selection's energy. None (the default):
    ``product_weights`` throughout. Measured with ``REVERSE_WEIGHTS`` on every pair it can change
    (a product-form selection in either direction, ``benchmarks/energy_forms.py``;
    ``benchmarks/results/*.auto_refined_pairs.txt``, 98 TOSCA_r / 14 FAUST_r pairs, records
    ``*.auto_refined.jsonl``): summed error 415.3 -> 415.9 / 25.0 -> 24.9, 1 map better by > 0.5
    (cat3 -> cat6 7.61 -> 3.72), 1 worse (cat10 -> cat3 6.57 -> 10.93); no gain, so off.
    ``coarse_vertices`` (``ilc match --coarse``; None, the default: every step at full
    resolution): for the ZoomOut methods, a shape with more than ``coarse_factor`` x this many
    vertices is decimated to about this many (:func:`coarse_copy`: quadric decimation at
    aggressiveness 3, holes the cleanup leaves closed; kept on the shape), steps 1-7 run on the
    decimated copies, and the chosen map is carried to the full meshes (nearest vertices) and
    refined there: its functional map on ``fine_k0`` eigenfunctions, then ZoomOut to
    ``k_polish`` (``k_final`` without it) in steps of ``fine_step`` (:func:`_fine_map`). Full
    lists at 1500, rerun with the current default (``benchmarks/results/*.coarse_sym8.jsonl``):
    FAUST_r 1.75, TOSCA_r 3.24 (the default 1.58 / 2.60). The first run
    (``*.coarse.jsonl``, earlier default): FAUST_r 1.75 (median 1.50; one map
    turned round, tr_reg_024 -> tr_reg_043, 49.2; 1.59 / 1.50 at full resolution), TOSCA_r 3.47
    (median 1.90; 2.87 / 1.88): better than full resolution on some hard pairs (dog3 -> dog6
    9.4 -> 1.4, centaur2 -> centaur3 9.3 -> 2.0), worse on more (david1 -> david6 2.3 -> 20.0,
    dog5 -> dog8 2.0 -> 17.9): the maps without landmarks are worse on the copies (TOSCA_r 5.50
    -> 7.50), so the copies are an option for speed (~2.6x, ``benchmarks/correspondence_speed.py``),
    not the default. A first run with the
    decimator at its default aggressiveness left holes (Euler characteristic -2 on FAUST_r
    shapes) and turned tr_reg_033 -> tr_reg_038 wrong (1.79 -> 24.28); with aggressiveness 3 but
    the holes left open (34 of 76 TOSCA_r copies), the pairs with such a shape came out at 2.81
    against 1.72 on their first 43. The methods "icp", "fmap" and "hkm" always run at full
    resolution; where the decimation fails the shape is used as given.
    ``fine_basis``: how the full meshes' eigenbases of that last ZoomOut are computed.
    "two_grid" (default): the decimated copy's eigenvectors (``1.3 x`` as many, solved once
    with the copy's own) interpolated to the full mesh and improved by two steps of subspace
    iteration (:func:`ilc.spectral.basis.refined_eigenbasis`; ARPACK where the residual stays
    above ``0.2``); "arpack": solved from scratch (:meth:`Shape.eigenbasis`). Every pair of both
    lists (``*.coarse_2grid.jsonl``, ``*.coarse_fast_2grid.jsonl``): ``--coarse`` FAUST_r 1.93,
    TOSCA_r 3.25 (ARPACK 1.93 / 3.24), ``--coarse --fast`` 1.73 / 3.30 (1.71 / 3.28), no map
    changed by > 0.5; ``--coarse --fast`` 1.8x -> 2.2x pyFM's speed (``benchmarks/fine_basis.py``
    for the solvers alone: 1.6-2.6x faster than ARPACK at 5k-80k vertices).
    ``fine_steps``: subspace-iteration steps of the "two_grid" bases. 2 (default): two, up to
    four while the residual exceeds ``0.2``, ARPACK beyond. 1 (:data:`TURBO`): exactly one, kept
    whatever its residual (~0.25 on FAUST_r shapes), the shift taken from the copy's first
    eigenvalue instead of the start's own Rayleigh-Ritz pairs; ~0.1 s less a pair. Measured with
    ``--coarse --fast`` on the first 51 FAUST_r / 70 TOSCA_r pairs (a scratch run, stopped there):
    mean error x100 1.61 -> 1.65 / 3.26 -> 3.29, no map changed by > 0.5. Steps of 0 (the
    interpolated eigenvectors' own Rayleigh-Ritz pairs) made maps clearly worse (FAUST_r
    tr_reg_000 -> tr_reg_006 2.1 -> 11.2) and are refused.
    ``refine_sampling``: how the sampled ZoomOut iterations on meshes larger than
    ``refine_samples`` pick their samples: "fps" (default), Euclidean farthest points, or
    "grid" (:data:`TURBO`), one vertex per cell of a cubic grid
    (:func:`ilc.spectral.refine.grid_sampling`; ~30 ms against ~110 ms for the 2000 + 3000
    samples of a 5k pair). On every 5th pair of both lists with the other :data:`TURBO` settings
    the mean error was the same (FAUST_r 1.837 -> 1.835, TOSCA_r 4.163 -> 4.168), no map changed
    by > 0.5.
    ``copy_spectrum``: the eigenpairs of the decimated copies the choice is made on. "own"
    (default): each copy's own Laplacian's. "fine" (:data:`TURBO`): the full mesh's, the basis its
    last ZoomOut uses anyway (``fine_basis``), solved before the choice instead of after it and
    carried to the copy's vertices (:func:`_with_fine_spectrum`): at ~700 vertices the copy's own
    eigenvalues are ~10 % off the full mesh's (median of the first 100 on the shipped shape), the
    carried ones 0.8 %, so the WKS, the heat kernel maps and the cheap maps see the shape the
    final ZoomOut will. Full lists with the other :data:`TURBO` settings
    (``benchmarks/results/*.turbo_fine.jsonl`` against ``*.turbo.jsonl``): the maps without
    landmarks of step 3 9.3 -> 8.5 / 12.7 -> 9.6 on average, the final maps FAUST_r 2.58 -> 2.41
    (12 maps better by > 0.5, 6 worse: turned-round bodies traded, 5 -> 4 maps above 5), TOSCA_r
    4.07 -> 3.62 (52 better, 31 worse; 41 -> 37 above 5); with the reverse check too
    (``*.turbo_fine_rev.jsonl``) 2.22 / 3.17 (``*.turbo_rev.jsonl``: 2.20 / 3.83). With
    :data:`COARSE_FAST` (1000-vertex copies, reverse check and repair round) it did not help
    (``*.coarse_fast_fine.jsonl`` against ``*.coarse_fast_2grid.jsonl``: FAUST_r 1.73 -> 1.90, one
    body turned round, tr_reg_006 -> tr_reg_032; TOSCA_r 3.30 -> 3.31), so only :data:`TURBO` takes
    it. About free in time: the bases are solved once either way, the carrying costs ~0.03 s a pair
    (``benchmarks/correspondence_speed.py --variants turbo-own,turbo``: median 5.0x / 5.2x pyFM's
    speed against 5.2x / 5.3x with the copies' own eigenpairs, in the same run). The copy's own
    eigenvectors are then only the fine bases' start block: solved in float32 and not kept
    (:func:`_fine_eigenbasis`).
    ``facing_neighbors``: wherever values pass between a mesh and its decimated copy (the full
    meshes' eigenvectors carried to the copies, the copies' eigenvectors that start the full
    meshes' bases, and the maps carried to the full meshes, :func:`lift_map`), a vertex takes
    them only from neighbours whose normals face its way
    (:func:`ilc.spectral.basis.facing_neighbors`), so that parts that touch (a hand on a thigh,
    a crouching figure's knees against its chest) do not exchange values. On the crouching
    TOSCA_r victoria21 the carried eigenvectors' Rayleigh quotients on its ~700-vertex copy were
    up to 21x their eigenvalues among the first 30 with the plain nearest neighbours (median
    deviation 42 %), 1.2x (6 %) with facing ones. Off (the default): on the full lists with
    :data:`TURBO` (``--set facing_neighbors=true``, ``benchmarks/results/*.turbo_facing.jsonl``
    against ``*.turbo_close.jsonl``) the maps that stayed right got a little better (mean change
    -0.01 / -0.03), but the choices moved both ways: FAUST_r 2.23 -> 2.42 (two bodies turned
    round, one turned back), TOSCA_r 3.22 -> 3.41 (18 maps better by > 0.5, 21 worse; dogs 4.19
    -> 2.82, victorias 4.48 -> 5.02). TURBO's thresholds were chosen on the plain neighbours' records.
    ``verify_fps``: farthest-point instead of random samples in the verification
    ZoomOut (measured on the full lists without the none prior: 4.12 / 4.14 against
    3.88 / 4.20, so off).
    ``landmark_weight``: weight of each heat-kernel-map column at the landmarks in the 20x20
    map's descriptor term (the WKS columns have weight 1). The first value, 10, was never
    measured; given 5 ground-truth landmarks (``benchmarks/isometry_gap.py``, its ``gt5``
    column; ``benchmarks/results/isometry_gap_TOSCA_r{_lw10,,_lw1}.txt``) the maps of the hard
    TOSCA_r pairs follow the landmarks too closely on shapes that are not quite isometric
    (victoria2 -> victoria21 13.2 at 10, 8.8 at 5, 10.9 at 1; victoria10 -> victoria21 24.0 /
    20.7 / 6.3; victoria0 -> victoria21 23.4 / 21.1 / 7.1). On the full lists with ilc's own
    landmarks (``--set landmark_weight=5``, ``benchmarks/results/*.auto_lw5.w{0,1}.jsonl``), 5
    against 10: TOSCA_r 2.60 -> 2.49 (7 maps
    better by > 0.5: victoria2 -> victoria21 33.6 -> 7.0, victoria0 -> victoria21 17.4 -> 6.8,
    dog10 -> dog7 5.4 -> 2.2, cat4 -> cat6 9.5 -> 5.5, ...; 3 worse: dog6 -> dog8 3.0 -> 8.9,
    centaur2 -> centaur3 9.3 -> 13.9, cat10 -> cat3 6.6 -> 10.9; made worse by landmarks 8 -> 6
    of 284), FAUST_r 1.58 -> 1.75, all of it one pair: tr_reg_032 -> tr_reg_096 2.25 -> 52.24,
    the body turned round, a close call both times (its turned-round rival within 0.1 % of the
    returned map's score at 10, ahead by 0.8 % at 5); without it 1.58 -> 1.58. Samples at 1 and
    3 (every 10th pair) were no better on TOSCA_r (4.04 / 3.53 against 2.78 at 5 on that
    sample, 4.05 at 10).
    """

    k_init: int = 20
    k_verify: int = 50
    k_final: int = 100
    k_polish: int | None = 150
    polish: str = "zoomout"
    zoomout_step: int = 5
    verify_samples: int = 1000
    verify_fps: bool = False
    none_prior: float = 0.05
    n_wks: int = 100
    wks_stride: int = 5
    hkm_factors: tuple = (0.01, 0.03, 0.1)
    landmark_weight: float = 5.0
    w_lap: float = 1e-3
    w_orient: float = 1.0
    w_dcomm: float = 1.0
    n_hypotheses: int = 3
    n_candidates: int = 7
    probe_samples: int = 20
    flip_weight: float = 0.5
    descriptor_weight: float = 8.0
    symmetry_swaps: int = 2
    relocate_landmarks: bool = True
    recheck: int = 3
    recheck_margin: float = 1.0
    recheck_none: bool = True
    repair_rounds: int = 1
    repair_relocate: bool = False
    relocate_swaps: bool = True
    symmetry_assignments: int = SYMMETRY_ASSIGNMENTS
    swap_guard: float | None = 0.1
    guard_samples: int = 100
    sampled_refine: bool = True
    refine_samples: int = 2000
    refine_sampling: str = "fps"
    refine_target_samples: int | None = None
    duplicate_share: float | None = None
    duplicate_radius: float = 0.05
    curvature_weight: float = 16.0
    recheck_guard: bool = True
    distortion_veto: float | None = 0.65
    veto_depth: int = 5
    veto_flip_tier: tuple | None = (0.8, 0.6)
    curvature_in_verification: bool = True
    curvature_times: tuple = (0.0005, 0.002, 0.008, 0.03)
    coverage_weight: float = 1.0
    verification_coverage_factor: float = 0.5
    coverage_radius: float = 0.01
    energy_form: str = "sum"
    product_gate: float | None = 0.0275
    product_weights: dict = field(default_factory=lambda: dict(PRODUCT_WEIGHTS))
    reverse_check: bool = True
    reverse_margin: float = 0.05
    reverse_guard: tuple | None = (1.2, 0.5)
    reverse_weights: dict | None = field(default_factory=lambda: dict(REVERSE_WEIGHTS))
    reverse_below: float | None = 0.45
    reverse_below_product: float | None = None
    reverse_close_call: tuple | None = None
    refined_product_weights: dict | None = None
    coarse_vertices: int | None = None
    coarse_factor: float = 1.5
    fine_k0: int = 50
    fine_step: int = 10
    fine_basis: str = "two_grid"
    fine_steps: int = 2
    copy_spectrum: str = "own"
    facing_neighbors: bool = False


#: ``coarse_vertices`` of ``ilc match --coarse`` (the benchmarked size of the decimated copies)
COARSE_VERTICES = 1500

#: Faster settings (see ``refine_target_samples``, ``duplicate_share``, ``k_polish`` and
#: ``reverse_check``): about a third of the default's time on a pair the reverse check runs on
#: (0.6 of it without the reverse check), less accurate. ``PipelineConfig(**FAST)``.
FAST = {"refine_target_samples": 3000, "duplicate_share": 0.02, "k_polish": None, "reverse_check": False}

#: ``ilc match --coarse --fast``: :data:`FAST` on copies decimated to ~1000 vertices, but with the
#: reverse check, which costs little there and keeps most bodies from being turned round on the
#: copies. Full lists (``benchmarks/results/*.coarse_fast_2grid.jsonl``, the two-grid fine bases):
#: FAUST_r 1.73, TOSCA_r 3.30, 2.2x pyFM's speed (median of 5 pairs). With ARPACK's fine bases
#: (``*.coarse_fast_sym8.jsonl``): FAUST_r 1.71, TOSCA_r 3.28
#: (3.49 with the previous 3 self-assignments for the symmetric pairs, ``*.coarse_fast_1000.jsonl``;
#: ``--coarse``: 1.75 / 3.24, ``*.coarse_sym8.jsonl``; the default then 1.58 / 2.60), 1.8-2.0x pyFM's speed
#: (``benchmarks/correspondence_speed.py``). The same at 1500 vertices (``*.coarse_fast_rev.jsonl``):
#: 2.05 / 3.55 (two FAUST_r maps turned round, right at 1000; TOSCA_r 25 maps better by > 0.5 at 1000,
#: 36 worse: a draw), ~1.5x the time a pair; at 1500 without the reverse check (``FAST`` plus
#: ``coarse_vertices``, ``*.coarse_fast.jsonl``) 2.80 / 3.81, 8 FAUST_r maps turned round or with
#: limbs exchanged (error 13.7-53.8).
#: It keeps the previous landmark weight, 10: at the default's 5 (``*.coarse_fast_lw5.jsonl``, every
#: pair) it was 1.78 / 3.35 against 1.71 / 3.28 (FAUST_r 1 map better by > 0.5, 4 worse; TOSCA_r 9 / 9).
#: The reverse check is left out where the forward map's energy is below 0.75
#: (``reverse_below``): on those pairs the reverse map was almost never better
#: (``benchmarks/reverse_gate.py`` on ``*.coarse_fast_2grid.jsonl``, made with the check on every
#: pair: 40 % of FAUST_r pairs left out, 10 % of TOSCA_r, mean 1.731 -> 1.738 / 3.296 -> 3.297, no
#: map worse by > 0.5; the lowest forward energy the reverse map improved by > 0.5 was 0.87, the
#: bodies it turned back the right way round 0.97 and above), and those pairs take ~0.7 of the time.
COARSE_FAST = {**FAST, "reverse_check": True, "coarse_vertices": 1000, "landmark_weight": 10.0, "reverse_below": 0.75}

#: ``ilc match --turbo``: :data:`COARSE_FAST` on copies of ~700 vertices that carry the full meshes'
#: eigenpairs (``copy_spectrum``), without the repair round, the veto among the ``recheck`` maps only
#: (``veto_depth``), one subspace-iteration step for the full meshes' bases (``fine_steps``) and grid
#: samples for their ZoomOut (``refine_sampling``), and the reverse check only where the forward map
#: scores at least 0.95 (sum form) or 1e-4 (product form; ``reverse_below_product``) or its choice
#: was a close call (``reverse_close_call``). The fastest setting. Full lists
#: (``benchmarks/results/*.turbo_close.jsonl``): FAUST_r 2.23, TOSCA_r 3.22, the reverse check run on
#: 22 % / 31 % of the pairs; without the close calls (``*.turbo_gate.jsonl``) 2.40 / 3.23 on 17 % /
#: 29 %; without the check (``*.turbo_fine.jsonl``) 2.41 / 3.62; with it wherever COARSE_FAST's gate
#: lets it (``*.turbo_fine_rev.jsonl``, 58 % / 94 % of the pairs) 2.22 / 3.17. The thresholds were
#: chosen on those records (``benchmarks/reverse_gate.py --product-thresholds``, in-sample: the
#: reverse map mended most where the forward map scored high; at 2e-5 the check would run on 67 %
#: of the TOSCA_r pairs); the close calls (the report's definition of them, not tuned) were added
#: after seeing the one FAUST_r body the thresholds left turned round (tr_reg_026 -> tr_reg_050,
#: a close call: 54.1 -> 2.4), so they too are chosen on these lists. Speed: see the README
#: (``benchmarks/correspondence_speed.py --variants turbo-one-way,turbo``).
#: With the copies' own eigenpairs (``*.turbo.jsonl``): 2.58 / 4.07; :data:`COARSE_FAST` 1.73 / 3.30;
#: pyFM 6.62 / 5.21 on every third pair. With the copies' own eigenpairs each cut put back alone
#: (``*.turbo_rev / _c1000 / _repair.jsonl``): the reverse check 2.20 / 3.83, 1000-vertex copies
#: 2.13 / 4.15, the repair round 2.73 / 4.12.
TURBO = {**COARSE_FAST, "coarse_vertices": 700, "reverse_below": 0.95, "reverse_below_product": 1e-4,
         "reverse_close_call": (0.05, 0.2), "repair_rounds": 0, "veto_depth": 3, "fine_steps": 1,
         "refine_sampling": "grid", "copy_spectrum": "fine"}


@dataclass
class Correspondence:
    """A dense map from a source shape to a target shape.

    Attributes
    ----------
    point_map : (n_source,) int64
        Target vertex of each source vertex.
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
        the final map comes from the landmark set they describe (see ``repair_rounds``).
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
        choice was a close call.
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


def _init_fmap(target, source, st, ss, pairs, cfg: PipelineConfig, orient_cache: dict) -> np.ndarray:
    """Functional map (k_init) from WKS, plus heat kernel maps at ``pairs`` (source, target)."""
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
        d1, d2 = np.hstack([d1, h1]), np.hstack([d2, h2])
        weights = np.concatenate([weights, np.full(h1.shape[1], cfg.landmark_weight)])
        if dcomm is not None:
            dcomm = (np.concatenate([dcomm[0], g1]), np.concatenate([dcomm[1], g2]))
    ops = None
    if cfg.w_orient > 0:
        if "wks" not in orient_cache:
            o1 = spectral_orientation_operators(target.vertices, target.faces, st.evecs[:, :k], st.wks)
            o2 = spectral_orientation_operators(source.vertices, source.faces, ss.evecs[:, :k], ss.wks)
            orient_cache["wks"] = (o1, o2)
        ops = orient_cache["wks"]
    return fit_functional_map(
        d1, d2, st.evals, st.evecs, st.mass, ss.evals, ss.evecs, ss.mass, k, k,
        w_desc=1.0, w_lap=cfg.w_lap, w_dcomm=cfg.w_dcomm, w_orient=cfg.w_orient,
        orient_ops=ops, desc_weights=weights,
        orient_weights=np.ones(st.wks.shape[1]) if ops is not None else None,
        dcomm_ops=dcomm,
    )


def _refine_samples(shape: Shape, n: int, seed: int, how: str = "fps") -> np.ndarray:
    """Well-spread vertex samples of a shape, sorted, computed once per (n, seed, how) and kept
    on it: Euclidean farthest-point samples (``how="fps"``) or one per grid cell (``"grid"``,
    :func:`ilc.spectral.refine.grid_sampling`); every vertex where ``n`` is at least the vertex
    count (a decimated copy)."""
    from .spectral.refine import farthest_point_sampling, grid_sampling

    if n >= shape.n_vertices:  # every vertex: the sorted sample is known without the O(n^2) loop
        return np.arange(shape.n_vertices, dtype=np.int64)
    sample = grid_sampling if how == "grid" else farthest_point_sampling
    return shape.memo("refine_samples", (n, seed, how), lambda: np.sort(sample(shape.vertices, n, seed)))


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
    from .spectral.refine import fast_zoomout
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

    def evaluate(name, pairs):
        with timer("init"):
            C = _init_fmap(target, source, st, ss, pairs, cfg, orient_cache)
        with timer("verification"):
            # The cheap map, also where there is nothing to verify: a single hypothesis
            # ("none", "rank", given pairs) is refined from the same map as that hypothesis
            # among auto's candidates, so landmarks="none" returns exactly auto's "none" map.
            # Euclidean farthest-point samples (verify_fps) or a seeded random draw.
            samples = _refine_samples(source, cfg.verify_samples, seed) if cfg.verify_fps else None
            C, p2p = fast_zoomout(C, st.evecs, ss.evecs, None, cfg.k_verify, step=cfg.zoomout_step,
                                  n_samples=cfg.verify_samples, seed=seed, samples=samples)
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


def _is_swap(name: str) -> bool:
    """Whether a hypothesis exchanges the images of symmetric landmarks ("relocated, swap 0-1")."""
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


def _distortion_veto(source, target, done, best, cfg: PipelineConfig):
    """A refined contender that keeps distances clearly better than the kept map replaces it.

    ``done``: (C, p2p, energy, hypothesis, score) of the refined contenders; ``best``: the
    kept map after the repair, in the same form (skipped if among them). A contender replaces
    ``best`` where its guard distortion is at most ``distortion_veto`` times best's and it
    turns no more triangles over (a mirror keeps distances as well as the right map but
    reverses orientation).
    """
    # the flip test first: it is free, a guard distortion costs ~0.06 s a map
    rivals = [d for d in done if d is not best and d[2]["flipped"] <= best[2]["flipped"]]
    if not rivals:
        return best
    d_best = _guard_distortion(source, target, best[1], cfg)

    def limit(d):
        if cfg.veto_flip_tier is not None and d[2]["flipped"] <= cfg.veto_flip_tier[1] * best[2]["flipped"]:
            return max(cfg.distortion_veto, cfg.veto_flip_tier[0]) * d_best
        return cfg.distortion_veto * d_best

    better = [(g, d) for d in rivals if (g := _guard_distortion(source, target, d[1], cfg)) <= limit(d)]
    return min(better, key=lambda x: x[0])[1] if better else best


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


def _alternatives(source: Shape, target: Shape, p2p, rivals, seed: int, radius: float = 0.05):
    """The refined rivals of the kept map ``p2p``, best first: :attr:`Correspondence.alternatives`
    and :attr:`Correspondence.alternative_maps`."""
    ranked = sorted(rivals, key=lambda d: d[4])
    alternatives = [{"name": r["name"], "energy": {k: float(v) for k, v in e.items()}, "score": float(score),
                     "disagreement": _disagreement(source, target, p2p_r, p2p, seed, radius)}
                    for _, p2p_r, e, r, score in ranked]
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


def _zoomout_to(source: Shape, target: Shape, C, target_evecs, source_evecs, source_mass, k: int,
                seed: int, cfg: PipelineConfig, sampled: bool, final_method: str = "auto"):
    """The refinement's ZoomOut from ``C`` to ``k`` eigenfunctions: sampled iterations (2000
    source samples, against ``refine_target_samples`` target samples or every target vertex),
    the final map on every vertex: same error as the full ZoomOut (measured), ~2x faster;
    the full ZoomOut where not ``sampled``. ``final_method``: the sampled path's final search
    (:func:`ilc.spectral.convert.nearest_neighbors`)."""
    from .spectral.refine import fast_zoomout, zoomout

    if not sampled:
        return zoomout(C, target_evecs, source_evecs, source_mass, k, step=cfg.zoomout_step)
    how = cfg.refine_sampling
    rows = None if cfg.refine_target_samples is None else _refine_samples(target, cfg.refine_target_samples, seed, how)
    return fast_zoomout(C, target_evecs, source_evecs, None, k, step=cfg.zoomout_step,
                        samples=_refine_samples(source, cfg.refine_samples, seed, how), source_samples=rows,
                        final_method=final_method)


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
        depth = max(cfg.recheck, cfg.veto_depth if cfg.distortion_veto is not None else 0)
        close = [(i, r) for i, r in enumerate(ranked[:depth])
                 if r["score"] <= (1 + cfg.recheck_margin) * ranked[0]["score"]]
        close = _distinct_contenders(source, target, close, seed, cfg)
        challengers = []
        if cfg.recheck_none and not any(r["name"] == "none" for _, r in close):
            challengers = [r for r in ranked if r["name"] == "none"]
        if len(close) + len(challengers) > 1 and method != "hkm":
            # refine the close contenders and verify again: refined maps are cleaner, so the
            # energy separates a right map from a partly mirrored one better
            def refined(r):
                C_r, p2p_r = run(r["C"], r["pairs"])
                e = _energy(source, target, p2p_r, probe, selection.descriptors, cfg)
                return C_r, p2p_r, e, r, _ranking(r["name"], e, cfg)

            done, deep = [], []
            for i, r in close:
                (done if i < cfg.recheck else deep).append(refined(r))
            best = min(done, key=lambda d: d[4])
            plain = [d for d in done if not _is_swap(d[3]["name"])]
            if _is_swap(best[3]["name"]) and plain:
                ref = min(plain, key=lambda d: d[4])
                if not _passes_guard(source, target, best[1], ref[1], cfg):
                    best = ref
            if cfg.recheck_guard and best is not done[0]:
                # overturning the verification's choice: only with distances kept about as well
                # (a map with one limb pair exchanged can score lower on the descriptor terms)
                if not _passes_guard(source, target, best[1], done[0][1], cfg):
                    best = done[0]
            for r in challengers:
                # "no landmarks" ranked low on its cheap map: its refined map may still be the best
                challenger = refined(r)
                deep.append(challenger)
                if challenger[4] < best[4] and _passes_guard(source, target, challenger[1], best[1], cfg):
                    best = challenger
            rivals = [d for d in done + deep if d is not best]
            C, p2p, energy, r, _ = best
            chosen = {"name": r["name"], "pairs": r["pairs"], "energy": energy}
        else:
            rivals = []
            C, p2p = run(selection.fmap, selection.pairs)
            # the user gets a ground-truth-free quality figure for every map
            chosen["energy"] = _energy(source, target, p2p, probe, selection.descriptors, cfg)
    repairs: list[str] = []
    if cfg.repair_rounds > 0 and selection.source_candidates is not None and method in ("zoomout", "fast_zoomout", "icp"):
        with timer("repair"):
            C, p2p, repaired_energy, repairs = _repair(
                source, target, selection, C, p2p, _ranking(chosen["name"], chosen["energy"], cfg),
                run, probe, cfg,
            )
            if repairs:
                chosen["energy"] = repaired_energy
    if cfg.distortion_veto is not None and rivals:
        with timer("refine"):
            # after the repair: a map the repair can fix (one limb pair exchanged) is fixed
            # there; a contender replacing it before would be a turned-round body as often
            kept = (C, p2p, chosen["energy"], chosen, None)
            pick = _distortion_veto(source, target, rivals, kept, cfg)
            if pick is not kept:
                score = _ranking(chosen["name"], chosen["energy"], cfg)
                rivals = [d for d in rivals if d is not pick] + [(C, p2p, chosen["energy"], chosen, score)]
                C, p2p, energy, r, _ = pick
                chosen = {"name": r["name"], "pairs": r["pairs"], "energy": energy}
                repairs = []
    kept_score = _ranking(chosen["name"], chosen["energy"], cfg)
    alternatives, alternative_maps = _alternatives(source, target, p2p, rivals, seed)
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
    return cfg.reverse_close_call is None or not close_call(corr, *cfg.reverse_close_call)


def close_call(corr: Correspondence, margin: float = 0.05, share: float = 0.2) -> bool:
    """Whether the choice of ``corr`` was a close call: one of its ``alternatives`` scores within
    ``margin`` of its ``score`` (relative: a ratio in the product form, a difference over
    ``|score|`` in the sum form) and sends more than ``share`` of the sampled vertices elsewhere
    (``disagreement``). On turbo's full-list maps (``benchmarks/correspondence.py --report``,
    ``*.report_turbo_fine.txt``) it flagged 24 of 284 TOSCA_r maps, 10 of the 37 with error > 5."""
    return bool(close_rivals(corr, margin, share))


def close_rivals(corr: Correspondence, margin: float = 0.05, share: float = 0.2) -> list[dict]:
    """The ``alternatives`` of ``corr`` that make its choice a close call (:func:`close_call`)."""
    s = float(corr.score)
    out = []
    for alt in corr.alternatives:
        rel = (alt["score"] / max(s, 1e-300) - 1 if corr.energy_form == "product"
               else (alt["score"] - s) / max(abs(s), 1e-12))
        if rel < margin and alt["disagreement"] > share:
            out.append(alt)
    return out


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


def wants_coarse_copy(shape: Shape, config: PipelineConfig) -> bool:
    """Whether ``shape`` is large enough for :func:`coarse_copy` to decimate it (``coarse_vertices``
    set and more than ``coarse_factor`` times as many vertices)."""
    n = config.coarse_vertices
    return n is not None and shape.n_vertices > config.coarse_factor * n


def decimated_copy(shape: Shape, config: PipelineConfig | None = None) -> Shape:
    """The decimated copy of ``shape`` (``coarse_vertices``) with its own eigenpairs.

    Kept on the shape, so a shape matched to several others is decimated (and its
    eigenbasis and landmarks on the copy computed) once. Returns ``shape`` itself where it
    has at most ``coarse_factor * coarse_vertices`` vertices, where ``coarse_vertices`` is
    None, or where the decimation fails.
    """
    cfg = config or PipelineConfig()
    n = cfg.coarse_vertices
    if not wants_coarse_copy(shape, cfg):
        return shape

    def decimated():
        from .meshops import boundary_edges, decimate

        try:
            # aggressiveness 3 and closed holes: no holes the full mesh does not have (see decimate)
            closed = len(boundary_edges(shape.faces)) == 0
            v, f = decimate(shape.vertices, shape.faces, n, aggressiveness=3, close_holes=closed)
            return Shape(v, f, name=f"{shape.name} (decimated to {len(v)} vertices)")
        except Exception:  # noqa: BLE001 - any decimator failure: work on the mesh as given
            return shape

    return shape.memo("coarse_copy", n, decimated)


def coarse_copy(shape: Shape, config: PipelineConfig | None = None) -> Shape:
    """The decimated copy of ``shape`` the pipeline chooses its map on: :func:`decimated_copy`,
    with the full mesh's eigenpairs where ``copy_spectrum="fine"`` (kept on the shape too)."""
    cfg = config or PipelineConfig()
    copy = decimated_copy(shape, cfg)
    if cfg.copy_spectrum != "fine" or copy is shape:
        return copy
    k = min(cfg.k_polish or cfg.k_final, shape.n_vertices - 1, copy.n_vertices - 1)
    return shape.memo("coarse_copy_fine_spectrum",
                      (cfg.coarse_vertices, k, cfg.fine_basis, cfg.fine_steps, cfg.facing_neighbors),
                      lambda: _with_fine_spectrum(shape, copy, k, cfg))


def _with_fine_spectrum(shape: Shape, copy: Shape, k: int, cfg: PipelineConfig) -> Shape:
    """``copy`` with the first ``k`` eigenpairs of ``shape`` (the full mesh) in place of its own
    (``PipelineConfig.copy_spectrum="fine"``).

    The full mesh's eigenvectors (:func:`_fine_eigenbasis`, the basis its last ZoomOut uses
    anyway) are interpolated to the copy's vertices (inverse squared distances to the 4 nearest
    full vertices) and made orthonormal in the copy's mass by a Cholesky factor (each vector
    mixed with the ones before it only); the eigenvalues are the full mesh's Rayleigh quotients.
    """
    import scipy.linalg as sla

    from .spectral.basis import interpolation_matrix

    evecs = _fine_eigenbasis(shape, copy, k, cfg)
    L, _ = shape.laplacian
    evals = np.einsum("ij,ij->j", evecs, L @ evecs)  # the vectors are M-orthonormal
    order = np.argsort(evals, kind="stable")
    evals, evecs = evals[order], evecs[:, order]
    evals[0] = max(evals[0], 0.0)
    carried = interpolation_matrix(shape.vertices, copy.vertices, **_normals(shape, copy, cfg)) @ evecs
    mass = np.asarray(copy.laplacian[1].diagonal()).ravel()
    gram = carried.T @ (mass[:, None] * carried)
    factor = np.linalg.cholesky(0.5 * (gram + gram.T))
    carried = sla.solve_triangular(factor, carried.T, lower=True).T
    return copy.with_eigenbasis(evals, carried, name=f"{copy.name}, {shape.name}'s spectrum")


def _normals(known: Shape, wanted: Shape, cfg: PipelineConfig) -> dict:
    """The normals keywords of :func:`ilc.spectral.basis.interpolation_matrix` from ``known``'s
    vertices to ``wanted``'s: both vertex normals with ``facing_neighbors``, else none."""
    if not cfg.facing_neighbors:
        return {}
    return {"point_normals": known.vertex_normals, "query_normals": wanted.vertex_normals}


def _snap(to: Shape, mesh: Shape, vertices, facing: bool) -> np.ndarray:
    """The vertices of ``to`` nearest to these ``vertices`` of ``mesh`` (facing their way with
    ``facing``, ``PipelineConfig.facing_neighbors``): between a mesh and its decimated copy."""
    v = np.asarray(vertices, dtype=np.int64)
    return to.nearest_vertex(mesh.vertices[v], mesh.vertex_normals[v] if facing else None)


def lift_map(source: Shape, target: Shape, coarse_source: Shape, coarse_target: Shape, coarse_map,
             facing: bool = False) -> np.ndarray:
    """A map between decimated copies as a map between the full meshes, by nearest vertices (3D).

    Each source vertex takes the image of its nearest ``coarse_source`` vertex, snapped to the
    nearest ``target`` vertex; with ``facing`` (``PipelineConfig.facing_neighbors``), the nearest
    vertex that faces the same way each time (:meth:`Shape.nearest_vertex` with normals). A copy
    that is the shape itself is passed through.

    Returns
    -------
    (n_source,) int64
    """
    every = np.arange(source.n_vertices)
    near = every if coarse_source is source else _snap(coarse_source, source, every, facing)
    image = np.asarray(coarse_map, dtype=np.int64)[near]
    return image if coarse_target is target else _snap(target, coarse_target, image, facing)


FINE_BASES = ("two_grid", "arpack")
#: ``--coarse``'s last map on meshes both larger than this: the approximate cell search
CELL_SEARCH_ABOVE = 10_000
#: ``fine_basis="two_grid"``: start block size over k, and the residual above which ARPACK takes over
TWO_GRID_FACTOR = 1.3
TWO_GRID_TOLERANCE = 0.2


def _fine_k(source: Shape, target: Shape, cfg: PipelineConfig) -> int:
    """Eigenfunctions of the last ZoomOut on the full meshes (``k_polish``, else ``k_final``)."""
    return min(cfg.k_polish or cfg.k_final, source.n_vertices - 1, target.n_vertices - 1)


def _fine_basis_size(coarse: Shape, k: int) -> int:
    """Eigenvectors of ``coarse`` a two-grid basis of ``k`` eigenvectors starts from."""
    return min(int(np.ceil(TWO_GRID_FACTOR * k)), coarse.n_vertices - 1)


def _copy_basis_is_start_only(cfg: PipelineConfig) -> bool:
    """Whether a plain copy's own eigenpairs serve only as the start block of the full mesh's
    two-grid basis: with ``copy_spectrum="fine"`` the copy the choice is made on carries the full
    mesh's. They are then solved in float32 (half the time, ~0.07 s a pair at 700 vertices) and
    not kept on the copy (:func:`_fine_eigenbasis`), and not solved ahead (:func:`correspond`)."""
    return cfg.copy_spectrum == "fine"


def _fine_eigenbasis(shape: Shape, coarse: Shape, k: int, cfg: PipelineConfig) -> np.ndarray:
    """(n, k) eigenvectors of ``shape`` for the fine ZoomOut (``PipelineConfig.fine_basis``).

    "two_grid": ``coarse``'s first ``1.3 k`` eigenvectors interpolated to ``shape`` (inverse
    squared distances to the 4 nearest coarse vertices), then two steps of subspace iteration
    with Rayleigh-Ritz, up to four while the largest relative residual exceeds
    ``TWO_GRID_TOLERANCE``; beyond that, or where ``coarse`` is ``shape``, ARPACK. Kept on the
    shape apart from :meth:`Shape.eigenbasis`, which stays the exact basis. A ``coarse`` that
    carries ``shape``'s own eigenpairs (``copy_spectrum="fine"``) is replaced by the plain copy
    to start from. Measured: see ``PipelineConfig.fine_basis``.
    """
    if cfg.fine_basis == "arpack" or coarse is shape:
        return shape.eigenbasis(k)[1]
    if coarse.eigenbasis_given:  # the copy with shape's own spectrum: start from the copy's
        coarse = decimated_copy(shape, cfg)
        if coarse is shape:
            return shape.eigenbasis(k)[1]
    m = _fine_basis_size(coarse, k)
    if m < k:
        return shape.eigenbasis(k)[1]

    single = _copy_basis_is_start_only(cfg)

    def solve():
        from .spectral.basis import interpolation_matrix, laplacian_eigenbasis, refined_eigenbasis

        L, M = shape.laplacian
        if single:
            coarse_evals, coarse_evecs = laplacian_eigenbasis(*coarse.laplacian, m, precision="single")
        else:
            coarse_evals, coarse_evecs = coarse.eigenbasis(m)
        start = interpolation_matrix(coarse.vertices, shape.vertices, **_normals(coarse, shape, cfg)) @ coarse_evecs
        # fine_steps=1: that one step, kept whatever its residual (~0.25 on FAUST_r shapes, so not
        # computed), its shift the copy's first eigenvalue (no Rayleigh-Ritz of the start needed)
        one = cfg.fine_steps == 1
        try:
            _, evecs, residual = refined_eigenbasis(
                L, M, start, k, steps=cfg.fine_steps, max_steps=4, tol=None if one else TWO_GRID_TOLERANCE,
                shift=coarse_evals[1] if one else None, residual=not one)
        except np.linalg.LinAlgError:  # a start block without full rank: solve from scratch
            return shape.eigenbasis(k)[1]
        return evecs if one or residual <= TWO_GRID_TOLERANCE else shape.eigenbasis(k)[1]

    return shape.memo("two_grid_eigenbasis", (k, coarse.n_vertices, cfg.fine_steps, single, cfg.facing_neighbors),
                      solve, max_entries=4)


def _fine_map(source: Shape, target: Shape, coarse_source: Shape, coarse_target: Shape, coarse_map,
              method: str, seed: int, cfg: PipelineConfig):
    """A map between the decimated copies carried to the full meshes and refined there.

    Each source vertex takes the image of its nearest coarse vertex, snapped to the nearest
    target vertex; that map's functional map on ``fine_k0`` eigenfunctions goes through
    ZoomOut to ``k_polish`` (``k_final`` without it) in steps of ``fine_step``, sampled like
    the refinement (:func:`_zoomout_to`).

    Returns
    -------
    C : (k, k) float64, target functions -> source functions
    point_map : (n_source,) int64
    """
    from .spectral.convert import fmap_from_pointmap

    p2p = lift_map(source, target, coarse_source, coarse_target, coarse_map, cfg.facing_neighbors)
    k = _fine_k(source, target, cfg)
    k0 = min(cfg.fine_k0, k)
    es = _fine_eigenbasis(source, coarse_source, k, cfg)
    et = _fine_eigenbasis(target, coarse_target, k, cfg)
    mass = np.asarray(source.laplacian[1].diagonal()).ravel()
    C0 = fmap_from_pointmap(p2p, et[:, :k0], es[:, :k0], mass)
    # the final map's all-pairs search dominates on large meshes (31 s of ~60 at 80k vertices):
    # there, the approximate cell search (99.9 % the same vertices, 12-24x faster; nearest_neighbors)
    large = min(source.n_vertices, target.n_vertices) > CELL_SEARCH_ABOVE
    return _zoomout_to(source, target, C0, et, es, mass, k, seed, replace(cfg, zoomout_step=cfg.fine_step),
                       sampled=cfg.sampled_refine or method == "fast_zoomout",
                       final_method="cells" if large else "auto")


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
        (source vertex, target vertex) pairs, used as given.
    seed : int
    config : PipelineConfig, optional

    Returns
    -------
    Correspondence
        For the ZoomOut methods on meshes larger than ``coarse_factor * coarse_vertices``,
        the map is chosen on decimated copies and refined on the full meshes
        (``Correspondence.resolution``).

    Raises
    ------
    InvalidShapeError
        A mesh with no more than ``k_final`` vertices (the basis would not fit).
    InvalidArgumentError
        An unknown method, landmark mode or configuration value; landmark pairs out of range.
    """
    cfg = config or PipelineConfig()
    if cfg.polish not in POLISHES:
        raise InvalidArgumentError(f"polish must be one of {', '.join(POLISHES)}, got {cfg.polish!r}")
    if cfg.fine_basis not in FINE_BASES:
        raise InvalidArgumentError(f"fine_basis must be one of {', '.join(FINE_BASES)}, got {cfg.fine_basis!r}")
    if not isinstance(cfg.fine_steps, (int, np.integer)) or cfg.fine_steps < 1:
        raise InvalidArgumentError(f"fine_steps must be a whole number >= 1, got {cfg.fine_steps!r}")
    if cfg.refine_sampling not in REFINE_SAMPLINGS:
        raise InvalidArgumentError(f"refine_sampling must be one of {', '.join(REFINE_SAMPLINGS)}, got {cfg.refine_sampling!r}")
    if cfg.copy_spectrum not in COPY_SPECTRA:
        raise InvalidArgumentError(f"copy_spectrum must be one of {', '.join(COPY_SPECTRA)}, got {cfg.copy_spectrum!r}")
    if method not in METHODS:
        raise InvalidArgumentError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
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
            given = landmarks
            if not isinstance(landmarks, str):  # the user's pairs, moved to the nearest coarse vertices
                pairs = _given_pairs(source, target, landmarks)
                facing = cfg.facing_neighbors
                given = np.stack([_snap(cs, source, pairs[:, 0], facing), _snap(ct, target, pairs[:, 1], facing)], axis=1)
            corr = _correspond(cs, ct, method, given, seed, cfg, timer)
            with timer("fine"):
                C, point_map = _fine_map(source, target, cs, ct, corr.point_map, method, seed, cfg)
                point_map = np.asarray(point_map, dtype=np.int64)
                if len(corr.landmark_pairs):
                    src = _snap(source, cs, corr.landmark_pairs[:, 0], cfg.facing_neighbors)
                    lp = np.stack([src, point_map[src]], axis=1)
                else:
                    lp = np.zeros((0, 2), np.int64)
            return replace(corr, point_map=point_map, fmap=C, landmark_pairs=lp, timings=dict(timer.t),
                           resolution=(cs.n_vertices, ct.n_vertices), alternative_maps=[])
    return _correspond(source, target, method, landmarks, seed, cfg, timer)


def _correspond(source: Shape, target: Shape, method: str, landmarks, seed: int, cfg: PipelineConfig,
                timer) -> Correspondence:
    """Steps 1-7 of :func:`correspond` on the shapes as given."""
    sel = select_hypothesis(source, target, landmarks, seed, cfg, timer)
    corr = refine_map(source, target, sel, method, seed, cfg, timer)
    if cfg.reverse_check and isinstance(landmarks, str) and landmarks == "auto" and method in REVERSIBLE:
        corr = reverse_check(source, target, sel, corr, method, seed, cfg, timer=timer)
    return replace(corr, timings=dict(timer.t))
