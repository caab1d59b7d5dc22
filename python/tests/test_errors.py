"""Bad arguments raise ValueError with the library's message; a NaN never comes back silently."""
import numpy as np
import pytest

import splinevdb


@pytest.fixture(scope="module")
def grid():
    return splinevdb.from_numpy(np.random.default_rng(0).random((6, 6, 6)).astype(np.float32))


@pytest.mark.parametrize("arr,match", [
    (np.zeros((4, 4)), "2 dimensions: expected 3"),
    (np.zeros((2, 2, 2), np.complex64), "dtype complex64"),
    (np.zeros((0, 2, 2), np.float32), "empty volume"),
    (np.array([[[1.0, np.nan]]]), "non-finite sample"),
    (np.array([[[1.0, np.inf]]], np.float32), "non-finite sample"),
    (np.array([[[1.0, 1e300]]]), "beyond the float range"),
])
def test_bad_arrays(arr, match):
    with pytest.raises(ValueError, match=match):
        splinevdb.from_numpy(arr)


@pytest.mark.parametrize("kwargs,match", [
    (dict(axes="yzx"), "unknown axes"),
    (dict(spacing=(1, 0, 1)), "invalid voxel spacing"),
    (dict(spacing=(1, 1)), "expected three numbers"),
    (dict(origin=(np.nan, 0, 0)), "invalid origin"),
    (dict(tolerance=-1.0), "tolerance"),
    (dict(name=""), "empty grid name"),
    (dict(background=np.inf), "background value is not finite"),
    (dict(affine=np.eye(3)), "4x4"),
    (dict(affine=np.diag([1.0, 1.0, 1.0, 2.0])), "last row"),
    (dict(affine=np.diag([1.0, 0.0, 1.0, 1.0])), "column 1 is zero"),
    (dict(affine=np.eye(4), spacing=(2, 2, 2)), "affine alone"),
])
def test_bad_from_numpy_options(kwargs, match):
    with pytest.raises(ValueError, match=match):
        splinevdb.from_numpy(np.ones((3, 3, 3), np.float32), **kwargs)


@pytest.mark.parametrize("kwargs,match", [
    (dict(filter="cubic"), "unknown filter"),
    (dict(gradient="sobel"), "unknown gradient"),
    (dict(filter="nearest", gradient="analytic"), "not defined for filter"),
    (dict(precision="half"), "unknown precision"),
])
def test_bad_sampler_options(grid, kwargs, match):
    with pytest.raises(ValueError, match=match):
        splinevdb.Sampler(grid, **kwargs)


def test_bad_coefficients(grid):
    other = splinevdb.from_numpy(np.ones((3, 3, 3)), name="other")
    with pytest.raises(ValueError, match="not a B-spline coefficient grid"):
        splinevdb.Sampler(grid, coefficients=other)
    with pytest.raises(ValueError, match="holds the coefficients of 'other'"):
        splinevdb.Sampler(grid, coefficients=other.coefficients())
    with pytest.raises(ValueError, match="tolerance"):
        grid.coefficients(tolerance=0.0)


@pytest.mark.parametrize("pts,match", [
    (np.zeros((4, 2)), r"shape \(4, 2\)"),
    (np.zeros(3), r"shape \(3,\)"),
    (np.array([["a", "b", "c"]]), "dtype"),
    (np.array([[0.0, 0.0, 0.0], [1.0, np.nan, 2.0]]), r"points\[1\] = \(1, nan, 2\) is not finite"),
    (np.array([[np.inf, 0.0, 0.0]], np.float32), r"points\[0\].*not finite"),
    (np.array([[0.0, 0.0, 0.0], [1e30, 0.0, 0.0]]), r"point 1 \(1e\+30, 0, 0\).*outside the VDB index range"),
])
def test_bad_points(grid, pts, match):
    smp = splinevdb.Sampler(grid)
    for call in (smp.sample, smp.values, smp.hessian):
        with pytest.raises(ValueError, match=match):
            call(pts)


def test_bad_space_and_missing_derivatives(grid):
    with pytest.raises(ValueError, match="unknown space"):
        splinevdb.Sampler(grid).sample(np.zeros((1, 3)), space="voxel")
    with pytest.raises(ValueError, match="gradient='none'"):
        splinevdb.Sampler(grid, gradient="none").sample(np.zeros((1, 3)))
    with pytest.raises(ValueError, match="no second derivatives"):
        splinevdb.Sampler(grid, filter="nearest", gradient="central").hessian(np.zeros((1, 3)))
    with pytest.raises(ValueError, match="bbox"):
        grid.to_numpy(bbox=((0, 0, 0), (-1, 2, 2)))
    with pytest.raises(ValueError, match="unknown axes"):
        grid.to_numpy(axes="zxy")


def test_empty_points_give_empty_results(grid):
    v, g = splinevdb.Sampler(grid).sample(np.zeros((0, 3)))
    assert v.shape == (0,) and g.shape == (0, 3)
