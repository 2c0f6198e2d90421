"""Kick–drift–kick pieces and the per-step reductions for the time-step limits (docs/model.md §8)."""

from __future__ import annotations

import math

import numba
from numba import njit, prange


@njit(cache=True, inline="always")
def owned_rows(part, parts, n_fluid, n):
    """The rows thread ``part`` of ``parts`` owns (D16): its contiguous, near-equal share of the fluid
    rows 0 … n_fluid−1 and its share of the wall rows n_fluid … n−1, as (lo_f, hi_f, lo_w, hi_w)."""
    n_wall = n - n_fluid
    return ((part * n_fluid) // parts, ((part + 1) * n_fluid) // parts,
            n_fluid + (part * n_wall) // parts, n_fluid + ((part + 1) * n_wall) // parts)


@njit(cache=True)
def _total_acceleration_rows(m, n_fluid, acc_sph, forces, wall_forces, acc, lo, hi):
    for i in range(lo, hi):
        inv = 1.0 / m[i]
        if i < n_fluid:
            for d in range(3):
                f = forces[0][i, d]
                for k in range(1, len(forces)):
                    f += forces[k][i, d]
                acc[i, d] = acc_sph[i, d] + f * inv
        else:
            w = i - n_fluid
            for d in range(3):
                f = forces[0][i, d]
                for k in range(1, len(forces)):
                    f += forces[k][i, d]
                for k in range(len(wall_forces)):
                    f += wall_forces[k][w, d]
                acc[i, d] = f * inv


@njit(cache=True, parallel=True)
def _total_acceleration(m, n_fluid, acc_sph, forces, wall_forces, acc, parts):
    """See :func:`total_acceleration`. Each thread takes its share of the fluid and its share of the
    wall, the particles its pair and wall loops take (D16); ``parts`` is the thread count."""
    for p in prange(parts):
        lo_f, hi_f, lo_w, hi_w = owned_rows(p, parts, n_fluid, m.shape[0])
        _total_acceleration_rows(m, n_fluid, acc_sph, forces, wall_forces, acc, lo_f, hi_f)
        _total_acceleration_rows(m, n_fluid, acc_sph, forces, wall_forces, acc, lo_w, hi_w)


@njit(cache=True)
def _add_scaled_rows(y, dydt, dt, lo, hi):
    for i in range(lo, hi):
        y[i, 0] += dt * dydt[i, 0]
        y[i, 1] += dt * dydt[i, 1]
        y[i, 2] += dt * dydt[i, 2]


@njit(cache=True, parallel=True)
def _add_scaled(y, dydt, dt, n_fluid, parts):
    """y ← y + dt·dy/dt, each thread over its share of the fluid and its share of the wall (the
    particles its pair and wall loops take, so that positions and velocities stay in the cache of
    the core that uses them next; D16); ``parts`` is the thread count."""
    for p in prange(parts):
        lo_f, hi_f, lo_w, hi_w = owned_rows(p, parts, n_fluid, y.shape[0])
        _add_scaled_rows(y, dydt, dt, lo_f, hi_f)
        _add_scaled_rows(y, dydt, dt, lo_w, hi_w)


def total_acceleration(m, n_fluid, acc_sph, forces, wall_forces, acc):
    """a_i = a_sph,i + Σ f_i/m_i over the (N, 3) force arrays of the tuple ``forces`` (at least one;
    the engine's: the wall–fluid contact) for fluid particles; Σ f_i/m_i over ``forces`` and the
    wall-local (N_w, 3) arrays of ``wall_forces`` for wall particles (the engine's: bond, dashpot
    and bending forces, self-contact, the outside pressure of eq. A1), written into ``acc``. The
    forces are summed in the order of the tuples, ``forces`` first."""
    _total_acceleration(m, n_fluid, acc_sph, forces, wall_forces, acc, numba.get_num_threads())


def kick(v, acc, dt, n_fluid):
    """v ← v + dt·a (``n_fluid``: where the wall particles start)."""
    _add_scaled(v, acc, dt, n_fluid, numba.get_num_threads())


def drift(x, v, dt, n_fluid):
    """x ← x + dt·v for all particles (``n_fluid``: where the wall particles start)."""
    _add_scaled(x, v, dt, n_fluid, numba.get_num_threads())


@njit(cache=True, parallel=True)
def advance_density(rho, drho, n_fluid, dt):
    """ρ ← ρ + dt·dρ/dt for fluid (continuity, eq. F2)."""
    for i in prange(n_fluid):
        rho[i] += dt * drho[i]


@njit(cache=True)
def step_limits(v, acc, m, n_fluid, kcontact, kt_wall):
    """Reductions for Δt (§8): (max fluid speed, max |a|, min m/Σ|df/dr| over contact particles,
    min m_w/k_t over wall particles, rms fluid speed, kinetic energy, finite flag)."""
    vmax2 = 0.0
    amax2 = 0.0
    contact_ratio = math.inf
    spring_ratio = math.inf
    v2sum = 0.0
    ke = 0.0
    finite = True
    n = v.shape[0]
    for i in range(n):
        s2 = v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2
        a2 = acc[i, 0] ** 2 + acc[i, 1] ** 2 + acc[i, 2] ** 2
        if not (math.isfinite(s2) and math.isfinite(a2)):
            finite = False
        ke += 0.5 * m[i] * s2
        if i < n_fluid:
            v2sum += s2
            if s2 > vmax2:
                vmax2 = s2
        else:
            k = kt_wall[i - n_fluid]
            if k > 0.0 and m[i] / k < spring_ratio:
                spring_ratio = m[i] / k
        if a2 > amax2:
            amax2 = a2
        if kcontact[i] > 0.0 and m[i] / kcontact[i] < contact_ratio:
            contact_ratio = m[i] / kcontact[i]
    vrms = math.sqrt(v2sum / max(n_fluid, 1))
    return math.sqrt(vmax2), math.sqrt(amax2), contact_ratio, spring_ratio, vrms, ke, finite


@njit(cache=True)
def wall_normal_load(fcontact, n_fluid, normals):
    """Σ_w f_contact,w · n̂_w (outward) and Σ_w |f_contact,w| over the wall (turgor, §7; check §10.5)."""
    s = 0.0
    a = 0.0
    for w in range(normals.shape[0]):
        i = n_fluid + w
        s += fcontact[i, 0] * normals[w, 0] + fcontact[i, 1] * normals[w, 1] + fcontact[i, 2] * normals[w, 2]
        a += math.sqrt(fcontact[i, 0] ** 2 + fcontact[i, 1] ** 2 + fcontact[i, 2] ** 2)
    return s, a


@njit(cache=True, parallel=True)
def nearest_wall_distance(x, n_fluid, out):
    """Distance from each fluid particle to the nearest wall particle (brute force; measurements only)."""
    n = x.shape[0]
    for i in prange(n_fluid):
        best = math.inf
        for k in range(n_fluid, n):
            d2 = (x[i, 0] - x[k, 0]) ** 2 + (x[i, 1] - x[k, 1]) ** 2 + (x[i, 2] - x[k, 2]) ** 2
            if d2 < best:
                best = d2
        out[i] = math.sqrt(best)


@njit(cache=True, parallel=True)
def nearest_fluid_distance(x, n_fluid, start, nbr, out):
    """Distance from each fluid particle to its nearest other fluid particle among its CSR list
    entries (inf if it has none; measurements only). The list holds every pair closer than 2h, so
    any pair closer than that is found."""
    for i in prange(n_fluid):
        best = math.inf
        for s in range(start[i], start[i + 1]):
            j = nbr[s]
            if j < n_fluid:
                d2 = (x[i, 0] - x[j, 0]) ** 2 + (x[i, 1] - x[j, 1]) ** 2 + (x[i, 2] - x[j, 2]) ** 2
                if d2 < best:
                    best = d2
        out[i] = math.sqrt(best)


@njit(cache=True)
def fluid_volume(m, rho, n_fluid):
    """Σ m_i/ρ_i over the fluid (sets the smoothing length, §4)."""
    s = 0.0
    for i in range(n_fluid):
        s += m[i] / rho[i]
    return s
