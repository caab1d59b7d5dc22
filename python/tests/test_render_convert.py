"""render() gives an image of the grid; convert() matches from_numpy on the same array."""
import os

import numpy as np
import pytest

import splinevdb


def ball(n=32):
    k, j, i = np.meshgrid(*[np.arange(n)] * 3, indexing="ij")
    r = np.sqrt((i - n / 2) ** 2 + (j - n / 2) ** 2 + (k - n / 2) ** 2)
    return np.clip(1.0 - (r - 8.0) / 4.0, 0.0, 1.0).astype(np.float32)  # 1 inside radius 8, 0 beyond 12


def test_render_iso_hits_the_ball_and_misses_the_corners():
    g = splinevdb.from_numpy(ball(), spacing=(1.0, 1.0, 1.0))
    img = splinevdb.render(g, mode="iso", iso=0.5, width=64, height=48)
    assert img.shape == (48, 64, 4) and img.dtype == np.float32
    assert np.isfinite(img).all()
    assert img[24, 32, 3] > 0.99           # the centre ray hits the sphere
    assert img[0, 0, 3] == 0.0 and img[47, 63, 3] == 0.0  # corner rays miss it
    assert img[24, 32, :3].max() > 0.05    # and the hit is shaded
    covered = (img[..., 3] > 0.5).mean()
    assert 0.05 < covered < 0.8
    dvr = splinevdb.render(g, mode="dvr", width=32, height=32)
    assert dvr.shape == (32, 32, 4) and dvr[16, 16, 3] > 0.0


def test_render_bad_arguments():
    g = splinevdb.from_numpy(ball(16))
    with pytest.raises(ValueError, match="mode"):
        splinevdb.render(g, mode="xray")
    with pytest.raises(ValueError, match="image size"):
        splinevdb.render(g, width=0)
    with pytest.raises(ValueError, match="projection"):
        splinevdb.render(g, projection="fisheye")


def test_convert_matches_from_numpy(tmpdir_path):
    vol = ball(24)[:, :20, :22] * 3.0 - 1.0  # negative values: the background rule applies
    npy = os.path.join(tmpdir_path, "ball.npy")
    out = os.path.join(tmpdir_path, "ball.vdb")
    np.save(npy, vol)
    res = splinevdb.convert(npy, out, spacing=(0.5, 1.0, 2.0), origin=(1, 2, 3), coefficients=True)
    assert res["dims"] == (22, 20, 24)
    assert res["source_format"] == "npy"
    grids = splinevdb.read(out)
    assert [x.is_coefficients for x in grids] == [False, True]
    mine = splinevdb.from_numpy(vol, spacing=(0.5, 1.0, 2.0), origin=(1, 2, 3), background=None)
    assert grids[0].background == mine.background == res["background"] == -1.0
    assert grids[0].active_voxel_count == mine.active_voxel_count == res["active_voxels"]
    box = ((0, 0, 0), (21, 19, 23))
    np.testing.assert_array_equal(grids[0].to_numpy(bbox=box), mine.to_numpy(bbox=box))
    np.testing.assert_array_equal(grids[0].to_numpy(bbox=box), vol)
    np.testing.assert_allclose(grids[0].transform.matrix, mine.transform.matrix, rtol=0, atol=0)


def test_convert_errors(tmpdir_path):
    npy = os.path.join(tmpdir_path, "a.npy")
    np.save(npy, np.ones((3, 3, 3), np.float32))
    with pytest.raises(ValueError, match="unknown option 'colour'"):
        splinevdb.convert(npy, os.path.join(tmpdir_path, "a.vdb"), colour=1)
    with pytest.raises(OSError, match="missing.npy"):
        splinevdb.convert(os.path.join(tmpdir_path, "missing.npy"), os.path.join(tmpdir_path, "a.vdb"))
    with pytest.raises(OSError, match="does not end in .vdb"):
        splinevdb.convert(npy, os.path.join(tmpdir_path, "a.png"))
    with pytest.raises(ValueError, match="nan="):
        splinevdb.convert(npy, os.path.join(tmpdir_path, "a.vdb"), nan="maybe")
    assert sorted(os.listdir(tmpdir_path)) == ["a.npy"]
