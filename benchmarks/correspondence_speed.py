"""Two files to a dense map: ilc's default pipeline against pyFM's standard one, same pairs, same run.

ilc: read both meshes, eigenbases, landmarks on both shapes, matching,
verification of the hypotheses, ZoomOut refinement, the reverse check (``ilc.correspond``);
again without the reverse check (``ilc match --one-way``), with ``ilc.pipeline.FAST``
(``ilc match --fast``), with every choice made on copies decimated to ~1500 vertices, the map
then refined on the full meshes (``ilc match --coarse``), and with both (``ilc match --coarse
--fast``, :data:`ilc.pipeline.COARSE_FAST`: the fast settings on the copies, with the reverse check
where the forward map's energy is at least ``reverse_below``; the last line counts the pairs it
left out), and ``ilc match --turbo`` (:data:`ilc.pipeline.TURBO`, not in the default list;
"turbo-own": the same with the copies' own eigenpairs, ``copy_spectrum="own"``, turbo before it
took the full meshes'; "turbo-one-way": without its reverse check, turbo before it had one).
pyFM 1.3.1: read both meshes, ``preprocess`` (200 eigenpairs, WKS), 20x20
functional map with the orientation term, ZoomOut 20 -> 100 at full resolution.

Each pair runs the ilc variants, then pyFM, alternating, single-threaded; the ratio per pair is
reported (the machine is shared, so absolute seconds drift; the ratio is the number). With
``--repeats R`` each pair runs R such rounds and each tool's best time counts (a burst of load
on the shared machine then costs only the round it hits).

    OMP_NUM_THREADS=1 python benchmarks/correspondence_speed.py [--pairs 5] [--variants c+fast,turbo] [--repeats 3]

``--set KEY=VALUE`` (repeatable, as in ``correspondence.py``) adds the variant "turbo+set": turbo
with those fields changed, e.g. ``--variants turbo,turbo+set --set coarse_vertices=1000``.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def speed_pairs(col, n: int) -> list:
    """The benchmark's ``n`` pairs: tr_reg_000 -> tr_reg_001 first on FAUST_r (the issue's pair),
    then pairs spread evenly over the test list."""
    pairs = [("tr_reg_000", "tr_reg_001")] if col.name == "FAUST_r" else []
    pairs += [p for p in col.pairs()[:: max(1, len(col.pairs()) // n)] if p not in pairs]
    return pairs[:n]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--collection", default="FAUST_r")
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--variants", default="ilc,one-way,fast,coarse,c+fast",
                    help="the ilc variants to run, comma-separated (pyFM always runs): ilc, one-way, fast, "
                    "coarse, c+fast, turbo, turbo-own, turbo-one-way, turbo+set (with --set)")
    ap.add_argument("--repeats", type=int, default=1, help="rounds per pair; each tool's best time counts")
    ap.add_argument("--set", action="append", metavar="KEY=VALUE", dest="overrides",
                    help="a PipelineConfig field of the variant turbo+set (turbo with these changed)")
    args = ap.parse_args()
    from correspondence import parse_overrides  # benchmarks/ is the script's own folder

    from pyFM.functional import FunctionalMapping
    from pyFM.mesh import TriMesh

    import ilc
    from ilc.datasets import open_collection
    from ilc.pipeline import COARSE_FAST, COARSE_VERTICES, FAST, TURBO, PipelineConfig
    from ilc.evaluation import GroundTruthDistances, map_error

    col = open_collection(args.collection)
    pairs = speed_pairs(col, args.pairs)
    # ilc's default, the default without the reverse check (--one-way), the fast settings, and
    # the choice made on decimated copies (--coarse), and both (--coarse --fast)
    variants = [("ilc", {}), ("one-way", {"reverse_check": False}), ("fast", dict(FAST)),
                ("coarse", {"coarse_vertices": COARSE_VERTICES}),
                ("c+fast", dict(COARSE_FAST)), ("turbo", dict(TURBO)),
                ("turbo-own", {**TURBO, "copy_spectrum": "own"}),
                ("turbo-one-way", {**TURBO, "reverse_check": False}),
                ("turbo+set", {**TURBO, **parse_overrides(args.overrides)})]
    wanted = args.variants.split(",")
    if unknown := set(wanted) - {name for name, _ in variants}:
        raise SystemExit(f"unknown variants: {', '.join(sorted(unknown))}")
    variants = [(name, overrides) for name, overrides in variants if name in wanted]
    left_out = {name: 0 for name, _ in variants}  # pairs where reverse_below left the reverse check out
    rounds = f", best of {args.repeats} rounds" if args.repeats > 1 else ""
    print(f"OMP_NUM_THREADS={os.environ['OMP_NUM_THREADS']}; seconds from two files to the map{rounds}")
    print(f"{'pair':<26}" + "".join(f"{name + ' [s]':>14}" for name, _ in variants) + f"{'pyFM [s]':>10}"
          + "".join(f"{name:>11}" for name, _ in variants) + "".join(f"{name + ' err':>15}" for name, _ in variants)
          + f"{'pyFM err':>10}")
    ratios = {name: [] for name, _ in variants}
    totals = {name: 0.0 for name, _ in variants + [("pyFM", None)]}  # summed best times
    errors = {name: [] for name, _ in variants + [("pyFM", None)]}
    for a, b in pairs:
        pa, pb = col.mesh_path(a), col.mesh_path(b)
        gt = GroundTruthDistances(col.shape(b), col.correspondence(b), f"{col.name}-{b}")
        seconds = {name: np.inf for name, _ in variants}
        maps = {}  # per variant: its point map and whether the reverse check was left out (the same every round)
        t_pyfm = np.inf
        for _ in range(max(1, args.repeats)):
            for name, overrides in variants:
                t = time.perf_counter()
                src, tgt = ilc.Shape.from_file(pa), ilc.Shape.from_file(pb)  # nothing cached
                corr = ilc.correspond(src, tgt, config=PipelineConfig(**overrides))
                seconds[name] = min(seconds[name], time.perf_counter() - t)
                maps[name] = (corr.point_map, bool(corr.reverse and corr.reverse.get("skipped")))

            t = time.perf_counter()
            m_src, m_tgt = TriMesh.load(str(pa)), TriMesh.load(str(pb))
            model = FunctionalMapping(m_tgt, m_src)  # p2p_21: source -> target
            model.preprocess(n_descr=100, descr_type="WKS", subsample_step=5, k_process=200, verbose=False)
            model.fit(K=(20, 20), w_descr=1.0, w_lap=1e-3, w_dcomm=1.0, w_orient=1.0, verbose=False)
            fm = model.zoomout_refine(nit=16, step=5, verbose=False)
            p2p = np.asarray(model.get_p2p(fm))
            t_pyfm = min(t_pyfm, time.perf_counter() - t)
        for name, _ in variants:
            point_map, skipped = maps[name]
            left_out[name] += skipped
            errors[name].append(100 * map_error(point_map, col.correspondence(a), gt))
        errors["pyFM"].append(100 * map_error(p2p, col.correspondence(a), gt))
        for name, _ in variants:
            ratios[name].append(t_pyfm / seconds[name])
            totals[name] += seconds[name]
        totals["pyFM"] += t_pyfm
        print(f"{a + ' -> ' + b:<26}" + "".join(f"{seconds[name]:>14.2f}" for name, _ in variants)
              + f"{t_pyfm:>10.2f}" + "".join(f"{ratios[name][-1]:>10.1f}x" for name, _ in variants)
              + "".join(f"{errors[name][-1]:>15.2f}" for name, _ in variants) + f"{errors['pyFM'][-1]:>10.2f}",
              flush=True)
    print(f"{'mean':<26}" + " " * (14 * len(variants) + 10) + "".join(f"{np.mean(ratios[n]):>10.1f}x" for n, _ in variants)
          + "".join(f"{np.mean(errors[n]):>15.2f}" for n, _ in variants) + f"{np.mean(errors['pyFM']):>10.2f}")
    print("ratio (pyFM time / ilc time): " + "; ".join(
        f"{name}: median {np.median(ratios[name]):.1f}x, min {np.min(ratios[name]):.1f}x" for name, _ in variants))
    print("total time ratio (pyFM's summed seconds / ilc's): " + "; ".join(
        f"{name}: {totals['pyFM'] / totals[name]:.1f}x ({totals[name]:.1f} s against {totals['pyFM']:.1f} s)"
        for name, _ in variants))
    if any(left_out.values()):
        print("reverse check left out (reverse_below): " + "; ".join(
            f"{name}: {left_out[name]} of {len(pairs)} pairs" for name, _ in variants if left_out[name]))


if __name__ == "__main__":
    main()
