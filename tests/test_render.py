"""PNG rendering: both backends produce real pictures; maps, mirrors and landmarks show in them."""

from __future__ import annotations

import os

import numpy as np
import pytest

pytest.importorskip("matplotlib")
from PIL import Image  # noqa: E402  (pillow comes with matplotlib)

from ilc import render  # noqa: E402
from ilc.errors import IlcError, InvalidArgumentError, ShapeFileError  # noqa: E402

SIZE = (800, 600)


@pytest.fixture(scope="module")
def pair():
    from scipy.spatial import cKDTree

    from ilc.datasets import example_collection
    from ilc.landmarks import ordered_landmarks

    col = example_collection()
    a, b = col.shape("tr_reg_000"), col.shape("tr_reg_001")
    va, vb = col.correspondence("tr_reg_000"), col.correspondence("tr_reg_001")
    vbs = col.correspondence("tr_reg_001", symmetric=True)
    near = cKDTree(a.vertices[va]).query(a.vertices)[1]  # template point nearest to each source vertex
    gt, mirror = vb[near], vbs[near]
    lm = ordered_landmarks(a)
    pairs = np.c_[lm.indices, gt[lm.indices]]
    return {"a": a, "b": b, "gt": gt, "mirror": mirror, "lm": lm, "pairs": pairs}


def _img(path) -> np.ndarray:
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"), dtype=np.float64) / 255.0


def _assert_real_picture(path, size):
    assert os.path.isfile(path)
    with Image.open(path) as im:
        assert im.format == "PNG"
        assert im.size == tuple(size)
    img = _img(path)
    assert img.std() > 0.05, "the picture is (nearly) blank"
    q = (img * 31).astype(np.int64)
    distinct = len(np.unique(q[..., 0] * 1024 + q[..., 1] * 32 + q[..., 2]))
    assert distinct > 50, f"only {distinct} distinct colours"
    covered = (np.abs(img - 1.0).max(2) > 0.03).mean()
    assert covered > 0.05, f"only {covered:.1%} of the picture is drawn"
    return img


def _hue_sat(rgb):
    import matplotlib.colors as mc

    hsv = mc.rgb_to_hsv(np.clip(np.asarray(rgb, dtype=np.float64), 0, 1))
    return hsv[..., 0], hsv[..., 1], hsv[..., 2]


def _same_colour(pixels, rgb, hue_tol=0.05):
    """Pixels of the (shaded, possibly lightened) colour ``rgb``: close hue, some saturation and brightness."""
    h, s, v = _hue_sat(pixels)
    h0, s0, _ = _hue_sat(np.asarray(rgb, dtype=np.float64))
    dh = np.abs(h - h0)
    dh = np.minimum(dh, 1 - dh)
    return (dh < hue_tol) & (s > 0.35 * s0) & (v > 0.15)


def _colour_near(img, x, y, rgb, radius=4) -> bool:
    """Is a pixel of colour ``rgb`` within ``radius`` of (x, y)?"""
    h, w, _ = img.shape
    x0, x1 = max(0, int(x) - radius), min(w, int(x) + radius + 1)
    y0, y1 = max(0, int(y) - radius), min(h, int(y) + radius + 1)
    return bool(_same_colour(img[y0:y1, x0:x1].reshape(-1, 3), rgb).any())


def _check_markers(img, res, labels):
    drawn = {m["label"] for m in res.markers}
    assert set(labels) <= drawn, f"labels {set(labels) - drawn} not drawn"
    checked = 0
    for m in res.markers:
        if m["kind"] == "landmark" and m["center_visible"]:
            assert _colour_near(img, m["x"], m["y"], m["rgb"]), f"landmark {m['label']}'s colour is not at its marker"
            checked += 1
    assert checked >= len(labels) - 1


def _polyscope_or_skip():
    try:
        render._polyscope()
    except RuntimeError as exc:
        pytest.skip(f"polyscope/EGL unavailable here: {exc}")


@pytest.fixture
def force_matplotlib(monkeypatch):
    monkeypatch.setenv(render.BACKEND_ENV, "matplotlib")


# --------------------------------------------------------------- landmarks
def test_landmarks_png_fallback_backend(pair, tmp_path, force_matplotlib, capsys):
    out = tmp_path / "lm.png"
    res = render.render_landmarks(pair["a"], pair["lm"], path=out, title="landmarks", size=SIZE)
    assert res.backend == "matplotlib"
    assert res.path == out and res.size == SIZE
    img = _assert_real_picture(out, SIZE)
    n = len(pair["lm"].indices)
    _check_markers(img, res, [str(k + 1) for k in range(n)])
    assert {"K1", "K2"} & {m["label"] for m in res.markers}, "Karcher means are not marked"
    # the landmark colours are in the picture
    for rgb in render.landmark_colors(n):
        assert _same_colour(img.reshape(-1, 3), rgb).sum() > 20
    assert "warning" not in capsys.readouterr().err  # forcing the fallback is not a failure


def test_landmarks_png_polyscope(pair, tmp_path):
    _polyscope_or_skip()
    out = tmp_path / "lm.png"
    res = render.render_landmarks(pair["a"], pair["lm"].indices, pair["lm"].karcher.vertices, out,
                                  size=SIZE, backend="polyscope")
    assert res.backend == "polyscope"
    img = _assert_real_picture(out, SIZE)
    _check_markers(img, res, [str(k + 1) for k in range(len(pair["lm"].indices))])


def test_front_and_back_views_differ(pair, tmp_path, force_matplotlib):
    res = render.render_landmarks(pair["a"], pair["lm"], path=tmp_path / "fb.png", size=SIZE, views=("front", "back"))
    img = _img(res.path)
    half = img.shape[1] // 2
    assert np.abs(img[:, :half] - img[:, half:2 * half][:, ::-1]).mean() > 0.005  # not the same picture mirrored
    assert {m["panel"] for m in res.markers} == {0, 1}


# ------------------------------------------------------------------- maps
def test_map_colors_pull_back_reveals_mirror(pair):
    a, b = pair["a"], pair["b"]
    side = render.shape_axes(a.vertices)[0]
    x = a.vertices[:, side] - np.median(a.vertices[:, side])
    good, tc = render.map_colors(a, b, pair["gt"])
    bad, tc2 = render.map_colors(a, b, pair["mirror"])
    assert np.allclose(tc, tc2) and np.allclose(tc, render.xyz_colors(b.vertices))
    assert np.allclose(good, tc[pair["gt"]])  # source vertex i shows the colour of target vertex map[i]
    # red follows the left-right side: same sign for the right map, opposite for the mirrored one
    assert np.corrcoef(good[:, 0], x)[0, 1] > 0.8
    assert np.corrcoef(bad[:, 0], x)[0, 1] < -0.8


def test_push_transfer_covers_every_target_vertex(pair):
    a, b = pair["a"], pair["b"]
    pm = pair["gt"].copy()
    pm[: len(pm) // 2] = pm[0]  # collapse half the source onto one vertex: many target vertices unhit
    sc, tc = render.map_colors(a, b, pm, transfer="push")
    assert np.allclose(sc, render.xyz_colors(a.vertices))
    assert tc.shape == (b.n_vertices, 3) and np.isfinite(tc).all()
    assert tc.min() >= 0 and tc.max() <= 1


def test_checker_uv_mirror_swaps_cells(pair):
    b = pair["b"]
    uv = render.checker_uv(b.vertices)
    light = render.checker_parity(uv)
    assert 0.3 < light.mean() < 0.7
    mirrored = uv * np.array([-1.0, 1.0])  # reflect across the mid-plane (u = 0 is a cell boundary)
    off_boundary = np.abs(uv[:, 0] - np.round(uv[:, 0])) > 1e-6
    assert np.all(render.checker_parity(mirrored)[off_boundary] != light[off_boundary])
    c = render.checker_colors(b.vertices)
    assert np.allclose(c[~light], render.CHECKER_DARK * render.xyz_colors(b.vertices)[~light])


@pytest.mark.parametrize("backend", ["matplotlib", "polyscope"])
def test_match_png_shows_a_mirrored_map(pair, tmp_path, backend):
    if backend == "polyscope":
        _polyscope_or_skip()
    a, b = pair["a"], pair["b"]
    good = render.render_match(a, b, pair["gt"], pair["pairs"], tmp_path / "good.png", size=SIZE, backend=backend)
    bad = render.render_match(a, b, pair["mirror"], pair["pairs"], tmp_path / "bad.png", size=SIZE, backend=backend)
    assert good.backend == bad.backend == backend
    g = _assert_real_picture(good.path, SIZE)
    m = _assert_real_picture(bad.path, SIZE)
    half = SIZE[0] // 2
    src_diff = np.abs(g[:, :half] - m[:, :half]).mean()
    tgt_diff = np.abs(g[:, half:] - m[:, half:]).mean()
    assert tgt_diff < 0.01  # the target shows the same reference colours
    assert src_diff > 5 * max(tgt_diff, 0.002), (src_diff, tgt_diff)  # the source gives the mirror away
    # matched landmarks: same label in both panels, in the same colour
    labels = [str(k + 1) for k in range(len(pair["pairs"]))]
    _check_markers(g, good, labels)
    by_panel = {p: {mk["label"]: mk["rgb"] for mk in good.markers if mk["panel"] == p} for p in (0, 1)}
    for lab in set(by_panel[0]) & set(by_panel[1]):
        assert by_panel[0][lab] == by_panel[1][lab]
    # a saturated red side and a non-red side in the target panel
    tgt = g[:, half:]
    assert ((tgt[..., 0] > 0.6) & (tgt[..., 1] < 0.4)).sum() > 200
    assert ((tgt[..., 0] < 0.35) & (tgt.max(2) > 0.3)).sum() > 200


def test_match_checker_png(pair, tmp_path, force_matplotlib):
    a, b = pair["a"], pair["b"]
    res = render.render_match(a, b, pair["gt"], None, tmp_path / "chk.png", mode="checker", size=SIZE)
    img = _assert_real_picture(res.path, SIZE)
    plain = _img(render.render_match(a, b, pair["gt"], None, tmp_path / "xyz.png", size=SIZE).path)
    body = img.min(2) < 0.97
    assert np.abs(img - plain)[body].mean() > 0.05  # dark cells


# --------------------------------------------------------------- fallback
def test_fallback_when_polyscope_fails_warns_once(pair, tmp_path, monkeypatch, capsys):
    def broken():
        raise RuntimeError("EGL: no devices (simulated)")

    monkeypatch.setattr(render, "_polyscope", broken)
    monkeypatch.setattr(render, "_warned", False)
    monkeypatch.delenv(render.BACKEND_ENV, raising=False)
    a = pair["a"]
    r1 = render.render_landmarks(a, pair["lm"].indices[:2], [], tmp_path / "1.png", size=(400, 300), views="front")
    err1 = capsys.readouterr().err
    r2 = render.render_landmarks(a, pair["lm"].indices[:2], [], tmp_path / "2.png", size=(400, 300), views="front")
    err2 = capsys.readouterr().err
    assert r1.backend == r2.backend == "matplotlib"
    lines = [ln for ln in err1.splitlines() if ln.strip()]
    assert len(lines) == 1 and "warning" in lines[0] and "matplotlib" in lines[0] and "simulated" in lines[0]
    assert err2 == ""
    _assert_real_picture(r1.path, (400, 300))


_NO_EGL_SCRIPT = """
import sys
from ilc import render
from ilc.datasets import example_collection
a = example_collection().shape("tr_reg_000")
for k in range(2):
    r = render.render_landmarks(a, [0, 100], [], sys.argv[1], size=(320, 240), views="front")
print(r.backend)
"""


def test_real_egl_failure_falls_back_in_a_fresh_process(tmp_path):
    import subprocess
    import sys

    pytest.importorskip("polyscope")
    env = dict(os.environ, __EGL_VENDOR_LIBRARY_FILENAMES=str(tmp_path / "no-such-vendor.json"), OMP_NUM_THREADS="1")
    env.pop(render.BACKEND_ENV, None)
    out = tmp_path / "x.png"
    proc = subprocess.run([sys.executable, "-c", _NO_EGL_SCRIPT, str(out)], capture_output=True, text=True, env=env,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr[-800:]
    if proc.stdout.strip() == "polyscope":
        pytest.skip("EGL still worked without a glvnd vendor file (not a libglvnd system)")
    assert proc.stdout.strip() == "matplotlib"
    warnings = [ln for ln in proc.stderr.splitlines() if "warning" in ln]
    assert len(warnings) == 1 and "matplotlib" in warnings[0], proc.stderr
    _assert_real_picture(out, (320, 240))


def test_backend_env_is_checked(monkeypatch, pair, tmp_path):
    monkeypatch.setenv(render.BACKEND_ENV, "vulkan")
    with pytest.raises(InvalidArgumentError, match="backend"):
        render.render_landmarks(pair["a"], [0], [], tmp_path / "x.png")


# ---------------------------------------------------------- files, errors
def test_atomic_write_replaces_and_leaves_no_temp_files(pair, tmp_path, force_matplotlib):
    out = tmp_path / "pic.png"
    out.write_bytes(b"old")
    render.render_landmarks(pair["a"], [10, 20], [], out, size=(300, 240), views="front")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pic.png"]


def test_bad_arguments_raise_ilc_errors(pair, tmp_path):
    a, b = pair["a"], pair["b"]
    out = tmp_path / "x.png"
    cases = [
        lambda: render.render_match(a, b, pair["gt"][:-1], None, out),
        lambda: render.render_match(a, b, np.full(a.n_vertices, b.n_vertices), None, out),
        lambda: render.render_match(a, b, pair["gt"], None, out, mode="rainbow"),
        lambda: render.render_match(a, b, pair["gt"], np.zeros((3, 3), int), out),
        lambda: render.render_match(a, b, pair["gt"], [[0, b.n_vertices]], out),
        lambda: render.render_landmarks(a, [a.n_vertices], [], out),
        lambda: render.render_landmarks(a, [0], [], None),
        lambda: render.render_landmarks(a, [0], [], tmp_path / "missing" / "x.png"),
        lambda: render.render_landmarks(a, [0], [], tmp_path),
        lambda: render.render_landmarks(a, [0], [], out, size=(10, 10)),
        lambda: render.render_landmarks(a, [0], [], out, views="sideways"),
    ]
    for case in cases:
        with pytest.raises(IlcError) as info:
            case()
        assert "\n" not in str(info.value)
    assert not out.exists()
    with pytest.raises(ShapeFileError):
        render.render_landmarks(a, [0], [], tmp_path / "missing" / "x.png")


# ------------------------------------------------------------ error curve
def test_plot_error_curve(tmp_path):
    rng = np.random.default_rng(0)
    errors = {
        "ilc": rng.gamma(2.0, 0.01, 5000),
        "ilc, no landmarks": rng.gamma(2.0, 0.02, 5000),
        "mirrored": np.r_[rng.gamma(2.0, 0.01, 2500), np.full(2500, np.inf)],
    }
    out = tmp_path / "curves.png"
    assert render.plot_error_curve(errors, out, title="FAUST_r") == out
    img = _assert_real_picture(out, (900, 650))
    for k in range(3):  # one line colour per curve (matplotlib's C0, C1, C2)
        import matplotlib.colors as mc

        rgb = np.asarray(mc.to_rgb(f"C{k}"))
        assert (np.abs(img - rgb).max(2) < 0.08).sum() > 150, f"curve C{k} missing"
    with pytest.raises(InvalidArgumentError):
        render.plot_error_curve({}, out)
    with pytest.raises(InvalidArgumentError):
        render.plot_error_curve({"x": [-1.0, 0.1]}, out)
