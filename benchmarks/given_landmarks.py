"""Your own landmarks: maps from right landmark pairs given to ilc and to pyFM.

For each pair of the test list (every ``--every``-th, as the pyFM rows elsewhere), the source's
first 5 ilc landmarks (``ilc.ordered_landmarks``) with their ground-truth images on the target
(``ilc.evaluation.carry_points``) are handed over as ``landmarks`` (what ``ilc match
--landmarks FILE`` does with a file of pairs). Variants:

- ``turbo``: ``ilc match``'s default (``PipelineConfig(**TURBO)``: the map made on ~700-vertex
  copies, the given vertices moved to the copies along the surface, ``given_snap="surface"``);
- ``turbo-nearest``: the same with the given vertices moved to the copies' vertices nearest in
  3D (``given_snap="nearest"``, how turbo did it before);
- ``accurate``: ``ilc match --accurate`` (``PipelineConfig()``, everything at full resolution);
- ``pyfm``: pyFM 1.3.1's standard pipeline (as in ``correspondence.py``) with the same pairs as
  ``preprocess(landmarks=...)``.

Prints one line a pair (error x100, mean geodesic error / sqrt(area)) and a summary: mean,
median, maps above 5, and how often each variant beats pyFM. ``--out FILE`` keeps the lines as
JSON (one object a pair). ``--set KEY=VALUE`` (repeatable, JSON values, as in
``correspondence.py``) changes a field of the ilc variants' ``PipelineConfig``.

    OMP_NUM_THREADS=1 python benchmarks/given_landmarks.py --collection TOSCA_r --every 3 \\
        --out benchmarks/results/TOSCA_r.given_landmarks.jsonl
    OMP_NUM_THREADS=1 python benchmarks/given_landmarks.py --collection TOSCA_r \\
        --pairs victoria1:victoria25 --variants turbo,turbo-nearest
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

VARIANTS = ("turbo", "turbo-nearest", "accurate", "pyfm")


def given_pairs(col, a: str, b: str, n: int = 5) -> np.ndarray:
    """(n, 2) int64: the source's first ``n`` landmarks and their ground-truth images on the target."""
    import ilc
    from ilc.evaluation import carry_points

    sa = col.shape(a)
    landmarks = ilc.ordered_landmarks(sa, n=n).indices
    return np.c_[landmarks, carry_points(sa, col.correspondence(a), col.correspondence(b), landmarks)].astype(np.int64)


def run_variant(name: str, col, a: str, b: str, pairs: np.ndarray, pyfm_cache: dict, overrides=None) -> np.ndarray:
    """The source -> target point map of one variant, from the files (nothing cached but pyFM's meshes)."""
    import ilc
    from ilc.pipeline import TURBO, PipelineConfig

    if name == "pyfm":
        from correspondence import _pyfm_mesh, run_pyfm  # benchmarks/ is on sys.path when run as a script

        mt, ms = _pyfm_mesh(col, b, pyfm_cache), _pyfm_mesh(col, a, pyfm_cache)
        return run_pyfm(mt, ms, landmarks=pairs[:, ::-1])  # pyFM wants (mesh1 = target, mesh2 = source)
    fields = {"turbo": {**TURBO}, "turbo-nearest": {**TURBO, "given_snap": "nearest"}, "accurate": {}}[name]
    cfg = PipelineConfig(**{**fields, **(overrides or {})})
    source, target = ilc.Shape.from_file(col.mesh_path(a)), ilc.Shape.from_file(col.mesh_path(b))
    return ilc.correspond(source, target, landmarks=pairs, config=cfg).point_map


def main(argv=None) -> None:
    from ilc.datasets import open_collection
    from ilc.evaluation import GroundTruthDistances, map_error

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--collection", default="FAUST_r", help="a name under the data root, or a path")
    ap.add_argument("--every", type=int, default=3, help="every k-th pair of the test list")
    ap.add_argument("--limit", type=int, default=None)
    ap.add_argument("--pairs", nargs="+", default=None, metavar="A:B", help="these pairs instead of the list's")
    ap.add_argument("--variants", default=",".join(VARIANTS), help="comma-separated: " + ", ".join(VARIANTS))
    ap.add_argument("--out", default=None, help="JSON lines, one a pair")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="PipelineConfig field of the ilc variants (JSON value), repeatable")
    args = ap.parse_args(argv)
    from correspondence import parse_overrides  # benchmarks/ is on sys.path when run as a script

    overrides = parse_overrides(args.set)
    variants = [v for v in args.variants.split(",") if v]
    unknown = sorted(set(variants) - set(VARIANTS))
    if unknown:
        raise SystemExit(f"unknown variants: {', '.join(unknown)} (known: {', '.join(VARIANTS)})")

    col = open_collection(args.collection)
    if args.pairs:
        pairs_list = [tuple(p.split(":", 1)) for p in args.pairs]
    else:
        pairs_list = col.pairs()[:: max(1, args.every)][: args.limit]
    errors = {v: [] for v in variants}
    cache: dict = {}
    out = open(args.out, "w") if args.out else None
    print(f"{'pair':<28}" + "".join(f"{v:>15}" for v in variants) + "   (error x100)")
    try:
        for a, b in pairs_list:
            pairs = given_pairs(col, a, b)
            gt = GroundTruthDistances(col.shape(b), col.correspondence(b), f"{col.name}-{b}")
            rec = {"pair": [a, b], "landmarks": pairs.tolist(), "errors": {}, "seconds": {}}
            for v in variants:
                t = time.perf_counter()
                point_map = run_variant(v, col, a, b, pairs, cache, overrides)
                rec["seconds"][v] = time.perf_counter() - t
                rec["errors"][v] = 100 * map_error(point_map, col.correspondence(a), gt)
                errors[v].append(rec["errors"][v])
            print(f"{a + ' -> ' + b:<28}" + "".join(f"{rec['errors'][v]:>15.2f}" for v in variants), flush=True)
            if out:
                out.write(json.dumps(rec) + "\n")
                out.flush()
    finally:
        if out:
            out.close()
    e = {v: np.asarray(errors[v]) for v in variants}
    n = len(pairs_list)
    changed = "".join(f", {item}" for item in args.set)
    chosen = "as given" if args.pairs else f"one in {args.every} of the list"
    print(f"\n{col.name}, {n} pairs ({chosen}), 5 right landmark pairs given{changed}")
    print(f"{'':<28}" + "".join(f"{v:>15}" for v in variants))
    for label, fn in [("mean", np.mean), ("median", np.median), ("maps above 5", lambda x: int((x > 5).sum()))]:
        print(f"{label:<28}" + "".join(f"{fn(e[v]):>15.2f}" if label != "maps above 5" else f"{fn(e[v]):>15d}"
                                       for v in variants))
    if "pyfm" in e:
        print(f"{'lower error than pyFM':<28}" + "".join(
            f"{'-':>15}" if v == "pyfm" else f"{np.mean(e[v] < e['pyfm']):>14.0%} " for v in variants))


if __name__ == "__main__":
    main()
