"""Reading meshes and writing result files safely.

Meshes are read with trimesh (OFF, OBJ, PLY, STL), without any processing
that would reorder or merge vertices, so vertex indices in ilc's output refer
to the vertices of the file as written. STL stores a triangle soup; its
duplicated corners are merged, which is the only way to get a mesh out of it.
"""

from __future__ import annotations

import json
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterable

import numpy as np

from .errors import ShapeFileError

SUPPORTED_FORMATS = (".off", ".obj", ".ply", ".stl")


def read_mesh(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Read a triangle mesh from disk.

    Parameters
    ----------
    path : str or path-like
        An ``.off``, ``.obj``, ``.ply`` or ``.stl`` file.

    Returns
    -------
    vertices : (n, 3) float64
    faces : (m, 3) int64
        0-based vertex indices. Polygons with more than three corners are
        fan-triangulated by the reader.

    Raises
    ------
    ShapeFileError
        The file is missing, is a directory, has an unsupported extension,
        cannot be parsed, or holds no triangles (e.g. a point cloud).
    """
    path = Path(path)
    if not path.exists():
        raise ShapeFileError(f"file not found: {path}")
    if path.is_dir():
        raise ShapeFileError(f"expected a mesh file, got a directory: {path}")
    ext = path.suffix.lower()
    if ext not in SUPPORTED_FORMATS:
        raise ShapeFileError(
            f"unsupported mesh format '{ext or path.name}' for {path} "
            f"(supported: {' '.join(SUPPORTED_FORMATS)})"
        )
    if path.stat().st_size == 0:
        raise ShapeFileError(f"empty file: {path}")
    if ext == ".off":
        plain = _read_plain_off(path)
        if plain is not None:
            return plain
    import trimesh  # only here: importing it is most of the time a plain OFF file takes

    try:
        kwargs = {"maintain_order": True} if ext == ".obj" else {}
        loaded = trimesh.load(str(path), file_type=ext[1:], process=(ext == ".stl"), **kwargs)
    except Exception as exc:  # trimesh raises many types for broken files
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ShapeFileError(f"could not read {path} as {ext[1:].upper()}: {reason}") from None

    if isinstance(loaded, trimesh.Scene):
        geoms = [g for g in loaded.geometry.values() if isinstance(g, trimesh.Trimesh)]
        if not geoms:
            raise ShapeFileError(
                f"{path} holds no triangle mesh (a point cloud or empty scene); "
                "a mesh with faces is expected"
            )
        loaded = trimesh.util.concatenate(geoms) if len(geoms) > 1 else geoms[0]
    if not isinstance(loaded, trimesh.Trimesh):
        raise ShapeFileError(
            f"{path} holds a {type(loaded).__name__} without faces; a triangle mesh is expected"
        )
    vertices = np.asarray(loaded.vertices, dtype=np.float64)
    faces = np.asarray(loaded.faces, dtype=np.int64).reshape(-1, 3)
    if len(faces) == 0:
        raise ShapeFileError(
            f"{path} has {len(vertices)} vertices and no faces (a point cloud?); "
            "a triangle mesh is expected"
        )
    return vertices, faces


def _read_plain_off(path: Path) -> tuple[np.ndarray, np.ndarray] | None:
    """A plain triangle OFF file (``OFF``, counts, xyz rows, ``3 a b c`` rows, no comments) read
    with numpy; None for anything else, which trimesh then reads (or rejects with its reason).

    Same arrays as trimesh's reader for such a file; it saves importing trimesh, ~0.3 s of the
    ~0.5 s that reading two 5k-vertex meshes took in ``ilc match`` (single thread).
    """
    data = path.read_bytes()
    if b"#" in data:
        return None
    tokens = data.split()
    if len(tokens) < 4 or tokens[0] != b"OFF":
        return None
    try:
        n_vertices, n_faces = int(tokens[1]), int(tokens[2])
        end = 4 + 3 * n_vertices
        if n_vertices <= 0 or n_faces <= 0 or len(tokens) != end + 4 * n_faces:
            return None
        vertices = np.array(tokens[4:end], dtype=np.float64).reshape(n_vertices, 3)
        rows = np.array(tokens[end:], dtype=np.int64).reshape(n_faces, 4)
    except ValueError:
        return None
    faces = rows[:, 1:]
    if not np.all(rows[:, 0] == 3) or faces.min() < 0 or faces.max() >= n_vertices:
        return None
    return vertices, np.ascontiguousarray(faces)


def write_mesh(path: str | os.PathLike, vertices: np.ndarray, faces: np.ndarray) -> None:
    """Write a triangle mesh as ASCII OFF (atomically)."""
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    lines = [f"OFF\n{len(vertices)} {len(faces)} 0\n"]
    lines.append("\n".join(" ".join(f"{c:.10g}" for c in v) for v in vertices))
    lines.append("\n")
    lines.append("\n".join(f"3 {a} {b} {c}" for a, b, c in faces))
    lines.append("\n")
    write_text_atomic(path, "".join(lines))


@contextmanager
def atomic_output(path: str | os.PathLike, suffix: str = ".tmp"):
    """Yield a temporary path beside ``path``; rename it onto ``path`` if the block succeeds.

    A reader never sees a half-written file, and an existing file is only
    replaced once the new content is complete; on failure the temporary file
    is removed and ``path`` is left as it was.
    """
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise ShapeFileError(f"output folder does not exist: {directory}")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=directory)
    os.close(fd)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename (see :func:`atomic_output`)."""
    with atomic_output(path) as tmp:
        with open(tmp, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())


def write_indices(path: str | os.PathLike, indices: Iterable[int]) -> None:
    """Write one 0-based integer per line (atomically)."""
    write_text_atomic(path, "".join(f"{int(i)}\n" for i in indices))


def read_indices(path: str | os.PathLike) -> np.ndarray:
    """Read one integer per line (blank lines and ``#`` comments ignored)."""
    path = Path(path)
    if not path.exists():
        raise ShapeFileError(f"file not found: {path}")
    values = []
    for k, line in enumerate(path.read_text().splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        try:
            values.append([int(tok) for tok in line.split()])
        except ValueError:
            raise ShapeFileError(f"{path}:{k}: expected integers, got '{line[:40]}'") from None
    if not values:
        return np.zeros(0, dtype=np.int64)
    widths = {len(v) for v in values}
    if len(widths) != 1:
        raise ShapeFileError(f"{path}: rows have different numbers of columns")
    arr = np.asarray(values, dtype=np.int64)
    return arr[:, 0] if arr.shape[1] == 1 else arr


def dumps_json(obj) -> str:
    """Strict JSON: numpy scalars and arrays become plain Python, NaN and inf become null."""

    def clean(o):
        if isinstance(o, dict):
            return {str(k): clean(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [clean(v) for v in o]
        if isinstance(o, np.ndarray):
            return clean(o.tolist())
        if isinstance(o, (np.integer,)):
            return int(o)
        if isinstance(o, (float, np.floating)):
            return float(o) if np.isfinite(o) else None
        if isinstance(o, (np.bool_,)):
            return bool(o)
        if isinstance(o, Path):
            return str(o)
        return o

    return json.dumps(clean(obj), allow_nan=False)
