"""Verification of the SPH smoothing kernels (cellshrink.physics.kernel, docs/model.md eq. S1).

Both kernels in KERNEL_IDS are checked for: unit normalisation over the 3-D support, compact
support with zero value and zero slope at r = 2h, the gradient factor F = (1/r) dW/dr against
central finite differences of W, and positivity / monotone decrease.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cellshrink.physics.kernel import (CUBIC_SPLINE, KERNEL_IDS, WENDLAND_C2, kernel_f, kernel_w, kernel_w_factor,
                                       kernel_w_q)

KINDS = sorted(KERNEL_IDS.items())
H_VALUES = (1.0, 1.7e-5, 3.3e-3)


def _w(r, h, kind):
    return np.array([kernel_w(float(ri), h, kind) for ri in np.atleast_1d(r)])


def _f(r, h, kind):
    return np.array([kernel_f(float(ri), h, kind) for ri in np.atleast_1d(r)])


def test_kernel_ids():
    assert KERNEL_IDS == {"wendland_c2": WENDLAND_C2, "cubic_spline": CUBIC_SPLINE}
    assert WENDLAND_C2 != CUBIC_SPLINE


@pytest.mark.parametrize("name,kind", KINDS)
@pytest.mark.parametrize("h", H_VALUES)
def test_normalisation(name, kind, h):
    """∫ W dV = ∫_0^{2h} 4π r² W(r) dr = 1 (Gauss–Legendre on each polynomial piece, exact)."""
    nodes, weights = np.polynomial.legendre.leggauss(24)
    total = 0.0
    # pieces [0, h] and [h, 2h]: both kernels are polynomial on each (cubic spline has a knot at h)
    for a, b in ((0.0, h), (h, 2.0 * h)):
        r = 0.5 * (b - a) * nodes + 0.5 * (b + a)
        total += 0.5 * (b - a) * np.sum(weights * 4.0 * math.pi * r**2 * _w(r, h, kind))
    assert abs(total - 1.0) < 1e-6, (name, h, total)
    # a finer split must give the same number (guards against a missed knot)
    r = np.linspace(0.0, 2.0 * h, 20001)
    y = 4.0 * math.pi * r**2 * _w(r, h, kind)
    trap = np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(r))
    assert abs(trap - 1.0) < 1e-6, (name, h, trap)


@pytest.mark.parametrize("name,kind", KINDS)
@pytest.mark.parametrize("h", H_VALUES)
def test_compact_support_and_zero_edge_slope(name, kind, h):
    # value and gradient factor vanish at and beyond 2h
    for r in (2.0 * h, 2.0 * h * (1 + 1e-12), 2.5 * h, 10.0 * h):
        assert kernel_w(r, h, kind) == 0.0
        assert kernel_f(r, h, kind) == 0.0
    # dW/dr = F·r → 0 as r → 2h from below, at least quadratically in the distance to the edge
    slope_scale = np.max(np.abs(_f(np.linspace(0.01, 1.99, 500) * h, h, kind) * np.linspace(0.01, 1.99, 500) * h))
    w0 = kernel_w(0.0, h, kind)
    prev = None
    for eps in (1e-1, 1e-2, 1e-3, 1e-4):
        r = 2.0 * h * (1.0 - eps)
        slope = abs(kernel_f(r, h, kind) * r)
        assert slope <= 10.0 * eps**2 * slope_scale, (name, eps, slope, slope_scale)
        assert kernel_w(r, h, kind) <= 10.0 * eps**3 * w0
        if prev is not None:
            assert slope < 0.02 * prev  # shrinks by ≥ 50x per decade of eps (order ≥ 2)
        prev = slope


@pytest.mark.parametrize("name,kind", KINDS)
@pytest.mark.parametrize("h", H_VALUES)
def test_gradient_factor_matches_finite_differences(name, kind, h):
    """F(r) = (1/r) dW/dr against central differences of kernel_w at many r (rel 1e-6)."""
    q = np.concatenate([np.linspace(0.02, 1.95, 197), [0.5, 0.999, 1.0, 1.001, 1.5]])
    r = q * h
    d = 1e-5 * h
    fd = (_w(r + d, h, kind) - _w(r - d, h, kind)) / (2.0 * d) / r
    f = _f(r, h, kind)
    rel = np.abs(f - fd) / np.abs(f)
    assert np.all(rel < 1e-6), (name, q[np.argmax(rel)], rel.max())


@pytest.mark.parametrize("name,kind", KINDS)
def test_gradient_factor_finite_at_origin(name, kind):
    h = 2.0e-5
    f0 = kernel_f(0.0, h, kind)
    assert math.isfinite(f0) and f0 < 0.0
    # continuous at r → 0
    assert abs(kernel_f(1e-9 * h, h, kind) / f0 - 1.0) < 1e-6
    # and consistent with the curvature: W(r) ≈ W(0) + ½ F(0) r² for small r
    r = 1e-3 * h
    assert abs((kernel_w(r, h, kind) - kernel_w(0.0, h, kind)) / (0.5 * f0 * r * r) - 1.0) < 1e-2


@pytest.mark.parametrize("name,kind", KINDS)
@pytest.mark.parametrize("h", H_VALUES)
def test_positive_and_decreasing(name, kind, h):
    r = np.linspace(0.0, 2.0 * h, 4001)[:-1]
    w = _w(r, h, kind)
    assert np.all(w > 0.0)
    assert np.all(np.diff(w) < 0.0)
    assert np.all(_f(r[1:], h, kind) < 0.0)


@pytest.mark.parametrize("name,kind", KINDS)
def test_scaling_with_h(name, kind):
    """W(r, h) = h⁻³ w(r/h) and F(r, h) = h⁻⁵ φ(r/h)."""
    q = np.linspace(0.0, 1.99, 50)
    w1, f1 = _w(q, 1.0, kind), _f(q, 1.0, kind)
    for h in (1e-5, 0.37, 4.0):
        np.testing.assert_allclose(_w(q * h, h, kind) * h**3, w1, rtol=1e-12, atol=0)
        np.testing.assert_allclose(_f(q * h, h, kind) * h**5, f1, rtol=1e-12, atol=0)


@pytest.mark.parametrize("name,kind", KINDS)
@pytest.mark.parametrize("h", H_VALUES)
def test_w_from_q_matches_w_from_r(name, kind, h):
    """kernel_w_q(q, kernel_w_factor(h)) — the form the force pass evaluates from the stored
    q = r/h — is W(r, h) to round-off, 0 from q = 2 on (list entries in the skin), and scales
    linearly with the factor (the force pass pre-divides it by W(Δ))."""
    q = np.concatenate([np.linspace(0.0, 2.5, 251), [0.999, 1.0, 1.001, 1.999, 2.0]])
    factor = kernel_w_factor(h, kind)
    wq = np.array([kernel_w_q(float(qi), factor, kind) for qi in q])
    w = _w(q * h, h, kind)
    inside = q < 2.0
    assert np.allclose(wq[inside], w[inside], rtol=1e-13, atol=0.0), name
    assert np.all(wq[~inside] == 0.0) and np.all(wq[inside & (q < 1.99)] > 0.0)
    assert kernel_w_q(0.7, 3.0 * factor, kind) == pytest.approx(3.0 * kernel_w(0.7 * h, h, kind), rel=1e-14)
