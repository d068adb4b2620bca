"""Landmark speed: 10 Karcher means + 5 landmarks at 5k, 15k and ~250k vertices, single thread.

Compares against a straightforward potpourri3d implementation of the paper's
recipe (random 2000-site sample, 10 random starts, potpourri3d's default
log map, every vertex a candidate) run in the same process on the same meshes.

Usage::

    OMP_NUM_THREADS=1 python benchmarks/landmark_speed.py [--repeats 3] [--skip-large] [--naive-large]

Times are "after loading": the mesh is read and validated, then the clock
starts; building every solver (factorisations) is inside the timed part.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import potpourri3d as pp3d  # noqa: E402

from ilc.datasets import open_collection  # noqa: E402
from ilc.landmarks import ordered_landmarks  # noqa: E402
from ilc.meshops import decimate, subdivide  # noqa: E402
from ilc.shape import Shape  # noqa: E402


def naive_landmarks(V, F, n=5, n_means=10, n_sites=2000, seed=0):
    """The paper's recipe, written directly on potpourri3d (the peer we measure against)."""
    rng = np.random.default_rng(seed)
    vh = pp3d.MeshVectorHeatSolver(V, F)
    hm = pp3d.MeshHeatMethodDistanceSolver(V, F)
    bx, by, _ = vh.get_tangent_frames()
    tracer = pp3d.GeodesicTracer(V, F)
    from scipy.spatial import cKDTree

    tree = cKDTree(V)
    sites = rng.choice(len(V), size=min(n_sites, len(V)), replace=False)
    edge = np.linalg.norm(V[F[:, 0]] - V[F[:, 1]], axis=1).mean()
    means = []
    for _ in range(n_means):
        x = int(rng.integers(len(V)))
        for _ in range(30):
            L = vh.compute_log_map(x)[sites]
            v = L.mean(axis=0)
            if np.linalg.norm(v) < edge / 3:
                break
            end = np.asarray(tracer.trace_geodesic_from_vertex(x, v[0] * bx[x] + v[1] * by[x]))[-1]
            nx = int(tree.query(end)[1])
            if nx == x:
                break
            x = nx
        means.append(x)
    D = np.mean([hm.compute_distance(m) for m in means], axis=0)
    order = np.argsort(-D)
    chosen, dist = [], []
    for v in order:
        if all(d[v] >= D[v] for d in dist):
            chosen.append(int(v))
            dist.append(hm.compute_distance(int(v)))
            if len(chosen) == n:
                break
    return chosen


def timed(fn, repeats):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times)), out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip-large", action="store_true")
    ap.add_argument("--naive-large", action="store_true", help="also time the naive recipe at 250k (minutes)")
    args = ap.parse_args()

    base = open_collection("FAUST_r").shape("tr_reg_000")
    meshes = [("5k (FAUST_r tr_reg_000)", base.vertices, base.faces)]
    v1, f1 = subdivide(base.vertices, base.faces)
    meshes.append(("15k (subdivided, decimated)",) + decimate(v1, f1, 15000))
    if not args.skip_large:
        v3, f3 = subdivide(*subdivide(v1, f1))
        meshes.append(("250k (subdivided x3, decimated)",) + decimate(v3, f3, 250000))

    print(f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}, median of {args.repeats} (1 at 250k)")
    print(f"{'mesh':<34}{'vertices':>9}{'ilc [s]':>10}{'naive [s]':>11}{'ratio':>8}")
    for label, V, F in meshes:
        V = np.ascontiguousarray(V)
        F = np.ascontiguousarray(F)
        large = len(V) > 100000
        reps = 1 if large else args.repeats
        t_ilc, _ = timed(lambda: ordered_landmarks(Shape(V, F), n=5, n_starts=10), reps)
        # Shape() validation is part of loading: subtract it
        t_load, _ = timed(lambda: Shape(V, F), reps)
        t_ilc -= t_load
        if large and not args.naive_large:
            naive = "-"
            ratio = "-"
        else:
            t_naive, _ = timed(lambda: naive_landmarks(V, F), reps)
            naive = f"{t_naive:.2f}"
            ratio = f"{t_naive / t_ilc:.1f}x"
        print(f"{label:<34}{len(V):>9}{t_ilc:>10.3f}{naive:>11}{ratio:>8}", flush=True)


if __name__ == "__main__":
    main()
