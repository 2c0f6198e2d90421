"""Kick–drift–kick pieces and per-step reductions (docs/model.md §8)."""

from __future__ import annotations

import math

import numpy as np

from cellshrink.physics.integrate import (advance_density, drift, fluid_volume, kick, nearest_wall_distance,
                                          step_limits, total_acceleration, wall_normal_load)


def test_kick_drift_and_density_update():
    rng = np.random.default_rng(0)
    x, v, a = rng.normal(size=(6, 3)), rng.normal(size=(6, 3)), rng.normal(size=(6, 3))
    x0, v0 = x.copy(), v.copy()
    kick(v, a, 0.25, 4)
    np.testing.assert_array_equal(v, v0 + 0.25 * a)
    drift(x, v, 0.5, 4)
    np.testing.assert_array_equal(x, x0 + 0.5 * v)
    rho, drho = np.full(6, 1000.0), np.arange(6.0)
    advance_density(rho, drho, 4, 0.1)
    np.testing.assert_array_equal(rho, [1000.0, 1000.1, 1000.2, 1000.3, 1000.0, 1000.0])  # fluid only


def test_total_acceleration_fluid_and_wall():
    m = np.array([2.0, 4.0, 8.0])
    acc_sph = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 0]])
    fcontact = np.array([[2.0, 0, 0], [0, 0, 4.0], [8.0, 0, 0]])
    fbond = np.array([[0, 16.0, 0]])
    fself = np.array([[0, 0, 8.0]])
    acc = np.zeros((3, 3))
    fambient = np.array([[8.0, 0, 0]])
    total_acceleration(m, 2, acc_sph, (fcontact,), (fbond, fself, fambient), acc)
    np.testing.assert_array_equal(acc, [[2.0, 0, 0], [0, 1.0, 1.0], [2.0, 2.0, 1.0]])


def test_step_limits_reductions():
    v = np.array([[3.0, 4.0, 0.0], [0.0, 0.0, 1.0], [10.0, 0.0, 0.0]])  # the last is a wall particle
    acc = np.array([[0.0, 0.0, 2.0], [6.0, 8.0, 0.0], [0.0, 0.0, 0.0]])
    m = np.array([1.0, 1.0, 2.0])
    kcontact = np.array([4.0, 0.0, 8.0])
    kt_wall = np.array([0.5])
    vmax, amax, contact, spring, vrms, ke, finite = step_limits(v, acc, m, 2, kcontact, kt_wall)
    assert vmax == 5.0  # fluid only: the fast wall particle does not count
    assert amax == 10.0
    assert contact == 0.25  # min m/k over particles with contacts: 1/4 and 2/8
    assert spring == 4.0  # m_w / k_t
    assert vrms == math.sqrt((25.0 + 1.0) / 2.0)
    assert ke == 0.5 * (25.0 + 1.0) + 0.5 * 2.0 * 100.0
    assert finite
    v[1, 0] = np.inf
    assert not step_limits(v, acc, m, 2, kcontact, kt_wall)[-1]


def test_wall_normal_load_and_distances():
    n_fluid = 2
    fcontact = np.array([[9.0, 9.0, 9.0], [9.0, 9.0, 9.0], [3.0, 4.0, 0.0], [0.0, -2.0, 0.0]])
    normals = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    load, load_abs = wall_normal_load(fcontact, n_fluid, normals)
    assert load == 3.0 - 2.0 and load_abs == 5.0 + 2.0
    x = np.array([[0.0, 0, 0], [1.0, 0, 0], [3.0, 0, 0], [0.0, 0, 2.0]])
    out = np.empty(2)
    nearest_wall_distance(x, n_fluid, out)
    np.testing.assert_allclose(out, [2.0, 2.0])  # (0,0,0) to (0,0,2); (1,0,0) to (3,0,0)
    assert fluid_volume(np.array([2.0, 3.0, 7.0]), np.array([4.0, 6.0, 1.0]), 2) == 1.0


def test_owned_rows_split_fluid_and_wall_over_the_threads():
    from cellshrink.physics.integrate import owned_rows

    for parts in (1, 2, 3, 4):
        rows = [owned_rows(p, parts, 7, 12) for p in range(parts)]
        fluid = [i for lo_f, hi_f, _, _ in rows for i in range(lo_f, hi_f)]
        wall = [i for _, _, lo_w, hi_w in rows for i in range(lo_w, hi_w)]
        assert fluid == list(range(7)) and wall == list(range(7, 12))  # each row once, in order
        sizes = [hi_f - lo_f for lo_f, hi_f, _, _ in rows]
        assert max(sizes) - min(sizes) <= 1
    assert owned_rows(1, 2, 6333, 8895) == (3166, 6333, 6333 + 1281, 8895)
