"""How far the hard pairs are from an isometry, and what right landmarks would do for them.

The pipeline's maps rest on the shapes being near-isometric: descriptors, ZoomOut and the
verification energy all assume that geodesic distances survive the map. For each ``--pairs``
entry ``A:B`` this script prints

- ``gap``: the mean over ``--samples`` ground-truth points (the same template points on both
  shapes, seed 0) of ``|d_A(x, y) - d_B(x', y')| / sqrt(area_B)``: how much the true map
  stretches distances (0 for an isometry);
- ``gap_max``: the largest per-point mean of the same (one region that is glued or
  stretched shows here);
- ``gt5``: the error x100 of the one-way default map (``reverse_check=False``) given the
  source's first 5 landmarks and their ground-truth images (``ilc.evaluation.carry_points``:
  the image of the template point geodesically nearest) as ``landmarks`` (the best the
  matcher could hand over), ``gtN``: the same given ``--spread`` ground-truth pairs at random
  template points (seed 1: spread over the body, not only at its extremities), and ``none``:
  the same without landmarks. ``--set KEY=VALUE`` (repeatable, JSON values) changes the
  ``PipelineConfig`` of all three maps (e.g. ``--set landmark_weight=1``).

Usage::

    OMP_NUM_THREADS=1 python benchmarks/isometry_gap.py --collection TOSCA_r \\
        --pairs victoria2:victoria21 victoria10:victoria21 victoria0:victoria23

~10 s a pair (the maps); ``--no-maps`` prints the gaps alone (~1 s a pair).
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def distance_gap(shape_a, shape_b, vts_a, vts_b, samples: int, seed: int = 0) -> tuple[float, float]:
    """(mean, largest per-point mean) of ``|d_A - d_B| / sqrt(area_B)`` over sampled template points."""
    from ilc.geodesics import geodesic_distance

    idx = np.random.default_rng(seed).choice(len(vts_a), size=min(samples, len(vts_a)), replace=False)
    da = np.array([geodesic_distance(shape_a, int(vts_a[i]))[vts_a[idx]] for i in idx]) / shape_a.sqrt_area
    db = np.array([geodesic_distance(shape_b, int(vts_b[i]))[vts_b[idx]] for i in idx]) / shape_b.sqrt_area
    gap = np.abs(da - db)
    return float(gap.mean()), float(gap.mean(axis=1).max())


def main(argv=None) -> None:
    import ilc
    from ilc.datasets import open_collection
    from ilc.evaluation import GroundTruthDistances, map_error
    from correspondence import parse_overrides  # benchmarks/ is on sys.path when run as a script
    from given_landmarks import given_pairs
    from ilc.pipeline import PipelineConfig

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--collection", default="TOSCA_r", help="a name under the data root, or a path")
    ap.add_argument("--pairs", nargs="+", required=True, metavar="A:B")
    ap.add_argument("--samples", type=int, default=25)
    ap.add_argument("--spread", type=int, default=10, help="ground-truth pairs at random template points (gtN)")
    ap.add_argument("--no-maps", action="store_true")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="PipelineConfig field for the maps (JSON value), repeatable")
    args = ap.parse_args(argv)

    col = open_collection(args.collection)
    cfg = PipelineConfig(**{"reverse_check": False, **parse_overrides(args.set)})
    print(f"{'pair':<28} {'gap':>6} {'gap_max':>8} {'gt5':>7} {'gt' + str(args.spread):>7} {'none':>7}")
    for pair in args.pairs:
        a, b = pair.split(":")
        sa, sb = col.shape(a), col.shape(b)
        va, vb = col.correspondence(a), col.correspondence(b)
        gap, gap_max = distance_gap(sa, sb, va, vb, args.samples)
        row = f"{a + ' -> ' + b:<28} {gap:6.3f} {gap_max:8.3f}"
        if not args.no_maps:
            gt = GroundTruthDistances(sb, vb, f"{args.collection}-{b}")
            given = ilc.correspond(sa, sb, landmarks=given_pairs(col, a, b), config=cfg)
            spread = np.random.default_rng(1).choice(len(va), size=args.spread, replace=False)
            spread_map = ilc.correspond(sa, sb, landmarks=np.c_[va[spread], vb[spread]], config=cfg)
            none = ilc.correspond(sa, sb, landmarks="none", config=cfg)
            row += "".join(f" {100 * map_error(c.point_map, va, gt):7.2f}" for c in (given, spread_map, none))
        print(row, flush=True)


if __name__ == "__main__":
    main()
