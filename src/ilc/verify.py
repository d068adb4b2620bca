"""Ground-truth-free checks of a dense map: is it a near-isometry, and does it keep orientation?

Three facts make a candidate map checkable without ground truth (``shared/PAPER.md``):
a near-isometry preserves geodesic distances; a left/right mirror map turns over
almost every triangle while a correct map turns over almost none; and a right map
carries fine-scale descriptors (WKS, and the mean curvature at a few scales) to where
they match; and a right map covers the whole target, while one wrong in a part (two legs
sent to one) leaves the rest uncovered. Pairwise distances alone cannot tell a map from
its mirror (the orientation test can), and neither they nor the orientation test can tell
a body from the same body turned round (the descriptor residuals can, the curvature one
best).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geodesics import geodesic_distance
from .karcher import farthest_point_sampling
from .shape import Shape


def flipped_fraction(source: Shape, target: Shape, point_map: np.ndarray) -> float:
    """Area share of source triangles whose image is turned over on the target.

    Each source triangle (i, j, k) maps to the target triangle (T(i), T(j), T(k));
    it is turned over when that triangle's normal points against the target's
    vertex normals there. Images that collapse (two corners on one vertex) do not vote.

    Parameters
    ----------
    point_map : (n_source,) int
        Target vertex of each source vertex.

    Returns
    -------
    float in [0, 1]: ~0 for an orientation-preserving map, ~1 for a mirror map.
    """
    t = np.asarray(point_map, dtype=np.int64)[source.faces]
    ok = (t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 2] != t[:, 0])
    if not ok.any():
        return 0.5
    sign, _ = _orientation(target, t[ok])
    flipped = sign < 0
    w = source.face_areas[ok]
    return float(np.dot(w, flipped) / w.sum())


@dataclass
class DistortionProbe:
    """Sample points on the source and their pairwise geodesic distances, reused for many maps.

    Attributes
    ----------
    samples : (s,) int64
        Farthest-point samples on the source.
    distances : (s, s) float64
        Their geodesic distances / sqrt(source area).
    """

    samples: np.ndarray
    distances: np.ndarray

    @classmethod
    def build(cls, source: Shape, n_samples: int = 16) -> "DistortionProbe":
        anchor = int(np.argmax(geodesic_distance(source, 0)))
        s = farthest_point_sampling(source, n_samples, anchor)
        d = np.stack([geodesic_distance(source, int(v))[s] for v in s]) / source.sqrt_area
        return cls(s, 0.5 * (d + d.T))

    def distortion(self, target: Shape, point_map: np.ndarray) -> float:
        """Mean |d_source - d_target| over the sample pairs, relative to sqrt(area)."""
        img = np.asarray(point_map)[self.samples]
        d = np.stack([_distances_from(target, int(v))[img] for v in img]) / target.sqrt_area
        d = 0.5 * (d + d.T)
        iu = np.triu_indices(len(img), 1)
        return float(np.abs(d[iu] - self.distances[iu]).mean())


def descriptor_residual(desc_source: np.ndarray, desc_target: np.ndarray, mass_source: np.ndarray,
                        mass_target: np.ndarray, point_map: np.ndarray) -> float:
    """How well a map carries descriptors: area-weighted mean of ``|D_s(x) - D_t(T(x))|^2`` per column.

    Columns must be normalised to unit mass-weighted norm on each shape
    (:func:`ilc.spectral.descriptors.normalize_descriptors`); they are rescaled here
    to unit mean square over the area, so the value does not depend on the size of
    either shape (0 for a perfect match).

    Why it is needed: a human body is nearly isometric to itself turned round
    (left/right and front/back swapped). That map keeps orientation and geodesic
    distances (measured: distortion within a few percent of the right map's), but it
    carries face to back of head, toes to heels, palms to backs of hands; fine-scale
    wave kernel signatures see that.

    Parameters
    ----------
    desc_source : (n_source, d) float
    desc_target : (n_target, d) float
    mass_source : (n_source,) float
        Lumped vertex areas of the source (of the rows given).
    mass_target : (n_target,) float
        Lumped vertex areas of the target (all of them: sets its scale).
    point_map : (n_source,) int
    """
    ds = desc_source * np.sqrt(mass_source.sum())
    dt = desc_target[np.asarray(point_map)] * np.sqrt(mass_target.sum())
    r = ds - dt
    return float(np.dot(mass_source, np.einsum("ij,ij->i", r, r)) / (mass_source.sum() * desc_source.shape[1]))


def _distances_from(shape: Shape, vertex: int) -> np.ndarray:
    """Geodesic distances from one vertex, kept on the shape for the next map.

    The hypotheses of one pair send many probe samples to the same target vertices
    (measured on the shipped pair: 53 heat solves instead of 180).
    """
    return shape.memo("probe_distances", vertex, lambda: geodesic_distance(shape, vertex), max_entries=256)


ENERGY_EPS = 1e-3
"""Added to every term before the product, so that a term near 0 (a map without turned
triangles) does not make the energy 0 whatever the other terms say."""


def uncovered_area(source: Shape, target: Shape, point_map: np.ndarray, radius: float = 0.01) -> float:
    """Area share of the target that no image vertex comes close to.

    A target vertex is uncovered when no source vertex maps within ``radius``
    (Euclidean, relative to the target's sqrt(area)) of it. Where the source is
    coarser than the target, the radius grows with the ratio of their relative mean
    edge lengths, so that a bijective map covers the same share at any resolution.

    Why: a map that is wrong in a part (both front legs sent to one leg, a tail
    folded onto the body) leaves that part of the target uncovered, while distances
    and orientation change only near the seam. Measured on the cheap maps of every
    hypothesis (all 284 TOSCA_r pairs, every 2nd FAUST_r pair; ``benchmarks/energy_design.py``): picking by this term
    alone gives a mean error of 5.04 / 3.93 (TOSCA_r / FAUST_r), by the distortion alone
    7.68 / 8.90, by the weighted-sum energy 5.09 / 2.35.

    Parameters
    ----------
    point_map : (n_source,) int
        Target vertex of each source vertex.
    radius : float
        Relative to sqrt(target area).

    Returns
    -------
    float in [0, 1]: ~0.27 for a good map between two 5k-vertex meshes at radius 0.01
    (vertices between images), more for a map that misses parts.
    """
    from scipy.spatial import cKDTree

    scale = max(1.0, (source.mean_edge_length / source.sqrt_area) / (target.mean_edge_length / target.sqrt_area))
    images = target.vertices[np.unique(np.asarray(point_map, dtype=np.int64))]
    r = radius * scale * target.sqrt_area
    dist, _ = cKDTree(images).query(target.vertices, distance_upper_bound=r)
    area = target.vertex_areas
    return float(area[~np.isfinite(dist)].sum() / area.sum())


def combine_energy(terms: dict, weights: dict, form: str = "sum") -> float:
    """The energy from its terms: ``sum_t weights[t] * terms[t]`` (``form="sum"``) or
    ``prod_t (terms[t] + ENERGY_EPS) ** weights[t]`` (``"product"``), over the terms with a
    positive weight and a value (a descriptor term not computed is nan and left out).

    The product compares the maps of one pair term by term in proportion, so a term that is
    high for every map of a pair (the curvature residual between two cats, which differ in
    parts) does not drown a term that tells the maps apart (distortion, coverage). Measured on
    the cheap maps of every hypothesis (all 284 TOSCA_r pairs, every 2nd FAUST_r pair; ``benchmarks/energy_design.py``), with
    the weights of :class:`ilc.pipeline.PipelineConfig`: mean error of the picked map 4.09 /
    2.34 (TOSCA_r / FAUST_r) for the product against 5.09 / 2.35 for the sum; the best
    hypothesis of each pair would give 3.21 / 2.31.
    """
    used = {k: w for k, w in weights.items() if w > 0 and np.isfinite(terms.get(k, np.nan))}
    if form == "sum":
        return float(sum(w * terms[k] for k, w in used.items()))
    return float(np.exp(sum(w * np.log(terms[k] + ENERGY_EPS) for k, w in used.items())))


def map_energy(
    source: Shape, target: Shape, point_map: np.ndarray, probe: DistortionProbe, weights: dict,
    descriptors: tuple | None = None, curvature: tuple | None = None, coverage_radius: float = 0.01,
    form: str = "sum",
) -> dict:
    """Ground-truth-free energy of a map: a weighted sum or product of its terms (:func:`combine_energy`).

    Terms: ``distortion`` (geodesic, on the probe's sample pairs), ``flipped`` (share of
    turned-over triangles), ``uncovered`` (:func:`uncovered_area`), and
    :func:`descriptor_residual` of the given ``(desc_source, desc_target, mass_source,
    mass_target)`` tuples: ``descriptor`` (intrinsic, e.g. WKS) and ``curvature``
    (smoothed mean curvature, :func:`ilc.spectral.descriptors.smoothed_curvature`).
    Lower is better; energies compare maps of the same pair.

    Why curvature: a body turned round (front to back) keeps geodesic distances and
    orientation, and its wave kernel signatures differ only a little; mean curvature
    at a few scales (nose, chin, toes, belly against back) differs much more. Measured
    on 37 FAUST_r pairs with both a right map (error < 5) and a turned one (> 40) among
    the refined candidates (``benchmarks/energy_terms.py``): the curvature residual is
    lower for the right map in 37 / 37 (ratio >= 1.05, median 1.67), the WKS residual in
    34 / 37 and the distortion in 25 / 37.
    Mean curvature is extrinsic, but bending a limb changes it only at the joint.

    Parameters
    ----------
    weights : dict
        Weight (sum) or exponent (product) of each term (``distortion``, ``flipped``,
        ``uncovered``, ``descriptor``, ``curvature``); a term with weight 0 or without its
        descriptors is left out.
    form : {"sum", "product"}

    Returns
    -------
    dict with ``energy`` and every term (descriptor terms nan where not given); terms with
    weight 0 are reported but not in the energy.
    """
    nan = float("nan")
    terms = {"distortion": probe.distortion(target, point_map),
             "flipped": flipped_fraction(source, target, point_map),
             "uncovered": uncovered_area(source, target, point_map, coverage_radius),
             "descriptor": nan, "curvature": nan}
    if descriptors is not None:
        terms["descriptor"] = descriptor_residual(*descriptors, point_map)
    if curvature is not None:
        terms["curvature"] = descriptor_residual(*curvature, point_map)
    return {"energy": combine_energy(terms, weights, form), **terms}


@dataclass
class OrientationProbe:
    """Small triangles of source samples, to test whether a map keeps orientation.

    A map can be noisy at the scale of single triangles (so that many of them
    turn over whatever its orientation); triangles spanned by samples a few
    centimetres apart are larger than that noise, and a mirror map turns them
    all over.

    Attributes
    ----------
    triples : (t, 3) int64
        Source vertices of each probe triangle.
    signs : (t,) float64
        +1 / -1: orientation of each triangle against the source normal.
    weights : (t,) float64
    """

    triples: np.ndarray
    signs: np.ndarray
    weights: np.ndarray

    @classmethod
    def build(cls, source: Shape, n_samples: int = 200, neighbours: int = 4) -> "OrientationProbe":
        from scipy.spatial import cKDTree

        from .spectral.refine import farthest_point_sampling as euclidean_fps

        s = np.asarray(euclidean_fps(source.vertices, min(n_samples, source.n_vertices), 0), dtype=np.int64)
        pts = source.vertices[s]
        _, nb = cKDTree(pts).query(pts, k=neighbours + 1)
        tri = []
        for i in range(len(s)):
            for a in range(1, neighbours + 1):
                for b in range(a + 1, neighbours + 1):
                    tri.append((i, nb[i, a], nb[i, b]))
        tri = np.asarray(tri, dtype=np.int64)
        signs, weights = _orientation(source, s[tri])
        keep = weights > 0.2  # well-shaped probe triangles only
        return cls(s[tri][keep], signs[keep], weights[keep])

    def flipped(self, target: Shape, point_map: np.ndarray) -> float:
        """Weighted share of probe triangles the map turns over (0: kept, 1: mirrored)."""
        img = np.asarray(point_map)[self.triples]
        signs, quality = _orientation(target, img)
        valid = quality > 0.05
        if not valid.any():
            return 0.5
        w = self.weights[valid]
        return float(np.dot(w, signs[valid] != self.signs[valid]) / w.sum())


def _orientation(shape: Shape, triples: np.ndarray):
    """Orientation sign of triangles (against the normal at the first corner) and their shape quality."""
    p = shape.vertices
    e1 = p[triples[:, 1]] - p[triples[:, 0]]
    e2 = p[triples[:, 2]] - p[triples[:, 0]]
    cross = np.cross(e1, e2)
    nrm = shape.vertex_normals[triples].sum(axis=1)
    sign = np.sign(np.einsum("ij,ij->i", cross, nrm))
    # quality: area relative to an equilateral triangle of the same longest edge
    longest = np.maximum(np.maximum((e1 ** 2).sum(1), (e2 ** 2).sum(1)), ((e2 - e1) ** 2).sum(1))
    quality = np.linalg.norm(cross, axis=1) / (np.sqrt(3) / 2 * np.maximum(longest, 1e-300))
    return sign, quality
