"""`splinevdb sample` with NumPy arrays: (N, 3) points in, (N, 4) float32 samples out.

The arrays are written and read by numpy itself. The results must equal the module's Sampler
(the same batch engine) exactly, and the text output of the same points parsed back to float32;
bad arrays and bad points fail with a message naming the file, and leave no output.
"""
import os
import subprocess

import numpy as np
import pytest

import splinevdb
from conftest import smooth_volume

CLI = os.environ.get("SPLINEVDB_CLI")
pytestmark = pytest.mark.skipif(not CLI, reason="SPLINEVDB_CLI (the splinevdb program) is not set")


@pytest.fixture
def scene(tmpdir_path):
    grid = splinevdb.from_numpy(smooth_volume((20, 24, 28), 3), spacing=(0.5, 1.25, 2.0), origin=(1.0, -2.0, 3.0))
    path = os.path.join(tmpdir_path, "vol.vdb")
    splinevdb.write(path, [grid, grid.coefficients()])
    rng = np.random.default_rng(5)
    pts = rng.uniform(-2.0, 26.0, (700, 3))
    return tmpdir_path, path, grid, pts


def run(*args, ok=True):
    r = subprocess.run([CLI, "sample", *args], capture_output=True, text=True)
    assert (r.returncode == 0) == ok, r.stderr
    return r


def expected(grid, pts, space):
    v, g = splinevdb.Sampler(grid).sample(np.ascontiguousarray(pts, dtype=np.float64), space=space)
    return np.column_stack([v, g]).astype(np.float32)


@pytest.mark.parametrize("layout", ["f8", "f4-fortran", "big-endian", "i4", "strided"])
def test_points_in_every_layout_give_the_samplers_values(scene, layout):
    d, vdb, grid, pts = scene
    if layout == "f8":
        arr = pts
    elif layout == "f4-fortran":
        arr = np.asfortranarray(pts.astype(np.float32))
    elif layout == "big-endian":
        arr = pts.astype(">f8")
    elif layout == "i4":
        arr = np.round(pts).astype(np.int32)
    else:
        arr = np.asfortranarray(np.repeat(pts, 2, axis=0)[::2])
    p, o = os.path.join(d, "p.npy"), os.path.join(d, "o.npy")
    np.save(p, arr)
    run(vdb, "--points", p, "--output", o)
    out = np.load(o)
    assert out.dtype == np.float32 and out.shape == (len(pts), 4)
    np.testing.assert_array_equal(out, expected(grid, np.asarray(arr, dtype=np.float64), "index"))


def test_world_space_and_text_agree_with_the_array(scene):
    d, vdb, grid, pts = scene
    p, o, t = os.path.join(d, "p.npy"), os.path.join(d, "o.npy"), os.path.join(d, "o.txt")
    np.save(p, pts)
    np.savetxt(os.path.join(d, "p.txt"), pts, fmt="%.17g")
    run(vdb, "--space", "world", "--points", p, "--output", o)
    run(vdb, "--space", "world", "--points", os.path.join(d, "p.txt"), "--output", t)
    out = np.load(o)
    np.testing.assert_array_equal(out, expected(grid, pts, "world"))
    text = np.loadtxt(t)
    assert text.shape == (len(pts), 7)
    # %.9g round-trips a float32 exactly.
    np.testing.assert_array_equal(text[:, 3:].astype(np.float32), out)
    # text points to an array, and an array to text on standard output
    o2 = os.path.join(d, "o2.npy")
    run(vdb, "--space", "world", "--points", os.path.join(d, "p.txt"), "--output", o2)
    np.testing.assert_array_equal(np.load(o2), out)
    stdout = run(vdb, "--space", "world", "--points", p).stdout
    assert stdout == open(t).read()


def test_one_point_and_no_points(scene):
    d, vdb, grid, pts = scene
    p, o = os.path.join(d, "p.npy"), os.path.join(d, "o.npy")
    np.save(p, pts[4])
    run(vdb, "--points", p, "--output", o)
    np.testing.assert_array_equal(np.load(o), expected(grid, pts[4:5], "index"))
    np.save(p, np.zeros((0, 3)))
    run(vdb, "--points", p, "--output", o)
    assert np.load(o).shape == (0, 4)


@pytest.mark.parametrize(
    "arr, match",
    [
        (np.zeros((5, 2)), r"shape \(5, 2\): expected points of shape \(N, 3\)"),
        (np.zeros((2, 3, 3)), r"shape \(2, 3, 3\): expected points of shape \(N, 3\)"),
        (np.zeros((5, 3), dtype=np.complex64), r"complex"),
        (np.zeros((5, 3), dtype=np.int64), r"64-bit integer"),
    ],
)
def test_bad_arrays_fail_and_leave_no_output(scene, arr, match):
    d, vdb, _, _ = scene
    p, o = os.path.join(d, "bad.npy"), os.path.join(d, "o.npy")
    np.save(p, arr)
    r = run(vdb, "--points", p, "--output", o, ok=False)
    assert p in r.stderr
    assert __import__("re").search(match, r.stderr), r.stderr
    assert not os.path.exists(o)


def test_truncated_array_and_bad_point_keep_an_existing_output(scene):
    d, vdb, _, pts = scene
    p, o = os.path.join(d, "p.npy"), os.path.join(d, "o.npy")
    with open(o, "w") as f:
        f.write("keep")
    np.save(p, pts)
    data = open(p, "rb").read()
    with open(p, "wb") as f:
        f.write(data[:-10])
    r = run(vdb, "--points", p, "--output", o, ok=False)
    assert "truncated" in r.stderr and p in r.stderr
    bad = pts.copy()
    bad[3, 1] = np.nan
    np.save(p, bad)
    r = run(vdb, "--points", p, "--output", o, ok=False)
    assert p + ": point 3 (" in r.stderr, r.stderr
    assert open(o).read() == "keep"
    assert sorted(os.listdir(d)) == ["o.npy", "p.npy", "vol.vdb"]
