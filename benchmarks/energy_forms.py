"""Which pairs does the product gate send to the product energy, in the reverse direction?

``benchmarks/correspondence.py`` records hold the energy form of each pair's forward selection
(``energy_form``: "sum", or "product" where the product gate switched it). The reverse check
also runs the pipeline target -> source, whose selection has a gate decision of its own. A
change confined to product-form selections (``PipelineConfig.refined_product_weights``) can
only change the maps of pairs with a product-form selection in either direction; this script
finds the reverse ones (steps 1-4 only, target -> source, default configuration) for the pairs
whose record is sum-form, so that only those pairs need rerunning.

Usage::

    OMP_NUM_THREADS=1 python benchmarks/energy_forms.py --collection TOSCA_r \\
        --records benchmarks/results/TOSCA_r.auto_arbiter.jsonl --out benchmarks/results/TOSCA_r.reverse_forms.txt

Writes one line per sum-form pair: ``SOURCE TARGET FORM`` (FORM of the target -> source
selection); resumable, and ``--part i --parts n`` splits the list between processes.
"""

from __future__ import annotations

import argparse
import json
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--collection", required=True)
    ap.add_argument("--records", required=True, help="correspondence.py records with ilc-zoomout-auto")
    ap.add_argument("--out", required=True)
    ap.add_argument("--part", type=int, default=0)
    ap.add_argument("--parts", type=int, default=1)
    args = ap.parse_args()

    from ilc.datasets import open_collection
    from ilc.pipeline import PipelineConfig, select_hypothesis

    col = open_collection(args.collection)
    forms = {}
    with open(args.records) as fh:
        for line in fh:
            rec = json.loads(line)
            forms[tuple(rec["pair"])] = rec["methods"]["ilc-zoomout-auto"]["energy_form"]
    done = set()
    if os.path.exists(args.out):
        with open(args.out) as fh:
            done = {tuple(line.split()[:2]) for line in fh if line.strip()}
    todo = sorted(k for k, f in forms.items() if f == "sum")[args.part::args.parts]
    for a, b in todo:
        if (a, b) in done:
            continue
        # the collection keeps each shape (and its cached eigenbasis, landmarks) for later pairs
        sel = select_hypothesis(col.shape(b), col.shape(a), "auto", 0, PipelineConfig())
        with open(args.out, "a") as fh:
            fh.write(f"{a} {b} {sel.energy_form}\n")


if __name__ == "__main__":
    main()
