"""The HTML viewer (self-contained, small, really drawn by WebGL), the polyscope window guard and `ilc view`."""

from __future__ import annotations

import base64
import json
import re
import shutil
import subprocess
from contextlib import contextmanager

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from ilc import render, viewer
from ilc.cli_view import register
from ilc.errors import IlcError, InvalidArgumentError, ShapeFileError

MB = 1024 * 1024


@pytest.fixture(scope="module")
def pair():
    from scipy.spatial import cKDTree

    from ilc.datasets import example_collection
    from ilc.landmarks import ordered_landmarks

    col = example_collection()
    a, b = col.shape("tr_reg_000"), col.shape("tr_reg_001")
    va, vb = col.correspondence("tr_reg_000"), col.correspondence("tr_reg_001")
    gt = vb[cKDTree(a.vertices[va]).query(a.vertices)[1]]
    lm = ordered_landmarks(a)
    return {"a": a, "b": b, "gt": gt, "lm": lm, "pairs": np.c_[lm.indices, gt[lm.indices]],
            "paths": (col.mesh_path("tr_reg_000"), col.mesh_path("tr_reg_001"))}


def _data(path) -> dict:
    text = path.read_text()
    m = re.search(r'<script type="application/json" id="ilc-data">(.*?)</script>', text, re.S)
    assert m, "no embedded data block"
    return json.loads(m.group(1))


def _decode(b64, dtype, width):
    return np.frombuffer(base64.b64decode(b64), dtype=dtype).reshape(-1, width)


# ------------------------------------------------------------------ page
def test_match_page_is_self_contained_and_small(pair, tmp_path):
    out = tmp_path / "match.html"
    viewer.html_match(pair["a"], pair["b"], pair["gt"], pair["pairs"], out)
    text = out.read_text()
    size = out.stat().st_size
    assert size < 1.5 * MB, f"{size / MB:.2f} MB for a 5k-vertex pair"
    assert "http://" not in text and "https://" not in text
    assert not re.search(r"<script[^>]*\bsrc\s*=", text, re.I)
    assert not re.search(r"<link\b", text, re.I)
    assert "@import" not in text and "url(" not in text
    assert text.count("<script") == 2  # the data block and the inline renderer
    data = _data(out)
    assert len(data["meshes"]) == 2
    for mesh, shape in zip(data["meshes"], (pair["a"], pair["b"])):
        pos = _decode(mesh["positions"], "<f4", 3)
        faces = _decode(mesh["faces"], "<u4" if mesh["index32"] else "<u2", 3)
        assert pos.shape == (shape.n_vertices, 3) and np.isfinite(pos).all()
        assert np.array_equal(faces, shape.faces)
        assert len(mesh["points"]) == len(pair["pairs"])
    # the same colouring as the PNGs: the source shows the target's colours pulled back
    sc, tc = render.map_colors(pair["a"], pair["b"], pair["gt"])
    got_s = _decode(data["meshes"][0]["colors"], "u1", 3) / 255
    got_t = _decode(data["meshes"][1]["colors"], "u1", 3) / 255
    assert np.abs(got_s - sc).max() < 1 / 255 + 1e-9
    assert np.abs(got_t - tc).max() < 1 / 255 + 1e-9
    # matched landmarks: same label and colour on both meshes
    for p, q in zip(data["meshes"][0]["points"], data["meshes"][1]["points"]):
        assert p["label"] == q["label"] and p["c"] == q["c"]


def test_landmark_page(pair, tmp_path):
    out = tmp_path / "lm.html"
    viewer.html_landmarks(pair["a"], pair["lm"], path=out, title="a </script> title")
    data = _data(out)  # the title cannot close the data block
    assert data["title"] == "a </script> title"
    pts = data["meshes"][0]["points"]
    n, k = len(pair["lm"].indices), len(pair["lm"].karcher.vertices)
    assert [p["label"] for p in pts] == [str(i + 1) for i in range(n)] + [f"K{i + 1}" for i in range(k)]
    colours = render.landmark_colors(n)
    for p, rgb in zip(pts, colours):
        assert p["c"] == "#%02x%02x%02x" % tuple(int(round(255 * c)) for c in rgb)
    assert len(data["legend"]) == n + 1


def test_checker_page_carries_uv(pair, tmp_path):
    out = tmp_path / "chk.html"
    viewer.html_match(pair["a"], pair["b"], pair["gt"], None, out, mode="checker")
    data = _data(out)
    tuv = _decode(data["meshes"][1]["uv"], "<f4", 2)
    assert np.allclose(tuv, render.checker_uv(pair["b"].vertices), atol=1e-4)
    assert out.stat().st_size < 1.5 * MB


def test_write_html_checks_its_input(pair, tmp_path):
    a = pair["a"]
    with pytest.raises(InvalidArgumentError):
        viewer.write_html(tmp_path / "x.html", [a, a, a])
    with pytest.raises(InvalidArgumentError):
        viewer.write_html(tmp_path / "x.html", viewer.ViewMesh(a.vertices, a.faces + 10**6))
    with pytest.raises(InvalidArgumentError):
        viewer.html_match(a, pair["b"], pair["gt"][:10], None, tmp_path / "x.html")
    with pytest.raises(ShapeFileError):
        viewer.write_html(tmp_path / "nowhere" / "x.html", a)
    assert not list(tmp_path.iterdir())
    viewer.write_html(tmp_path / "plain.html", a)  # a bare Shape works
    assert (tmp_path / "plain.html").stat().st_size > 10_000


# --------------------------------------------------------------- browser
def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        exe = shutil.which(name)
        if exe:
            return exe
    return None


def _screenshot(exe, page, png, tmp_path, size=(1000, 700)):
    cmd = [
        exe, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
        "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
        "--disable-extensions", "--hide-scrollbars", f"--user-data-dir={tmp_path / 'chrome-profile'}",
        f"--window-size={size[0]},{size[1]}", "--virtual-time-budget=4000", f"--screenshot={png}", page.as_uri(),
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=90)
    assert png.exists(), f"chromium wrote no screenshot (exit {proc.returncode}): {proc.stderr[-500:]}"


@pytest.mark.skipif(_chromium() is None, reason="chromium is not installed (Debian: apt-get install chromium)")
def test_chromium_draws_the_meshes_with_webgl(pair, tmp_path):
    from PIL import Image

    page = tmp_path / "match.html"
    viewer.html_match(pair["a"], pair["b"], pair["gt"], pair["pairs"], page)
    png = tmp_path / "shot.png"
    _screenshot(_chromium(), page, png, tmp_path)
    img = np.asarray(Image.open(png).convert("RGB"), dtype=np.float64) / 255
    assert img.std() > 0.05, "blank page"
    # the map colours are drawn over large areas: WebGL ran (legend swatches are a few hundred pixels)
    import matplotlib.colors as mc

    hsv = mc.rgb_to_hsv(img)
    saturated = (hsv[..., 1] > 0.35) & (hsv[..., 2] > 0.2)
    assert saturated.sum() > 20_000, f"only {saturated.sum()} coloured pixels: WebGL did not draw the meshes"
    red = (img[..., 0] > 0.6) & (img[..., 1] < 0.4) & (img[..., 2] < 0.5)  # one leg of each body
    green = (img[..., 1] > 0.5) & (img[..., 0] < 0.35)  # the other side's upper body
    w = img.shape[1]
    for half in (slice(0, w // 2), slice(w // 2, w)):  # both meshes, side by side
        assert red[:, half].sum() > 500 and green[:, half].sum() > 500


@pytest.mark.skipif(_chromium() is None, reason="chromium is not installed (Debian: apt-get install chromium)")
def test_chromium_draws_landmark_spheres(pair, tmp_path):
    from PIL import Image

    page = tmp_path / "lm.html"
    viewer.html_landmarks(pair["a"], pair["lm"], path=page)
    png = tmp_path / "shot.png"
    _screenshot(_chromium(), page, png, tmp_path, size=(800, 800))
    img = np.asarray(Image.open(png).convert("RGB"), dtype=np.float64) / 255
    grey_body = (np.abs(img - render.SURFACE_COLOR).max(2) < 0.25) & (img.min(2) < 0.97)
    assert grey_body.sum() > 15_000, "the mesh is not drawn"
    import matplotlib.colors as mc

    hsv = mc.rgb_to_hsv(img)
    for rgb in render.landmark_colors(len(pair["lm"].indices)):
        h0 = mc.rgb_to_hsv(rgb)[0]
        dh = np.minimum(np.abs(hsv[..., 0] - h0), 1 - np.abs(hsv[..., 0] - h0))
        assert ((dh < 0.05) & (hsv[..., 1] > 0.4) & (hsv[..., 2] > 0.2)).sum() > 60  # sphere + label + swatch


# ------------------------------------------------------------ polyscope
def test_view_interactive_without_display_suggests_html(pair, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(IlcError) as info:
        viewer.view_interactive(pair["a"], landmarks=pair["lm"])
    msg = str(info.value)
    assert "\n" not in msg and "--html" in msg
    with pytest.raises(IlcError):
        viewer.view_interactive(pair["a"], pair["b"], point_map=pair["gt"])


# ------------------------------------------------------------- ilc view
def _app(errors=None):
    app = typer.Typer()

    @app.callback()
    def _root():
        pass

    register(app, errors=errors) if errors else register(app)
    return app


def test_cli_view_writes_pages_and_pictures(pair, tmp_path, monkeypatch):
    monkeypatch.setenv(render.BACKEND_ENV, "matplotlib")
    a_path, b_path = map(str, pair["paths"])
    lm = tmp_path / "lm.txt"
    lm.write_text("".join(f"{int(v)}\n" for v in pair["lm"].indices))
    mp = tmp_path / "map.txt"
    mp.write_text("".join(f"{int(v)}\n" for v in pair["gt"]))
    pairs = tmp_path / "pairs.txt"
    pairs.write_text("".join(f"{s} {t}\n" for s, t in pair["pairs"]))
    runner = CliRunner()
    r = runner.invoke(_app(), ["view", a_path, "--landmarks", str(lm), "--html", str(tmp_path / "one.html")])
    assert r.exit_code == 0, r.output
    assert len(_data(tmp_path / "one.html")["meshes"][0]["points"]) == len(pair["lm"].indices)
    r = runner.invoke(_app(), ["view", a_path, b_path, "--map", str(mp), "--landmarks", str(pairs), "--mode", "checker",
                               "--up", "y", "--html", str(tmp_path / "two.html"), "--png", str(tmp_path / "two.png")])
    assert r.exit_code == 0, r.output
    assert "wrote" in r.output
    assert (tmp_path / "two.png").stat().st_size > 10_000
    assert len(_data(tmp_path / "two.html")["meshes"]) == 2


def test_cli_view_errors_are_one_line_ilc_errors(pair, tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    a_path, b_path = map(str, pair["paths"])
    short = tmp_path / "short.txt"
    short.write_text("".join(f"{int(v)}\n" for v in pair["gt"][:-5]))
    out_of_range = tmp_path / "oor.txt"
    vals = pair["gt"].copy()
    vals[3] = 10**6
    out_of_range.write_text("".join(f"{int(v)}\n" for v in vals))
    bad_lm = tmp_path / "lm.txt"
    bad_lm.write_text("5\n999999\n")
    text = tmp_path / "text.txt"
    text.write_text("1\nseven\n")
    html = str(tmp_path / "o.html")
    cases = {
        "missing mesh": ["view", str(tmp_path / "nope.off"), "--html", html],
        "missing map": ["view", a_path, b_path, "--map", str(tmp_path / "nope.txt"), "--html", html],
        "short map": ["view", a_path, b_path, "--map", str(short), "--html", html],
        "index out of range": ["view", a_path, b_path, "--map", str(out_of_range), "--html", html],
        "landmark out of range": ["view", a_path, "--landmarks", str(bad_lm), "--html", html],
        "not integers": ["view", a_path, "--landmarks", str(text), "--html", html],
        "no map": ["view", a_path, b_path, "--html", html],
        "map with one shape": ["view", a_path, "--map", str(short), "--html", html],
        "no display": ["view", a_path],
        "bad mode": ["view", a_path, b_path, "--map", str(short), "--mode", "rainbow", "--html", html],
        "three shapes": ["view", a_path, b_path, a_path, "--html", html],
        "bad up axis": ["view", a_path, "--up", "w", "--html", html],
    }
    runner = CliRunner()
    for name, args in cases.items():
        r = runner.invoke(_app(), args)
        assert isinstance(r.exception, IlcError), f"{name}: {r.exception!r} {r.output}"
        assert "\n" not in str(r.exception) and str(r.exception), name
    assert not (tmp_path / "o.html").exists()
    for word, name in ((str(pair["a"].n_vertices - 5), "short map"), ("1000000", "index out of range"), ("999999", "landmark out of range")):
        assert word in str(runner.invoke(_app(), cases[name]).exception)

    @contextmanager
    def one_line():  # what the CLI's wrapper does: one line on stderr, exit 2
        try:
            yield
        except IlcError as exc:
            typer.echo(f"ilc: error: {exc}", err=True)
            raise typer.Exit(2)

    r = runner.invoke(_app(one_line), cases["short map"])
    assert r.exit_code == 2


_WINDOW_SCRIPT = r"""
import sys, numpy as np, polyscope as ps
from ilc import viewer
from ilc.datasets import example_collection
col = example_collection()
a, b = col.shape("tr_reg_000"), col.shape("tr_reg_001")
shots = []
def show():  # instead of the event loop: one picture of the window
    ps.screenshot(sys.argv[1] + f"/win{len(shots)}.png", transparent_bg=False)
    shots.append(ps.get_render_engine_backend_name())
ps.show = show
viewer.view_interactive(a, landmarks=[0, 100, 2000], karcher_means=[3000])
viewer.view_interactive(a, b, point_map=np.arange(a.n_vertices), landmark_pairs=[[0, 0]], mode="checker")
print(" ".join(shots))
"""


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="xvfb-run is not installed (Debian: apt-get install xvfb xauth)")
def test_view_interactive_opens_a_polyscope_window_on_a_display(tmp_path):
    pytest.importorskip("polyscope")
    import sys

    from PIL import Image

    script = tmp_path / "window.py"
    script.write_text(_WINDOW_SCRIPT)
    proc = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1024x768x24", sys.executable, str(script), str(tmp_path)],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    if proc.returncode != 0 and "glfw" in (proc.stderr + proc.stdout).lower() and "openGL3_glfw" not in proc.stdout:
        pytest.skip(f"no OpenGL on the virtual display: {proc.stderr.strip().splitlines()[-1:]}")
    assert proc.returncode == 0, proc.stderr[-800:]
    assert proc.stdout.split() == ["openGL3_glfw", "openGL3_glfw"]  # a real window, not the headless backend
    for k in range(2):
        img = np.asarray(Image.open(tmp_path / f"win{k}.png").convert("RGB"), dtype=np.float64) / 255
        assert img.std() > 0.05
    assert not (tmp_path / ".polyscope.ini").exists()  # no preferences file left in the working directory
