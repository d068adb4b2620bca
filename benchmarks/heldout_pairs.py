"""Pairs outside a collection's test list: where ilc's choice rules were never tuned.

Every threshold of the pipeline (``ilc.config``) was chosen by looking at the maps of the test
lists (``test_pairs.txt``), so the test lists' means are in-sample. This writes pairs of the same
collection that are not in its test list (in either order), to run the benchmark on with
``benchmarks/correspondence.py --pair-list FILE``:

- TOSCA_r (``--same-class``): every pair of shapes of one class not in the test list (the test
  list has all the others: on the data here, 130 michael pairs are left);
- FAUST_r: a seeded random sample of ``--count`` of the 4650 pairs not in the test list (the
  shapes are the same 100, the pairs are new);
- ``--exclude FILE``: pairs of an earlier held-out list left out too, for a second sample that
  no rule motivated by the first one has seen.

Usage::

    python benchmarks/heldout_pairs.py --collection FAUST_r --count 150 \\
        --out benchmarks/results/heldout_FAUST_r.txt
    python benchmarks/heldout_pairs.py --collection TOSCA_r --same-class \\
        --out benchmarks/results/heldout_TOSCA_r.txt
    python benchmarks/heldout_pairs.py --collection FAUST_r --count 150 --seed 1 \\
        --exclude benchmarks/results/heldout_FAUST_r.txt --out benchmarks/results/heldout2_FAUST_r.txt
"""

from __future__ import annotations

import argparse
import itertools
import re
from pathlib import Path

import numpy as np


def shape_class(name: str) -> str:
    """The class of a shape name: the name without its trailing digits (``victoria12`` -> ``victoria``)."""
    return re.sub(r"\d+$", "", name)


def heldout_pairs(names, test_pairs, same_class: bool = False, count: int | None = None, seed: int = 0,
                  exclude=()) -> list:
    """Pairs of ``names`` (sorted, each pair once, first name before second) in neither order
    among ``test_pairs`` or ``exclude``; of one class only with ``same_class``; ``count`` of them
    drawn with ``seed`` (sorted again) where given."""
    left_out = [tuple(p) for p in test_pairs] + [tuple(p) for p in exclude]
    test = set(left_out) | {p[::-1] for p in left_out}
    pairs = [(a, b) for a, b in itertools.combinations(sorted(names), 2)
             if (a, b) not in test and (not same_class or shape_class(a) == shape_class(b))]
    if count is not None and count < len(pairs):
        pick = np.random.default_rng(seed).choice(len(pairs), size=count, replace=False)
        pairs = [pairs[i] for i in sorted(pick)]
    return pairs


def main(argv=None):
    from correspondence import read_pairs  # benchmarks/ is the script's own folder
    from ilc.datasets import open_collection

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--collection", default="FAUST_r")
    ap.add_argument("--same-class", action="store_true", help="only pairs of shapes of one class")
    ap.add_argument("--count", type=int, default=None, help="draw this many (seeded)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--exclude", default=None, help="a pair list (one 'A B' a line) to leave out too")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    col = open_collection(args.collection)
    exclude = read_pairs(args.exclude) if args.exclude else []
    pairs = heldout_pairs(col.names(), col.pairs(), args.same_class, args.count, args.seed, exclude)
    Path(args.out).write_text("".join(f"{a} {b}\n" for a, b in pairs))
    print(f"{len(pairs)} pairs of {args.collection} outside its test list -> {args.out}")


if __name__ == "__main__":
    main()
