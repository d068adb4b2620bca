"""Three diagnostics of turbo's choice (``ilc.pipeline.TURBO``), each printing a table.

``contenders``: turbo's choice on the copies once per pair, then its contenders (the kept map and
the refined rivals of the recheck, ``Correspondence.alternative_maps`` on the copies) each carried
through the fine stage to the full meshes and smoothed. Per pair: every contender's error x100 and
its ranking energy on the full meshes (the accurate pipeline's energy, same form as the copies'
choice). Summary: the mean error of turbo's own choice, of the lowest full-resolution energy (and
of it only where it beats the kept map by 5 %), and of the best contender (by the ground truth).

``full-landmarks``: turbo with each copy's landmark candidates detected on the full mesh
(``ordered_landmarks``) and moved to the nearest copy vertex, instead of detected on the copy.
Per pair the error x100 and the matcher's pairs right at 0.1 sqrt(area); compare with
``benchmarks/results/*.turbo_smooth.jsonl`` (same fields as ``correspondence.py``'s
"ilc-zoomout-auto" records: ``error``, ``right10``, ``pairs``).

``sign-alignment``: for the pairs of ``--pairs`` (a file of "A B" lines), the cosine between the
two shapes' WKS coefficients on each of the first ``--signs`` eigenfunctions, the sign pattern
the screen of ``PipelineConfig.sign_inits`` keeps (lowest cheap energy), and the patterns whose
map (sampled ZoomOut to 50) is within 1 of the best error. Summary: how often the kept and the
right patterns agree with the signs the WKS would fix (|cosine| above 0.8 / 0.9 / 0.95), and how
many patterns would be left.

    OMP_NUM_THREADS=1 python benchmarks/turbo_diagnostics.py contenders --collection TOSCA_r [--limit N] [--out F]
    OMP_NUM_THREADS=1 python benchmarks/turbo_diagnostics.py full-landmarks --collection TOSCA_r [--out F]
    OMP_NUM_THREADS=1 python benchmarks/turbo_diagnostics.py sign-alignment --collection TOSCA_r --pairs FILE
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import sys
import warnings

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, os.path.dirname(__file__))

import numpy as np  # noqa: E402


def contenders(col, pairs, cfg, out):
    from dataclasses import replace

    from ilc.evaluation import GroundTruthDistances, map_error
    from ilc.multires import _fine_map, coarse_copy
    from ilc.pipeline import _correspond, _energy, _energy_terms, _ranking, _spectrum, _Timer, smoothed_map
    from ilc.verify import DistortionProbe

    rows = []
    print(f"{'pair':<28}{'turbo':>8}{'full E':>8}{'best':>8}  contenders")
    for a, b in pairs:
        sa, sb = col.shape(a), col.shape(b)
        gt = GroundTruthDistances(sb, col.correspondence(b), f"{col.name}-{b}")
        va = col.correspondence(a)
        cs, ct = coarse_copy(sa, cfg), coarse_copy(sb, cfg)
        corr = _correspond(cs, ct, "zoomout", "auto", 0, cfg, _Timer())
        names = [corr.hypothesis] + [x["name"] for x in corr.alternatives]
        maps = [corr.point_map] + [m for _, m in corr.alternative_maps]
        full = replace(cfg, energy_form=corr.energy_form)
        ss, st = _spectrum(sa, full), _spectrum(sb, full)
        probe, terms = DistortionProbe.build(sa, full.probe_samples), _energy_terms(ss, st, full)
        errs, energies = [], []
        for name, m in zip(names, maps):
            p2p = smoothed_map(sa, sb, np.asarray(_fine_map(sa, sb, cs, ct, m, "zoomout", 0, cfg)[1]), cfg)
            errs.append(100 * map_error(p2p, va, gt))
            energies.append(_ranking(name, _energy(sa, sb, p2p, probe, terms, full), full))
        i = int(np.argmin(energies))
        gain = energies[0] / energies[i] - 1 if corr.energy_form == "product" else (energies[0] - energies[i]) / energies[0]
        row = {"pair": [a, b], "form": corr.energy_form, "names": names, "errors": errs, "energies": energies,
               "turbo": errs[0], "full_energy": errs[i], "full_energy_5pc": errs[i] if gain > 0.05 else errs[0],
               "best": min(errs)}
        rows.append(row)
        print(f"{a + ' -> ' + b:<28}{errs[0]:>8.2f}{errs[i]:>8.2f}{min(errs):>8.2f}  {len(names)}", flush=True)
        if out:
            out.write(json.dumps(row) + "\n")
            out.flush()
    print(f"{len(rows)} pairs, {sum(len(r['names']) > 1 for r in rows)} with rivals; mean error x100 (maps > 5):")
    for key, what in (("turbo", "turbo's choice"), ("full_energy", "lowest full-resolution energy"),
                      ("full_energy_5pc", "the same where 5 % lower than the kept map's"),
                      ("best", "best contender (ground truth)")):
        e = np.array([r[key] for r in rows])
        print(f"  {what:<46}{e.mean():>7.3f} ({int(np.sum(e > 5))})")


def full_landmarks(col, pairs, cfg, out):
    import ilc
    from ilc.evaluation import GroundTruthDistances, landmark_pair_correct, map_error
    from ilc.landmarks import ordered_landmarks
    from ilc.matching import _candidates
    from ilc.multires import coarse_copy

    def prepare(shape):
        copy = coarse_copy(shape, cfg)
        if copy is shape:
            return

        def detect():  # the full mesh's candidates at their nearest copy vertices, duplicates dropped
            lm = ordered_landmarks(shape, n=cfg.n_candidates, seed=0)
            idx = copy.nearest_vertex(shape.vertices[lm.indices])
            _, first = np.unique(idx, return_index=True)
            first.sort()
            return _candidates(copy, np.asarray(idx[first], np.int64), lm.scores[first] / shape.sqrt_area)

        copy.memo("landmark_candidates", (cfg.n_candidates, 0), detect)

    rows = []
    print(f"{'pair':<28}{'error':>8}{'right':>7}")
    for a, b in pairs:
        sa, sb = col.shape(a), col.shape(b)
        prepare(sa)
        prepare(sb)
        vts_a, vts_b = col.correspondence(a), col.correspondence(b)
        gt = GroundTruthDistances(sb, vts_b, f"{col.name}-{b}")
        corr = ilc.correspond(sa, sb, config=cfg)
        err = 100 * map_error(corr.point_map, vts_a, gt)
        ok = landmark_pair_correct(sa, sb, corr.landmark_pairs, vts_a, vts_b, 0.1) if len(corr.landmark_pairs) else []
        rows.append((err, int(np.sum(ok)), len(ok)))
        print(f"{a + ' -> ' + b:<28}{err:>8.2f}{int(np.sum(ok)):>4}/{len(ok)}", flush=True)
        if out:
            out.write(json.dumps({"pair": [a, b], "methods": {"ilc-zoomout-auto": {
                "error": err, "right10": int(np.sum(ok)), "pairs": len(ok), "hypothesis": corr.hypothesis,
                "final_hypothesis": corr.hypothesis}}}) + "\n")
            out.flush()
    e = np.array([r[0] for r in rows])
    print(f"{len(rows)} pairs: mean {e.mean():.3f}, median {np.median(e):.2f}, maps > 5: {int(np.sum(e > 5))}; "
          f"landmark pairs right at 0.1: {sum(r[1] for r in rows) / max(1, sum(r[2] for r in rows)):.3f}")


def sign_alignment(col, pairs, cfg, n_signs, out):
    from dataclasses import replace

    from ilc.evaluation import GroundTruthDistances, map_error
    from ilc.multires import _refine_samples, coarse_copy, lift_map
    from ilc.pipeline import _energy, select_hypothesis
    from ilc.spectral.refine import fast_zoomout

    rows = []
    for a, b in pairs:
        sa, sb = col.shape(a), col.shape(b)
        ca, cb = coarse_copy(sa, cfg), coarse_copy(sb, cfg)
        gt = GroundTruthDistances(sb, col.correspondence(b), f"{col.name}-{b}")
        va = col.correspondence(a)
        sel = select_hypothesis(ca, cb, "auto", 0, cfg)
        st, ss = sel.spectra
        form = replace(cfg, energy_form=sel.energy_form)
        wa = ss.evecs[:, 1:n_signs + 1].T @ (ss.mass[:, None] * ss.wks)
        wb = st.evecs[:, 1:n_signs + 1].T @ (st.mass[:, None] * st.wks)
        cosine = np.sum(wa * wb, 1) / np.linalg.norm(wa, axis=1) / np.linalg.norm(wb, axis=1)
        k, n = cfg.sign_screen
        screen, full = _refine_samples(ca, n, 0), _refine_samples(ca, 1000, 0)
        tried = []
        for signs in itertools.product((1, -1), repeat=n_signs):
            C0 = np.diag([1.0, *signs])
            _, p2p = fast_zoomout(C0, st.evecs, ss.evecs, None, k, step=cfg.zoomout_step, n_samples=n, samples=screen)
            energy = _energy(ca, cb, p2p, sel.probe, sel.descriptors, form, cheap=True)["energy"]
            _, p50 = fast_zoomout(C0, st.evecs, ss.evecs, None, 50, step=cfg.zoomout_step, n_samples=1000, samples=full)
            tried.append((energy, list(signs), 100 * map_error(lift_map(sa, sb, ca, cb, p50), va, gt)))
        tried.sort(key=lambda t: t[0])
        best = min(t[2] for t in tried)
        row = {"pair": [a, b], "cosine": cosine.round(3).tolist(), "kept": tried[0][1], "kept_error": tried[0][2],
               "best_error": best, "right": [t[1] for t in tried if t[2] < best + 1]}
        rows.append(row)
        print(f"{a + ' -> ' + b:<28} cosines {np.round(cosine, 2).tolist()} kept {row['kept']} "
              f"({row['kept_error']:.1f}) best {best:.1f} right {row['right'][:2]}", flush=True)
        if out:
            out.write(json.dumps(row) + "\n")
            out.flush()
    for tau in (0.8, 0.9, 0.95):
        kept = right = left = 0
        for r in rows:
            fixed = {i: 1 if c > 0 else -1 for i, c in enumerate(r["cosine"]) if abs(c) > tau}

            def agrees(s):
                return all(s[i] == v for i, v in fixed.items())

            kept += agrees(r["kept"])
            right += any(agrees(s) for s in r["right"])
            left += 2 ** (n_signs - len(fixed))
        print(f"|cosine| > {tau}: kept pattern agrees on {kept} of {len(rows)} pairs, a right one on {right}; "
              f"{left / max(1, len(rows)):.1f} patterns left on average")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("what", choices=("contenders", "full-landmarks", "sign-alignment"))
    ap.add_argument("--collection", default="FAUST_r")
    ap.add_argument("--every", type=int, default=1, help="every k-th pair of the test list")
    ap.add_argument("--limit", type=int, default=None, help="the first N pairs only")
    ap.add_argument("--pairs", default=None, help="only these pairs (a file of 'A B' lines)")
    ap.add_argument("--signs", type=int, default=5, help="sign-alignment: eigenfunctions whose signs are tried")
    ap.add_argument("--out", default=None, help="write one JSON record a pair here")
    args = ap.parse_args()

    from correspondence import preset, selected_pairs
    from ilc.datasets import open_collection
    from ilc.pipeline import PipelineConfig

    warnings.filterwarnings("ignore")
    col = open_collection(args.collection)
    cfg = PipelineConfig(**preset("turbo"))
    pairs = selected_pairs(col, args.every, args.limit, args.pairs)
    print(f"{args.collection}, {len(pairs)} pairs, {args.what}; OMP_NUM_THREADS={os.environ['OMP_NUM_THREADS']}")
    out = open(args.out, "w") if args.out else None
    if args.what == "contenders":
        contenders(col, pairs, cfg, out)
    elif args.what == "full-landmarks":
        full_landmarks(col, pairs, cfg, out)
    else:
        sign_alignment(col, pairs, cfg, args.signs, out)


if __name__ == "__main__":
    main()
