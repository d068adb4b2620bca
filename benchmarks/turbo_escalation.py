"""Could ``--turbo`` hand its doubtful pairs to a slower pipeline? Offline, from the kept full lists.

For each pair of a test list, the turbo run's own ground-truth-free signals flag it or not: a rival
map (``Correspondence.alternatives``) that sends at least ``D`` of the sampled vertices elsewhere
and scores within ``r`` times the kept map's score, or (``|product``) the pair was verified in the
product form. A flagged pair takes the slower pipeline's map (its record in the default's or
``--coarse --fast``'s full-list files). Printed: the share flagged, the mean error x100 of the mixed
list, and how many of turbo's maps with error > 5 were flagged. The last row is ``ilc match``'s
close-call note (:func:`ilc.pipeline.close_call`, which suggests ``--accurate``). No pipeline is run.

    python benchmarks/turbo_escalation.py --collection TOSCA_r [--turbo turbo_close]
    python benchmarks/turbo_escalation.py --collection FAUST_r --turbo heldout_turbo --accurate heldout_accurate

``--turbo``: the turbo records to read, ``results/<collection>.<name>.jsonl`` ("turbo", the default,
made the stored ``turbo_escalation_*.txt``; "turbo_close": the current turbo's, ``*_close.txt``).
``--accurate``: the slower pipeline's records instead of the full lists' default and ``--coarse
--fast`` files (e.g. the held-out pairs' accurate run; one column then).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from correspondence import record_close_call  # benchmarks/ is the script's own folder
from reverse_gate import AUTO, load as load_records

RESULTS = Path(__file__).resolve().parent / "results"
#: the default's full-list records (later files win per pair, as in correspondence.py --report)
DEFAULT_FILES = ("auto_lw5.w0", "auto_lw5.w1", "auto_gate")
COARSE_FAST_FILES = ("coarse_fast_2grid",)


def load(collection: str, names) -> dict:
    """``{(source, target): record}`` of ``ilc-zoomout-auto`` over the given result files."""
    return load_records([RESULTS / f"{collection}.{name}.jsonl" for name in names], AUTO)


def rival_ratio(record: dict, share: float) -> float:
    """Lowest score of a rival sending >= ``share`` of the vertices elsewhere, over the kept map's."""
    ratios = [a["score"] / record["final_score"] for a in record["alternatives"] if a["disagreement"] >= share]
    return min(ratios) if ratios else np.inf


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--collection", default="FAUST_r")
    ap.add_argument("--turbo", default="turbo", help="the turbo records: results/<collection>.<TURBO>.jsonl")
    ap.add_argument("--accurate", nargs="+", default=None, metavar="NAME",
                    help="the slower pipeline's records, results/<collection>.<NAME>.jsonl (later files win)")
    args = ap.parse_args(argv)
    turbo = load(args.collection, (args.turbo,))
    if args.accurate:
        slow = {"accurate": load(args.collection, args.accurate)}
    else:
        slow = {"default": load(args.collection, DEFAULT_FILES), "c+fast": load(args.collection, COARSE_FAST_FILES)}
    pairs = [p for p in turbo if all(p in s for s in slow.values())]
    err = np.array([turbo[p]["error"] for p in pairs])
    product = np.array([turbo[p]["energy_form"] == "product" for p in pairs])
    bad = err > 5
    print(f"{args.collection}: {len(pairs)} pairs; turbo {err.mean():.2f} ({bad.sum()} maps > 5), "
          + ", ".join(f"{k} {np.mean([s[p]['error'] for p in pairs]):.2f}" for k, s in slow.items()))
    widths = [11] + [10] * (len(slow) - 1)  # the columns of the stored tables
    print(f"{'rule':28s} {'flagged':>8s}" + "".join(f" {'-> ' + k:>{w}s}" for k, w in zip(slow, widths))
          + f" {'bad flagged':>12s}")
    rules = []
    for share in (0.1, 0.2, 0.3):
        ratio = np.array([rival_ratio(turbo[p], share) for p in pairs])
        for r in (1.1, 1.25, 1.5, 2.0):
            rules += [(f"D {share} r {r}", ratio < r), (f"D {share} r {r} |product", (ratio < r) | product)]
    rules.append(("close call (ilc match)", np.array([record_close_call(turbo[p]) for p in pairs])))
    for name, flag in rules:
        mixed = {k: np.where(flag, [s[p]["error"] for p in pairs], err).mean() for k, s in slow.items()}
        print(f"{name:28s} {flag.mean():8.2f}" + "".join(f" {mixed[k]:{w}.2f}" for k, w in zip(slow, widths))
              + f" {int(np.sum(flag & bad)):>6d} / {int(bad.sum())}")


if __name__ == "__main__":
    main()
