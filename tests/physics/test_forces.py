"""Verification of the pair laws and the force loops.

* contact law (coupling.py): force = −dU/dr, sign regions, stiffness = |df/dr|;
* bond law (wall.py): force = dU/dl, tangent stiffness = df/dl, small-strain stiffness;
* SPH pressure force (interactions.pair_forces) = −∇ of the internal energy Σ m u(ρ) with
  summation density (exact variational consistency of eq. F4);
* Morris viscosity: Galilean invariance, zero net force, dissipation, Laplacian magnitude;
* Newton's third law of pair_forces (fluid + wall), of wall_bond_forces, and of implicit_dashpot,
  plus the exact exp(−2γ dt/m) decay of one bond, and the dashpot's blocked sweep order (D16)
  against a plain serial sweep, on one thread and on two;
* continuity_rates for rigid motions and a uniform expansion.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from cellshrink.geometry import bond_incidence, bond_rest_areas, icosphere, icosphere_along_curve, mesh_edges
from cellshrink.physics.coupling import ContactLaw, contact_force, contact_potential, contact_stiffness
from cellshrink.physics.fluid import FluidLaw, PressureLaw, summation_density
from cellshrink.physics.interactions import PairForces, PressureTerms, continuity_rates, pair_forces, pressure_terms
from cellshrink.physics.kernel import KERNEL_IDS, kernel_f, kernel_w
from cellshrink.physics.neighbours import build_neighbour_list, fluid_ends, neighbour_list
from cellshrink.physics.self_contact import SelfContactLaw
from cellshrink.physics.wall import (DASHPOT_BLOCKS, WallBonds, bond_energy, bond_force, bond_tangent_stiffness,
                                     dashpot_sweep_order, dashpot_workspace, implicit_dashpot, wall_bond_forces)

KINDS = sorted(KERNEL_IDS.items())

# physical-ish scales (apple cell, docs/model.md §2)
DELTA = 1.0e-5  # fluid spacing
RHO0 = 1000.0
K_EOS = 20e6
G_T = 18e6 * 126e-9


# ----------------------------------------------------------------------------- contact law (C1)
R0 = 1.0e-5
RC = 1.5 * R0
D_REP = 3.0e-6
D_ATT = 0.1 * D_REP


def _contact_r_samples():
    eps = 1e-7 * R0
    r = np.linspace(0.5 * R0, RC, 400)[1:-1]
    keep = (np.abs(r - R0) > 2 * eps * 50) & (np.abs(r - RC) > 2 * eps * 50)
    return r[keep], eps


def test_contact_force_is_minus_potential_gradient():
    r, eps = _contact_r_samples()
    f = np.array([contact_force(x, R0, RC, D_REP, D_ATT) for x in r])
    fd = np.array([-(contact_potential(x + eps, R0, RC, D_REP, D_ATT)
                     - contact_potential(x - eps, R0, RC, D_REP, D_ATT)) / (2 * eps) for x in r])
    scale = np.abs(f).max()
    assert np.all(np.abs(f - fd) <= 1e-7 * scale + 1e-6 * np.abs(f)), np.abs(f - fd).max() / scale
    # pointwise relative agreement away from the zero crossing at r0
    far = np.abs(r - R0) > 0.02 * R0
    assert np.all(np.abs(f[far] - fd[far]) <= 1e-6 * np.abs(f[far]))


def test_contact_potential_continuous_at_r0():
    assert contact_potential(R0, R0, RC, D_REP, D_ATT) == 0.0
    left = contact_potential(R0 * (1 - 1e-9), R0, RC, D_REP, D_ATT)
    right = contact_potential(R0 * (1 + 1e-9), R0, RC, D_REP, D_ATT)
    assert abs(left) < 1e-12 * D_REP and abs(right) < 1e-12 * D_REP


def test_contact_force_signs_and_cutoff():
    r_rep = np.linspace(0.5 * R0, R0, 101)[:-1]
    r_att = np.linspace(R0, RC, 101)[1:-1]
    assert all(contact_force(x, R0, RC, D_REP, D_ATT) > 0.0 for x in r_rep)  # repulsive
    assert all(contact_force(x, R0, RC, D_REP, D_ATT) < 0.0 for x in r_att)  # attractive
    assert contact_force(R0, R0, RC, D_REP, D_ATT) == 0.0
    for x in (RC, RC * (1 + 1e-12), 2 * RC, 10 * RC):
        assert contact_force(x, R0, RC, D_REP, D_ATT) == 0.0
        assert contact_potential(x, R0, RC, D_REP, D_ATT) == 0.0
        assert contact_stiffness(x, R0, RC, D_REP, D_ATT) == 0.0
    # closed-form value: f(r0/2) = D_rep (16 − 4) / (r0/2)
    assert abs(contact_force(0.5 * R0, R0, RC, D_REP, D_ATT) / (24.0 * D_REP / R0) - 1.0) < 1e-14
    # attraction uses D_att: f(√2 r0) = D_att (1/4 − 1/2)/(√2 r0)
    x = math.sqrt(2.0) * R0
    assert abs(contact_force(x, R0, RC, D_REP, D_ATT) / (-0.25 * D_ATT / x) - 1.0) < 1e-12


def test_contact_stiffness_matches_finite_differences():
    r, eps = _contact_r_samples()
    k = np.array([contact_stiffness(x, R0, RC, D_REP, D_ATT) for x in r])
    fd = np.array([abs(contact_force(x + eps, R0, RC, D_REP, D_ATT)
                       - contact_force(x - eps, R0, RC, D_REP, D_ATT)) / (2 * eps) for x in r])
    # |df/dr| has a zero at r = r0·sqrt(5/3) (attractive minimum); compare with an absolute floor
    scale = k.max()
    assert np.all(np.abs(k - fd) <= 1e-6 * scale), np.abs(k - fd).max() / scale
    far = np.abs(r / R0 - math.sqrt(5.0 / 3.0)) > 0.02
    assert np.all(np.abs(k[far] - fd[far]) <= 1e-5 * k[far])


# ----------------------------------------------------------------------------- bond law (W1)
L0 = 4.0e-6
A_B = 1.3e-11


def test_bond_force_is_energy_gradient():
    lam = np.linspace(0.6, 2.6, 201)
    lam = lam[np.abs(lam - 1.0) > 1e-3]
    d = 1e-6 * L0
    for l in lam * L0:
        f = bond_force(l, L0, A_B, G_T)
        fd = (bond_energy(l + d, L0, A_B, G_T) - bond_energy(l - d, L0, A_B, G_T)) / (2 * d)
        assert abs(f - fd) <= 1e-6 * abs(f), (l / L0, f, fd)
        assert (f > 0) == (l > L0)  # tension when stretched, compression when shortened
    assert bond_force(L0, L0, A_B, G_T) == 0.0
    assert bond_energy(L0, L0, A_B, G_T) == 0.0


def test_bond_tangent_stiffness_matches_finite_differences():
    d = 1e-6 * L0
    for lam in np.linspace(0.6, 2.6, 101):
        l = lam * L0
        kt = bond_tangent_stiffness(l, L0, A_B, G_T)
        fd = (bond_force(l + d, L0, A_B, G_T) - bond_force(l - d, L0, A_B, G_T)) / (2 * d)
        assert abs(kt - fd) <= 1e-6 * kt, (lam, kt, fd)


def test_bond_small_strain_stiffness():
    k_exact = 12.0 * G_T * A_B / L0**2
    assert abs(bond_tangent_stiffness(L0, L0, A_B, G_T) / k_exact - 1.0) < 1e-14
    for e in (1e-4, -1e-4, 1e-5):
        f = bond_force(L0 * (1 + e), L0, A_B, G_T)
        assert abs(f / (k_exact * e * L0) - 1.0) < 5 * abs(e)
    # closed form at λ = 2: f = (2 G T0 A/l0)(8 − 1/8)
    assert abs(bond_force(2 * L0, L0, A_B, G_T) / (2 * G_T * A_B / L0 * 7.875) - 1.0) < 1e-14


# ----------------------------------------------------------------------------- SPH helpers
def _jittered_lattice(n_side, spacing, jitter, seed):
    rng = np.random.default_rng(seed)
    g = np.arange(n_side) * spacing
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    return x + rng.uniform(-jitter, jitter, x.shape) * spacing


def _density(x, m, n_fluid, start, nbr, h, kind):
    rho = np.zeros(x.shape[0])
    out = np.zeros(n_fluid)
    summation_density(x, m, n_fluid, start, nbr, h, kind, out)
    rho[:n_fluid] = out
    return rho


def _continuity(x, v, m, rho, n_fluid, start, nbr, h, kind, diffusion, corrected, drho):
    """The continuity pass with the list's fluid ends and fresh per-entry buffers."""
    continuity_rates(x, v, m, rho, n_fluid, neighbour_list(start, nbr, n_fluid),
                     FluidLaw(h, kind, 0.0, h / 1.3, diffusion, corrected), drho)


def _forces(x, v, m, rho, n_fluid, start, nbr, h, kind, modulus=K_EOS, mu=0.0, clamp=False,
            r0=R0, rc=RC, d_rep=D_REP, d_att=D_ATT, tensile_eps=0.0):
    n = x.shape[0]
    acc = np.zeros((n, 3))
    fc = np.zeros((n, 3))
    kc = np.zeros(n)
    # the engine's sequence: kernel factors from the continuity pass, per-particle pressure terms,
    # then the force pass
    nl = neighbour_list(start, nbr, n_fluid)
    fluid = FluidLaw(h, kind, mu, h / 1.3, 0.0, False)
    continuity_rates(x, v, m, rho, n_fluid, nl, fluid, np.zeros(n))
    terms = PressureTerms(np.zeros(n_fluid), np.zeros(n_fluid), np.zeros(n_fluid))
    pressure_terms(rho, n_fluid, PressureLaw(RHO0, modulus, 0.0, clamp, 0.0, tensile_eps), terms)
    n_wall = n - n_fluid
    no_self_contact = SelfContactLaw(0.0, 0.0, np.zeros(n_wall + 1, np.int64), np.zeros(0, np.int64))
    pair_forces(x, v, m, n_fluid, nl, fluid, terms, ContactLaw(r0, rc, d_rep, d_att), no_self_contact,
                PairForces(acc, fc, kc, np.zeros((n_wall, 3))))
    return acc, fc, kc


def _internal_energy(x, m, n, start, nbr, h, kind):
    rho = _density(x, m, n, start, nbr, h, kind)[:n]
    u = K_EOS / RHO0 * np.log(rho) + K_EOS / rho  # du/dρ = P/ρ²
    return float(np.sum(m[:n] * u))


# ----------------------------------------------------------------------------- SPH pressure (F4)
@pytest.mark.parametrize("name,kind", KINDS)
def test_pressure_force_is_minus_energy_gradient(name, kind):
    x = _jittered_lattice(4, DELTA, 0.15, seed=3)[:60].copy()  # 60 particles
    n = x.shape[0]
    h = 1.3 * DELTA
    rng = np.random.default_rng(7)
    m = RHO0 * DELTA**3 * rng.uniform(0.9, 1.1, n)  # unequal masses
    is_wall = np.zeros(n, dtype=np.uint8)
    # generous cutoff so the list stays valid for the perturbed positions
    start, nbr = build_neighbour_list(x, is_wall, 2.0 * h + 0.1 * DELTA, 2.0 * h + 0.1 * DELTA)[:2]
    rho = _density(x, m, n, start, nbr, h, kind)
    acc, _, _ = _forces(x, np.zeros_like(x), m, rho, n, start, nbr, h, kind)
    force = m[:, None] * acc
    assert np.abs(force).max() > 0.0
    d = 1e-5 * DELTA
    for i in (0, 21, 22, 37, 59):
        for ax in range(3):
            xp = x.copy()
            xm = x.copy()
            xp[i, ax] += d
            xm[i, ax] -= d
            grad = (_internal_energy(xp, m, n, start, nbr, h, kind)
                    - _internal_energy(xm, m, n, start, nbr, h, kind)) / (2 * d)
            scale = np.abs(force[i]).max()
            assert abs(force[i, ax] + grad) <= 1e-5 * scale, (name, i, ax, force[i, ax], -grad)


# ----------------------------------------------------------------------------- viscosity (F5)
def _lattice_cloud(n_side=9, seed=11, jitter=0.1):
    x = _jittered_lattice(n_side, DELTA, jitter, seed)
    n = x.shape[0]
    h = 1.3 * DELTA
    m = np.full(n, RHO0 * DELTA**3)
    start, nbr = build_neighbour_list(x, np.zeros(n, np.uint8), 2.0 * h, 2.0 * h)[:2]
    return x, n, h, m, start, nbr


@pytest.mark.parametrize("name,kind", KINDS)
def test_viscous_uniform_velocity_gives_zero(name, kind):
    x, n, h, m, start, nbr = _lattice_cloud(6)
    rho = _density(x, m, n, start, nbr, h, kind)
    v = np.tile([0.3, -0.7, 1.1], (n, 1))
    acc, _, _ = _forces(x, v, m, rho, n, start, nbr, h, kind, modulus=0.0, mu=0.1)
    assert np.all(acc == 0.0)


@pytest.mark.parametrize("name,kind", KINDS)
def test_viscous_shear_conserves_momentum_and_dissipates(name, kind):
    x, n, h, m, start, nbr = _lattice_cloud(7)
    rho = _density(x, m, n, start, nbr, h, kind)
    gamma = 1.0e3
    v = np.zeros_like(x)
    v[:, 0] = gamma * x[:, 1]
    v[:, 2] = -0.4 * gamma * x[:, 0]
    acc, _, _ = _forces(x, v, m, rho, n, start, nbr, h, kind, modulus=0.0, mu=0.1)
    f = m[:, None] * acc
    assert np.abs(f).sum() > 0.0
    assert np.all(np.abs(f.sum(axis=0)) <= 1e-12 * np.abs(f).sum())
    power = float(np.sum(f * v))
    assert power < 0.0
    # the shear field does not hold a uniform velocity: power is a sizeable fraction of the scale
    assert -power > 1e-3 * np.sum(np.abs(f) * np.abs(v))


@pytest.mark.parametrize("name,kind", KINDS)
def test_viscous_laplacian_magnitude(name, kind):
    """v_x = y² on an unjittered lattice: Morris term → (μ/ρ) ∇²v_x = 2μ/ρ in the interior."""
    x, n, h, m, start, nbr = _lattice_cloud(11, jitter=0.0)
    rho = _density(x, m, n, start, nbr, h, kind)
    mu, a = 0.1, 1.0e6
    v = np.zeros_like(x)
    y0 = x[:, 1].mean()
    v[:, 0] = a * (x[:, 1] - y0) ** 2
    acc, _, _ = _forces(x, v, m, rho, n, start, nbr, h, kind, modulus=0.0, mu=mu)
    c = x.mean(axis=0)
    interior = np.all(np.abs(x - c) <= 5 * DELTA - 2.0 * h, axis=1)
    assert interior.sum() >= 8
    expected = 2.0 * mu * a / rho[:n][interior]
    rel = acc[interior, 0] / expected - 1.0
    assert np.all(np.abs(rel) < 0.05), rel
    assert np.all(np.abs(acc[interior, 1:]) < 1e-6 * expected[:, None])


# ----------------------------------------------------------------------------- Newton's third law
def _mixed_cloud(seed=5):
    """Fluid above a flat sheet of wall particles, some within the contact cutoff (fluid first)."""
    rng = np.random.default_rng(seed)
    fluid = _jittered_lattice(5, DELTA, 0.2, seed) + np.array([0.0, 0.0, 0.9 * DELTA])
    g = (np.arange(9) - 2) * 0.6 * DELTA
    wall = np.stack(np.meshgrid(g, g, [0.0], indexing="ij"), axis=-1).reshape(-1, 3)
    wall += rng.normal(0.0, 0.05 * DELTA, wall.shape)
    x = np.concatenate([fluid, wall])
    n_f = fluid.shape[0]
    is_wall = np.zeros(x.shape[0], np.uint8)
    is_wall[n_f:] = 1
    m = np.concatenate([RHO0 * DELTA**3 * rng.uniform(0.8, 1.2, n_f),
                        rng.uniform(0.5, 2.0, wall.shape[0]) * 1e-13])
    rho = np.zeros(x.shape[0])
    rho[:n_f] = RHO0 * rng.uniform(0.97, 1.05, n_f)
    v = rng.normal(0.0, 0.05, x.shape)
    return x, v, m, rho, n_f, is_wall


@pytest.mark.parametrize("clamp", [False, True])
@pytest.mark.parametrize("name,kind", KINDS)
def test_pair_forces_newton_third_law(name, kind, clamp):
    x, v, m, rho, n_f, is_wall = _mixed_cloud()
    h = 1.3 * DELTA
    start, nbr = build_neighbour_list(x, is_wall, 2.0 * h, RC)[:2]
    acc, fc, kc = _forces(x, v, m, rho, n_f, start, nbr, h, kind, mu=0.1, clamp=clamp)
    assert np.all(acc[n_f:] == 0.0)  # wall gets no SPH acceleration
    n_contact = int(np.count_nonzero(np.abs(fc[n_f:]).sum(axis=1)))
    assert n_contact >= 10, "the cloud must exercise the contact law"
    assert np.any(fc[:n_f] @ [0, 0, 1] > 0) and np.all(kc[:n_f][np.abs(fc[:n_f]).sum(axis=1) > 0] > 0)
    f = m[:, None] * acc + fc
    scale = np.abs(m[:, None] * acc).sum() + np.abs(fc).sum()
    total = f.sum(axis=0)
    assert np.all(np.abs(total) <= 1e-12 * scale), total / scale
    # the contact part alone also balances (pairwise antisymmetric)
    assert np.all(np.abs(fc.sum(axis=0)) <= 1e-12 * np.abs(fc).sum())
    # and the angular momentum of the central pair forces is conserved as well (pressure + contact)
    acc0, fc0, _ = _forces(x, np.zeros_like(v), m, rho, n_f, start, nbr, h, kind, mu=0.0, clamp=clamp)
    f0 = m[:, None] * acc0 + fc0
    torque = np.cross(x, f0).sum(axis=0)
    assert np.all(np.abs(torque) <= 1e-11 * np.abs(np.cross(x, f0)).sum())


@pytest.mark.parametrize("name,kind", KINDS)
def test_artificial_pressure_under_tension(name, kind):
    """Eq. F8: off where every pressure is positive (bitwise the plain forces); under tension
    the extra term is the Monaghan formula, equal and opposite, and pushes close pairs apart."""
    x, v, m, rho, n_f, is_wall = _mixed_cloud()
    h = 1.3 * DELTA
    start, nbr = build_neighbour_list(x, is_wall, 2.0 * h, RC)[:2]
    plain = _forces(x, v, m, rho, n_f, start, nbr, h, kind, mu=0.1)
    rho_pos = rho.copy()
    rho_pos[:n_f] = np.maximum(rho[:n_f], RHO0 * 1.001)
    for a, b in zip(_forces(x, v, m, rho_pos, n_f, start, nbr, h, kind, mu=0.1),
                    _forces(x, v, m, rho_pos, n_f, start, nbr, h, kind, mu=0.1, tensile_eps=0.2)):
        assert np.array_equal(a, b)
    assert np.any(rho[:n_f] < RHO0)  # the cloud has particles under tension
    with_term = _forces(x, v, m, rho, n_f, start, nbr, h, kind, mu=0.1, tensile_eps=0.2)
    extra = m[:, None] * (with_term[0] - plain[0])
    assert np.abs(extra).sum() > 0.0
    assert np.all(np.abs(extra.sum(axis=0)) <= 1e-12 * np.abs(extra).sum())
    # two fluid particles alone at 0.8 Δ, both at −100 kPa: the term against the formula
    pos = np.array([[0.0, 0.0, 0.0], [0.8 * DELTA, 0.0, 0.0]])
    mm = np.full(2, RHO0 * DELTA**3)
    rr = np.full(2, RHO0 * (1.0 - 100e3 / K_EOS))
    s2, n2 = build_neighbour_list(pos, np.zeros(2, np.uint8), 2.0 * h, RC)[:2]
    a0 = _forces(pos, np.zeros((2, 3)), mm, rr, 2, s2, n2, h, kind)[0]
    a1 = _forces(pos, np.zeros((2, 3)), mm, rr, 2, s2, n2, h, kind, tensile_eps=0.2)[0]
    r_ij = 2 * 0.2 * 100e3 / rr[0] ** 2
    f = (kernel_w(0.8 * DELTA, h, kind) / kernel_w(h / 1.3, h, kind)) ** 4
    expected = -mm[1] * r_ij * f * kernel_f(0.8 * DELTA, h, kind) * (-0.8 * DELTA)  # x_0 − x_1 = −0.8 Δ
    assert (a1 - a0)[0, 0] == pytest.approx(expected, rel=1e-12)
    assert (a1 - a0)[0, 0] < 0.0 and (a1 - a0)[1, 0] > 0.0  # repulsive: particle 0 pushed to −x


def _wall_setup(n_sub=2, radius=40e-6, n_fluid=4, perturb=0.08, seed=2):
    rng = np.random.default_rng(seed)
    unit, tris = icosphere(n_sub)
    edges = mesh_edges(tris)
    rest = unit * (radius / 1.8)
    l0 = np.linalg.norm(rest[edges[:, 1]] - rest[edges[:, 0]], axis=1)
    area = bond_rest_areas(rest, tris, edges)
    inc = bond_incidence(unit.shape[0], edges)
    xw = unit * radius * (1.0 + perturb * rng.uniform(-1, 1, (unit.shape[0], 1)))
    xw += rng.normal(0.0, perturb * 0.2 * l0.mean(), xw.shape)
    x = np.concatenate([rng.normal(0.0, 1e-6, (n_fluid, 3)), xw])
    return x, edges.astype(np.int64), l0, area, inc, tris


@pytest.mark.parametrize("gamma", [0.0, 5e-6])
def test_wall_bond_forces_sum_to_zero(gamma):
    x, bonds, l0, area, (s, b, o), _ = _wall_setup()
    nf = 4
    n_w = x.shape[0] - nf
    rng = np.random.default_rng(9)
    v = rng.normal(0.0, 0.1, x.shape)
    force = np.zeros((n_w, 3))
    kt = np.zeros(n_w)
    wall_bond_forces(x, v, nf, WallBonds(bonds, l0, area, s, b, o), G_T, gamma, force, kt)
    assert np.abs(force).max() > 0.0
    assert np.all(np.abs(force.sum(axis=0)) <= 1e-12 * np.abs(force).sum())
    # reference: per-bond evaluation scattered to both ends
    ref = np.zeros_like(force)
    for (j, k), l0b, ab in zip(bonds, l0, area):
        dxv = x[nf + k] - x[nf + j]
        length = np.linalg.norm(dxv)
        c = bond_force(length, l0b, ab, G_T) / length
        if gamma > 0:
            c += gamma * np.dot(v[nf + k] - v[nf + j], dxv) / length / length
        ref[j] += c * dxv
        ref[k] -= c * dxv
    np.testing.assert_allclose(force, ref, rtol=1e-10, atol=1e-12 * np.abs(ref).max())
    # largest tangent stiffness per wall particle
    kt_ref = np.zeros(n_w)
    for (j, k), l0b, ab in zip(bonds, l0, area):
        kb = bond_tangent_stiffness(np.linalg.norm(x[nf + k] - x[nf + j]), l0b, ab, G_T)
        kt_ref[j] = max(kt_ref[j], kb)
        kt_ref[k] = max(kt_ref[k], kb)
    np.testing.assert_allclose(kt, kt_ref, rtol=1e-13, atol=0)


def _momentum_ke(v, m):
    return (m[:, None] * v).sum(axis=0), 0.5 * float(np.sum(m[:, None] * v * v))


def test_implicit_dashpot_conserves_momentum_and_dissipates():
    x, bonds, _, _, _, _ = _wall_setup()
    nf = 4
    rng = np.random.default_rng(4)
    m = np.concatenate([np.full(nf, 1e-12), rng.uniform(0.5, 2.0, x.shape[0] - nf) * 1e-13])
    v = rng.normal(0.0, 0.2, x.shape)
    v_fluid = v[:nf].copy()
    p0, ke0 = _momentum_ke(v, m)
    scale = np.sum(m * np.linalg.norm(v, axis=1))
    ke_prev = ke0
    for gamma, dt in ((5e-6, 1e-8), (5e-6, 1e-6), (1e-3, 1e-6)):  # weak to overdamped
        implicit_dashpot(x, v, m, nf, bonds, gamma, dt)
        p, ke = _momentum_ke(v, m)
        assert np.all(np.abs(p - p0) <= 1e-13 * scale), (p - p0) / scale
        assert ke <= ke_prev
        ke_prev = ke
    assert ke_prev < 0.999 * ke0
    np.testing.assert_array_equal(v[:nf], v_fluid)  # fluid untouched


@pytest.mark.parametrize("gamma,dt", [(5e-6, 1e-8), (5e-6, 4e-8), (1e-6, 2e-8), (5e-6, 1e-7)])
def test_implicit_dashpot_single_bond_exact_decay(gamma, dt):
    rng = np.random.default_rng(1)
    mw = 2.7e-13
    nf = 2
    x = np.concatenate([np.zeros((nf, 3)), rng.normal(0.0, 1e-5, (2, 3))])
    v = np.concatenate([np.zeros((nf, 3)), rng.normal(0.0, 0.3, (2, 3))])
    m = np.array([1.0, 1.0, mw, mw])
    bonds = np.array([[0, 1]], dtype=np.int64)
    e = (x[3] - x[2]) / np.linalg.norm(x[3] - x[2])
    rel0 = v[3] - v[2]
    vn0 = np.dot(rel0, e)
    vt0 = rel0 - vn0 * e
    com0 = v[2] + v[3]
    implicit_dashpot(x, v, m, nf, bonds, gamma, dt)
    rel = v[3] - v[2]
    vn = np.dot(rel, e)
    decay = math.exp(-2.0 * gamma * dt / mw)  # 2γdt/m from 0.15 to 3.7
    assert 0.02 < decay < 0.9
    assert abs(vn / (vn0 * decay) - 1.0) < 1e-12, (vn / vn0, decay)
    np.testing.assert_allclose(rel - vn * e, vt0, rtol=0, atol=1e-14 * np.linalg.norm(rel0))
    np.testing.assert_allclose(v[2] + v[3], com0, rtol=0, atol=1e-15 * np.abs(v).sum())


def _serial_dashpot(x, v, m, nf, bonds, order, gamma, dt):
    """The dashpot written plainly: every bond of ``order`` in turn over dt/2, then in reverse."""
    v = v.copy()
    for q in [*order, *order[::-1]]:
        j, k = nf + bonds[q, 0], nf + bonds[q, 1]
        e = x[k] - x[j]
        e = e / np.linalg.norm(e)
        mu = m[j] * m[k] / (m[j] + m[k])
        impulse = mu * np.dot(v[k] - v[j], e) * (1.0 - math.exp(-gamma * 0.5 * dt / mu))
        v[j] += impulse / m[j] * e
        v[k] -= impulse / m[k] * e
    return v


def test_dashpot_sweep_order_blocks_share_no_particle():
    unit, tris, _ = icosphere_along_curve(4)
    bonds = mesh_edges(tris)
    n_w = unit.shape[0]
    order, start = dashpot_sweep_order(bonds, n_w)
    assert np.array_equal(np.sort(order), np.arange(bonds.shape[0]))
    assert start.shape == (DASHPOT_BLOCKS + 2,) and start[0] == 0 and start[-1] == bonds.shape[0]
    block = (np.arange(n_w) * DASHPOT_BLOCKS) // n_w
    for c in range(DASHPOT_BLOCKS):
        ends = block[bonds[order[start[c]:start[c + 1]]]]
        assert np.all(ends == c)  # a block's bonds touch its own particles only
        assert np.all(np.diff(order[start[c]:start[c + 1]]) != 0)
    between = block[bonds[order[start[-2]:]]]
    assert np.all(between[:, 0] != between[:, 1])
    # numbered along the curve, the bonds between blocks are few: 5.8 % at level 4 (50 % in
    # the icosphere's own numbering, whose halves interleave over the whole sphere)
    assert (start[-1] - start[-2]) / bonds.shape[0] < 0.07
    ico = dashpot_sweep_order(mesh_edges(icosphere(4)[1]), n_w)[1]
    assert (ico[-1] - ico[-2]) / bonds.shape[0] > 0.5


def test_implicit_dashpot_is_the_serial_sweep_of_its_order_on_any_thread_count():
    import numba

    unit, tris, _ = icosphere_along_curve(3)
    bonds = mesh_edges(tris)
    nf = 5
    rng = np.random.default_rng(11)
    x = np.concatenate([rng.normal(0.0, 1e-6, (nf, 3)), unit * 30e-6 + rng.normal(0.0, 2e-7, unit.shape)])
    m = np.concatenate([np.full(nf, 1e-12), rng.uniform(0.5, 2.0, unit.shape[0]) * 1e-13])
    v0 = rng.normal(0.0, 0.2, x.shape)
    gamma, dt = 5e-6, 3e-8
    work = dashpot_workspace(bonds, unit.shape[0])
    expected = _serial_dashpot(x, v0, m, nf, bonds, work[1], gamma, dt)
    results = []
    before = numba.get_num_threads()
    try:
        for threads in sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)}):
            numba.set_num_threads(threads)
            v = v0.copy()
            implicit_dashpot(x, v, m, nf, bonds, gamma, dt, work)
            results.append(v)
    finally:
        numba.set_num_threads(before)
    for v in results:
        np.testing.assert_array_equal(v, results[0])  # bit for bit, whatever the thread count
    np.testing.assert_allclose(results[0], expected, rtol=0, atol=1e-13 * np.abs(v0).max())
    assert np.abs(results[0] - v0).max() > 1e-3 * np.abs(v0).max()  # the dashpot did act
    # another order of the same bonds gives other numbers: the order is part of the law (D16)
    other = _serial_dashpot(x, v0, m, nf, bonds, np.arange(bonds.shape[0]), gamma, dt)
    assert np.abs(other - expected).max() > 1e3 * 1e-13 * np.abs(v0).max()


# ----------------------------------------------------------------------------- continuity (F2)
@pytest.mark.parametrize("name,kind", KINDS)
def test_continuity_rigid_motion(name, kind):
    x, n, h, m, start, nbr = _lattice_cloud(7)
    rho = _density(x, m, n, start, nbr, h, kind)
    drho = np.zeros(n)
    v = np.tile([0.2, -0.1, 0.05], (n, 1))
    _continuity(x, v, m, rho, n, start, nbr, h, kind, 0.0, False, drho)
    assert np.all(drho == 0.0)
    # rigid rotation v = ω × (x − c): zero to round-off
    omega = np.array([3e3, -1e3, 2e3])
    v = np.cross(omega, x - x.mean(axis=0))
    _continuity(x, v, m, rho, n, start, nbr, h, kind, 0.0, False, drho)
    scale = np.abs(omega).max() * rho.max()
    assert np.all(np.abs(drho) <= 1e-11 * scale), np.abs(drho).max() / scale


@pytest.mark.parametrize("jitter", [0.0, 0.02])
@pytest.mark.parametrize("name,kind", KINDS)
def test_continuity_uniform_expansion(name, kind, jitter):
    # measured worst interior ratio: Wendland 0.970 (lattice) / 0.958 (jitter 0.02), cubic 0.996 / 0.984
    x, n, h, m, start, nbr = _lattice_cloud(11, jitter=jitter)
    rho = _density(x, m, n, start, nbr, h, kind)
    eps = 250.0
    c = x.mean(axis=0)
    v = eps * (x - c)
    drho = np.zeros(n)
    _continuity(x, v, m, rho, n, start, nbr, h, kind, 0.0, False, drho)
    interior = np.all(np.abs(x - c) <= 5 * DELTA - 2.0 * h, axis=1)
    assert interior.sum() >= 8
    ratio = drho[interior] / (-3.0 * eps * rho[:n][interior])
    assert np.all(np.abs(ratio - 1.0) < 0.05), ratio
    # boundary particles see fewer neighbours and a smaller rate: the loop only counts real pairs
    assert np.all(np.abs(drho[~interior]) < np.abs(drho[interior]).max() * 1.05)


@pytest.mark.parametrize("jitter", [0.0, 0.05])
@pytest.mark.parametrize("name,kind", KINDS)
def test_corrected_continuity_exact_for_linear_fields_up_to_the_boundary(name, kind, jitter):
    """eq. F2c: −ρ tr(G B⁻¹) recovers ∇·v of any linear field at every particle, including the
    cloud's surface where the standard form loses 20–50 % of the rate."""
    x, n, h, m, start, nbr = _lattice_cloud(9, jitter=jitter)
    rho = _density(x, m, n, start, nbr, h, kind)
    rng = np.random.default_rng(7)
    grad = rng.normal(size=(3, 3)) * 300.0
    v = (x - x.mean(axis=0)) @ grad.T + np.array([0.1, 0.2, -0.3])
    drho = np.zeros(n)
    _continuity(x, v, m, rho, n, start, nbr, h, kind, 0.0, True, drho)
    expected = -rho[:n] * np.trace(grad)
    np.testing.assert_allclose(drho, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    standard = np.zeros(n)
    _continuity(x, v, m, rho, n, start, nbr, h, kind, 0.0, False, standard)
    corner = np.argmax(np.linalg.norm(x - x.mean(axis=0), axis=1))
    assert abs(standard[corner] / expected[corner] - 1.0) > 0.15


# ----------------------------------------------------------------------------- δ-SPH and Shepard
@pytest.mark.parametrize("name,kind", KINDS)
def test_density_diffusion_conserves_volume_and_smooths(name, kind):
    x, n, h, m, start, nbr = _lattice_cloud(7)
    rng = np.random.default_rng(13)
    rho = RHO0 * (1.0 + 0.01 * rng.standard_normal(n))
    c = x.mean(axis=0)
    peak = int(np.argmin(np.linalg.norm(x - c, axis=1)))
    rho[peak] = 1.05 * RHO0  # a density bump in the middle
    drho = np.zeros(n)
    coeff = 0.1 * h * math.sqrt(K_EOS / RHO0)
    _continuity(x, np.zeros_like(x), m, rho, n, start, nbr, h, kind, coeff, False, drho)
    # Σ_i (m_i/ρ_i) dρ_i/dt = 0 (pairwise antisymmetric)
    vol_rate = np.sum(m / rho * drho)
    assert abs(vol_rate) <= 1e-12 * np.sum(m / rho * np.abs(drho))
    assert drho[peak] < 0.0  # the bump diffuses away
    # a uniform density gives no diffusion
    _continuity(x, np.zeros_like(x), m, np.full(n, RHO0), n, start, nbr, h, kind, coeff, False, drho)
    assert np.all(drho == 0.0)


@pytest.mark.parametrize("name,kind", KINDS)
def test_shepard_keeps_uniform_density(name, kind):
    from cellshrink.physics.fluid import shepard_density
    x, n, h, m, start, nbr = _lattice_cloud(6)
    m = m * np.random.default_rng(3).uniform(0.8, 1.2, n)
    rho = np.full(n, 1013.0)
    out = np.zeros(n)
    shepard_density(x, m, rho, n, start, nbr, fluid_ends(start, nbr, n), h, kind, out)
    np.testing.assert_allclose(out, 1013.0, rtol=1e-13)  # also at the free boundary
    # for a non-uniform field it is a weighted mean: stays within the range of the field
    rho = RHO0 * (1.0 + 0.02 * np.random.default_rng(4).standard_normal(n))
    shepard_density(x, m, rho, n, start, nbr, fluid_ends(start, nbr, n), h, kind, out)
    assert out.min() >= rho.min() and out.max() <= rho.max()


# ----------------------------------------------------------------------------- contact strength (C3)
@pytest.mark.parametrize("standoff,ratio", [(0.8, 0.1), (0.7, 0.0), (0.9, 0.05)])
def test_contact_strength_puts_particle_at_standoff(standoff, ratio):
    """A fluid particle at d* = standoff·r0 above a dense flat sheet of wall particles (area a_w
    each) feels the normal load P Δ² with D_rep from theory.contact_repulsion_strength (eq. C3)."""
    from cellshrink import theory
    spacing = 1.0e-5
    rc_factor = 1.5
    r0, rc = spacing, rc_factor * spacing
    pressure = 2e5
    a = 0.025 * spacing  # square sheet, far finer than r0 so the smeared-wall integral applies
    a_w = a * a
    d_rep = theory.contact_repulsion_strength(pressure, a_w, spacing, standoff, rc_factor, ratio)
    d_att = ratio * d_rep
    g = np.arange(-80, 81) * a  # half-width 2 r0 > r_c
    px, py = np.meshgrid(g, g, indexing="ij")
    d = standoff * r0
    r = np.sqrt(px**2 + py**2 + d**2).ravel()
    r = r[r < rc]
    f = np.array([contact_force(ri, r0, rc, d_rep, d_att) for ri in r])
    load = float(np.sum(f * d / r))
    # sheet discretisation error (force jumps to 0 at r_c) measured ≤ 1.7e-3
    assert abs(load / (pressure * spacing**2) - 1.0) < 3e-3, load / (pressure * spacing**2)


def test_contact_strength_rejects_attraction_dominated_standoff():
    from cellshrink import theory
    with pytest.raises(ValueError, match="attraction"):
        theory.contact_repulsion_strength(2e5, 1e-11, 1e-5, 0.9, 1.5, 0.2)


# ------------------------------------------------------------- the vector loops (docs/model.md D17)
def test_vector_pair_passes_thread_independent_and_match_plain_sums():
    """The continuity, force and Shepard passes reassociate each particle's sums (vector loops):
    the same bits on one and two threads, and within round-off of the sums taken in list order."""
    from cellshrink.physics.fluid import shepard_density
    x, v, m, rho, n_f, is_wall = _mixed_cloud()
    h = 1.3 * DELTA
    start, nbr = build_neighbour_list(x, is_wall, 2.0 * h, RC)[:2]
    fend = fluid_ends(start, nbr, n_f)
    n = x.shape[0]

    def passes(kind, corrected):
        nl = neighbour_list(start, nbr, n_f)
        fpair, qpair = nl.fpair, nl.qpair
        drho = np.zeros(n)
        continuity_rates(x, v, m, rho, n_f, nl, FluidLaw(h, kind, 0.0, h / 1.3, 0.0, corrected), drho)
        acc = _forces(x, v, m, rho, n_f, start, nbr, h, kind, mu=0.1, tensile_eps=0.2)
        out = np.zeros(n_f)
        shepard_density(x, m, rho, n_f, start, nbr, fend, h, kind, out)
        return (drho[:n_f], fpair, qpair, *acc, out)

    old = numba.get_num_threads()
    try:
        for name, kind in KINDS:
            for corrected in (True, False):
                numba.set_num_threads(1)
                one = passes(kind, corrected)
                numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
                two = passes(kind, corrected)
                for a, b in zip(one, two):
                    assert np.array_equal(a, b), (name, corrected)
    finally:
        numba.set_num_threads(old)
    # against plain sums in list order (Wendland C2, standard continuity and Shepard)
    kind = KERNEL_IDS["wendland_c2"]
    drho, fpair, _, acc, _, _, shep = passes(kind, False)
    i_of = np.repeat(np.arange(n), np.diff(start))
    fluid_pair = (i_of < n_f) & (nbr < n_f)
    i, j = i_of[fluid_pair], nbr[fluid_pair].astype(np.int64)
    d = x[i] - x[j]
    r = np.sqrt((d * d).sum(1))
    f = np.array([kernel_f(rr, h, kind) for rr in r])
    # near q = 2 the factor (1 − q/2)³ cancels: compare on the scale of the largest F
    assert np.abs(fpair[fluid_pair] - f).max() <= 1e-13 * np.abs(f).max()
    terms = m[j] * f * ((v[i] - v[j]) * d).sum(1)
    plain = np.zeros(n_f)
    for k in range(terms.size):  # one by one, in list order
        plain[i[k]] += terms[k]
    scale = np.abs(terms).max()
    assert np.abs(drho - plain).max() <= 1e-13 * scale * 60
    w = np.array([kernel_w(rr, h, kind) for rr in r])
    num = m[:n_f] * kernel_w(0.0, h, kind)
    den = m[:n_f] / rho[:n_f] * kernel_w(0.0, h, kind)
    np.add.at(num, i, m[j] * w)
    np.add.at(den, i, m[j] / rho[j] * w)
    assert np.allclose(shep, num / den, rtol=1e-13, atol=0.0)
