"""Cell-wall laws (docs/model.md §5): neo-Hookean bond force of fixed thickness, bond
dashpot (explicit force or exact implicit decay), and the wall's current mesh measures.

Bonds are a fixed edge array (j, k) over wall-local indices with rest length l0 and rest
area A_b; they never enter the neighbour search. Wall particle w is global particle
``n_fluid + w``.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit, prange

from .vec3 import dot, sub, triangle_terms

# The bonds as :func:`wall_bond_forces` takes them (a numba named tuple): the (E, 2) edge array,
# rest lengths l0 and rest areas A_b per bond, and the CSR of bonds per wall particle
# (geometry.bond_incidence: start, bond index, other end).
WallBonds = namedtuple("WallBonds", "bonds l0 area inc_start inc_bond inc_other")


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


@njit(cache=True)
def stretch_energy(x, n_fluid, bonds, l0, area, g_t):
    """Total stretching energy Σ_b U_b of the wall (eq. W1), summed in bond order."""
    e = 0.0
    for b in range(bonds.shape[0]):
        d = x[n_fluid + bonds[b, 1]] - x[n_fluid + bonds[b, 0]]
        e += bond_energy(math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]), l0[b], area[b], g_t)
    return e


@njit(cache=True, inline="always")
def bond_tangent_stiffness(length: float, l0: float, area: float, g_t: float) -> float:
    """k_t = df_b/dl = (2 G T0 A_b / l0²)(3λ² + 3λ⁻⁴) (§8)."""
    lam = length / l0
    return 2.0 * g_t * area / (l0 * l0) * (3.0 * lam * lam + 3.0 / lam**4)


@njit(cache=True, parallel=True)
def wall_bond_forces(x, v, n_fluid, wall, g_t, gamma_explicit, force, kt_max_out):
    """Gather bond forces on each wall particle over its incident bonds of the :class:`WallBonds`
    ``wall`` (each bond evaluated by both ends, exactly antisymmetric), ``g_t`` = G·T0. Adds the
    explicit dashpot f = −γ((v_k − v_j)·ê)ê when ``gamma_explicit`` > 0. Writes ``force[w]``
    (wall-local) and, per wall particle, the largest tangent stiffness of its bonds into
    ``kt_max_out[w]``."""
    l0, area, inc_start, inc_bond, inc_other = wall.l0, wall.area, wall.inc_start, wall.inc_bond, wall.inc_other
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


# blocks of the wall numbering whose inner bonds the dashpot sweeps side by side (a fixed number, so the
# sweep order, and with it the result, does not depend on the thread count)
DASHPOT_BLOCKS = 4


@njit(cache=True)
def _level_order(n_wall, bonds, members):
    """``members`` (bond indices, ascending) in the order of their level in the sweep: level(b) = 1 +
    the largest level of the members before b that share a particle with b. Members of one level
    share no particle, and a bond comes after every earlier member it shares a particle with, so a
    sweep in this order (stable within a level) applies to every particle the same updates in the
    same order, on the same values, as the sweep over ``members`` in bond order: the result is
    identical, and consecutive updates do not wait on each other."""
    nb = members.shape[0]
    last = np.zeros(n_wall, np.int64)
    level = np.empty(nb, np.int64)
    depth = 0
    for q in range(nb):
        b = members[q]
        j = bonds[b, 0]
        k = bonds[b, 1]
        lv = max(last[j], last[k]) + 1
        level[q] = lv
        last[j] = lv
        last[k] = lv
        depth = max(depth, lv)
    count = np.zeros(depth + 2, np.int64)
    for q in range(nb):
        count[level[q] + 1] += 1
    for lv in range(depth + 1):
        count[lv + 1] += count[lv]
    order = np.empty(nb, np.int64)
    for q in range(nb):
        lv = level[q]
        order[count[lv]] = members[q]
        count[lv] += 1
    return order


def dashpot_sweep_order(bonds, n_wall: int, blocks: int = DASHPOT_BLOCKS) -> tuple[np.ndarray, np.ndarray]:
    """The order of the dashpot's forward sweep (eq. W3, D11, D16) and where its classes start.

    The wall particles are cut into ``blocks`` equal ranges of their numbering (w·blocks // n_wall);
    a bond whose two ends lie in block c is of class c, any other (between blocks) of class
    ``blocks``. The sweep takes the classes in turn, each in bond order. Bonds of different blocks
    share no particle, so the blocks can be swept side by side with the same result; the wall
    numbering along a Morton curve (D16) keeps the bonds between blocks few. Within a class the bonds
    are in :func:`_level_order`. Returns ``(order (E,) int64, class_start (blocks+2,) int64)``."""
    b = np.ascontiguousarray(bonds, dtype=np.int64).reshape(-1, 2)
    nw = max(int(n_wall), 1)
    block = (np.arange(nw, dtype=np.int64) * int(blocks)) // nw
    bj, bk = block[b[:, 0]], block[b[:, 1]]
    cls = np.where(bj == bk, bj, int(blocks))
    members = np.argsort(cls, kind="stable")
    class_start = np.searchsorted(cls[members], np.arange(int(blocks) + 2)).astype(np.int64)
    order = np.concatenate([_level_order(nw, b, members[class_start[c]:class_start[c + 1]])
                            for c in range(int(blocks) + 1)]) if b.shape[0] else np.zeros(0, np.int64)
    return order.astype(np.int64), class_start


def dashpot_workspace(bonds, n_wall: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Workspace of :func:`implicit_dashpot` for a fixed bond array: the bonds in sweep order
    (E,2) int64 (wall-local; :func:`dashpot_sweep_order`), their indices in ``bonds`` (E,), the start
    of each class in that order (blocks+2,), and the per-bond scratch (E,8) float64. Build once per
    run."""
    b = np.ascontiguousarray(bonds, dtype=np.int64).reshape(-1, 2)
    nw = int(n_wall) if n_wall is not None else (int(b.max()) + 1 if b.size else 0)
    order, class_start = dashpot_sweep_order(b, nw)
    return np.ascontiguousarray(b[order]), order, class_start, np.empty((b.shape[0], 8))


@njit(cache=True)
def _dashpot_setup(x, m, n_fluid, sweep, gamma, dt, geo, lo, hi):
    """Per bond q = lo … hi−1 of the sweep order, (j, k) = sweep[q]: unit vector ê = (x_k − x_j)/|x_k − x_j|
    (geo[q, 0:3]), reduced mass μ = m_j m_k/(m_j + m_k) (geo[q, 3]), decay 1 − exp(−γ dt/μ)
    (geo[q, 4]), m_j, m_k (geo[q, 5:7]).

    Positions do not change during the sweeps, so these are the numbers each bond update would
    compute; the exponential is reused while consecutive bonds have the same γ dt/μ (equal masses:
    once per range)."""
    last_arg = math.nan
    last_decay = 0.0
    for q in range(lo, hi):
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
def _dashpot_range(v, n_fluid, sweep, geo, lo, hi, forward):
    """Exact decay of each bond's relative normal velocity (eq. W3), equal and opposite, over the
    bonds lo … hi−1 of the sweep order (backward when not ``forward``), with the geometry and decay
    factors of :func:`_dashpot_setup`. (One loop body for both directions, written out: an inlined
    helper taking the arrays costs a reference-count call per bond.)"""
    n = hi - lo
    for step in range(n):
        q = lo + step if forward else hi - 1 - step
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


@njit(cache=True, parallel=True)
def _dashpot_sweeps(x, v, m, n_fluid, sweep, gamma, dt, geo, class_start):
    """The forward sweep over the sweep order, then the backward one: the blocks' classes side by
    side (they share no particle), each after its own set-up, the bonds between blocks alone after
    them (forward) and before them (backward)."""
    blocks = class_start.shape[0] - 2
    for c in prange(blocks):
        _dashpot_setup(x, m, n_fluid, sweep, gamma, dt, geo, class_start[c], class_start[c + 1])
        _dashpot_range(v, n_fluid, sweep, geo, class_start[c], class_start[c + 1], True)
    _dashpot_setup(x, m, n_fluid, sweep, gamma, dt, geo, class_start[blocks], class_start[blocks + 1])
    _dashpot_range(v, n_fluid, sweep, geo, class_start[blocks], class_start[blocks + 1], True)
    _dashpot_range(v, n_fluid, sweep, geo, class_start[blocks], class_start[blocks + 1], False)
    for c in prange(blocks):
        _dashpot_range(v, n_fluid, sweep, geo, class_start[c], class_start[c + 1], False)


def implicit_dashpot(x, v, m, n_fluid, bonds, gamma, dt, work=None):
    """Exact decay of each bond's relative normal velocity over dt (eq. W3) in a symmetric sweep:
    every bond in the sweep order over dt/2, then in reverse order over dt/2 (D11, D16).

    For bond (j, k) with reduced mass μ = m_j m_k/(m_j + m_k) the normal relative velocity
    decays by exp(−γ dt/μ) (= exp(−2γ dt/m_w) for equal masses); the impulse is applied equal and
    opposite, so momentum is conserved and kinetic energy never grows. A single ordered sweep is
    not symmetric in the bonds and, measured, drives in-plane tearing of the wall (and fluid
    escape) once γΔt/m_w exceeds about 1.3; the forward–backward sweep stays stable to ≥ 8.

    ``work`` is :func:`dashpot_workspace` of ``bonds`` (built here when None). The sweep order
    (:func:`dashpot_sweep_order`) is fixed by the bonds alone, so the result does not depend on the
    thread count; each range of bonds computes its bond directions and decay factors (positions are
    fixed during the sweeps) before its forward sweep.
    """
    if work is None:
        work = dashpot_workspace(bonds)
    sweep, _, class_start, geo = work
    if sweep.shape[0] == 0:
        return
    _dashpot_sweeps(x, v, m, n_fluid, sweep, gamma, 0.5 * dt, geo, class_start)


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
