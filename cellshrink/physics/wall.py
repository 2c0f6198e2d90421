"""Cell-wall laws (docs/model.md §5): neo-Hookean bond force of fixed thickness, bond
dashpot (explicit force or exact implicit decay), and the wall's current mesh measures.

Bonds are a fixed edge array (j, k) over wall-local indices with rest length l0 and rest
area A_b; they never enter the neighbour search. Wall particle w is global particle
``n_fluid + w``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .vec3 import dot, sub, triangle_terms


@njit(cache=True, inline="always")
def bond_force(length: float, l0: float, area: float, g_t: float) -> float:
    """Central bond force, positive in tension: f_b = (2 G T0 A_b / l0)(λ³ − λ⁻³), λ = l/l0 (eq. W1).

    ``g_t`` is G·T0.
    """
    lam = length / l0
    return 2.0 * g_t * area / l0 * (lam * lam * lam - 1.0 / (lam * lam * lam))


@njit(cache=True, inline="always")
def bond_energy(length: float, l0: float, area: float, g_t: float) -> float:
    """U_b = 2 G T0 A_b (λ⁴/4 + λ⁻²/2 − 3/4) with dU_b/dl = f_b (tests)."""
    lam = length / l0
    return 2.0 * g_t * area * (0.25 * lam**4 + 0.5 / (lam * lam) - 0.75)


@njit(cache=True, inline="always")
def bond_tangent_stiffness(length: float, l0: float, area: float, g_t: float) -> float:
    """k_t = df_b/dl = (2 G T0 A_b / l0²)(3λ² + 3λ⁻⁴) (§8)."""
    lam = length / l0
    return 2.0 * g_t * area / (l0 * l0) * (3.0 * lam * lam + 3.0 / lam**4)


@njit(cache=True, parallel=True)
def wall_bond_forces(x, v, n_fluid, bonds, l0, area, inc_start, inc_bond, inc_other, g_t,
                     gamma_explicit, force, kt_max_out):
    """Gather bond forces on each wall particle over its incident bonds (each bond evaluated by
    both ends, exactly antisymmetric). Adds the explicit dashpot f = −γ((v_k − v_j)·ê)ê when
    ``gamma_explicit`` > 0. Writes ``force[w]`` (wall-local) and, per wall particle, the largest
    tangent stiffness of its bonds into ``kt_max_out[w]``."""
    n_wall = inc_start.shape[0] - 1
    for w in prange(n_wall):
        i = n_fluid + w
        xi = (x[i, 0], x[i, 1], x[i, 2])
        fx = fy = fz = kmax = 0.0
        for s in range(inc_start[w], inc_start[w + 1]):
            b = inc_bond[s]
            j = n_fluid + inc_other[s]
            d = sub((x[j, 0], x[j, 1], x[j, 2]), xi)
            length = math.sqrt(dot(d, d))
            c = bond_force(length, l0[b], area[b], g_t) / length
            if gamma_explicit > 0.0:
                vrel = dot(sub((v[j, 0], v[j, 1], v[j, 2]), (v[i, 0], v[i, 1], v[i, 2])), d) / length
                c += gamma_explicit * vrel / length
            fx += c * d[0]
            fy += c * d[1]
            fz += c * d[2]
            kt = bond_tangent_stiffness(length, l0[b], area[b], g_t)
            if kt > kmax:
                kmax = kt
        force[w, 0] = fx
        force[w, 1] = fy
        force[w, 2] = fz
        kt_max_out[w] = kmax


# bonds per chunk of the dashpot's set-up pass (fixed, so the pass does not depend on the thread count)
_DASHPOT_CHUNK = 256


@njit(cache=True)
def _dashpot_schedule(n_wall, bonds):
    """The bonds in the order of their level in the sweep: level(b) = 1 + the largest level of the
    bonds before b (in bond order) that share a particle with b. Bonds of one level share no
    particle, and a bond comes after every earlier bond it shares a particle with, so a sweep in
    this order (stable within a level) applies to every particle the same updates in the same
    order, on the same values, as the sweep in bond order: the result is identical. Returns the
    bond indices (E,) int64 sorted by level."""
    nb = bonds.shape[0]
    last = np.zeros(n_wall, np.int64)
    level = np.empty(nb, np.int64)
    depth = 0
    for b in range(nb):
        j = bonds[b, 0]
        k = bonds[b, 1]
        lv = max(last[j], last[k]) + 1
        level[b] = lv
        last[j] = lv
        last[k] = lv
        depth = max(depth, lv)
    count = np.zeros(depth + 2, np.int64)
    for b in range(nb):
        count[level[b] + 1] += 1
    for lv in range(depth + 1):
        count[lv + 1] += count[lv]
    order = np.empty(nb, np.int64)
    for b in range(nb):
        lv = level[b]
        order[count[lv]] = b
        count[lv] += 1
    return order


def dashpot_workspace(bonds, n_wall: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Workspace of :func:`implicit_dashpot` for a fixed bond array: the bonds in sweep order
    (E,2) int64 (wall-local; see :func:`_dashpot_schedule`), their indices in ``bonds`` (E,), and the
    per-bond scratch (E,8) float64. Build once per run."""
    b = np.ascontiguousarray(bonds, dtype=np.int64).reshape(-1, 2)
    nw = int(n_wall) if n_wall is not None else (int(b.max()) + 1 if b.size else 0)
    order = _dashpot_schedule(nw, b)
    return np.ascontiguousarray(b[order]), order, np.empty((b.shape[0], 8))


@njit(cache=True, parallel=True)
def _dashpot_setup(x, m, n_fluid, sweep, gamma, dt, geo):
    """Per bond q of the sweep order, (j, k) = sweep[q]: unit vector ê = (x_k − x_j)/|x_k − x_j|
    (geo[q, 0:3]), reduced mass μ = m_j m_k/(m_j + m_k) (geo[q, 3]), decay 1 − exp(−γ dt/μ)
    (geo[q, 4]), m_j, m_k (geo[q, 5:7]).

    Positions do not change during the sweeps, so these are the numbers each bond update would
    compute; the exponential is reused while consecutive bonds have the same γ dt/μ (equal masses:
    once per chunk)."""
    nb = sweep.shape[0]
    for ch in prange((nb + _DASHPOT_CHUNK - 1) // _DASHPOT_CHUNK):
        last_arg = math.nan
        last_decay = 0.0
        for q in range(ch * _DASHPOT_CHUNK, min(nb, (ch + 1) * _DASHPOT_CHUNK)):
            j = n_fluid + sweep[q, 0]
            k = n_fluid + sweep[q, 1]
            e = sub((x[k, 0], x[k, 1], x[k, 2]), (x[j, 0], x[j, 1], x[j, 2]))
            inv = 1.0 / math.sqrt(dot(e, e))
            mj = m[j]
            mk = m[k]
            mu = mj * mk / (mj + mk)
            arg = -gamma * dt / mu
            if arg != last_arg:
                last_arg = arg
                last_decay = 1.0 - math.exp(arg)
            geo[q, 0] = e[0] * inv
            geo[q, 1] = e[1] * inv
            geo[q, 2] = e[2] * inv
            geo[q, 3] = mu
            geo[q, 4] = last_decay
            geo[q, 5] = mj
            geo[q, 6] = mk


@njit(cache=True, error_model="numpy")
def _dashpot_sweeps(v, n_fluid, sweep, geo):
    """Exact decay of each bond's relative normal velocity (eq. W3), equal and opposite, with the
    geometry and decay factors of :func:`_dashpot_setup`: forward over the sweep order, then
    backward. Consecutive bonds of one level share no particle, so their updates do not wait on
    each other. (One loop body for both directions, written out: an inlined helper taking the
    arrays costs a reference-count call per bond.)"""
    nb = sweep.shape[0]
    for step in range(2 * nb):
        q = step if step < nb else 2 * nb - 1 - step
        j = np.uint64(n_fluid + sweep[q, 0])
        k = np.uint64(n_fluid + sweep[q, 1])
        ex = geo[q, 0]
        ey = geo[q, 1]
        ez = geo[q, 2]
        vrel = (v[k, 0] - v[j, 0]) * ex + (v[k, 1] - v[j, 1]) * ey + (v[k, 2] - v[j, 2]) * ez
        impulse = geo[q, 3] * vrel * geo[q, 4]
        aj = impulse / geo[q, 5]
        ak = impulse / geo[q, 6]
        v[j, 0] += aj * ex
        v[j, 1] += aj * ey
        v[j, 2] += aj * ez
        v[k, 0] -= ak * ex
        v[k, 1] -= ak * ey
        v[k, 2] -= ak * ez


def implicit_dashpot(x, v, m, n_fluid, bonds, gamma, dt, work=None):
    """Exact decay of each bond's relative normal velocity over dt (eq. W3) in a symmetric sweep:
    every bond in order over dt/2, then in reverse order over dt/2 (D11).

    For bond (j, k) with reduced mass μ = m_j m_k/(m_j + m_k) the normal relative velocity
    decays by exp(−γ dt/μ) (= exp(−2γ dt/m_w) for equal masses); the impulse is applied equal and
    opposite, so momentum is conserved and kinetic energy never grows. A single ordered sweep is
    not symmetric in the bonds and, measured, drives in-plane tearing of the wall (and fluid
    escape) once γΔt/m_w exceeds about 1.3; the forward–backward sweep stays stable to ≥ 8.

    ``work`` is :func:`dashpot_workspace` of ``bonds`` (built here when None). The sweeps run in
    an order of the bonds that gives the same numbers as bond order (:func:`_dashpot_schedule`) and
    lets consecutive updates overlap; the bond directions and decay factors (positions are fixed
    during the sweeps) are computed first, in parallel.
    """
    if work is None:
        work = dashpot_workspace(bonds)
    sweep, _, geo = work
    if sweep.shape[0] == 0:
        return
    _dashpot_setup(x, m, n_fluid, sweep, gamma, 0.5 * dt, geo)
    _dashpot_sweeps(v, n_fluid, sweep, geo)


@njit(cache=True)
def scatter_triangle_normals(x, n_fluid, triangles, divisor, out):
    """out[w] = Σ_{t∋w} N_t / divisor (wall-local), N_t = (x_b − x_a) × (x_c − x_a) the outward
    triangle normal of length twice its area; returns the enclosed volume Σ_t x_a·(x_b × x_c)/6
    (divergence theorem) and the area Σ_t |N_t|/2 of the closed mesh."""
    for w in range(out.shape[0]):
        out[w, 0] = 0.0
        out[w, 1] = 0.0
        out[w, 2] = 0.0
    vol = 0.0
    area = 0.0
    for t in range(triangles.shape[0]):
        a = n_fluid + triangles[t, 0]
        b = n_fluid + triangles[t, 1]
        c = n_fluid + triangles[t, 2]
        nrm, triple = triangle_terms((x[a, 0], x[a, 1], x[a, 2]), (x[b, 0], x[b, 1], x[b, 2]),
                                     (x[c, 0], x[c, 1], x[c, 2]))
        area += 0.5 * math.sqrt(dot(nrm, nrm))
        vol += triple / 6.0
        for q in range(3):
            w = triangles[t, q]
            for k in range(3):
                out[w, k] += nrm[k] / divisor
    return vol, area


@njit(cache=True)
def mesh_measures(x, n_fluid, triangles, normals_out):
    """Enclosed volume (divergence theorem), area, and area-weighted outward vertex normals
    (unit, wall-local, written into ``normals_out``) of the current wall mesh. Returns (V, A)."""
    vol, area = scatter_triangle_normals(x, n_fluid, triangles, 1.0, normals_out)
    for w in range(normals_out.shape[0]):
        s = math.sqrt(normals_out[w, 0] ** 2 + normals_out[w, 1] ** 2 + normals_out[w, 2] ** 2)
        if s > 0.0:
            normals_out[w, 0] /= s
            normals_out[w, 1] /= s
            normals_out[w, 2] /= s
    return vol, area


@njit(cache=True)
def bond_stretch_stats(x, n_fluid, bonds, l0):
    """(min, mean, max) bond stretch λ = l/l0 of the current wall."""
    lo = np.inf
    hi = 0.0
    s = 0.0
    for b in range(bonds.shape[0]):
        j = n_fluid + bonds[b, 0]
        k = n_fluid + bonds[b, 1]
        d = math.sqrt((x[k, 0] - x[j, 0]) ** 2 + (x[k, 1] - x[j, 1]) ** 2 + (x[k, 2] - x[j, 2]) ** 2)
        lam = d / l0[b]
        s += lam
        lo = min(lo, lam)
        hi = max(hi, lam)
    return lo, s / max(bonds.shape[0], 1), hi


@njit(cache=True)
def longest_bond(x, n_fluid, bonds):
    """Length of the longest bond of the current wall (the containment rule of §6 / §11.8)."""
    best = 0.0
    for b in range(bonds.shape[0]):
        j = n_fluid + bonds[b, 0]
        k = n_fluid + bonds[b, 1]
        d2 = (x[k, 0] - x[j, 0]) ** 2 + (x[k, 1] - x[j, 1]) ** 2 + (x[k, 2] - x[j, 2]) ** 2
        if d2 > best:
            best = d2
    return math.sqrt(best)
