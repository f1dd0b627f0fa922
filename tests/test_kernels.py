"""Cubic spline kernel: normalisation, gradient, compact support; the njit spline equals a slow twin."""

import math

import numpy as np
import pytest

from mpfluids.kernels import cubic_dw, cubic_pair, cubic_w, kernel_gradient, kernel_value, lattice_number_density
from mpfluids.lattice import site_offsets


def twin_w(r, h):
    """The spline as docs/method.md writes it, one branch per piece, in plain Python."""
    q, k = r / h, 8.0 / (math.pi * h**3)
    if q <= 0.5:
        return k * (6 * q**3 - 6 * q**2 + 1)
    return 2 * k * (1 - q) ** 3 if q <= 1 else 0.0


def twin_dw(r, h):
    """d/dr of :func:`twin_w`, differentiated by hand."""
    q, k = r / h, 8.0 / (math.pi * h**3)
    if q <= 0.5:
        return k * (18 * q**2 - 12 * q) / h
    return -6 * k * (1 - q) ** 2 / h if q <= 1 else 0.0


@pytest.mark.parametrize("h", [0.2, 1.0, 2.5])
def test_integrates_to_one(h):
    # Radial quadrature of 4 pi r^2 W(r) on [0, h].
    r = np.linspace(0.0, h, 200001)
    integral = np.trapezoid(4 * np.pi * r**2 * kernel_value(r, h), r)
    assert integral == pytest.approx(1.0, abs=1e-8)


def test_integrates_to_one_on_a_3d_grid():
    h, s = 0.2, 0.2 / 40
    ax = (np.arange(-41, 42)) * s
    gx, gy, gz = np.meshgrid(ax, ax, ax, indexing="ij")
    assert np.sum(kernel_value(np.sqrt(gx**2 + gy**2 + gz**2), h)) * s**3 == pytest.approx(1.0, rel=1e-3)


def test_gradient_matches_finite_differences(rng):
    h, eps = 0.2, 1e-6
    pts = rng.uniform(-h, h, size=(200, 3))
    pts = pts[np.linalg.norm(pts, axis=1) > 1e-3]
    g = kernel_gradient(pts, h)
    fd = np.empty_like(pts)
    for c in range(3):
        e = np.zeros(3)
        e[c] = eps
        fd[:, c] = (kernel_value(np.linalg.norm(pts + e, axis=1), h) - kernel_value(np.linalg.norm(pts - e, axis=1), h)) / (2 * eps)
    assert np.allclose(g, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())


def test_compact_support_and_continuity():
    h = 0.3
    assert kernel_value(np.array([h, 1.0001 * h, 5 * h]), h).tolist() == [0.0, 0.0, 0.0]
    assert np.all(kernel_gradient(np.array([[h * 1.01, 0, 0], [0, 0, 3 * h]]), h) == 0)
    # Continuous at the knot q = 1/2 and at q = 1 (value and derivative).
    for q in (0.5, 1.0):
        lo, hi = kernel_value(np.array([q * h - 1e-9, q * h + 1e-9]), h)
        assert lo == pytest.approx(hi, abs=1e-6)
        assert cubic_dw(q * h - 1e-9, h) == pytest.approx(cubic_dw(q * h + 1e-9, h), abs=1e-4)
    assert np.all(kernel_value(np.linspace(0, h, 100), h) >= 0)


def test_spline_equals_the_slow_twin(rng):
    h = 0.2
    r = np.concatenate([rng.uniform(0, 1.2 * h, 500), [0.0, 0.5 * h, h]])
    twin = np.array([twin_w(x, h) for x in r])
    assert np.array([cubic_w(x, h) for x in r]) == pytest.approx(twin, rel=1e-14, abs=1e-14)
    assert kernel_value(r.reshape(-1, 1), h)[:, 0] == pytest.approx(twin, rel=1e-14, abs=1e-14)
    dw = np.array([twin_dw(x, h) for x in r])
    assert np.array([cubic_dw(x, h) for x in r]) == pytest.approx(dw, rel=1e-12, abs=1e-10)
    rv = np.column_stack([r, np.zeros_like(r), np.zeros_like(r)])
    assert kernel_gradient(rv, h)[r > 0, 0] == pytest.approx(dw[r > 0], rel=1e-12, abs=1e-10)


def test_lattice_sum_close_to_inverse_volume():
    # For h = 2d the lattice kernel sum is within 0.01% of 1/d^3 (it is not exact).
    d = 0.1
    assert lattice_number_density(d, 2 * d) * d**3 == pytest.approx(1.0, rel=1e-4)
    # ... and is the twin's sum over the 7^3 sites around a site (h = 2d reaches 2 sites).
    twin = sum(twin_w(np.linalg.norm(o), 2 * d) for o in site_offsets(3, d))
    assert lattice_number_density(d, 2 * d) == pytest.approx(twin, rel=1e-13)


def test_rejects_bad_support():
    with pytest.raises(ValueError, match="support radius"):
        kernel_value(np.ones(3), 0.0)


def test_pair_form_equals_value_and_derivative_over_r(rng):
    # The simulation's one-sqrt pair form against the two scalar functions, on both pieces
    # of the spline, at its joint q = 1/2 and at r = 0 (no self-force).
    h = 0.2
    r = np.concatenate([rng.uniform(0, h, 2000), [0.5 * h, 1e-9 * h, 0.999999 * h]])
    for ri in r:
        w, g = cubic_pair(ri * ri, h)
        assert w == pytest.approx(cubic_w(ri, h), rel=1e-12, abs=1e-12)
        assert g == pytest.approx(cubic_dw(ri, h) / ri, rel=1e-9, abs=1e-6)
    assert cubic_pair(0.0, h) == (cubic_w(0.0, h), 0.0)
