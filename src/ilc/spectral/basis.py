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
    # ARPACK's default subspace (2k + 1) is kept: a smaller one (1.5 k) is ~25 % faster at
    # k = 100 but skipped eigenvalues of multiplicity 5 on an icosphere (measured)
    evals, evecs = sla.eigsh(L, k=k, M=M, sigma=sigma, which="LM", v0=v0)
    order = np.argsort(evals)
    evals, evecs = evals[order], evecs[:, order]
    evals[0] = max(evals[0], 0.0)
    return evals, evecs
