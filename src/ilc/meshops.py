"""Combinatorial mesh operations on plain arrays.

Checks (manifoldness, orientation, components), and the few mesh edits ilc
needs: keeping one connected component, midpoint subdivision (all faces or a
subset, without T-junctions) and quadric decimation for very large meshes.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components


def face_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Triangle areas, shape (m,)."""
    e1 = vertices[faces[:, 1]] - vertices[faces[:, 0]]
    e2 = vertices[faces[:, 2]] - vertices[faces[:, 0]]
    return 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1)


def vertex_dual_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Barycentric dual areas (a third of each incident triangle), shape (n,)."""
    a = face_areas(vertices, faces) / 3.0
    n = len(vertices)
    return sum(np.bincount(faces[:, i], a, minlength=n) for i in range(3))


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Volume enclosed by the faces, positive when they wind counter-clockwise seen from outside.

    Exact for a closed surface; for an open one (holes) it is the volume of the cone
    from the origin, whose sign still tells the winding for a mostly closed surface.
    """
    v0, v1, v2 = (vertices[faces[:, i]] for i in range(3))
    return float(np.einsum("ij,ij->i", v0, np.cross(v1, v2)).sum() / 6.0)


def mean_curvature(vertices: np.ndarray, vertex_normals: np.ndarray, L, mass: np.ndarray,
                   outward: float = 1.0) -> np.ndarray:
    """Signed mean curvature per vertex from the Laplacian of the positions, 1 / length.

    Uses ``Delta x = -2 H n``: ``H = <M^-1 L x, n> / 2`` for the positive semi-definite
    (weak) Laplacian ``L``. Positive where the surface is convex, on a shape whose
    normals point outward (``outward = +1``; pass ``-1`` or the sign of
    :func:`signed_volume` when the faces may wind the other way).

    Parameters
    ----------
    vertices : (n, 3) float
    vertex_normals : (n, 3) float, unit
    L : (n, n) sparse, positive semi-definite cotan Laplacian
    mass : (n,) float, lumped vertex areas
    outward : float, +1 or -1

    Returns
    -------
    (n,) float64 (a unit sphere of radius r: ~1 / r everywhere)
    """
    hn = (L @ vertices) / np.maximum(mass, 1e-300)[:, None]
    return 0.5 * float(np.sign(outward) or 1.0) * np.einsum("ij,ij->i", hn, vertex_normals)


def unique_edges(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Undirected edges and how many faces use each.

    Returns
    -------
    edges : (k, 2) int64, sorted pairs
    counts : (k,) int64
    """
    half = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    lo, hi = half.min(axis=1), half.max(axis=1)
    base = np.int64(hi.max()) + 1 if len(hi) else np.int64(1)
    keys, counts = np.unique(lo * base + hi, return_counts=True)  # 1-D unique: ~5x faster than axis=0
    return np.stack([keys // base, keys % base], axis=1), counts


def non_manifold_edges(faces: np.ndarray) -> np.ndarray:
    """Edges shared by more than two faces, shape (k, 2)."""
    edges, counts = unique_edges(faces)
    return edges[counts > 2]


def non_manifold_vertices(n_vertices: int, faces: np.ndarray) -> np.ndarray:
    """Vertices whose incident faces form more than one fan (bow-ties).

    Corners (face, vertex) around a vertex are joined when their faces share
    an edge through that vertex; a manifold vertex has one group of corners.
    """
    m = len(faces)
    faces = np.asarray(faces, dtype=np.int64)
    # half-edge (i -> i+1) of face f touches corners 3f + i and 3f + (i+1) % 3
    ca = np.arange(3 * m, dtype=np.int64)
    cb = (ca - ca % 3) + (ca % 3 + 1) % 3
    fa = faces.ravel()
    fb = fa[cb]
    lo, hi = np.minimum(fa, fb), np.maximum(fa, fb)
    # for each undirected edge, the corner at its smaller / larger endpoint
    lo_corner = np.where(fa < fb, ca, cb)
    hi_corner = np.where(fa < fb, cb, ca)
    # one int64 key per edge and a 1-D sort: ~4x faster than a lexsort of (lo, hi) pairs
    key = lo * (np.int64(max(n_vertices, int(hi.max()) + 1 if m else 1))) + hi
    order = np.argsort(key, kind="stable")
    key, lo_corner, hi_corner = key[order], lo_corner[order], hi_corner[order]
    idx = np.nonzero(key[1:] == key[:-1])[0]
    rows = np.concatenate([lo_corner[idx], hi_corner[idx]])
    cols = np.concatenate([lo_corner[idx + 1], hi_corner[idx + 1]])
    g = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(3 * m, 3 * m))
    _, labels = connected_components(g, directed=False)
    pairs = np.unique(fa * np.int64(3 * m) + labels)  # distinct (vertex, fan) pairs
    fans = np.bincount(pairs // np.int64(3 * m), minlength=n_vertices)
    return np.nonzero(fans > 1)[0]


def inconsistently_oriented_edges(faces: np.ndarray) -> np.ndarray:
    """Directed edges used twice in the same direction (faces flipped against a neighbour)."""
    half = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    base = np.int64(half.max()) + 1
    keys, counts = np.unique(half[:, 0] * base + half[:, 1], return_counts=True)
    dup = keys[counts > 1]
    return np.stack([dup // base, dup % base], axis=1)


def vertex_adjacency(n_vertices: int, faces: np.ndarray) -> sp.csr_matrix:
    """Symmetric 0/1 vertex adjacency matrix, shape (n, n)."""
    edges, _ = unique_edges(faces)
    data = np.ones(2 * len(edges))
    rows = np.concatenate([edges[:, 0], edges[:, 1]])
    cols = np.concatenate([edges[:, 1], edges[:, 0]])
    return sp.csr_matrix((data, (rows, cols)), shape=(n_vertices, n_vertices))


def face_components(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """Connected-component label of each face (faces sharing a vertex are connected)."""
    adj = vertex_adjacency(n_vertices, faces)
    _, vlabel = connected_components(adj, directed=False)
    return vlabel[faces[:, 0]]


def submesh(vertices: np.ndarray, faces: np.ndarray, face_mask: np.ndarray):
    """Keep the faces in ``face_mask`` and the vertices they use.

    Returns
    -------
    vertices : (n', 3), faces : (m', 3), kept : (n',) int64
        ``kept[i]`` is the index in the input of output vertex ``i``.
    """
    f = faces[face_mask]
    kept = np.unique(f)
    remap = np.full(len(vertices), -1, dtype=np.int64)
    remap[kept] = np.arange(len(kept))
    return vertices[kept], remap[f], kept


def subdivide(vertices: np.ndarray, faces: np.ndarray, face_mask: np.ndarray | None = None):
    """Midpoint subdivision of all faces, or of a subset, keeping the mesh conforming.

    Every edge of a selected face is split at its midpoint. A face with one or
    two split edges (on the border of the selection) is split into two or
    three triangles, so no T-junction is created and the surface is unchanged.

    Parameters
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int64
    face_mask : (m,) bool, optional
        Faces to subdivide (default: all).

    Returns
    -------
    vertices : (n + k, 3) float64
        The input vertices first, in order, then one new vertex per split edge.
    faces : (m', 3) int64
        Same orientation as the input.
    """
    faces = np.asarray(faces, dtype=np.int64)
    m = len(faces)
    if face_mask is None:
        face_mask = np.ones(m, dtype=bool)
    half = np.stack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]], axis=1)  # (m,3,2)
    und = np.sort(half, axis=2).reshape(-1, 2)
    edges, inverse = np.unique(und, axis=0, return_inverse=True)
    inverse = inverse.reshape(m, 3)
    split = np.zeros(len(edges), dtype=bool)
    split[inverse[face_mask].ravel()] = True
    split_ids = np.nonzero(split)[0]
    mid_index = np.full(len(edges), -1, dtype=np.int64)
    mid_index[split_ids] = len(vertices) + np.arange(len(split_ids))
    new_vertices = np.vstack([vertices, vertices[edges[split_ids]].mean(axis=1)])

    mids = mid_index[inverse]  # (m,3): midpoint of edge (i -> i+1) or -1
    out = []
    nsplit = (mids >= 0).sum(axis=1)
    # untouched faces
    out.append(faces[nsplit == 0])
    # fully split faces: 4 children
    f3 = faces[nsplit == 3]
    m3 = mids[nsplit == 3]
    a, b, c = f3.T
    ab, bc, ca = m3.T
    out += [np.stack(t, 1) for t in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))]
    # one or two split edges: rotate so the pattern starts at slot 0
    for k in (1, 2):
        sel = np.nonzero(nsplit == k)[0]
        if len(sel) == 0:
            continue
        f = faces[sel]
        mm = mids[sel]
        has = mm >= 0
        if k == 1:
            shift = np.argmax(has, axis=1)  # the split edge goes first
        else:
            shift = np.argmin(has, axis=1) + 1  # the unsplit edge goes last
        idx = (np.arange(3)[None, :] + shift[:, None]) % 3
        f = np.take_along_axis(f, idx, 1)
        mm = np.take_along_axis(mm, idx, 1)
        a, b, c = f.T
        if k == 1:
            ab = mm[:, 0]
            out += [np.stack(t, 1) for t in ((a, ab, c), (ab, b, c))]
        else:
            ab, bc = mm[:, 0], mm[:, 1]
            out += [np.stack(t, 1) for t in ((a, ab, c), (ab, b, bc), (ab, bc, c))]
    return new_vertices, np.concatenate(out).astype(np.int64)


def decimate(vertices: np.ndarray, faces: np.ndarray, target_vertices: int, aggressiveness: int = 7,
             close_holes: bool = False):
    """Quadric-error decimation to about ``target_vertices`` vertices.

    Uses ``fast_simplification`` (a maintained quadric decimator). The result is
    cleaned of unused vertices, degenerate and duplicate faces, and reduced to
    its largest connected component.

    ``aggressiveness``: the decimator's ``agg``. At its default 7, FAUST_r shapes reduced to
    1500 vertices came out with a few non-manifold edges, whose removal leaves small holes
    (Euler characteristic -2 instead of 2); at 3 they stay closed and manifold, but 34 of the
    76 TOSCA_r shapes still lost one or two faces' worth of surface there.
    ``close_holes``: close the boundary loops left after that cleanup (:func:`close_boundary_loops`;
    for a mesh that was closed before decimation).

    Returns
    -------
    vertices : (n', 3) float64, faces : (m', 3) int64
    """
    import fast_simplification

    n = len(vertices)
    if target_vertices >= n:
        return vertices.copy(), faces.copy()
    reduction = 1.0 - target_vertices / n
    # the decimator's error thresholds are absolute: at unit area it treats every scale alike
    # (TOSCA_r, in cm, was barely reduced at aggressiveness 3 without this)
    scale = float(np.sqrt(face_areas(vertices, faces).sum()))
    v, f = fast_simplification.simplify(
        (vertices / scale).astype(np.float32), faces.astype(np.int32), target_reduction=reduction, agg=aggressiveness
    )
    v = np.asarray(v, dtype=np.float64) * scale
    f = np.asarray(f, dtype=np.int64)
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 2] != f[:, 0])]
    areas = face_areas(v, f)
    f = f[areas > 1e-10 * np.median(areas)]
    _, first = np.unique(np.sort(f, axis=1), axis=0, return_index=True)
    f = f[np.sort(first)]
    f = _drop_non_manifold(v, f)
    v, f, _ = submesh(v, f, largest_component_mask(f, len(v)))
    if close_holes:
        v, f = close_boundary_loops(v, f)
    return v, f


def boundary_edges(faces: np.ndarray) -> np.ndarray:
    """Directed edges (a, b) of the faces whose reverse (b, a) belongs to no face, shape (k, 2)."""
    f = np.asarray(faces, dtype=np.int64)
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    n = int(f.max()) + 1
    return e[~np.isin(e[:, 1] * n + e[:, 0], e[:, 0] * n + e[:, 1])]


def close_boundary_loops(vertices: np.ndarray, faces: np.ndarray):
    """Close every boundary loop by a fan of triangles around a new vertex at its centroid.

    The new faces are oriented like their neighbours (each boundary edge a -> b gets the face
    (b, a, centre)). Where the boundary is not a set of simple loops (a vertex with two
    boundary edges leaving it), the mesh is returned unchanged. A loop that encloses no area (a
    slit, e.g. where a degenerate face was removed; its fan would be degenerate faces) is left
    open: the surface has no gap there.

    Returns
    -------
    vertices : (n + loops closed, 3) float64, faces : (m + their edges, 3) int64
    """
    f = np.asarray(faces, dtype=np.int64)
    edges = boundary_edges(f)
    if len(edges) == 0:
        return vertices, f
    nxt: dict[int, int] = {}
    for a, b in edges.tolist():
        if a in nxt:
            return vertices, f
        nxt[a] = b
    v = [np.asarray(vertices, dtype=np.float64)]
    new_faces = [f]
    n = len(vertices)
    areas = face_areas(v[0], f)
    tiny = 1e-10 * float(np.median(areas)) if len(areas) else 0.0
    seen: set[int] = set()
    for start in list(nxt):
        if start in seen:
            continue
        loop, x = [], start
        while x not in seen:
            seen.add(x)
            loop.append(x)
            x = nxt.get(x)
            if x is None:
                return vertices, f
        if x != start:
            return vertices, f
        ring = np.asarray(loop)
        centre = v[0][ring].mean(axis=0)
        a, b = v[0][np.roll(ring, -1)], v[0][ring]
        if np.any(0.5 * np.linalg.norm(np.cross(b - a, centre - a), axis=1) <= tiny):
            continue  # a slit (or a fan with a degenerate face): left open
        v.append(centre[None])
        new_faces.append(np.stack([np.roll(ring, -1), ring, np.full(len(ring), n)], axis=1))
        n += 1
    return np.concatenate(v), np.concatenate(new_faces)


def _drop_non_manifold(v: np.ndarray, f: np.ndarray, max_rounds: int = 10) -> np.ndarray:
    """Remove the faces at non-manifold edges and vertices (decimation leaves a few)."""
    for _ in range(max_rounds):
        bad_v = set(non_manifold_vertices(len(v), f).tolist())
        for e in non_manifold_edges(f):
            bad_v.update(e.tolist())
        if not bad_v:
            break
        bad = np.isin(f, list(bad_v)).any(axis=1)
        f = f[~bad]
    return f


def largest_component_mask(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    labels = face_components(faces, n_vertices)
    counts = np.bincount(labels)
    return labels == np.argmax(counts)
