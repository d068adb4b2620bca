"""Laplace-Beltrami eigenbasis of a mesh (generalised eigenproblem L phi = lambda M phi)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla


def laplacian_eigenbasis(L: sp.spmatrix, M: sp.spmatrix, k: int, seed: int = 0):
    """Smallest ``k`` eigenpairs of ``L phi = lambda M phi``.

    Parameters
    ----------
    L : (n, n) sparse, symmetric positive semi-definite stiffness matrix
    M : (n, n) sparse, diagonal positive mass matrix
    k : int
        Number of eigenpairs.
    seed : int
        Seeds the Lanczos start vector, so the basis (signs included) is reproducible.

    Returns
    -------
    evals : (k,) float64, ascending (first ~0)
    evecs : (n, k) float64, M-orthonormal
    """
    n = L.shape[0]
    v0 = np.random.default_rng(seed).standard_normal(n)
    # shift-invert around a small negative sigma: L - sigma M is positive definite
    sigma = -1e-8 * abs(L.diagonal()).mean()
    # A Krylov subspace of 1.5 k (ARPACK's default is 2k + 1) is 25-60 % faster at k = 100,
    # but it can skip copies of a multiple eigenvalue (it did on an icosphere). Sylvester's
    # law of inertia tells: the number of negative pivots of L - s M is the number of
    # eigenvalues below s. If more lie below the largest one found than were found,
    # solve again with the default subspace.
    ncv = min(n - 1, max(k + 20, int(1.5 * k)))
    evals, evecs = sla.eigsh(L, k=k, M=M, sigma=sigma, which="LM", v0=v0, ncv=ncv)
    top = float(np.max(evals))
    if ncv < min(n - 1, 2 * k + 1) and eigenvalues_below(L, M, top + 1e-6 * abs(top) + 1e-12) > k:
        evals, evecs = sla.eigsh(L, k=k, M=M, sigma=sigma, which="LM", v0=v0)
    order = np.argsort(evals)
    evals, evecs = evals[order], evecs[:, order]
    evals[0] = max(evals[0], 0.0)
    return evals, evecs


def eigenvalues_below(L: sp.spmatrix, M: sp.spmatrix, s: float) -> int:
    """Number of eigenvalues of ``L phi = lambda M phi`` below ``s`` (Sylvester's law of inertia).

    Counts the negative pivots of a symmetric (diagonal-pivoting) LU factorisation of ``L - s M``.
    """
    A = (L - s * M).tocsc()
    lu = sla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    return int(np.count_nonzero(lu.U.diagonal() < 0))
