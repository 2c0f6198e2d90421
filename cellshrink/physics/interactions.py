"""The neighbour loops: every fluid–fluid SPH pair and every wall–fluid contact pair.

Two passes over the same CSR list per step: :func:`continuity_rates` (density rate with the
half-step velocities, so that the density is advanced like a position in the symplectic
kick–drift–kick of docs/model.md §8) and :func:`pair_forces` (pressure, viscosity, contact,
wall self-contact).

The kernels take their inputs in a few groups, numba named tuples of arrays and numbers: the
neighbour list (:class:`~.neighbours.NeighbourList`), the fluid law (:class:`~.fluid.FluidLaw`,
:class:`~.fluid.PressureLaw`) and its per-particle :class:`PressureTerms`, the wall–fluid contact
law (:class:`~.coupling.ContactLaw`), the wall self-contact (:class:`~.self_contact.SelfContactLaw`)
and the outputs (:class:`PairForces`). Each kernel unpacks them into the same scalars and arrays
its loops have always used, so the compiled loops are those of positional arguments.

Each particle gathers over its own CSR neighbour slice and writes only its own entries, so the
loop runs in parallel without atomics and its result does not depend on the thread count. A fluid
particle's fluid entries (the first part of its slice) run in one branch-free loop that the
compiler vectorises, its few wall entries in a second one (D17). Both members of a pair evaluate
the same scalar law on the same squared distance, so pair contributions are equal and opposite
(Newton's third law to round-off, §10.2).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit, prange

from .coupling import contact_force, contact_stiffness
from .fluid import (SUMS, continuity_rate, density_diffusion, eos_pressure, pressure_coefficient, tensile_coefficient,
                    tensile_factor, viscous_coefficient)
from .kernel import WENDLAND_C2, kernel_f_factor, kernel_f_q, kernel_w, kernel_w_factor, kernel_w_q
from .vec3 import dot, sub
from .self_contact import is_excluded, self_contact_force, self_contact_stiffness


# the per-particle terms of the momentum equation (:func:`pressure_terms`), fluid particles only
PressureTerms = namedtuple("PressureTerms", "p_over_rho2 inv_rho tensile")
# the outputs of :func:`pair_forces` (overwritten)
PairForces = namedtuple("PairForces", "acc fcontact kcontact fself")


@njit(cache=True, inline="always", fastmath=SUMS)
def _continuity_of(i, x, v, m, rho, vol, n_fluid, start, nbr, fend, inv_h, factor, kind, diffusion, corrected, drho,
                   fpair, qpair):
    """dρ_i/dt of fluid particle i into drho[i]; F and q = r/h of its fluid list entries into fpair
    and qpair (see :func:`continuity_rates`). List slots and neighbour indices are used as unsigned
    integers: they are never negative, and numba then emits no negative-index wrap-around in the loop."""
    dr = 0.0
    dd = 0.0
    rho_i = rho[i]
    xi = (x[i, 0], x[i, 1], x[i, 2])
    vi = (v[i, 0], v[i, 1], v[i, 2])
    g00 = g01 = g02 = g10 = g11 = g12 = g20 = g21 = g22 = 0.0
    b00 = b01 = b02 = b11 = b12 = b22 = 0.0
    for s0 in range(start[i], fend[i]):  # the fluid entries: one branch-free (vector) loop
        s = np.uint64(s0)
        j = np.uint64(nbr[s])
        d = sub(xi, (x[j, 0], x[j, 1], x[j, 2]))
        dx, dy, dz = d
        # F = 0 beyond the support 2h: such entries (list skin) add exact zeros below
        q = math.sqrt(dot(d, d)) * inv_h
        f = kernel_f_q(q, factor, kind)
        fpair[s] = f
        qpair[s] = q
        u = sub(vi, (v[j, 0], v[j, 1], v[j, 2]))
        ux, uy, uz = u
        if corrected:
            # w (x_i − x_j) with w = −V_j F: the sums G and B of eq. F2c
            w = -vol[j] * f
            wx = w * dx
            wy = w * dy
            wz = w * dz
            g00 += ux * wx
            g01 += ux * wy
            g02 += ux * wz
            g10 += uy * wx
            g11 += uy * wy
            g12 += uy * wz
            g20 += uz * wx
            g21 += uz * wy
            g22 += uz * wz
            b00 += dx * wx
            b01 += dx * wy
            b02 += dx * wz
            b11 += dy * wy
            b12 += dy * wz
            b22 += dz * wz
        else:
            dr += continuity_rate(m[j], f, dot(u, d))
        if diffusion > 0.0:
            dd += density_diffusion(m[j], rho_i, rho[j], f, diffusion)
    if corrected:
        # inverse of the symmetric B by cofactors; the standard form if B is near singular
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
        else:
            for s in range(start[i], start[i + 1]):
                j = nbr[s]
                if j < n_fluid and fpair[s] != 0.0:
                    xj = (x[j, 0], x[j, 1], x[j, 2])
                    dr += continuity_rate(m[j], fpair[s], dot(sub(vi, (v[j, 0], v[j, 1], v[j, 2])), sub(xi, xj)))
    drho[i] = dr + dd


@njit(cache=True, parallel=True, fastmath=SUMS)
def continuity_rates(x, v, m, rho, n_fluid, nl, fluid, drho):
    """dρ_i/dt of every fluid particle (eq. F2, plus the δ-SPH term F7 when ``diffusion`` > 0).

    ``corrected``: dρ_i/dt = −ρ_i tr(G_i B_i⁻¹) with G_i = Σ_j V_j (v_j − v_i) ⊗ ∇_i W_ij and
    B_i = Σ_j V_j (x_j − x_i) ⊗ ∇_i W_ij (eq. F2c): the velocity divergence is exact for linear
    velocity fields even where the kernel support is cut by the wall. Where B_i is near singular
    (a particle with too few neighbours) the standard form is used instead. Otherwise the
    standard form Σ_j m_j (v_i − v_j)·∇_i W_ij.

    ``nl``: the :class:`~.neighbours.NeighbourList`; ``fluid``: the :class:`~.fluid.FluidLaw` (h,
    kernel id, δ-SPH coefficient ``diffusion``, ``corrected``). Writes dρ_i/dt into ``drho``. Also
    stores the kernel gradient factor F_ij (0 beyond the support) and q_ij = r_ij/h of every
    fluid–fluid list entry in ``nl.fpair`` and ``nl.qpair``, which :func:`pair_forces` reuses at the same
    positions: q gives the W_ij of the artificial pressure without a second square root (wall
    entries of the list are left as they are; the force pass does not read them).

    The default case (Wendland C2, corrected, no δ-SPH term) runs a loop compiled with those
    choices as constants, so that it has no branch and is vectorised (D17).
    """
    start, nbr, fend, fpair, qpair = nl.start, nl.nbr, nl.fend, nl.fpair, nl.qpair
    h, kind, diffusion, corrected = fluid.h, fluid.kind, fluid.diffusion, fluid.corrected
    inv_h = 1.0 / h
    factor = kernel_f_factor(h, kind)
    vol = np.empty(n_fluid)
    for i in prange(n_fluid):
        vol[i] = m[i] / rho[i]
    if kind == WENDLAND_C2 and corrected and not diffusion > 0.0:
        for i in prange(n_fluid):
            _continuity_of(i, x, v, m, rho, vol, n_fluid, start, nbr, fend, inv_h, factor, 0, 0.0, True, drho, fpair,
                           qpair)
    else:
        for i in prange(n_fluid):
            _continuity_of(i, x, v, m, rho, vol, n_fluid, start, nbr, fend, inv_h, factor, kind, diffusion, corrected,
                           drho, fpair, qpair)


@njit(cache=True, parallel=True)
def pressure_terms(rho, n_fluid, law, terms):
    """Of the :class:`~.fluid.PressureLaw` ``law`` (ρ0, K, ``background``, ``clamp``, ``floor``,
    ``tensile_eps``), into the :class:`PressureTerms` ``terms``: per-particle P_i/ρ_i² with P_i the
    gauge pressure of eq. F3 plus the ambient ``background`` (eq. A1; 0 = gauge) and the clamp of the momentum equation (§4) at ``floor`` when ``clamp``; 1/ρ_i;
    and the artificial-pressure factor R_i of eq. F8 (0 unless ``tensile_eps`` > 0 and the gauge
    pressure is negative: the water in tension, whether or not an ambient shifts the momentum
    equation's pressure above zero, docs/model.md D13; the engine passes ``tensile_eps`` = 0 with
    the clamp, so the clamped pressure never enters R_i)."""
    rho0, modulus, background = law.rho0, law.modulus, law.background
    clamp_pressure, pressure_floor, tensile_eps = law.clamp, law.floor, law.tensile_eps
    p_over_rho2, inv_rho, tensile = terms.p_over_rho2, terms.inv_rho, terms.tensile
    for i in prange(n_fluid):
        gauge = eos_pressure(rho[i], rho0, modulus)
        p = gauge + background
        if clamp_pressure and p < pressure_floor:
            p = pressure_floor
        inv = 1.0 / rho[i]
        p_over_rho2[i] = p * inv * inv
        inv_rho[i] = inv
        tensile[i] = tensile_factor(gauge, rho[i], tensile_eps)


@njit(cache=True, inline="always")
def _contact_pair(r2, contact):
    """Of a wall–fluid pair at squared distance r2 < r_c²: (f/r, |df/dr|) of eq. C1, so that
    f/r · (x_i − x_j) is the force on i; ``contact`` = (r0, r_c, D_rep, D_att)."""
    r0, rc, d_rep, d_att = contact
    r = math.sqrt(r2)
    return contact_force(r, r0, rc, d_rep, d_att) / r, contact_stiffness(r, r0, rc, d_rep, d_att)


@njit(cache=True, inline="always")
def _store_particle(i, ax, ay, az, cx, cy, cz, ks, acc, fcontact, kcontact):
    """Write particle i's SPH acceleration, contact force and contact stiffness sum."""
    acc[i, 0] = ax
    acc[i, 1] = ay
    acc[i, 2] = az
    fcontact[i, 0] = cx
    fcontact[i, 1] = cy
    fcontact[i, 2] = cz
    kcontact[i] = ks


@njit(cache=True, inline="always", fastmath=SUMS)
def _fluid_forces_of(i, x, v, m, n_fluid, start, nbr, fend, fpair, qpair, kind, mu, p_over_rho2, inv_rho, tensile,
                     w_scale, eps2, contact, tensile_on, acc, fcontact, kcontact):
    """Fluid particle i: SPH pressure, artificial pressure and viscosity over its fluid neighbours,
    contact over its wall neighbours; stored in acc[i], fcontact[i], kcontact[i]. ``tensile_on``
    False: no particle has R > 0, so the artificial-pressure test is skipped (it would be false)."""
    rc = contact[1]
    rc2 = rc * rc
    ax = ay = az = 0.0
    cx = cy = cz = ks = 0.0
    xi = (x[i, 0], x[i, 1], x[i, 2])
    vi = (v[i, 0], v[i, 1], v[i, 2])
    pr_i = p_over_rho2[i]
    ir_i = inv_rho[i]
    t_i = tensile[i]
    fe = fend[i]
    for s0 in range(start[i], fe):  # the fluid entries: one branch-free (vector) loop
        s = np.uint64(s0)  # unsigned slots and indices: no negative-index wrap-around in the loop
        j = np.uint64(nbr[s])
        d = sub(xi, (x[j, 0], x[j, 1], x[j, 2]))
        dx, dy, dz = d
        r2 = dot(d, d)
        f = fpair[s]  # 0 beyond the support: the terms below vanish exactly
        vx, vy, vz = sub(vi, (v[j, 0], v[j, 1], v[j, 2]))
        cp = pressure_coefficient(m[j], pr_i, p_over_rho2[j], f)
        if tensile_on:
            # R_ij = 0 where no negative pressure switched the artificial pressure on: the term is
            # then an exact zero, so it is added unconditionally (no branch in the loop)
            cp += tensile_coefficient(m[j], t_i + tensile[j], kernel_w_q(qpair[s], w_scale, kind), f)
        cv = viscous_coefficient(m[j], mu, ir_i, inv_rho[j], f, r2, eps2)
        ax += cp * dx + cv * vx
        ay += cp * dy + cv * vy
        az += cp * dz + cv * vz
    for s0 in range(fe, start[i + 1]):  # the wall entries: contact within r_c
        j = np.uint64(nbr[np.uint64(s0)])
        d = sub(xi, (x[j, 0], x[j, 1], x[j, 2]))
        dx, dy, dz = d
        r2 = dot(d, d)
        if r2 < rc2:
            c, kc = _contact_pair(r2, contact)
            cx += c * dx
            cy += c * dy
            cz += c * dz
            ks += kc
    _store_particle(i, ax, ay, az, cx, cy, cz, ks, acc, fcontact, kcontact)


@njit(cache=True, inline="always", fastmath=SUMS)
def _wall_forces_of(i, x, n_fluid, start, nbr, contact, wall_contact, excl_start, excl_other, acc, fcontact,
                    kcontact, fself):
    """Wall particle i: contact over its fluid neighbours (fcontact[i]), self-contact over the wall
    particles beyond two bonds (fself[i − n_fluid]); kcontact[i] sums both stiffnesses."""
    rc = contact[1]
    d_c, k_sc = wall_contact
    rc2 = rc * rc
    dc2 = d_c * d_c
    w = i - n_fluid
    cx = cy = cz = 0.0
    sx = sy = sz = ks = 0.0
    xi = (x[i, 0], x[i, 1], x[i, 2])
    for s0 in range(start[i], start[i + 1]):
        j = nbr[np.uint64(s0)]
        ju = np.uint64(j)
        d = sub(xi, (x[ju, 0], x[ju, 1], x[ju, 2]))
        dx, dy, dz = d
        r2 = dot(d, d)
        if j < n_fluid:
            if r2 < rc2:
                c, kc = _contact_pair(r2, contact)
                cx += c * dx
                cy += c * dy
                cz += c * dz
                ks += kc
        elif 0.0 < r2 < dc2 and not is_excluded(w, j - n_fluid, excl_start, excl_other):
            r = math.sqrt(r2)
            c = self_contact_force(r, d_c, k_sc) / r
            sx += c * dx
            sy += c * dy
            sz += c * dz
            ks += self_contact_stiffness(r, d_c, k_sc)
    _store_particle(i, 0.0, 0.0, 0.0, cx, cy, cz, ks, acc, fcontact, kcontact)
    fself[w, 0] = sx
    fself[w, 1] = sy
    fself[w, 2] = sz


@njit(cache=True, parallel=True, fastmath=SUMS)
def pair_forces(x, v, m, n_fluid, nl, fluid, terms, contact, self_contact, out):
    """Evaluate the pair forces (eqs. F4, F5, F8, C1, SC1) at the positions of the last
    :func:`continuity_rates`.

    ``nl``: the :class:`~.neighbours.NeighbourList`, its ``fpair``, ``qpair`` (F_ij and q_ij) those
    of the continuity pass. ``fluid``: the :class:`~.fluid.FluidLaw` (h, kernel id, viscosity μ, and
    the fluid ``spacing`` Δ at which the artificial pressure takes W(Δ)). ``terms``: the
    :class:`PressureTerms` of :func:`pressure_terms` (``tensile`` holds R_i). ``contact``: the
    :class:`~.coupling.ContactLaw` (r0, r_c, D_rep, D_att) of eq. C1; ``self_contact``: the
    :class:`~.self_contact.SelfContactLaw` (d_c, k of the wall self-contact SC1, d_c = 0: off),
    acting between wall particles that its exclusion CSR (the 1- and 2-rings) does not list.

    Outputs, the :class:`PairForces` ``out`` (overwritten):
      acc[i]      SPH acceleration of fluid particle i (pressure + viscosity); 0 for wall,
      fcontact[i] wall–fluid contact force on particle i (fluid and wall),
      kcontact[i] Σ |df/dr| over i's contact and self-contact pairs (time-step limit),
      fself[w]    self-contact force on wall particle w (wall-local).
    """
    start, nbr, fend, fpair, qpair = nl.start, nl.nbr, nl.fend, nl.fpair, nl.qpair
    h, kind, mu, spacing = fluid.h, fluid.kind, fluid.mu, fluid.spacing
    p_over_rho2, inv_rho, tensile = terms.p_over_rho2, terms.inv_rho, terms.tensile
    law = (contact.r0, contact.rc, contact.d_rep, contact.d_att)
    wall_contact = (self_contact.d_c, self_contact.k)
    excl_start, excl_other = self_contact.excl_start, self_contact.excl_other
    acc, fcontact, kcontact, fself = out.acc, out.fcontact, out.kcontact, out.fself
    n = x.shape[0]
    eps2 = 0.01 * h * h
    w_scale = kernel_w_factor(h, kind) / kernel_w(spacing, h, kind)  # W_ij/W(Δ) = kernel_w_q(q_ij, w_scale)
    # fluid and wall particles in two loops: each is split evenly over the threads (a wall particle
    # has a few contact pairs, a fluid one ~60 list entries)
    tensile_on = False
    for i in range(n_fluid):
        if tensile[i] > 0.0:
            tensile_on = True
            break
    if tensile_on:
        for i in prange(n_fluid):
            _fluid_forces_of(i, x, v, m, n_fluid, start, nbr, fend, fpair, qpair, kind, mu, p_over_rho2, inv_rho,
                             tensile, w_scale, eps2, law, True, acc, fcontact, kcontact)
    else:  # no negative pressure anywhere (the usual case): the loop without the artificial pressure
        for i in prange(n_fluid):
            _fluid_forces_of(i, x, v, m, n_fluid, start, nbr, fend, fpair, qpair, kind, mu, p_over_rho2, inv_rho,
                             tensile, w_scale, eps2, law, False, acc, fcontact, kcontact)
    for i in prange(n_fluid, n):
        _wall_forces_of(i, x, n_fluid, start, nbr, law, wall_contact, excl_start, excl_other, acc, fcontact,
                        kcontact, fself)
