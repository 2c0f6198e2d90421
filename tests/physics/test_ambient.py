"""The ambient pressure on the wall (eq. A1) and the background pressure of the fluid (docs/model.md D13)."""

from __future__ import annotations

import numpy as np
import pytest

from cellshrink.physics.ambient import ambient_pressure_forces
from cellshrink.physics.fluid import PressureLaw, eos_pressure
from cellshrink.physics.interactions import PressureTerms, pressure_terms
from cellshrink.physics.wall import mesh_measures

from meshes import icosphere

P_A = 101_325.0
RADIUS = 50e-6


def _wrinkled_wall(n_fluid: int, seed: int = 3):
    """A level-2 icosphere of radius 50 µm with 5 % random radial and tangential noise, behind
    ``n_fluid`` fluid rows that the kernel must skip."""
    v, tris = icosphere(2, RADIUS)
    rng = np.random.default_rng(seed)
    v = v * (1.0 + 0.05 * rng.standard_normal((len(v), 1))) + 0.02 * RADIUS * rng.standard_normal(v.shape)
    x = np.vstack([rng.standard_normal((n_fluid, 3)) * RADIUS * 0.3, v])
    return x, tris.astype(np.int64), len(v)


def _volume(x, n_fluid, tris, n_wall):
    return mesh_measures(x, n_fluid, tris, np.zeros((n_wall, 3)))[0]


def test_ambient_force_is_minus_gradient_of_pressure_times_volume():
    x, tris, n_wall = _wrinkled_wall(7)
    f = np.zeros((n_wall, 3))
    ambient_pressure_forces(x, 7, tris, P_A, f)
    step = 1e-6 * RADIUS
    for w in (0, 5, 17, n_wall - 1):
        for d in range(3):
            xp, xm = x.copy(), x.copy()
            xp[7 + w, d] += step
            xm[7 + w, d] -= step
            grad = P_A * (_volume(xp, 7, tris, n_wall) - _volume(xm, 7, tris, n_wall)) / (2 * step)
            assert f[w, d] == pytest.approx(-grad, rel=1e-6, abs=1e-9 * P_A * RADIUS**2)


def test_ambient_force_has_no_net_force_or_torque_and_points_inward():
    x, tris, n_wall = _wrinkled_wall(0)
    f = np.zeros((n_wall, 3))
    ambient_pressure_forces(x, 0, tris, P_A, f)
    scale = P_A * RADIUS**2
    np.testing.assert_allclose(f.sum(axis=0), 0.0, atol=1e-12 * scale)
    np.testing.assert_allclose(np.cross(x, f).sum(axis=0), 0.0, atol=1e-12 * scale * RADIUS)
    centred = x - x.mean(axis=0)
    assert np.all(np.einsum("ij,ij->i", f, centred) < 0.0)  # inward everywhere on a star-shaped wall


def test_projected_area_is_the_normal_load_per_pressure():
    v, tris = icosphere(4, RADIUS)
    tris = tris.astype(np.int64)
    f = np.zeros((len(v), 3))
    projected = ambient_pressure_forces(v, 0, tris, P_A, f)
    normals = np.zeros((len(v), 3))
    _, area = mesh_measures(v, 0, tris, normals)
    # the returned area turns the ambient normal load into −p_a × area exactly ...
    assert float(np.einsum("ij,ij->", f, normals)) == pytest.approx(-P_A * projected, rel=1e-12)
    # ... and on a fine sphere it is the mesh area to within its curvature (1 − O(edge²/R²))
    assert projected == pytest.approx(area, rel=2e-3)
    assert projected < area
    assert ambient_pressure_forces(v, 0, tris, 0.0, f) == projected  # the area does not depend on p_a
    assert not f.any()


def test_background_pressure_shifts_the_momentum_pressure_only():
    """p_a enters P/ρ² of the momentum equation (A1); the artificial pressure's R_i (F8) stays that of the gauge pressure."""
    rho = np.array([999.0, 1000.0, 1000.5])
    n = len(rho)
    pr, inv, tensile = terms = PressureTerms(np.zeros(n), np.zeros(n), np.zeros(n))
    pressure_terms(rho, n, PressureLaw(1000.0, 20e6, 5e4, False, 0.0, 0.2), terms)
    gauge = eos_pressure(rho, 1000.0, 20e6)
    np.testing.assert_allclose(pr, (gauge + 5e4) / rho**2, rtol=1e-14)
    # the artificial pressure (F8) follows the gauge pressure: particle 0 (−20 kPa) is water in
    # tension, with or without the ambient that shifts the momentum pressure above zero
    with_ambient = tensile.copy()
    assert with_ambient[0] == pytest.approx(0.2 * 20e3 / 999.0**2, rel=1e-12) and with_ambient[1:].sum() == 0.0
    pressure_terms(rho, n, PressureLaw(1000.0, 20e6, 0.0, False, 0.0, 0.2), terms)
    np.testing.assert_array_equal(tensile, with_ambient)
    np.testing.assert_allclose(pr, gauge / rho**2, rtol=1e-14)
