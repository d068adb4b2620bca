"""PNG pictures of landmarks and maps (polyscope offscreen, software fallback).

Two renderers draw the same scene with the same camera:

- **polyscope** (``pip install polyscope``), headless through EGL (Debian:
  ``libegl1 libgl1-mesa-dri``): real OpenGL, smooth shading, SSAA.
- **matplotlib** fallback: a small numpy z-buffer rasteriser (per-pixel
  barycentric interpolation of colours and normals, Lambert + Blinn-Phong
  shading, 2x supersampling), composed with matplotlib.

``backend="auto"`` (the default) tries polyscope and falls back to the
software renderer when polyscope, EGL or the GPU driver is unavailable,
printing one warning line on stderr (once per process); it never fails for
that reason. ``ILC_RENDER_BACKEND=matplotlib`` (or ``backend="matplotlib"``)
forces the fallback, ``ILC_RENDER_BACKEND=polyscope`` the OpenGL path. The
first polyscope use in a process is probed in a subprocess, so a driver that
crashes cannot take the caller down with it.

Labels, legends and titles are drawn by matplotlib over the rendered panels
(the same for both backends); a landmark's number is only drawn where the
landmark is visible in that view.

Colour conventions (shared with :mod:`ilc.viewer`)
--------------------------------------------------
- Landmark ``k`` (0-based rank) is drawn in :func:`landmark_colors` ``[k]``
  and labelled ``k+1``; Karcher means are near-black spheres labelled
  ``K1, K2, ...``.
- Maps (:func:`map_colors`): ``point_map[i]`` is the target vertex of source
  vertex ``i``. By default the target carries a reference colouring (its
  bounding-box-normalised xyz as RGB, or a checkerboard) and the source shows
  it *pulled back* through the map: source vertex ``i`` gets the colour of
  target vertex ``point_map[i]``. This is the composition ``f o T``, defined
  for every source vertex with no averaging, no holes and no tie-breaking,
  so what the source shows is exactly the map: a correct map gives the same
  colours in the same places on both shapes, a left-right mirrored map swaps
  the red (x) channel between the two sides, a discontinuous map shows
  speckles or seams. ``transfer="push"`` does the opposite (source
  reference colours pushed to the target: each target vertex gets the mean
  colour of the source vertices mapped to it, and vertices nothing maps to
  take the colour of the nearest vertex something maps to along the mesh
  edges); it shows what the image of the map covers but hides many-to-one
  collapse, so it is not the default.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import IlcError, InvalidArgumentError, ShapeFileError

BACKEND_ENV = "ILC_RENDER_BACKEND"
BACKENDS = ("auto", "polyscope", "matplotlib")
MODES = ("xyz", "checker")
TRANSFERS = ("pull", "push")
VIEW_NAMES = ("front", "back", "left", "right", "top", "bottom")

SURFACE_COLOR = np.array([0.80, 0.78, 0.75])
KARCHER_COLOR = np.array([0.12, 0.12, 0.14])
BACKGROUND = np.array([1.0, 1.0, 1.0])

# Sasha Trubetskoy's distinct colours (no greys), ordered so the first few differ most.
_PALETTE = np.array(
    [
        (230, 25, 75), (0, 130, 200), (60, 180, 75), (245, 130, 48), (145, 30, 180),
        (70, 240, 240), (240, 50, 230), (210, 245, 60), (0, 128, 128), (170, 110, 40),
        (128, 0, 0), (0, 0, 128), (128, 128, 0), (250, 190, 212), (255, 225, 25),
        (170, 255, 195), (220, 190, 255), (255, 215, 180),
    ],
    dtype=np.float64,
) / 255.0

_FOV_DEG = 24.0
_warned = False
_polyscope_state: dict = {}


# ----------------------------------------------------------------- colours
def landmark_colors(n: int) -> np.ndarray:
    """(n, 3) RGB in [0, 1]: the colour of landmark rank 0, 1, ... (cycles, then golden-angle hues)."""
    n = int(n)
    out = np.empty((max(n, 0), 3))
    for k in range(n):
        if k < len(_PALETTE):
            out[k] = _PALETTE[k]
        else:
            import colorsys

            h = (k * 0.618033988749895) % 1.0
            out[k] = colorsys.hsv_to_rgb(h, 0.85, 0.9)
    return out


def shape_axes(vertices: np.ndarray, axes=None, up=None) -> tuple[int, int, int]:
    """(side, up, depth) coordinate axes of a mesh, the convention of every picture.

    Up is y unless y is the thinnest extent (then z: z-up data); depth is the
    thinner of the other two (a person's front-back), side the remaining one
    (left-right). ``up`` (0, 1, 2 or "x", "y", "z") fixes the up axis and
    leaves the other two to the rule. ``axes``, a permutation of (0, 1, 2),
    is checked and returned instead when given. Pictures of a map use the source's axes for
    both shapes, so that both are seen and coloured alike.
    """
    if axes is not None:
        try:
            ax = tuple(int(a) for a in axes)
        except (TypeError, ValueError):
            raise InvalidArgumentError(f"axes must be (side, up, depth), a permutation of 0, 1, 2, got {axes!r}") from None
        if sorted(ax) != [0, 1, 2]:
            raise InvalidArgumentError(f"axes must be (side, up, depth), a permutation of 0, 1, 2, got {axes!r}")
        return ax
    v = np.asarray(vertices, dtype=np.float64)
    ext = v.max(0) - v.min(0)
    if up is None:
        up = 1 if ext[1] > ext.min() or np.allclose(ext, ext[1]) else 2
    else:
        names = {"x": 0, "y": 1, "z": 2}
        up = names.get(str(up).lower(), up)
        if up not in (0, 1, 2):
            raise InvalidArgumentError(f"up must be x, y or z, got {up!r}")
    rest = [a for a in range(3) if a != up]
    depth = rest[int(np.argmin(ext[rest]))]
    side = [a for a in rest if a != depth][0]
    return side, up, depth


def xyz_colors(vertices: np.ndarray, axes=None) -> np.ndarray:
    """(n, 3) RGB in [0, 1]: a smooth colouring by position that makes flips obvious.

    Green follows height (up axis) and blue depth (front-back), each
    normalised to the bounding box; red follows the side (left-right)
    coordinate through a steep sigmoid around the median, so the two sides
    of a body (both legs, both arms) differ strongly in red even close to the
    mid-plane. Axes: :func:`shape_axes`.
    """
    v = np.asarray(vertices, dtype=np.float64)
    side, up, depth = shape_axes(v, axes)
    lo, hi = v.min(0), v.max(0)
    ext = np.maximum(hi - lo, 1e-12)
    t = (v - lo) / ext
    s = (v[:, side] - np.median(v[:, side])) / ext[side]
    red = 0.5 + 0.5 * np.tanh(s / 0.07)
    rgb = np.stack([red, t[:, up], t[:, depth]], 1)
    return 0.08 + 0.9 * rgb


CHECKER_CELLS = 14.0
CHECKER_DARK = 0.38


def checker_uv(vertices: np.ndarray, cells: float = CHECKER_CELLS, axes=None) -> np.ndarray:
    """(n, 2) checkerboard coordinates in cell units: (side, up) of :func:`shape_axes`.

    A checkerboard projected along the depth axis: in the front view it is a
    regular grid of squares, ``cells`` of them along the height. The side
    coordinate starts at the median, so the mid-plane is a cell boundary and
    a left-right mirror swaps light and dark cells.
    """
    v = np.asarray(vertices, dtype=np.float64)
    side, up, _ = shape_axes(v, axes)
    ext = float(v[:, up].max() - v[:, up].min())
    size = max(ext / float(cells), 1e-12)
    return np.stack([(v[:, side] - np.median(v[:, side])) / size, (v[:, up] - v[:, up].min()) / size], 1)


def checker_parity(uv: np.ndarray) -> np.ndarray:
    """True on light cells: ``floor(u) + floor(v)`` odd (polyscope's convention)."""
    uv = np.asarray(uv)
    return (np.floor(uv[..., 0]).astype(np.int64) + np.floor(uv[..., 1]).astype(np.int64)) % 2 == 1


def checker_colors(vertices: np.ndarray, cells: float = CHECKER_CELLS, axes=None) -> np.ndarray:
    """(n, 3) RGB per vertex: :func:`xyz_colors`, darkened on the dark cells of :func:`checker_uv`.

    The light/dark alternation shows stretch, shear and tears of a map, the
    hue underneath shows left/right and front/back flips. (Pictures evaluate
    the checkerboard per pixel; this per-vertex version is for other uses.)
    """
    base = xyz_colors(vertices, axes)
    light = checker_parity(checker_uv(vertices, cells, axes))
    return np.where(light[:, None], base, CHECKER_DARK * base)


def check_point_map(point_map, n_source: int, n_target: int) -> np.ndarray:
    """Validate a dense map: int array of length n_source with values in [0, n_target)."""
    pm = np.asarray(point_map)
    if pm.ndim != 1:
        raise InvalidArgumentError(f"point_map must be one-dimensional, got shape {pm.shape}")
    if len(pm) != n_source:
        raise InvalidArgumentError(
            f"point_map has {len(pm)} entries but the source has {n_source} vertices (one target index per source vertex)"
        )
    if pm.size and not np.issubdtype(pm.dtype, np.integer):
        if not np.all(np.isfinite(pm)) or np.any(pm != np.round(pm)):
            raise InvalidArgumentError("point_map holds non-integer values")
    pm = pm.astype(np.int64)
    bad = (pm < 0) | (pm >= n_target)
    if bad.any():
        i = int(np.argmax(bad))
        raise InvalidArgumentError(
            f"point_map[{i}] = {int(pm[i])} is out of range: the target has {n_target} vertices (0..{n_target - 1})"
        )
    return pm


def check_indices(indices, n: int, what: str = "landmark") -> np.ndarray:
    idx = np.asarray(indices)
    if idx.size == 0:
        return np.zeros(0, dtype=np.int64)
    idx = idx.reshape(-1)
    if not np.issubdtype(idx.dtype, np.integer):
        if not np.all(np.isfinite(idx)) or np.any(idx != np.round(idx)):
            raise InvalidArgumentError(f"{what} indices must be integers")
    idx = idx.astype(np.int64)
    bad = (idx < 0) | (idx >= n)
    if bad.any():
        i = int(np.argmax(bad))
        raise InvalidArgumentError(f"{what} index {int(idx[i])} is out of range: the mesh has {n} vertices (0..{n - 1})")
    return idx


def check_pairs(landmark_pairs, n_source: int, n_target: int) -> np.ndarray:
    if landmark_pairs is None:
        return np.zeros((0, 2), dtype=np.int64)
    lp = np.asarray(landmark_pairs)
    if lp.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    if lp.ndim != 2 or lp.shape[1] != 2:
        raise InvalidArgumentError(f"landmark_pairs must have shape (p, 2) (source vertex, target vertex), got {lp.shape}")
    s = check_indices(lp[:, 0], n_source, "source landmark")
    t = check_indices(lp[:, 1], n_target, "target landmark")
    return np.c_[s, t]


def _push(source_values: np.ndarray, pm: np.ndarray, target) -> np.ndarray:
    """Mean of the source values mapped to each target vertex; unhit vertices copy the nearest hit one."""
    nt = target.n_vertices
    counts = np.bincount(pm, minlength=nt).astype(np.float64)
    out = np.stack([np.bincount(pm, source_values[:, c], minlength=nt) for c in range(source_values.shape[1])], 1)
    hit = counts > 0
    out[hit] /= counts[hit, None]
    if not hit.all():
        from scipy.sparse.csgraph import dijkstra

        _, _, src = dijkstra(target.edge_graph, directed=False, indices=np.flatnonzero(hit), min_only=True,
                             return_predecessors=True)
        ok = (src >= 0) & ~hit
        out[ok] = out[src[ok]]
        out[~hit & (src < 0)] = source_values.mean(0)
    return out


def map_fields(source, target, point_map, mode: str = "xyz", transfer: str = "pull", axes=None):
    """Per-vertex colours and, in checker mode, checkerboard coordinates for a map.

    Returns
    -------
    source_colors, target_colors : (n, 3) float in [0, 1]
        The hue (:func:`xyz_colors` of the reference shape, transferred).
    source_uv, target_uv : (n, 2) float or None
        :func:`checker_uv` of the reference shape, transferred (None in xyz mode).
        Interpolating uv across triangles and taking the checker per pixel
        gives crisp cells.

    ``axes`` (side, up, depth) default to the source's (:func:`shape_axes`)
    and serve both shapes.
    """
    if mode not in MODES:
        raise InvalidArgumentError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    if transfer not in TRANSFERS:
        raise InvalidArgumentError(f"transfer must be one of {', '.join(TRANSFERS)}, got {transfer!r}")
    pm = check_point_map(point_map, source.n_vertices, target.n_vertices)
    axes = shape_axes(source.vertices, axes)
    if transfer == "pull":
        tc = xyz_colors(target.vertices, axes)
        tuv = checker_uv(target.vertices, axes=axes) if mode == "checker" else None
        return tc[pm], tc, (tuv[pm] if tuv is not None else None), tuv
    sc = xyz_colors(source.vertices, axes)
    suv = checker_uv(source.vertices, axes=axes) if mode == "checker" else None
    return sc, _push(sc, pm, target), suv, (_push(suv, pm, target) if suv is not None else None)


def map_colors(source, target, point_map, mode: str = "xyz", transfer: str = "pull",
               axes=None) -> tuple[np.ndarray, np.ndarray]:
    """Per-vertex colours that make a map visible: ``(source_colors, target_colors)``, each (n, 3) in [0, 1].

    ``transfer="pull"`` (default): the target gets the reference colouring
    (``mode``: ``"xyz"`` = :func:`xyz_colors`, or ``"checker"`` =
    :func:`checker_colors`) and source vertex ``i`` gets the colour of target
    vertex ``point_map[i]``. ``"push"``: the source gets the reference
    colouring; target vertex ``t`` gets the mean colour of the source vertices
    mapped to it, and a target vertex nothing maps to takes the colour of the
    nearest (along the edges) vertex something maps to. ``axes``: see :func:`map_fields`.
    """
    sc, tc, suv, tuv = map_fields(source, target, point_map, mode, transfer, axes)
    if mode == "checker":
        sc = np.where(checker_parity(suv)[:, None], sc, CHECKER_DARK * sc)
        tc = np.where(checker_parity(tuv)[:, None], tc, CHECKER_DARK * tc)
    return sc, tc


# ------------------------------------------------------------------ camera
@dataclass
class Camera:
    """A pinhole camera: ``eye``, orthonormal ``right``/``up``/``forward`` axes, vertical field of view."""

    eye: np.ndarray
    right: np.ndarray
    up: np.ndarray
    forward: np.ndarray
    width: int
    height: int
    fov_deg: float = _FOV_DEG

    @property
    def tan_y(self) -> float:
        return float(np.tan(np.radians(self.fov_deg) / 2))

    @property
    def tan_x(self) -> float:
        return self.tan_y * self.width / self.height

    def project(self, points: np.ndarray, scale: float = 1.0):
        """Pixel coordinates (x right, y down, pixel centres at +0.5) and depth along ``forward``."""
        d = np.asarray(points, dtype=np.float64).reshape(-1, 3) - self.eye
        z = d @ self.forward
        zs = np.where(np.abs(z) < 1e-12, 1e-12, z)
        x = (d @ self.right) / (zs * self.tan_x)
        y = (d @ self.up) / (zs * self.tan_y)
        return (x * 0.5 + 0.5) * self.width * scale, (0.5 - y * 0.5) * self.height * scale, z


def view_axes(vertices: np.ndarray, view="front", axes=None) -> tuple[np.ndarray, np.ndarray]:
    """(look direction, up direction) for a named view of a mesh, axis-aligned.

    Axes from :func:`shape_axes` (or ``axes``). "front" looks along the depth
    axis from its + side (FAUST, SCAPE: from +z at the person's front),
    "back" from the other side, "left"/"right" from the left/right of the
    front picture, "top"/"bottom" along the up axis. ``view`` may also be a
    pair of 3-vectors ``(look_dir, up_dir)``.
    """
    if not isinstance(view, str):
        try:
            look, up = (np.asarray(a, dtype=np.float64).reshape(3) for a in view)
        except (TypeError, ValueError):
            raise InvalidArgumentError(f"a view is a name or (look_dir, up_dir), got {view!r}") from None
        look = look / max(np.linalg.norm(look), 1e-300)
        up = up - (up @ look) * look
        if not (np.isfinite(look).all() and np.linalg.norm(up) > 1e-9):
            raise InvalidArgumentError(f"look_dir and up_dir must be non-zero and not parallel, got {view!r}")
        return look, up / np.linalg.norm(up)
    if view not in VIEW_NAMES:
        raise InvalidArgumentError(f"view must be one of {', '.join(VIEW_NAMES)} or (look_dir, up_dir), got {view!r}")
    _, up_axis, depth_axis = shape_axes(vertices, axes)
    E = np.eye(3)
    up, depth = E[up_axis], E[depth_axis]
    if view == "front":
        return -depth, up
    if view == "back":
        return depth, up
    right_of_front = np.cross(-depth, up)  # the picture's right in the front view
    if view == "left":  # from the front picture's left side, looking right
        return right_of_front, up
    if view == "right":
        return -right_of_front, up
    if view == "top":
        return -up, depth
    return up, depth  # bottom


def fit_camera(vertices: np.ndarray, look: np.ndarray, up: np.ndarray, width: int, height: int,
               margin: float = 0.05, fov_deg: float = _FOV_DEG) -> Camera:
    """A camera looking along ``look`` that frames all ``vertices`` with a margin (fraction of the panel)."""
    v = np.asarray(vertices, dtype=np.float64)
    f = look / np.linalg.norm(look)
    u = up - (up @ f) * f
    u /= np.linalg.norm(u)
    r = np.cross(f, u)
    X, Y, Z = v @ r, v @ u, v @ f
    cx, cy = (X.max() + X.min()) / 2, (Y.max() + Y.min()) / 2
    ty = np.tan(np.radians(fov_deg) / 2) * (1 - 2 * margin)
    tx = ty * width / height
    # eye = cx r + cy u + e f with e such that every point fits: e <= Z - |X - cx| / tx, likewise for y
    e = min(np.min(Z - np.abs(X - cx) / tx), np.min(Z - np.abs(Y - cy) / ty))
    eye = cx * r + cy * u + e * f
    return Camera(eye=eye, right=r, up=u, forward=f, width=int(width), height=int(height), fov_deg=fov_deg)


# --------------------------------------------------------------- the scene
@dataclass
class _Mesh:
    vertices: np.ndarray
    faces: np.ndarray
    colors: np.ndarray  # (n, 3) per vertex
    normals: np.ndarray
    uv: np.ndarray | None = None  # (n, 2) checkerboard coordinates, or None


@dataclass
class _Points:
    positions: np.ndarray  # (k, 3)
    colors: np.ndarray  # (k, 3)
    labels: list[str]
    radius: float
    kind: str = "landmark"  # or "mean"


@dataclass
class _Panel:
    mesh: _Mesh
    points: list[_Points]
    camera: Camera
    caption: str = ""


def _shape_mesh(shape, colors=None, uv=None) -> _Mesh:
    c = np.broadcast_to(SURFACE_COLOR, (shape.n_vertices, 3)) if colors is None else np.asarray(colors, dtype=np.float64)
    return _Mesh(np.asarray(shape.vertices, dtype=np.float64), np.asarray(shape.faces, dtype=np.int64),
                 np.clip(c, 0, 1), np.asarray(shape.vertex_normals, dtype=np.float64),
                 None if uv is None else np.asarray(uv, dtype=np.float64))


def marker_radius(vertices: np.ndarray) -> float:
    v = np.asarray(vertices)
    return 0.013 * float(np.linalg.norm(v.max(0) - v.min(0)))


# ---------------------------------------------------------- software path
def _icosphere(subdivisions: int = 2):
    t = (1 + 5 ** 0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
         (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6),
         (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10),
         (8, 6, 7), (9, 8, 1)]
    verts = [np.asarray(p, dtype=np.float64) / np.linalg.norm(p) for p in v]
    faces = f
    for _ in range(subdivisions):
        cache: dict = {}

        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in cache:
                m = verts[a] + verts[b]
                verts.append(m / np.linalg.norm(m))
                cache[key] = len(verts) - 1
            return cache[key]

        nf = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            nf += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = nf
    return np.asarray(verts), np.asarray(faces, dtype=np.int64)


_ZBITS = 30
_TBITS = 32


def _rasterize(cam: Camera, V, F, scale: int, C=None, N=None):
    """Z-buffer rasterisation at ``scale`` x the camera resolution.

    Every triangle's bounding box of pixel centres is tested with edge
    functions; the nearest fragment per pixel wins through one
    ``np.minimum.at`` on a key (quantised depth, triangle id), and the
    barycentric coordinates of the winners are recomputed afterwards.

    Returns (zbuf (H, W), tri (H, W) or None, b (H, W, 3) or None); ``tri``
    is -1 and zbuf inf where nothing was drawn. Only depth when C is None.
    """
    W, H = cam.width * scale, cam.height * scale
    px, py, pz = cam.project(V, scale)
    keep = np.all(pz[F] > 1e-9, axis=1)
    fid = np.flatnonzero(keep)
    F = F[keep]
    x, y, z = px[F], py[F], pz[F]
    xmin = np.clip(np.ceil(x.min(1) - 0.5), 0, W).astype(np.int64)
    xmax = np.clip(np.floor(x.max(1) - 0.5), -1, W - 1).astype(np.int64)
    ymin = np.clip(np.ceil(y.min(1) - 0.5), 0, H).astype(np.int64)
    ymax = np.clip(np.floor(y.max(1) - 0.5), -1, H - 1).astype(np.int64)
    bw = np.maximum(xmax - xmin + 1, 0)
    bh = np.maximum(ymax - ymin + 1, 0)
    area = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (x[:, 2] - x[:, 0]) * (y[:, 1] - y[:, 0])
    cnt = bw * bh
    cnt[np.abs(area) < 1e-12] = 0
    zlo = float(z.min()) if len(z) else 0.0
    zspan = max(float(z.max()) - zlo, 1e-12) if len(z) else 1.0
    zmax_q = (1 << _ZBITS) - 1
    empty = np.iinfo(np.int64).max
    keys = np.full(W * H, empty, dtype=np.int64)
    order = np.flatnonzero(cnt > 0)
    csum = np.cumsum(cnt[order])
    budget = 3_000_000
    start = 0
    while start < len(order):
        base = csum[start - 1] if start else 0
        stop = max(int(np.searchsorted(csum, base + budget, side="right")), start + 1)
        sel = order[start:stop]
        start = stop
        c = cnt[sel]
        ti = np.repeat(sel, c)
        local = np.arange(int(c.sum())) - np.repeat(np.cumsum(c) - c, c)
        bwt = bw[ti]
        X = xmin[ti] + local % bwt
        Y = ymin[ti] + local // bwt
        Xc, Yc = X + 0.5, Y + 0.5
        a = area[ti]
        w0 = ((x[ti, 1] - Xc) * (y[ti, 2] - Yc) - (x[ti, 2] - Xc) * (y[ti, 1] - Yc)) / a
        w1 = ((x[ti, 2] - Xc) * (y[ti, 0] - Yc) - (x[ti, 0] - Xc) * (y[ti, 2] - Yc)) / a
        w2 = 1.0 - w0 - w1
        inside = (w0 >= -1e-7) & (w1 >= -1e-7) & (w2 >= -1e-7)
        if not inside.any():
            continue
        ti, w0, w1, w2 = ti[inside], w0[inside], w1[inside], w2[inside]
        zz = w0 * z[ti, 0] + w1 * z[ti, 1] + w2 * z[ti, 2]
        zq = np.clip((zz - zlo) / zspan * zmax_q, 0, zmax_q).astype(np.int64)
        np.minimum.at(keys, (Y * W + X)[inside], (zq << _TBITS) | ti)
    hit = keys != empty
    zbuf = np.full(W * H, np.inf)
    zbuf[hit] = zlo + (keys[hit] >> _TBITS) / zmax_q * zspan
    zbuf = zbuf.reshape(H, W)
    if C is None:
        return zbuf, None, None
    pix = np.flatnonzero(hit)
    ti = keys[hit] & ((1 << _TBITS) - 1)
    Xc, Yc = pix % W + 0.5, pix // W + 0.5
    a = area[ti]
    w0 = ((x[ti, 1] - Xc) * (y[ti, 2] - Yc) - (x[ti, 2] - Xc) * (y[ti, 1] - Yc)) / a
    w1 = ((x[ti, 2] - Xc) * (y[ti, 0] - Yc) - (x[ti, 0] - Xc) * (y[ti, 2] - Yc)) / a
    tri = np.full(W * H, -1, dtype=np.int64)
    tri[pix] = fid[ti]
    b = np.zeros((W * H, 3))
    b[pix] = np.clip(np.stack([w0, w1, 1 - w0 - w1], 1), 0, 1)
    return zbuf, tri.reshape(H, W), b.reshape(H, W, 3)


def _shade_software(cam: Camera, V, F, C, N, scale: int = 2, UV=None) -> np.ndarray:
    zbuf, tri, b = _rasterize(cam, V, F, scale, C, N)
    H, W = zbuf.shape
    img = np.broadcast_to(BACKGROUND, (H, W, 3)).copy()
    hit = tri >= 0
    t = tri[hit]
    bb = b[hit]
    idx = F[t]
    col = np.einsum("pk,pkc->pc", bb, C[idx])
    if UV is not None:
        uv = np.einsum("pk,pkc->pc", bb, UV[idx])
        ok = np.isfinite(uv).all(1)
        dark = ok & ~checker_parity(np.where(ok[:, None], uv, 0.5))
        col[dark] *= CHECKER_DARK
    nrm = np.einsum("pk,pkc->pc", bb, N[idx])
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
    # two-sided: normals face the camera
    toward = -cam.forward
    flip = nrm @ toward < 0
    nrm[flip] *= -1
    key = -cam.forward + 0.45 * cam.up + 0.35 * (-cam.right)
    key /= np.linalg.norm(key)
    fill = -cam.forward - 0.3 * cam.up + 0.6 * cam.right
    fill /= np.linalg.norm(fill)
    half = key + toward
    half /= np.linalg.norm(half)
    diff = 0.66 * np.clip(nrm @ key, 0, None) + 0.20 * np.clip(nrm @ fill, 0, None)
    spec = 0.14 * np.clip(nrm @ half, 0, None) ** 48
    rim = 0.08 * (1 - np.clip(nrm @ toward, 0, 1)) ** 3
    shaded = col * (0.30 + diff)[:, None] + (spec + rim)[:, None]
    img[hit] = np.clip(shaded, 0, 1)
    if scale > 1:
        img = img.reshape(H // scale, scale, W // scale, scale, 3).mean((1, 3))
    return img


def _render_panel_software(panel: _Panel) -> np.ndarray:
    m = panel.mesh
    Vs, Fs, Cs, Ns = [m.vertices], [m.faces], [m.colors], [m.normals]
    UVs = [m.uv] if m.uv is not None else None
    off = len(m.vertices)
    sv, sf = _icosphere(2)
    for pts in panel.points:
        for p, c in zip(pts.positions, pts.colors):
            Vs.append(p + pts.radius * sv)
            Fs.append(sf + off)
            Cs.append(np.broadcast_to(c, sv.shape))
            Ns.append(sv)
            if UVs is not None:
                UVs.append(np.full((len(sv), 2), np.nan))  # markers are not checkered
            off += len(sv)
    V, F, C, N = (np.concatenate(a) for a in (Vs, Fs, Cs, Ns))
    UV = np.concatenate(UVs) if UVs is not None else None
    return _shade_software(panel.camera, V, F, C, N, scale=2, UV=UV)


# ---------------------------------------------------------- polyscope path
_PROBE = r"""
import sys
import polyscope as ps
ps.set_verbosity(0)
ps.set_use_prefs_file(False)
ps.set_allow_headless_backends(True)
ps.init("openGL3_egl")
ps.set_window_size(64, 48)
b = ps.screenshot_to_buffer(transparent_bg=False)
sys.stdout.write("ok %d %d\n" % (b.shape[0], b.shape[1]))
"""


def _warn_fallback(reason: str) -> None:
    global _warned
    if not _warned:
        _warned = True
        reason = " ".join(str(reason).split())[:160]
        print(f"ilc: warning: polyscope/EGL rendering unavailable ({reason}); using the matplotlib fallback renderer",
              file=sys.stderr, flush=True)


def _polyscope():
    """The initialised polyscope module, or raise RuntimeError with the reason."""
    if "ps" in _polyscope_state:
        return _polyscope_state["ps"]
    if "error" in _polyscope_state:
        raise RuntimeError(_polyscope_state["error"])
    try:
        try:
            import polyscope as ps
        except ImportError as exc:
            raise RuntimeError(f"polyscope is not installed: {exc}") from None
        try:
            proc = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=60)
        except subprocess.TimeoutExpired:
            raise RuntimeError("the EGL probe timed out") from None
        if proc.returncode != 0 or not proc.stdout.startswith("ok"):
            lines = [ln.strip() for ln in (proc.stderr + proc.stdout).splitlines() if ln.strip()]
            errors = [ln for ln in lines if re.match(r"^[A-Za-z_.]*(Error|Exception)\b", ln)]
            why = (errors or lines or [f"probe exited with code {proc.returncode}"])[0]
            why = re.sub(r"\s*\[polyscope\]\s*\[EXCEPTION\]\s*", " ", why).strip()
            raise RuntimeError(why)
        ps.set_verbosity(0)
        ps.set_use_prefs_file(False)  # no .polyscope.ini in the working directory
        ps.set_allow_headless_backends(True)
        ps.init("openGL3_egl")
        ps.set_ground_plane_mode("none")
        ps.set_SSAA_factor(2)
        ps.set_background_color(tuple(BACKGROUND))
        ps.set_automatically_compute_scene_extents(False)
    except Exception as exc:  # any failure means: use the fallback
        _polyscope_state["error"] = str(exc) or type(exc).__name__
        raise RuntimeError(_polyscope_state["error"]) from None
    _polyscope_state["ps"] = ps
    return ps


def _srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """Polyscope treats colours as linear and writes sRGB: convert ours so they come out as given."""
    c = np.clip(np.asarray(c, dtype=np.float64), 0, 1)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _polyscope_scene(ps, panel: _Panel, checker_mask: bool = False):
    m = panel.mesh
    ps.remove_all_structures()
    if checker_mask:  # white/black cells, flat: a per-pixel mask of the dark cells
        pm = ps.register_surface_mesh("mesh", m.vertices, m.faces, smooth_shade=True, material="flat")
        pm.add_parameterization_quantity("uv", m.uv, coords_type="unit", viz_style="checker",
                                         checker_colors=((1.0, 1.0, 1.0), (0.0, 0.0, 0.0)), checker_size=1.0,
                                         enabled=True)
    else:
        pm = ps.register_surface_mesh("mesh", m.vertices, m.faces, smooth_shade=True, material="clay")
        pm.add_color_quantity("colors", _srgb_to_linear(m.colors), defined_on="vertices", enabled=True)
    for k, pts in enumerate(panel.points):
        if not len(pts.positions):
            continue
        pc = ps.register_point_cloud(f"points{k}", pts.positions, material="flat" if checker_mask else "clay")
        pc.set_radius(pts.radius, relative=False)
        pc.add_color_quantity("colors", np.ones_like(pts.colors) if checker_mask else _srgb_to_linear(pts.colors),
                              enabled=True)


def _polyscope_shot(ps, cam: Camera) -> np.ndarray:
    ps.set_view_camera_parameters(
        ps.CameraParameters(
            ps.CameraIntrinsics(fov_vertical_deg=cam.fov_deg, aspect=cam.width / cam.height),
            ps.CameraExtrinsics(root=cam.eye, look_dir=cam.forward, up_dir=cam.up),
        )
    )
    buf = ps.screenshot_to_buffer(transparent_bg=False)
    img = np.asarray(buf[..., :3], dtype=np.float64) / 255.0
    if img.shape[:2] != (cam.height, cam.width):
        raise RuntimeError(f"polyscope returned a {img.shape[1]}x{img.shape[0]} image, expected {cam.width}x{cam.height}")
    return img


def _render_panel_polyscope(ps, panel: _Panel) -> np.ndarray:
    cam = panel.camera
    m = panel.mesh
    ps.set_window_size(cam.width, cam.height)
    ext = float(np.linalg.norm(m.vertices.max(0) - m.vertices.min(0)))
    ps.set_length_scale(ext)
    ps.set_bounding_box(m.vertices.min(0) - ext, m.vertices.max(0) + ext)
    try:
        _polyscope_scene(ps, panel)
        img = _polyscope_shot(ps, cam)
        if float(img.std()) < 1e-3:
            raise RuntimeError("polyscope produced a blank image")
        if m.uv is not None:
            _polyscope_scene(ps, panel, checker_mask=True)
            mask = _polyscope_shot(ps, cam).mean(2)
            light = np.clip((mask - 2 / 255) / (251 / 255), 0, 1)
            img = img * (CHECKER_DARK + (1 - CHECKER_DARK) * light)[..., None]
    finally:
        ps.remove_all_structures()
    return img


def _resolve_backend(backend: str | None) -> str:
    b = backend or os.environ.get(BACKEND_ENV, "").strip().lower() or "auto"
    if b in ("software", "mpl", "fallback"):
        b = "matplotlib"
    if b not in BACKENDS:
        raise InvalidArgumentError(f"render backend must be one of {', '.join(BACKENDS)} (or unset {BACKEND_ENV}), got {b!r}")
    return b


def _render_panels(panels: list[_Panel], backend: str) -> tuple[list[np.ndarray], str]:
    if backend in ("auto", "polyscope"):
        try:
            ps = _polyscope()
            return [_render_panel_polyscope(ps, p) for p in panels], "polyscope"
        except Exception as exc:
            _polyscope_state.setdefault("error", str(exc))
            _warn_fallback(exc)
    return [_render_panel_software(p) for p in panels], "matplotlib"


def _visible(panel: _Panel, depth: np.ndarray, pts: _Points) -> tuple[np.ndarray, np.ndarray]:
    """(partly visible, centre visible) per point: in view and not hidden behind the mesh.

    ``depth`` is a mesh-only z-buffer at panel resolution; a point counts as
    partly visible when its sphere's centre or one of 8 points on its rim
    (as seen from the camera) is in front of the surface there.
    """
    cam = panel.camera
    n = len(pts.positions)
    any_vis, centre = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
    H, W = depth.shape
    offs = [(0.0, 0.0)] + [(0.85 * np.cos(a), 0.85 * np.sin(a)) for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)]
    for i, p in enumerate(pts.positions):
        for k, (ox, oy) in enumerate(offs):
            q = p + pts.radius * (ox * cam.right + oy * cam.up)
            x, y, z = cam.project(q[None])
            xi, yi = int(np.floor(x[0])), int(np.floor(y[0]))
            if not (0 <= xi < W and 0 <= yi < H) or z[0] <= 0:
                continue
            if z[0] - 1.2 * pts.radius <= depth[yi, xi]:
                any_vis[i] = True
                centre[i] = centre[i] or k == 0
                if k == 0:
                    break
    return any_vis, centre


# ------------------------------------------------------------- composition
@dataclass
class RenderResult:
    """What a render wrote.

    Attributes
    ----------
    path : Path
    backend : str
        ``"polyscope"`` or ``"matplotlib"`` (the fallback).
    size : (int, int)
        (width, height) in pixels.
    seconds : float
    markers : list of dict
        Every marker at least partly visible: ``label``, ``kind``
        ("landmark" or "mean"), ``panel``, its centre ``x``, ``y`` in image
        pixels (x right, y down), ``rgb`` and ``center_visible``.
    """

    path: Path
    backend: str
    size: tuple[int, int]
    seconds: float
    markers: list = field(default_factory=list)


def _atomic_savefig(fig, path: Path) -> None:
    from .io import atomic_output

    with atomic_output(path, suffix=".tmp.png") as tmp:
        fig.savefig(tmp, format="png", dpi=100, facecolor="white")


def _check_path(path) -> Path:
    if path is None:
        raise InvalidArgumentError("path is required (where to write the PNG)")
    p = Path(path)
    if p.exists() and p.is_dir():
        raise ShapeFileError(f"output is a directory: {p}")
    return p


def _check_size(size) -> tuple[int, int]:
    try:
        w, h = (int(s) for s in size)
    except (TypeError, ValueError):
        raise InvalidArgumentError(f"size must be (width, height), got {size!r}") from None
    if w < 64 or h < 64 or w > 8000 or h > 8000:
        raise InvalidArgumentError(f"size must be between 64 and 8000 pixels a side, got {w}x{h}")
    return w, h


@dataclass
class _Layout:
    top: int  # title band
    cap: int  # caption band above each panel
    bottom: int  # legend + note band
    pw: int  # panel width
    ph: int  # panel height
    legend_cols: int
    note_h: int
    rows: int = 1
    cols: int = 1

    def origin(self, k: int) -> tuple[int, int]:
        """(x, y) of panel k's top-left corner in image pixels (y down)."""
        row, col = divmod(k, self.cols)
        return col * self.pw, self.top + row * (self.cap + self.ph) + self.cap


def _layout(size, n_panels: int, title, legend, cap_lines: int = 1, note: bool = False, rows: int = 1) -> _Layout:
    W, H = size
    rows = max(1, min(int(rows), n_panels))
    cols = int(np.ceil(n_panels / rows))
    lcols = _legend_cols(legend, W)
    top = 46 if title else 10
    cap = 8 + 16 * cap_lines
    lrows = int(np.ceil(len(legend) / lcols)) if legend else 0
    note_h = 16 if note else 0
    bottom = (12 + 22 * lrows if lrows else 6) + note_h
    pw = W // cols
    ph = (H - top - bottom) // rows - cap
    if ph < 32 or pw < 32:
        raise InvalidArgumentError(f"size {W}x{H} is too small for {n_panels} panels with labels")
    return _Layout(top, cap, bottom, pw, ph, lcols, note_h, rows, cols)


def _best_rows(vertices, views, axes, size, title, legend) -> int:
    """1 (panels side by side) or len(views) (stacked): whichever shows the shape larger."""
    if len(views) < 2:
        return 1
    look, up = view_axes(vertices, views[0], axes)
    right = np.cross(look, up)
    v = np.asarray(vertices)
    ex, ey = np.ptp(v @ right), np.ptp(v @ up)
    best, best_scale = 1, -1.0
    for rows in (1, len(views)):
        try:
            lay = _layout(size, len(views), title, legend, rows=rows)
        except InvalidArgumentError:
            continue
        scale = min(lay.pw / max(ex, 1e-12), lay.ph / max(ey, 1e-12))
        if scale > best_scale * 1.05:
            best, best_scale = rows, scale
    return best


def _legend_cols(legend, width: int) -> int:
    if not legend:
        return 1
    longest = max(len(text) for text, _, _ in legend)
    per = 40 + 7 * longest
    return max(1, min(len(legend), width // per))


def _spread_labels(labels, pw: int, ph: int, min_dist: float = 17.0, iterations: int = 40) -> None:
    """Push overlapping labels apart (in place), keeping them inside the panel."""
    if not labels:
        return
    pos = np.array([[lab[2], lab[3]] for lab in labels], dtype=np.float64)
    for _ in range(iterations):
        moved = False
        for i in range(len(pos)):
            for j in range(i + 1, len(pos)):
                d = pos[j] - pos[i]
                dist = float(np.hypot(*d))
                if dist < min_dist:
                    if dist < 1e-6:
                        d, dist = np.array([0.0, 1.0]), 1.0
                    push = (min_dist - dist) / 2 + 0.5
                    pos[i] -= d / dist * push
                    pos[j] += d / dist * push
                    moved = True
        pos[:, 0] = np.clip(pos[:, 0], 8, pw - 8)
        pos[:, 1] = np.clip(pos[:, 1], 8, ph - 8)
        if not moved:
            break
    for lab, (x, y) in zip(labels, pos):
        lab[2], lab[3] = float(x), float(y)


def _require_matplotlib() -> None:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise IlcError("PNG output needs matplotlib (pip install matplotlib); --html pages do not") from None


def _compose(path: Path, size, lay: _Layout, images, panels, title, legend, note, t0, backend) -> RenderResult:
    _require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    import matplotlib.patheffects as pe

    W, H = size
    pw, ph = lay.pw, lay.ph
    fig = Figure(figsize=(W / 100, H / 100), dpi=100, facecolor="white")
    FigureCanvasAgg(fig)
    markers = []
    for k, (img, panel) in enumerate(zip(images, panels)):
        x0, y0 = lay.origin(k)
        ax = fig.add_axes((x0 / W, (H - y0 - ph) / H, pw / W, ph / H))
        ax.imshow(np.clip(img, 0, 1), interpolation="none", extent=(0, pw, ph, 0))
        ax.set_xlim(0, pw)
        ax.set_ylim(ph, 0)
        ax.set_axis_off()
        if panel.caption:
            fig.text((x0 + pw / 2) / W, (H - y0 + 4) / H, panel.caption, ha="center", va="bottom",
                     fontsize=11, color="#333333")
        depth = _rasterize(panel.camera, panel.mesh.vertices, panel.mesh.faces, 1)[0]
        cx, cy, _ = panel.camera.project(panel.mesh.vertices.mean(0)[None])
        labels = []  # [anchor x, anchor y, label x, label y, text, colour, kind]
        for pts in panel.points:
            vis, centre = _visible(panel, depth, pts)
            px, py, _ = panel.camera.project(pts.positions)
            for i in np.flatnonzero(vis):
                d = np.array([px[i] - cx[0], py[i] - cy[0]])
                d = d / max(np.linalg.norm(d), 1e-9)
                if pts.kind == "mean":
                    d = np.array([0.8, -0.6])
                color = pts.colors[i] if pts.kind == "landmark" else KARCHER_COLOR
                labels.append([px[i], py[i], px[i] + 15 * d[0], py[i] + 15 * d[1], pts.labels[i], color, pts.kind])
                markers.append({"label": pts.labels[i], "kind": pts.kind, "panel": k,
                                "x": float(x0 + px[i]), "y": float(y0 + py[i]),
                                "rgb": tuple(float(c) for c in pts.colors[i]), "center_visible": bool(centre[i])})
        _spread_labels(labels, pw, ph)
        for axx, axy, lx, ly, text, color, kind in labels:
            if np.hypot(lx - axx, ly - axy) > 24:  # moved away: a thin leader line to its marker
                ax.plot([axx, lx], [axy, ly], color="#888888", lw=0.7, zorder=2)
            ax.text(lx, ly, text, ha="center", va="center", fontsize=12 if kind == "landmark" else 10,
                    fontweight="bold", color=color, zorder=3,
                    path_effects=[pe.withStroke(linewidth=3.2, foreground="white")])
    if title:
        fig.text(0.5, 1 - 12 / H, title, ha="center", va="top", fontsize=15, fontweight="bold", color="#111111")
    if legend:
        handles = [
            Line2D([], [], marker="o", linestyle="none", markersize=10 if kind == "landmark" else 8,
                   markerfacecolor=c, markeredgecolor="white" if kind == "landmark" else "#666666", label=text)
            for text, c, kind in legend
        ]
        fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, (2 + lay.note_h) / H), ncol=lay.legend_cols,
                   frameon=False, fontsize=10, handletextpad=0.3, columnspacing=1.2)
    if note:
        fig.text(0.5, 4 / H, note, ha="center", va="bottom", fontsize=8.5, color="#666666")
    _atomic_savefig(fig, path)
    return RenderResult(path=path, backend=backend, size=(W, H), seconds=time.perf_counter() - t0, markers=markers)


def _views(views) -> list:
    """A list of views: names and/or (look_dir, up_dir) pairs; a bare name or pair is one view."""
    if isinstance(views, str):
        return [views]
    views = list(views)
    if not views:
        raise InvalidArgumentError("views must name at least one view")
    if len(views) == 2 and not any(isinstance(v, str) for v in views) and all(np.shape(v) == (3,) for v in views):
        return [tuple(views)]  # a single (look_dir, up_dir) pair
    return views


def _landmark_indices(landmarks):
    if landmarks is None:
        return np.zeros(0, dtype=np.int64), None
    if hasattr(landmarks, "indices") and hasattr(landmarks, "karcher"):
        return np.asarray(landmarks.indices), landmarks
    return np.asarray(landmarks), None


def landmark_points(shape, landmarks, karcher_means=None):
    """(landmark indices, Karcher mean indices), validated; Karcher means default to ``landmarks.karcher``."""
    idx, lm_obj = _landmark_indices(landmarks)
    idx = check_indices(idx, shape.n_vertices, "landmark")
    if karcher_means is None and lm_obj is not None:
        karcher_means = lm_obj.karcher.vertices
    km = check_indices(karcher_means if karcher_means is not None else [], shape.n_vertices, "Karcher mean")
    return idx, km


def _file_index(shape, v: int) -> int:
    ii = getattr(shape, "input_index", None)
    return int(ii[v]) if ii is not None else int(v)


def render_landmarks(shape, landmarks, karcher_means=None, path=None, *, title: str | None = None,
                     size=(1200, 900), views=("front", "back"), backend: str | None = None,
                     axes=None) -> RenderResult:
    """A PNG of a shape with its ordered landmarks and Karcher means.

    Parameters
    ----------
    shape : Shape
    landmarks : Landmarks or (n,) int array
        Landmark vertices in order; drawn as spheres in :func:`landmark_colors`
        and numbered 1, 2, ... (rank + 1).
    karcher_means : (k,) int array, optional
        Drawn as smaller near-black spheres labelled K1, K2, ... Default: the
        minima of ``landmarks`` when it is a :class:`~ilc.landmarks.Landmarks`;
        pass ``[]`` for none.
    path : path
        The PNG to write (atomically).
    title : str, optional
    size : (width, height)
    views : view names ("front", "back", "left", "right", "top", "bottom") or (look_dir, up_dir) pairs
        One panel each, side by side.
    backend : {"auto", "polyscope", "matplotlib"}, optional
        Default: ``$ILC_RENDER_BACKEND`` or "auto".
    axes : (side, up, depth), optional
        Coordinate axes of the views (default: :func:`shape_axes`), e.g.
        ``(0, 2, 1)`` for z-up data.

    Returns
    -------
    RenderResult
    """
    t0 = time.perf_counter()
    path = _check_path(path)
    size = _check_size(size)
    backend = _resolve_backend(backend)
    _require_matplotlib()
    axes = shape_axes(shape.vertices, axes)
    idx, km = landmark_points(shape, landmarks, karcher_means)
    views = _views(views)
    colors = landmark_colors(len(idx))
    r = marker_radius(shape.vertices)
    mesh = _shape_mesh(shape)
    pts = [
        _Points(shape.vertices[idx], colors, [str(k + 1) for k in range(len(idx))], r, "landmark"),
        _Points(shape.vertices[km], np.broadcast_to(KARCHER_COLOR, (len(km), 3)).copy(),
                [f"K{k + 1}" for k in range(len(km))], 0.8 * r, "mean"),
    ]
    legend = [(f"{k + 1}: vertex {_file_index(shape, v)}", colors[k], "landmark") for k, v in enumerate(idx)]
    if len(km):
        legend.append((f"K: Karcher mean{'s' if len(km) > 1 else ''} ({len(km)})", KARCHER_COLOR, "mean"))
    lay = _layout(size, len(views), title, legend, rows=_best_rows(shape.vertices, views, axes, size, title, legend))
    pw, ph = lay.pw, lay.ph
    panels = []
    for view in views:
        look, up = view_axes(shape.vertices, view, axes)
        cam = fit_camera(shape.vertices, look, up, pw, ph)
        panels.append(_Panel(mesh, pts, cam, view if isinstance(view, str) else ""))
    images, used = _render_panels(panels, backend)
    return _compose(path, size, lay, images, panels, title, legend, None, t0, used)


def render_match(source, target, point_map, landmark_pairs=None, path=None, *, mode: str = "xyz",
                 transfer: str = "pull", title: str | None = None, size=(1200, 900), views=("front",),
                 backend: str | None = None, axes=None) -> RenderResult:
    """A PNG of a dense map: source and target side by side, coloured so that errors show.

    Parameters
    ----------
    source, target : Shape
    point_map : (n_source,) int array
        ``point_map[i]`` is the target vertex of source vertex ``i``.
    landmark_pairs : (p, 2) int array, optional
        (source vertex, target vertex) pairs, drawn in the same colour and
        number on both shapes.
    path : path
        The PNG to write (atomically).
    mode : {"xyz", "checker"}
        Reference colouring: normalised xyz as RGB, or a 3D checkerboard over it.
    transfer : {"pull", "push"}
        See :func:`map_colors`. "pull" (default): the target shows the
        reference colours, the source the same colours pulled back through the map.
    views : view names or (look_dir, up_dir) pairs
        Each shape is drawn once per view: source views first, then target views.
    axes : (side, up, depth), optional
        Axes of the views and of the colouring, for both shapes; default: the
        source's (:func:`shape_axes`), so a target in another pose is seen
        and coloured the same way.
    size, title, backend : see :func:`render_landmarks`.

    Returns
    -------
    RenderResult
    """
    t0 = time.perf_counter()
    path = _check_path(path)
    size = _check_size(size)
    backend = _resolve_backend(backend)
    _require_matplotlib()
    if mode not in MODES:
        raise InvalidArgumentError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    axes = shape_axes(source.vertices, axes)
    sc, tc, suv, tuv = map_fields(source, target, point_map, mode, transfer, axes)
    lp = check_pairs(landmark_pairs, source.n_vertices, target.n_vertices)
    views = _views(views)
    colors = landmark_colors(len(lp))
    labels = [str(k + 1) for k in range(len(lp))]
    legend = [(f"{k + 1}: {_file_index(source, s)} \u2192 {_file_index(target, t)}", colors[k], "landmark")
              for k, (s, t) in enumerate(lp)]
    n_panels = 2 * len(views)
    has_names = bool(getattr(source, "name", "") or getattr(target, "name", ""))
    lay = _layout(size, n_panels, title, legend, 2 if has_names else 1, note=True)
    pw, ph = lay.pw, lay.ph
    panels = []
    if transfer == "pull":
        s_cap, t_cap = "source: target colours pulled back", "target: reference colours"
    else:
        s_cap, t_cap = "source: reference colours", "target: source colours pushed forward"
    for shape, col, uv, which, cap_text in ((source, sc, suv, 0, s_cap), (target, tc, tuv, 1, t_cap)):
        mesh = _shape_mesh(shape, col, uv)
        r = marker_radius(shape.vertices) * 1.15
        pts = [_Points(shape.vertices[lp[:, which]], colors, labels, r, "landmark")]
        name = getattr(shape, "name", "")
        for view in views:
            look, up = view_axes(shape.vertices, view, axes)
            cam = fit_camera(shape.vertices, look, up, pw, ph)
            vname = f" ({view})" if isinstance(view, str) and len(views) > 1 else ""
            panels.append(_Panel(mesh, pts, cam, f"{cap_text}{vname}\n{name}" if has_names else cap_text + vname))
    images, used = _render_panels(panels, backend)
    ref = "target" if transfer == "pull" else "source"
    note = f"colour: {ref} position (red: left/right side, green: height, blue: front/back)"
    if mode == "checker":
        note += f" with a checkerboard projected on the {ref} from the front"
    note += "; a mirrored map swaps red and non-red sides"
    return _compose(path, size, lay, images, panels, title, legend, note, t0, used)


# ------------------------------------------------------------ error curves
def plot_error_curve(errors_dict, path, *, title: str | None = None, x_max: float | None = None,
                     size=(900, 650)) -> Path:
    """Cumulative error curves: fraction of points with geodesic error / sqrt(area) at most x.

    Parameters
    ----------
    errors_dict : mapping name -> (k,) array of normalised errors
        One curve each; non-finite errors count as never reached.
    path : path
        The PNG to write (atomically).
    x_max : float, optional
        Right end of the x axis; default: a little beyond the largest 95th percentile.
    """
    _require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    path = _check_path(path)
    W, H = _check_size(size)
    if not errors_dict:
        raise InvalidArgumentError("errors_dict is empty: nothing to plot")
    curves = {}
    for name, err in errors_dict.items():
        e = np.asarray(err, dtype=np.float64).ravel()
        if e.size == 0:
            raise InvalidArgumentError(f"no errors for {name!r}")
        if np.any(e[np.isfinite(e)] < 0):
            raise InvalidArgumentError(f"negative errors for {name!r}")
        curves[str(name)] = e
    if x_max is None:
        p95 = [np.percentile(e[np.isfinite(e)], 95) for e in curves.values() if np.isfinite(e).any()]
        x_max = max(1.15 * max(p95) if p95 else 0.0, 0.01)
    x_max = float(x_max)
    if not x_max > 0:
        raise InvalidArgumentError(f"x_max must be positive, got {x_max}")
    fig = Figure(figsize=(W / 100, H / 100), dpi=100, facecolor="white")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(111)
    xs = np.linspace(0, x_max, 400)
    styles = ["-", "--", "-.", ":"]
    for k, (name, e) in enumerate(curves.items()):
        fin = np.sort(e[np.isfinite(e)])
        frac = np.searchsorted(fin, xs, side="right") / len(e)
        mean = float(fin.mean()) if len(fin) else float("nan")
        auc = float(np.trapezoid(frac, xs) / x_max) if hasattr(np, "trapezoid") else float(np.trapz(frac, xs) / x_max)
        ax.plot(xs, frac, styles[(k // 10) % 4], lw=2, color=f"C{k % 10}",
                label=f"{name}  (mean {mean:.4f}, AUC {auc:.3f})")
    ax.set_xlim(0, x_max)
    ax.set_ylim(0, 1.0)
    ax.set_xlabel("geodesic error / sqrt(area)")
    ax.set_ylabel("fraction of points")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize=9)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    _atomic_savefig(fig, path)
    return path
