"""Shared fixtures of the splinevdb Python tests (run by CTest with PYTHONPATH=build/python)."""
import os
import tempfile

import numpy as np
import pytest


@pytest.fixture
def tmpdir_path():
    base = os.environ.get("SPLINEVDB_TMP")
    if base:
        os.makedirs(base, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=base) as d:
        yield d


def index_volume(nx, ny, nz):
    """A hand-made index: voxel (i, j, k) holds i + 100 j + 10000 k (exact in float32), as array[z, y, x]."""
    k, j, i = np.meshgrid(np.arange(nz), np.arange(ny), np.arange(nx), indexing="ij")
    return (i + 100 * j + 10000 * k).astype(np.float64)


def smooth_volume(shape, seed):
    """A smooth random float32 field of the given numpy shape (sum of a few random plane waves)."""
    rng = np.random.default_rng(seed)
    grids = np.meshgrid(*[np.arange(n, dtype=np.float64) for n in shape], indexing="ij")
    out = np.zeros(shape)
    for _ in range(6):
        f = rng.uniform(0.05, 0.35, 3)
        ph = rng.uniform(0, 2 * np.pi)
        out += rng.uniform(0.5, 1.5) * np.cos(f[0] * grids[0] + f[1] * grids[1] + f[2] * grids[2] + ph)
    return out.astype(np.float32)
