"""from_numpy: every memory layout and axis order against a hand-made index; geometry and affines."""
import numpy as np
import pytest

import splinevdb
from conftest import index_volume

NX, NY, NZ = 7, 5, 4


def expected_xyz(arr, axes):
    """Voxel (i, j, k) of the grid must be arr[k, j, i] (axes zyx) or arr[i, j, k] (axes xyz): numpy's own indexing."""
    a = np.asarray(arr, dtype=np.float64)
    return a.transpose(2, 1, 0) if axes == "zyx" else a


def grid_xyz(grid, dims):
    """The grid's values over [0, dims) as [x, y, z], through the nearest-neighbour Sampler at the voxel centres."""
    nx, ny, nz = dims
    x, y, z = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    pts = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1).astype(np.float64)
    v = splinevdb.Sampler(grid, filter="nearest", gradient="none").values(pts, space="index")
    return v.reshape(nx, ny, nz).astype(np.float64)


def layouts():
    zyx = index_volume(NX, NY, NZ)  # [z, y, x]
    xyz = zyx.transpose(2, 1, 0)    # [x, y, z]
    big = index_volume(3 * NX, 2 * NY, 2 * NZ)
    return {
        "zyx C float32": (np.ascontiguousarray(zyx, dtype=np.float32), "zyx"),
        "zyx Fortran float32": (np.asfortranarray(zyx, dtype=np.float32), "zyx"),
        "zyx strided negative float32": (big.astype(np.float32)[::2, ::-2, 1::3], "zyx"),
        "zyx transposed view": (np.ascontiguousarray(xyz, dtype=np.float32).T, "zyx"),
        "xyz C float32": (np.ascontiguousarray(xyz, dtype=np.float32), "xyz"),
        "xyz Fortran float32": (np.asfortranarray(xyz, dtype=np.float32), "xyz"),
        "xyz strided float64": (big.transpose(2, 1, 0)[1::3, ::2, ::-2], "xyz"),
        "zyx float64": (zyx.copy(), "zyx"),
        "zyx int32": (zyx.astype(np.int32), "zyx"),
        "zyx uint16 Fortran": (np.asfortranarray((zyx % 60000).astype(np.uint16)), "zyx"),
        "zyx int16": ((zyx % 30000).astype(np.int16), "zyx"),
        "xyz int64": (xyz.astype(np.int64), "xyz"),
        "zyx uint8": ((zyx % 251).astype(np.uint8), "zyx"),
        "zyx big-endian float32": (zyx.astype(">f4"), "zyx"),
        "zyx float16": ((zyx % 2000).astype(np.float16), "zyx"),
        "xyz float16": ((xyz % 2000).astype(np.float16), "xyz"),  # widened to float32, then strided
        "zyx bool": ((zyx.astype(np.int64) % 3) == 0, "zyx"),
    }


@pytest.mark.parametrize("name", list(layouts()))
def test_layout_and_axes(name):
    arr, axes = layouts()[name]
    exp = expected_xyz(arr, axes)
    dims = exp.shape
    g = splinevdb.from_numpy(arr, axes=axes, background=-1.0)  # -1: no sample equals it, all voxels active
    assert g.active_voxel_count == arr.size
    assert g.bbox == ((0, 0, 0), (dims[0] - 1, dims[1] - 1, dims[2] - 1))
    np.testing.assert_array_equal(grid_xyz(g, dims), exp)
    # to_numpy gives the array back in either axis order.
    np.testing.assert_array_equal(g.to_numpy(axes="xyz"), exp.astype(np.float32))
    np.testing.assert_array_equal(g.to_numpy(axes="zyx"), exp.transpose(2, 1, 0).astype(np.float32))


def test_input_not_modified_and_not_aliased():
    arr = np.ascontiguousarray(index_volume(NX, NY, NZ), dtype=np.float32)
    before = arr.copy()
    g = splinevdb.from_numpy(arr, background=-1.0)
    np.testing.assert_array_equal(arr, before)
    arr[:] = 7.0  # the grid holds its own values
    assert np.array_equal(g.to_numpy(), before)


def test_tolerance_and_background():
    a = np.zeros((4, 5, 6), np.float32)
    a[1, 2, 3] = 5.0
    a[2, 2, 2] = 0.01
    g = splinevdb.from_numpy(a, tolerance=0.05, name="d")
    assert g.name == "d"
    assert g.background == 0.0
    assert g.active_voxel_count == 1
    assert g.bbox == ((3, 2, 1), (3, 2, 1))
    g2 = splinevdb.from_numpy(a)
    assert g2.active_voxel_count == 2


def test_auto_background_like_convert():
    # A CT-like volume: air (-1000) around a body; None picks the boundary's value as `convert` does.
    a = np.full((8, 8, 8), -1000.0, np.float32)
    a[2:6, 2:6, 2:6] = 40.0
    g = splinevdb.from_numpy(a, background=None)
    assert g.background == -1000.0
    assert g.active_voxel_count == 64


def test_spacing_origin_world_positions():
    a = np.ones((NZ, NY, NX), np.float32)
    g = splinevdb.from_numpy(a, spacing=(0.5, 2.0, 3.0), origin=(10.0, -4.0, 1.5))
    ijk = np.array([[0, 0, 0], [1, 2, 3], [6, 4, 3], [2.5, 0.25, -1]], np.float64)
    w = g.transform.index_to_world(ijk)
    np.testing.assert_allclose(w, np.array([10.0, -4.0, 1.5]) + ijk * np.array([0.5, 2.0, 3.0]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(g.transform.world_to_index(w), ijk, rtol=0, atol=1e-12)
    np.testing.assert_allclose(g.transform.voxel_size, (0.5, 2.0, 3.0))


def rotated_affine():
    c, s = np.cos(0.4), np.sin(0.4)
    rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    c2, s2 = np.cos(-0.7), np.sin(-0.7)
    rx = np.array([[1, 0, 0], [0, c2, -s2], [0, s2, c2]])
    a = np.eye(4)
    a[:3, :3] = rz @ rx @ np.diag([0.8, 1.3, 2.1])
    a[:3, 3] = (12.0, -7.5, 3.25)
    return a


@pytest.mark.parametrize("axes", ["zyx", "xyz"])
def test_affine_maps_array_indices(axes):
    import nibabel.affines

    aff = rotated_affine()
    shape = (NZ, NY, NX) if axes == "zyx" else (NX, NY, NZ)
    g = splinevdb.from_numpy(np.ones(shape, np.float32), axes=axes, affine=aff)
    rng = np.random.default_rng(3)
    idx = rng.uniform(-1, 6, (20, 3))  # (a0, a1, a2): indices of the array's axes
    world = nibabel.affines.apply_affine(aff, idx)
    vdb = idx[:, ::-1] if axes == "zyx" else idx  # VDB index (x, y, z)
    np.testing.assert_allclose(g.transform.index_to_world(vdb), world, rtol=0, atol=1e-10)
    np.testing.assert_allclose(g.transform.world_to_index(world), vdb, rtol=0, atol=1e-10)
    m = g.transform.matrix
    np.testing.assert_allclose(m @ np.c_[vdb, np.ones(len(vdb))].T, np.c_[world, np.ones(len(vdb))].T, atol=1e-10)


def test_nibabel_image_round_trip():
    import nibabel

    data = index_volume(NX, NY, NZ).transpose(2, 1, 0).astype(np.float32)  # [x, y, z]
    img = nibabel.Nifti1Image(data, rotated_affine())
    g = splinevdb.from_numpy(img.get_fdata(), axes="xyz", affine=img.affine, background=-1.0)
    np.testing.assert_array_equal(g.to_numpy(axes="xyz"), data)
    np.testing.assert_allclose(g.transform.index_to_world([[1, 2, 3]]),
                               nibabel.affines.apply_affine(img.affine, [[1, 2, 3]]), atol=1e-10)


def test_to_numpy_bbox():
    a = np.zeros((4, 5, 6), np.float32)
    a[1, 2, 3] = 5.0
    g = splinevdb.from_numpy(a)
    np.testing.assert_array_equal(g.to_numpy(), [[[5.0]]])
    np.testing.assert_array_equal(g.to_numpy(bbox=((0, 0, 0), (5, 4, 3))), a)
    np.testing.assert_array_equal(g.to_numpy(bbox=((-2, 0, 0), (5, 4, 3)))[:, :, 2:], a)
    assert g.to_numpy(bbox=((-2, 0, 0), (5, 4, 3)))[:, :, :2].max() == 0.0


PEAK_SCRIPT = """
import resource, sys, numpy as np, splinevdb
# Made in its layout directly: no transient second array raises the peak before from_numpy.
a = np.zeros((256, 256, 256), np.float32, order="C" if sys.argv[1] == "c" else "F")
a[100:110, 50:60, 7:9] = 1.0
a += 0.0  # every page of the array touched before the peak is read
axes = "xyz" if sys.argv[1] == "xyz-fortran" else "zyx"
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
g = splinevdb.from_numpy(a, axes=axes)
assert g.active_voxel_count == 200
print((resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) * 4096 / 2.0**20)  # MiB of fresh 4 KiB pages
"""


def test_float32_x_fastest_is_read_in_place():
    # The fresh memory from_numpy touches (minor page faults, summed over all threads) on a
    # 64 MiB array of few non-zero samples: an array whose x axis is contiguous is read in
    # place; any other layout needs one x-fastest copy (64 MiB of new pages).
    import subprocess
    import sys

    def growth(layout):
        out = subprocess.run([sys.executable, "-c", PEAK_SCRIPT, layout], check=True, capture_output=True, text=True)
        return float(out.stdout)

    assert growth("c") < 16.0
    assert growth("xyz-fortran") < 16.0
    assert growth("fortran") > 60.0
