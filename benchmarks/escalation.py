"""Turbo with its close calls computed again by the accurate pipeline (``PipelineConfig.escalate``).

Each pair of the test list runs :func:`ilc.correspond` once with ``TURBO`` and ``escalate={}``
(the library's accurate default for the second run, ``ilc match --escalate``). Per pair: the
error x100 of the returned map, whether it was escalated, the first (turbo) run's seconds and the
total. Summary: the mean / median error, the share of pairs escalated, the maps above 5, and the
summed seconds of the turbo runs alone against the total (the time escalation adds).

Usage::

    OMP_NUM_THREADS=1 python benchmarks/escalation.py --collection TOSCA_r [--every 1] \\
        [--to accurate|one_way|fast] [--pairs FILE] [--out benchmarks/results/TOSCA_r.turbo_escalate.jsonl]

``--to``: the settings of the second run: the accurate default (``{}``, ``ilc match --escalate``),
the same without its reverse check (``one_way``) or :data:`ilc.pipeline.FAST` (``fast``).
``--pairs``: only these pairs of the list (a file of "A B" lines), e.g. the escalated ones of an
earlier run (the others' maps are turbo's).

``--out`` writes one JSON record a pair (``pair``, ``error``, ``escalated``, ``turbo_seconds``,
``seconds``, ``hypothesis``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, os.path.dirname(__file__))

import numpy as np  # noqa: E402

from correspondence import preset, selected_pairs  # noqa: E402

#: ``--to``: the second run's settings (``PipelineConfig.escalate``)
SECOND_RUNS = {"accurate": {}, "one_way": {"reverse_check": False}, "fast": preset("fast")}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--collection", default="FAUST_r")
    ap.add_argument("--every", type=int, default=1, help="every k-th pair of the test list")
    ap.add_argument("--out", default=None, help="write one JSON record a pair here")
    ap.add_argument("--to", default="accurate", choices=tuple(SECOND_RUNS), help="the second run's settings")
    ap.add_argument("--pairs", default=None, help="only these pairs (a file of 'A B' lines)")
    args = ap.parse_args()

    import ilc
    from ilc.datasets import open_collection
    from ilc.evaluation import GroundTruthDistances, map_error
    from ilc.pipeline import PipelineConfig

    warnings.filterwarnings("ignore")
    col = open_collection(args.collection)
    cfg = PipelineConfig(**{**preset("turbo"), "escalate": SECOND_RUNS[args.to]})
    pairs = selected_pairs(col, args.every, None, args.pairs)
    print(f"{args.collection}, {len(pairs)} pairs, turbo + escalate={cfg.escalate}; "
          f"OMP_NUM_THREADS={os.environ['OMP_NUM_THREADS']}")
    print(f"{'pair':<28}{'error':>8}{'escalated':>10}{'turbo s':>9}{'total s':>9}")
    rows = []
    out = open(args.out, "w") if args.out else None
    for a, b in pairs:
        sa, sb = col.shape(a), col.shape(b)
        vts_a = col.correspondence(a)
        gt = GroundTruthDistances(sb, col.correspondence(b), f"{col.name}-{b}")
        t0 = time.perf_counter()
        corr = ilc.correspond(sa, sb, config=cfg)
        total = time.perf_counter() - t0
        turbo = total - corr.timings.get("escalate", 0.0)
        err = 100 * map_error(corr.point_map, vts_a, gt)
        rows.append((err, corr.escalated, turbo, total))
        print(f"{a + ' -> ' + b:<28}{err:>8.2f}{'yes' if corr.escalated else '':>10}{turbo:>9.2f}{total:>9.2f}", flush=True)
        if out:
            out.write(json.dumps({"pair": [a, b], "error": err, "escalated": corr.escalated, "turbo_seconds": turbo,
                                  "seconds": total, "hypothesis": corr.hypothesis}) + "\n")
            out.flush()
    if out:
        out.close()
    e = np.array([r[0] for r in rows])
    esc = np.array([r[1] for r in rows])
    t_turbo, t_total = sum(r[2] for r in rows), sum(r[3] for r in rows)
    print(f"mean {e.mean():.3f}, median {np.median(e):.3f}, maps > 5: {(e > 5).sum()}; escalated {esc.sum()} of "
          f"{len(e)} ({esc.mean():.1%}); summed seconds: turbo runs {t_turbo:.1f}, total {t_total:.1f} "
          f"({t_total / t_turbo:.2f}x)")


if __name__ == "__main__":
    main()
