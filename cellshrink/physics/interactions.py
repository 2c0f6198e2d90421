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
def continuity_rates(x, v, m, rho, n_fluid, start, nbr, h, kind, diffusion, drho):
    """dρ_i/dt of every fluid particle (eq. F2, plus the δ-SPH term F7 when ``diffusion`` > 0)."""
    support2 = 4.0 * h * h
    for i in prange(n_fluid):
        dr = 0.0
        rho_i = rho[i]
        for s in range(start[i], start[i + 1]):
            j = nbr[s]
            if j >= n_fluid:
                continue
            dx = x[i, 0] - x[j, 0]
            dy = x[i, 1] - x[j, 1]
            dz = x[i, 2] - x[j, 2]
            r2 = dx * dx + dy * dy + dz * dz
            if r2 >= support2:
                continue
            f = kernel_f(math.sqrt(r2), h, kind)
            dr += continuity_rate(m[j], f, (v[i, 0] - v[j, 0]) * dx + (v[i, 1] - v[j, 1]) * dy
                                  + (v[i, 2] - v[j, 2]) * dz)
            if diffusion > 0.0:
                dr += density_diffusion(m[j], rho_i, rho[j], f, diffusion)
        drho[i] = dr


@njit(cache=True, parallel=True)
def pair_forces(x, v, m, rho, n_fluid, start, nbr, h, kind, rho0, modulus, mu,
                clamp_pressure, pressure_floor, r0, rc, d_rep, d_att,
                acc, fcontact, kcontact):
    """Evaluate the pair forces (eqs. F4, F5, C1).

    Outputs (length N, overwritten):
      acc[i]      SPH acceleration of fluid particle i (pressure + viscosity); 0 for wall,
      fcontact[i] wall–fluid contact force on particle i (fluid and wall),
      kcontact[i] Σ |df/dr| over i's contact pairs (time-step limit).
    """
    n = x.shape[0]
    support2 = 4.0 * h * h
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
        rho_i = 1.0
        p_i = 0.0
        if fluid_i:
            rho_i = rho[i]
            p_i = eos_pressure(rho_i, rho0, modulus)
            if clamp_pressure and p_i < pressure_floor:
                p_i = pressure_floor
        for s in range(start[i], start[i + 1]):
            j = nbr[s]
            dx = xi0 - x[j, 0]
            dy = xi1 - x[j, 1]
            dz = xi2 - x[j, 2]
            r2 = dx * dx + dy * dy + dz * dz
            if fluid_i and j < n_fluid:
                if r2 >= support2:
                    continue
                f = kernel_f(math.sqrt(r2), h, kind)
                vx = v[i, 0] - v[j, 0]
                vy = v[i, 1] - v[j, 1]
                vz = v[i, 2] - v[j, 2]
                rho_j = rho[j]
                p_j = eos_pressure(rho_j, rho0, modulus)
                if clamp_pressure and p_j < pressure_floor:
                    p_j = pressure_floor
                cp = pressure_coefficient(m[j], p_i, rho_i, p_j, rho_j, f)
                cv = viscous_coefficient(m[j], mu, rho_i, rho_j, f, r2, h)
                ax += cp * dx + cv * vx
                ay += cp * dy + cv * vy
                az += cp * dz + cv * vz
            else:
                # one of the pair is wall (the list holds no wall–wall pairs)
                if r2 >= rc * rc:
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
