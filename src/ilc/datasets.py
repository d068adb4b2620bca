"""Shape collections with ground truth, in the FAUST_r / TOSCA_r layout.

A collection is a folder with ``NAME.off`` meshes, ``corres/NAME.vts`` (1-based
indices of the template points on each shape), optionally ``corres/NAME.sym.vts``
(the same composed with the left-right reflection) and ``test_pairs.txt`` (two
names a line). Any folder laid out this way works (e.g. a user's SCAPE_r).
"""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path

import numpy as np

from .errors import ShapeFileError
from .shape import Shape

MESH_EXTENSIONS = (".off", ".obj", ".ply", ".stl")


def default_data_root() -> Path:
    """Where benchmark data lives: ``$ILC_DATA``, else ``../shared/data`` beside the repository."""
    env = os.environ.get("ILC_DATA")
    if env:
        return Path(env)
    here = Path(__file__).resolve()
    candidates = [here.parents[3] / "shared" / "data"] if len(here.parents) > 3 else []
    candidates += [Path.cwd().parent / "shared" / "data", Path.cwd() / "shared" / "data"]
    for c in candidates:
        if c.is_dir():
            return c
    return candidates[0]


def _read_vts(path: Path) -> np.ndarray:
    try:
        vals = np.loadtxt(path, dtype=np.int64, ndmin=1)
    except (OSError, ValueError) as exc:
        raise ShapeFileError(f"could not read correspondence file {path}: {exc}") from None
    if vals.size and vals.min() < 1:
        raise ShapeFileError(f"{path}: .vts indices are 1-based, found {vals.min()}")
    return vals - 1


class Collection:
    """A folder of shapes with ground-truth correspondences.

    Parameters
    ----------
    root : path
        The collection folder (e.g. ``shared/data/FAUST_r``).
    """

    def __init__(self, root: str | os.PathLike):
        self.root = Path(root)
        if not self.root.is_dir():
            raise ShapeFileError(f"collection folder not found: {self.root}")
        self.name = self.root.name
        self._shapes: dict[str, Shape] = {}

    def __repr__(self) -> str:
        return f"Collection({str(self.root)!r}, {len(self.names())} shapes)"

    def names(self) -> list[str]:
        """Shape names (file stems), sorted."""
        return sorted(p.stem for p in self.root.iterdir() if p.suffix.lower() in MESH_EXTENSIONS)

    def mesh_path(self, name: str) -> Path:
        for ext in MESH_EXTENSIONS:
            p = self.root / f"{name}{ext}"
            if p.exists():
                return p
        raise ShapeFileError(f"no mesh named {name!r} in {self.root}")

    def shape(self, name: str) -> Shape:
        """The validated shape, read once and kept."""
        if name not in self._shapes:
            self._shapes[name] = Shape.from_file(self.mesh_path(name))
        return self._shapes[name]

    def pairs(self, filename: str = "test_pairs.txt") -> list[tuple[str, str]]:
        """Test pairs (source, target) listed in the collection."""
        path = self.root / filename
        if not path.exists():
            raise ShapeFileError(f"no pair list {path}")
        out = []
        for line in path.read_text().splitlines():
            parts = line.split()
            if len(parts) >= 2:
                out.append((parts[0], parts[1]))
        return out

    def correspondence(self, name: str, symmetric: bool = False) -> np.ndarray:
        """0-based template-point indices on ``name`` (``.sym.vts`` when ``symmetric``).

        Returns
        -------
        (k,) int64
            Entry j is the vertex of ``name`` that stands for template point j.
        """
        suffix = ".sym.vts" if symmetric else ".vts"
        path = self.root / "corres" / f"{name}{suffix}"
        if not path.exists():
            raise ShapeFileError(f"no ground truth {path}")
        return _cached_vts(str(path))

    def has_symmetry(self, name: str) -> bool:
        return (self.root / "corres" / f"{name}.sym.vts").exists()


@lru_cache(maxsize=512)
def _cached_vts(path: str) -> np.ndarray:
    arr = _read_vts(Path(path))
    arr.setflags(write=False)
    return arr


def open_collection(name_or_path: str | os.PathLike) -> Collection:
    """A collection by path, or by name under :func:`default_data_root` (``"FAUST_r"``)."""
    p = Path(name_or_path)
    if p.is_dir():
        return Collection(p)
    return Collection(default_data_root() / str(name_or_path))


def example_collection() -> Collection:
    """The two FAUST_r shapes shipped with ilc (``tr_reg_000``, ``tr_reg_001``), with ground truth."""
    return Collection(Path(__file__).resolve().parent / "data" / "example")
