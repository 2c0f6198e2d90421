"""Wall-only buckling benchmark (cellshrink.verify.buckling, docs/verification.md, check 11.6).

Fast checks (default run, ~5 s): the driver's nodal pressure forces equal −p ∂V/∂x by central
differences on a wall deformed by a 300-step run, and equal each triangle's p A_t n̂_t shared 1/3 to
its vertices; they carry no net force or torque; the closed forms for the published apple wall
(p_c = 796 Pa, ℓ_b = 7.65 µm; Y = 4 G T0, ν = 1/3); the uniform-dilation measurement of the W1
network on the icosphere (least-squares balancing pressure = 0.9985 × the wall law at level 4).

Physics checks (``-m physics``; ~30 s and ~70 s on one core): the benchmark wall (apple G and mass,
T0 = 0.8 µm, level 4, R_r = 40.72 µm, ℓ_b = 6.27 rest bonds) deflated under volume control buckles
at p_max = 0.715 p_c (spec: [0.6, 1.2]); before the snap it follows the wall law (0.99; slope
12.1 G T0/R_r); after the snap and 2 % more deflation it has no self-intersection; halving the
deflation rate moves p_max by −1.5 % (< 3 % required). Details: /work/scratch/buckling_report.md.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cellshrink.geometry import bond_incidence, bond_rest_areas, icosphere, mesh_edges
from cellshrink.physics.wall import WallBonds, wall_bond_forces
from cellshrink.verify import (
    benchmark_params,
    benchmark_rest_radius,
    buckling_wavelength,
    classical_buckling_pressure,
    network_moduli,
    pressure_nodal_forces,
    run_buckling,
)

G_APPLE, T_APPLE = 18e6, 126e-9


def _volume(x, tri):
    a, b, c = x[tri[:, 0]], x[tri[:, 1]], x[tri[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def _fd_volume_gradient(x, tri, h):
    """Central differences of the enclosed volume, one coordinate at a time."""
    grad = np.empty_like(x)
    for i in range(x.shape[0]):
        for d in range(3):
            xp, xm = x.copy(), x.copy()
            xp[i, d] += h
            xm[i, d] -= h
            grad[i, d] = (_volume(xp, tri) - _volume(xm, tri)) / (2.0 * h)
    return grad


@pytest.fixture(scope="module")
def deformed_wall():
    """A level-2 wall after 300 steps of a fast deflation, then roughened by 0.2 bond (generic shape)."""
    params = benchmark_params().replace(resolution={"wall_subdivisions": 2})
    res = run_buckling(params, rest_radius=benchmark_rest_radius(), rate=2e-3, imperfection=0.05,
                       drop=0.99, max_steps=300)
    assert res.steps == 300 and np.all(np.isfinite(res.positions))
    assert res.pressure[-1] > 0.0  # the controller pushes in
    bond = res.info["mean_bond"]
    x = res.positions + 0.2 * bond * np.random.default_rng(3).standard_normal(res.positions.shape)
    return x, res.triangles, float(res.pressure[-1]), bond


def test_pressure_forces_equal_minus_p_dV_dx(deformed_wall):
    x, tri, p, bond = deformed_wall
    force, vol = pressure_nodal_forces(x, tri, p)
    assert vol == pytest.approx(_volume(x, tri), rel=1e-12)
    fd = -p * _fd_volume_gradient(x, tri, 1e-3 * bond)  # V is linear in each coordinate: exact
    np.testing.assert_allclose(force, fd, rtol=0.0, atol=1e-9 * np.abs(fd).max())
    # the same as each triangle's p·A_t·n̂_t shared 1/3 to its vertices
    n_t = np.cross(x[tri[:, 1]] - x[tri[:, 0]], x[tri[:, 2]] - x[tri[:, 0]]) / 2.0  # A_t n̂_t
    thirds = np.zeros_like(x)
    for q in range(3):
        np.add.at(thirds, tri[:, q], -p * n_t / 3.0)
    np.testing.assert_allclose(force, thirds, rtol=0.0, atol=1e-12 * np.abs(thirds).max())


def test_pressure_forces_no_net_force_or_torque(deformed_wall):
    x, tri, p, _ = deformed_wall
    force, _ = pressure_nodal_forces(x, tri, p)
    scale = np.abs(force).sum()
    assert np.abs(force.sum(axis=0)).max() < 1e-13 * scale
    assert np.abs(np.cross(x - x.mean(axis=0), force).sum(axis=0)).max() < 1e-13 * scale * np.abs(x).max()


def test_closed_forms_apple_wall():
    young, nu, area_k, mu = network_moduli(G_APPLE, T_APPLE)
    assert (young, nu) == pytest.approx((4 * G_APPLE * T_APPLE, 1 / 3))
    assert area_k == pytest.approx(young / (2 * (1 - nu))) and young == pytest.approx(2 * mu * (1 + nu))
    kappa, radius = G_APPLE * T_APPLE**3 / 3, 75e-6 / 1.842
    assert classical_buckling_pressure(kappa, young, radius) == pytest.approx(796.0, rel=2e-3)  # spec: ≈ 0.8 kPa
    ell = buckling_wavelength(kappa, young, radius)
    assert ell == pytest.approx(2 * math.pi * math.sqrt(radius * T_APPLE) / 12**0.25, rel=1e-12)
    assert ell == pytest.approx(7.65e-6, rel=2e-3)  # spec: ≈ 8 µm, 2.5 bonds of 3.07 µm at level 4


def test_uniform_dilation_follows_wall_law():
    """The uniform-stretch measurement: the internal pressure P that best balances the bond forces
    of a uniformly scaled level-4 wall (least squares, P ∂V/∂x against F_bond) is the wall law
    P(λ) = (2 G T0/R)(λ − λ⁻⁵), dP/dλ(1) = 12 G T0/R = 2Y/((1 − ν)R), within 0.3 %, and the radial
    part of the balance holds at every vertex to 0.5 % of the load."""
    g, t0, radius = 18e6, 0.8e-6, benchmark_rest_radius()
    unit, tri = icosphere(4)
    edges = mesh_edges(tri)
    rest = unit * radius
    l0 = np.linalg.norm(rest[edges[:, 1]] - rest[edges[:, 0]], axis=1)
    area0 = bond_rest_areas(rest, tri, edges)
    for lam in (0.99, 1.01):
        x = rest * lam
        f, kt = np.zeros_like(x), np.zeros(x.shape[0])
        wall_bond_forces(x, np.zeros_like(x), 0, WallBonds(edges, l0, area0, *bond_incidence(x.shape[0], edges)),
                         g * t0, 0.0, f, kt)
        grad = -pressure_nodal_forces(x, tri, 1.0)[0]
        p_in = -np.sum(f * grad) / np.sum(grad * grad)
        law = 2 * g * t0 / radius * (lam - lam**-5)
        assert p_in == pytest.approx(law, rel=3e-3)
        radial = np.einsum("ij,ij->i", f + p_in * grad, unit)
        assert np.abs(radial).max() < 5e-3 * np.abs(p_in * np.einsum("ij,ij->i", grad, unit)).mean()


# ---------------------------------------------------------------------------------------------
# The benchmark runs (long)
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def benchmark_run():
    return run_buckling()


@pytest.mark.physics
def test_critical_pressure_within_spec(benchmark_run):
    r = benchmark_run
    assert r.buckled
    assert r.wavelength_bonds >= 6.0 and r.wavelength_bonds_spec >= 6.0
    young, kappa = 4 * r.info["G"] * r.info["T0"], r.info["G"] * r.info["T0"] ** 3 / 3
    assert r.p_c == pytest.approx(4 * math.sqrt(kappa * young) / r.info["rest_radius"] ** 2, rel=1e-12)
    assert 0.6 <= r.ratio <= 1.2, r.ratio  # measured 0.715
    # before the snap the sphere is uniformly compressed: the wall law within 3 % (measured 0.992: the
    # damping lag of the finite rate and a 1-2 % softening before the snap), dP/dλ ≈ 12 G T0/R_r
    assert r.law_ratio == pytest.approx(1.0, abs=0.03)
    assert r.slope == pytest.approx(12.0, rel=0.05)


@pytest.mark.physics
def test_no_self_intersection_after_snap(benchmark_run):
    r = benchmark_run
    assert r.info["final_strain"] >= r.info["strain_at_p_max"] + r.info["post_strain"]
    assert r.pressure[-1] < 0.75 * r.p_max  # on the post-buckling branch
    assert r.dimples >= 1
    assert r.self_intersections == 0


@pytest.mark.physics
def test_halved_rate_moves_p_max_by_less_than_3_percent(benchmark_run):
    slow = run_buckling(rate=0.5 * benchmark_run.info["rate"])
    assert slow.buckled
    assert slow.p_max == pytest.approx(benchmark_run.p_max, rel=0.03)
