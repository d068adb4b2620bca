"""Ground-truth-free checks of a dense map: is it a near-isometry, and does it keep orientation?

Two facts make a candidate map checkable without ground truth (``shared/PAPER.md``):
a near-isometry preserves geodesic distances, and a left/right mirror map turns over
almost every triangle while a correct map turns over almost none. Pairwise distances
alone cannot tell a map from its mirror; the orientation test can.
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
    t = t[ok]
    p = target.vertices
    nrm = np.cross(p[t[:, 1]] - p[t[:, 0]], p[t[:, 2]] - p[t[:, 0]])
    ref = target.vertex_normals[t].sum(axis=1)
    flipped = np.einsum("ij,ij->i", nrm, ref) < 0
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
        d = np.stack([geodesic_distance(target, int(v))[img] for v in img]) / target.sqrt_area
        d = 0.5 * (d + d.T)
        iu = np.triu_indices(len(img), 1)
        return float(np.abs(d[iu] - self.distances[iu]).mean())


def map_energy(
    source: Shape, target: Shape, point_map: np.ndarray, probe: DistortionProbe, flip_weight: float = 0.5
) -> dict:
    """Ground-truth-free energy of a map: geodesic distortion + ``flip_weight`` x flipped share.

    Returns
    -------
    dict with ``energy``, ``distortion``, ``flipped``.
    """
    dist = probe.distortion(target, point_map)
    flip = flipped_fraction(source, target, point_map)
    return {"energy": dist + flip_weight * flip, "distortion": dist, "flipped": flip}
