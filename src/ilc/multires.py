"""Two resolutions: the decimated copies a map is chosen on, and carrying maps and bases between a
mesh and its copy (``PipelineConfig.coarse_vertices``, ``ilc match --coarse`` / ``--turbo``).

Also the sampled ZoomOut both resolutions refine with (:func:`_zoomout_to`) and its vertex
samples (:func:`_refine_samples`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .config import PipelineConfig
from .shape import Shape

#: ``--coarse``'s last map on meshes both larger than this: the approximate cell search
CELL_SEARCH_ABOVE = 10_000
#: ``fine_basis="two_grid"``: start block size over k, and the residual above which ARPACK takes over
TWO_GRID_FACTOR = 1.3
TWO_GRID_TOLERANCE = 0.2
#: the polish basis of :func:`_nested_fine_eigenbases`: start block size over ``k_polish``. At
#: 1.3 (as the others) turbo's full lists came out at FAUST_r 2.12 / TOSCA_r 2.95 with the limb-tip
#: landmarks of TOSCA_r's humans placed worse (right at 0.1 sqrt(area) 0.915 -> 0.900); at 1.6
#: 2.10 / 2.83, 0.906 (scratch and ``*.turbo_polish.jsonl``), the error of an upper eigenvector
#: shrinking by about lambda_i / lambda_(m+1) in the one step; same speed
NESTED_POLISH_FACTOR = 1.6


def _refine_samples(shape: Shape, n: int, seed: int, how: str = "fps") -> np.ndarray:
    """Well-spread vertex samples of a shape, sorted, computed once per (n, seed, how) and kept
    on it: Euclidean farthest-point samples (``how="fps"``) or one per grid cell (``"grid"``,
    :func:`ilc.spectral.refine.grid_sampling`); every vertex where ``n`` is at least the vertex
    count (a decimated copy)."""
    from .spectral.refine import farthest_point_sampling, grid_sampling

    if n >= shape.n_vertices:  # every vertex: the sorted sample is known without the O(n^2) loop
        return np.arange(shape.n_vertices, dtype=np.int64)
    sample = grid_sampling if how == "grid" else farthest_point_sampling
    return shape.memo("refine_samples", (n, seed, how), lambda: np.sort(sample(shape.vertices, n, seed)))


def _zoomout_to(source: Shape, target: Shape, C, target_evecs, source_evecs, source_mass, k: int,
                seed: int, cfg: PipelineConfig, sampled: bool, final_method: str = "auto"):
    """The refinement's ZoomOut from ``C`` to ``k`` eigenfunctions: sampled iterations (2000
    source samples, against ``refine_target_samples`` target samples or every target vertex),
    the final map on every vertex: same error as the full ZoomOut (measured), ~2x faster;
    the full ZoomOut where not ``sampled``. ``final_method``: the sampled path's final search
    (:func:`ilc.spectral.convert.nearest_neighbors`)."""
    from .spectral.refine import fast_zoomout, zoomout

    if not sampled:
        return zoomout(C, target_evecs, source_evecs, source_mass, k, step=cfg.zoomout_step)
    how = cfg.refine_sampling
    rows = None if cfg.refine_target_samples is None else _refine_samples(target, cfg.refine_target_samples, seed, how)
    return fast_zoomout(C, target_evecs, source_evecs, None, k, step=cfg.zoomout_step,
                        samples=_refine_samples(source, cfg.refine_samples, seed, how), source_samples=rows,
                        final_method=final_method)


def wants_coarse_copy(shape: Shape, config: PipelineConfig) -> bool:
    """Whether ``shape`` is large enough for :func:`coarse_copy` to decimate it (``coarse_vertices``
    set and more than ``coarse_factor`` times as many vertices)."""
    n = config.coarse_vertices
    return n is not None and shape.n_vertices > config.coarse_factor * n


def decimated_copy(shape: Shape, config: PipelineConfig | None = None) -> Shape:
    """The decimated copy of ``shape`` (``coarse_vertices``) with its own eigenpairs.

    Kept on the shape, so a shape matched to several others is decimated (and its
    eigenbasis and landmarks on the copy computed) once. Returns ``shape`` itself where it
    has at most ``coarse_factor * coarse_vertices`` vertices, where ``coarse_vertices`` is
    None, or where the decimation fails.
    """
    cfg = config or PipelineConfig()
    n = cfg.coarse_vertices
    if not wants_coarse_copy(shape, cfg):
        return shape

    def decimated():
        from .meshops import boundary_edges, decimate

        try:
            # aggressiveness 3 and closed holes: no holes the full mesh does not have (see decimate)
            closed = len(boundary_edges(shape.faces)) == 0
            v, f = decimate(shape.vertices, shape.faces, n, aggressiveness=3, close_holes=closed)
            return Shape(v, f, name=f"{shape.name} (decimated to {len(v)} vertices)")
        except Exception:  # noqa: BLE001 - any decimator failure: work on the mesh as given
            return shape

    return shape.memo("coarse_copy", n, decimated)


def coarse_copy(shape: Shape, config: PipelineConfig | None = None) -> Shape:
    """The decimated copy of ``shape`` the pipeline chooses its map on: :func:`decimated_copy`,
    with the full mesh's eigenpairs where ``copy_spectrum="fine"`` (kept on the shape too)."""
    cfg = config or PipelineConfig()
    copy = decimated_copy(shape, cfg)
    if cfg.copy_spectrum != "fine" or copy is shape:
        return copy
    # k_final eigenpairs, the choice's; k_polish in the key: its nested bases start the same
    # solve from more of the copy's eigenvectors (_nested_fine_eigenbases)
    k = min(cfg.k_final, shape.n_vertices - 1, copy.n_vertices - 1)
    return shape.memo("coarse_copy_fine_spectrum",
                      (cfg.coarse_vertices, k, cfg.k_polish, cfg.fine_basis, cfg.fine_steps, cfg.facing_neighbors),
                      lambda: _with_fine_spectrum(shape, copy, k, cfg))


def copy_config(config: PipelineConfig) -> PipelineConfig:
    """The settings of the choice made on the decimated copies: ``config`` without ``k_polish``
    where the copies carry the full meshes' spectrum (``copy_spectrum="fine"``), whose fine
    ZoomOut goes on to ``k_polish`` itself from the map chosen at ``k_final``; ``config``
    otherwise (those copies' own polish is part of their recorded results)."""
    return replace(config, k_polish=None) if config.copy_spectrum == "fine" else config


def _with_fine_spectrum(shape: Shape, copy: Shape, k: int, cfg: PipelineConfig) -> Shape:
    """``copy`` with the first ``k`` eigenpairs of ``shape`` (the full mesh) in place of its own
    (``PipelineConfig.copy_spectrum="fine"``).

    The full mesh's eigenvectors (:func:`_fine_eigenbasis`, the basis its last ZoomOut uses
    anyway, or with ``k_polish`` the first of its nested bases) are interpolated to the copy's
    vertices (inverse squared distances to the 4 nearest full vertices) and made orthonormal in
    the copy's mass by a Cholesky factor (each vector mixed with the ones before it only); the
    eigenvalues are the full mesh's Rayleigh quotients.
    """
    import scipy.linalg as sla

    from .spectral.basis import interpolation_matrix

    evals, evecs = fine_eigenpairs(shape, copy, k, cfg)
    carried = interpolation_matrix(shape.vertices, copy.vertices, **_normals(shape, copy, cfg)) @ evecs
    mass = np.asarray(copy.laplacian[1].diagonal()).ravel()
    gram = carried.T @ (mass[:, None] * carried)
    factor = np.linalg.cholesky(0.5 * (gram + gram.T))
    carried = sla.solve_triangular(factor, carried.T, lower=True).T
    return copy.with_eigenbasis(evals, carried, name=f"{copy.name}, {shape.name}'s spectrum")


def fine_eigenpairs(shape: Shape, copy: Shape, k: int, cfg: PipelineConfig) -> tuple[np.ndarray, np.ndarray]:
    """The first ``k`` eigenpairs of ``shape`` that ``copy`` carries with ``copy_spectrum="fine"``:
    the vectors of :func:`_fine_eigenbasis` (M-orthonormal) with their Rayleigh quotients as the
    values, in ascending order, the first clamped at 0.

    Returns
    -------
    evals : (k,) float64
    evecs : (n, k) array, on ``shape``'s vertices
    """
    evecs = _fine_eigenbasis(shape, copy, k, cfg)
    L, _ = shape.laplacian
    evals = np.einsum("ij,ij->j", evecs, L @ evecs)  # the vectors are M-orthonormal
    order = np.argsort(evals, kind="stable")
    evals, evecs = evals[order], evecs[:, order]
    evals[0] = max(evals[0], 0.0)
    return evals, evecs


def _normals(known: Shape, wanted: Shape, cfg: PipelineConfig) -> dict:
    """The normals keywords of :func:`ilc.spectral.basis.interpolation_matrix` from ``known``'s
    vertices to ``wanted``'s: both vertex normals with ``facing_neighbors``, else none."""
    if not cfg.facing_neighbors:
        return {}
    return {"point_normals": known.vertex_normals, "query_normals": wanted.vertex_normals}


def _snap(to: Shape, mesh: Shape, vertices, facing: bool) -> np.ndarray:
    """The vertices of ``to`` nearest to these ``vertices`` of ``mesh`` (facing their way with
    ``facing``, ``PipelineConfig.facing_neighbors``): between a mesh and its decimated copy."""
    v = np.asarray(vertices, dtype=np.int64)
    return to.nearest_vertex(mesh.vertices[v], mesh.vertex_normals[v] if facing else None)


def _stand_ins(to: Shape, mesh: Shape) -> np.ndarray:
    """(mesh.n_vertices,) for each full vertex the copy vertex it stands in for, else -1.

    Each copy vertex stands for the full vertex nearest to it in 3D (the copy's vertices lie on
    the full surface, so that one is on the right part); of copy vertices sharing one, the nearest.
    """
    stands_for = mesh.nearest_vertex(to.vertices)
    gap = np.linalg.norm(to.vertices - mesh.vertices[stands_for], axis=1)
    order = np.lexsort((gap, stands_for))
    first = np.r_[True, stands_for[order][1:] != stands_for[order][:-1]]
    copy_of = np.full(mesh.n_vertices, -1, dtype=np.int64)
    copy_of[stands_for[order][first]] = order[first]
    return copy_of


def surface_snap(to: Shape, mesh: Shape, vertices) -> np.ndarray:
    """The vertices of the decimated copy ``to`` nearest along ``mesh``'s surface to these
    ``vertices`` of ``mesh`` (the full mesh).

    Each copy vertex stands for a full vertex (:func:`_stand_ins`); each given vertex takes the
    copy vertex whose stand-in is nearest to it along ``mesh``'s edges (Dijkstra, searched within
    a few of the copy's edge lengths first). The nearest copy vertex in 3D (:func:`_snap`) can lie
    on another part where the copy has thinned one out: a fingertip of TOSCA_r victoria1 went to
    the other side of the hand (normals -0.86 apart), and turbo's map from 5 right pairs had error
    13.7 x100 that way, 2.1 along the surface (``benchmarks/given_landmarks.py --collection TOSCA_r
    --pairs victoria1:victoria25``; over a third of the lists: ``PipelineConfig.given_snap``).

    Returns
    -------
    (len(vertices),) int64
    """
    from scipy.sparse.csgraph import dijkstra

    v = np.asarray(vertices, dtype=np.int64).ravel()
    if to is mesh or len(v) == 0:
        return v.copy()
    copy_of = _stand_ins(to, mesh)
    seeds = np.flatnonzero(copy_of >= 0)
    graph = mesh.edge_graph
    d = dijkstra(graph, indices=v, limit=4.0 * to.mean_edge_length)[:, seeds]
    far = ~np.isfinite(d).any(axis=1)
    if far.any():  # nothing within the limit: search the whole mesh for those
        d[far] = dijkstra(graph, indices=v[far])[:, seeds]
    return copy_of[seeds[np.argmin(d, axis=1)]]


def lift_map(source: Shape, target: Shape, coarse_source: Shape, coarse_target: Shape, coarse_map,
             facing: bool = False) -> np.ndarray:
    """A map between decimated copies as a map between the full meshes, by nearest vertices (3D).

    Each source vertex takes the image of its nearest ``coarse_source`` vertex, snapped to the
    nearest ``target`` vertex; with ``facing`` (``PipelineConfig.facing_neighbors``), the nearest
    vertex that faces the same way each time (:meth:`Shape.nearest_vertex` with normals). A copy
    that is the shape itself is passed through.

    Returns
    -------
    (n_source,) int64
    """
    every = np.arange(source.n_vertices)
    near = every if coarse_source is source else _snap(coarse_source, source, every, facing)
    image = np.asarray(coarse_map, dtype=np.int64)[near]
    return image if coarse_target is target else _snap(target, coarse_target, image, facing)


def _fine_k(source: Shape, target: Shape, cfg: PipelineConfig) -> int:
    """Eigenfunctions of the last ZoomOut on the full meshes (``k_polish``, else ``k_final``)."""
    return min(cfg.k_polish or cfg.k_final, source.n_vertices - 1, target.n_vertices - 1)


def _fine_basis_size(coarse: Shape, k: int) -> int:
    """Eigenvectors of ``coarse`` a two-grid basis of ``k`` eigenvectors starts from."""
    return min(int(np.ceil(TWO_GRID_FACTOR * k)), coarse.n_vertices - 1)


def _copy_basis_is_start_only(cfg: PipelineConfig) -> bool:
    """Whether a plain copy's own eigenpairs serve only as the start block of the full mesh's
    two-grid basis: with ``copy_spectrum="fine"`` the copy the choice is made on carries the full
    mesh's. They are then solved in float32 (half the time, ~0.07 s a pair at 700 vertices) and
    not kept on the copy (:func:`_fine_eigenbasis`), and not solved ahead (:func:`correspond`)."""
    return cfg.copy_spectrum == "fine"


def _fine_eigenbasis(shape: Shape, coarse: Shape, k: int, cfg: PipelineConfig) -> np.ndarray:
    """(n, k) eigenvectors of ``shape`` for the fine ZoomOut (``PipelineConfig.fine_basis``).

    "two_grid": ``coarse``'s first ``1.3 k`` eigenvectors interpolated to ``shape`` (inverse
    squared distances to the 4 nearest coarse vertices), then two steps of subspace iteration
    with Rayleigh-Ritz, up to four while the largest relative residual exceeds
    ``TWO_GRID_TOLERANCE``; beyond that, or where ``coarse`` is ``shape``, ARPACK. Kept on the
    shape apart from :meth:`Shape.eigenbasis`, which stays the exact basis. A ``coarse`` that
    carries ``shape``'s own eigenpairs (``copy_spectrum="fine"``) is replaced by the plain copy
    to start from. Measured: see ``PipelineConfig.fine_basis``.
    """
    if cfg.fine_basis == "arpack" or coarse is shape:
        return shape.eigenbasis(k)[1]
    if coarse.eigenbasis_given:  # the copy with shape's own spectrum: start from the copy's
        coarse = decimated_copy(shape, cfg)
        if coarse is shape:
            return shape.eigenbasis(k)[1]
    m = _fine_basis_size(coarse, k)
    if m < k:
        return shape.eigenbasis(k)[1]

    single = _copy_basis_is_start_only(cfg)
    nested = _nested_sizes(shape, coarse, cfg) if single and cfg.fine_steps == 1 else None
    if nested is not None and k in nested[0]:
        return _nested_fine_eigenbases(shape, coarse, nested, cfg)[nested[0].index(k)]

    def solve():
        from .spectral.basis import refined_eigenbasis

        L, M = shape.laplacian
        coarse_evals, start = _two_grid_start(shape, coarse, m, single, cfg)
        # fine_steps=1: that one step, kept whatever its residual (~0.25 on FAUST_r shapes, so not
        # computed), its shift the copy's first eigenvalue (no Rayleigh-Ritz of the start needed)
        one = cfg.fine_steps == 1
        try:
            _, evecs, residual = refined_eigenbasis(
                L, M, start, k, steps=cfg.fine_steps, max_steps=4, tol=None if one else TWO_GRID_TOLERANCE,
                shift=coarse_evals[1] if one else None, residual=not one)
        except np.linalg.LinAlgError:  # a start block without full rank: solve from scratch
            return shape.eigenbasis(k)[1]
        return evecs if one or residual <= TWO_GRID_TOLERANCE else shape.eigenbasis(k)[1]

    return shape.memo("two_grid_eigenbasis", (k, coarse.n_vertices, cfg.fine_steps, single, cfg.facing_neighbors),
                      solve, max_entries=4)


def _two_grid_start(shape: Shape, coarse: Shape, m: int, single: bool, cfg: PipelineConfig):
    """``coarse``'s first ``m`` eigenvalues and its eigenvectors interpolated to ``shape``, the
    start block of a two-grid basis: solved in float32 and not kept on the copy where ``single``
    (:func:`_copy_basis_is_start_only`), else the copy's own (kept) eigenbasis."""
    from .spectral.basis import interpolation_matrix, laplacian_eigenbasis

    if single:
        coarse_evals, coarse_evecs = laplacian_eigenbasis(*coarse.laplacian, m, precision="single")
    else:
        coarse_evals, coarse_evecs = coarse.eigenbasis(m)
    to_shape = interpolation_matrix(coarse.vertices, shape.vertices, **_normals(coarse, shape, cfg))
    return coarse_evals, to_shape @ coarse_evecs


def _nested_sizes(shape: Shape, coarse: Shape, cfg: PipelineConfig):
    """``((k_final, k_polish), (m_final, m_polish))`` where the fine bases of a one-step copy
    spectrum come in two nested sizes (:func:`_nested_fine_eigenbases`), else None."""
    k1 = min(cfg.k_final, shape.n_vertices - 1, coarse.n_vertices - 1)
    k2 = min(cfg.k_polish or 0, shape.n_vertices - 1)
    m1 = _fine_basis_size(coarse, k1)
    m2 = min(int(np.ceil(NESTED_POLISH_FACTOR * k2)), coarse.n_vertices - 1)
    if k2 <= k1 or m2 < k2 or m1 < k1 or m2 <= m1:  # (m2 <= m1: a copy too small to add a block)
        return None
    return (k1, k2), (m1, m2)


def _nested_fine_eigenbases(shape: Shape, coarse: Shape, sizes, cfg: PipelineConfig) -> list:
    """The one-step fine bases of ``k_final`` (the copy's spectrum, the choice's) and
    ``k_polish`` (the final ZoomOut's) eigenvectors from one float32 solve of the copy's first
    ``NESTED_POLISH_FACTOR x k_polish`` eigenvectors: the first from the first ``1.3 k_final``
    of them, the step :func:`_fine_eigenbasis` takes without ``k_polish`` (in float32, and its
    start differs by the float32 eigensolver's ~4e-4 between the two subset sizes), the second
    from all of them, at the cost of the added block's solve
    (:func:`ilc.spectral.basis.nested_refined_eigenbases`)."""
    (k1, k2), (m1, m2) = sizes

    def solve():
        from .spectral.basis import nested_refined_eigenbases

        coarse_evals, start = _two_grid_start(shape, coarse, m2, True, cfg)
        try:
            return nested_refined_eigenbases(*shape.laplacian, [start[:, :m1], start[:, m1:]], [k1, k2],
                                             shift=coarse_evals[1], precision="single", last_steps=cfg.polish_steps)
        except np.linalg.LinAlgError:  # a start block without full rank: solve from scratch
            return [shape.eigenbasis(k1)[1], shape.eigenbasis(k2)[1]]

    return shape.memo("nested_two_grid_eigenbases",
                      (k1, k2, coarse.n_vertices, cfg.polish_steps, cfg.facing_neighbors), solve, max_entries=2)


def _fine_map(source: Shape, target: Shape, coarse_source: Shape, coarse_target: Shape, coarse_map,
              method: str, seed: int, cfg: PipelineConfig):
    """A map between the decimated copies carried to the full meshes and refined there.

    Each source vertex takes the image of its nearest coarse vertex, snapped to the nearest
    target vertex; that map's functional map on ``fine_k0`` eigenfunctions goes through
    ZoomOut to ``k_polish`` (``k_final`` without it) in steps of ``fine_step``, sampled like
    the refinement (:func:`_zoomout_to`).

    Returns
    -------
    C : (k, k) float64, target functions -> source functions
    point_map : (n_source,) int64
    """
    from .spectral.convert import fmap_from_pointmap

    p2p = lift_map(source, target, coarse_source, coarse_target, coarse_map, cfg.facing_neighbors)
    k = _fine_k(source, target, cfg)
    k0 = min(cfg.fine_k0, k)
    es = _fine_eigenbasis(source, coarse_source, k, cfg)
    et = _fine_eigenbasis(target, coarse_target, k, cfg)
    mass = np.asarray(source.laplacian[1].diagonal()).ravel()
    C0 = fmap_from_pointmap(p2p, et[:, :k0], es[:, :k0], mass)
    # the final map's all-pairs search dominates on large meshes (31 s of ~60 at 80k vertices):
    # there, the approximate cell search (99.9 % the same vertices, 12-24x faster; nearest_neighbors);
    # fine_search="cells" everywhere (at 5k vertices and 150 eigenfunctions 63 against 106 ms)
    large = min(source.n_vertices, target.n_vertices) > CELL_SEARCH_ABOVE
    return _zoomout_to(source, target, C0, et, es, mass, k, seed, replace(cfg, zoomout_step=cfg.fine_step),
                       sampled=cfg.sampled_refine or method == "fast_zoomout",
                       final_method="cells" if large or cfg.fine_search == "cells" else "auto")
