"""Dense-map accuracy over the full test lists: ilc's pipelines against pyFM, with and without landmarks.

For every test pair (A -> B) it records, per method:

- ``pyfm``: pyFM 1.3.1's standard pipeline, WKS, 20x20 functional map with the
  orientation term, ZoomOut 20 -> 100 (no landmarks);
- ``ilc-<refine>-<landmarks>``: ilc with refinement ZoomOut (20... -> 100) or ICP,
  and landmarks "none", "rank" (landmark i with landmark i, the paper's use) or
  "auto" (matching + verification);

the mean geodesic error (x100, over the 5000 ground-truth points, / sqrt(area of B)),
whether the map is a left-right flip, the landmark pairs returned and whether they
are right (0.05 and 0.1 sqrt(area)), and whether the verification energy chose the
hypothesis whose map was best.

Usage::

    OMP_NUM_THREADS=1 python benchmarks/correspondence.py --collection FAUST_r \\
        [--every 1] [--workers 2] [--no-pyfm] [--modes none,rank,auto] [--out benchmarks/results/faust.jsonl]
    python benchmarks/correspondence.py --report benchmarks/results/faust.jsonl [more.jsonl ...]

``--modes auto --no-pyfm`` reruns only ilc's matching + verification (the other rows do
not depend on it); ``--report`` merges the files per pair, later files winning per method.

Results are appended one JSON line per pair (resumable); ``--report`` prints the table.
Ground-truth distances are cached per shape in ``$ILC_CACHE`` (see ilc.evaluation).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

LANDMARK_MODES = ("none", "rank", "auto")
REFINES = ("zoomout", "icp")


def _pyfm_mesh(col, name, cache):
    from pyFM.mesh import TriMesh

    if name not in cache:
        s = col.shape(name)
        mesh = TriMesh(np.asarray(s.vertices), np.asarray(s.faces))
        mesh.process(k=200, intrinsic=False, verbose=False)
        cache.clear() if len(cache) > 40 else None
        cache[name] = mesh
    return cache[name]


def run_pyfm(mesh_target, mesh_source, landmarks=None):
    """pyFM's standard pipeline; returns the source -> target point map."""
    from pyFM.functional import FunctionalMapping

    model = FunctionalMapping(mesh_target, mesh_source)  # pyFM's p2p_21 then maps source -> target
    kw = {} if landmarks is None else {"landmarks": np.asarray(landmarks)}
    model.preprocess(n_descr=100, descr_type="WKS", subsample_step=5, k_process=200, verbose=False, **kw)
    model.fit(K=(20, 20), w_descr=1.0, w_lap=1e-3, w_dcomm=1.0, w_orient=1.0, verbose=False)
    fm = model.zoomout_refine(nit=16, step=5, verbose=False)
    return np.asarray(model.get_p2p(fm), dtype=np.int64)


def evaluate_pair(col, a, b, pyfm: bool, pyfm_cache: dict, modes=LANDMARK_MODES, overrides=None, refines=REFINES):
    from ilc.evaluation import GroundTruthDistances, is_flipped, landmark_pair_correct, map_error
    from ilc.multires import _fine_map, _snap, coarse_copy, copy_config, lift_map
    from ilc.pipeline import (REVERSIBLE, PipelineConfig, refine_map, reverse_check, reverse_skipped,
                              select_hypothesis, smoothed_map)

    sa, sb = col.shape(a), col.shape(b)
    vts_a, vts_b = col.correspondence(a), col.correspondence(b)
    sym_b = col.correspondence(b, symmetric=True) if col.has_symmetry(b) else None
    gt = GroundTruthDistances(sb, vts_b, f"{col.name}-{b}")
    rec = {"pair": [a, b], "methods": {}}

    def record(key, p2p, seconds, extra=None):
        rec["methods"][key] = {
            "error": 100 * map_error(p2p, vts_a, gt),
            "flipped": bool(is_flipped(p2p, vts_a, sym_b, gt)) if sym_b is not None else None,
            "seconds": seconds,
            **(extra or {}),
        }

    cfg = PipelineConfig(**(overrides or {}))
    # the ZoomOut methods choose their map on decimated copies (coarse_vertices), as correspond
    # does, and carry it to the full meshes; the other refinements run at full resolution
    ca, cb = (coarse_copy(sa, cfg), coarse_copy(sb, cfg)) if cfg.coarse_vertices is not None else (sa, sb)
    multires = (ca is not sa or cb is not sb) and any(r in REVERSIBLE for r in refines)
    if multires and any(r not in REVERSIBLE for r in refines):
        raise SystemExit("with coarse_vertices, run the ZoomOut and the other refinements separately (--refines)")
    sa_run, sb_run = (ca, cb) if multires else (sa, sb)  # the shapes the pipeline runs on
    full_cfg = cfg  # the fine stage's; the choice on the copies runs with correspond's settings for them
    cfg = copy_config(cfg) if multires else cfg

    def fine(p2p, refine):
        """A final map of the shapes the pipeline ran on, on the full meshes (refined there where
        the pipeline ran on copies), smoothed as :func:`ilc.correspond` smooths it."""
        if multires:
            p2p = np.asarray(_fine_map(sa, sb, ca, cb, p2p, refine, 0, full_cfg)[1])
        return smoothed_map(sa, sb, p2p, full_cfg)

    for mode in modes:
        t0 = time.perf_counter()
        sel = select_hypothesis(sa_run, sb_run, mode, 0, cfg)
        t_sel = time.perf_counter() - t0
        extra = {"hypothesis": sel.name, "energy_form": sel.energy_form}
        if multires:
            extra["resolution"] = [ca.n_vertices, cb.n_vertices]
        if mode == "auto":
            # the cheap maps of the hypotheses, carried to the full meshes by nearest vertices
            errs = [100 * map_error(lift_map(sa, sb, sa_run, sb_run, m, cfg.facing_neighbors), vts_a, gt)
                    for m in sel.maps]
            extra["hypothesis_errors"] = errs
            extra["hypothesis_energies"] = [h["energy"] for h in sel.hypotheses]
            extra["hypothesis_names"] = [h["name"] for h in sel.hypotheses]
            extra["picked_best"] = bool(np.argmin(extra["hypothesis_energies"]) == np.argmin(errs))
            hyp_pairs = [np.asarray(h["pairs"]) for h in sel.hypotheses if h["pairs"] is not None]
            if multires:  # vertices of the decimated copies -> the nearest full-mesh vertices
                facing = cfg.facing_neighbors
                hyp_pairs = [np.stack([_snap(sa, ca, p[:, 0], facing), _snap(sb, cb, p[:, 1], facing)], axis=1)
                             for p in hyp_pairs]
            if len(hyp_pairs):  # the matcher's own best assignment
                ok05 = landmark_pair_correct(sa, sb, hyp_pairs[0], vts_a, vts_b, 0.05)
                ok10 = landmark_pair_correct(sa, sb, hyp_pairs[0], vts_a, vts_b, 0.1)
                extra["matcher_pairs"] = int(len(ok05))
                extra["matcher_right05"] = int(ok05.sum())
                extra["matcher_right10"] = int(ok10.sum())
        if mode == "rank" and sel.pairs is not None:
            ok10 = landmark_pair_correct(sa, sb, sel.pairs, vts_a, vts_b, 0.1)
            extra["rank_right10"] = int(ok10.sum())
            extra["rank_pairs"] = int(len(ok10))
        reverse_sel: list = []  # the reverse direction's selection, made once, shared by the refinements
        t_rsel = 0.0

        def reverse_selection():
            nonlocal t_rsel
            if not reverse_sel:
                t0 = time.perf_counter()
                reverse_sel.append(select_hypothesis(sb_run, sa_run, "auto", 0, cfg))
                t_rsel = time.perf_counter() - t0
            return reverse_sel[0]
        for refine in refines:
            t1 = time.perf_counter()
            corr = refine_map(sa_run, sb_run, sel, refine, 0, cfg)
            forward = corr
            if mode == "auto" and cfg.reverse_check and refine in REVERSIBLE:
                # no reverse selection where the check leaves the pair out
                sel_r = None if reverse_skipped(corr, cfg) else reverse_selection()
                corr = reverse_check(sa_run, sb_run, sel, corr, refine, 0, cfg, reverse_selection=sel_r)
            final_map = fine(corr.point_map, refine)
            if len(corr.landmark_pairs):
                src = _snap(sa, ca, corr.landmark_pairs[:, 0], cfg.facing_neighbors) if multires \
                    else corr.landmark_pairs[:, 0]
                corr = replace(corr, landmark_pairs=np.stack([src, final_map[src]], axis=1))
            dt = t_sel + t_rsel + time.perf_counter() - t1
            ex = dict(extra)
            if mode == "auto":
                # the hypothesis finally kept (after the refined recheck): was it the best one?
                errs = ex["hypothesis_errors"]
                ex["direction"] = corr.direction
                if corr.reverse is not None:
                    ex["reverse"] = corr.reverse
                if corr.direction == "forward":
                    kept = ex["hypothesis_names"].index(corr.hypothesis)
                    ex.update(final_hypothesis=corr.hypothesis, final_picked_best=bool(errs[kept] <= min(errs) + 0.5))
                else:
                    ex.update(final_hypothesis=corr.hypothesis,
                              forward_hypothesis=forward.hypothesis,
                              forward_error=100 * map_error(fine(forward.point_map, refine), vts_a, gt))
                ex["repairs"] = list(corr.repairs)
                ex["final_score"] = corr.score
                ex["alternatives"] = corr.alternatives
                # the forward run's kept map and refined rivals on the shapes the choice ran on:
                # error (carried to the full meshes by nearest vertices, not refined there) and
                # guard distortion, to study choice rules offline (not part of the timed run)
                from ilc.pipeline import _guard_distortion

                def diag(p2p_run):
                    p2p_full = lift_map(sa, sb, sa_run, sb_run, p2p_run, cfg.facing_neighbors) if multires else p2p_run
                    return {"error": 100 * map_error(p2p_full, vts_a, gt),
                            "guard": _guard_distortion(sa_run, sb_run, p2p_run, cfg)}

                ex["forward_kept"] = {"name": forward.hypothesis, **diag(forward.point_map)}
                ex["forward_rivals"] = [{"name": alt["name"], "disagreement": alt["disagreement"], **diag(m)}
                                        for alt, (_, m) in zip(forward.alternatives, forward.alternative_maps)]
            # every mode's final map: its ground-truth-free energy terms (same probe and
            # descriptors in every mode, so maps of different modes can be compared)
            ex["final_energy"] = {k: float(v) for k, v in corr.energy.items()}
            if mode == "auto" and refine == "zoomout" and len(corr.landmark_pairs):
                ok05 = landmark_pair_correct(sa, sb, corr.landmark_pairs, vts_a, vts_b, 0.05)
                ok10 = landmark_pair_correct(sa, sb, corr.landmark_pairs, vts_a, vts_b, 0.1)
                ex.update(pairs=int(len(ok05)), right05=int(ok05.sum()), right10=int(ok10.sum()))
            record(f"ilc-{refine}-{mode}", final_map, dt, ex)
    if pyfm:
        t0 = time.perf_counter()
        mt, ms = _pyfm_mesh(col, b, pyfm_cache), _pyfm_mesh(col, a, pyfm_cache)
        t_proc = time.perf_counter() - t0
        t0 = time.perf_counter()
        p2p = run_pyfm(mt, ms)
        record("pyfm", p2p, time.perf_counter() - t0, {"process_seconds": t_proc})
    return rec


def worker(args, pairs, out_path):
    from ilc.datasets import open_collection

    col = open_collection(args.collection)
    cache: dict = {}
    for a, b, run_pyfm_here in pairs:
        rec = evaluate_pair(col, a, b, run_pyfm_here and not args.no_pyfm, cache, tuple(args.modes.split(",")),
                            {**preset(args.preset), **parse_overrides(args.set)}, tuple(args.refines.split(",")))
        with open(out_path, "a") as fh:
            fh.write(json.dumps(rec) + "\n")
        print(a, b, {k: round(v["error"], 2) for k, v in rec["methods"].items()}, flush=True)


PRESETS = ("fast", "coarse_fast", "turbo")


def read_pairs(path) -> list:
    """The pairs of a file of "A B" lines (blank lines skipped), in file order."""
    return [tuple(line.split()[:2]) for line in Path(path).read_text().splitlines() if line.strip()]


def selected_pairs(col, every: int = 1, limit: int | None = None, pairs_file=None, pair_list=None) -> list:
    """Every ``every``-th pair of the test list (of the file ``pair_list`` instead where it is
    given: pairs outside the test list, e.g. held out), the first ``limit`` of them, and of those
    only the pairs listed in ``pairs_file`` (one "A B" a line) where it is given; list order."""
    pairs = (read_pairs(pair_list) if pair_list else col.pairs())[::every][:limit]
    if pairs_file:
        wanted = set(read_pairs(pairs_file))
        pairs = [p for p in pairs if tuple(p) in wanted]
    return pairs


def preset(name) -> dict:
    """A named setting of ``ilc.pipeline`` (``FAST``, ``COARSE_FAST``, ``TURBO``) as overrides; {} for None."""
    import ilc.pipeline

    return {} if name is None else dict(getattr(ilc.pipeline, name.upper()))


def parse_overrides(items) -> dict:
    """``["symmetry_swaps=0", ...]`` -> PipelineConfig keyword arguments (values parsed as JSON)."""
    out = {}
    for item in items or []:
        key, _, value = item.partition("=")
        out[key] = json.loads(value)
    return out


def record_close_call(record: dict, margin: float = 0.05, share: float = 0.2) -> bool:
    """:func:`ilc.pipeline.close_call` of a harness record (``final_score``, ``energy_form``,
    ``alternatives``): the rule ``ilc match``'s note uses."""
    from types import SimpleNamespace

    from ilc.pipeline import close_call

    return close_call(SimpleNamespace(score=record["final_score"], energy_form=record["energy_form"],
                                      alternatives=record["alternatives"]), margin, share)


def close_calls(auto, margin: float = 0.05, share: float = 0.2):
    """How well ``Correspondence.alternatives`` warns of a wrong map: maps with a rival that scores
    within ``margin`` (relative) and sends more than ``share`` of the vertices elsewhere."""
    rows = [x for x in auto if "alternatives" in x]
    if not rows:
        return
    flag = np.array([record_close_call(x, margin, share) for x in rows])
    err = np.array([x["error"] for x in rows])
    bad = err > 5
    print(f"close calls (a rival within {100 * margin:.0f} % of the score sending > {100 * share:.0f} % of the "
          f"vertices elsewhere): {flag.sum()} of {len(rows)} maps, {(flag & bad).sum()} of the {bad.sum()} with "
          f"error > 5; mean error {err[flag].mean() if flag.any() else float('nan'):.2f} flagged, "
          f"{err[~flag].mean() if (~flag).any() else float('nan'):.2f} not")


def _merged(paths) -> dict:
    # records of the same pair from several files are merged, later files winning per method
    # (a rerun of one landmark mode over an older full run)
    merged: dict = {}
    for p in paths:
        for line in Path(p).read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                merged.setdefault(tuple(r["pair"]), {"pair": r["pair"], "methods": {}})["methods"].update(r["methods"])
    return merged


def versus(paths, sample_path):
    """A sample run (e.g. one ``--set`` on ``--every 10``) against the merged records of the same
    pairs, method by method: mean error, maps better / worse by > 0.05 and > 0.5, seconds."""
    base, new = _merged(paths), _merged([sample_path])
    print(f"{sample_path} against the merged records, on its own pairs")
    print("(better / worse: maps with a lower / higher error by more than 0.05 and 0.5)")
    print(f"{'method':<24}{'pairs':>6}{'before':>8}{'after':>8}{'better':>7}{'worse':>7}{'better':>7}{'worse':>7}"
          f"{'s before':>10}{'s after':>9}")
    for k in sorted({k for r in new.values() for k in r["methods"]}):
        both = [(base[p]["methods"][k], r["methods"][k]) for p, r in new.items()
                if k in r["methods"] and p in base and k in base[p]["methods"]]
        if not both:
            continue
        a = np.array([x["error"] for x, _ in both])
        b = np.array([y["error"] for _, y in both])
        sa = np.mean([x["seconds"] for x, _ in both])
        sb = np.mean([y["seconds"] for _, y in both])
        print(f"{k:<24}{len(both):>6}{a.mean():>8.3f}{b.mean():>8.3f}{int((b < a - 0.05).sum()):>7}"
              f"{int((b > a + 0.05).sum()):>7}{int((b < a - 0.5).sum()):>7}{int((b > a + 0.5).sum()):>7}"
              f"{sa:>10.1f}{sb:>9.1f}")


def report(paths):
    recs = list(_merged(paths).values())
    if not recs:
        print("no results")
        return
    keys = sorted({k for r in recs for k in r["methods"]}, key=lambda k: (k != "pyfm", k))
    print(f"{len(recs)} pairs")
    print(f"{'method':<24}{'error x100':>11}{'median':>8}{'flips':>7}{'seconds':>9}")
    base = {}
    for k in keys:
        rows = [r["methods"][k] for r in recs if k in r["methods"]]
        err = np.array([x["error"] for x in rows])
        flips = np.mean([bool(x["flipped"]) for x in rows])
        secs = np.mean([x["seconds"] for x in rows])
        base[k] = {tuple(r["pair"]): r["methods"][k]["error"] for r in recs if k in r["methods"]}
        print(f"{k:<24}{err.mean():>11.2f}{np.median(err):>8.2f}{flips:>7.3f}{secs:>9.2f}")
    sub = [p for p in base.get("pyfm", {}) if p in base.get("ilc-zoomout-auto", {})]
    if sub:
        e_ilc = np.array([base["ilc-zoomout-auto"][p] for p in sub])
        e_pyfm = np.array([base["pyfm"][p] for p in sub])
        print(f"on the {len(sub)} pyFM pairs: pyfm {e_pyfm.mean():.2f} (median {np.median(e_pyfm):.2f}), "
              f"ilc-zoomout-auto {e_ilc.mean():.2f} (median {np.median(e_ilc):.2f}), "
              f"ilc better in {100 * np.mean(e_ilc < e_pyfm):.0f} % of them")
    for refine in REFINES:
        none = base.get(f"ilc-{refine}-none", {})
        for mode in ("rank", "auto"):
            other = base.get(f"ilc-{refine}-{mode}", {})
            common = [p for p in other if p in none]
            if common:
                worse = np.mean([other[p] - none[p] > 0.5 for p in common])
                print(f"landmarks ({mode}) make ilc-{refine} worse by > 0.5: {100 * worse:.1f} % of pairs")
                if mode == "auto":
                    # where the map without landmarks is itself wrong, "worse" compares two wrong maps
                    good = [p for p in common if none[p] <= 5.0]
                    n_worse = sum(other[p] - none[p] > 0.5 for p in good)
                    print(f"  of them where ilc-{refine}-none is <= 5: {n_worse} of {len(good)} pairs "
                          f"({100 * n_worse / max(len(good), 1):.1f} %); where it is > 5: "
                          f"{sum(other[p] - none[p] > 0.5 for p in common if none[p] > 5.0)} of "
                          f"{len(common) - len(good)}")
    auto = [r["methods"]["ilc-zoomout-auto"] for r in recs if "ilc-zoomout-auto" in r["methods"]]
    if auto:
        n = sum(x.get("pairs", 0) for x in auto)
        if n:
            print(f"returned landmark pairs right: {sum(x['right05'] for x in auto) / n:.3f} at 0.05, "
                  f"{sum(x['right10'] for x in auto) / n:.3f} at 0.1 sqrt(area) ({n} pairs)")
        m = sum(x.get("matcher_pairs", 0) for x in auto)
        if m:
            print(f"matcher's best assignment right: {sum(x['matcher_right05'] for x in auto) / m:.3f} at 0.05, "
                  f"{sum(x['matcher_right10'] for x in auto) / m:.3f} at 0.1 ({m} pairs)")
        picked = np.mean([x["picked_best"] for x in auto if "picked_best" in x])
        regret = np.mean([x["hypothesis_errors"][int(np.argmin(x["hypothesis_energies"]))] - min(x["hypothesis_errors"])
                          for x in auto if "hypothesis_errors" in x])
        print(f"verification picked the best hypothesis in {100 * picked:.1f} % of pairs (mean regret {regret:.2f})")
        final = [x["final_picked_best"] for x in auto if "final_picked_best" in x]
        if final:
            print(f"hypothesis kept after the refined recheck within 0.5 of the best: {100 * np.mean(final):.1f} % of pairs")
        close_calls(auto)
        rev = [x for x in auto if x.get("direction") == "reverse"]
        if any("direction" in x for x in auto):
            gain = np.array([x["forward_error"] - x["error"] for x in rev])
            print(f"reverse direction kept: {len(rev)} of {len(auto)} maps; better than the forward map by > 0.5 "
                  f"in {int((gain > 0.5).sum())}, worse by > 0.5 in {int((gain < -0.5).sum())}; forward mean "
                  f"{np.mean([x.get('forward_error', x['error']) for x in auto]):.2f}")
    rank = [r["methods"]["ilc-zoomout-rank"] for r in recs if "ilc-zoomout-rank" in r["methods"]]
    n = sum(x.get("rank_pairs", 0) for x in rank)
    if n:
        print(f"rank-order pairs right at 0.1: {sum(x['rank_right10'] for x in rank) / n:.3f}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--collection", default="FAUST_r")
    ap.add_argument("--every", type=int, default=1, help="every k-th pair of the test list")
    ap.add_argument("--limit", type=int, default=None)
    ap.add_argument("--pairs", default=None, metavar="FILE",
                    help="only these pairs of the test list (a file of 'A B' lines), e.g. the maps a change can move")
    ap.add_argument("--pair-list", default=None, metavar="FILE",
                    help="run the pairs of this file ('A B' lines) instead of the test list, e.g. the held-out "
                         "pairs of benchmarks/heldout_pairs.py")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--no-pyfm", action="store_true")
    ap.add_argument("--pyfm-every", type=int, default=1, help="run pyFM on every k-th pair only (it is slow)")
    ap.add_argument("--out", default=None)
    ap.add_argument("--report", nargs="*", default=None)
    ap.add_argument("--versus", default=None, metavar="FILE",
                    help="with --report: compare this run's pairs with the merged records of the same pairs")
    ap.add_argument("--preset", choices=PRESETS, default=None,
                    help="start from this setting of ilc.pipeline (FAST, COARSE_FAST, TURBO); --set goes on top")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a PipelineConfig field, e.g. --set symmetry_swaps=0")
    ap.add_argument("--refines", default=",".join(REFINES),
                    help="refinements to run after each selection, comma-separated (zoomout,icp)")
    ap.add_argument("--modes", default=",".join(LANDMARK_MODES),
                    help="landmark modes to run, comma-separated (none,rank,auto)")
    args = ap.parse_args()
    if args.report is not None:
        if args.versus:
            versus(args.report, args.versus)
        else:
            report(args.report)
        return
    from ilc.datasets import open_collection

    col = open_collection(args.collection)
    pairs = selected_pairs(col, args.every, args.limit, args.pairs, args.pair_list)
    out = Path(args.out or f"benchmarks/results/{args.collection}.jsonl")
    out.parent.mkdir(parents=True, exist_ok=True)
    done = set()
    for i in range(max(args.workers, 1)):
        p = out.with_suffix(f".w{i}.jsonl") if args.workers > 1 else out
        if p.exists():
            done |= {tuple(json.loads(line)["pair"]) for line in p.read_text().splitlines() if line.strip()}
    todo = [(a, b, i % args.pyfm_every == 0) for i, (a, b) in enumerate(pairs) if (a, b) not in done]
    print(f"{len(todo)} pairs to run ({len(done)} done)", flush=True)
    if args.workers <= 1:
        worker(args, todo, out)
    else:
        import multiprocessing as mp

        # a fixed shuffle, so that a run stopped early still covers the whole list evenly
        order = np.random.default_rng(0).permutation(len(todo))
        groups = [[todo[i] for i in order[w :: args.workers]] for w in range(args.workers)]
        procs = [mp.Process(target=worker, args=(args, g, out.with_suffix(f".w{i}.jsonl"))) for i, g in enumerate(groups)]
        for pr in procs:
            pr.start()
        for pr in procs:
            pr.join()
    files = [out] if args.workers <= 1 else [out.with_suffix(f".w{i}.jsonl") for i in range(args.workers)]
    report([f for f in files if Path(f).exists()])


if __name__ == "__main__":
    sys.exit(main())
