"""Dense maps across resolutions: the default pipeline (or ``--preset turbo``, ``ilc match``'s
default) with the target remeshed three ways.

For pairs spread over a collection, the source stays as it is and the target is
- ``same``: as given (~5k vertices on FAUST_r / TOSCA_r);
- ``decimated``: quadric-decimated to ``--decimate`` vertices (other connectivity, coarser);
- ``half-fine``: the faces on one side of the median x coordinate subdivided once (~2.5x the
  vertices, half the surface 4x denser: two resolutions in one mesh).
Errors are geodesic on the remeshed target, / sqrt(its area), x100. Ground truth: subdivision
keeps the original vertices (same indices); on the decimated mesh each ground-truth vertex is
replaced by the nearest decimated vertex (Euclidean), which adds about half an edge length.

    OMP_NUM_THREADS=1 python benchmarks/cross_resolution.py [--collection FAUST_r] [--pairs 10] [--preset turbo]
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
    ap.add_argument("--collection", default="FAUST_r")
    ap.add_argument("--pairs", type=int, default=10)
    ap.add_argument("--decimate", type=int, default=2500)
    ap.add_argument("--preset", default=None, choices=("turbo", "coarse_fast", "fast"),
                    help="a setting of ilc.pipeline instead of the library's default (turbo: ilc match's default)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a PipelineConfig field on top (value as JSON), e.g. --set fine_steps=2")
    args = ap.parse_args()

    from scipy.spatial import cKDTree

    import ilc
    from ilc.datasets import open_collection
    from ilc.evaluation import GroundTruthDistances, map_error
    from ilc.meshops import decimate, subdivide

    from correspondence import parse_overrides, preset  # this folder's harness: the same --preset / --set

    col = open_collection(args.collection)
    config = ilc.PipelineConfig(**{**preset(args.preset), **parse_overrides(args.set)})
    pairs = col.pairs()[:: max(1, len(col.pairs()) // args.pairs)][: args.pairs]
    cache = tempfile.mkdtemp(prefix="ilc-xres-")  # ground-truth tables of the remeshed targets
    variants = ("same", "decimated", "half-fine")
    print(f"{col.name}: target as given, decimated to ~{args.decimate} vertices, half subdivided; error x100; "
          f"{args.preset or 'the default'} pipeline{' with ' + ', '.join(args.set) if args.set else ''}")
    print(f"{'pair':<28}" + "".join(f"{v:>12}" for v in variants) + f"{'vertices':>20}{'seconds':>20}")
    errs = {v: [] for v in variants}
    for a, b in pairs:
        src, tgt = col.shape(a), col.shape(b)
        vts_a, vts_b = col.correspondence(a), col.correspondence(b)
        row, sizes, secs = [], [], []
        for v in variants:
            if v == "same":
                shape, vts = tgt, vts_b
            elif v == "decimated":
                dv, df = decimate(tgt.vertices, tgt.faces, args.decimate)
                shape = ilc.Shape(dv, df, name=f"{b}-dec")
                vts = cKDTree(dv).query(tgt.vertices[vts_b])[1]
            else:
                x = tgt.vertices[tgt.faces].mean(axis=1)[:, 0]
                sv, sf = subdivide(tgt.vertices, tgt.faces, x > np.median(x))
                shape = ilc.Shape(sv, sf, name=f"{b}-half")
                vts = vts_b  # subdivision keeps the original vertices first, in order
            t = time.perf_counter()
            corr = ilc.correspond(src, shape, config=config)
            secs.append(time.perf_counter() - t)
            gt = GroundTruthDistances(shape, vts, f"{col.name}-{b}-{v}", cache)
            e = 100 * map_error(corr.point_map, vts_a, gt)
            errs[v].append(e)
            row.append(e)
            sizes.append(shape.n_vertices)
        print(f"{a + ' -> ' + b:<28}" + "".join(f"{e:>12.2f}" for e in row)
              + f"{'/'.join(map(str, sizes)):>20}{'/'.join(f'{s:.1f}' for s in secs):>20}", flush=True)
    print(f"{'mean':<28}" + "".join(f"{np.mean(errs[v]):>12.2f}" for v in variants))
    print(f"{'median':<28}" + "".join(f"{np.median(errs[v]):>12.2f}" for v in variants))
    print(f"{'maps > 5':<28}" + "".join(f"{int(np.sum(np.array(errs[v]) > 5)):>12d}" for v in variants))


if __name__ == "__main__":
    main()
