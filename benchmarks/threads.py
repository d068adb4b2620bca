"""BLAS threads: ``ilc.correspond`` with one thread against the libraries' own default, same run.

Each setting (default pipeline, ``--turbo``) on each pair, alternating one thread
(``threadpoolctl.threadpool_limits(1)``) and no limit, ``--repeats`` rounds, best time of each;
shapes read fresh every time (nothing cached between runs). Run it WITHOUT ``OMP_NUM_THREADS`` /
``OPENBLAS_NUM_THREADS`` set, or both sides get one thread.

    python benchmarks/threads.py --repeats 2
"""
from __future__ import annotations

import argparse
import os
import time

from threadpoolctl import threadpool_info, threadpool_limits

import ilc
from ilc.datasets import example_collection, open_collection
from ilc.pipeline import TURBO, PipelineConfig

SETTINGS = {"default": {}, "turbo": TURBO}


def timed(collection, a: str, b: str, config: PipelineConfig) -> float:
    """Seconds from two files to the map (read, eigenbases, landmarks, matching, refinement)."""
    t = time.perf_counter()
    ilc.correspond(ilc.Shape.from_file(collection.mesh_path(a)), ilc.Shape.from_file(collection.mesh_path(b)),
                   config=config)
    return time.perf_counter() - t


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--pairs", nargs="*", default=["example:tr_reg_000:tr_reg_001", "TOSCA_r:david10:david6"],
                    help="COLLECTION:SOURCE:TARGET ('example' for the shipped pair)")
    args = ap.parse_args(argv)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        if os.environ.get(var):
            print(f"warning: {var}={os.environ[var]} is set: the unlimited runs are limited too")
    pools = ", ".join(f"{p['internal_api']} ({p['num_threads']} threads)" for p in threadpool_info())
    print(f"{os.cpu_count()} CPUs; thread pools: {pools}; best of {args.repeats} rounds, seconds")
    # a first call outside the timing: imports, the solvers' first use
    col0 = example_collection()
    ilc.correspond(col0.shape("tr_reg_000"), col0.shape("tr_reg_001"), config=PipelineConfig(**TURBO))
    print(f"{'pair':28s} {'setting':8s} {'1 thread':>9s} {'default':>9s} {'ratio':>6s}")
    for spec in args.pairs:
        name, a, b = spec.split(":")
        col = example_collection() if name == "example" else open_collection(name)
        for setting, overrides in SETTINGS.items():
            cfg = PipelineConfig(**overrides)
            best = {"one": float("inf"), "default": float("inf")}
            for _ in range(args.repeats):
                with threadpool_limits(limits=1):
                    best["one"] = min(best["one"], timed(col, a, b, cfg))
                best["default"] = min(best["default"], timed(col, a, b, cfg))
            print(f"{a + ' -> ' + b:28s} {setting:8s} {best['one']:9.2f} {best['default']:9.2f}"
                  f" {best['default'] / best['one']:5.2f}x", flush=True)


if __name__ == "__main__":
    main()
