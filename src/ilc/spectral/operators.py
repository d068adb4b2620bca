"""Face gradients and the orientation operators of Ren et al. (2018), sparse and vectorised.

Notation: a mesh has ``n`` vertices and ``m`` faces; functions are
piecewise-linear (values at the vertices), their gradients constant per face.

The orientation operator of a function ``f`` acts on functions ``g`` by

    O^f(g) = < n x grad f, grad g >  = det(n, grad f, grad g),

the (signed) rate at which ``g`` changes across the level sets of ``f``. An
orientation-preserving map commutes with it; an orientation-reversing one
(a mirror) flips its sign. In a basis ``Phi`` we use the Galerkin form
``O^f_ij = int phi_i <n x grad f, grad phi_j>`` with each face's value spread
to its three vertices with weight ``area_f / 3`` (lumped quadrature).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..errors import InvalidArgumentError

__all__ = [
    "face_normals",
    "face_gradient_operator",
    "face_gradients",
    "orientation_operator",
    "spectral_orientation_operators",
]


def _mesh(vertices, faces):
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
        raise InvalidArgumentError(f"expected vertices (n, 3) and faces (m, 3), got {v.shape}, {f.shape}")
    return v, f


def face_normals(vertices, faces) -> tuple[np.ndarray, np.ndarray]:
    """Unit face normals (following the face orientation) and face areas.

    Returns
    -------
    normals : (m, 3) float64
    areas : (m,) float64, length^2
    """
    v, f = _mesh(vertices, faces)
    cr = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    dbl = np.linalg.norm(cr, axis=1)
    return cr / np.maximum(dbl, 1e-300)[:, None], 0.5 * dbl


def _hat_gradients(v, f, normals):
    """Gradients of the three hat functions on each face, (3, m, 3), and face areas."""
    e0 = v[f[:, 2]] - v[f[:, 1]]  # edge opposite vertex 0
    e1 = v[f[:, 0]] - v[f[:, 2]]
    e2 = v[f[:, 1]] - v[f[:, 0]]
    dbl = np.linalg.norm(np.cross(e2, -e1), axis=1)  # 2 * area
    inv = 1.0 / np.maximum(dbl, 1e-300)
    # grad b_i = n x e_i / (2 A): unit-length edge rotated a quarter turn in the face plane
    g = np.stack([np.cross(normals, e) * inv[:, None] for e in (e0, e1, e2)])
    return g, 0.5 * dbl


def face_gradient_operator(vertices, faces, normals=None) -> sp.csr_matrix:
    """Sparse gradient ``G`` of piecewise-linear functions, constant per face.

    Parameters
    ----------
    vertices : (n, 3) array
    faces : (m, 3) int array
    normals : (m, 3) array, optional
        Unit face normals; computed from the face orientation when omitted.

    Returns
    -------
    G : (3 m, n) scipy.sparse.csr_matrix, 1 / length
        ``(G @ f).reshape(m, 3)`` is the gradient of ``f`` (n,) on each face,
        a vector in the face plane.
    """
    v, f = _mesh(vertices, faces)
    if normals is None:
        normals, _ = face_normals(v, f)
    g, _ = _hat_gradients(v, f, np.asarray(normals, dtype=np.float64))
    m = len(f)
    rows = (3 * np.arange(m)[:, None, None] + np.arange(3)[None, None, :]).repeat(3, axis=1)  # (m, 3 verts, 3 comps)
    cols = np.broadcast_to(f[:, :, None], (m, 3, 3))
    vals = np.transpose(g, (1, 0, 2))  # (m, 3 verts, 3 comps)
    return sp.csr_matrix((vals.ravel(), (rows.ravel(), cols.ravel())), shape=(3 * m, len(v)))


def face_gradients(vertices, faces, functions, normals=None) -> np.ndarray:
    """Per-face gradients of one or several vertex functions.

    Parameters
    ----------
    functions : (n,) or (n, p) array

    Returns
    -------
    (m, 3) or (m, 3, p) float64, 1 / length times the unit of ``functions``
    """
    v, f = _mesh(vertices, faces)
    G = face_gradient_operator(v, f, normals)
    F = np.asarray(functions, dtype=np.float64)
    out = G @ F
    return out.reshape(len(f), 3) if F.ndim == 1 else out.reshape(len(f), 3, F.shape[1])


def orientation_operator(vertices, faces, function, normals=None, normalize: bool = False) -> sp.csr_matrix:
    """Weak-form orientation operator ``W`` of one function ``f``, (n, n) sparse.

    ``(W g)_v = sum_{faces F at v} area_F / 3 * <n_F x grad f_F, grad g_F>``,
    i.e. the pointwise operator ``g -> <n x grad f, grad g>`` integrated
    against the hat function of ``v``. Divide rows by the vertex areas
    for the pointwise version (``M^-1 W``); ``Phi^T W Phi`` is the operator
    in an M-orthonormal basis.

    Parameters
    ----------
    vertices : (n, 3) array
    faces : (m, 3) int array
    function : (n,) array
    normals : (m, 3) array, optional
    normalize : bool
        Use the unit vector field ``grad f / |grad f|`` instead of ``grad f``.

    Returns
    -------
    W : (n, n) scipy.sparse.csr_matrix
    """
    v, f = _mesh(vertices, faces)
    if normals is None:
        normals, _ = face_normals(v, f)
    normals = np.asarray(normals, dtype=np.float64)
    g, area = _hat_gradients(v, f, normals)
    fun = np.asarray(function, dtype=np.float64).ravel()
    if fun.shape[0] != len(v):
        raise InvalidArgumentError(f"function must have {len(v)} values, got {fun.shape[0]}")
    grad_f = np.einsum("imc,mi->mc", g, fun[f])
    if normalize:
        grad_f /= np.maximum(np.linalg.norm(grad_f, axis=1, keepdims=True), 1e-300)
    rot = np.cross(normals, grad_f)  # (m, 3)
    coef = np.einsum("imc,mc->mi", g, rot) * (area / 3.0)[:, None]  # (m, 3): weight of g at corner i
    rows = np.repeat(f, 3, axis=1)  # row vertex a, repeated for each column corner
    cols = np.tile(f, (1, 3))
    vals = np.tile(coef, (1, 3))
    return sp.csr_matrix((vals.ravel(), (rows.ravel(), cols.ravel())), shape=(len(v), len(v)))


def spectral_orientation_operators(
    vertices,
    faces,
    evecs,
    descriptors,
    normals=None,
    reversing: bool = False,
    normalize: bool = False,
) -> np.ndarray:
    """Orientation operators of several descriptors in a reduced basis.

    ``O^f_ij = int phi_i <n x grad f, grad phi_j>`` for each descriptor column
    ``f``: the ``w_orient`` term of :func:`ilc.spectral.fmap.fit_functional_map`
    is ``sum_f ||C O1^f - O2^f C||^2`` with these stacks for both shapes.

    Parameters
    ----------
    vertices : (n, 3) array
    faces : (m, 3) int array
    evecs : (n, k) array
        The basis (M-orthonormal eigenvectors, all ``k`` columns given are used).
    descriptors : (n, p) array
    normals : (m, 3) array, optional
        Face normals, default the unit normals of the face orientation. Only
        their component along the true face normal matters (a flipped normal
        flips that face's contribution).
    reversing : bool
        Negate the operators: pass ``reversing=True`` for the *target* shape
        to ask for an orientation-reversing map (a mirror image).
    normalize : bool
        Use the unit direction of each descriptor's gradient (slower path).

    Returns
    -------
    ops : (p, k, k) float64, approximately antisymmetric

    Notes
    -----
    On a triangle with corners in orientation order,
    ``<n x grad f, grad g> = sum_cyclic (f_a g_b - f_b g_a) / (2 area)``, so
    with the ``area / 3`` lumping the areas cancel and ``O^f`` is linear in
    the vertex values of ``f``: ``O^f_ij = sum_u f_u T_uij`` with a tensor
    ``T`` built face by face. Cost ``O(n p k^2)`` (one sparse product and one
    GEMM per row ``i``, half of them on a closed surface, where the operator
    is exactly antisymmetric): ~50 ms per shape for p = 70, k = 30, n = 5k,
    single-threaded, against ~150 ms through per-face gradients (pyFM's route).
    """
    v, f = _mesh(vertices, faces)
    phi = np.asarray(evecs, dtype=np.float64)
    D = np.asarray(descriptors, dtype=np.float64)
    if D.ndim == 1:
        D = D[:, None]
    if phi.ndim != 2 or phi.shape[0] != len(v) or D.shape[0] != len(v):
        raise InvalidArgumentError(
            f"evecs and descriptors must have {len(v)} rows, got {phi.shape[0]} and {D.shape[0]}"
        )
    true_n, _ = face_normals(v, f)
    if normals is None:
        normals = true_n
        face_sign = None
    else:
        normals = np.asarray(normals, dtype=np.float64)
        face_sign = np.einsum("mc,mc->m", normals, true_n)
    out = _orientation_ops_normalized(v, f, normals, phi, D) if normalize else _orientation_ops_linear(f, len(v), phi, D, face_sign)
    return -out if reversing else out


def _is_closed(f) -> bool:
    """Whether every edge is shared by exactly two faces (no boundary)."""
    e = np.sort(f[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    _, counts = np.unique(e[:, 0] * (int(f.max()) + 1) + e[:, 1], return_counts=True)
    return bool(np.all(counts == 2))


def _orientation_ops_linear(f, n, phi, D, face_sign):
    m, k, p = len(f), phi.shape[1], D.shape[1]
    P = phi[f]  # (m, 3, k) basis values at the corners
    S = P.sum(axis=1) / 6.0  # row side: area/3 lumping times 1/(2 area), summed over the corners
    if face_sign is not None:
        S *= face_sign[:, None]
    # corner a of a face contributes f_a * (phi_next(a) - phi_prev(a))
    E = np.concatenate([P[:, 1] - P[:, 2], P[:, 2] - P[:, 0], P[:, 0] - P[:, 1]])  # (3m, k)
    corner_vertex = f.T.ravel()  # corner (a, face) -> vertex, a-major like E
    B = sp.csr_matrix((np.ones(3 * m), (corner_vertex, np.arange(3 * m))), shape=(n, 3 * m))
    S3 = np.ascontiguousarray(np.tile(S, (3, 1)).T)  # (k, 3m)
    cols, indptr = B.indices, B.indptr
    DT = np.ascontiguousarray(D.T)
    out = np.zeros((p, k, k))
    # The lumped form is the exact P1 Galerkin integral (grad phi_j is constant on a face),
    # and n x grad f is weakly divergence-free, so on a closed surface the operator is exactly
    # antisymmetric: compute the upper triangle only (half the work).
    closed = face_sign is None and _is_closed(f)
    for i in range(k):
        j0 = i + 1 if closed else 0
        if j0 >= k:
            continue
        Bi = sp.csr_matrix((S3[i][cols], cols, indptr), shape=B.shape)
        out[:, i, j0:] = DT @ (Bi @ E)[:, j0:]  # T_i (n, k) contracted with the descriptors
    if closed:
        out -= out.transpose(0, 2, 1)
    return out


def _orientation_ops_normalized(v, f, normals, phi, D, block: int = 16):
    """Per-face route, for unit gradient fields (not linear in f)."""
    m, k, p = len(f), phi.shape[1], D.shape[1]
    g, area = _hat_gradients(v, f, normals)
    grad_phi = np.einsum("imc,mik->mck", g, phi[f])  # (m, 3, k)
    grad_d = np.einsum("imc,mip->mcp", g, D[f])  # (m, 3, p)
    grad_d /= np.maximum(np.linalg.norm(grad_d, axis=1, keepdims=True), 1e-300)
    rot = np.cross(normals[:, :, None], grad_d, axisa=1, axisb=1, axisc=1)  # (m, 3, p)
    q = phi[f].sum(axis=1) * (area / 3.0)[:, None]  # (m, k)
    out = np.empty((p, k, k))
    for s in range(0, p, block):
        e = min(p, s + block)
        h = np.einsum("mcj,mcl->mjl", rot[:, :, s:e], grad_phi, optimize=True)  # <rot_j, grad phi_l>
        out[s:e] = (q.T @ h.reshape(m, -1)).reshape(k, e - s, k).transpose(1, 0, 2)
    return out
