"""Spectral tools: Laplace-Beltrami eigenbases, descriptors, functional maps."""

from .basis import laplacian_eigenbasis
from .convert import (
    area_ratio,
    fmap_from_pointmap,
    nearest_neighbors,
    pointmap_12_from_fmap,
    pointmap_from_fmap,
)
from .descriptors import (
    default_hks_times,
    heat_kernel_maps,
    hks,
    normalize_descriptors,
    relative_times,
    wks,
)
from .fmap import fit_functional_map, fmap_energy, multiplicative_operators
from .operators import face_gradient_operator, orientation_operator, spectral_orientation_operators
from .refine import fast_zoomout, farthest_point_sampling, grid_sampling, hkm_pointmap, icp_refine, zoomout

__all__ = [
    "laplacian_eigenbasis",
    "hks",
    "wks",
    "default_hks_times",
    "relative_times",
    "heat_kernel_maps",
    "normalize_descriptors",
    "fit_functional_map",
    "fmap_energy",
    "multiplicative_operators",
    "face_gradient_operator",
    "orientation_operator",
    "spectral_orientation_operators",
    "nearest_neighbors",
    "pointmap_from_fmap",
    "pointmap_12_from_fmap",
    "fmap_from_pointmap",
    "area_ratio",
    "icp_refine",
    "zoomout",
    "fast_zoomout",
    "farthest_point_sampling",
    "grid_sampling",
    "hkm_pointmap",
]
