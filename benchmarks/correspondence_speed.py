"""Two files to a dense map: ilc's default pipeline against pyFM's standard one, same pairs, same run.

ilc: read both meshes, eigenbases, landmarks on both shapes, matching,
verification of the hypotheses, ZoomOut refinement (``ilc.correspond``); again with
``ilc.pipeline.FAST`` (``ilc match --fast``).
pyFM 1.3.1: read both meshes, ``preprocess`` (200 eigenpairs, WKS), 20x20
functional map with the orientation term, ZoomOut 20 -> 100 at full resolution.

Each pair runs ilc, ilc fast, then pyFM, alternating, single-threaded; the ratio per pair is
reported (the machine is shared, so absolute seconds drift; the ratio is the number).

    OMP_NUM_THREADS=1 python benchmarks/correspondence_speed.py [--pairs 5]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--collection", default="FAUST_r")
    ap.add_argument("--pairs", type=int, default=5)
    args = ap.parse_args()

    from pyFM.functional import FunctionalMapping
    from pyFM.mesh import TriMesh

    import ilc
    from ilc.datasets import open_collection
    from ilc.pipeline import FAST, PipelineConfig
    from ilc.evaluation import GroundTruthDistances, map_error

    col = open_collection(args.collection)
    pairs = [("tr_reg_000", "tr_reg_001")] if args.collection == "FAUST_r" else []
    pairs += [p for p in col.pairs()[:: max(1, len(col.pairs()) // args.pairs)] if p not in pairs]
    pairs = pairs[: args.pairs]
    print(f"OMP_NUM_THREADS={os.environ['OMP_NUM_THREADS']}; seconds from two files to the map")
    print(f"{'pair':<26}{'ilc [s]':>9}{'fast [s]':>10}{'pyFM [s]':>10}{'ratio':>8}{'fast':>7}"
          f"{'ilc err':>9}{'fast err':>10}{'pyFM err':>10}")
    ratios, ratios_fast, e_ilc, e_fast, e_pyfm = [], [], [], [], []
    for a, b in pairs:
        pa, pb = col.mesh_path(a), col.mesh_path(b)
        t = time.perf_counter()
        src, tgt = ilc.Shape.from_file(pa), ilc.Shape.from_file(pb)
        corr = ilc.correspond(src, tgt)
        t_ilc = time.perf_counter() - t

        t = time.perf_counter()
        src, tgt = ilc.Shape.from_file(pa), ilc.Shape.from_file(pb)  # nothing cached
        corr_fast = ilc.correspond(src, tgt, config=PipelineConfig(**FAST))
        t_fast = time.perf_counter() - t

        t = time.perf_counter()
        m_src, m_tgt = TriMesh.load(str(pa)), TriMesh.load(str(pb))
        model = FunctionalMapping(m_tgt, m_src)  # p2p_21: source -> target
        model.preprocess(n_descr=100, descr_type="WKS", subsample_step=5, k_process=200, verbose=False)
        model.fit(K=(20, 20), w_descr=1.0, w_lap=1e-3, w_dcomm=1.0, w_orient=1.0, verbose=False)
        fm = model.zoomout_refine(nit=16, step=5, verbose=False)
        p2p = np.asarray(model.get_p2p(fm))
        t_pyfm = time.perf_counter() - t

        gt = GroundTruthDistances(col.shape(b), col.correspondence(b), f"{col.name}-{b}")
        ei = 100 * map_error(corr.point_map, col.correspondence(a), gt)
        ef = 100 * map_error(corr_fast.point_map, col.correspondence(a), gt)
        ep = 100 * map_error(p2p, col.correspondence(a), gt)
        ratios.append(t_pyfm / t_ilc)
        ratios_fast.append(t_pyfm / t_fast)
        e_ilc.append(ei)
        e_fast.append(ef)
        e_pyfm.append(ep)
        print(f"{a + ' -> ' + b:<26}{t_ilc:>9.2f}{t_fast:>10.2f}{t_pyfm:>10.2f}{t_pyfm / t_ilc:>7.1f}x"
              f"{t_pyfm / t_fast:>6.1f}x{ei:>9.2f}{ef:>10.2f}{ep:>10.2f}", flush=True)
    print(f"{'mean':<26}{'':>9}{'':>10}{'':>10}{np.mean(ratios):>7.1f}x{np.mean(ratios_fast):>6.1f}x"
          f"{np.mean(e_ilc):>9.2f}{np.mean(e_fast):>10.2f}{np.mean(e_pyfm):>10.2f}")
    print(f"ratio (pyFM time / ilc time): median {np.median(ratios):.1f}x, min {np.min(ratios):.1f}x; "
          f"fast: median {np.median(ratios_fast):.1f}x, min {np.min(ratios_fast):.1f}x")


if __name__ == "__main__":
    main()
