"""Plug-and-play: hand ilc's landmark pairs to pyFM.

ilc finds landmark pairs between two shapes without any input, and checks them
against the dense map they lead to. pyFM takes landmarks as extra descriptors in
``FunctionalMapping.preprocess(landmarks=...)``. This script runs pyFM on the
pair shipped with ilc three ways (no landmarks, the paper's rank-order
landmarks, ilc's verified pairs) and prints the error of each map.

    python examples/pyfm_with_ilc_landmarks.py
"""

from __future__ import annotations

import numpy as np
from pyFM.functional import FunctionalMapping
from pyFM.mesh import TriMesh

import ilc
from ilc.datasets import example_collection
from ilc.evaluation import GroundTruthDistances, map_error


def pyfm_map(target: ilc.Shape, source: ilc.Shape, landmarks=None, k_process=120):
    """pyFM's ZoomOut pipeline; returns the source -> target vertex map.

    ``landmarks`` are (source vertex, target vertex) pairs, as ilc returns them.
    """
    mt = TriMesh(np.asarray(target.vertices), np.asarray(target.faces))
    ms = TriMesh(np.asarray(source.vertices), np.asarray(source.faces))
    model = FunctionalMapping(mt, ms)  # mesh1 = target, so pyFM's p2p_21 maps source -> target
    kw = {}
    if landmarks is not None:
        kw["landmarks"] = np.asarray(landmarks)[:, ::-1]  # pyFM wants (mesh1 vertex, mesh2 vertex)
    model.preprocess(n_descr=100, descr_type="WKS", subsample_step=5, k_process=k_process, verbose=False, **kw)
    model.fit(K=(20, 20), w_descr=1.0, w_lap=1e-3, w_dcomm=1.0, w_orient=1.0, verbose=False)
    fm = model.zoomout_refine(nit=16, step=5, verbose=False)
    return np.asarray(model.get_p2p(fm), dtype=np.int64)


def main():
    col = example_collection()
    source, target = col.shape("tr_reg_000"), col.shape("tr_reg_001")
    gt = GroundTruthDistances(target, col.correspondence("tr_reg_001"), "example-tr_reg_001")

    corr = ilc.correspond(source, target)  # landmarks matched and verified against the dense map
    pairs = corr.landmark_pairs[corr.pair_confidence >= 0.5]
    rank = ilc.ordered_landmarks(source).indices, ilc.ordered_landmarks(target).indices
    rank_pairs = np.stack([rank[0], rank[1]], axis=1)

    for label, lm in [("no landmarks", None), ("rank-order landmarks (paper)", rank_pairs), ("ilc landmark pairs", pairs)]:
        p2p = pyfm_map(target, source, lm)
        print(f"pyFM, {label:<30} error x100 = {100 * map_error(p2p, col.correspondence('tr_reg_000'), gt):.2f}")
    print(f"ilc.correspond (for reference)         error x100 = "
          f"{100 * map_error(corr.point_map, col.correspondence('tr_reg_000'), gt):.2f}")


if __name__ == "__main__":
    main()
