"""``ilc view``: look at landmarks on a shape, or at a map between two shapes.

::

    ilc view SHAPE [--landmarks FILE] [--karcher FILE] [--html OUT.html] [--png OUT.png] [--up x|y|z]
    ilc view SOURCE TARGET --map MAP [--landmarks PAIRS] [--mode xyz|checker]
             [--html OUT.html] [--png OUT.png] [--up x|y|z]

Index files hold 0-based vertex indices of the mesh files as written (what
``ilc landmarks -o`` writes), one per line; ``MAP`` holds one target index
per source vertex; ``PAIRS`` two columns (source vertex, target vertex).
Without ``--html`` / ``--png`` a polyscope window opens (a display is
needed). Bad input raises :class:`ilc.errors.IlcError` subclasses with
one-line messages.
"""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import numpy as np
import typer

from .errors import InvalidArgumentError, ShapeFileError


def _inverse_index(shape) -> np.ndarray:
    """File vertex index -> used vertex index (-1 for vertices validation dropped)."""
    n_file = int(shape.n_vertices + shape.cleanup.dropped_vertices)
    inv = np.full(n_file, -1, dtype=np.int64)
    inv[np.asarray(shape.input_index)] = np.arange(shape.n_vertices)
    return inv


def to_shape_indices(shape, file_indices, what: str, source: Path | None = None) -> np.ndarray:
    """Map 0-based vertex indices of the mesh file to indices into ``shape.vertices``.

    Raises
    ------
    InvalidArgumentError
        An index outside the file's vertices, or one of a vertex that validation dropped.
    """
    idx = np.asarray(file_indices, dtype=np.int64).reshape(-1)
    inv = _inverse_index(shape)
    where = f" in {source}" if source is not None else ""
    bad = (idx < 0) | (idx >= len(inv))
    if bad.any():
        i = int(np.argmax(bad))
        raise InvalidArgumentError(
            f"{what} index {int(idx[i])}{where} (entry {i + 1}) is out of range: "
            f"{shape.name} has {len(inv)} vertices (0..{len(inv) - 1})"
        )
    out = inv[idx]
    dropped = out < 0
    if dropped.any():
        i = int(np.argmax(dropped))
        raise InvalidArgumentError(
            f"{what} index {int(idx[i])}{where} refers to a vertex of {shape.name} that was dropped "
            f"({shape.cleanup.describe()})"
        )
    return out


def read_map(path: Path, source, target) -> np.ndarray:
    """Read a dense map file (one 0-based target index per source vertex) into shape indices."""
    from .io import read_indices

    path = Path(path)
    if path.is_dir():
        raise ShapeFileError(f"expected a map file, got a directory: {path}")
    pm = read_indices(path)
    if pm.ndim != 1:
        raise ShapeFileError(f"{path}: a map has one target index per line, found {pm.shape[1]} columns")
    n_file = int(source.n_vertices + source.cleanup.dropped_vertices)
    if len(pm) == n_file:
        pm = pm[np.asarray(source.input_index)]
    elif len(pm) != source.n_vertices:
        raise InvalidArgumentError(
            f"{path} has {len(pm)} entries but {source.name} has {n_file} vertices "
            "(a map has one target index per source vertex)"
        )
    return to_shape_indices(target, pm, "map", path)


def _read_index_file(path: Path, what: str):
    from .io import read_indices

    path = Path(path)
    if path.is_dir():
        raise ShapeFileError(f"expected a {what} file, got a directory: {path}")
    return read_indices(path)


def _check_output(path: Optional[Path], suffixes: tuple[str, ...], flag: str):
    if path is None:
        return
    if path.exists() and path.is_dir():
        raise ShapeFileError(f"{flag} output is a directory: {path}")
    if path.suffix.lower() not in suffixes:
        raise InvalidArgumentError(f"{flag} expects a file ending in {' or '.join(suffixes)}, got {path.name}")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise ShapeFileError(f"output folder does not exist: {parent}")


def view_command(
    shapes: List[Path],
    landmarks: Optional[Path] = None,
    karcher: Optional[Path] = None,
    map_path: Optional[Path] = None,
    html: Optional[Path] = None,
    png: Optional[Path] = None,
    mode: str = "xyz",
    title: Optional[str] = None,
    component: str = "largest",
    up: Optional[str] = None,
    echo=print,
) -> None:
    """The body of ``ilc view`` (usable without typer)."""
    from . import render, viewer
    from .shape import Shape

    if not shapes or len(shapes) > 2:
        raise InvalidArgumentError(f"ilc view takes one shape, or a source and a target with --map (got {len(shapes)} paths)")
    if mode not in render.MODES:
        raise InvalidArgumentError(f"--mode must be one of {', '.join(render.MODES)}, got {mode!r}")
    if up is not None and up.lower() not in ("x", "y", "z"):
        raise InvalidArgumentError(f"--up must be x, y or z, got {up!r}")
    _check_output(html, (".html", ".htm"), "--html")
    _check_output(png, (".png",), "--png")
    if len(shapes) == 1:
        if map_path is not None:
            raise InvalidArgumentError("--map needs two shapes: ilc view SOURCE TARGET --map MAP")
        shape = Shape.from_file(shapes[0], component=component)
        lm = np.zeros(0, dtype=np.int64)
        km = np.zeros(0, dtype=np.int64)
        if landmarks is not None:
            raw = _read_index_file(landmarks, "landmarks")
            if raw.ndim != 1:
                raise ShapeFileError(f"{landmarks}: expected one landmark index per line, found {raw.shape[1]} columns")
            lm = to_shape_indices(shape, raw, "landmark", landmarks)
        if karcher is not None:
            raw = _read_index_file(karcher, "Karcher means")
            if raw.ndim != 1:
                raise ShapeFileError(f"{karcher}: expected one vertex index per line, found {raw.shape[1]} columns")
            km = to_shape_indices(shape, raw, "Karcher mean", karcher)
        axes = render.shape_axes(shape.vertices, up=up)
        if html is None and png is None:
            viewer.view_interactive(shape, landmarks=lm, karcher_means=km)
            return
        if html is not None:
            viewer.html_landmarks(shape, lm, km, html, title=title, axes=axes)
            echo(f"wrote {html}")
        if png is not None:
            res = render.render_landmarks(shape, lm, km, png, title=title or f"{shape.name}: landmarks", axes=axes)
            echo(f"wrote {png} ({res.backend})")
        return

    if karcher is not None:
        raise InvalidArgumentError("--karcher is for a single shape")
    if map_path is None:
        raise InvalidArgumentError("two shapes need a map: ilc view SOURCE TARGET --map MAP")
    source = Shape.from_file(shapes[0], component=component)
    target = Shape.from_file(shapes[1], component=component)
    pm = read_map(map_path, source, target)
    pairs = np.zeros((0, 2), dtype=np.int64)
    if landmarks is not None:
        raw = _read_index_file(landmarks, "landmark pairs")
        if raw.size and (raw.ndim != 2 or raw.shape[1] != 2):
            raise ShapeFileError(
                f"{landmarks}: with two shapes, --landmarks holds pairs: two columns (source vertex, target vertex) a line"
            )
        if raw.size:
            pairs = np.c_[to_shape_indices(source, raw[:, 0], "source landmark", landmarks),
                          to_shape_indices(target, raw[:, 1], "target landmark", landmarks)]
    axes = render.shape_axes(source.vertices, up=up)
    if html is None and png is None:
        viewer.view_interactive(source, target, point_map=pm, landmark_pairs=pairs, mode=mode, axes=axes)
        return
    if html is not None:
        viewer.html_match(source, target, pm, pairs, html, mode=mode, title=title, axes=axes)
        echo(f"wrote {html}")
    if png is not None:
        res = render.render_match(source, target, pm, pairs, png, mode=mode, axes=axes,
                                  title=title or f"map {source.name} \u2192 {target.name}")
        echo(f"wrote {png} ({res.backend})")


def register(app: typer.Typer, errors=None) -> None:
    """Add the ``view`` command to ``app``.

    Parameters
    ----------
    app : typer.Typer
    errors : callable returning a context manager, optional
        Wraps the command body (e.g. the CLI's one-line error handler). Without
        it, :class:`ilc.errors.IlcError` propagates.
    """

    @app.command("view")
    def view(
        shapes: List[Path] = typer.Argument(..., metavar="SHAPE [TARGET]",
                                            help="One mesh, or a source and a target mesh (.off .obj .ply .stl)."),
        landmarks: Optional[Path] = typer.Option(None, "--landmarks", "-l",
                                                 help="One shape: landmark indices, one per line (as `ilc landmarks -o` writes). "
                                                      "Two shapes: pairs, 'source target' a line."),
        karcher: Optional[Path] = typer.Option(None, "--karcher", help="Karcher mean vertex indices, one per line (one shape)."),
        map_path: Optional[Path] = typer.Option(None, "--map", "-m",
                                                help="Dense map: one 0-based target vertex per source vertex, a line."),
        html: Optional[Path] = typer.Option(None, "--html", help="Write a self-contained interactive HTML page instead of opening a window."),
        png: Optional[Path] = typer.Option(None, "--png", help="Write a PNG picture instead of opening a window."),
        mode: str = typer.Option("xyz", "--mode", help="Map colouring: 'xyz' (position colours) or 'checker'."),
        title: Optional[str] = typer.Option(None, "--title", help="Title of the page or picture."),
        component: str = typer.Option("largest", "--component", help="Several connected components: 'largest' or 'error'."),
        up: Optional[str] = typer.Option(None, "--up", help="Up axis of the data (x, y or z); default: y unless y is the thinnest extent, then z."),
    ):
        """Look at landmarks on a shape, or at a map between two shapes (window, --html page or --png picture)."""
        if errors is None:
            view_command(shapes, landmarks, karcher, map_path, html, png, mode, title, component, up, echo=typer.echo)
        else:
            with errors():
                view_command(shapes, landmarks, karcher, map_path, html, png, mode, title, component, up,
                             echo=typer.echo)
