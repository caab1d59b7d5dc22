"""Sampler against scipy.ndimage.map_coordinates in world space, on an anisotropic and a rotated grid.

The VDB field is the array embedded in its zero background, so scipy evaluates the array padded
with zeros (PAD voxels, beyond the coefficient halo) with mode="grid-constant". bspline-interp is
scipy's order-3 spline of the prefiltered samples (prefilter=True), bspline-approx the order-3
spline of the samples themselves (prefilter=False), trilinear order 1. World points are mapped to
index space with numpy's inverse of the affine built here, never with splinevdb's transform;
gradients and Hessians are scipy's values differentiated by central differences in world space.
"""
import numpy as np
import pytest
import scipy.ndimage as ndi

import splinevdb
from conftest import smooth_volume

SHAPE = (18, 22, 26)  # numpy [z, y, x]
PAD = 24


def anisotropic():
    spacing, origin = np.array([0.5, 1.25, 2.0]), np.array([-3.0, 4.0, 10.0])
    m = np.eye(4)
    m[:3, :3] = np.diag(spacing)
    m[:3, 3] = origin
    return dict(spacing=tuple(spacing), origin=tuple(origin)), m


def rotated():
    c, s = np.cos(0.6), np.sin(0.6)
    r1 = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    c, s = np.cos(-0.3), np.sin(-0.3)
    r2 = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    a = np.eye(4)  # maps the numpy indices (z, y, x, 1) to world
    a[:3, :3] = r2 @ r1 @ np.diag([1.5, 0.75, 1.1])
    a[:3, 3] = (5.0, -2.0, 7.5)
    m = a.copy()  # the same map on (x, y, z, 1)
    m[:3, :3] = a[:3, :3][:, ::-1]
    return dict(affine=a), m


GEOMETRIES = {"anisotropic": anisotropic, "rotated": rotated}
ORDERS = {"bspline-interp": (3, True), "bspline-approx": (3, False), "trilinear": (1, False)}


class Reference:
    """scipy's reconstruction of the zero-padded field at world points."""

    def __init__(self, data, m, order, prefilter):
        self.padded = np.pad(data.astype(np.float64), PAD)
        self.minv = np.linalg.inv(m)
        self.order, self.prefilter = order, prefilter
        if prefilter:
            self.padded = ndi.spline_filter(self.padded, order=order, mode="grid-constant")

    def __call__(self, world):
        ijk = (self.minv @ np.c_[world, np.ones(len(world))].T)[:3]  # x, y, z rows
        return ndi.map_coordinates(self.padded, ijk[::-1] + PAD, order=self.order, mode="grid-constant",
                                   prefilter=False)

    def gradient(self, w, h=1e-3):
        def d(h):
            return np.stack([(self(w + h * e) - self(w - h * e)) / (2 * h) for e in np.eye(3)], axis=1)
        return (4 * d(h / 2) - d(h)) / 3  # Richardson: O(h^4) where smooth, O(h^2) across a knot

    def hessian(self, w, h=2e-3):
        out = np.empty((len(w), 3, 3))
        for a, ea in enumerate(np.eye(3)):
            for b, eb in enumerate(np.eye(3)):
                out[:, a, b] = (self(w + h * ea + h * eb) - self(w + h * ea - h * eb)
                                - self(w - h * ea + h * eb) + self(w - h * ea - h * eb)) / (4 * h * h)
        return out


def world_points(m, n, seed):
    """Random points over the array's box and two voxels beyond it (where the field falls to 0)."""
    rng = np.random.default_rng(seed)
    nz, ny, nx = SHAPE
    ijk = rng.uniform([-2, -2, -2], [nx + 1, ny + 1, nz + 1], (n, 3))
    return (m @ np.c_[ijk, np.ones(n)].T)[:3].T


@pytest.fixture(scope="module")
def data():
    return smooth_volume(SHAPE, seed=11)


@pytest.mark.parametrize("geometry", list(GEOMETRIES))
@pytest.mark.parametrize("filt", list(ORDERS))
@pytest.mark.parametrize("precision", ["double", "float"])
def test_values_and_gradients_match_scipy(data, geometry, filt, precision):
    kwargs, m = GEOMETRIES[geometry]()
    g = splinevdb.from_numpy(data, **kwargs)
    ref = Reference(data, m, *ORDERS[filt])
    w = world_points(m, 2000, seed=5)
    smp = splinevdb.Sampler(g, filter=filt, gradient="analytic", precision=precision)
    v, grad = smp.sample(w)
    assert v.shape == (2000,) and grad.shape == (2000, 3)
    rng_ = float(np.abs(data).max())
    # Errors, relative to the data range: the coefficients' tolerance (1e-6), float storage and
    # float evaluation (about 1e-7 each in "float"), scipy's finite differences (below 1e-8).
    # Measured: values 9e-8 (double) and 2.5e-7 (float), gradients up to 3.7e-7.
    tol = 1e-6 if precision == "double" else 2e-6
    ref_v = ref(w)
    np.testing.assert_allclose(v, ref_v, rtol=0, atol=tol * rng_)
    assert np.ptp(ref_v) > 0.5 * rng_  # something to reconstruct: the field varies over the points
    np.testing.assert_array_equal(smp.values(w), v)  # values() gives the values sample() gives
    if filt == "trilinear":  # its gradient jumps at the voxel faces: no finite-difference reference there
        return
    # World gradients: index-space errors scaled by the inverse spacing (up to 2 per world unit here).
    np.testing.assert_allclose(grad, ref.gradient(w), rtol=0, atol=4 * tol * rng_)


@pytest.mark.parametrize("geometry", list(GEOMETRIES))
def test_hessian_matches_scipy(data, geometry):
    kwargs, m = GEOMETRIES[geometry]()
    g = splinevdb.from_numpy(data, **kwargs)
    ref = Reference(data, m, 3, True)
    w = world_points(m, 500, seed=8)
    v, grad, hess = splinevdb.Sampler(g, precision="double").hessian(w)
    assert hess.shape == (500, 3, 3)
    rng_ = float(np.abs(data).max())
    np.testing.assert_allclose(v, ref(w), rtol=0, atol=1e-6 * rng_)
    np.testing.assert_allclose(grad, ref.gradient(w), rtol=0, atol=4e-6 * rng_)
    # Second differences with h = 2e-3 world units: error h^2/12 |f''''| plus the kinks of the cubic's f'''
    # (measured up to 2.3e-4 of the range).
    np.testing.assert_allclose(hess, ref.hessian(w), rtol=0, atol=1e-3 * rng_)
    np.testing.assert_allclose(hess, np.transpose(hess, (0, 2, 1)), rtol=0, atol=1e-6 * rng_)


def test_index_space_matches_scipy(data):
    g = splinevdb.from_numpy(data, spacing=(0.5, 1.25, 2.0))
    rng = np.random.default_rng(2)
    nz, ny, nx = SHAPE
    ijk = rng.uniform(-1, [nx, ny, nz], (1000, 3)).astype(np.float32)  # float32 points accepted
    v, grad = splinevdb.Sampler(g, precision="double").sample(ijk, space="index")
    padded = ndi.spline_filter(np.pad(data.astype(np.float64), PAD), order=3, mode="grid-constant")
    c = ijk.astype(np.float64)[:, ::-1].T + PAD
    ref = ndi.map_coordinates(padded, c, order=3, mode="grid-constant", prefilter=False)
    rng_ = float(np.abs(data).max())
    np.testing.assert_allclose(v, ref, rtol=0, atol=1e-6 * rng_)
    h = 1e-3
    fd = np.stack([(ndi.map_coordinates(padded, c + h * e[::-1, None], order=3, mode="grid-constant", prefilter=False)
                    - ndi.map_coordinates(padded, c - h * e[::-1, None], order=3, mode="grid-constant", prefilter=False))
                   / (2 * h) for e in np.eye(3)], axis=1)
    np.testing.assert_allclose(grad, fd, rtol=0, atol=4e-6 * rng_)


def test_coefficients_given_or_built(data):
    g = splinevdb.from_numpy(data)
    c = g.coefficients(tolerance=1e-7)
    assert c.is_coefficients and not g.is_coefficients
    w = world_points(np.eye(4), 300, seed=1)
    built = splinevdb.Sampler(g)
    given = splinevdb.Sampler(g, coefficients=c)
    assert built.coefficients is not None
    ref = Reference(data, np.eye(4), 3, True)
    np.testing.assert_allclose(given.values(w), ref(w), rtol=0, atol=2e-6 * float(np.abs(data).max()))
    np.testing.assert_allclose(built.values(w), ref(w), rtol=0, atol=2e-6 * float(np.abs(data).max()))
