"""The full mesh's eigenbasis of ``--coarse``'s last ZoomOut: ARPACK against the two-grid solver.

For FAUST_r tr_reg_000 (5k vertices) and its midpoint subdivisions (20k, 80k): the first
``k`` eigenpairs by :func:`ilc.spectral.basis.laplacian_eigenbasis` (ARPACK, shift-invert), and
by the two-grid path of ``ilc.multires._fine_eigenbasis``: the copy decimated to ~``coarse``
vertices, its first ``1.3 k`` eigenvectors (ARPACK on the copy), interpolated to the full mesh,
two steps of subspace iteration with Rayleigh-Ritz (:func:`ilc.spectral.basis.refined_eigenbasis`).
Reported: seconds of each (the two-grid's with and without the copy's own solve, which
``--coarse`` needs anyway), the largest and median relative eigenvalue error against ARPACK,
and how much of each of ARPACK's first ``k - 10`` eigenvectors the two-grid basis spans (the
norm of its M-projection on that basis, 1 = all of it: the mean, and how many are below 0.95).
Single thread; both in the same run.

``--pipeline N``: instead, ``ilc match --coarse --fast`` (:data:`ilc.pipeline.COARSE_FAST`) from two
files to the map on the first N pairs of the speed benchmark's FAUST_r list, with each fine basis,
alternating, ``--repeats`` times each: seconds, and the two-grid's over ARPACK's per pair (the
cleanest measure of the change; the machine is shared, so compare within a pair).

    OMP_NUM_THREADS=1 python benchmarks/fine_basis.py [--sizes 0,1,2] [--k 100,150]
    OMP_NUM_THREADS=1 python benchmarks/fine_basis.py --pipeline 5 [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="0,1,2", help="midpoint subdivisions of the 5k mesh")
    ap.add_argument("--k", default="100,150", help="eigenpairs (100: --coarse --fast, 150: --coarse)")
    ap.add_argument("--pipeline", type=int, default=0, metavar="N", help="time --coarse --fast on N pairs instead")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    if args.pipeline:
        return pipeline(args.pipeline, args.repeats)

    from ilc.datasets import open_collection
    from ilc.meshops import subdivide
    from ilc.multires import TWO_GRID_TOLERANCE, _fine_basis_size, coarse_copy
    from ilc.pipeline import COARSE_VERTICES, PipelineConfig
    from ilc.shape import Shape
    from ilc.spectral.basis import interpolation_matrix, laplacian_eigenbasis, refined_eigenbasis

    base = open_collection("FAUST_r").shape("tr_reg_000")
    # warm-up (first calls load LAPACK / ARPACK wrappers and allocate), off the clock
    small = coarse_copy(base, PipelineConfig(coarse_vertices=500))
    L, M = small.laplacian
    refined_eigenbasis(L, M, laplacian_eigenbasis(L, M, 30)[1], 20)
    print(f"OMP_NUM_THREADS={os.environ['OMP_NUM_THREADS']}")
    print(f"{'vertices':>9} {'k':>4} {'copy':>5} {'ARPACK [s]':>11} {'two-grid [s]':>13} {'+copy solve':>12} "
          f"{'ratio':>6} {'eig err max':>12} {'median':>9} {'spanned':>8} {'< 0.95':>7} {'residual':>9}")
    for level in (int(x) for x in args.sizes.split(",")):
        v, f = base.vertices, base.faces
        for _ in range(level):
            v, f = subdivide(v, f)
        for k in (int(x) for x in args.k.split(",")):
            n_copy = 1000 if k <= 100 else COARSE_VERTICES  # --coarse --fast / --coarse
            shape = Shape(v, f, name=f"tr_reg_000 x{4 ** level}")
            L, M = shape.laplacian
            t = time.perf_counter()
            evals, evecs = laplacian_eigenbasis(L, M, k)
            t_arpack = time.perf_counter() - t

            copy = coarse_copy(shape, PipelineConfig(coarse_vertices=n_copy))
            m = _fine_basis_size(copy, k)
            t = time.perf_counter()
            copy.eigenbasis(m)
            t_copy = time.perf_counter() - t
            t = time.perf_counter()
            start = interpolation_matrix(copy.vertices, shape.vertices) @ copy.eigenbasis(m)[1]
            w, X, residual = refined_eigenbasis(L, M, start, k, steps=2, max_steps=4, tol=TWO_GRID_TOLERANCE)
            t_two = time.perf_counter() - t

            rel = np.abs(w[1:] - evals[1:]) / evals[1:]
            mass = M.diagonal()
            spanned = np.linalg.norm(X.T @ (mass[:, None] * evecs[:, : k - 10]), axis=0)
            print(f"{shape.n_vertices:>9} {k:>4} {copy.n_vertices:>5} {t_arpack:>11.2f} {t_two:>13.2f} "
                  f"{t_two + t_copy:>12.2f} {t_arpack / t_two:>5.1f}x {rel.max():>12.4f} {np.median(rel):>9.5f} "
                  f"{spanned.mean():>8.4f} {int(np.sum(spanned < 0.95)):>7} {residual:>9.3f}", flush=True)


def pipeline(n_pairs: int, repeats: int):
    import ilc
    from ilc.datasets import open_collection
    from ilc.evaluation import GroundTruthDistances, map_error
    from ilc.pipeline import COARSE_FAST, PipelineConfig

    from correspondence_speed import speed_pairs  # this folder: the speed benchmark's pairs

    col = open_collection("FAUST_r")
    print(f"OMP_NUM_THREADS={os.environ['OMP_NUM_THREADS']}; --coarse --fast, two files to the map, "
          f"median of {repeats}")
    print(f"{'pair':<26} {'ARPACK [s]':>11} {'two-grid [s]':>13} {'ratio':>7} {'fine ARPACK':>12} {'fine 2-grid':>12} "
          f"{'err ARPACK':>11} {'err 2-grid':>11}")
    ratios = []
    for a, b in speed_pairs(col, n_pairs):
        gt = GroundTruthDistances(col.shape(b), col.correspondence(b), f"{col.name}-{b}")
        t = {"arpack": [], "two_grid": []}
        fine = {"arpack": [], "two_grid": []}
        err = {}
        for _ in range(repeats):
            for basis in ("arpack", "two_grid"):
                t0 = time.perf_counter()
                src, tgt = ilc.Shape.from_file(col.mesh_path(a)), ilc.Shape.from_file(col.mesh_path(b))
                corr = ilc.correspond(src, tgt, config=PipelineConfig(**COARSE_FAST, fine_basis=basis))
                t[basis].append(time.perf_counter() - t0)
                fine[basis].append(corr.timings["fine"])
                err[basis] = 100 * map_error(corr.point_map, col.correspondence(a), gt)
        med = {k: float(np.median(v)) for k, v in t.items()}
        ratios.append(med["two_grid"] / med["arpack"])
        print(f"{a + ' -> ' + b:<26} {med['arpack']:>11.2f} {med['two_grid']:>13.2f} {ratios[-1]:>7.2f} "
              f"{np.median(fine['arpack']):>12.2f} {np.median(fine['two_grid']):>12.2f} "
              f"{err['arpack']:>11.2f} {err['two_grid']:>11.2f}", flush=True)
    print(f"two-grid time / ARPACK time: median {np.median(ratios):.2f}, range {min(ratios):.2f}-{max(ratios):.2f}")


if __name__ == "__main__":
    main()
