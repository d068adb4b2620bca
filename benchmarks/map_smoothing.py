"""The final map's smoothing (``PipelineConfig.smooth_iterations``): error before and after, per pair.

Each pair's map is computed once with the smoothing off, then smoothed as :func:`ilc.correspond`
would (:func:`ilc.smoothing.smooth_point_map`), so both numbers come from the same map.

Usage::

    OMP_NUM_THREADS=1 python benchmarks/map_smoothing.py --collection TOSCA_r --every 10 \\
        [--preset accurate|turbo|fast|coarse_fast] [--method zoomout|icp|...] [--iterations 20]

Prints one row per pair (error x100 before / after, images moved, milliseconds) and a summary:
mean and median error before and after, pairs better / worse by more than 0.05 and 0.5, the
largest increase, and the median time of the smoothing.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, os.path.dirname(__file__))

import numpy as np  # noqa: E402

from correspondence import preset  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--collection", default="FAUST_r")
    ap.add_argument("--every", type=int, default=10, help="every k-th pair of the test list")
    ap.add_argument("--offset", type=int, default=0, help="start at this pair of the list")
    ap.add_argument("--preset", default="turbo", choices=("accurate", "turbo", "fast", "coarse_fast"))
    ap.add_argument("--method", default="zoomout")
    ap.add_argument("--iterations", type=int, default=20)
    args = ap.parse_args()

    import ilc
    from ilc.datasets import open_collection
    from ilc.evaluation import GroundTruthDistances, map_error
    from ilc.pipeline import PipelineConfig
    from ilc.smoothing import smooth_point_map

    warnings.filterwarnings("ignore")
    col = open_collection(args.collection)
    settings = {} if args.preset == "accurate" else preset(args.preset)
    cfg = PipelineConfig(**{**settings, "smooth_iterations": 0})
    pairs = col.pairs()[args.offset :: args.every]
    print(f"{args.collection}, {len(pairs)} pairs (every {args.every}th from {args.offset}), preset {args.preset}, "
          f"method {args.method}, at most {args.iterations} steps; OMP_NUM_THREADS={os.environ['OMP_NUM_THREADS']}")
    print(f"{'pair':<28}{'before':>8}{'after':>8}{'moved':>8}{'ms':>7}")
    rows = []
    for a, b in pairs:
        sa, sb = col.shape(a), col.shape(b)
        vts_a = col.correspondence(a)
        gt = GroundTruthDistances(sb, col.correspondence(b), f"{col.name}-{b}")
        raw = ilc.correspond(sa, sb, method=args.method, config=cfg).point_map
        smooth_point_map(sa, sb, raw, 1)  # the weights and the target's rings, built once per shape
        t0 = time.perf_counter()
        smoothed = smooth_point_map(sa, sb, raw, args.iterations)
        ms = 1000 * (time.perf_counter() - t0)
        before, after = 100 * map_error(raw, vts_a, gt), 100 * map_error(smoothed, vts_a, gt)
        moved = float(np.mean(smoothed != raw))
        rows.append((before, after, ms))
        print(f"{a + ' -> ' + b:<28}{before:>8.2f}{after:>8.2f}{moved:>8.1%}{ms:>7.1f}", flush=True)
    r = np.array(rows)
    d = r[:, 1] - r[:, 0]
    print(f"mean {r[:, 0].mean():.3f} -> {r[:, 1].mean():.3f}; median {np.median(r[:, 0]):.3f} -> "
          f"{np.median(r[:, 1]):.3f}; better by > 0.05: {(d < -0.05).sum()}, worse by > 0.05: {(d > 0.05).sum()}; "
          f"by > 0.5: {(d < -0.5).sum()} / {(d > 0.5).sum()}; largest increase {d.max():+.3f}; "
          f"smoothing median {np.median(r[:, 2]):.1f} ms")


if __name__ == "__main__":
    main()
