"""Close calls of the default pipeline: its own refined rivals, their errors, and a few more cues.

For each pair it runs the default (``ilc.correspond``), takes the returned map and the rivals the
choice was made among (``Correspondence.alternatives`` / ``alternative_maps``; where the reverse
check kept the reverse run, that run's rivals turned round) and prints, per map:

- ``err``: mean geodesic error x100 (sqrt-area), as in ``benchmarks/correspondence.py``;
- ``ratio``: its ranking energy over the returned map's (``score``; > 1: the pipeline preferred
  the returned one);
- ``dis``: share of 300 random source vertices it sends more than 0.05 sqrt(area) (Euclidean)
  from where the returned map sends them;
- ``d64``: geodesic distortion on 64 farthest-point samples (``verify.DistortionProbe``; the
  pipeline's own probe has 20);
- ``flip``: area share of triangles it turns over (``verify.flipped_fraction``);
- ``tip``: log heat kernel signature residual (6 unit-area times, 1e-3..3e-2) on the source
  vertices within 0.12 sqrt(area) of the source's first five landmark candidates, the parts
  (head, hands, feet, paws) that stay nearly rigid when a body bends.

The returned map is polished (``k_polish``), the rivals are not, which favours it slightly in
``d64``, ``flip`` and ``tip``. ``--report`` counts, over the rivals that disagree with the returned
map on >= 20 % of the shape, score within 1.5x and differ from it in error by > 2, how often each
cue ranks the two as the ground truth does.

Usage::

    OMP_NUM_THREADS=1 python benchmarks/close_calls.py --collection TOSCA_r --pairs A:B ... \\
        --out benchmarks/results/close_calls_TOSCA_r.jsonl
    python benchmarks/close_calls.py --report benchmarks/results/close_calls_*.jsonl
"""

from __future__ import annotations

import argparse
import json
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

TIP_RADIUS = 0.12
TIP_TIMES = np.geomspace(1e-3, 3e-2, 6)


def tip_vertices(shape, n: int = 5, radius: float = TIP_RADIUS) -> np.ndarray:
    """Source vertices within ``radius`` sqrt(area) of the shape's first ``n`` landmark candidates."""
    from ilc.geodesics import geodesic_distance
    from ilc.matching import landmark_candidates

    near = [np.flatnonzero(geodesic_distance(shape, int(v)) / shape.sqrt_area < radius)
            for v in landmark_candidates(shape).indices[:n]]
    return np.unique(np.concatenate(near))


def log_hks(shape) -> np.ndarray:
    """(n, 6) log HKS at ``TIP_TIMES``, as if the shape had unit area."""
    from ilc.spectral.descriptors import hks

    evals, evecs = shape.eigenbasis(100)
    return np.log(np.maximum(hks(evals * shape.area, evecs * np.sqrt(shape.area), TIP_TIMES), 1e-12))


def measure(col, a: str, b: str) -> dict:
    import ilc
    from ilc.evaluation import GroundTruthDistances, map_error
    from ilc.verify import DistortionProbe, flipped_fraction

    source, target = col.shape(a), col.shape(b)
    gt = GroundTruthDistances(target, col.correspondence(b), f"{col.name}-{b}")
    corr = ilc.correspond(source, target)
    maps = [corr.point_map] + [pm for _, pm in corr.alternative_maps]
    names = [corr.hypothesis] + [alt["name"] for alt in corr.alternatives]
    scores = [corr.score] + [alt["score"] for alt in corr.alternatives]
    probe = DistortionProbe.build(source, 64)
    tips = tip_vertices(source)
    h_source, h_target = log_hks(source), log_hks(target)
    probe_vertices = np.random.default_rng(0).choice(source.n_vertices, 300, replace=False)
    kept = target.vertices[corr.point_map[probe_vertices]]
    rows = []
    for name, score, pm in zip(names, scores, maps):
        moved = np.linalg.norm(target.vertices[pm[probe_vertices]] - kept, axis=1) > 0.05 * target.sqrt_area
        rows.append({
            "name": name,
            "err": 100 * map_error(pm, col.correspondence(a), gt),
            "ratio": float(score / corr.score),
            "dis": float(moved.mean()),
            "d64": probe.distortion(target, pm),
            "flip": flipped_fraction(source, target, pm),
            "tip": float(np.abs(h_source[tips] - h_target[pm[tips]]).mean()),
        })
    return {"pair": [a, b], "maps": rows}


CUES = ("ratio", "d64", "flip", "tip")


def report(paths) -> None:
    records = [json.loads(line) for p in paths for line in open(p)]
    right = {c: 0 for c in CUES}
    total = 0
    oracle = []
    for r in records:
        kept, rivals = r["maps"][0], r["maps"][1:]
        print(f"{r['pair'][0] + ' -> ' + r['pair'][1]:<28}" + "".join(
            f" {m['name'][:26]:<26} err {m['err']:5.1f} ratio {m['ratio']:5.2f} dis {m['dis']:.2f} d64 {m['d64']:.4f}"
            f" flip {m['flip']:.3f} tip {m['tip']:.3f}\n{'':28}" for m in r["maps"]).rstrip())
        oracle.append((kept["err"], min(m["err"] for m in r["maps"])))
        for m in rivals:
            if m["dis"] >= 0.2 and m["ratio"] <= 1.5 and abs(m["err"] - kept["err"]) > 2:
                total += 1
                for c in CUES:
                    right[c] += (m[c] > kept[c]) == (m["err"] > kept["err"])
    kept_err, best_err = np.array(oracle).T
    print(f"\n{len(records)} pairs: returned maps' mean error {kept_err.mean():.2f}; the best of each pair's "
          f"own refined maps {best_err.mean():.2f}; pairs where a rival is better by > 2: "
          f"{int(np.sum(kept_err - best_err > 2))}")
    print(f"close-call rivals (dis >= 0.2, ratio <= 1.5, error apart by > 2): {total}; "
          "the cue ranks rival and returned map as the ground truth does in: "
          + ", ".join(f"{c} {right[c]}" for c in CUES))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--collection", default="TOSCA_r", help="a name under the data root, or a path")
    ap.add_argument("--pairs", nargs="+", metavar="A:B")
    ap.add_argument("--out", help="JSON lines, one pair each; pairs already there are skipped")
    ap.add_argument("--report", nargs="+", metavar="FILE")
    args = ap.parse_args(argv)
    if args.report:
        return report(args.report)
    if not args.pairs or not args.out:
        ap.error("--pairs and --out are needed (or --report)")
    from ilc.datasets import open_collection

    col = open_collection(args.collection)
    done = set()
    if os.path.exists(args.out):
        done = {tuple(json.loads(line)["pair"]) for line in open(args.out)}
    for pair in args.pairs:
        a, b = pair.split(":")
        if (a, b) in done:
            continue
        record = measure(col, a, b)
        with open(args.out, "a") as f:
            f.write(json.dumps(record) + "\n")
        print(f"{a} -> {b}: " + "; ".join(f"{m['name']} {m['err']:.1f}" for m in record["maps"]), flush=True)


if __name__ == "__main__":
    main()
