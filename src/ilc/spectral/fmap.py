"""Functional map estimation (paper Eq. 1 and its usual extensions).

Conventions: shape 1 is the source, shape 2 the target. ``C12`` has shape
``(k2, k1)`` and maps the coefficients (in ``evecs1[:, :k1]``) of a function
on shape 1 to the coefficients (in ``evecs2[:, :k2]``) of its transfer to
shape 2. A point map ``p2p_21`` (shape 2 -> shape 1) induces
``C12 = Phi2^T M2 Phi1[p2p_21]`` (:func:`ilc.spectral.convert.fmap_from_pointmap`).

The energy, minimised over ``C`` (k2, k1)::

    w_desc   / tau_desc   * sum_j w_j ||C a_j - b_j||^2               descriptor preservation
  + w_lap    / tau_lap    * sum_rc mask_rc C_rc^2                      Laplacian commutativity
  + w_dcomm  / tau_dcomm  * sum_j w_j ||C G1_j - G2_j C||_F^2          descriptor commutativity
  + w_orient / tau_orient * sum_j u_j ||C O1_j - O2_j C||_F^2          orientation

with ``a_j = Phi1^T M1 desc1[:, j]``, ``b_j = Phi2^T M2 desc2[:, j]``, the
multiplicative operators ``G_j = Phi^T M diag(desc[:, j]) Phi`` (Nogneng &
Ovsjanikov 2017) and the orientation operators ``O_j`` of
:func:`ilc.spectral.operators.spectral_orientation_operators` (Ren et al. 2018).

Normalisation, so that the weights mean the same on any pair of shapes:

* each descriptor column is first scaled to unit RMS on its shape
  (``int f^2 / area = 1``): a descriptor and its transfer then have equal
  coefficients under the true ``C12`` whatever the sizes of the shapes, and
  the descriptors need no normalisation beforehand;
* each orientation stack is scaled to unit Frobenius norm (the operators
  scale like 1 / area and with the descriptor values);
* the Laplacian mask is computed on area-normalised eigenvalues
  (``lambda * area``);
* every ``tau`` is the expected value of its term for a random orthonormal
  ``C`` (Haar), so each term is ~1 for an uninformative map and the weights
  are relative importances, whatever the descriptor count or basis size.

Weights in this normalisation are *not* pyFM's: pyFM's ``w_lap = 1e-3``
corresponds to a much stronger Laplacian term there. Measured on 9 FAUST_r
test pairs (WKS, 20 x 20, ZoomOut 20 -> 100): ``w_lap`` 0.1-1 (default 0.1)
and ``w_orient`` 1-3 work best; ``w_lap = 1e-3`` makes the Laplacian term
negligible.

Solvers (measured single-threaded on a 5k-vertex FAUST_r pair, k1 = k2 = 30,
70 descriptors): descriptor + Laplacian terms only decouple into ``k2``
independent ``k1 x k1`` solves (~3 ms). With operator terms the energy is
still an exact linear least-squares problem in ``vec(C)``: assembling its
``(k1 k2)^2`` normal equations from Kronecker sums (one GEMM over the
descriptors) and a Cholesky solve takes 25 ms with the orientation term and
60 ms with descriptor commutativity (building the multiplicative operators
included), against 0.28 s and 0.50 s for L-BFGS-B with the analytic gradient
run to the same energy (to 1e-7). The dense solve grows like ``k^6`` and
still wins at k = 40 (0.10 s vs 0.89 s) and k = 50 (0.29 s vs 1.9 s), so
``solver="auto"`` uses it up to ``k1 * k2 <= 3600`` (k = 60, a 100 MB
matrix) and L-BFGS-B above.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ..errors import InvalidArgumentError
from .convert import basis_area

__all__ = [
    "fit_functional_map",
    "fmap_energy",
    "laplacian_mask",
    "multiplicative_operators",
    "project",
]

_DENSE_LIMIT = 3600  # k1 * k2 up to which the normal equations are solved directly


# ----------------------------------------------------------------- helpers
def _mass_diag(M, n: int) -> np.ndarray:
    if sp.issparse(M):
        d = np.asarray(M.diagonal(), dtype=np.float64)
    else:
        M = np.asarray(M, dtype=np.float64)
        d = np.diag(M).copy() if M.ndim == 2 else M.ravel()
    if d.shape[0] != n:
        raise InvalidArgumentError(f"mass matrix has {d.shape[0]} rows, expected {n}")
    return d


def _rms(D, m) -> np.ndarray:
    """Root mean square of each column over the surface, zero columns as 1."""
    r = np.sqrt(np.maximum(m @ (D * D), 0.0) / m.sum())
    return np.where(r > 0, r, 1.0)


def project(func, evecs, M) -> np.ndarray:
    """Coefficients ``Phi^T M f`` of functions in an M-orthonormal basis.

    Parameters
    ----------
    func : (n,) or (n, p) array
    evecs : (n, k) array
    M : (n, n) sparse mass matrix, or (n,) vertex areas

    Returns
    -------
    (k,) or (k, p) float64
    """
    f = np.asarray(func, dtype=np.float64)
    m = _mass_diag(M, evecs.shape[0])
    if f.ndim == 1:
        return evecs.T @ (m * f)
    return evecs.T @ (m[:, None] * f)


def laplacian_mask(evals1, evals2, area1: float = 1.0, area2: float = 1.0, kind: str = "resolvent", gamma: float = 0.5):
    """Penalty ``mask[r, c]`` on ``C[r, c]`` from the Laplacian commutativity term.

    Eigenvalues are first made dimensionless (``lambda * area``) and divided
    by their joint maximum. ``kind="squared"``: ``(lambda1_c - lambda2_r)^2``,
    i.e. ``||C L1 - L2 C||^2`` on those eigenvalues. ``kind="resolvent"``
    (Ren et al. 2019): the same commutativity with the bounded resolvent
    ``(L^gamma - i)^-1`` in place of ``L``, which does not blow up with the
    frequency.

    Parameters
    ----------
    evals1 : (k1,) array
    evals2 : (k2,) array
    area1, area2 : float
        Surface areas (the sums of the vertex areas).
    kind : {"resolvent", "squared"}
    gamma : float in (0, 1]

    Returns
    -------
    mask : (k2, k1) float64, >= 0
    """
    l1 = np.abs(np.asarray(evals1, dtype=np.float64)) * area1
    l2 = np.abs(np.asarray(evals2, dtype=np.float64)) * area2
    scale = max(l1.max(), l2.max(), 1e-300)
    l1, l2 = l1 / scale, l2 / scale
    if kind == "squared":
        return np.square(l1[None, :] - l2[:, None])
    if kind != "resolvent":
        raise InvalidArgumentError(f"laplacian mask kind must be 'resolvent' or 'squared', got {kind!r}")
    g1, g2 = l1**gamma, l2**gamma
    re1, re2 = g1 / (g1**2 + 1), g2 / (g2**2 + 1)
    im1, im2 = 1 / (g1**2 + 1), 1 / (g2**2 + 1)
    return np.square(re1[None, :] - re2[:, None]) + np.square(im1[None, :] - im2[:, None])


def multiplicative_operators(desc, evecs, M) -> np.ndarray:
    """``G_j = Phi^T M diag(desc[:, j]) Phi`` for every descriptor column.

    Parameters
    ----------
    desc : (n, p) array
    evecs : (n, k) array
    M : (n, n) sparse (diagonal) or (n,) vertex areas

    Returns
    -------
    (p, k, k) float64, symmetric
    """
    D = np.asarray(desc, dtype=np.float64)
    if D.ndim == 1:
        D = D[:, None]
    m = _mass_diag(M, evecs.shape[0])
    k = evecs.shape[1]
    iu = np.triu_indices(k)
    prod = evecs[:, iu[0]] * evecs[:, iu[1]]  # (n, k(k+1)/2)
    upper = (m[:, None] * D).T @ prod  # (p, k(k+1)/2): one GEMM for all descriptors
    out = np.empty((D.shape[1], k, k))
    out[:, iu[0], iu[1]] = upper
    out[:, iu[1], iu[0]] = upper
    return out


def _expected_op_term(O1, O2, w, skew: bool) -> float:
    """E ||C O1 - O2 C||^2 summed with weights, for a Haar-random partial isometry C."""
    k1, k2 = O1.shape[1], O2.shape[1]
    mk = min(k1, k2)
    sq1 = np.einsum("pij,pij->p", O1, O1)
    sq2 = np.einsum("pij,pij->p", O2, O2)
    val = (mk / k1) * sq1 + (mk / k2) * sq2
    if not skew:
        val = val - 2 * mk / (k1 * k2) * np.trace(O1, axis1=1, axis2=2) * np.trace(O2, axis1=1, axis2=2)
    tot = float(np.dot(w, val))
    return tot if tot > 1e-12 * float(np.dot(w, (mk / k1) * sq1 + (mk / k2) * sq2)) else 1.0


class _Problem:
    """The weighted terms of the energy, reduced to the basis (internal)."""

    def __init__(self, A, B, w, mask, mu, ops):
        self.A, self.B, self.w, self.mask = A, B, w, mask
        self.mu_desc, self.mu_lap = mu
        self.ops = ops  # list of (mu, O1 (p,k1,k1), O2 (p,k2,k2), weights (p,))
        self.k2, self.k1 = mask.shape

    def energy_grad(self, C):
        """Energy and gradient (k2, k1) (the energy without the 1/2 factor)."""
        e = 0.0
        g = np.zeros_like(C)
        if self.mu_desc > 0:
            R = C @ self.A - self.B
            Rw = R * self.w[None, :]
            e += self.mu_desc * float(np.sum(Rw * R))
            g += 2 * self.mu_desc * Rw @ self.A.T
        if self.mu_lap > 0:
            e += self.mu_lap * float(np.sum(self.mask * C * C))
            g += 2 * self.mu_lap * self.mask * C
        for mu, O1, O2, w in self.ops:
            R = np.matmul(C[None], O1) - np.matmul(O2, C[None])  # (p, k2, k1)
            e += mu * float(np.einsum("p,pij,pij->", w, R, R))
            Rw = R * w[:, None, None]
            g += 2 * mu * (np.einsum("pij,pkj->ik", Rw, O1) - np.einsum("pki,pkj->ij", O2, Rw))
        return e, g

    def normal_equations(self):
        """Hessian H (k2 k1, k2 k1) and right-hand side g of E = x^T H x - 2 g^T x + c, row-major vec."""
        k1, k2 = self.k1, self.k2
        N = k1 * k2
        H = np.zeros((N, N))
        S1 = np.zeros((k1, k1))
        S2 = np.zeros((k2, k2))
        if self.mu_desc > 0:
            S1 += self.mu_desc * (self.A * self.w[None, :]) @ self.A.T
        X = np.zeros((k2 * k2, k1 * k1))
        for mu, O1, O2, w in self.ops:
            p = O1.shape[0]
            S1 += mu * np.einsum("p,pij,pkj->ik", w, O1, O1)
            S2 += mu * np.einsum("p,pji,pjk->ik", w, O2, O2)
            X += mu * (O2.reshape(p, -1) * w[:, None]).T @ O1.reshape(p, -1)  # sum_j w_j O2_j (x) O1_j
        # I (x) S1 + S2 (x) I - X - X^T + diag(mask)
        H4 = H.reshape(k2, k1, k2, k1)
        for r in range(k2):
            H4[r, :, r, :] += S1
        for c in range(k1):
            H4[:, c, :, c] += S2
        if self.ops:
            K = X.reshape(k2, k2, k1, k1).transpose(0, 2, 1, 3).reshape(N, N)
            H -= K
            H -= K.T
        H[np.diag_indices(N)] += self.mu_lap * self.mask.ravel()
        rhs = np.zeros((k2, k1))
        if self.mu_desc > 0:
            rhs = self.mu_desc * (self.B * self.w[None, :]) @ self.A.T
        return H, rhs.ravel()


def _solve_rowwise(P: _Problem, fixed: np.ndarray | None) -> np.ndarray:
    """Descriptor + Laplacian terms: row r of C solves (mu_d A W A^T + mu_l diag(mask_r)) c = mu_d A W b_r."""
    AW = P.A * P.w[None, :]
    base = P.mu_desc * AW @ P.A.T  # (k1, k1)
    rhs = P.mu_desc * (P.B * P.w[None, :]) @ P.A.T  # (k2, k1)
    Hs = np.broadcast_to(base, (P.k2, P.k1, P.k1)).copy()
    idx = np.arange(P.k1)
    Hs[:, idx, idx] += P.mu_lap * P.mask
    if fixed is None:
        return np.linalg.solve(Hs, rhs[:, :, None])[:, :, 0]
    C = np.zeros((P.k2, P.k1))
    C[:, 0] = fixed
    rhs = rhs[:, 1:] - Hs[:, 1:, 0] * fixed[:, None]
    C[:, 1:] = np.linalg.solve(Hs[:, 1:, 1:], rhs[:, :, None])[:, :, 0]
    return C


def _solve_dense(P: _Problem, fixed: np.ndarray | None) -> np.ndarray:
    H, g = P.normal_equations()
    k1, k2 = P.k1, P.k2
    if fixed is None:
        free = np.arange(k1 * k2)
        x = np.zeros(k1 * k2)
    else:
        x = np.zeros((k2, k1))
        x[:, 0] = fixed
        x = x.ravel()
        is_free = np.ones((k2, k1), dtype=bool)
        is_free[:, 0] = False
        free = np.flatnonzero(is_free.ravel())
        g = g - H[:, ~is_free.ravel()] @ x[~is_free.ravel()]
    Hf = H[np.ix_(free, free)]
    gf = g[free]
    try:
        x[free] = sla.cho_solve(sla.cho_factor(Hf, lower=False, check_finite=False), gf, check_finite=False)
    except np.linalg.LinAlgError:
        x[free] = sla.lstsq(Hf, gf, check_finite=False)[0]
    return x.reshape(k2, k1)


def _solve_lbfgs(P: _Problem, fixed: np.ndarray | None, x0: np.ndarray | None) -> np.ndarray:
    from scipy.optimize import fmin_l_bfgs_b

    k1, k2 = P.k1, P.k2
    C0 = np.zeros((k2, k1)) if x0 is None else np.array(x0, dtype=np.float64)
    if fixed is not None:
        C0[:, 0] = fixed

    def fun(x):
        C = x.reshape(k2, k1)
        e, g = P.energy_grad(C)
        if fixed is not None:
            g[:, 0] = 0.0
        return e, g.ravel()

    x, _, _ = fmin_l_bfgs_b(fun, C0.ravel(), factr=1e2, pgtol=1e-10, maxiter=5000)
    return x.reshape(k2, k1)


def _build_problem(desc1, desc2, evals1, evecs1, M1, evals2, evecs2, M2, k1, k2,
                   w_desc, w_lap, w_dcomm, w_orient, orient_ops, desc_weights, orient_weights, lap_mask,
                   dcomm_ops=None):
    n1, n2 = evecs1.shape[0], evecs2.shape[0]
    D1 = np.asarray(desc1, dtype=np.float64)
    D2 = np.asarray(desc2, dtype=np.float64)
    D1 = D1[:, None] if D1.ndim == 1 else D1
    D2 = D2[:, None] if D2.ndim == 1 else D2
    if D1.shape[0] != n1 or D2.shape[0] != n2:
        raise InvalidArgumentError(
            f"descriptors must have {n1} and {n2} rows, got {D1.shape[0]} and {D2.shape[0]}"
        )
    if D1.shape[1] != D2.shape[1]:
        raise InvalidArgumentError(f"desc1 and desc2 differ in columns: {D1.shape[1]} vs {D2.shape[1]}")
    p = D1.shape[1]
    for name, k, ev, vec in (("k1", k1, evals1, evecs1), ("k2", k2, evals2, evecs2)):
        if not (1 <= k <= min(len(ev), vec.shape[1])):
            raise InvalidArgumentError(f"{name}={k} exceeds the {min(len(ev), vec.shape[1])} eigenpairs given")
    if min(w_desc, w_lap, w_dcomm, w_orient) < 0 or (w_desc + w_lap + w_dcomm + w_orient) <= 0:
        raise InvalidArgumentError("weights must be >= 0 with at least one positive")
    w = np.ones(p) if desc_weights is None else np.asarray(desc_weights, dtype=np.float64).ravel()
    if w.shape != (p,) or np.any(w < 0):
        raise InvalidArgumentError(f"desc_weights must be {p} non-negative numbers")
    m1, m2 = _mass_diag(M1, n1), _mass_diag(M2, n2)
    phi1, phi2 = evecs1[:, :k1], evecs2[:, :k2]
    # each column to unit RMS on its shape (sqrt(int f^2 / area) = 1): a descriptor and
    # its transfer then have the same coefficients under C12 whatever the shapes' sizes
    r1, r2 = _rms(D1, m1), _rms(D2, m2)
    D1 = D1 / r1[None, :]
    D2 = D2 / r2[None, :]
    A = phi1.T @ (m1[:, None] * D1)  # (k1, p)
    B = phi2.T @ (m2[:, None] * D2)  # (k2, p)
    mask = laplacian_mask(evals1[:k1], evals2[:k2], m1.sum(), m2.sum(), kind=lap_mask)
    mk = min(k1, k2)
    tau_desc = (mk / k1) * float(np.dot(w, np.sum(A * A, 0))) + (mk / k2) * float(np.dot(w, np.sum(B * B, 0)))
    tau_lap = float(mask.sum()) / max(k1, k2)
    mu_desc = w_desc / tau_desc if (w_desc > 0 and tau_desc > 0) else 0.0
    mu_lap = w_lap / tau_lap if (w_lap > 0 and tau_lap > 0) else 0.0
    ops = []
    if w_dcomm > 0:
        if dcomm_ops is not None:
            # operators of the raw columns, given by the caller (reused across calls):
            # G(D / r) = G(D) / r
            G1 = np.asarray(dcomm_ops[0], dtype=np.float64)[:, :k1, :k1]
            G2 = np.asarray(dcomm_ops[1], dtype=np.float64)[:, :k2, :k2]
            if G1.shape != (p, k1, k1) or G2.shape != (p, k2, k2):
                raise InvalidArgumentError(
                    f"dcomm_ops must be stacks ({p}, >={k1}, >={k1}) and ({p}, >={k2}, >={k2}), "
                    f"got {G1.shape}, {G2.shape}"
                )
            G1, G2 = G1 / r1[:, None, None], G2 / r2[:, None, None]
        else:
            G1 = multiplicative_operators(D1, phi1, m1)
            G2 = multiplicative_operators(D2, phi2, m2)
        ops.append((w_dcomm / _expected_op_term(G1, G2, w, skew=False), G1, G2, w))
    if w_orient > 0:
        if orient_ops is None:
            raise InvalidArgumentError(
                "w_orient > 0 needs orient_ops=(O1, O2) from operators.spectral_orientation_operators"
            )
        O1, O2 = (np.asarray(o, dtype=np.float64) for o in orient_ops)
        if O1.ndim == 2:
            O1, O2 = O1[None], O2[None]
        if O1.shape[0] != O2.shape[0] or O1.shape[1] < k1 or O2.shape[1] < k2:
            raise InvalidArgumentError(
                f"orient_ops must be stacks (q, >=k1, >=k1) and (q, >=k2, >=k2), got {O1.shape}, {O2.shape}"
            )
        # each stack to unit Frobenius norm: the operators scale like 1 / area and with the
        # descriptor values, and the commutativity of the true map does not depend on either
        O1, O2 = O1[:, :k1, :k1], O2[:, :k2, :k2]
        O1 = O1 / max(np.linalg.norm(O1), 1e-300)
        O2 = O2 / max(np.linalg.norm(O2), 1e-300)
        if orient_weights is not None:
            u = np.asarray(orient_weights, dtype=np.float64).ravel()
        elif O1.shape[0] == p:
            u = w
        else:
            u = np.ones(O1.shape[0])
        if u.shape != (O1.shape[0],) or np.any(u < 0):
            raise InvalidArgumentError(f"orient_weights must be {O1.shape[0]} non-negative numbers")
        ops.append((w_orient / _expected_op_term(O1, O2, u, skew=True), O1, O2, u))
    return _Problem(A, B, w, mask, (mu_desc, mu_lap), ops), m1, m2


def _constant_column(evecs1, m1, evecs2, m2, k2) -> np.ndarray:
    """C[:, 0] for any point map: the constant phi1_0 goes to sqrt(area2/area1) phi2_0 (signs included)."""
    s1 = np.sign(np.dot(m1, evecs1[:, 0])) or 1.0
    s2 = np.sign(np.dot(m2, evecs2[:, 0])) or 1.0
    col = np.zeros(k2)
    col[0] = s1 * s2 * np.sqrt(m2.sum() / m1.sum())
    return col


def fit_functional_map(
    desc1,
    desc2,
    evals1,
    evecs1,
    M1,
    evals2,
    evecs2,
    M2,
    k1: int,
    k2: int,
    w_desc: float = 1.0,
    w_lap: float = 0.1,
    w_dcomm: float = 0.0,
    w_orient: float = 0.0,
    orient_ops=None,
    desc_weights=None,
    *,
    orient_weights=None,
    lap_mask: str = "resolvent",
    fix_constant: bool = True,
    solver: str = "auto",
    x0=None,
    dcomm_ops=None,
) -> np.ndarray:
    """Functional map ``C12`` (k2, k1) minimising the energy of the module docstring (paper Eq. 1).

    Parameters
    ----------
    desc1 : (n1, p) array
        Descriptors on the source (e.g. WKS, heat kernel maps), any scale:
        each column is scaled to unit RMS internally.
    desc2 : (n2, p) array
        The same descriptors on the target, column for column.
    evals1, evecs1 : (K1,), (n1, K1) arrays
        Source eigenbasis (M1-orthonormal), K1 >= k1.
    M1 : (n1, n1) sparse diagonal mass matrix, or (n1,) vertex areas
    evals2, evecs2, M2 : the same on the target
    k1, k2 : int
        Basis sizes used.
    w_desc, w_lap, w_dcomm, w_orient : float >= 0
        Relative weights of the four terms (each normalised to ~1 at a random
        map; see the module docstring for the values that work).
    orient_ops : tuple (O1, O2), optional
        Orientation operators of the descriptors on each shape, stacks
        (q, >=k1, >=k1) and (q, >=k2, >=k2), from
        :func:`ilc.spectral.operators.spectral_orientation_operators`; build
        ``O2`` with ``reversing=True`` to ask for an orientation-reversing map.
        Required when ``w_orient > 0``.
    desc_weights : (p,) array, optional
        Weight of each descriptor column in the descriptor and commutativity
        terms (e.g. make landmark heat kernel maps count more). Default 1.
    orient_weights : (q,) array, optional
        Weight of each orientation operator; defaults to ``desc_weights`` when
        ``q == p``, else 1.
    lap_mask : {"resolvent", "squared"}
        See :func:`laplacian_mask`.
    fix_constant : bool
        Pin the first column to what every point map gives (the constant
        function maps to the constant: ``C[:, 0] = +-sqrt(area2/area1) e_0``),
        when both first eigenvectors are constant.
    solver : {"auto", "rowwise", "dense", "lbfgs"}
        ``auto``: row-wise closed form when only the descriptor and Laplacian
        terms are on, the normal equations up to k1*k2 = 3600, else L-BFGS-B.
    x0 : (k2, k1) array, optional
        Start of L-BFGS-B (zeros by default); ignored by the exact solvers.
    dcomm_ops : tuple (G1, G2), optional
        :func:`multiplicative_operators` of the raw ``desc1`` / ``desc2`` columns
        (stacks (p, >=k1, >=k1), (p, >=k2, >=k2)), when the caller reuses them
        across many fits with the same descriptors; computed here otherwise.

    Returns
    -------
    C12 : (k2, k1) float64
    """
    evals1 = np.asarray(evals1, dtype=np.float64).ravel()
    evals2 = np.asarray(evals2, dtype=np.float64).ravel()
    evecs1 = np.asarray(evecs1, dtype=np.float64)
    evecs2 = np.asarray(evecs2, dtype=np.float64)
    P, m1, m2 = _build_problem(desc1, desc2, evals1, evecs1, M1, evals2, evecs2, M2, k1, k2,
                               w_desc, w_lap, w_dcomm, w_orient, orient_ops, desc_weights,
                               orient_weights, lap_mask, dcomm_ops)
    fixed = None
    if fix_constant and basis_area(evecs1) is not None and basis_area(evecs2) is not None:
        fixed = _constant_column(evecs1, m1, evecs2, m2, k2)
    if solver == "auto":
        if not P.ops:
            solver = "rowwise"
        else:
            solver = "dense" if k1 * k2 <= _DENSE_LIMIT else "lbfgs"
    if solver == "rowwise":
        if P.ops:
            raise InvalidArgumentError("solver='rowwise' needs w_dcomm = w_orient = 0")
        return _solve_rowwise(P, fixed)
    if solver == "dense":
        return _solve_dense(P, fixed)
    if solver == "lbfgs":
        return _solve_lbfgs(P, fixed, x0)
    raise InvalidArgumentError(f"solver must be auto, rowwise, dense or lbfgs, got {solver!r}")


def fmap_energy(
    C12,
    desc1,
    desc2,
    evals1,
    evecs1,
    M1,
    evals2,
    evecs2,
    M2,
    w_desc: float = 1.0,
    w_lap: float = 0.1,
    w_dcomm: float = 0.0,
    w_orient: float = 0.0,
    orient_ops=None,
    desc_weights=None,
    *,
    orient_weights=None,
    lap_mask: str = "resolvent",
    terms: bool = False,
):
    """The (normalised) energy :func:`fit_functional_map` minimises, at a given ``C12``.

    Parameters are those of :func:`fit_functional_map`; ``k2, k1 = C12.shape``.

    Returns
    -------
    float, or dict with the weighted value of each term when ``terms=True``
    (keys ``desc``, ``lap``, ``dcomm``, ``orient``, ``total``).
    """
    C = np.asarray(C12, dtype=np.float64)
    k2, k1 = C.shape
    P, _, _ = _build_problem(desc1, desc2, np.asarray(evals1, float).ravel(), np.asarray(evecs1, float), M1,
                             np.asarray(evals2, float).ravel(), np.asarray(evecs2, float), M2, k1, k2,
                             w_desc, w_lap, w_dcomm, w_orient, orient_ops, desc_weights,
                             orient_weights, lap_mask)
    out = {"desc": 0.0, "lap": 0.0, "dcomm": 0.0, "orient": 0.0}
    if P.mu_desc > 0:
        r = C @ P.A - P.B
        out["desc"] = P.mu_desc * float(np.sum(r * r * P.w[None, :]))
    if P.mu_lap > 0:
        out["lap"] = P.mu_lap * float(np.sum(P.mask * C * C))
    names = []
    if w_dcomm > 0:
        names.append("dcomm")
    if w_orient > 0:
        names.append("orient")
    for name, (mu, O1, O2, w) in zip(names, P.ops):
        R = np.matmul(C[None], O1) - np.matmul(O2, C[None])
        out[name] = mu * float(np.einsum("p,pij,pij->", w, R, R))
    out["total"] = sum(out.values())
    return out if terms else out["total"]
