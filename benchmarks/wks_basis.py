"""How much does turbo's approximate eigenbasis cost the map without landmarks?

Turbo (``ilc.pipeline.TURBO``) makes its choice on ~700-vertex copies that carry the full
meshes' eigenpairs from one subspace-iteration step (``fine_steps=1``), not the exact ones.
For each pair this compares the cheap map of the "none" hypothesis (WKS + orientation 20x20
functional map, then the verification's sampled ZoomOut to ``k_verify``) computed

- ``exact``: on the full meshes with their exact eigenbasis (the accurate pipeline's),
- ``one-step``: on the full meshes with turbo's one-step basis, everything else the same,
- ``one-step, WKS 70``: the same with the WKS from the basis's first 70 eigenpairs only,
- ``one-step, exact WKS``: the one-step basis with the exact basis's WKS descriptors,
- ``copies``: on turbo's copies, as turbo computes it,

and prints the mean error x100 (sqrt-area, ground truth, the cheap map carried to the full
meshes by nearest vertices for the copies) and the maps above 5. Diagnostic only: nothing
in the pipeline reads it.

Usage::

    OMP_NUM_THREADS=1 python benchmarks/wks_basis.py --collection TOSCA_r --every 4
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import replace

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(__file__))

VARIANTS = ("exact", "one-step", "one-step, WKS 70", "one-step, exact WKS", "copies")


def _one_step_shape(shape, cfg):
    """``shape`` with turbo's one-step eigenbasis (the one its copies carry) as its own."""
    from ilc.multires import decimated_copy, fine_eigenpairs

    evals, evecs = fine_eigenpairs(shape, decimated_copy(shape, cfg), cfg.k_final, cfg)
    return shape.with_eigenbasis(evals, evecs, name=f"{shape.name}, one-step basis")


def _none_map(source, target, cfg, wks_from=None, wks_eigenpairs=None):
    """The "none" hypothesis's cheap map; ``wks_from``: (source, target) spectra whose WKS
    replaces the shapes' own; ``wks_eigenpairs``: the WKS from that many eigenpairs only."""
    from ilc.pipeline import _cheap_map, _init_fmap, _spectrum
    from ilc.spectral.descriptors import normalize_descriptors, wks

    st, ss = _spectrum(target, cfg), _spectrum(source, cfg)
    if wks_from is not None:
        ss.wks, st.wks = wks_from[0].wks, wks_from[1].wks
    if wks_eigenpairs is not None:
        for spec, shape in ((ss, source), (st, target)):
            k = wks_eigenpairs
            spec.wks = normalize_descriptors(wks(spec.evals[:k], spec.evecs[:, :k], cfg.n_wks)[:, :: cfg.wks_stride],
                                             shape.laplacian[1])
    C = _init_fmap(target, source, st, ss, None, cfg, {})
    return _cheap_map(source, C, st, ss, 0, cfg)[1]


def evaluate_pair(col, a, b):
    from ilc.evaluation import GroundTruthDistances, map_error
    from ilc.multires import coarse_copy, copy_config, lift_map
    from ilc.pipeline import TURBO, PipelineConfig, _spectrum

    full_cfg = PipelineConfig(**TURBO)
    cfg = copy_config(full_cfg)
    sa, sb = col.shape(a), col.shape(b)
    vts_a = col.correspondence(a)
    gt = GroundTruthDistances(sb, col.correspondence(b), f"{col.name}-{b}")
    exact_cfg = replace(cfg, k_polish=None)
    oa, ob = _one_step_shape(sa, full_cfg), _one_step_shape(sb, full_cfg)
    exact_wks = (_spectrum(sa, exact_cfg), _spectrum(sb, exact_cfg))
    ca, cb = coarse_copy(sa, full_cfg), coarse_copy(sb, full_cfg)
    maps = {
        "exact": _none_map(sa, sb, exact_cfg),
        "one-step": _none_map(oa, ob, cfg),
        "one-step, WKS 70": _none_map(oa, ob, cfg, wks_eigenpairs=70),
        "one-step, exact WKS": _none_map(oa, ob, cfg, wks_from=exact_wks),
        "copies": lift_map(sa, sb, ca, cb, _none_map(ca, cb, cfg), cfg.facing_neighbors),
    }
    return {k: 100 * map_error(m, vts_a, gt) for k, m in maps.items()}


def main(argv=None):
    from correspondence import selected_pairs

    from ilc.datasets import open_collection

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--collection", default="TOSCA_r")
    p.add_argument("--every", type=int, default=4, help="every n-th pair of the test list")
    args = p.parse_args(argv)
    col = open_collection(args.collection)
    rows = []
    for a, b, *_ in selected_pairs(col, args.every):
        rows.append(evaluate_pair(col, a, b))
        print(a, b, {k: round(v, 2) for k, v in rows[-1].items()}, flush=True)
    print(f"\n{args.collection}, {len(rows)} pairs (every {args.every}th): the 'none' hypothesis's cheap map")
    print(f"{'basis':<24}{'error x100':>12}{'maps > 5':>10}")
    for k in VARIANTS:
        e = np.array([r[k] for r in rows])
        print(f"{k:<24}{e.mean():>12.2f}{int((e > 5).sum()):>10}")


if __name__ == "__main__":
    main()
