"""ilc's landmark pairs handed to pyFM (the paper's plug-and-play promise)."""

import numpy as np
import pytest

pytest.importorskip("pyFM", reason="pyFM (pip install pyfmaps) is not installed")

from ilc.datasets import example_collection  # noqa: E402
from ilc.evaluation import GroundTruthDistances, map_error  # noqa: E402
from ilc.landmarks import ordered_landmarks  # noqa: E402
from ilc.pipeline import correspond  # noqa: E402


def test_pyfm_with_ilc_landmarks_beats_rank_order(tmp_path):
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "example", Path(__file__).resolve().parents[1] / "examples" / "pyfm_with_ilc_landmarks.py"
    )
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)

    col = example_collection()
    src, tgt = col.shape("tr_reg_000"), col.shape("tr_reg_001")
    gt = GroundTruthDistances(tgt, col.correspondence("tr_reg_001"), "example-tr_reg_001", tmp_path)
    corr = correspond(src, tgt)
    pairs = corr.landmark_pairs[corr.pair_confidence >= 0.5]
    assert len(pairs) >= 3
    with_ilc = example.pyfm_map(tgt, src, pairs, k_process=100)
    rank = np.stack([ordered_landmarks(src).indices, ordered_landmarks(tgt).indices], axis=1)
    with_rank = example.pyfm_map(tgt, src, rank, k_process=100)
    e_ilc = 100 * map_error(with_ilc, col.correspondence("tr_reg_000"), gt)
    e_rank = 100 * map_error(with_rank, col.correspondence("tr_reg_000"), gt)
    assert e_ilc < 4.0  # measured ~2 on this pair
    assert e_ilc < e_rank
