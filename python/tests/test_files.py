"""read/write: files written by splinevdb.write read back by Debian's pyopenvdb, and the errors of bad files."""
import os

import numpy as np
import pytest

import splinevdb
from conftest import index_volume, smooth_volume


def test_written_grid_reads_back_in_pyopenvdb(tmpdir_path):
    pyopenvdb = pytest.importorskip("pyopenvdb")
    data = index_volume(6, 5, 4).astype(np.float32)  # [z, y, x]
    aff = np.array([[0.0, 0.0, 1.5, 10.0], [0.0, -2.0, 0.0, 3.0], [0.5, 0.0, 0.0, -1.0], [0, 0, 0, 1]])
    g = splinevdb.from_numpy(data, affine=aff, background=-1.0, name="idx")
    path = os.path.join(tmpdir_path, "a.vdb")
    splinevdb.write(path, [g, g.coefficients()])
    grids, _ = pyopenvdb.readAll(path)
    assert [x.name for x in grids] == ["idx", "idx_bspline_coeff"]
    pg = grids[0]
    assert pg.background == -1.0
    acc = pg.getConstAccessor()
    nz, ny, nx = data.shape
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                assert acc.getValue((i, j, k)) == data[k, j, i]
                # World position of voxel (i, j, k): the affine applied to the array index (k, j, i).
                np.testing.assert_allclose(pg.transform.indexToWorld((i, j, k)), (aff @ [k, j, i, 1])[:3], atol=1e-12)
    dense = np.zeros((nx, ny, nz), np.float32)
    pg.copyToArray(dense, ijk=(0, 0, 0))
    np.testing.assert_array_equal(dense, data.transpose(2, 1, 0))


def test_pyopenvdb_grid_reads_in_splinevdb(tmpdir_path):
    pyopenvdb = pytest.importorskip("pyopenvdb")
    arr = smooth_volume((4, 5, 6), seed=1)  # [x, y, z] for copyFromArray
    pg = pyopenvdb.FloatGrid()
    pg.copyFromArray(arr)
    pg.name = "theirs"
    pg.transform = pyopenvdb.createLinearTransform(voxelSize=0.25)
    path = os.path.join(tmpdir_path, "b.vdb")
    pyopenvdb.write(path, grids=[pg])
    g = splinevdb.read(path, grid="theirs")
    assert g.name == "theirs"
    np.testing.assert_array_equal(g.to_numpy(axes="xyz", bbox=((0, 0, 0), (3, 4, 5))), arr)
    np.testing.assert_allclose(g.transform.index_to_world([[1, 2, 3]]), [[0.25, 0.5, 0.75]])


def test_round_trip_all_grids(tmpdir_path):
    a = splinevdb.from_numpy(np.arange(24, dtype=np.float32).reshape(2, 3, 4) + 1, name="a", spacing=(1, 2, 3))
    b = splinevdb.from_numpy(-np.ones((3, 3, 3)), name="b", background=0.5)
    path = os.path.join(tmpdir_path, "c.vdb")
    splinevdb.write(path, [a, b])
    got = splinevdb.read(path)
    assert [x.name for x in got] == ["a", "b"]
    np.testing.assert_array_equal(got[0].to_numpy(), a.to_numpy())
    assert got[1].background == 0.5
    np.testing.assert_allclose(got[0].transform.matrix, a.transform.matrix)
    splinevdb.write(path, b)  # one Grid, replacing the file
    assert [x.name for x in splinevdb.read(path)] == ["b"]


def test_missing_and_bad_files(tmpdir_path):
    with pytest.raises(OSError, match="nope.vdb"):
        splinevdb.read(os.path.join(tmpdir_path, "nope.vdb"))
    bad = os.path.join(tmpdir_path, "bad.vdb")
    with open(bad, "wb") as f:
        f.write(b"not a vdb file at all" * 10)
    with pytest.raises(OSError, match="bad.vdb"):
        splinevdb.read(bad)
    good = os.path.join(tmpdir_path, "good.vdb")
    splinevdb.write(good, splinevdb.from_numpy(np.ones((2, 2, 2)), name="x"))
    with open(good, "rb") as f:
        whole = f.read()
    cut = os.path.join(tmpdir_path, "cut.vdb")
    with open(cut, "wb") as f:
        f.write(whole[: len(whole) // 2])
    with pytest.raises(OSError, match="cut.vdb"):
        splinevdb.read(cut)
    with pytest.raises(ValueError, match="no grid named 'y'"):
        splinevdb.read(good, grid="y")


def test_write_errors_leave_existing_file(tmpdir_path):
    g = splinevdb.from_numpy(np.ones((2, 2, 2)), name="x")
    with pytest.raises(OSError, match="does not exist"):
        splinevdb.write(os.path.join(tmpdir_path, "no_such_dir", "a.vdb"), g)
    with pytest.raises(OSError, match="is a directory"):
        splinevdb.write(tmpdir_path, g)
    path = os.path.join(tmpdir_path, "keep.vdb")
    splinevdb.write(path, g)
    before = open(path, "rb").read()
    with pytest.raises(ValueError):
        splinevdb.write(path, [])
    with pytest.raises(ValueError):
        splinevdb.write(path, [g, "not a grid"])
    assert open(path, "rb").read() == before
    assert sorted(os.listdir(tmpdir_path)) == ["keep.vdb"]  # no temporary file left behind
