import json
import subprocess
import sys

import numpy as np
import pytest
import trimesh
from typer.testing import CliRunner

from ilc.cli import app

from .conftest import icosphere, star

runner = CliRunner()


@pytest.fixture(scope="module")
def star_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("m") / "star.off"
    v, f = star(5, subdivisions=3)
    trimesh.Trimesh(v, f, process=False).export(path)
    return path


def test_landmarks_json(star_file):
    r = runner.invoke(app, ["landmarks", str(star_file), "-n", "4", "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    for key in ("landmarks", "scores", "karcher_means", "n_vertices", "seconds"):
        assert key in out
    assert len(out["landmarks"]) == 4 and all(isinstance(i, int) for i in out["landmarks"])
    assert out["n_vertices"] == 642


def test_threads_limit_the_blas_pools_for_the_command_and_are_restored(star_file, monkeypatch):
    """--threads N (default 1) limits every BLAS / OpenMP pool while the command runs; 0 leaves them."""
    from threadpoolctl import threadpool_info, threadpool_limits

    import ilc.landmarks

    seen = []
    real = ilc.landmarks.ordered_landmarks

    def spy(*args, **kwargs):
        seen.append([p["num_threads"] for p in threadpool_info()])
        return real(*args, **kwargs)

    monkeypatch.setattr(ilc.landmarks, "ordered_landmarks", spy)
    with threadpool_limits(limits=3):  # whatever the environment set (CI: one thread), pools of 3 here
        before = [p["num_threads"] for p in threadpool_info()]
        for args, env in (([], {}), (["--threads", "2"], {}), ([], {"ILC_THREADS": "0"})):
            r = runner.invoke(app, [*args, "landmarks", str(star_file), "-n", "3", "--quiet"], env=env)
            assert r.exit_code == 0, r.output
            assert [p["num_threads"] for p in threadpool_info()] == before  # restored after the command
    assert before and all(n == 3 for n in before)
    assert seen == [[1] * len(before), [2] * len(before), before]
    r = runner.invoke(app, ["--threads", "-1", "landmarks", str(star_file)])
    assert r.exit_code == 2 and "--threads" in r.output


def test_threads_that_cannot_be_limited_leave_a_note_not_a_traceback(star_file, monkeypatch):
    import threadpoolctl

    def broken(**kwargs):
        raise OSError("no such library")

    monkeypatch.setattr(threadpoolctl, "threadpool_limits", broken)
    r = runner.invoke(app, ["landmarks", str(star_file), "-n", "3", "--json"])
    assert r.exit_code == 0 and len(json.loads(r.stdout)["landmarks"]) == 3
    assert "could not limit threads (OSError)" in r.stderr and "Traceback" not in r.output


def test_landmarks_output_file(star_file, tmp_path):
    out = tmp_path / "lm.txt"
    r = runner.invoke(app, ["landmarks", str(star_file), "-o", str(out), "--quiet"])
    assert r.exit_code == 0 and r.stdout == ""
    lines = out.read_text().split()
    assert len(lines) == 5 and all(0 <= int(x) < 642 for x in lines)


def test_landmarks_indices_refer_to_file_vertices(tmp_path):
    """With a second component dropped, indices still point into the file."""
    v1, f1 = star(5, subdivisions=3)
    v2, f2 = icosphere(1, radius=0.1)
    v = np.vstack([v2 + 10, v1])
    f = np.vstack([f2, f1 + len(v2)])
    path = tmp_path / "two.off"
    trimesh.Trimesh(v, f, process=False).export(path)
    r = runner.invoke(app, ["landmarks", str(path), "--json"])
    out = json.loads(r.stdout)
    assert min(out["landmarks"]) >= len(v2)
    assert out["cleanup"]["n_components"] == 2
    r = runner.invoke(app, ["landmarks", str(path), "--component", "error"])
    assert r.exit_code == 2 and "connected components" in r.stderr


@pytest.mark.parametrize(
    "content,name,message",
    [
        (None, "missing.off", "file not found"),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\nnan 1 0\n3 0 1 2\n", "nan.off", "NaN"),
        ("hello\n", "bad.off", "could not read"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "cloud.obj", "without faces"),
        ("1 2 3", "x.xyz", "unsupported"),
    ],
)
def test_bad_input_one_line_exit_2_no_output(tmp_path, content, name, message):
    path = tmp_path / name
    if content is not None:
        path.write_text(content)
    out = tmp_path / "out.txt"
    proc = subprocess.run(
        [sys.executable, "-m", "ilc.cli", "landmarks", str(path), "-o", str(out)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_bad_input_leaves_existing_output_alone(tmp_path):
    out = tmp_path / "out.txt"
    out.write_text("keep\n")
    r = runner.invoke(app, ["landmarks", str(tmp_path / "nope.off"), "-o", str(out)])
    assert r.exit_code == 2
    assert out.read_text() == "keep\n"


def test_help_lists_commands():
    r = runner.invoke(app, ["--help"])
    assert r.exit_code == 0 and "landmarks" in r.stdout


# ------------------------------------------------------------------ match / demo


def _example_paths():
    from ilc.datasets import example_collection

    col = example_collection()
    return col.mesh_path("tr_reg_000"), col.mesh_path("tr_reg_001")


def test_match_json_map_file_and_pictures(tmp_path):
    src, tgt = _example_paths()
    out = tmp_path / "map.txt"
    png, page = tmp_path / "m.png", tmp_path / "m.html"
    r = runner.invoke(app, ["match", str(src), str(tgt), "--accurate", "-o", str(out), "--json", "--render", str(png),
                            "--html", str(page)])
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    for key in ("landmark_pairs", "confidence", "hypothesis", "repairs", "seconds", "timings"):
        assert key in res
    assert res["pipeline"] == "accurate"
    assert res["reverse"]["kept"] == (res["direction"] == "reverse")
    # this pair's forward map scores below reverse_below: no reverse run
    assert res["reverse"]["skipped"] and "reverse" not in res["timings"]
    assert res["resolution"] is None and "fine" not in res["timings"]  # --accurate: full resolution
    assert any(h["name"].startswith("relocated, swap") for h in res["hypotheses"])
    assert "repair" in res["timings"]
    # the rival maps the choice was made among (on this pair every one scores worse)
    assert res["alternatives"] and all(a["score"] >= res["score"] and 0 <= a["disagreement"] <= 1
                                       for a in res["alternatives"])
    # every energy term is reported (curvature and coverage included), and the default energy
    # is their weighted sum (this pair of similar shapes is not switched to the product)
    e = res["energy"]
    assert res["energy_form"] == "sum"
    assert all(np.isfinite(e[k]) for k in ("distortion", "flipped", "uncovered", "descriptor", "curvature"))
    assert all(np.isfinite(h["curvature"]) and 0 < h["uncovered"] < 1 for h in res["hypotheses"])
    from ilc.pipeline import PipelineConfig

    cfg = PipelineConfig()
    total = (e["distortion"] + cfg.flip_weight * e["flipped"] + cfg.descriptor_weight * e["descriptor"]
             + cfg.curvature_weight * e["curvature"] + cfg.coverage_weight * e["uncovered"])
    assert abs(total - e["energy"]) < 1e-9
    lines = out.read_text().split()
    assert len(lines) == 4999 and all(0 <= int(x) < 5000 for x in lines)
    assert len(res["landmark_pairs"]) >= 3
    assert png.stat().st_size > 10000 and page.stat().st_size > 10000


def test_match_no_repair_and_one_way_skip_their_steps():
    src, tgt = _example_paths()
    r = runner.invoke(app, ["match", str(src), str(tgt), "--no-repair", "--one-way", "--json"])
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    assert res["repairs"] == [] and "repair" not in res["timings"]
    assert not any("swap " in h["name"] for h in res["hypotheses"])
    assert res["direction"] == "forward" and "reverse" not in res["timings"]


def _match_seeing_config(monkeypatch, *options):
    """``ilc match`` on the shipped pair with ``options``: (result, configs handed to correspond)."""
    import ilc.pipeline as pipeline

    seen = []
    real = pipeline.correspond

    def spy(*args, config=None, **kw):
        seen.append(config)
        return real(*args, config=config, **kw)

    monkeypatch.setattr(pipeline, "correspond", spy)
    src, tgt = _example_paths()
    return runner.invoke(app, ["match", str(src), str(tgt), *options]), seen


def test_match_coarse_says_where_a_mesh_could_not_be_decimated(monkeypatch):
    import ilc.meshops

    def broken(*args, **kw):
        raise RuntimeError("decimator failed")

    monkeypatch.setattr(ilc.meshops, "decimate", broken)
    r, seen = _match_seeing_config(monkeypatch, "--coarse", "--fast", "--one-way", "--no-repair")
    assert r.exit_code == 0, r.output
    assert r.stderr.count("the decimation failed; the map was chosen on the full mesh") == 2
    assert "Traceback" not in r.output


def test_match_suggests_coarse_on_large_meshes(monkeypatch):
    """Above LARGE_MESH_VERTICES (lowered here for the shipped 5k pair) a full-resolution run
    (--accurate, --fast) says that --coarse is faster; not with --coarse, --quiet or --json, nor
    by default (turbo chooses on copies)."""
    import ilc.cli
    import ilc.pipeline as pipeline

    def stop(*args, **kw):
        raise SystemExit(0)  # the note comes before the pipeline: no need to run it

    monkeypatch.setattr(pipeline, "correspond", stop)
    src, tgt = _example_paths()
    r = runner.invoke(app, ["match", str(src), str(tgt), "--accurate"])
    assert "--coarse" not in r.stderr  # 5k: no note
    monkeypatch.setattr(ilc.cli, "LARGE_MESH_VERTICES", 1000)
    for full in (["--accurate"], ["--fast"]):
        r = runner.invoke(app, ["match", str(src), str(tgt), *full])
        assert r.stderr.count("ilc: note:") == 1 and "--coarse" in r.stderr
    for other in ([], ["--turbo"], ["--accurate", "--coarse"], ["--accurate", "--quiet"], ["--accurate", "--json"]):
        assert "--coarse (or" not in runner.invoke(app, ["match", str(src), str(tgt), *other]).stderr


def test_match_fast_uses_the_fast_settings(monkeypatch):
    import ilc.pipeline as pipeline

    r, seen = _match_seeing_config(monkeypatch, "--fast", "--no-repair", "--json")
    assert r.exit_code == 0, r.output
    assert len(json.loads(r.stdout)["landmark_pairs"]) > 0
    cfg = seen[0]
    assert all(getattr(cfg, k) == v for k, v in pipeline.FAST.items())
    assert cfg.repair_rounds == 0  # --no-repair still holds


def test_match_config_combines_the_speed_options():
    from ilc.cli import match_config
    from ilc.pipeline import COARSE_FAST, COARSE_VERTICES, FAST, PipelineConfig

    from ilc.cli import pipeline_name
    from ilc.pipeline import TURBO

    # the command's default is turbo (the most accurate setting meeting the 5x speed target)
    assert match_config() == PipelineConfig(**TURBO) and pipeline_name() == "turbo"
    assert match_config(accurate=True) == PipelineConfig() and pipeline_name(accurate=True) == "accurate"
    assert pipeline_name(fast=True) == "fast" and pipeline_name(coarse=True, fast=True) == "coarse-fast"
    assert pipeline_name(coarse=True, turbo=True) == "turbo"
    # --no-repair holds on the default too
    assert match_config(no_repair=True).repair_rounds == 0 and not match_config(no_repair=True).relocate_swaps
    fast = match_config(fast=True)
    assert all(getattr(fast, k) == v for k, v in FAST.items()) and fast.coarse_vertices is None
    both = match_config(fast=True, coarse=True, no_repair=True)
    assert all(getattr(both, k) == v for k, v in COARSE_FAST.items())
    assert both.reverse_check and both.coarse_vertices < COARSE_VERTICES and both.repair_rounds == 0
    assert match_config(coarse=True).coarse_vertices == COARSE_VERTICES
    assert match_config(no_smooth=True).smooth_iterations == 0 < match_config().smooth_iterations
    assert match_config(accurate=True, no_smooth=True) == PipelineConfig(smooth_iterations=0)
    assert not match_config(fast=True, coarse=True, one_way=True).reverse_check
    assert match_config(coarse=True).reverse_check and match_config(coarse=True).k_polish == PipelineConfig().k_polish

    turbo = match_config(turbo=True, fast=True, coarse=True)
    assert all(getattr(turbo, k) == v for k, v in TURBO.items()) and turbo.reverse_check
    assert turbo.reverse_below_product is not None  # the check only where the forward map scores high
    assert not match_config(turbo=True, one_way=True).reverse_check
    product = match_config("product", fast=True)
    assert product.energy_form == "product" and product.product_gate is None and not product.reverse_check


def test_match_coarse_chooses_on_decimated_copies(monkeypatch):
    import ilc.pipeline as pipeline

    r, seen = _match_seeing_config(monkeypatch, "--coarse", "--one-way", "--no-repair", "--json")
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    assert seen[0].coarse_vertices == pipeline.COARSE_VERTICES
    assert len(res["resolution"]) == 2 and all(1000 < n < 2250 for n in res["resolution"])
    assert {"decimate", "fine"} <= set(res["timings"]) and len(res["landmark_pairs"]) >= 3


def test_match_turbo_chooses_on_small_copies():
    """The default (turbo, also by name) chooses on ~700-vertex copies; --accurate and --turbo
    together are refused."""
    src, tgt = _example_paths()
    r = runner.invoke(app, ["match", str(src), str(tgt), "--json"])
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    assert res["pipeline"] == "turbo"
    named = json.loads(runner.invoke(app, ["match", str(src), str(tgt), "--turbo", "--json"]).stdout)
    assert named["hypothesis"] == res["hypothesis"] and named["landmark_pairs"] == res["landmark_pairs"]
    r2 = runner.invoke(app, ["match", str(src), str(tgt), "--accurate", "--turbo"])
    assert r2.exit_code == 2 and "choose one" in r2.stderr and "Traceback" not in r2.output
    assert all(500 < n < 1000 for n in res["resolution"])
    # this pair's forward map scores below turbo's reverse_below: no reverse run
    assert res["reverse"]["skipped"] and "reverse" not in res["timings"]
    assert "fine" in res["timings"] and len(res["landmark_pairs"]) >= 3


def test_match_escalate_computes_close_calls_again_with_accurate(monkeypatch):
    """--escalate: where the choice was a close call (forced here), the pair is computed again
    with --accurate's settings (the second configuration handed to correspond; its run is
    replaced by a turbo run to save the time), the JSON says ``escalated`` and the summary adds a
    note; without a close call nothing is run again; with --accurate it is refused."""
    import ilc.pipeline as pipeline
    from ilc.cli import match_config
    from ilc.pipeline import TURBO, PipelineConfig

    seen = []
    real = pipeline.correspond

    def spy(*args, config=None, **kw):
        seen.append(config)
        return real(*args, config=config if len(seen) == 1 else PipelineConfig(**TURBO), **kw)

    monkeypatch.setattr(pipeline, "correspond", spy)
    src, tgt = _example_paths()
    r = runner.invoke(app, ["match", str(src), str(tgt), "--escalate", "--json"])
    assert r.exit_code == 0, r.output
    assert len(seen) == 1 and json.loads(r.stdout)["escalated"] is False  # no close call on this pair
    monkeypatch.setattr(pipeline, "_escalates", lambda corr: True)
    for options in (["--json"], []):
        seen.clear()
        r = runner.invoke(app, ["match", str(src), str(tgt), "--escalate", "--one-way", *options])
        assert r.exit_code == 0, r.output
        assert len(seen) == 2 and seen[0].coarse_vertices is not None
        assert seen[1] == match_config(accurate=True, one_way=True)
        if options:
            assert json.loads(r.stdout)["escalated"] is True
    assert "computed again with --accurate" in r.stderr
    r = runner.invoke(app, ["match", str(src), str(tgt), "--escalate", "--accurate"])
    assert r.exit_code == 2 and "--escalate" in r.stderr and "Traceback" not in r.output


def test_match_says_where_the_choice_was_a_close_call(monkeypatch):
    """A close call (a rival map within 5 % sending > 20 % of the vertices elsewhere) gets a note
    on stderr (with the hint to try --accurate unless that ran) and ``close_call`` in the JSON."""
    import ilc.pipeline as pipeline

    src, tgt = _example_paths()
    r = runner.invoke(app, ["match", str(src), str(tgt), "--json"])
    assert r.exit_code == 0 and json.loads(r.stdout)["close_call"] in (True, False)
    monkeypatch.setattr(pipeline, "close_rivals", lambda corr, *a, **k: [{"name": "x", "score": 1.0, "disagreement": 0.42}])
    r = runner.invoke(app, ["match", str(src), str(tgt)])
    assert r.exit_code == 0 and r.stderr.count("a close call") == 1
    assert "42 %" in r.stderr and "--accurate makes the choice" in r.stderr
    assert json.loads(runner.invoke(app, ["match", str(src), str(tgt), "--json"]).stdout)["close_call"] is True
    assert "close call" not in runner.invoke(app, ["match", str(src), str(tgt), "--quiet"]).stderr
    r = runner.invoke(app, ["match", str(src), str(tgt), "--accurate", "--one-way"])
    assert "a close call" in r.stderr and "--accurate makes" not in r.stderr


def test_match_product_energy_and_bad_energy():
    from ilc.verify import ENERGY_EPS
    from ilc.pipeline import PRODUCT_WEIGHTS

    src, tgt = _example_paths()
    r = runner.invoke(app, ["match", str(src), str(tgt), "--energy", "product", "--no-repair", "--one-way", "--json"])
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    e = res["energy"]
    assert res["energy_form"] == "product"
    total = np.prod([(e[k] + ENERGY_EPS) ** w for k, w in PRODUCT_WEIGHTS.items()])
    assert abs(total / e["energy"] - 1) < 1e-9
    r = runner.invoke(app, ["match", str(src), str(tgt), "--energy", "max"])
    assert r.exit_code == 2 and "unknown energy" in r.stderr and "Traceback" not in r.output


def test_match_with_landmark_file(tmp_path):
    from ilc.datasets import example_collection

    col = example_collection()
    va, vb = col.correspondence("tr_reg_000"), col.correspondence("tr_reg_001")
    lm = tmp_path / "pairs.txt"
    lm.write_text("".join(f"{va[k]} {vb[k]}\n" for k in (100, 1500, 2500, 3500, 4500)))
    src, tgt = _example_paths()
    r = runner.invoke(app, ["match", str(src), str(tgt), "--landmarks", str(lm), "--method", "icp", "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["hypothesis"] == "given"
    lm.write_text("1 2 3\n")
    r = runner.invoke(app, ["match", str(src), str(tgt), "--landmarks", str(lm)])
    assert r.exit_code == 2 and "two integers" in r.stderr


@pytest.mark.parametrize("args,message", [
    (["--method", "magic"], "unknown method"),
    (["--landmarks", "nope.txt"], "file not found"),
])
def test_match_bad_options(tmp_path, args, message):
    src, tgt = _example_paths()
    out = tmp_path / "map.txt"
    r = runner.invoke(app, ["match", str(src), str(tgt), "-o", str(out), *args])
    assert r.exit_code == 2 and message in r.stderr
    assert not out.exists()


def test_match_bad_target_exit_2(tmp_path):
    src, _ = _example_paths()
    bad = tmp_path / "bad.off"
    bad.write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n1 1 inf\n3 0 1 2\n")
    out = tmp_path / "map.txt"
    proc = subprocess.run([sys.executable, "-m", "ilc.cli", "match", str(src), str(bad), "-o", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 2 and "NaN or infinite" in proc.stderr
    assert "Traceback" not in proc.stderr and not out.exists()


def test_landmarks_render_and_html(star_file, tmp_path):
    png, page = tmp_path / "l.png", tmp_path / "l.html"
    r = runner.invoke(app, ["landmarks", str(star_file), "--render", str(png), "--html", str(page), "--quiet"])
    assert r.exit_code == 0, r.output
    assert png.stat().st_size > 5000 and "<canvas" in page.read_text()


def test_demo_writes_everything(tmp_path):
    out = tmp_path / "demo"
    r = runner.invoke(app, ["demo", "--out", str(out), "--quiet"])
    assert r.exit_code == 0, r.output
    names = {p.name for p in out.iterdir()}
    for f in ("map.txt", "map.png", "map_checker.png", "map.html", "error_curve.png", "summary.json",
              "tr_reg_000.landmarks.png", "tr_reg_001.landmarks.txt"):
        assert f in names
    summary = json.loads((out / "summary.json").read_text())
    assert summary["mean_error_x100"] < 3.0 and summary["flipped"] is False
    assert summary["pipeline"] == "turbo"  # the command line's default


def test_match_on_a_mesh_too_small_for_the_basis(tmp_path, star_file):
    """A mesh with no more vertices than the basis has eigenfunctions: one line, exit 2, no map."""
    v, f = icosphere(1)  # 42 vertices, k_final is 100
    small = tmp_path / "small.off"
    trimesh.Trimesh(v, f, process=False).export(small)
    out = tmp_path / "map.txt"
    for args in ([str(small), str(star_file)], [str(star_file), str(small)]):
        r = runner.invoke(app, ["match", *args, "-o", str(out), "--quiet"])
        assert r.exit_code == 2 and "42 vertices" in r.stderr and "more than 100" in r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.output
        assert not out.exists()
