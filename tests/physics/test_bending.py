"""Discrete-shell bending law (cellshrink.physics.bending, docs/verification.md, check 11.4, eqs. B1–B6).

Checks: forces = −∇E by central differences; zero net force and torque; a rest-flat equilateral
sheet rolled onto a cylinder stores κ/(2R²) per rest area in three lattice orientations (B6); a
uniformly scaled sphere with rest angles from R_r feels nothing; a flat-rest icosphere stores the
continuum value 8πκ/3 (B6) up to the icosphere's lattice factor; the stiffness bound (B5) bounds a
finite-difference Hessian; results are bitwise identical with 1 and 2 numba threads.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from cellshrink.geometry import hinge_incidence, icosphere, mesh_edges, mesh_hinges
from cellshrink.physics.bending import (
    Hinges,
    bending_energy,
    bending_forces,
    bending_workspace,
    hinge_rest_state,
)

KAPPA = 1.2e-14  # apple: G T0³/3 with G = 18 MPa, T0 = 126 nm
R_REST = 75e-6 / 1.842  # apple rest radius


def _forces(x, n_fluid, hinges, theta0, k_hinge, n_wall, force0=None):
    """(E, F (n_wall,3), k_bend (n_wall,), per-hinge energies) from bending_forces."""
    inc = hinge_incidence(n_wall, hinges)
    work = bending_workspace(hinges.shape[0])
    force = np.zeros((n_wall, 3)) if force0 is None else force0.copy()
    k_bend = np.zeros(n_wall)
    energy = bending_forces(x, n_fluid, Hinges(hinges, theta0, k_hinge, *inc), work, force, k_bend)
    return energy, force, k_bend, work[2].copy()


def _perturbed_sphere(level, radius, amp, seed):
    unit, tris = icosphere(level)
    hinges = mesh_hinges(tris)
    theta0, k_hinge = hinge_rest_state(unit * radius, hinges, KAPPA)
    rng = np.random.default_rng(seed)
    x = unit * radius * (1.0 + amp * rng.standard_normal((unit.shape[0], 1)))
    x += amp * radius * rng.standard_normal(x.shape)
    return x, hinges, theta0, k_hinge


def _sheet(n1, n2, spacing):
    """Equilateral triangular lattice on a parallelogram of n1 × n2 cells, triangles oriented +z.

    Returns (points (V,2), triangles (F,3), owned (n1*n2, 3, 2)): cell (i, j) owns its edges
    (i,j)-(i+1,j), (i,j)-(i,j+1), (i+1,j)-(i,j+1), one of each lattice direction."""
    i, j = np.meshgrid(np.arange(n1 + 1), np.arange(n2 + 1), indexing="ij")
    pts = np.stack([spacing * (i + 0.5 * j), spacing * (math.sqrt(3.0) / 2.0) * j], axis=-1).reshape(-1, 2)
    ci, cj = np.meshgrid(np.arange(n1), np.arange(n2), indexing="ij")
    ci, cj = ci.ravel(), cj.ravel()

    def idx(a, b):
        return a * (n2 + 1) + b

    p00, p10, p01, p11 = idx(ci, cj), idx(ci + 1, cj), idx(ci, cj + 1), idx(ci + 1, cj + 1)
    tris = np.concatenate([np.stack([p00, p10, p01], 1), np.stack([p10, p11, p01], 1)]).astype(np.int64)
    owned = np.stack([np.stack([p00, p10], 1), np.stack([p00, p01], 1), np.stack([p10, p01], 1)], axis=1)
    return pts, tris, owned.reshape(n1, n2, 3, 2)


# --------------------------------------------------------------------------------------------
# Hinges and incidence
# --------------------------------------------------------------------------------------------
def test_hinges_of_icosphere_follow_the_mesh_orientation():
    unit, tris = icosphere(2)
    hinges = mesh_hinges(tris)
    edges = mesh_edges(tris)
    assert hinges.shape == (edges.shape[0], 4)
    np.testing.assert_array_equal(hinges[:, :2], edges)  # closed mesh: hinge h is edge h
    cyc = {tuple(np.roll(t, r)) for t in tris.tolist() for r in range(3)}
    for e0, e1, a, b in hinges.tolist():
        assert (e0, e1, a) in cyc and (e1, e0, b) in cyc
    theta0, k_hinge = hinge_rest_state(unit, hinges, 1.0)
    assert np.all(theta0 > 0.0)  # convex, outward normals: B1 is positive
    assert np.all(k_hinge > 0.0)
    start, hinge, slot = hinge_incidence(unit.shape[0], hinges)
    owner = np.repeat(np.arange(unit.shape[0]), np.diff(start))
    np.testing.assert_array_equal(hinges[hinge, slot], owner)
    assert start[-1] == 4 * hinges.shape[0]


def test_sheet_has_hinges_on_interior_edges_only_and_bad_meshes_raise():
    _, tris, _ = _sheet(4, 3, 1.0)
    n_edges = mesh_edges(tris).shape[0]
    n_boundary = 2 * (4 + 3)
    assert mesh_hinges(tris).shape[0] == n_edges - n_boundary
    flipped = tris.copy()
    flipped[0] = flipped[0, [0, 2, 1]]
    with pytest.raises(ValueError, match="oriented"):
        mesh_hinges(flipped)
    with pytest.raises(ValueError, match="more than two"):
        mesh_hinges(np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4]]))


# --------------------------------------------------------------------------------------------
# Forces are the exact gradient, conserve momentum and angular momentum
# --------------------------------------------------------------------------------------------
def test_forces_are_minus_gradient_of_energy():
    x, hinges, theta0, k_hinge = _perturbed_sphere(2, 1.0, 0.05, seed=1)
    n_fluid = 5  # wall rows after some fluid rows: wall-local indexing
    xg = np.concatenate([np.full((n_fluid, 3), 7.0), x])
    energy, force, _, _ = _forces(xg, n_fluid, hinges, theta0, k_hinge, x.shape[0])
    assert energy == pytest.approx(bending_energy(xg, n_fluid, hinges, theta0, k_hinge), rel=1e-13)
    step = 1e-5  # truncation ~ (step/bond)² ≈ 1e-9, round-off ~ 1e-11 relative
    fd = np.empty_like(force)
    for w in range(x.shape[0]):
        for c in range(3):
            xg[n_fluid + w, c] += step
            ep = bending_energy(xg, n_fluid, hinges, theta0, k_hinge)
            xg[n_fluid + w, c] -= 2.0 * step
            em = bending_energy(xg, n_fluid, hinges, theta0, k_hinge)
            xg[n_fluid + w, c] += step
            fd[w, c] = -(ep - em) / (2.0 * step)
    rel = np.abs(force - fd).max() / np.abs(force).max()
    assert rel <= 1e-6, rel  # measured 2.9e-9


def test_forces_add_to_force_out():
    x, hinges, theta0, k_hinge = _perturbed_sphere(1, 1.0, 0.05, seed=4)
    _, force, _, _ = _forces(x, 0, hinges, theta0, k_hinge, x.shape[0])
    base = np.abs(force).max() * np.random.default_rng(0).standard_normal(x.shape)
    _, added, _, _ = _forces(x, 0, hinges, theta0, k_hinge, x.shape[0], force0=base)
    np.testing.assert_allclose(added - base, force, rtol=0, atol=1e-14 * np.abs(base).max())


def test_no_net_force_or_torque():
    x, hinges, theta0, k_hinge = _perturbed_sphere(3, R_REST, 0.05, seed=2)
    _, force, _, _ = _forces(x, 0, hinges, theta0, k_hinge, x.shape[0])
    scale = np.abs(force).sum()
    assert np.abs(force.sum(axis=0)).max() <= 1e-13 * scale
    torque = np.cross(x, force).sum(axis=0)
    assert np.abs(torque).max() <= 1e-13 * (np.linalg.norm(x, axis=1) * np.linalg.norm(force, axis=1)).sum()


# --------------------------------------------------------------------------------------------
# Continuum limit (B6)
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("alpha_deg", [0.0, 15.0, 90.0])  # 0: a bond along the circumference; 90: along the axis
def test_rolled_flat_sheet_stores_kappa_over_2R2(alpha_deg):
    spacing, radius, n = 1.0, 8.0, 36
    pts, tris, owned = _sheet(n, n, spacing)
    c, s = math.cos(math.radians(alpha_deg)), math.sin(math.radians(alpha_deg))
    q = pts @ np.array([[c, s], [-s, c]])
    q -= q.mean(axis=0)
    rest = np.column_stack([q, np.zeros(len(q))])
    hinges = mesh_hinges(tris)
    theta0, k_hinge = hinge_rest_state(rest, hinges, 1.0)
    np.testing.assert_allclose(theta0, 0.0, atol=1e-15)
    np.testing.assert_allclose(k_hinge, 1.0 / math.sqrt(3.0), rtol=1e-12)  # B2 on an equilateral lattice
    # isometric roll onto a cylinder about the y axis: q0 is arc length around it, q1 runs along it
    x = np.column_stack([radius * np.sin(q[:, 0] / radius), q[:, 1], radius * np.cos(q[:, 0] / radius)])
    _, _, _, e_hinge = _forces(x, 0, hinges, theta0, k_hinge, x.shape[0])
    # energy of the cells away from the boundary: each owns one edge of each lattice direction
    m = 3
    inner = owned[m:n - m, m:n - m].reshape(-1, 2)
    key = hinges[:, 0] * len(pts) + hinges[:, 1]
    want = inner.min(axis=1) * len(pts) + inner.max(axis=1)
    pos = np.searchsorted(key, want)
    assert np.all(key[pos] == want)
    n_cells = (n - 2 * m) ** 2
    density = e_hinge[pos].sum() / (n_cells * math.sqrt(3.0) / 2.0 * spacing**2)
    ratio = density / (1.0 / (2.0 * radius**2))
    assert ratio == pytest.approx(1.0, abs=0.01), ratio  # measured 0.99964 (0°), 0.99982 (15°), 1.00000 (90°)


def test_uniformly_scaled_sphere_feels_no_bending():
    unit, tris = icosphere(3)
    hinges = mesh_hinges(tris)
    theta0, k_hinge = hinge_rest_state(unit * R_REST, hinges, KAPPA)
    flat = np.zeros_like(theta0)
    for lam in (0.5, 1.0, 1.842, 3.0):
        x = unit * (lam * R_REST)
        e_ref, f_ref, _, _ = _forces(x, 0, hinges, flat, k_hinge, x.shape[0])  # the scale: flat rest
        energy, force, _, _ = _forces(x, 0, hinges, theta0, k_hinge, x.shape[0])
        assert energy <= 1e-20 * e_ref, (lam, energy / e_ref)
        assert np.abs(force).max() <= 1e-9 * np.abs(f_ref).max(), (lam, np.abs(force).max() / np.abs(f_ref).max())


def test_flat_rest_sphere_stores_the_continuum_limit():
    """B6: a flat-rest sphere stores 8πκ/3 (= Helfrich's 8πκ × 1/3, the Gaussian part of B6) for any
    R. The icosphere is not an equilateral lattice; at n = 4 it stores 1.0153 × 8πκ/3 (the same at
    n = 3: 1.0157, n = 5: 1.0153, i.e. a fixed lattice factor, not a discretization error)."""
    unit, tris = icosphere(4)
    hinges = mesh_hinges(tris)
    _, k_hinge = hinge_rest_state(unit * R_REST, hinges, KAPPA)
    flat = np.zeros(hinges.shape[0])
    e_small = bending_energy(unit * R_REST, 0, hinges, flat, k_hinge)
    e_big = bending_energy(unit * (5.0 * R_REST), 0, hinges, flat, k_hinge)
    assert e_big == pytest.approx(e_small, rel=1e-12)
    ratio = e_small / (8.0 * math.pi * KAPPA / 3.0)
    assert 1.0 <= ratio <= 1.03, ratio  # measured 1.0153 (E/(8πκ) = 0.3384)


# --------------------------------------------------------------------------------------------
# Time-step bound (B5) and determinism
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("flat_rest", [False, True])
def test_stiffness_bound_covers_the_hessian(flat_rest):
    x, hinges, theta0, k_hinge = _perturbed_sphere(1, 1.0, 0.1, seed=3)
    if flat_rest:  # large θ − θ̄ everywhere: the curvature part of the Hessian matters
        theta0 = np.zeros_like(theta0)
    n = x.shape[0]
    _, _, k_bend, _ = _forces(x, 0, hinges, theta0, k_hinge, n)
    step = 1e-6
    hess = np.empty((3 * n, 3 * n))
    flat = x.ravel()
    for k in range(3 * n):
        xp = flat.copy()
        xp[k] += step
        xm = flat.copy()
        xm[k] -= step
        fp = _forces(xp.reshape(n, 3), 0, hinges, theta0, k_hinge, n)[1]
        fm = _forces(xm.reshape(n, 3), 0, hinges, theta0, k_hinge, n)[1]
        hess[:, k] = -(fp - fm).ravel() / (2.0 * step)
    hess = 0.5 * (hess + hess.T)
    rows = np.array([sum(np.linalg.norm(hess[3 * a:3 * a + 3, 3 * b:3 * b + 3], 2) for b in range(n))
                     for a in range(n)])
    assert np.all(k_bend >= rows), (k_bend / rows).min()  # measured min ratio 2.0 (sphere rest), 2.3 (flat rest)
    assert np.linalg.eigvalsh(hess).max() <= k_bend.max()


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs NUMBA_NUM_THREADS >= 2")
def test_bitwise_identical_with_one_and_two_threads():
    x, hinges, theta0, k_hinge = _perturbed_sphere(3, R_REST, 0.05, seed=5)
    before = numba.get_num_threads()
    try:
        out = []
        for threads in (1, 2):
            numba.set_num_threads(threads)
            out.append(_forces(x, 0, hinges, theta0, k_hinge, x.shape[0]))
    finally:
        numba.set_num_threads(before)
    (e1, f1, k1, _), (e2, f2, k2, _) = out
    assert e1 == e2
    assert np.array_equal(f1, f2)
    assert np.array_equal(k1, k2)
