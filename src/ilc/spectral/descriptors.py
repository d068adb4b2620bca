"""Spectral point descriptors: HKS, WKS and heat kernel maps.

All functions take a Laplace-Beltrami eigenbasis ``(evals, evecs)`` of the
generalised problem ``L phi = lambda M phi`` with ``evecs`` M-orthonormal (as
returned by :func:`ilc.spectral.basis.laplacian_eigenbasis` or
``Shape.eigenbasis``). Eigenvalues are in units of 1 / length^2, heat
diffusion times in length^2.

Scale: eigenvalues scale like 1 / area, so a time given in absolute units
means different things on shapes of different size. :func:`default_hks_times`
and :func:`relative_times` express times relative to the spectrum (multiples
of ``1 / lambda_1``), which makes a descriptor computed with the same
*relative* times comparable across shapes of different area, up to a global
``1 / area`` factor that :func:`normalize_descriptors` (or the internal
normalisation of :func:`ilc.spectral.fmap.fit_functional_map`) removes.
"""

from __future__ import annotations

import numpy as np

from ..errors import InvalidArgumentError

__all__ = [
    "default_hks_times",
    "relative_times",
    "hks",
    "wks",
    "wks_energies",
    "heat_kernel_maps",
    "smoothed_curvature",
    "normalize_descriptors",
]

_LOG10_4 = 4.0 * np.log(10.0)


def _nonconstant(evals, evecs):
    """Drop the (numerically) zero eigenpairs; return float arrays."""
    evals = np.asarray(evals, dtype=np.float64).ravel()
    evecs = np.asarray(evecs, dtype=np.float64)
    if evecs.ndim != 2 or evecs.shape[1] != len(evals):
        raise InvalidArgumentError(
            f"evecs must have shape (n, {len(evals)}) to match evals, got {evecs.shape}"
        )
    keep = np.abs(evals) > 1e-8 * np.abs(evals).max()
    if not keep.any():
        raise InvalidArgumentError("the spectrum has no non-zero eigenvalue")
    return np.abs(evals[keep]), evecs[:, keep]


def _first_positive(evals) -> tuple[float, float]:
    ev = np.abs(np.asarray(evals, dtype=np.float64).ravel())
    pos = ev[ev > 1e-8 * ev.max()] if ev.size and ev.max() > 0 else ev[:0]
    if pos.size == 0:
        raise InvalidArgumentError("the spectrum has no non-zero eigenvalue")
    return float(pos.min()), float(pos.max())


def default_hks_times(evals, n: int = 100) -> np.ndarray:
    """Log-spaced HKS times between ``4 ln 10 / lambda_max`` and ``4 ln 10 / lambda_1``.

    The usual choice of Sun, Ovsjanikov & Guibas (2009): at the smallest time
    the highest frequency used has decayed by 1e-4, at the largest the first
    non-constant mode has.

    Parameters
    ----------
    evals : (k,) array
        Eigenvalues (the zero one is ignored), 1 / length^2.
    n : int
        Number of times.

    Returns
    -------
    times : (n,) float64, ascending, length^2
    """
    if n < 1:
        raise InvalidArgumentError(f"n must be >= 1, got {n}")
    lam1, lam_max = _first_positive(evals)
    return np.geomspace(_LOG10_4 / lam_max, _LOG10_4 / lam1, n)


def relative_times(evals, factors) -> np.ndarray:
    """Times given as multiples of ``1 / lambda_1`` (the first non-zero eigenvalue).

    ``lambda_1`` scales like 1 / area, so the same ``factors`` give the same
    diffusion relative to the shape on shapes of any size.

    Parameters
    ----------
    evals : (k,) array
    factors : (t,) array_like of float
        Dimensionless multiples (e.g. ``np.geomspace(0.01, 1, 8)``).

    Returns
    -------
    times : (t,) float64, length^2
    """
    lam1, _ = _first_positive(evals)
    factors = np.atleast_1d(np.asarray(factors, dtype=np.float64))
    if np.any(factors <= 0):
        raise InvalidArgumentError("time factors must be positive")
    return factors / lam1


def _check_times(times) -> np.ndarray:
    t = np.atleast_1d(np.asarray(times, dtype=np.float64)).ravel()
    if t.size == 0 or np.any(~np.isfinite(t)) or np.any(t <= 0):
        raise InvalidArgumentError("times must be a non-empty array of positive numbers")
    return t


def hks(evals, evecs, times, scaled: bool = True) -> np.ndarray:
    """Heat kernel signature ``k_t(x, x) = sum_i exp(-lambda_i t) phi_i(x)^2``.

    Parameters
    ----------
    evals : (k,) array
        Eigenvalues, 1 / length^2.
    evecs : (n, k) array
        M-orthonormal eigenvectors.
    times : (t,) array
        Diffusion times, length^2 (see :func:`default_hks_times`).
    scaled : bool
        Divide each column by the heat trace ``sum_i exp(-lambda_i t)``
        (over the non-constant modes used), which puts the columns for
        different times on a common scale. Either way a copy of the shape
        scaled by ``s``, with times scaled by ``s^2`` (as
        :func:`default_hks_times` does), gets the descriptor divided by ``s^2``.

    Returns
    -------
    (n, t) float64

    Notes
    -----
    The constant mode is left out (it adds ``t``-only offsets ``1/area``).
    """
    lam, phi = _nonconstant(evals, evecs)
    t = _check_times(times)
    coefs = np.exp(-np.outer(lam, t))  # (k, t)
    out = np.square(phi) @ coefs  # (n, t)
    if scaled:
        out /= coefs.sum(axis=0)[None, :]
    return out


def wks_energies(evals, n_energies: int = 100, sigma_factor: float = 7.0) -> tuple[np.ndarray, float]:
    """Log-energies and bandwidth of the standard WKS filter bank (Aubry et al. 2011).

    ``e`` runs over ``[log lambda_1 + 2 sigma, log lambda_max - 2 sigma]``
    with ``sigma = sigma_factor * (log lambda_max - log lambda_1) / n_energies``.

    Returns
    -------
    energies : (n_energies,) float64, log(1 / length^2)
    sigma : float
    """
    if n_energies < 1:
        raise InvalidArgumentError(f"n_energies must be >= 1, got {n_energies}")
    if sigma_factor <= 0:
        raise InvalidArgumentError(f"sigma_factor must be positive, got {sigma_factor}")
    lam1, lam_max = _first_positive(evals)
    e_min, e_max = np.log(lam1), np.log(lam_max)
    sigma = sigma_factor * (e_max - e_min) / n_energies
    if sigma == 0:
        sigma = 1.0
    return np.linspace(e_min + 2 * sigma, e_max - 2 * sigma, n_energies), float(sigma)


def wks(evals, evecs, n_energies: int = 100, sigma_factor: float = 7.0) -> np.ndarray:
    """Wave kernel signature (Aubry, Schlickewei & Cremers 2011).

    ``WKS_e(x) = sum_i phi_i(x)^2 g_e(lambda_i) / sum_i g_e(lambda_i)`` with
    log-normal filters ``g_e(lambda) = exp(-(e - log lambda)^2 / (2 sigma^2))``
    on the energies of :func:`wks_energies`. A copy of the shape scaled by
    ``s`` gets the descriptor divided by ``s^2`` (``log lambda`` and the
    energies shift alike).

    Parameters
    ----------
    evals : (k,) array
    evecs : (n, k) array, M-orthonormal
    n_energies : int
    sigma_factor : float
        Filter width in units of the energy spacing ``(e_max - e_min) / n_energies``.

    Returns
    -------
    (n, n_energies) float64
    """
    lam, phi = _nonconstant(evals, evecs)
    energies, sigma = wks_energies(lam, n_energies, sigma_factor)
    coefs = np.exp(-np.square(energies[None, :] - np.log(lam)[:, None]) / (2 * sigma**2))  # (k, E)
    out = np.square(phi) @ coefs
    out /= np.maximum(coefs.sum(axis=0), 1e-300)[None, :]
    return out


def heat_kernel_maps(evals, evecs, sources, times, scaled: bool = True) -> np.ndarray:
    """Heat kernel maps ``k_t(p, x) = sum_i exp(-lambda_i t) phi_i(p) phi_i(x)`` (paper Eq. 6).

    Parameters
    ----------
    evals : (k,) array
    evecs : (n, k) array, M-orthonormal
    sources : (s,) array_like of int
        Source vertices ``p`` (landmarks).
    times : (t,) array
        Diffusion times, length^2 (e.g. :func:`relative_times`).
    scaled : bool
        Divide by the heat trace ``sum_i exp(-lambda_i t)`` as :func:`hks` does
        (the constant mode is kept here: the map is the full truncated kernel).

    Returns
    -------
    (n, s * t) float64
        Column ``j * t + l`` is ``k_{times[l]}(sources[j], .)``.
    """
    evals = np.abs(np.asarray(evals, dtype=np.float64).ravel())
    evecs = np.asarray(evecs, dtype=np.float64)
    if evecs.ndim != 2 or evecs.shape[1] != len(evals):
        raise InvalidArgumentError(f"evecs must have shape (n, {len(evals)}), got {evecs.shape}")
    src = np.atleast_1d(np.asarray(sources)).ravel()
    if src.size == 0:
        raise InvalidArgumentError("sources is empty")
    if not np.issubdtype(src.dtype, np.integer) or src.min() < 0 or src.max() >= evecs.shape[0]:
        raise InvalidArgumentError(f"sources must be vertex indices in 0..{evecs.shape[0] - 1}")
    t = _check_times(times)
    coefs = np.exp(-np.outer(t, evals))  # (t, k)
    if scaled:
        coefs /= coefs.sum(axis=1, keepdims=True)
    # weights[j, l, i] = phi_i(p_j) exp(-lambda_i t_l)
    weights = evecs[src][:, None, :] * coefs[None, :, :]  # (s, t, k)
    return evecs @ weights.reshape(-1, len(evals)).T  # (n, s*t)


def smoothed_curvature(curvature, evals, evecs, mass, times, clip_percentile: float = 99.0) -> np.ndarray:
    """A per-vertex function (mean curvature) diffused by the heat kernel at several times.

    ``f_t = Phi exp(-Lambda t) Phi^T M f``: the curvature seen at the scale of each
    time (a nose, toes, a chin at small times; a belly against a back at larger ones).
    Values beyond ``clip_percentile`` of ``|f|`` are clipped first, so a few noisy
    vertices do not dominate.

    Parameters
    ----------
    curvature : (n,) float
        e.g. :func:`ilc.meshops.mean_curvature`.
    evals : (k,) array
    evecs : (n, k) array, M-orthonormal
    mass : (n,) float, lumped vertex areas
    times : (t,) array, length^2 (e.g. :func:`relative_times`)
    clip_percentile : float

    Returns
    -------
    (n, t) float64
    """
    f = np.asarray(curvature, dtype=np.float64).ravel()
    evecs = np.asarray(evecs, dtype=np.float64)
    if f.shape[0] != evecs.shape[0] or not np.all(np.isfinite(f)):
        raise InvalidArgumentError(f"curvature must be {evecs.shape[0]} finite values")
    bound = np.percentile(np.abs(f), clip_percentile)
    f = np.clip(f, -bound, bound)
    coefs = evecs.T @ (np.asarray(mass, dtype=np.float64).ravel() * f)  # (k,)
    decay = np.exp(-np.outer(np.abs(np.asarray(evals, dtype=np.float64).ravel()), _check_times(times)))
    return evecs @ (coefs[:, None] * decay)


def normalize_descriptors(desc, M) -> np.ndarray:
    """Scale each descriptor column to unit M-norm ``sqrt(f^T M f) = 1``.

    Parameters
    ----------
    desc : (n, p) or (n,) array
    M : (n, n) sparse or (n,) array
        Mass matrix or its diagonal (vertex areas).

    Returns
    -------
    (n, p) float64
        Columns of zero norm are left at zero.
    """
    d = np.asarray(desc, dtype=np.float64)
    if d.ndim == 1:
        d = d[:, None]
    Md = M @ d if not isinstance(M, np.ndarray) or M.ndim == 2 else np.asarray(M)[:, None] * d
    norms = np.sqrt(np.maximum(np.einsum("np,np->p", d, Md), 0.0))
    return d / np.where(norms > 0, norms, 1.0)[None, :]
