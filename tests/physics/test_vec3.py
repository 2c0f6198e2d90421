"""The shared tuple vector arithmetic against numpy, and its fixed summation order."""

from __future__ import annotations

import numpy as np
from numba import njit

from cellshrink.physics.vec3 import cross, dot, scale, sub, triangle_terms


@njit(cache=False)
def _all(a, b, c):
    ta = (a[0], a[1], a[2])
    tb = (b[0], b[1], b[2])
    tc = (c[0], c[1], c[2])
    n, triple = triangle_terms(ta, tb, tc)
    return sub(ta, tb), dot(ta, tb), cross(ta, tb), scale(2.5, ta), n, triple


def test_vec3_matches_numpy():
    rng = np.random.default_rng(3)
    for _ in range(20):
        a, b, c = rng.normal(size=(3, 3))
        d, ab, axb, sa, n, triple = _all(a, b, c)
        assert np.array_equal(d, a - b)
        # component order, left to right: bit for bit the written-out sum
        assert ab == a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
        assert np.allclose(axb, np.cross(a, b), rtol=1e-14, atol=1e-15)
        assert np.array_equal(sa, 2.5 * a)
        assert np.allclose(n, np.cross(b - a, c - a), rtol=1e-13, atol=1e-14)
        assert np.isclose(triple, np.linalg.det(np.array([a, b, c])), rtol=1e-12, atol=1e-13)


def test_triangle_normal_is_outward_with_twice_the_area():
    n, triple = _all(np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 1.0]), np.array([0.0, 2.0, 1.0]))[4:]
    assert n == (0.0, 0.0, 2.0)  # area 1, +z for the counter-clockwise triangle seen from +z
    assert triple == 2.0  # 6 × the tetrahedron with the origin: 6 × (1/3 · 1 · 1) = 2
