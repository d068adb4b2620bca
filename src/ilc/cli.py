"""Command-line interface: a thin layer over ilc's public API.

Every command prints a one-line message on stderr and exits with code 2 on bad
input; results are written atomically (temporary file, then rename).
"""

from __future__ import annotations

import os
import sys
import time
from contextlib import contextmanager
from dataclasses import fields, replace
from pathlib import Path
from typing import Optional

import numpy as np
import typer

from .errors import IlcError

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="ilc: intrinsic landmarks and dense correspondence between non-rigid 3D shapes.",
)


@app.callback()
def _root(
    ctx: typer.Context,
    threads: int = typer.Option(
        1, "--threads", min=0, envvar="ILC_THREADS",
        help="BLAS / OpenMP threads for the command (0: the libraries' own default). One was 1.5-3.5x "
             "faster than the default on the 2-core machine measured (benchmarks/threads.py).",
    ),
):
    """ilc: intrinsic landmarks and dense correspondence between non-rigid 3D shapes."""
    if threads > 0:
        try:
            ctx.call_on_close(_limit_threads(threads))
        except Exception as exc:  # noqa: BLE001 - a library threadpoolctl cannot drive: run unlimited, say so
            typer.echo(f"ilc: note: could not limit threads ({type(exc).__name__}); running with the defaults", err=True)


def _limit_threads(n: int):
    """Limit every BLAS / OpenMP pool of the process to ``n`` threads; returns the undo.

    Why one by default: measured on the shipped pair and a TOSCA_r pair (2-core machine), the
    default pipeline and --turbo took 1.5-3.5x as long with the libraries' own thread counts
    (``benchmarks/threads.py``, ``benchmarks/results/threads.txt``). numpy's and scipy's wheels
    each bring an OpenBLAS with a thread per core, and ilc's dense products are many and small
    (functional maps, ZoomOut steps on samples); which waits cost the time was not measured.
    """
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=n).restore_original_limits


def _fail(message: str, code: int = 2):
    typer.echo(f"ilc: error: {message}", err=True)
    raise typer.Exit(code)


@contextmanager
def _errors():
    """Turn every failure into one line on stderr and a non-zero exit."""
    try:
        yield
    except typer.Exit:
        raise
    except IlcError as exc:
        _fail(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
    except MemoryError:
        _fail("out of memory (try a smaller mesh)", 1)
    except KeyboardInterrupt:
        _fail("interrupted", 130)
    except Exception as exc:  # a bug, not bad input: still one line, traceback on request
        if os.environ.get("ILC_DEBUG"):
            raise
        _fail(f"internal error: {type(exc).__name__}: {exc} (set ILC_DEBUG=1 for a traceback)", 1)


class Progress:
    """Stage progress on stderr (tqdm), only on a terminal and when not quiet."""

    def __init__(self, stages: list[str], enabled: bool):
        self.bar = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=len(stages), file=sys.stderr, leave=False, bar_format="{desc} {bar} {n}/{total}")

    def stage(self, name: str):
        if self.bar is not None:
            self.bar.set_description_str(name)
            self.bar.update(1)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def _load(path: Path, component: str):
    from .shape import Shape

    return Shape.from_file(path, component=component)


def _note_cleanup(shape, quiet: bool):
    if shape.cleanup.changed and not quiet:
        typer.echo(f"ilc: note: {shape.name}: {shape.cleanup.describe()}", err=True)


#: meshes above this many vertices get the hint to use --coarse (the default: every step at full size)
LARGE_MESH_VERTICES = 20_000


def _note_large(source, target):
    n = max(source.n_vertices, target.n_vertices)
    if n > LARGE_MESH_VERTICES:
        typer.echo(f"ilc: note: {n} vertices: every step runs at full resolution; --coarse (or --coarse "
                   "--fast) chooses the map on decimated copies and is much faster on meshes this size",
                   err=True)


def _note_close_call(corr, pipeline: str):
    """Say where the choice was a close call (:func:`ilc.pipeline.close_call`: a rival map within
    5 % of the kept one's score sends more than 20 % of the vertices elsewhere). On turbo's
    full-list maps (before its second fit, ``*.turbo_close.jsonl``) it flagged 13 of 300 FAUST_r
    and 16 of 284 TOSCA_r pairs (mean error x100 6.0 / 5.7 against 2.1 / 3.1 for the others); the
    accurate pipeline's maps of those pairs were better by > 0.5 in 7 of the 29 and worse in 3."""
    from .pipeline import close_rivals

    rivals = close_rivals(corr)
    if not rivals:
        return
    rival = max(a["disagreement"] for a in rivals)
    hint = "" if pipeline == "accurate" else ("; --accurate makes the choice at full resolution (--escalate "
                                              "does so only on such pairs)")
    typer.echo(f"ilc: note: a close call: another map scored almost as well and sends up to {100 * rival:.0f} % "
               f"of the vertices elsewhere (see --json: alternatives){hint}", err=True)


def _note_not_decimated(shapes, config, quiet: bool):
    """Where the map is chosen on decimated copies: say which mesh large enough to be decimated could
    not be (it was used whole)."""
    from .multires import decimated_copy, wants_coarse_copy

    if quiet:
        return
    for shape in shapes:
        if wants_coarse_copy(shape, config) and decimated_copy(shape, config) is shape:
            typer.echo(f"ilc: note: {shape.name}: the decimation failed; the map was chosen on the full mesh "
                       f"({shape.n_vertices} vertices)", err=True)


@app.command()
def landmarks(
    shape_path: Path = typer.Argument(..., metavar="SHAPE", help="Mesh file (.off .obj .ply .stl)."),
    n: int = typer.Option(5, "-n", "--n", min=1, help="Number of landmarks."),
    seed: int = typer.Option(0, "--seed", help="Random seed; same seed, same landmarks."),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="Write landmark vertex indices (0-based, one per line)."),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="No progress, no table."),
    starts: int = typer.Option(10, "--starts", min=1, help="Karcher-mean starts."),
    p: int = typer.Option(2, "--p", min=1, max=2, help="2: Karcher means, 1: geometric medians."),
    component: str = typer.Option("largest", "--component", help="Several connected components: 'largest' keeps the largest, 'error' refuses."),
    render: Optional[Path] = typer.Option(None, "--render", help="Write a PNG: the shape with its landmarks and Karcher means."),
    html: Optional[Path] = typer.Option(None, "--html", help="Write a self-contained interactive HTML page."),
):
    """Ordered intrinsic landmarks of one shape (farthest points from its Karcher means)."""
    with _errors():
        from .io import dumps_json, write_indices
        from .landmarks import ordered_landmarks

        if output is not None and output.exists() and output.is_dir():
            _fail(f"output is a directory: {output}")
        prog = Progress(["reading", "landmarks"], enabled=not (quiet or json_out))
        t0 = time.perf_counter()
        prog.stage("reading")
        shape = _load(shape_path, component)
        t_read = time.perf_counter() - t0
        prog.stage("Karcher means + landmarks")
        t1 = time.perf_counter()
        lm = ordered_landmarks(shape, n=n, seed=seed, n_starts=starts, p=p)
        t_lm = time.perf_counter() - t1
        prog.close()
        idx = shape.input_index[lm.indices]
        if output is not None:
            write_indices(output, idx)
        pictures = _landmark_pictures(shape, lm, render, html)
        if json_out:
            k = lm.karcher
            typer.echo(
                dumps_json(
                    {
                        "shape": str(shape_path),
                        "landmarks": idx,
                        "scores": lm.scores,
                        "margins": lm.margins,
                        "order_margins": lm.order_margins,
                        "karcher_means": shape.input_index[k.vertices],
                        "karcher_energies": k.energies,
                        "karcher_counts": k.counts,
                        "karcher_weights": lm.mean_weights,
                        "n_vertices": int(len(shape.input_index) + shape.cleanup.dropped_vertices),
                        "n_vertices_used": shape.n_vertices,
                        "cleanup": shape.cleanup.as_dict(),
                        "seed": seed,
                        "seconds": t_read + t_lm,
                        "timings": {"read": t_read, "landmarks": t_lm},
                        "output": str(output) if output else None,
                        "pictures": pictures,
                    }
                )
            )
            return
        _note_cleanup(shape, quiet)
        if quiet:
            return
        typer.echo(f"{shape.name}: {shape.n_vertices} vertices, {len(lm.karcher)} Karcher minima, {t_lm:.2f} s")
        typer.echo(f"{'rank':>4} {'vertex':>8} {'score':>9} {'margin':>7}")
        for r, (v, s, m) in enumerate(zip(idx, lm.scores, lm.margins)):
            typer.echo(f"{r:>4} {int(v):>8} {s:>9.4f} {m:>7.3f}")
        for path in [output, *pictures]:
            if path is not None:
                typer.echo(f"wrote {path}")


def match_config(energy: str = "auto", *, no_repair: bool = False, fast: bool = False, one_way: bool = False,
                 coarse: bool = False, turbo: bool = False, accurate: bool = False, no_smooth: bool = False,
                 escalate: bool = False):
    """The :class:`ilc.pipeline.PipelineConfig` of ``ilc match`` with these options.

    Without options: :data:`ilc.pipeline.TURBO`, the most accurate setting that is at least 5x
    faster than pyFM's full-resolution ZoomOut (issue 3's rule for the command's default).
    ``--accurate`` is the library's default ``PipelineConfig()``, every choice at full
    resolution (more accurate, slower than pyFM); ``--fast`` and ``--coarse`` are variants of it
    and imply it: ``--fast`` is :data:`ilc.pipeline.FAST`, ``--coarse`` sets ``coarse_vertices``
    to :data:`ilc.pipeline.COARSE_VERTICES`, both together :data:`ilc.pipeline.COARSE_FAST`.
    ``--turbo`` names the default and wins over ``--fast`` and ``--coarse``. ``--one-way``
    turns the reverse check off and ``--no-repair`` the symmetric swaps, the repair round and
    turbo's second fit of the chosen map (``reorient_landmarks``), in every case; ``--no-smooth``
    the final map's smoothing (``smooth_iterations``). ``--escalate`` sets ``escalate`` to
    ``--accurate``'s settings with the same ``--energy``, ``--no-repair``, ``--one-way`` and
    ``--no-smooth``.
    """
    from .pipeline import COARSE_FAST, COARSE_VERTICES, FAST, TURBO, PipelineConfig

    config = PipelineConfig() if energy == "auto" else PipelineConfig(energy_form=energy, product_gate=None)
    if no_repair:
        config.relocate_swaps, config.repair_rounds = False, 0
    if pipeline_name(fast=fast, coarse=coarse, turbo=turbo, accurate=accurate) == "turbo":
        config = replace(config, **TURBO)
        if no_repair:
            config.reorient_landmarks = 0.0
    elif fast:
        config = replace(config, **(COARSE_FAST if coarse else FAST))
    elif coarse:
        config.coarse_vertices = COARSE_VERTICES
    if one_way:
        config.reverse_check = False
    if no_smooth:
        config.smooth_iterations = 0
    if escalate:
        again = match_config(energy, no_repair=no_repair, one_way=one_way, accurate=True, no_smooth=no_smooth)
        config.escalate = {f.name: getattr(again, f.name) for f in fields(again)}
    return config


def pipeline_name(*, fast: bool = False, coarse: bool = False, turbo: bool = False, accurate: bool = False) -> str:
    """Which setting :func:`match_config` picks: "turbo", "accurate", "fast", "coarse" or "coarse-fast"."""
    if turbo or not (accurate or fast or coarse):
        return "turbo"
    return {(True, True): "coarse-fast", (True, False): "fast", (False, True): "coarse"}.get((fast, coarse), "accurate")


@app.command()
def match(
    source_path: Path = typer.Argument(..., metavar="SOURCE", help="Source mesh."),
    target_path: Path = typer.Argument(..., metavar="TARGET", help="Target mesh."),
    method: str = typer.Option(
        "zoomout", "--method", help="Refinement: zoomout, fast_zoomout, icp, fmap, hkm. icp, fmap and hkm run at "
        "full resolution (with the default's other settings; add --accurate for the full pipeline's, as benchmarked)."),
    landmarks_opt: str = typer.Option(
        "auto", "--landmarks", help="auto (match + verify), none, rank, or a FILE of 'source target' index pairs."
    ),
    output: Optional[Path] = typer.Option(None, "-o", "--output", help="Write the map: one 0-based target index per source vertex."),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="No progress, no summary."),
    seed: int = typer.Option(0, "--seed", help="Random seed."),
    component: str = typer.Option("largest", "--component", help="'largest' or 'error' for meshes with several components."),
    render: Optional[Path] = typer.Option(None, "--render", help="Write a PNG: both shapes, matched landmarks, colours carried through the map."),
    html: Optional[Path] = typer.Option(None, "--html", help="Write a self-contained interactive HTML page."),
    no_repair: bool = typer.Option(
        False, "--no-repair", help="Skip the symmetric-swap hypotheses, the repair round and turbo's second fit of the chosen "
        "map: faster, more limb swaps left."
    ),
    no_smooth: bool = typer.Option(
        False, "--no-smooth", help="Return the map as the spectral nearest neighbours give it, without the final "
        "smoothing (which moves each image at most a few edges; with turbo it lowered the error of every TOSCA_r map)."
    ),
    accurate: bool = typer.Option(
        False, "--accurate", help="Every choice at full resolution (the library's default PipelineConfig()): "
        "the most accurate setting (full lists FAUST_r 1.57 / TOSCA_r 2.45, against the "
        "default's 1.93 / 2.72), "
        "about 7-14 s on a 5k pair, slower than pyFM (0.7x its speed).",
    ),
    fast: bool = typer.Option(
        False, "--fast", help="--accurate without the polish and the reverse check, with sampled refinement "
        "iterations and duplicate contenders refined once: about a third of its time, less accurate. With "
        "--coarse: the same on copies decimated to ~1000 vertices, with the reverse check kept where the "
        "forward map scores above 0.75 (~2.5-2.9x pyFM's speed; FAUST_r 1.74 / TOSCA_r 3.30).",
    ),
    one_way: bool = typer.Option(
        False, "--one-way", help="Skip the reverse check (the pipeline run target -> source too, its map kept "
        "where it scores clearly lower; only where the forward map scores high or its choice was close, "
        "with --accurate where it scores above 0.45): faster, less accurate on hard pairs.",
    ),
    coarse: bool = typer.Option(
        False, "--coarse", help="--accurate with every choice made on copies decimated to ~1500 vertices, the "
        "map then refined on the full meshes (ZoomOut methods): 1.4-2.7x faster than --accurate, less "
        "accurate on the benchmarks (FAUST_r 1.93 / TOSCA_r 3.25 against --accurate's 1.76 / 2.49, both before "
        "the final smoothing).",
    ),
    turbo: bool = typer.Option(
        False, "--turbo", help="The default, named (wins over --fast and --coarse): copies of ~700 vertices that "
        "carry the full meshes' eigenpairs, no repair round, the reverse check only where the map scores "
        "high or the choice was close, the chosen map fitted again with the landmarks' orientation and "
        "refined to 130 eigenfunctions on the full meshes, a tie with the body turned round settled by "
        "curvature, a rival that puts one limb right kept where it keeps distances clearly better, the final "
        "map smoothed: ~5x pyFM's speed (median of ten pairs: FAUST_r 5.5x, TOSCA_r 5.4x), full lists "
        "FAUST_r 1.93 / TOSCA_r 2.72 (pyFM 6.62 / 5.21 on every third pair).",
    ),
    escalate: bool = typer.Option(
        False, "--escalate", help="Where the choice was a close call (a rival map within 5 % of the kept one's "
        "score sends > 20 % of the vertices elsewhere), compute the pair again with --accurate and return that "
        "map (JSON: escalated). Not with --accurate.",
    ),
    energy: str = typer.Option(
        "auto", "--energy",
        help="Verification energy: auto (default: the sum, or the product where the shapes differ in parts), "
        "sum (everywhere; best on humans) or product (everywhere; better on animals).",
    ),
):
    """Dense point-to-point map from SOURCE to TARGET.

    By default the turbo setting (the map chosen on small copies, ~5x pyFM's speed on 5k-vertex pairs); --accurate makes every choice at full resolution (more accurate, slower).
    """
    with _errors():
        from .io import dumps_json, read_indices, write_indices
        from .pipeline import ENERGY_KEYS, METHODS, REVERSIBLE, close_call, correspond

        if method not in METHODS:
            _fail(f"unknown method '{method}' (choose from {', '.join(METHODS)})")
        if accurate and turbo:
            _fail("--accurate and --turbo are two different pipelines: choose one")
        pipeline = pipeline_name(fast=fast, coarse=coarse, turbo=turbo, accurate=accurate)
        if escalate and pipeline == "accurate":
            _fail("--escalate computes close calls again with --accurate: use it with another pipeline "
                  "(the default, --fast or --coarse)")
        if output is not None and output.exists() and output.is_dir():
            _fail(f"output is a directory: {output}")
        prog = Progress(["reading", "map"], enabled=not (quiet or json_out))
        t0 = time.perf_counter()
        prog.stage("reading")
        source = _load(source_path, component)
        target = _load(target_path, component)
        t_read = time.perf_counter() - t0
        lm = landmarks_opt
        if lm not in ("auto", "none", "rank"):
            pairs = read_indices(Path(lm))
            if pairs.ndim != 2 or pairs.shape[1] != 2:
                _fail(f"{lm}: expected two integers per line (source vertex, target vertex)")
            # file indices -> indices of the kept meshes
            lm = _to_internal_pairs(pairs, source, target, lm)
        # the methods --coarse helps, where the pipeline runs at full resolution
        if pipeline in ("accurate", "fast") and not (quiet or json_out) and method in REVERSIBLE:
            _note_large(source, target)
        prog.stage("landmarks, verification, refinement")
        if energy not in ("auto", "sum", "product"):
            _fail(f"unknown energy '{energy}' (choose from auto, sum, product)")
        config = match_config(energy, no_repair=no_repair, fast=fast, one_way=one_way, coarse=coarse, turbo=turbo,
                              accurate=accurate, no_smooth=no_smooth, escalate=escalate)
        corr = correspond(source, target, method=method, landmarks=lm, seed=seed, config=config)
        prog.close()
        point_map = target.input_index[corr.point_map]
        pairs_out = np.stack(
            [source.input_index[corr.landmark_pairs[:, 0]], target.input_index[corr.landmark_pairs[:, 1]]], axis=1
        ) if len(corr.landmark_pairs) else np.zeros((0, 2), dtype=np.int64)
        if output is not None:
            write_indices(output, _full_map(point_map, source))
        pictures = _match_pictures(source, target, corr, render, html)
        timings = {"read": t_read, **corr.timings}
        if json_out:
            typer.echo(
                dumps_json(
                    {
                        "source": str(source_path),
                        "target": str(target_path),
                        "method": method,
                        "pipeline": pipeline,
                        "landmark_pairs": pairs_out,
                        "pair_confidence": corr.pair_confidence,
                        "confidence": corr.confidence,
                        "hypothesis": corr.hypothesis,
                        "direction": corr.direction,
                        "reverse": corr.reverse,
                        "resolution": corr.resolution,
                        "repairs": corr.repairs,
                        "energy": corr.energy,
                        "energy_form": corr.energy_form,
                        "hypotheses": [
                            {k: h[k] for k in ("name", *ENERGY_KEYS)} for h in corr.hypotheses
                        ],
                        "score": corr.score,
                        "alternatives": corr.alternatives,
                        "close_call": close_call(corr),
                        "escalated": corr.escalated,
                        "n_source_vertices": source.n_vertices,
                        "n_target_vertices": target.n_vertices,
                        "seconds": sum(timings.values()),
                        "timings": timings,
                        "output": str(output) if output else None,
                        "pictures": pictures,
                    }
                )
            )
            return
        _note_cleanup(source, quiet)
        _note_cleanup(target, quiet)
        _note_not_decimated((source, target), config, quiet)
        if quiet:
            return
        if corr.escalated:
            typer.echo("ilc: note: the first run's choice was a close call: the pair was computed again with "
                       "--accurate (--escalate)", err=True)
        _note_close_call(corr, "accurate" if corr.escalated else pipeline)
        typer.echo(
            f"{source.name} -> {target.name}: {method} "
            f"({pipeline}), hypothesis '{corr.hypothesis}'"
            + (f" repaired ({', '.join(corr.repairs)})" if corr.repairs else "") + " "
            f"(distortion {corr.energy['distortion']:.3f}, flipped {corr.energy['flipped']:.2f}, "
            f"uncovered {corr.energy['uncovered']:.2f}), "
            f"{sum(timings.values()):.2f} s"
        )
        for (a, b), c in zip(pairs_out, corr.pair_confidence):
            typer.echo(f"  landmark {int(a):>6} -> {int(b):>6}  confidence {c:.2f}")
        for path in [output, *pictures]:
            if path is not None:
                typer.echo(f"wrote {path}")


def _landmark_pictures(shape, lm, render: Optional[Path], html: Optional[Path]) -> list:
    out = []
    if render is not None:
        from .render import render_landmarks

        out.append(str(render_landmarks(shape, lm, path=render, title=shape.name).path))
    if html is not None:
        from .viewer import html_landmarks

        out.append(str(html_landmarks(shape, lm, path=html, title=shape.name)))
    return out


def _match_pictures(source, target, corr, render: Optional[Path], html: Optional[Path]) -> list:
    out = []
    title = f"{source.name} -> {target.name}"
    pairs = corr.landmark_pairs if len(corr.landmark_pairs) else None
    if render is not None:
        from .render import render_match

        out.append(str(render_match(source, target, corr.point_map, pairs, path=render, title=title).path))
    if html is not None:
        from .viewer import html_match

        out.append(str(html_match(source, target, corr.point_map, pairs, path=html, title=title)))
    return out


def _to_internal_pairs(pairs, source, target, name):
    """Map (source, target) file indices to the indices of the kept meshes."""
    from .cli_view import to_shape_indices

    return np.stack(
        [
            to_shape_indices(source, pairs[:, 0], "source landmark", Path(name)),
            to_shape_indices(target, pairs[:, 1], "target landmark", Path(name)),
        ],
        axis=1,
    )


def _full_map(point_map, source):
    """The map on every vertex of the source file (-1 for vertices that were dropped)."""
    full = np.full(source.n_vertices + source.cleanup.dropped_vertices, -1, dtype=np.int64)
    full[source.input_index] = point_map
    return full


@app.command()
def demo(
    out: Path = typer.Option(Path("ilc-demo"), "--out", help="Folder for the results."),
    quiet: bool = typer.Option(False, "-q", "--quiet", help="Print only where the results are."),
    accurate: bool = typer.Option(False, "--accurate", help="The full-resolution pipeline (as ilc match --accurate)."),
):
    """Run ilc on the two FAUST_r shapes shipped with it and write pictures, a page and the error."""
    with _errors():
        from .datasets import example_collection
        from .evaluation import GroundTruthDistances, is_flipped
        from .io import dumps_json, write_indices, write_text_atomic
        from .landmarks import ordered_landmarks
        from .pipeline import correspond
        from .render import plot_error_curve, render_landmarks, render_match
        from .viewer import html_match

        col = example_collection()
        a, b = col.pairs()[0]
        if out.exists() and not out.is_dir():
            _fail(f"--out must be a folder: {out}")
        out.mkdir(parents=True, exist_ok=True)
        stages = ["landmarks", "map", "pictures", "error"]
        prog = Progress(stages, enabled=not quiet)
        summary: dict = {"source": a, "target": b, "files": []}

        def wrote(path):
            summary["files"].append(str(path))

        prog.stage("landmarks on both shapes")
        t0 = time.perf_counter()
        shapes = {n: col.shape(n) for n in (a, b)}
        lms = {}
        for name, shape in shapes.items():
            lms[name] = ordered_landmarks(shape)
            write_indices(out / f"{name}.landmarks.txt", shape.input_index[lms[name].indices])
            wrote(out / f"{name}.landmarks.txt")
        t_lm = time.perf_counter() - t0
        prog.stage("matching, verification, dense map")
        corr = correspond(shapes[a], shapes[b], config=match_config(accurate=accurate))
        write_indices(out / "map.txt", corr.point_map)
        wrote(out / "map.txt")
        prog.stage("pictures")
        for name, shape in shapes.items():
            wrote(render_landmarks(shape, lms[name], path=out / f"{name}.landmarks.png", title=f"{name}: landmarks").path)
        pairs = corr.landmark_pairs if len(corr.landmark_pairs) else None
        wrote(render_match(shapes[a], shapes[b], corr.point_map, pairs, path=out / "map.png",
                           title=f"{a} -> {b}: colours carried through the map").path)
        wrote(render_match(shapes[a], shapes[b], corr.point_map, pairs, path=out / "map_checker.png", mode="checker",
                           title=f"{a} -> {b}: checkerboard carried through the map").path)
        wrote(html_match(shapes[a], shapes[b], corr.point_map, pairs, path=out / "map.html", title=f"{a} -> {b}"))
        prog.stage("error against the ground truth")
        import tempfile

        vts_a, vts_b = col.correspondence(a), col.correspondence(b)
        with tempfile.TemporaryDirectory() as tmp:
            gt = GroundTruthDistances(shapes[b], vts_b, f"example-{b}", cache_dir=tmp)
            errors = gt.errors(corr.point_map[vts_a])
            flipped = is_flipped(corr.point_map, vts_a, col.correspondence(b, symmetric=True), gt)
        wrote(plot_error_curve({f"ilc ({corr.method}, landmarks: {corr.hypothesis})": errors},
                               out / "error_curve.png", title=f"{a} -> {b}"))
        prog.close()
        summary.update(
            landmarks={n: shapes[n].input_index[lm.indices] for n, lm in lms.items()},
            landmark_pairs=corr.landmark_pairs,
            pair_confidence=corr.pair_confidence,
            hypothesis=corr.hypothesis,
            mean_error_x100=100 * float(errors.mean()),
            flipped=flipped,
            pipeline=pipeline_name(accurate=accurate),
            seconds={"landmarks": t_lm, **corr.timings},
        )
        write_text_atomic(out / "summary.json", dumps_json(summary) + "\n")
        wrote(out / "summary.json")
        if not quiet:
            typer.echo(f"{a} -> {b}: mean geodesic error x100 = {100 * errors.mean():.2f} "
                       f"(ground truth shipped with the example), hypothesis '{corr.hypothesis}', "
                       f"map in {sum(corr.timings.values()):.1f} s")
            for f in summary["files"]:
                typer.echo(f"  {f}")
        typer.echo(f"results in {out.resolve()}/")


from .cli_view import register as _register_view  # noqa: E402

_register_view(app, errors=_errors)


def main():  # console-script entry point
    app()


if __name__ == "__main__":
    main()
