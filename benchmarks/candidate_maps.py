"""Every refined map the default pipeline chooses among, in both directions, with its error.

The default pipeline (``ilc.correspond``, ``landmarks="auto"``, ZoomOut) refines several
contenders source -> target (the kept map and its rivals, ``Correspondence.alternatives``),
runs the same target -> source and keeps one of the two final maps (the reverse check). This
script records, per test pair, all of those maps in the forward direction (the reverse run's
turned round, :func:`ilc.pipeline.reversed_map`) with

- ``kinds``: "F" the forward run's kept map, "f" its rivals, "R" the reverse run's kept map,
  "r" its rivals (turned round; only "F" and "R" are polished to ``k_polish``);
- ``errors``: mean geodesic error x100 (sqrt-area), as in ``benchmarks/correspondence.py``;
- ``energy``: each map's verification energy terms in the forward selection's energy
  (``distortion`` on its 20 probe points, ``flipped``, ``uncovered``, ``descriptor``,
  ``curvature``), ``arbiter``: the reverse check's product energy, ``guard``: distortion on the
  100 guard points;
- ``final_idx``: the map the pipeline returns.

So a choice rule among all refined maps can be measured on the full lists without rerunning
the pipeline, and ``--report`` shows how far the choice is from the best map there is (how often
the energy picks the best candidate) and a "cross veto" rule, the distortion veto widened to every
refined map of both runs: the map of lowest distortion replaces the returned one where it is at
most t x the returned map's (tried in the pipeline on a few pairs, measured here on the full
lists; it turns maps wrong as often as it mends them, so the pipeline does not have it).

Usage::

    OMP_NUM_THREADS=1 python benchmarks/candidate_maps.py --collection TOSCA_r \\
        --out benchmarks/results/TOSCA_r.candidates.jsonl [--part 0 --parts 2]
    python benchmarks/candidate_maps.py --report benchmarks/results/TOSCA_r.candidates.jsonl

Resumable (one JSON line per pair); ``--part i --parts n`` splits the list between processes.
~21 s a 5k pair on one thread.
"""

from __future__ import annotations

import argparse
import json
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def candidates(col, a: str, b: str) -> dict:
    """The record of pair ``a -> b`` (see the module docstring)."""
    from ilc import pipeline as P
    from ilc.evaluation import GroundTruthDistances, map_error

    sa, sb = col.shape(a), col.shape(b)
    gt = GroundTruthDistances(sb, col.correspondence(b), f"{col.name}-{b}")
    vts_a = col.correspondence(a)
    cfg = P.PipelineConfig(reverse_below=None)  # both directions' maps on every pair, as the records were made
    sel = P.select_hypothesis(sa, sb, "auto", 0, cfg)
    corr = P.refine_map(sa, sb, sel, "zoomout", 0, cfg)
    sel_r = P.select_hypothesis(sb, sa, "auto", 0, cfg)
    rev = P.refine_map(sb, sa, sel_r, "zoomout", 0, cfg)
    final = P.reverse_check(sa, sb, sel, corr, "zoomout", 0, cfg, reverse_selection=sel_r, reverse_run=rev)
    # the reverse run's maps turned round as the reverse check turns them (its kept map included)
    turned = P._TurnedMaps(sa, sb, [(rev.fmap, rev.point_map), *rev.alternative_maps])
    runs = [("F", corr.hypothesis, corr.point_map)]
    runs += [("f", alt["name"], p2p) for alt, (_, p2p) in zip(corr.alternatives, corr.alternative_maps)]
    runs.append(("R", rev.hypothesis, turned[0][1]))
    runs += [("r", alt["name"], p2p) for alt, (_, p2p) in zip(rev.alternatives, turned[1:])]
    kinds, names, maps = (list(x) for x in zip(*runs))
    cfg_f = P._refine_config(cfg, sel)
    probe = P._selection_probe(sa, sel, cfg)
    return {
        "pair": [a, b], "names": names, "kinds": kinds,
        "errors": [100 * map_error(m, vts_a, gt) for m in maps],
        "energy": [{k: float(v) for k, v in P._energy(sa, sb, m, probe, sel.descriptors, cfg_f).items()} for m in maps],
        "arbiter": [float(P._arbiter_energy(sa, sb, m, probe, sel, cfg)) for m in maps],
        "guard": [float(P._guard_distortion(sa, sb, m, cfg)) for m in maps],
        "final_idx": kinds.index("F" if final.direction == "forward" else "R"),
        "final_error": 100 * map_error(final.point_map, vts_a, gt),
        "direction": final.direction, "energy_form": sel.energy_form,
    }


def cross_veto_pick(rec: dict, t: float, key: str = "distortion", also: str | None = None) -> int:
    """Index of the map the cross veto returns at threshold ``t`` (``key``: "distortion",
    the 20 probe points, or "guard"; ``also``: None, or an energy term, "curvature" or
    "flipped", that must not be larger than the returned map's either)."""
    c = rec["final_idx"]
    val = (lambda i: rec["guard"][i]) if key == "guard" else (lambda i: rec["energy"][i][key])
    ok = [i for i in range(len(rec["kinds"])) if i != c and val(i) <= t * val(c)
          and (also is None or rec["energy"][i][also] <= rec["energy"][c][also])]
    return min(ok, key=val) if ok else c


def report(paths: list[str]) -> None:
    for path in paths:
        with open(path) as fh:
            recs = [json.loads(line) for line in fh if line.strip()]
        n = len(recs)
        err = np.array([r["errors"][r["final_idx"]] for r in recs])
        fr = np.array([min(r["errors"][r["kinds"].index("F")], r["errors"][r["kinds"].index("R")]) for r in recs])
        best = np.array([min(r["errors"]) for r in recs])
        n_maps = np.array([len(r["kinds"]) for r in recs])
        print(f"{path}: {n} pairs, {n_maps.mean():.1f} refined maps a pair (both directions)")
        print(f"  returned map      mean {err.mean():.2f}  (sum {err.sum():.1f})")
        print(f"  better of F / R   mean {fr.mean():.2f}  (sum {fr.sum():.1f})")
        print(f"  best of all maps  mean {best.mean():.2f}  (sum {best.sum():.1f})")
        far = err > best + 5
        print(f"  returned map within 0.5 of the best map: {np.mean(err <= best + 0.5):.1%} of pairs; "
              f"the best map better by > 5: {int(far.sum())} pairs, holding {np.sum((err - best)[far]):.1f} "
              f"of the {np.sum(err - best):.1f} summed error above the best maps")
        print("  cross veto (the map of lowest distortion replaces the returned one where <= t x its distortion"
              " [and no larger in the term named]):")
        for key in ("distortion", "guard"):
            for also in (None, "curvature", "flipped"):
                for t in (0.75, 0.8, 0.85, 0.9):
                    picks = [cross_veto_pick(r, t, key, also) for r in recs]
                    new = np.array([r["errors"][p] for r, p in zip(recs, picks)])
                    d = new - err
                    ch = [p != r["final_idx"] for r, p in zip(recs, picks)]
                    worst = ", ".join(f"{'->'.join(r['pair'])} {e:.2f}->{x:.2f}" for r, e, x, dd in
                                      zip(recs, err, new, d) if dd > 0.5)
                    print(f"    {key:10} t={t:.2f} [{also or '-'}]: mean {new.mean():.2f}, changed {sum(ch)}, "
                          f"better by > 0.5 {int(np.sum(d < -0.5))}, worse {int(np.sum(d > 0.5))}"
                          + (f" ({worst})" if worst else ""))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--collection")
    ap.add_argument("--out")
    ap.add_argument("--pairs", default=None, metavar="FILE", help="SOURCE TARGET per line (default: the test list)")
    ap.add_argument("--part", type=int, default=0)
    ap.add_argument("--parts", type=int, default=1)
    ap.add_argument("--report", nargs="*", default=None)
    args = ap.parse_args()
    if args.report is not None:
        report(args.report)
        return
    if not args.collection or not args.out:
        ap.error("--collection and --out are needed (or --report FILES)")
    from ilc.datasets import open_collection

    col = open_collection(args.collection)
    if args.pairs:
        with open(args.pairs) as fh:
            pairs = [tuple(line.split()[:2]) for line in fh if line.strip()]
    else:
        pairs = col.pairs()
    done = set()
    if os.path.exists(args.out):
        with open(args.out) as fh:
            done = {tuple(json.loads(line)["pair"]) for line in fh if line.strip()}
    for a, b in pairs[args.part::args.parts]:
        if (a, b) in done:
            continue
        rec = candidates(col, a, b)
        with open(args.out, "a") as fh:
            fh.write(json.dumps(rec) + "\n")
        print(f"{a} -> {b}: returned {rec['final_error']:.2f}, best {min(rec['errors']):.2f}", flush=True)


if __name__ == "__main__":
    main()
