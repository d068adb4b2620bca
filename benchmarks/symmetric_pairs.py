"""How many of the mirror partners among each shape's landmark candidates :func:`symmetric_pairs` finds.

The pipeline's repair and its "relocated" hypotheses exchange the images of symmetric
candidates (the two hands, the two feet): a limb mapped to its mirror partner is mended only
where its pair of candidates is known. For every shape of a collection's test pairs this
script takes the default landmark candidates (``PipelineConfig.n_candidates``, seed 0), their
true mirror partners (slots i != j, each the candidate nearest the other's mirror image by the
symmetric ground truth, ``.sym.vts``, within ``--tol`` sqrt(area)), and
:func:`ilc.matching.symmetric_pairs` with each ``--assignments`` value, and prints

- ``found`` / ``right`` / ``wrong``: pairs returned, of them true mirror partners, others;
- ``complete``: shapes where every true pair is found;
- ``changed``: shapes whose pairs with the last value differ from those with the first.

``--changed-pairs FILE``: the test pairs with a changed shape as source or target (one "A B" a
line), the only pairs whose default ZoomOut maps the last value can change (the forward run
uses the source's pairs, the reverse check's run the target's); ``--changed-sources FILE``:
those with a changed source (all a forward-only run, e.g. ICP, can change).

Usage::

    OMP_NUM_THREADS=1 python benchmarks/symmetric_pairs.py --collection TOSCA_r --assignments 3,8 \\
        [--changed-pairs PAIRS] [--changed-sources PAIRS]

~1 s a shape.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def mirror_partners(shape, cands, vts, sym_vts, tol: float) -> set[tuple[int, int]]:
    """Slot pairs (i, j), i < j, of candidates that are each other's mirror partner."""
    from ilc.geodesics import geodesic_distance

    d = np.stack([geodesic_distance(shape, int(v)) for v in cands.indices]) / shape.sqrt_area
    # a candidate's mirror image: the symmetric partner of its nearest template point (what
    # ilc.evaluation.carry_points does, from the distances already at hand)
    mirrors = sym_vts[np.argmin(d[:, vts], axis=1)]
    partner = [int(np.argmin(d[:, m])) if d[:, m].min() <= tol else -1 for m in mirrors]
    return {(i, j) for i, j in enumerate(partner) if j > i and partner[j] == i}


def main():
    from ilc.datasets import open_collection
    from ilc.matching import landmark_candidates, symmetric_pairs
    from ilc.pipeline import PipelineConfig

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--collection", default="TOSCA_r")
    ap.add_argument("--assignments", default="3,8", help="comma-separated n_assignments values")
    ap.add_argument("--tol", type=float, default=0.15, help="mirror partner tolerance, x sqrt(area)")
    ap.add_argument("--changed-pairs", default=None, metavar="FILE")
    ap.add_argument("--changed-sources", default=None, metavar="FILE")
    args = ap.parse_args()

    values = [int(v) for v in args.assignments.split(",")]
    col = open_collection(args.collection)
    pairs = col.pairs()
    names = sorted({n for p in pairs for n in p})
    n_cand = PipelineConfig().n_candidates
    stats = {v: {"found": 0, "right": 0, "complete": 0} for v in values}
    n_true = 0
    changed = set()
    for name in names:
        shape = col.shape(name)
        cands = landmark_candidates(shape, n=n_cand, seed=0)
        truth = mirror_partners(shape, cands, col.correspondence(name),
                                col.correspondence(name, symmetric=True), args.tol)
        n_true += len(truth)
        got = {}
        for v in values:
            got[v] = {tuple(map(int, p)) for p in symmetric_pairs(cands, n_assignments=v)}
            stats[v]["found"] += len(got[v])
            stats[v]["right"] += len(got[v] & truth)
            stats[v]["complete"] += truth <= got[v]
        if got[values[0]] != got[values[-1]]:
            changed.add(name)
    print(f"{col.name}: {len(names)} shapes, {n_cand} candidates each, {n_true} true mirror pairs "
          f"(tolerance {args.tol} sqrt(area))")
    print(f"{'assignments':>12} {'found':>6} {'right':>6} {'wrong':>6} {'complete':>9}")
    for v in values:
        s = stats[v]
        print(f"{v:>12} {s['found']:>6} {s['right']:>6} {s['found'] - s['right']:>6} "
              f"{s['complete']:>5} / {len(names)}")
    touched = [p for p in pairs if p[0] in changed or p[1] in changed]
    sources = [p for p in pairs if p[0] in changed]
    print(f"shapes whose pairs change from {values[0]} to {values[-1]}: {len(changed)} "
          f"({', '.join(sorted(changed)) or '-'}); test pairs with one as source or target: "
          f"{len(touched)} of {len(pairs)}, as source: {len(sources)}")
    for path, rows in ((args.changed_pairs, touched), (args.changed_sources, sources)):
        if path:
            tmp = f"{path}.tmp"
            with open(tmp, "w") as f:
                f.writelines(f"{a} {b}\n" for a, b in rows)
            os.replace(tmp, path)


if __name__ == "__main__":
    main()
