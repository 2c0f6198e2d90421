"""Model check of the wall law alone (docs/model.md §5, eq. W1 → W2).

An icosphere wall with rest lengths / rest areas from the rest sphere of radius R_r is stretched
uniformly by λ; the pressure the bond network holds, measured from the vertex forces
(P = −Σ f_w·n̂_w / A) and from the virial (P = Σ f_b l_b / 3V), must match
theory.wall_pressure(λ) = (2 G T0 / R_r)(λ − λ⁻⁵). The per-food pre-stretch λ_fresh of §3 is
checked against the published values.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cellshrink import theory
from cellshrink.geometry import bond_incidence, bond_rest_areas, icosphere, mesh_edges
from cellshrink.params import ModelParams
from cellshrink.physics.wall import WallBonds, bond_force, mesh_measures, wall_bond_forces

G_APPLE = 18e6
T0_APPLE = 126e-9
R_REST = 75e-6 / 1.842  # apple rest radius
STRETCHES = (1.2, 1.5, 1.842, 2.2)

_CACHE: dict[int, tuple] = {}


def _wall(n_sub):
    if n_sub not in _CACHE:
        unit, tris = icosphere(n_sub)
        edges = mesh_edges(tris)
        rest = unit * R_REST
        l0 = np.linalg.norm(rest[edges[:, 1]] - rest[edges[:, 0]], axis=1)
        area = bond_rest_areas(rest, tris, edges)
        _CACHE[n_sub] = (unit, tris, edges.astype(np.int64), l0, area, bond_incidence(unit.shape[0], edges))
    return _CACHE[n_sub]


def _held_pressures(n_sub, lam):
    unit, tris, edges, l0, area, (start, bond, other) = _wall(n_sub)
    x = unit * lam * R_REST  # n_fluid = 0: the wall is the whole particle array
    n_w = x.shape[0]
    force = np.zeros((n_w, 3))
    kt = np.zeros(n_w)
    wall_bond_forces(x, np.zeros_like(x), 0, WallBonds(edges, l0, area, start, bond, other), G_APPLE * T0_APPLE, 0.0,
                     force, kt)
    normals = np.zeros((n_w, 3))
    volume, mesh_area = mesh_measures(x, 0, tris, normals)
    p_normal = -float(np.sum(force * normals)) / mesh_area
    length = np.linalg.norm(x[edges[:, 1]] - x[edges[:, 0]], axis=1)
    fb = np.array([bond_force(lb, a, b, G_APPLE * T0_APPLE) for lb, a, b in zip(length, l0, area)])
    p_virial = float(np.sum(fb * length)) / (3.0 * volume)
    virial_gather = -float(np.sum(force * x))  # Σ_w f_w·x_w = −Σ_b f_b l_b for central bond forces
    return p_normal, p_virial, virial_gather, float(np.sum(fb * length)), force, normals, length / l0


@pytest.mark.parametrize("n_sub", [3, 4])
@pytest.mark.parametrize("lam", STRETCHES)
def test_network_holds_theory_pressure(n_sub, lam):
    p_theory = theory.wall_pressure(lam, G_APPLE, T0_APPLE, R_REST)
    p_normal, p_virial, gathered, direct, force, normals, stretch = _held_pressures(n_sub, lam)
    np.testing.assert_allclose(stretch, lam, rtol=1e-12)  # the stretch really is uniform
    assert abs(p_normal / p_theory - 1.0) < 5e-3, (n_sub, lam, p_normal / p_theory - 1.0)
    assert abs(p_virial / p_theory - 1.0) < 5e-3, (n_sub, lam, p_virial / p_theory - 1.0)
    assert abs(gathered / direct - 1.0) < 1e-12
    # the bond forces point inward along the normals (tension holds an internal pressure)
    f_n = np.einsum("ij,ij->i", force, normals)
    assert np.all(f_n < 0.0)
    # (the vertex forces are not purely normal on the icosphere: bond lengths and rest areas vary
    # over the mesh, so only the net normal load is compared with the sphere law)


@pytest.mark.parametrize("n_sub", [3, 4])
def test_discretisation_error_is_geometric(n_sub):
    """Under uniform stretch the relative error is a property of the mesh only: same for every λ."""
    errs = []
    for lam in STRETCHES:
        p_theory = theory.wall_pressure(lam, G_APPLE, T0_APPLE, R_REST)
        p_normal, p_virial = _held_pressures(n_sub, lam)[:2]
        errs.append((p_normal / p_theory - 1.0, p_virial / p_theory - 1.0))
    errs = np.array(errs)
    assert np.ptp(errs[:, 0]) < 1e-10 and np.ptp(errs[:, 1]) < 1e-10, errs


def test_discretisation_error_shrinks_with_refinement():
    lam = 1.842
    p_theory = theory.wall_pressure(lam, G_APPLE, T0_APPLE, R_REST)
    e3 = np.abs(np.array(_held_pressures(3, lam)[:2]) / p_theory - 1.0)
    e4 = np.abs(np.array(_held_pressures(4, lam)[:2]) / p_theory - 1.0)
    assert np.all(e4 < e3), (e3, e4)


def test_wall_pressure_closed_form():
    c = 2.0 * G_APPLE * T0_APPLE / R_REST
    assert theory.wall_pressure(1.0, G_APPLE, T0_APPLE, R_REST) == 0.0
    assert abs(theory.wall_pressure(2.0, G_APPLE, T0_APPLE, R_REST) / (c * (2.0 - 1.0 / 32.0)) - 1.0) < 1e-14
    d = 1e-6
    for lam in STRETCHES:
        fd = (theory.wall_pressure(lam + d, G_APPLE, T0_APPLE, R_REST)
              - theory.wall_pressure(lam - d, G_APPLE, T0_APPLE, R_REST)) / (2 * d)
        assert abs(theory.wall_pressure_slope(lam, G_APPLE, T0_APPLE, R_REST) / fd - 1.0) < 1e-7
        p = theory.wall_pressure(lam, G_APPLE, T0_APPLE, R_REST)
        assert abs(theory.solve_stretch_at_pressure(p, G_APPLE, T0_APPLE, R_REST) - lam) < 1e-12


# food: (D0, G, T0, P_T0, λ_fresh, unstressed diameter µm, 1/λ³)
FOODS = {
    "apple": (150e-6, 18e6, 126e-9, 200e3, 1.842, 81.4, 0.160),
    "carrot": (100e-6, 33e6, 126e-9, 400e3, 1.599, 62.5, 0.244),
    "grape": (150e-6, 33e6, 62e-9, 200e3, 1.933, 77.6, 0.138),
}


@pytest.mark.parametrize("food", sorted(FOODS))
def test_fresh_stretch_per_food(food):
    d0, g, t0, p, lam_ref, d_rest_ref, inv3_ref = FOODS[food]
    lam = theory.solve_stretch_at_radius(p, g, t0, 0.5 * d0)
    assert abs(lam - lam_ref) <= 1e-3, (food, lam)
    assert abs(d0 / lam * 1e6 - d_rest_ref) <= 0.1, (food, d0 / lam * 1e6)
    assert abs(lam**-3 - inv3_ref) <= 5e-4, (food, lam**-3)
    # the solved λ satisfies the wall law at the rest radius D0/(2λ)
    assert abs(theory.wall_pressure(lam, g, t0, 0.5 * d0 / lam) / p - 1.0) < 1e-10
    # the model parameters use the same λ (presets in cellshrink.foods)
    derived = ModelParams.for_food(food).derived
    assert derived.stretch_fresh == lam
    assert abs(derived.rest_radius - 0.5 * d0 / lam) <= 1e-15


def test_solve_stretch_rejects_non_positive_turgor():
    with pytest.raises(ValueError):
        theory.solve_stretch_at_radius(0.0, G_APPLE, T0_APPLE, 75e-6)
    assert theory.solve_stretch_at_pressure(-5.0, G_APPLE, T0_APPLE, R_REST) == 1.0
    assert math.isclose(theory.sphere_volume(2.0), 32.0 * math.pi / 3.0, rel_tol=1e-15)
