"""Energy design offline: every hypothesis's cheap map, its energy terms and its error.

``--record``: for each pair (every ``--every``-th of the test list) run the verification
stage (:func:`ilc.pipeline.select_hypothesis`, default configuration) and write, per
hypothesis, the terms of the verification energy, a few candidate terms (coverage at three
radii, distortion on 100 probe points, near pairs only, orientation on probe triangles) and
the ground-truth error of its cheap (k = 50) map. ``--report``: which map each candidate
energy would pick, mean error over the pairs; the weighted sum of the pipeline, single terms,
and the product energy over a grid of exponents (the best few, and how flat the grid is
around them).

    OMP_NUM_THREADS=1 python benchmarks/energy_design.py --record --collection TOSCA_r
    OMP_NUM_THREADS=1 python benchmarks/energy_design.py --record --collection FAUST_r --every 2
    python benchmarks/energy_design.py --report benchmarks/results/energy_design_FAUST_r.jsonl \\
        benchmarks/results/energy_design_TOSCA_r.jsonl
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

GRID = {"distortion": [0.25, 0.5, 1], "flipped": [0.5, 1, 1.5, 2], "curvature": [0.5, 1, 1.5, 2],
        "descriptor": [0, 0.25, 0.5], "unc0.01": [1, 2, 3, 4]}
PRIOR = 0.05  # the "none" discount of the pipeline


def record(collection: str, every: int, out: str):
    from scipy.spatial import cKDTree

    from ilc.datasets import open_collection
    from ilc.evaluation import GroundTruthDistances, map_error
    from ilc.pipeline import PipelineConfig, select_hypothesis
    from ilc.verify import DistortionProbe, OrientationProbe, _distances_from

    col = open_collection(collection)
    with open(out, "w") as f:
        for a, b in col.pairs()[::every]:
            t0 = time.perf_counter()
            sa, sb = col.shape(a), col.shape(b)
            gt = GroundTruthDistances(sb, col.correspondence(b), f"{col.name}-{b}")
            # the sum the stored records were made with (no coverage term, no product gate),
            # so that "weighted sum of the pipeline" stays that sum
            sel = select_hypothesis(sa, sb, "auto", 0, PipelineConfig(coverage_weight=0.0, product_gate=None))
            p100 = sa.memo("design_probe", 100, lambda: DistortionProbe.build(sa, 100))
            op = sa.memo("design_orientation", 200, lambda: OrientationProbe.build(sa, 200))
            iu = np.triu_indices(100, 1)
            near = (p100.distances < 0.15)[iu]
            rows = []
            for h, m in zip(sel.hypotheses, sel.maps):
                img = m[p100.samples]
                d = np.stack([_distances_from(sb, int(v))[img] for v in img]) / sb.sqrt_area
                ad = np.abs(0.5 * (d + d.T) - p100.distances)[iu]
                # coverage at three radii from one query (ilc.verify.uncovered_area is one radius,
                # widened where the source is coarser: nearly the same on these equal-resolution pairs)
                dist, _ = cKDTree(sb.vertices[m]).query(sb.vertices)
                dist /= sb.sqrt_area
                area = sb.vertex_areas
                r = {k: h[k] for k in ("name", "energy", "distortion", "flipped", "descriptor", "curvature")}
                r.update(err=100 * map_error(m, col.correspondence(a), gt), d100=float(ad.mean()),
                         d100near=float(ad[near].mean()), oflip=op.flipped(sb, m),
                         **{f"unc{q}": float(area[dist > q].sum() / area.sum()) for q in (0.01, 0.02, 0.04)})
                rows.append(r)
            f.write(json.dumps({"pair": [a, b], "hyps": rows, "s": time.perf_counter() - t0}) + "\n")
            f.flush()


def _pick(rows, score):
    err = []
    for r in rows:
        s = [score(h) * ((1 - PRIOR) if h["name"] == "none" else 1) for h in r["hyps"]]
        err.append(r["hyps"][int(np.argmin(s))]["err"])
    return np.asarray(err)


def report(paths):
    sets = [[json.loads(line) for line in open(p)] for p in paths]
    names = [os.path.basename(p) for p in paths]
    print("mean error of the picked cheap map; " + ", ".join(f"{n}: {len(s)} pairs" for n, s in zip(names, sets)))
    rows = [("best hypothesis of each pair (oracle)", [np.mean([min(h["err"] for h in r["hyps"]) for r in s]) for s in sets]),
            ("weighted sum of the pipeline", [_pick(s, lambda h: h["energy"]).mean() for s in sets])]
    for t in ("distortion", "flipped", "descriptor", "curvature", "d100", "d100near", "oflip", "unc0.01", "unc0.02"):
        rows.append((f"{t} alone", [_pick(s, lambda h, t=t: h[t]).mean() for s in sets]))
    from ilc.pipeline import PRODUCT_WEIGHTS
    from ilc.verify import combine_energy

    w = {("unc0.01" if k == "uncovered" else k): v for k, v in PRODUCT_WEIGHTS.items()}
    rows.append(("product energy, the configured exponents", [_pick(s, lambda h: combine_energy(h, w, "product")).mean() for s in sets]))
    for label, v in rows:
        print(f"{label:<40}" + "".join(f"{x:>10.3f}" for x in v))
    # the product over the grid of exponents
    keys = list(GRID)
    logs = [[(np.log(np.array([[h[k] for k in keys] for h in r["hyps"]]) + 1e-3),
              np.array([h["err"] for h in r["hyps"]]), np.array([h["name"] == "none" for h in r["hyps"]]))
             for r in s] for s in sets]
    score = {}
    for combo in itertools.product(*GRID.values()):
        w = np.array(combo)
        score[combo] = [np.mean([e[np.argmin(X @ w + np.log(1 - PRIOR) * n)] for X, e, n in L]) for L in logs]

    def neighbours(c):
        for i, g in enumerate(GRID.values()):
            j = g.index(c[i])
            for jj in (j - 1, j + 1):
                if 0 <= jj < len(g):
                    yield score[c[:i] + (g[jj],) + c[i + 1:]]

    flat = {c: np.mean([sum(v) for v in neighbours(c)]) for c in score}
    print(f"\nproduct prod_t (term_t + 1e-3) ** w_t over the grid, {'/'.join(keys)}; best by the grid-neighbour mean:")
    for c in sorted(score, key=lambda c: flat[c])[:5]:
        print(f"  w = {c}: " + " ".join(f"{x:.3f}" for x in score[c]) + f"  (sum {sum(score[c]):.2f}, neighbours {flat[c]:.2f})")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--record", action="store_true")
    ap.add_argument("--collection", default="FAUST_r")
    ap.add_argument("--every", type=int, default=1)
    ap.add_argument("--out", default=None)
    ap.add_argument("--report", nargs="*")
    args = ap.parse_args()
    if args.report:
        report(args.report)
    elif args.record:
        record(args.collection, args.every, args.out or f"benchmarks/results/energy_design_{args.collection}.jsonl")
    else:
        ap.error("--record or --report")


if __name__ == "__main__":
    main()
