"""Two ground-truth-free choice signals turbo does not use, measured offline on its refined maps.

Turbo refines a few contenders on the decimated copies (the kept map and its rivals,
``Correspondence.alternatives``) and, on some pairs, the same target -> source. This script runs
both directions on every listed pair (on the copies, as ``ilc.correspond`` with ``TURBO`` does) and
records, per pair,

- ``fe``: the error x100 of each forward map (kept first, then the rivals), carried to the full
  meshes by nearest vertices (not refined there), and ``scores``: their refined scores;
- ``cycle``: for every forward map F_i and reverse map R_j (kept first), the mean 3D gap, relative
  to sqrt(area), between each source vertex and R_j(F_i(x)), plus the same on the target for
  F_i(R_j(y)): how far the two directions' maps are from inverting each other;
- ``terms``: residuals of each forward map's functional map ``C`` (``fmap_from_pointmap`` on the
  copies' first k eigenfunctions, k = 30, 60, 100, eigenvalues at unit area): Laplacian
  commutativity ``|C L_t - L_s C|^2 / (|C|^2 lambda_k^2)`` ("comm"), orthogonality
  ``|C^T C - I|^2 / k`` ("orth"), and the share of ``|C|^2`` off the band ``|i - j| <= k / 10``
  ("off").

``--report`` compares, on the pairs with rivals, the kept map with the map each rule would keep:
the forward map of the most cycle-consistent (forward, reverse) pair, and each residual alone or as
a factor ``score * term ** w`` on the refined score. Measured (docs/measurements.md, "More
hypotheses, finer cues, two new verification signals"): neither beats the kept map off the pairs
a rule was picked on.

Usage::

    OMP_NUM_THREADS=1 python benchmarks/choice_signals.py --collection TOSCA_r \\
        --pairs benchmarks/results/choice_signals_pairs_TOSCA_r.txt \\
        --out benchmarks/results/TOSCA_r.choice_signals.jsonl
    python benchmarks/choice_signals.py --report benchmarks/results/TOSCA_r.choice_signals.jsonl

Resumable (one JSON line per pair). ~2 s a 5k pair on one thread.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

TERM_SIZES = (30, 60, 100)
TERMS = ("comm", "orth", "off")
FACTOR_POWERS = (0.5, 1.0)


def fmap_residuals(source, target, point_map, k: int) -> dict:
    """The functional map residuals ``comm``, ``orth``, ``off`` of ``point_map`` at ``k`` (module docstring)."""
    from ilc.spectral.convert import fmap_from_pointmap

    ls, es = source.eigenbasis(k)
    lt, et = target.eigenbasis(k)
    mass = np.asarray(source.laplacian[1].diagonal()).ravel()
    C = fmap_from_pointmap(point_map, et, es, mass)
    ls, lt = ls * source.area, lt * target.area
    comm = np.linalg.norm(C * lt[None, :] - ls[:, None] * C) ** 2 / (np.linalg.norm(C) ** 2 * ls[-1] ** 2)
    orth = np.linalg.norm(C.T @ C - np.eye(k)) ** 2 / k
    i, j = np.indices(C.shape)
    band = np.abs(i - j) <= max(2, k // 10)
    off = (C[~band] ** 2).sum() / (C ** 2).sum()
    return {"comm": float(comm), "orth": float(orth), "off": float(off)}


def record_pair(col, a: str, b: str) -> dict:
    """The record of pair ``a -> b`` (see the module docstring)."""
    from ilc import pipeline as P
    from ilc.evaluation import GroundTruthDistances, map_error
    from ilc.multires import coarse_copy, copy_config, lift_map

    full = P.PipelineConfig(**P.TURBO)
    cfg = copy_config(full)
    sa, sb = col.shape(a), col.shape(b)
    ca, cb = coarse_copy(sa, full), coarse_copy(sb, full)
    vts_a = col.correspondence(a)
    gt = GroundTruthDistances(sb, col.correspondence(b), f"{col.name}-{b}")
    sel = P.select_hypothesis(ca, cb, "auto", 0, cfg)
    fwd = P.refine_map(ca, cb, sel, "zoomout", 0, cfg)
    sel_r = P.select_hypothesis(cb, ca, "auto", 0, cfg)
    rev = P.refine_map(cb, ca, sel_r, "zoomout", 0, cfg)
    F = [np.asarray(fwd.point_map)] + [np.asarray(m) for _, m in fwd.alternative_maps]
    R = [np.asarray(rev.point_map)] + [np.asarray(m) for _, m in rev.alternative_maps]
    Xa, Xb = ca.vertices / ca.sqrt_area, cb.vertices / cb.sqrt_area
    cycle = [[float(np.linalg.norm(Xa[r[f]] - Xa, axis=1).mean() + np.linalg.norm(Xb[f[r]] - Xb, axis=1).mean())
              for r in R] for f in F]
    terms = {f"{t}{k}": [] for k in TERM_SIZES for t in TERMS}
    for f in F:
        for k in TERM_SIZES:
            for t, v in fmap_residuals(ca, cb, f, k).items():
                terms[f"{t}{k}"].append(v)
    return {
        "pair": [a, b],
        "names": [fwd.hypothesis] + [x["name"] for x in fwd.alternatives],
        "fe": [100 * map_error(lift_map(sa, sb, ca, cb, m, full.facing_neighbors), vts_a, gt) for m in F],
        "scores": [float(fwd.score)] + [float(x["score"]) for x in fwd.alternatives],
        "energy_form": fwd.energy_form,
        "cycle": cycle,
        "terms": terms,
    }


def _rule_result(recs, pick) -> tuple[float, int, int, int]:
    """Mean error of the maps ``pick(record)`` keeps, pairs where it is within 0.5 of the best
    forward map, and maps better / worse than the kept one by > 0.5."""
    errs, best, better, worse = [], 0, 0, 0
    for r in recs:
        fe = np.asarray(r["fe"])
        e = fe[pick(r)]
        errs.append(e)
        best += int(e <= fe.min() + 0.5)
        better += int(e < fe[0] - 0.5)
        worse += int(e > fe[0] + 0.5)
    return float(np.mean(errs)), best, better, worse


def _factor_pick(record: dict, term: str, power: float) -> int:
    """The forward map of lowest ``score * term ** power`` (the kept one where a score is not positive)."""
    scores = np.asarray(record["scores"])
    if np.any(scores <= 0):
        return 0
    return int(np.argmin(scores * np.asarray(record["terms"][term]) ** power))


def report(paths) -> None:
    for path in paths:
        recs = [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]
        recs = [r for r in recs if len(r["fe"]) > 1]
        print(f"{path}: {len(recs)} pairs with rivals")
        print(f"{'rule':30s} {'mean x100':>9s} {'best':>5s} {'better':>7s} {'worse':>6s}")

        def row(name, pick):
            mean, best, better, worse = _rule_result(recs, pick)
            print(f"{name:30s} {mean:9.2f} {best:5d} {better:7d} {worse:6d}")

        row("kept (turbo's forward map)", lambda r: 0)
        row("best forward map (oracle)", lambda r: int(np.argmin(r["fe"])))
        row("most cycle-consistent", lambda r: int(np.unravel_index(np.argmin(r["cycle"]), np.shape(r["cycle"]))[0]))
        for term in recs[0]["terms"] if recs else []:
            row(term, lambda r, t=term: int(np.argmin(r["terms"][t])))
            for w in FACTOR_POWERS:
                row(f"  score x {term}^{w:g}",
                    lambda r, t=term, w=w: _factor_pick(r, t, w))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--collection", default="TOSCA_r")
    ap.add_argument("--pairs", help="file of 'A B' lines")
    ap.add_argument("--out")
    ap.add_argument("--report", nargs="+")
    args = ap.parse_args()
    if args.report:
        return report(args.report)
    if not (args.pairs and args.out):
        ap.error("--pairs and --out (or --report)")
    from correspondence import read_pairs  # benchmarks/ is on sys.path when run as a script

    from ilc.datasets import open_collection

    col = open_collection(args.collection)
    out = Path(args.out)
    done = {tuple(json.loads(line)["pair"]) for line in out.read_text().splitlines() if line.strip()} \
        if out.exists() else set()
    with out.open("a") as fh:
        for a, b in read_pairs(args.pairs):
            if (a, b) in done:
                continue
            rec = record_pair(col, a, b)
            fh.write(json.dumps(rec) + "\n")
            fh.flush()
            print(a, b, " ".join(f"{e:.1f}" for e in rec["fe"]), flush=True)


if __name__ == "__main__":
    main()
