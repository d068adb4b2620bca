import numpy as np
import pytest
import trimesh

from ilc.errors import ShapeFileError
from ilc.io import read_indices, read_mesh, write_indices, write_mesh, write_text_atomic

from .conftest import icosphere


@pytest.mark.parametrize("ext", ["off", "obj", "ply", "stl"])
def test_read_each_format_roundtrip(tmp_path, ext):
    v, f = icosphere(2)
    path = tmp_path / f"s.{ext}"
    trimesh.Trimesh(v, f, process=False).export(path)
    v2, f2 = read_mesh(path)
    assert f2.shape == f.shape and v2.shape[1] == 3
    if ext == "stl":  # a soup: corners merged back, same surface
        assert len(v2) == len(v)
        assert np.isclose(trimesh.Trimesh(v2, f2).area, trimesh.Trimesh(v, f).area)
    else:  # vertex order kept exactly
        np.testing.assert_allclose(v2, v, atol=1e-6)
        np.testing.assert_array_equal(f2, f)


def test_write_mesh_roundtrip(tmp_path):
    v, f = icosphere(1)
    write_mesh(tmp_path / "m.off", v, f)
    v2, f2 = read_mesh(tmp_path / "m.off")
    np.testing.assert_allclose(v2, v, atol=1e-8)
    np.testing.assert_array_equal(f2, f)


@pytest.mark.parametrize(
    "name,content,message",
    [
        ("missing.off", None, "file not found"),
        ("mesh.xyz", "1 2 3\n", "unsupported mesh format"),
        ("empty.off", "", "empty file"),
        ("garbage.off", "this is not a mesh\n", "could not read"),
        (
            "cloud.ply",
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n",
            "without faces",
        ),
        ("cloud.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "without faces"),
    ],
)
def test_bad_files_raise_clear_error(tmp_path, name, content, message):
    path = tmp_path / name
    if content is not None:
        path.write_text(content)
    with pytest.raises(ShapeFileError, match=message):
        read_mesh(path)


def test_directory_is_refused(tmp_path):
    with pytest.raises(ShapeFileError, match="directory"):
        read_mesh(tmp_path)


def test_atomic_write_keeps_old_file_on_failure(tmp_path, monkeypatch):
    target = tmp_path / "out.txt"
    target.write_text("old\n")

    class Boom(Exception):
        pass

    import os

    real_replace = os.replace

    def failing_replace(a, b):
        raise Boom()

    monkeypatch.setattr(os, "replace", failing_replace)
    with pytest.raises(Boom):
        write_text_atomic(target, "new\n")
    monkeypatch.setattr(os, "replace", real_replace)
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]  # no temp file left


def test_indices_roundtrip(tmp_path):
    write_indices(tmp_path / "i.txt", [3, 1, 2])
    np.testing.assert_array_equal(read_indices(tmp_path / "i.txt"), [3, 1, 2])
    (tmp_path / "bad.txt").write_text("1\nx\n")
    with pytest.raises(ShapeFileError, match="expected integers"):
        read_indices(tmp_path / "bad.txt")


def test_plain_off_read_without_trimesh_matches_trimesh(tmp_path):
    v, f = icosphere(2)
    path = tmp_path / "plain.off"
    write_mesh(path, v, f)
    from ilc.io import _read_plain_off

    fast = _read_plain_off(path)
    assert fast is not None  # the numpy path took it
    ref = trimesh.load(str(path), file_type="off", process=False)
    np.testing.assert_array_equal(fast[0], np.asarray(ref.vertices))
    np.testing.assert_array_equal(fast[1], np.asarray(ref.faces))


@pytest.mark.parametrize(
    "content",
    [
        "OFF\n# a comment\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",  # comment
        "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n",  # a quad
        "COFF\n3 1 0\n0 0 0 1 1 1 1\n1 0 0 1 1 1 1\n0 1 0 1 1 1 1\n3 0 1 2\n",  # colours
    ],
)
def test_other_off_files_go_to_trimesh(tmp_path, content):
    from ilc.io import _read_plain_off

    path = tmp_path / "other.off"
    path.write_text(content)
    assert _read_plain_off(path) is None
    v, f = read_mesh(path)  # trimesh reads them
    assert v.shape[1] == 3 and f.shape[1] == 3 and len(f) >= 1


def test_plain_off_with_bad_index_is_refused(tmp_path):
    path = tmp_path / "bad.off"
    path.write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n")
    with pytest.raises(ShapeFileError):
        read_mesh(path)
