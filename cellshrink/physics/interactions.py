"""The neighbour loops: every fluid–fluid SPH pair and every wall–fluid contact pair.

Two passes over the same CSR list per step: :func:`continuity_rates` (density rate with the
half-step velocities, so that the density is advanced like a position in the symplectic
kick–drift–kick of docs/model.md §8) and :func:`pair_forces` (pressure, viscosity, contact).

Each particle gathers over its own CSR neighbour slice and writes only its own entries, so the
loop runs in parallel without atomics and its result does not depend on the thread count. Both
members of a pair evaluate the same scalar law on the same squared distance, so pair
contributions are exactly equal and opposite (Newton's third law to round-off, §10.2).
"""

from __future__ import annotations

import math

from numba import njit, prange

from .coupling import contact_force, contact_stiffness
from .fluid import continuity_rate, density_diffusion, eos_pressure, pressure_coefficient, viscous_coefficient
from .kernel import kernel_f


@njit(cache=True, parallel=True)
def continuity_rates(x, v, m, rho, n_fluid, start, nbr, h, kind, diffusion, corrected, drho, fpair):
    """dρ_i/dt of every fluid particle (eq. F2, plus the δ-SPH term F7 when ``diffusion`` > 0).

    ``corrected``: dρ_i/dt = −ρ_i tr(G_i B_i⁻¹) with G_i = Σ_j V_j (v_j − v_i) ⊗ ∇_i W_ij and
    B_i = Σ_j V_j (x_j − x_i) ⊗ ∇_i W_ij (eq. F2c): the velocity divergence is exact for linear
    velocity fields even where the kernel support is cut by the wall. Otherwise the standard
    form Σ_j m_j (v_i − v_j)·∇_i W_ij.

    Also stores the kernel gradient factor F_ij of every fluid–fluid list entry in ``fpair``
    (0 beyond the support), which :func:`pair_forces` reuses at the same positions.
    """
    support2 = 4.0 * h * h
    for i in prange(n_fluid):
        dr = 0.0
        dd = 0.0
        rho_i = rho[i]
        g00 = g01 = g02 = g10 = g11 = g12 = g20 = g21 = g22 = 0.0
        b00 = b01 = b02 = b11 = b12 = b22 = 0.0
        for s in range(start[i], start[i + 1]):
            j = nbr[s]
            if j >= n_fluid:
                continue
            dx = x[i, 0] - x[j, 0]
            dy = x[i, 1] - x[j, 1]
            dz = x[i, 2] - x[j, 2]
            r2 = dx * dx + dy * dy + dz * dz
            if r2 >= support2:
                fpair[s] = 0.0
                continue
            f = kernel_f(math.sqrt(r2), h, kind)
            fpair[s] = f
            ux = v[i, 0] - v[j, 0]
            uy = v[i, 1] - v[j, 1]
            uz = v[i, 2] - v[j, 2]
            dr += continuity_rate(m[j], f, ux * dx + uy * dy + uz * dz)
            if corrected:
                w = -m[j] / rho[j] * f
                g00 += w * ux * dx
                g01 += w * ux * dy
                g02 += w * ux * dz
                g10 += w * uy * dx
                g11 += w * uy * dy
                g12 += w * uy * dz
                g20 += w * uz * dx
                g21 += w * uz * dy
                g22 += w * uz * dz
                b00 += w * dx * dx
                b01 += w * dx * dy
                b02 += w * dx * dz
                b11 += w * dy * dy
                b12 += w * dy * dz
                b22 += w * dz * dz
            if diffusion > 0.0:
                dd += density_diffusion(m[j], rho_i, rho[j], f, diffusion)
        if corrected:
            # inverse of the symmetric B by cofactors; fall back to the standard form if singular
            c00 = b11 * b22 - b12 * b12
            c01 = b02 * b12 - b01 * b22
            c02 = b01 * b12 - b02 * b11
            c11 = b00 * b22 - b02 * b02
            c12 = b01 * b02 - b00 * b12
            c22 = b00 * b11 - b01 * b01
            det = b00 * c00 + b01 * c01 + b02 * c02
            tr = (b00 + b11 + b22) / 3.0
            if det > 1e-3 * tr * tr * tr:
                div = (g00 * c00 + g01 * c01 + g02 * c02
                       + g10 * c01 + g11 * c11 + g12 * c12
                       + g20 * c02 + g21 * c12 + g22 * c22) / det
                dr = -rho_i * div
        drho[i] = dr + dd


@njit(cache=True, parallel=True)
def pressure_terms(rho, n_fluid, rho0, modulus, clamp_pressure, pressure_floor, p_over_rho2, inv_rho):
    """Per-particle P_i/ρ_i² (with the tensile clamp, §4) and 1/ρ_i for the force pass."""
    for i in prange(n_fluid):
        p = eos_pressure(rho[i], rho0, modulus)
        if clamp_pressure and p < pressure_floor:
            p = pressure_floor
        inv = 1.0 / rho[i]
        p_over_rho2[i] = p * inv * inv
        inv_rho[i] = inv


@njit(cache=True, parallel=True)
def pair_forces(x, v, m, n_fluid, start, nbr, fpair, h, mu, p_over_rho2, inv_rho, r0, rc, d_rep, d_att,
                acc, fcontact, kcontact):
    """Evaluate the pair forces (eqs. F4, F5, C1) at the positions of the last :func:`continuity_rates`.

    Outputs (length N, overwritten):
      acc[i]      SPH acceleration of fluid particle i (pressure + viscosity); 0 for wall,
      fcontact[i] wall–fluid contact force on particle i (fluid and wall),
      kcontact[i] Σ |df/dr| over i's contact pairs (time-step limit).
    """
    n = x.shape[0]
    eps2 = 0.01 * h * h
    rc2 = rc * rc
    for i in prange(n):
        ax = 0.0
        ay = 0.0
        az = 0.0
        cx = 0.0
        cy = 0.0
        cz = 0.0
        ks = 0.0
        xi0 = x[i, 0]
        xi1 = x[i, 1]
        xi2 = x[i, 2]
        fluid_i = i < n_fluid
        pr_i = 0.0
        ir_i = 0.0
        if fluid_i:
            pr_i = p_over_rho2[i]
            ir_i = inv_rho[i]
        for s in range(start[i], start[i + 1]):
            j = nbr[s]
            dx = xi0 - x[j, 0]
            dy = xi1 - x[j, 1]
            dz = xi2 - x[j, 2]
            if fluid_i and j < n_fluid:
                f = fpair[s]
                if f == 0.0:
                    continue
                r2 = dx * dx + dy * dy + dz * dz
                vx = v[i, 0] - v[j, 0]
                vy = v[i, 1] - v[j, 1]
                vz = v[i, 2] - v[j, 2]
                cp = pressure_coefficient(m[j], pr_i, p_over_rho2[j], f)
                cv = viscous_coefficient(m[j], mu, ir_i, inv_rho[j], f, r2, eps2)
                ax += cp * dx + cv * vx
                ay += cp * dy + cv * vy
                az += cp * dz + cv * vz
            else:
                # one of the pair is wall (the list holds no wall–wall pairs)
                r2 = dx * dx + dy * dy + dz * dz
                if r2 >= rc2:
                    continue
                r = math.sqrt(r2)
                c = contact_force(r, r0, rc, d_rep, d_att) / r
                cx += c * dx
                cy += c * dy
                cz += c * dz
                ks += contact_stiffness(r, r0, rc, d_rep, d_att)
        acc[i, 0] = ax
        acc[i, 1] = ay
        acc[i, 2] = az
        fcontact[i, 0] = cx
        fcontact[i, 1] = cy
        fcontact[i, 2] = cz
        kcontact[i] = ks
