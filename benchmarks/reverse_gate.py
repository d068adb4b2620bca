"""What ``PipelineConfig.reverse_below`` and ``reverse_below_product`` would do, from full-list records made with the reverse check.

Records made with a gate already (pairs recorded as left out) serve thresholds that leave those
pairs out too. Each record of ``benchmarks/correspondence.py`` (``--modes auto``) holds the final map's error,
the forward map's error where the reverse map was kept (``forward_error``), the final map's
energy and the reverse check's ``forward_ratio`` (the reverse map's energy over the forward
map's), so the forward map's energy is known on every pair. Below a threshold the reverse check
is left out and the forward map returned: this prints, per threshold, the share of pairs left
out, the mean and median error that gives, the maps above 5, the maps it makes worse by > 0.5, and the share of
pairs that landmarks make worse by > 0.5 against the "no landmarks" rows of ``--none``. Only
the maps come from the records: the landmark pairs of a forward map that the reverse check
replaced are not recorded (rerun those pairs with ``--set reverse_below=T`` for them).

    python benchmarks/reverse_gate.py benchmarks/results/FAUST_r.coarse_fast_2grid.jsonl \\
        --none benchmarks/results/FAUST_r.none.jsonl --thresholds 0.6,0.7,0.8,0.9
    python benchmarks/reverse_gate.py benchmarks/results/TOSCA_r.turbo_fine_rev.jsonl \
        --thresholds 0.75,0.9,0.95,1.0 --product-thresholds none,2e-5,5e-5,1e-4
"""

from __future__ import annotations

import argparse
import json
from types import SimpleNamespace

import numpy as np

AUTO = "ilc-zoomout-auto"


def load(paths, method: str) -> dict:
    """``{(source, target): record}`` of ``method``, later files winning per pair."""
    out = {}
    for path in paths:
        with open(path) as fh:
            for line in fh:
                rec = json.loads(line)
                if method in rec["methods"]:
                    out[tuple(rec["pair"])] = rec["methods"][method]
    return out


def forward_energy(rec: dict) -> float:
    """The forward map's energy: the final map's where the forward map was kept, else the final
    (reverse) map's divided by ``forward_ratio``."""
    e = float(rec["final_energy"]["energy"])
    return e / rec["reverse"]["forward_ratio"] if rec["reverse"]["kept"] else e


def gated(rec: dict, threshold: float | None, product_threshold: float | None = None) -> tuple[bool, float]:
    """(left out, error) of one pair under ``reverse_below=threshold`` and
    ``reverse_below_product=product_threshold`` (the pipeline's own rule,
    :func:`ilc.pipeline.reverse_skipped`, on the forward map's energy). A pair the record left
    out already must be left out by the rule too (its reverse map is unknown): ValueError."""
    from ilc.pipeline import PipelineConfig, reverse_skipped

    if rec["reverse"].get("skipped"):
        forward = SimpleNamespace(energy_form=rec["energy_form"], energy={"energy": float(rec["final_energy"]["energy"])})
    else:
        forward = SimpleNamespace(energy_form=rec["energy_form"], energy={"energy": forward_energy(rec)})
    skip = reverse_skipped(forward, PipelineConfig(reverse_below=threshold, reverse_below_product=product_threshold))
    if rec["reverse"].get("skipped") and not skip:
        raise ValueError("the record left this pair out of the reverse check")
    return skip, float(rec.get("forward_error", rec["error"]) if skip else rec["error"])


def _thresholds(text: str) -> list:
    return [None if x.strip().lower() in ("none", "null") else float(x) for x in text.split(",")]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("records", nargs="+")
    ap.add_argument("--none", nargs="*", default=[], help="records with the 'no landmarks' rows")
    ap.add_argument("--none-method", default="ilc-zoomout-none")
    ap.add_argument("--thresholds", default="0.5,0.6,0.7,0.8,0.9,1.0", help="reverse_below values (sum form; 'none': every pair)")
    ap.add_argument("--product-thresholds", default="none",
                    help="reverse_below_product values (product form; 'none': every pair)")
    args = ap.parse_args()

    auto = load(args.records, AUTO)
    if any("reverse" not in r for r in auto.values()):
        raise SystemExit("these records were made without the reverse check")
    none = load(args.none, args.none_method) if args.none else {}
    pairs = sorted(auto)
    base = np.array([auto[p]["error"] for p in pairs])
    ref = np.array([none[p]["error"] if p in none else np.nan for p in pairs])
    kept = np.array([auto[p]["reverse"]["kept"] for p in pairs])
    product = np.array([auto[p]["energy_form"] != "sum" for p in pairs])
    print(f"{len(pairs)} pairs ({int(product.sum())} in the product form); as recorded: mean {base.mean():.3f}, "
          f"median {np.median(base):.2f}" + (f", made worse by landmarks {100 * np.mean(base - ref > 0.5):.1f} %" if none else ""))
    print(f"{'reverse_below':>13} {'_product':>9} {'left out':>9} {'mean':>7} {'median':>7} {'maps > 5':>8} "
          f"{'worse>0.5':>10} {'made worse':>11} {'reverse kept, left out':>23}")
    for t in _thresholds(args.thresholds):
        for tp in _thresholds(args.product_thresholds):
            try:
                res = [gated(auto[p], t, tp) for p in pairs]
            except ValueError:
                print(f"{t!s:>13} {tp!s:>9}   (the records left out pairs this rule would check)")
                continue
            skip = np.array([s for s, _ in res])
            err = np.array([e for _, e in res])
            made = f"{100 * np.mean(err - ref > 0.5):.1f} %" if none else "-"
            print(f"{t!s:>13} {tp!s:>9} {100 * skip.mean():>8.0f}% {err.mean():>7.3f} {np.median(err):>7.2f} "
                  f"{int((err > 5).sum()):>8d} {int((err - base > 0.5).sum()):>10d} {made:>11} {int((skip & kept).sum()):>23d}")


if __name__ == "__main__":
    main()
