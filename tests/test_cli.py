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
