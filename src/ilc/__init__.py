"""ilc: intrinsic landmarks (Karcher means) and landmark-augmented dense correspondence."""

from .errors import IlcError, InvalidArgumentError, InvalidShapeError, ShapeFileError
from .geodesics import exp_map, geodesic_distance, geodesic_distances, log_map
from .karcher import geometric_median, karcher_mean, karcher_means
from .landmarks import Landmarks, ordered_landmarks
from .matching import LandmarkMatch, match_landmarks
from .pipeline import Correspondence, PipelineConfig, correspond
from .shape import Shape
from .smoothing import smooth_point_map

__version__ = "0.1.0"

__all__ = [
    "Correspondence",
    "LandmarkMatch",
    "PipelineConfig",
    "correspond",
    "match_landmarks",
    "IlcError",
    "InvalidArgumentError",
    "InvalidShapeError",
    "Landmarks",
    "Shape",
    "ShapeFileError",
    "exp_map",
    "geodesic_distance",
    "geodesic_distances",
    "geometric_median",
    "karcher_mean",
    "karcher_means",
    "log_map",
    "ordered_landmarks",
    "smooth_point_map",
]
