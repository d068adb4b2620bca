"""Which energy should the reverse check use to choose between the two directions' maps?

For each pair it runs the pipeline both ways (steps 1-6 source -> target, and target ->
source with the reverse map turned round, :func:`ilc.pipeline.reversed_map`), scores both
final maps in the forward direction with every term of the map energy (distortion on the
selection's probe, flipped and uncovered shares, WKS and curvature residuals), and records
their ground-truth errors. The report says what each rule would have kept: the forward map
always, the oracle (the lower error of the two), the configured product
(``PipelineConfig.reverse_weights``, ``reverse_margin``), and a grid of exponents, with the
grid's choice made on all but one shape class and scored on that class (leave one class
out), so that a rule fitted to a few bad pairs shows as such. The rules here are the
products alone: the pipeline also requires the reverse map not to score higher in the
forward selection energy (``forward_ratio`` < 1), which these records do not hold. ``--baseline`` files
(``benchmarks/correspondence.py`` records) add the error of the pipeline that made them.

Usage::

    OMP_NUM_THREADS=1 python benchmarks/reverse_rule.py --collection TOSCA_r \\
        --pairs benchmarks/results/reverse_rule_pairs_TOSCA_r.txt
    python benchmarks/reverse_rule.py --report benchmarks/results/reverse_rule_TOSCA_r.jsonl \\
        --baseline benchmarks/results/TOSCA_r.auto_unguarded.jsonl benchmarks/results/TOSCA_r.auto_guarded_pairs.jsonl
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import re
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from ilc.verify import combine_energy  # noqa: E402

TERMS = ("distortion", "flipped", "uncovered", "descriptor", "curvature")
GRID = (0.0, 0.5, 1.0, 2.0)


def measure(col, a, b, cfg) -> dict:
    from ilc.evaluation import GroundTruthDistances, map_error
    from ilc.pipeline import _selection_probe, refine_map, reversed_map, select_hypothesis
    from ilc.verify import map_energy

    sa, sb = col.shape(a), col.shape(b)
    gt = GroundTruthDistances(sb, col.correspondence(b), f"{col.name}-{b}")
    vts = col.correspondence(a)
    sel = select_hypothesis(sa, sb, "auto", 0, cfg)
    forward = refine_map(sa, sb, sel, "zoomout", 0, cfg)
    sel_r = select_hypothesis(sb, sa, "auto", 0, cfg)
    rev = refine_map(sb, sa, sel_r, "zoomout", 0, cfg)
    _, turned = reversed_map(sa, sb, rev.point_map, rev.fmap.shape[0])
    weights = {t: 1.0 for t in TERMS}
    out = {"pair": [a, b]}
    for name, p2p in (("forward", forward.point_map), ("reverse", turned)):
        terms = map_energy(sa, sb, p2p, _selection_probe(sa, sel, cfg), weights, *sel.descriptors, cfg.coverage_radius, "product")
        out[name] = {"error": 100 * map_error(p2p, vts, gt), **{t: terms[t] for t in TERMS}}
    return out


def _kept(r: dict, w: dict, margin: float) -> dict:
    """The map the reverse check keeps with product exponents ``w`` (the product alone)."""
    take = combine_energy(r["reverse"], w, "product") < (1 - margin) * combine_energy(r["forward"], w, "product")
    return r["reverse"] if take else r["forward"]


def _shape_class(name: str) -> str:
    return re.sub(r"[\d_]+$", "", name) or name


def report(paths, baseline_paths=()):
    from ilc.pipeline import PipelineConfig

    cfg = PipelineConfig()
    rows = [json.loads(line) for p in paths for line in open(p) if line.strip()]
    base = {}
    for p in baseline_paths:  # later files win, as in benchmarks/correspondence.py
        for line in open(p):
            rec = json.loads(line)
            m = rec["methods"].get("ilc-zoomout-auto")
            if m:
                base[tuple(rec["pair"])] = m["error"]
    n = len(rows)
    print(f"{n} pairs; sum of errors x100 (mean in brackets) of the map each rule keeps")

    def line(label, errors, ref=None):
        e = np.asarray(errors)
        extra = ""
        if ref is not None:
            ref = np.asarray(ref)
            extra = f"  better / worse by > 0.5 than the baseline: {(e < ref - 0.5).sum()} / {(e > ref + 0.5).sum()}"
        print(f"  {label:<58}{e.sum():8.1f} ({e.mean():5.2f}){extra}")

    ref = [base[tuple(r["pair"])] for r in rows] if base and all(tuple(r["pair"]) in base for r in rows) else None
    if ref is not None:
        line("baseline (the --baseline records)", ref)
    line("forward map always", [r["forward"]["error"] for r in rows], ref)
    line("oracle (lower error of the two)", [min(r["forward"]["error"], r["reverse"]["error"]) for r in rows], ref)
    w0 = dict(cfg.reverse_weights or {})
    print(f"  configured: reverse_weights {w0}, reverse_margin {cfg.reverse_margin}")
    kept = [_kept(r, w0, cfg.reverse_margin)["error"] for r in rows]
    line("configured rule", kept, ref)
    if ref is not None:
        for r, e, b in zip(rows, kept, ref):
            if abs(e - b) > 0.5:
                print(f"    {r['pair'][0]} -> {r['pair'][1]}: {b:.2f} -> {e:.2f}")
    combos = [dict(zip(TERMS, ws)) for ws in itertools.product(GRID, repeat=len(TERMS)) if any(ws)]
    err = np.array([[_kept(r, w, cfg.reverse_margin)["error"] for r in rows] for w in combos])
    best = np.argsort(err.sum(1))[:5]
    print(f"  best of the grid ({len(combos)} exponent sets, each term in {GRID}), fitted on all pairs:")
    for i in best:
        print(f"    {combos[i]}: {err[i].sum():.1f}")
    classes = np.array([_shape_class(r["pair"][0]) for r in rows])
    if len(set(classes)) < 2:
        print("  one shape class: no leave-one-class-out check")
        return
    held = np.zeros(n)
    print("  leave one class out (the grid's best on the other classes, scored on this one):")
    for c in sorted(set(classes)):
        test = classes == c
        i = int(np.argmin(err[:, ~test].sum(1)))
        held[test] = err[i, test]
        print(f"    {c:<10}{test.sum():4d} pairs  {held[test].sum():7.1f}  with {combos[i]}")
    line("leave one class out, all classes", held, ref)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--collection", default="TOSCA_r")
    ap.add_argument("--pairs", required=False, metavar="FILE", help="'A B' lines (default: every 10th test pair)")
    ap.add_argument("--out", default=None)
    ap.add_argument("--report", nargs="*", default=None)
    ap.add_argument("--baseline", nargs="*", default=())
    args = ap.parse_args()
    if args.report is not None:
        report(args.report, args.baseline)
        return
    from ilc.datasets import open_collection
    from ilc.pipeline import PipelineConfig

    col = open_collection(args.collection)
    if args.pairs:
        pairs = [tuple(x.split()) for x in Path(args.pairs).read_text().splitlines() if x.strip()]
    else:
        pairs = col.pairs()[::10]
    out = Path(args.out or f"benchmarks/results/reverse_rule_{col.name}.jsonl")
    done = {tuple(json.loads(x)["pair"]) for x in out.read_text().splitlines() if x.strip()} if out.exists() else set()
    cfg = PipelineConfig()
    with open(out, "a") as f:
        for a, b in pairs:
            if (a, b) in done:
                continue
            f.write(json.dumps(measure(col, a, b, cfg)) + "\n")
            f.flush()
            print(a, b, file=sys.stderr, flush=True)


if __name__ == "__main__":
    sys.exit(main())
