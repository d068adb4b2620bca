"""The :class:`Shape`: a validated triangle mesh that caches its operators.

Algorithms live in their own modules and take a ``Shape``; the shape only
holds geometry and builds each solver once, on first use (the way
geometry-central's ``require*`` quantities work).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from . import meshops
from .errors import InvalidArgumentError, InvalidShapeError
from .io import read_mesh

COMPONENT_POLICIES = ("largest", "error")


@dataclass(frozen=True)
class CleanupReport:
    """What validation removed from the input mesh.

    Attributes
    ----------
    n_components : int
        Connected components in the input.
    component_policy : str
        ``"largest"`` (the largest component by area was kept) or ``"error"``.
    dropped_vertices : int
        Input vertices not in the kept mesh (other components, unreferenced).
    dropped_faces : int
        Input faces not in the kept mesh.
    reversed_faces : bool
        The faces wound inward (negative signed volume) and were reversed, so that
        normals point outward on every shape: the orientation tests and the curvature
        term compare orientation across shapes.
    """

    n_components: int = 1
    component_policy: str = "largest"
    dropped_vertices: int = 0
    dropped_faces: int = 0
    reversed_faces: bool = False

    @property
    def changed(self) -> bool:
        return self.dropped_vertices > 0 or self.dropped_faces > 0 or self.reversed_faces

    def describe(self) -> str:
        parts = []
        if self.n_components > 1:
            parts.append(f"kept the largest of {self.n_components} connected components")
        if self.dropped_vertices:
            parts.append(f"dropped {self.dropped_vertices} vertices")
        if self.dropped_faces:
            parts.append(f"dropped {self.dropped_faces} faces")
        if self.reversed_faces:
            parts.append("reversed the faces (they wound inward)")
        return "; ".join(parts) if parts else "mesh used as is"

    def as_dict(self) -> dict:
        return {
            "n_components": self.n_components,
            "component_policy": self.component_policy,
            "dropped_vertices": self.dropped_vertices,
            "dropped_faces": self.dropped_faces,
            "reversed_faces": self.reversed_faces,
        }


def _validate_arrays(vertices, faces, name: str) -> tuple[np.ndarray, np.ndarray]:
    try:
        vertices = np.asarray(vertices, dtype=np.float64)
    except (TypeError, ValueError):
        raise InvalidShapeError(f"{name}: vertex coordinates are not numbers") from None
    faces = np.asarray(faces)
    if vertices.ndim != 2 or vertices.shape[1] != 3:
        raise InvalidShapeError(f"{name}: vertices must have shape (n, 3), got {vertices.shape}")
    if faces.size == 0:
        raise InvalidShapeError(f"{name}: the mesh has no faces (a point cloud?); a triangle mesh is expected")
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise InvalidShapeError(f"{name}: faces must be triangles with shape (m, 3), got {faces.shape}")
    if not np.issubdtype(faces.dtype, np.integer):
        if not np.all(np.isfinite(faces)) or np.any(faces != np.round(faces)):
            raise InvalidShapeError(f"{name}: face indices are not integers")
    faces = faces.astype(np.int64)
    bad = ~np.all(np.isfinite(vertices), axis=1)
    if bad.any():
        raise InvalidShapeError(
            f"{name}: {int(bad.sum())} vertices have NaN or infinite coordinates "
            f"(first: vertex {int(np.argmax(bad))})"
        )
    n = len(vertices)
    out = (faces < 0) | (faces >= n)
    if out.any():
        f = int(np.argmax(out.any(axis=1)))
        raise InvalidShapeError(
            f"{name}: face {f} refers to vertex {int(faces[f][out[f]][0])}, "
            f"but the mesh has {n} vertices (indices 0..{n - 1})"
        )
    return vertices, faces


def _check_faces(vertices, faces, name: str) -> None:
    rep = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 2] == faces[:, 0])
    areas = meshops.face_areas(vertices, faces)
    scale = np.median(areas[areas > 0]) if np.any(areas > 0) else 0.0
    flat = areas <= 1e-12 * scale
    degenerate = rep | flat
    if degenerate.any():
        raise InvalidShapeError(
            f"{name}: {int(degenerate.sum())} degenerate faces (repeated vertex or zero area; "
            f"first: face {int(np.argmax(degenerate))}); remove them before use"
        )
    nme = meshops.non_manifold_edges(faces)
    if len(nme):
        raise InvalidShapeError(
            f"{name}: {len(nme)} non-manifold edges (shared by more than two faces; "
            f"first: vertices {int(nme[0, 0])}-{int(nme[0, 1])})"
        )
    nmv = meshops.non_manifold_vertices(len(vertices), faces)
    if len(nmv):
        raise InvalidShapeError(
            f"{name}: {len(nmv)} non-manifold vertices (several separate fans of faces meet there; "
            f"first: vertex {int(nmv[0])})"
        )
    flipped = meshops.inconsistently_oriented_edges(faces)
    if len(flipped):
        raise InvalidShapeError(
            f"{name}: faces are not consistently oriented ({len(flipped)} edges run the same way "
            f"in two faces; first: {int(flipped[0, 0])}->{int(flipped[0, 1])})"
        )


class Shape:
    """A validated, connected, manifold triangle mesh with cached operators.

    Parameters
    ----------
    vertices : (n, 3) array_like of float
    faces : (m, 3) array_like of int
        0-based, consistently oriented triangles (reversed if they wind inward).
    name : str, optional
        Used in messages and reports.
    component : {"largest", "error"}
        What to do with a mesh of several connected components: keep the one
        with the largest area (default), or raise :class:`InvalidShapeError`.

    Attributes
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int64
    input_index : (n,) int64
        Index in the input arrays (or file) of each vertex kept. Identity
        unless components or unreferenced vertices were dropped.
    cleanup : CleanupReport
        What validation removed.

    Raises
    ------
    InvalidShapeError
        NaN/inf coordinates, out-of-range indices, degenerate faces,
        non-manifold edges or vertices, inconsistent orientation, or several
        components with ``component="error"``.
    """

    def __init__(self, vertices, faces, *, name: str | None = None, component: str = "largest"):
        name = name or "mesh"
        if component not in COMPONENT_POLICIES:
            raise InvalidArgumentError(
                f"component must be one of {', '.join(COMPONENT_POLICIES)}, got {component!r}"
            )
        vertices, faces = _validate_arrays(vertices, faces, name)
        n_in, m_in = len(vertices), len(faces)
        _check_faces(vertices, faces, name)

        labels = meshops.face_components(faces, n_in)
        n_comp = int(labels.max()) + 1
        if n_comp > 1 and component == "error":
            raise InvalidShapeError(
                f"{name}: the mesh has {n_comp} connected components "
                "(use component='largest' / --component largest to keep the largest)"
            )
        if n_comp > 1:
            comp_area = np.bincount(labels, meshops.face_areas(vertices, faces))
            face_mask = labels == int(np.argmax(comp_area))
        else:
            face_mask = np.ones(m_in, dtype=bool)
        v, f, kept = meshops.submesh(vertices, faces, face_mask)
        if len(v) < 4:
            raise InvalidShapeError(f"{name}: the mesh has only {len(v)} usable vertices")
        reversed_faces = meshops.signed_volume(v, f) < 0
        if reversed_faces:
            f = np.ascontiguousarray(f[:, ::-1])

        self.name = name
        self.vertices = v
        self.faces = f
        self.input_index = kept
        self.cleanup = CleanupReport(
            n_components=n_comp,
            component_policy=component,
            dropped_vertices=n_in - len(v),
            dropped_faces=m_in - len(f),
            reversed_faces=bool(reversed_faces),
        )
        self.path: Path | None = None
        for arr in (self.vertices, self.faces, self.input_index):
            arr.setflags(write=False)

    # ------------------------------------------------------------------ io
    @classmethod
    def from_file(cls, path: str | os.PathLike, *, component: str = "largest") -> "Shape":
        """Read and validate a mesh file (OFF, OBJ, PLY, STL).

        Raises
        ------
        ShapeFileError
            Missing, unreadable or unsupported file; no faces.
        InvalidShapeError
            The mesh fails validation (see :class:`Shape`).
        """
        vertices, faces = read_mesh(path)
        shape = cls(vertices, faces, name=Path(path).name, component=component)
        shape.path = Path(path)
        return shape

    def __repr__(self) -> str:
        return f"Shape({self.name!r}, n_vertices={self.n_vertices}, n_faces={self.n_faces})"

    # ------------------------------------------------------------ geometry
    @property
    def n_vertices(self) -> int:
        return len(self.vertices)

    @property
    def n_faces(self) -> int:
        return len(self.faces)

    @cached_property
    def face_areas(self) -> np.ndarray:
        """(m,) triangle areas, in squared units of the input."""
        return meshops.face_areas(self.vertices, self.faces)

    @cached_property
    def vertex_areas(self) -> np.ndarray:
        """(n,) barycentric dual areas (one third of each incident triangle)."""
        return meshops.vertex_dual_areas(self.vertices, self.faces)

    @cached_property
    def area(self) -> float:
        """Total surface area."""
        return float(self.face_areas.sum())

    @property
    def sqrt_area(self) -> float:
        """sqrt(total area): the length scale errors and tolerances are quoted in."""
        return float(np.sqrt(self.area))

    @cached_property
    def face_normals(self) -> np.ndarray:
        """(m, 3) unit normals, following the face orientation."""
        e1 = self.vertices[self.faces[:, 1]] - self.vertices[self.faces[:, 0]]
        e2 = self.vertices[self.faces[:, 2]] - self.vertices[self.faces[:, 0]]
        nrm = np.cross(e1, e2)
        return nrm / np.linalg.norm(nrm, axis=1, keepdims=True)

    @cached_property
    def vertex_normals(self) -> np.ndarray:
        """(n, 3) area-weighted unit vertex normals."""
        weighted = self.face_normals * self.face_areas[:, None]
        nrm = np.zeros_like(self.vertices)
        for i in range(3):
            np.add.at(nrm, self.faces[:, i], weighted)
        return nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)

    @cached_property
    def mean_curvature(self) -> np.ndarray:
        """(n,) signed mean curvature, 1 / length, positive where convex (:func:`ilc.meshops.mean_curvature`).

        The faces wind outward (reversed on load where they did not), so the sign means
        the same on every shape.
        """
        L, M = self.laplacian
        return meshops.mean_curvature(self.vertices, self.vertex_normals, L, np.asarray(M.diagonal()).ravel())

    @cached_property
    def edges(self) -> np.ndarray:
        """(k, 2) undirected edges."""
        return meshops.unique_edges(self.faces)[0]

    @cached_property
    def mean_edge_length(self) -> float:
        e = self.edges
        return float(np.linalg.norm(self.vertices[e[:, 0]] - self.vertices[e[:, 1]], axis=1).mean())

    @cached_property
    def local_edge_length(self) -> np.ndarray:
        """(n,) mean length of the edges at each vertex (the local face size)."""
        e = self.edges
        lengths = np.linalg.norm(self.vertices[e[:, 0]] - self.vertices[e[:, 1]], axis=1)
        n = self.n_vertices
        total = np.bincount(e[:, 0], lengths, n) + np.bincount(e[:, 1], lengths, n)
        count = np.bincount(e[:, 0], minlength=n) + np.bincount(e[:, 1], minlength=n)
        return total / np.maximum(count, 1)

    @cached_property
    def adjacency(self):
        """(n, n) sparse 0/1 vertex adjacency."""
        return meshops.vertex_adjacency(self.n_vertices, self.faces)

    @cached_property
    def edge_graph(self):
        """(n, n) sparse symmetric graph of the edges weighted by their lengths (for shortest
        paths along the mesh, ``scipy.sparse.csgraph.dijkstra``)."""
        e = self.edges
        w = np.linalg.norm(self.vertices[e[:, 0]] - self.vertices[e[:, 1]], axis=1)
        n = self.n_vertices
        return sp.coo_matrix((np.r_[w, w], (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])), shape=(n, n)).tocsr()

    @cached_property
    def kdtree(self):
        """scipy cKDTree over the vertex positions (snapping points to vertices)."""
        from scipy.spatial import cKDTree

        return cKDTree(self.vertices)

    # ------------------------------------------------------------- solvers
    @cached_property
    def heat_solver(self):
        """potpourri3d heat-method distance solver (factorised on first query)."""
        import potpourri3d as pp3d

        return pp3d.MeshHeatMethodDistanceSolver(self.vertices, self.faces)

    @cached_property
    def vector_heat_solver(self):
        """potpourri3d vector heat solver (log maps, transport)."""
        import potpourri3d as pp3d

        return pp3d.MeshVectorHeatSolver(self.vertices, self.faces)

    @cached_property
    def tangent_frames(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-vertex (basis_x, basis_y, normal), each (n, 3): the frames log maps are expressed in."""
        return tuple(np.asarray(a) for a in self.vector_heat_solver.get_tangent_frames())

    @cached_property
    def geodesic_tracer(self):
        """potpourri3d geodesic tracer (exp map)."""
        import potpourri3d as pp3d

        return pp3d.GeodesicTracer(self.vertices, self.faces)

    @cached_property
    def laplacian(self):
        """(L, M): robust (intrinsic Delaunay) cotan Laplacian and lumped mass, both (n, n) sparse."""
        import robust_laplacian

        L, M = robust_laplacian.mesh_laplacian(
            np.ascontiguousarray(self.vertices), np.ascontiguousarray(self.faces)
        )
        return L.tocsc(), M.tocsc()


    def eigenbasis(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """First ``k`` Laplace-Beltrami eigenpairs, cached (a larger cached basis is sliced).

        Returns
        -------
        evals : (k,) float64, ascending, evals[0] ~ 0
        evecs : (n, k) float64, M-orthonormal
        """
        if k < 1 or k >= self.n_vertices:
            raise InvalidArgumentError(f"eigenbasis size must be in 1..{self.n_vertices - 1}, got {k}")
        cache = self.__dict__.setdefault("_eigenbasis", None)
        if self.eigenbasis_given and k > cache[0].shape[0]:
            raise InvalidArgumentError(f"{self.name}: {cache[0].shape[0]} eigenpairs were given, {k} asked for")
        if cache is None or cache[0].shape[0] < k:
            from .spectral.basis import laplacian_eigenbasis

            L, M = self.laplacian
            cache = laplacian_eigenbasis(L, M, k)
            self.__dict__["_eigenbasis"] = cache
        evals, evecs = cache
        return evals[:k], evecs[:, :k]

    @property
    def eigenbasis_given(self) -> bool:
        """Whether :meth:`eigenbasis` returns pairs given with :meth:`with_eigenbasis`."""
        return bool(self.__dict__.get("_eigenbasis_given", False))

    def with_eigenbasis(self, evals, evecs, *, name: str | None = None) -> "Shape":
        """This mesh with a given eigenbasis in place of its own.

        For pairs computed elsewhere, e.g. a finer mesh's eigenfunctions carried to a decimated
        copy of it. The new shape shares the geometry (and what is already cached of it) but
        none of the results kept with :meth:`memo`; its :meth:`eigenbasis` slices the given
        pairs and refuses sizes beyond them.

        Parameters
        ----------
        evals : (k,) float, ascending
        evecs : (n, k) float, M-orthonormal on this mesh
        name : str, optional
        """
        evals = np.asarray(evals, dtype=np.float64)
        evecs = np.asarray(evecs, dtype=np.float64)
        k = len(evals)
        if evals.ndim != 1 or evecs.shape != (self.n_vertices, k) or k < 1:
            raise InvalidArgumentError(
                f"need evals (k,) and evecs ({self.n_vertices}, k), got {evals.shape} and {evecs.shape}")
        if not (np.all(np.isfinite(evals)) and np.all(np.isfinite(evecs))) or np.any(np.diff(evals) < 0):
            raise InvalidArgumentError("evals must be finite and ascending, evecs finite")
        other = object.__new__(type(self))
        other.__dict__.update({key: v for key, v in self.__dict__.items() if key not in ("_eigenbasis", "_memo")})
        other.name = name or self.name
        other.__dict__["_eigenbasis"] = (evals, evecs)
        other.__dict__["_eigenbasis_given"] = True
        return other

    def memo(self, name: str, key, compute, max_entries: int | None = None):
        """``compute()``, kept on the shape under ``(name, key)`` and returned from there next time.

        For results derived from the shape that callers reuse across pairs or
        hypotheses (landmark candidates, farthest-point samples, probe distances).
        ``max_entries``: the table ``name`` is emptied when it reaches this size.
        """
        table = self.__dict__.setdefault("_memo", {}).setdefault(name, {})
        if key not in table:
            if max_entries is not None and len(table) >= max_entries:
                table.clear()
            table[key] = compute()
        return table[key]

    # ------------------------------------------------------------- helpers
    def check_vertex(self, v, what: str = "vertex") -> int:
        """Return ``v`` as an int after checking it indexes this shape."""
        try:
            iv = int(v)
        except (TypeError, ValueError):
            raise InvalidArgumentError(f"{what} must be an integer vertex index, got {v!r}") from None
        if iv != v or not 0 <= iv < self.n_vertices:
            raise InvalidArgumentError(f"{what} {v} is out of range 0..{self.n_vertices - 1}")
        return iv

    def nearest_vertex(self, points: np.ndarray, normals: np.ndarray | None = None) -> np.ndarray:
        """Index of the vertex closest (in 3D) to each point, shape (k,).

        With ``normals`` ((k, 3), the points' unit normals), the closest vertex that faces the
        same way (:func:`ilc.spectral.basis.facing_neighbors`): a point on a hand resting on a
        thigh snaps to the hand.
        """
        if normals is None:
            return np.asarray(self.kdtree.query(np.atleast_2d(points))[1], dtype=np.int64)
        from .spectral.basis import facing_neighbors

        pts = np.atleast_2d(points)
        return facing_neighbors(self.vertices, pts, 1, self.vertex_normals, np.atleast_2d(normals), tree=self.kdtree)[1][:, 0]
