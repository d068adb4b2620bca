"""Which ground-truth-free energy term tells a right map from the same body turned round?

For each pair it refines the candidate maps the pipeline considers (the best few
verified hypotheses and their repair proposals, all ZoomOut to 100), measures their
ground-truth error, and keeps the pairs that have both a right map (error x100 < 5)
and a turned-round one (> 40). For the lowest-energy map of each kind it compares
every term of the verification energy and a few alternative descriptors: the table
gives in how many pairs the term is lower for the right map, and the median and
smallest ratio turned / right (> 1: the term prefers the right map).

The candidates come from the pipeline without the curvature term
(``--set curvature_weight=0`` is the default here), so the comparison is not
biased by it.

Usage::

    OMP_NUM_THREADS=1 python benchmarks/energy_terms.py --collection FAUST_r \\
        --pairs benchmarks/results/energy_terms_pairs_FAUST_r.json \\
        [--out benchmarks/results/energy_terms_FAUST_r.jsonl]
    python benchmarks/energy_terms.py --report benchmarks/results/energy_terms_FAUST_r.jsonl
"""

from __future__ import annotations

import argparse
import json
import os
import sys

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

TERMS = ("distortion", "distortion_100", "flipped", "wks", "wks_high", "hks_small", "curvature",
         "curvature_0", "curvature_1", "curvature_2", "curvature_3")


def _descriptors(shape, cfg):
    from ilc.spectral.descriptors import hks, normalize_descriptors, relative_times, smoothed_curvature, wks

    ev, ph = shape.eigenbasis(cfg.k_final)
    mass = np.asarray(shape.laplacian[1].diagonal()).ravel()
    w = wks(ev, ph, cfg.n_wks)
    curv = smoothed_curvature(shape.mean_curvature, ev, ph, mass, relative_times(ev, cfg.curvature_times))
    cols = {
        "wks": w[:, :: cfg.wks_stride],
        "wks_high": w[:, 60:],
        "hks_small": hks(ev, ph, relative_times(ev, np.geomspace(0.001, 0.1, 10))),
        "curvature": curv,
        **{f"curvature_{i}": curv[:, [i]] for i in range(curv.shape[1])},  # one time each
    }
    return mass, {k: normalize_descriptors(v, mass) for k, v in cols.items()}


def measure(col, a, b, cfg):
    from ilc.evaluation import GroundTruthDistances, map_error
    from ilc.multires import _refine_samples
    from ilc.pipeline import _init_fmap, _repair_proposals, select_hypothesis
    from ilc.spectral.refine import fast_zoomout
    from ilc.verify import DistortionProbe, descriptor_residual, flipped_fraction

    sa, sb = col.shape(a), col.shape(b)
    gt = GroundTruthDistances(sb, col.correspondence(b), f"{col.name}-{b}")
    vts = col.correspondence(a)
    sel = select_hypothesis(sa, sb, "auto", 0, cfg)
    st, ss = sel.spectra
    samples = _refine_samples(sa, cfg.refine_samples, 0)

    def run(C):
        return fast_zoomout(C, st.evecs, ss.evecs, None, cfg.k_final, step=cfg.zoomout_step, samples=samples)[1]

    maps = []
    for r in sel.ranked[: cfg.recheck]:
        p = run(r["C"])
        maps.append((r["name"], p))
        for name, pairs in _repair_proposals(sa, sel.source_candidates, p, relocated=False):
            maps.append((f"{r['name']} | {name}", run(_init_fmap(sb, sa, st, ss, pairs, cfg, sel.operators))))
    (ma, da), (mb, db) = _descriptors(sa, cfg), _descriptors(sb, cfg)
    probe100 = DistortionProbe.build(sa, 100)
    out = []
    for name, p in maps:
        row = {"name": name, "error": 100 * map_error(p, vts, gt),
               "distortion": sel.probe.distortion(sb, p), "distortion_100": probe100.distortion(sb, p),
               "flipped": flipped_fraction(sa, sb, p)}
        for k in da:
            row[k] = descriptor_residual(da[k], db[k], ma, mb, p)
        out.append(row)
    return out


def report(paths):
    from ilc.pipeline import PipelineConfig

    cfg = PipelineConfig()
    rows = [json.loads(line) for path in paths for line in open(path)]
    ratios = {t: [] for t in TERMS}
    for r in rows:
        right = [m for m in r["maps"] if m["error"] < 5]
        turned = [m for m in r["maps"] if m["error"] > 40]
        if not right or not turned:
            continue
        # the map of each kind the current energy would have kept
        key = lambda m: m["distortion"] + cfg.flip_weight * m["flipped"] + cfg.descriptor_weight * m["wks"]  # noqa: E731
        R, T = min(right, key=key), min(turned, key=key)
        for t in TERMS:
            ratios[t].append(T[t] / max(R[t], 1e-12))
    n = len(ratios[TERMS[0]])
    print(f"{n} pairs with a right (< 5) and a turned-round (> 40) candidate map, of {len(rows)}")
    print(f"{'term':<16}{'right lower':>12}{'median ratio':>14}{'min ratio':>11}")
    for t in TERMS:
        v = np.asarray(ratios[t])
        print(f"{t:<16}{f'{(v > 1).sum()} / {n}':>12}{np.median(v):>14.2f}{v.min():>11.2f}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--collection", default="FAUST_r")
    ap.add_argument("--pairs", help="JSON list of [source, target] names (default: the test list)")
    ap.add_argument("--out", default=None)
    ap.add_argument("--report", nargs="*")
    args = ap.parse_args()
    if args.report:
        report(args.report)
        return
    from ilc.datasets import open_collection
    from ilc.pipeline import PipelineConfig

    col = open_collection(args.collection)
    pairs = json.load(open(args.pairs)) if args.pairs else col.pairs()
    out_path = args.out or f"benchmarks/results/energy_terms_{col.name}.jsonl"
    done = set()
    if os.path.exists(out_path):
        done = {tuple(json.loads(line)["pair"]) for line in open(out_path)}
    cfg = PipelineConfig(curvature_weight=0.0, coverage_weight=0.0)  # the energy of the stored records
    with open(out_path, "a") as f:
        for a, b in pairs:
            if (a, b) in done:
                continue
            f.write(json.dumps({"pair": [a, b], "maps": measure(col, a, b, cfg)}) + "\n")
            f.flush()
            print(a, b, file=sys.stderr, flush=True)
    report([out_path])


if __name__ == "__main__":
    main()
