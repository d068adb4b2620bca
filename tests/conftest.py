"""Shared fixtures: benchmark data from ../shared/data (skipped cleanly when absent) and synthetic shapes."""

from __future__ import annotations

import numpy as np
import pytest

from ilc.datasets import default_data_root
from ilc.shape import Shape

DATA = default_data_root()


def _collection(name: str):
    from ilc.datasets import Collection

    root = DATA / name
    if not (root / "test_pairs.txt").exists():
        pytest.skip(f"benchmark data {root} is absent (set ILC_DATA to the folder holding {name}/)")
    return Collection(root)


@pytest.fixture(scope="session")
def faust():
    return _collection("FAUST_r")


@pytest.fixture(scope="session")
def tosca():
    return _collection("TOSCA_r")


def icosphere(subdivisions: int = 3, radius: float = 1.0):
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64)


def ellipsoid(axes=(3.0, 1.0, 0.6), subdivisions: int = 4):
    v, f = icosphere(subdivisions)
    return v * np.asarray(axes), f


def grid(n: int = 21, size: float = 1.0):
    """A flat square [0, size]^2 triangulated, z = 0."""
    xs = np.linspace(0, size, n)
    X, Y = np.meshgrid(xs, xs, indexing="ij")
    v = np.c_[X.ravel(), Y.ravel(), np.zeros(n * n)]
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    f = np.concatenate([np.c_[a, b, c], np.c_[a, c, d]])
    return v, f


def star(arms: int = 5, subdivisions: int = 4):
    """A flat starfish: a thin disk with ``arms`` arms of decreasing length in the xy plane.

    Its Karcher means sit near the centre of the disk and the five tips are
    its landmarks (arm k at angle 72 k degrees, a little shorter each).
    """
    v, f = icosphere(subdivisions)
    theta = np.arctan2(v[:, 1], v[:, 0])
    gain = np.ones(len(v))
    for k in range(arms):
        length = 1.6 - 0.1 * k
        gain += length * np.clip(np.cos(theta - 2 * np.pi * k / arms), 0, None) ** 12
    out = v * np.c_[gain, gain, np.full(len(v), 0.25)]
    return out, f


@pytest.fixture
def sphere_shape():
    return Shape(*icosphere(3), name="sphere")


@pytest.fixture(scope="session")
def star_shape():
    return Shape(*star(5), name="star")
