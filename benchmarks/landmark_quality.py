"""Landmark quality on FAUST_r (and TOSCA_r): repeatability, seed stability, invariance, density.

Usage::

    OMP_NUM_THREADS=1 python benchmarks/landmark_quality.py [--collection FAUST_r] [--seeds 5]
        [--limit N] [--json results.json]

Prints a table; every number in the landmark-quality table (docs/measurements.md, and the README's summary of it) comes from here.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from ilc.datasets import open_collection
from ilc.evaluation import landmark_set_repeatability
from ilc.geodesics import geodesic_distance
from ilc.landmarks import ordered_landmarks
from ilc.meshops import subdivide
from ilc.shape import Shape


def rotation(seed: int) -> np.ndarray:
    q, _ = np.linalg.qr(np.random.default_rng(seed).standard_normal((3, 3)))
    return q * np.sign(np.linalg.det(q))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--collection", default="FAUST_r")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--limit", type=int, default=None, help="only the first N shapes / pairs")
    ap.add_argument("--n", type=int, default=5)
    ap.add_argument("--aggregate", default="softmin")
    ap.add_argument("--peak-depth", type=float, default=0.03)
    ap.add_argument("--starts", default="fps", help="fps (default, seed-independent) or random (the paper)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()

    col = open_collection(args.collection)
    names = col.names()[: args.limit] if args.limit else col.names()
    kw = dict(n=args.n, aggregate=args.aggregate, peak_depth=args.peak_depth, starts=args.starts)
    t0 = time.perf_counter()
    lms = {}
    stable = 0
    near_stable = 0
    for name in names:
        shape = col.shape(name)
        sets = []
        for seed in range(args.seeds):
            lm = ordered_landmarks(shape, seed=seed, **kw)
            sets.append(lm.indices)
            if seed == 0:
                lms[name] = lm.indices
        stable += len({tuple(sorted(x.tolist())) for x in sets}) == 1
        # "same set up to 0.02 sqrt(area)": every landmark of every seed near one of seed 0's
        d0 = geodesic_distance(shape, sets[0])
        near_stable += all(len(x) == len(sets[0]) and d0[x].max() <= 0.02 * shape.sqrt_area for x in sets)
        shape.__dict__.pop("vector_heat_solver", None)  # keep memory flat over 100 shapes
    seed_stability = stable / len(names)
    near_stability = near_stable / len(names)

    pairs = [p for p in col.pairs() if p[0] in lms and p[1] in lms]
    if args.limit:
        pairs = pairs[: args.limit]
    rep = []
    for a, b in pairs:
        rep.append(
            landmark_set_repeatability(
                col.shape(a), lms[a], col.shape(b), lms[b], col.correspondence(a), col.correspondence(b)
            )
        )
    rep = np.asarray(rep)

    # invariance: rotated + scaled copy of a few shapes gives identical landmarks
    inv_ok = 0
    density = []
    probe = names[:: max(1, len(names) // 10)][:10]
    for i, name in enumerate(probe):
        s = col.shape(name)
        base = ordered_landmarks(s, seed=0, **kw).indices
        moved = Shape(2.7 * s.vertices @ rotation(i).T + 5.0, s.faces)
        inv_ok += np.array_equal(ordered_landmarks(moved, seed=0, **kw).indices, base)
        # density: subdivide the faces on one side (x above the median) once
        x = s.vertices[s.faces].mean(axis=1)[:, 0]
        v2, f2 = subdivide(s.vertices, s.faces, x > np.median(x))
        dense = Shape(v2, f2)
        got = ordered_landmarks(dense, seed=0, **kw).indices
        # original vertices keep their indices; compare each base landmark to the nearest new one
        d = geodesic_distance(dense, got)
        density.append(float(np.max(d[base]) / s.sqrt_area))
    density = np.asarray(density)
    seconds = time.perf_counter() - t0

    rows = [
        ("shapes", len(names)),
        ("pairs", len(pairs)),
        ("set repeatability (first 4 within 0.05 sqrt(area))", f"{rep.mean():.3f}"),
        ("pairs with all 4 repeated", f"{np.mean(rep == 1):.3f}"),
        (f"seed stability (identical set for seeds 0..{args.seeds - 1})", f"{seed_stability:.3f}"),
        ("seed stability (same set within 0.02 sqrt(area))", f"{near_stability:.3f}"),
        ("rotation+scale invariance (identical)", f"{inv_ok}/{len(probe)}"),
        ("density: half subdivided, max landmark shift / sqrt(area)", f"{density.max():.4f} (mean {density.mean():.4f})"),
        ("seconds", f"{seconds:.0f}"),
    ]
    print(
        f"\n{args.collection}: landmark quality (n={args.n}, starts={args.starts}, "
        f"aggregate={args.aggregate}, peak_depth={args.peak_depth})"
    )
    w = max(len(r[0]) for r in rows)
    for k, v in rows:
        print(f"  {k:<{w}}  {v}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({k: str(v) for k, v in rows}, fh, indent=1)


if __name__ == "__main__":
    main()
