"""``--coarse --fast`` (or ``--preset turbo``, ``ilc match``'s default) on large meshes: FAUST_r pairs
subdivided to ~20k and ~80k vertices.

Midpoint subdivision keeps the original vertices first, so the ground truth of the 5k meshes
still holds. For each level the pair runs twice, with the exact (float32 GEMM) and the
approximate cell search (:func:`ilc.spectral.convert.nearest_neighbors`, ``method="cells"``) in the
final map of step 9 (``ilc.multires.CELL_SEARCH_ABOVE`` set past / below the meshes' size):
seconds from the arrays to the map, ``timings["fine"]``, the mean geodesic error x100 over every
``--every``-th ground-truth point (distances on the subdivided target), and the share of source
vertices both maps send to the same target vertex. Single thread.

    OMP_NUM_THREADS=1 python benchmarks/large_meshes.py [--levels 1,2] [--every 10] [--preset turbo]
        [--searches exact,cells]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pair", default="tr_reg_000,tr_reg_001")
    ap.add_argument("--levels", default="1,2")
    ap.add_argument("--every", type=int, default=10, help="every k-th ground-truth point")
    ap.add_argument("--preset", default="coarse_fast", choices=("coarse_fast", "turbo"),
                    help="the setting of ilc.pipeline (COARSE_FAST, or TURBO: ilc match's default)")
    ap.add_argument("--searches", default="exact,cells", help="final-map searches to run, in this order")
    args = ap.parse_args()

    import ilc
    import ilc.multires as multires
    from ilc.datasets import open_collection
    from ilc.evaluation import GroundTruthDistances, map_error
    from ilc.meshops import subdivide
    from ilc.pipeline import PipelineConfig

    from correspondence import preset  # benchmarks/ is the script's own folder

    setting = preset(args.preset)
    label = "--coarse --fast" if args.preset == "coarse_fast" else "turbo (ilc match's default)"

    col = open_collection("FAUST_r")
    a, b = args.pair.split(",")
    vts_a, vts_b = col.correspondence(a)[:: args.every], col.correspondence(b)[:: args.every]
    print(f"OMP_NUM_THREADS={os.environ['OMP_NUM_THREADS']}; {label}, {a} -> {b} subdivided")
    print(f"{'vertices':>9} {'search':>7} {'seconds':>8} {'fine [s]':>9} {'error':>7} {'same map':>9}")
    cache = tempfile.mkdtemp(prefix="ilc-gt-")
    for level in (int(x) for x in args.levels.split(",")):
        meshes = []
        for name in (a, b):
            s = col.shape(name)
            v, f = s.vertices, s.faces
            for _ in range(level):
                v, f = subdivide(v, f)
            meshes.append((v, f))
        gt = GroundTruthDistances(ilc.Shape(*meshes[1]), vts_b, f"{b}-x{4 ** level}", cache)
        maps = {}
        limits = {"exact": 10 ** 9, "cells": 0}
        for search in args.searches.split(","):
            limit = limits[search]
            multires.CELL_SEARCH_ABOVE = limit  # read by _fine_map there
            t = time.perf_counter()
            src, tgt = ilc.Shape(*meshes[0], name=a), ilc.Shape(*meshes[1], name=b)
            corr = ilc.correspond(src, tgt, config=PipelineConfig(**setting))
            seconds = time.perf_counter() - t
            maps[search] = corr.point_map
            err = 100 * map_error(corr.point_map, vts_a, gt)
            same = np.mean(maps[search] == maps["exact"]) if "exact" in maps else float("nan")
            print(f"{src.n_vertices:>9} {search:>7} {seconds:>8.1f} {corr.timings['fine']:>9.1f} {err:>7.2f} "
                  f"{same:>9.4f}", flush=True)


if __name__ == "__main__":
    main()
