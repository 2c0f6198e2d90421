"""Wall self-contact (docs/verification.md, check 11.5): a soft, conservative, short-range repulsion
between wall particles that are not within two bonds of each other.

Pair law (eq. SC1), with s = r/d_c and k a stiffness (N m⁻¹):

    U(r) = k d_c² (1 − s)³ / 3,   f(r) = −dU/dr = k d_c (1 − s)²,   |df/dr| = 2 k (1 − s)

for r < d_c, and U = f = 0 for r ≥ d_c; f > 0 pushes the pair apart. Why this form:

* U, f and df/dr all vanish at d_c, so a pair entering or leaving the range sees no force or
  stiffness jump (no energy kick from a discrete time step, smooth neighbour-list entry); the
  energy is exactly conserved by the continuous dynamics.
* The force is bounded (k d_c at r = 0) and so is the stiffness (2k): the explicit time step it
  needs is set once by k, whatever the configuration. A diverging (LJ-like) wall would set the
  step by the closest pair ever reached, and a pressed fold would freeze the run.
* It is the lowest-order polynomial ramp with both properties (p = 2, a linear force, has a
  stiffness jump of 2k at d_c). Higher powers put less force at the design gap for the same k
  (the hollow-site pairs below sit at r ≈ 0.76 d_c), so they need a larger k and end stiffer.

Which pairs: only wall particles farther apart than two bonds in the bond graph (a CSR of the
excluded 1-ring and 2-ring, :func:`wall_exclusion_csr`, checked with :func:`is_excluded`).
On a flat triangular lattice of spacing a the nearest non-excluded particle is at 3a·√3/2 ≈ 2.6a,
so with d_c ≈ one rest bond an undeformed or stretched wall feels no self-contact force; the
excluded 1-ring (a) and 2-ring (√3 a, 2a) are what a compressed or sheared wall brings inside d_c.

Strength (eq. SC2, :func:`self_contact_strength`): k such that two flat sheets pressed together by
a pressure P (each particle of area A_p loaded by P·A_p) keep the normal distance between their
planes at least h* = r_min_ratio·d_c at equilibrium, for every in-plane registration of the two
lattices. A particle at height h over the other sheet, at in-plane offset o from a lattice point,
carries the normal load

    F_n(h, o) = k Φ(h, o),   Φ(h, o) = Σ_j d_c (1 − r_j/d_c)² h / r_j,   r_j = (h² + |ρ_j − o|²)^½,

summed over the opposite lattice points ρ_j within d_c (triangular lattice, spacing
a = (2 A_p/√3)^½). Equilibrium F_n = P A_p then gives

    k = P A_p / min_o Φ(h*, o).

The minimum is over the irreducible wedge of offsets (on-top, bridge, hollow and between); for
d_c ≈ a it is the hollow site, o at a triangle centre, where the particle rests on three opposite
particles at in-plane distance a/√3, each at r = (h*² + a²/3)^½, with only h/r of each pair force
normal: Φ_min = 3 d_c (1 − r/d_c)² h*/r. (Needs r < d_c, i.e. h* < (d_c² − a²/3)^½: otherwise a
sheet in hollow registration is not held at h* by any finite k and a ValueError is raised.) The
smeared-sheet estimate (opposite sheet a continuum of 1/A_p particles per area,
F_n = (2π h/A_p) U(h)) gives k_smeared = 3 P A_p² / (2π s*(1 − s*)³ d_c³), s* = h*/d_c; it
over-estimates the load capacity of the hollow site (k_smeared ≈ 0.72 k at d_c = a, s* = 0.5)
and is not used. The particle distance between the sheets is at least the plane distance, so it
is ≥ h* as well.

Below h* the hollow-site capacity still rises, to a maximum (≈ 1.54 P A_p at s* = 0.5, d_c = a,
reached near h = 0.30 d_c) and then falls to 0 at h = 0: a load above that maximum pushes a
particle through the opposite triangle (the ramp is soft by design). A design gap below that
maximum's location would be an unstable equilibrium and is refused. Choose r_min_ratio for the
margin needed (d_c = a: s* = 0.5 gives k = 9.12 P A_p/d_c, s* = 0.6 gives 16.5 P A_p/d_c);
the loads that press folds of a dried, buckled cell together are of order the buckling
pressure (~1 kPa), far below the P_T0 design load.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit, prange

# The law as the pair kernel takes it (a numba named tuple): range d_c (0 = off) and stiffness k of
# eq. SC1, and the CSR of the excluded wall pairs (:func:`wall_exclusion_csr`, wall-local indices).
SelfContactLaw = namedtuple("SelfContactLaw", "d_c k excl_start excl_other")

__all__ = [
    "self_contact_force",
    "self_contact_potential",
    "self_contact_stiffness",
    "sheet_contact_load",
    "self_contact_strength",
    "self_contact_strength_smeared",
    "wall_exclusion_csr",
    "is_excluded",
    "self_contact_forces_bruteforce",
    "self_contact_energy_bruteforce",
]


# --------------------------------------------------------------------------
# Pair law (eq. SC1)
# --------------------------------------------------------------------------
@njit(cache=True, inline="always")
def self_contact_force(r: float, d_c: float, k: float) -> float:
    """f(r) = k d_c (1 − r/d_c)² for r < d_c, else 0 (eq. SC1); positive = repulsive."""
    if r >= d_c:
        return 0.0
    t = 1.0 - r / d_c
    return k * d_c * t * t


@njit(cache=True, inline="always")
def self_contact_potential(r: float, d_c: float, k: float) -> float:
    """U(r) = k d_c² (1 − r/d_c)³ / 3 for r < d_c, else 0, with f = −dU/dr exactly (eq. SC1)."""
    if r >= d_c:
        return 0.0
    t = 1.0 - r / d_c
    return k * d_c * d_c * t * t * t / 3.0


@njit(cache=True, inline="always")
def self_contact_stiffness(r: float, d_c: float, k: float) -> float:
    """|df/dr| = 2 k (1 − r/d_c) for r < d_c, else 0 (at most 2k; time-step limit, §8)."""
    if r >= d_c:
        return 0.0
    return 2.0 * k * (1.0 - r / d_c)


# --------------------------------------------------------------------------
# Strength (eq. SC2), plain numpy
# --------------------------------------------------------------------------
_SQRT3 = math.sqrt(3.0)


def _lattice_spacing(area_per_particle: float) -> float:
    """Triangular-lattice spacing a with (√3/2) a² = area per particle."""
    return math.sqrt(2.0 * area_per_particle / _SQRT3)


def _phi(gap: float, spacing: float, d_c: float, offsets: np.ndarray) -> np.ndarray:
    """Φ(h, o) of the module docstring for offsets (M, 2): the normal load per unit k."""
    a = spacing
    n = int(math.ceil(2.0 * (d_c + 2.0 * a) / a)) + 1
    i, j = np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1), indexing="ij")
    px = (i + 0.5 * j).ravel() * a
    py = (j * (_SQRT3 / 2.0)).ravel() * a
    dx = px[None, :] - offsets[:, 0:1]
    dy = py[None, :] - offsets[:, 1:2]
    r = np.sqrt(dx * dx + dy * dy + gap * gap)
    t = np.clip(1.0 - r / d_c, 0.0, None)
    return np.sum(d_c * t * t * gap / r, axis=1)


def _wedge_offsets(spacing: float, m: int = 48) -> np.ndarray:
    """Offsets on a barycentric grid of the irreducible wedge of the triangular lattice: the
    triangle on-top (0, 0) – bridge (a/2, 0) – hollow (a/2, a/(2√3)); all three corners included."""
    a = spacing
    corners = np.array([[0.0, 0.0], [0.5 * a, 0.0], [0.5 * a, 0.5 * a / _SQRT3]])
    pts = []
    for p in range(m + 1):
        for q in range(m + 1 - p):
            w = np.array([m - p - q, p, q], dtype=np.float64) / m
            pts.append(w @ corners)
    return np.array(pts)


def sheet_contact_load(gap: float, area_per_particle: float, d_c: float, offset=None) -> float:
    """Φ(h, o) (m): the normal self-contact force per unit k on one particle at normal distance
    ``gap`` above a flat triangular sheet with ``area_per_particle``, at in-plane ``offset`` (2,)
    from a lattice point (default: the minimum over all offsets, eq. SC2)."""
    a = _lattice_spacing(area_per_particle)
    if offset is None:
        return float(np.min(_phi(gap, a, d_c, _wedge_offsets(a))))
    return float(_phi(gap, a, d_c, np.asarray(offset, dtype=np.float64).reshape(1, 2))[0])


def self_contact_strength(pressure: float, area_per_particle: float, d_c: float, r_min_ratio: float) -> float:
    """k (N m⁻¹) of eq. SC2: two flat sheets pressed together by ``pressure`` (load
    pressure·area_per_particle on each particle) stay at least ``r_min_ratio``·d_c apart (normal
    distance of their planes) at equilibrium, in their worst in-plane registration.

    k = P A_p / min_o Φ(r_min_ratio·d_c, o); see the module docstring for Φ and the derivation.
    Raises ValueError for non-positive inputs, r_min_ratio outside (0, 1), a gap at which some
    registration has no opposite particle within d_c, or a gap on the unstable branch (where the
    worst-registration capacity Φ_min(h) no longer falls with h, so a slightly closer sheet is held
    less).
    """
    for name, val in (("pressure", pressure), ("area_per_particle", area_per_particle), ("d_c", d_c)):
        if not (math.isfinite(val) and val > 0.0):
            raise ValueError(f"{name} must be a positive finite number, got {val!r}")
    if not 0.0 < r_min_ratio < 1.0:
        raise ValueError(f"r_min_ratio must lie in (0, 1), got {r_min_ratio!r}")
    phi = sheet_contact_load(r_min_ratio * d_c, area_per_particle, d_c)
    if phi <= 0.0:
        a = _lattice_spacing(area_per_particle)
        h_max = math.sqrt(max(d_c * d_c - a * a / 3.0, 0.0))
        raise ValueError(
            f"no finite strength holds the sheets at {r_min_ratio}·d_c: in hollow registration no opposite "
            f"particle is within d_c; use r_min_ratio < {h_max / d_c:.3f} or a larger d_c"
        )
    if sheet_contact_load(0.99 * r_min_ratio * d_c, area_per_particle, d_c) <= phi:
        raise ValueError(
            f"r_min_ratio = {r_min_ratio} lies on the unstable branch of the sheet load (the capacity does "
            "not rise as the sheets approach); use a larger r_min_ratio"
        )
    return pressure * area_per_particle / phi


def self_contact_strength_smeared(pressure: float, area_per_particle: float, d_c: float, r_min_ratio: float) -> float:
    """Smeared-sheet estimate k = 3 P A_p² / (2π s (1 − s)³ d_c³), s = r_min_ratio (for comparison;
    it ignores the lattice and under-designs the hollow registration)."""
    s = r_min_ratio
    return 3.0 * pressure * area_per_particle**2 / (2.0 * math.pi * s * (1.0 - s) ** 3 * d_c**3)


# --------------------------------------------------------------------------
# Topological exclusion: the 1-ring and 2-ring of each wall particle
# --------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _stamp_new(u, v, stamp, out, at, store):
    """Count u (1 or 0) if not yet stamped with v; stamp it and store it at out[at] when ``store``."""
    if stamp[u] == v:
        return 0
    stamp[u] = v
    if store:
        out[at] = u
    return 1


@njit(cache=True, inline="always")
def _two_ring(v, adj_start, adj, stamp, out, off, store, rings):
    """Visit the 1-ring (and, with ``rings`` = 2, the 2-ring) of v, stamping them with v; store them
    at out[off:] when ``store``; return their number."""
    stamp[v] = v
    c = 0
    for s in range(adj_start[v], adj_start[v + 1]):
        u = adj[s]
        c += _stamp_new(u, v, stamp, out, off + c, store)
        if rings < 2:
            continue
        for t in range(adj_start[u], adj_start[u + 1]):
            c += _stamp_new(adj[t], v, stamp, out, off + c, store)
    return c


@njit(cache=True)
def _exclusion_kernel(n_wall, bonds, rings):
    """Adjacency CSR of the bond graph, then each particle's 1-ring (+ 2-ring) (count, fill, sort)."""
    ne = bonds.shape[0]
    deg = np.zeros(n_wall + 1, np.int64)
    for b in range(ne):
        deg[bonds[b, 0] + 1] += 1
        deg[bonds[b, 1] + 1] += 1
    adj_start = np.cumsum(deg)
    fill = adj_start[:n_wall].copy()
    adj = np.empty(2 * ne, np.int64)
    for b in range(ne):
        i = bonds[b, 0]
        j = bonds[b, 1]
        adj[fill[i]] = j
        fill[i] += 1
        adj[fill[j]] = i
        fill[j] += 1
    stamp = np.full(n_wall, -1, np.int64)
    dummy = np.empty(1, np.int64)
    count = np.zeros(n_wall + 1, np.int64)
    for v in range(n_wall):
        count[v + 1] = _two_ring(v, adj_start, adj, stamp, dummy, 0, False, rings)
    start = np.cumsum(count)
    other = np.empty(start[n_wall], np.int64)
    stamp[:] = -1
    for v in range(n_wall):
        _two_ring(v, adj_start, adj, stamp, other, start[v], True, rings)
        other[start[v]:start[v + 1]] = np.sort(other[start[v]:start[v + 1]])
    return start, other


def wall_exclusion_csr(n_wall: int, bonds, rings: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """CSR of the wall particles within ``rings`` bonds of each wall particle (its 1-ring, and with
    ``rings`` = 2 its 2-ring; itself not included), wall-local: the excluded partners of w are
    ``other[start[w]:start[w+1]]``, sorted ascending. ``bonds`` (E, 2) wall-local. Returns
    ``start (n_wall+1,)``, ``other`` int64."""
    if rings not in (1, 2):
        raise ValueError(f"rings must be 1 or 2, got {rings!r}")
    n = int(n_wall)
    e = np.asarray(bonds)
    if e.size == 0:
        e = e.reshape(0, 2)
    if e.ndim != 2 or e.shape[1] != 2 or not np.issubdtype(e.dtype, np.integer):
        raise ValueError("bonds must be an integer array of shape (E, 2)")
    if n < 0 or (e.size and (e.min() < 0 or e.max() >= n)):
        raise ValueError("n_wall must be >= 0 and exceed every bond index")
    if e.size and np.any(e[:, 0] == e[:, 1]):
        raise ValueError("bonds must join two different particles")
    return _exclusion_kernel(n, np.ascontiguousarray(e, dtype=np.int64), int(rings))


@njit(cache=True, inline="always")
def is_excluded(i, j, start, other) -> bool:
    """True if wall particle j (wall-local) is within two bonds of wall particle i: binary search
    in i's sorted slice ``other[start[i]:start[i+1]]``."""
    lo = start[i]
    hi = start[i + 1]
    while lo < hi:
        mid = (lo + hi) >> 1
        o = other[mid]
        if o < j:
            lo = mid + 1
        elif o > j:
            hi = mid
        else:
            return True
    return False


# --------------------------------------------------------------------------
# O(N_w²) reference loops (tests; the spec the neighbour-list loop must equal)
# --------------------------------------------------------------------------
@njit(cache=True, parallel=True)
def self_contact_forces_bruteforce(x, n_fluid, n_wall, d_c, k, excl_start, excl_other, force_out):
    """Self-contact force on every wall particle, gathered over all other wall particles (eq. SC1).

    Wall particle w is ``x[n_fluid + w]``. A pair (w, q) contributes when r < d_c, r > 0 and q is
    not within two bonds of w (``is_excluded``); the force on w is f(r)/r · (x_w − x_q). Writes
    ``force_out[w]`` (wall-local, (n_wall, 3), overwritten). Each pair is evaluated by both members
    from the same coordinate differences, so pair forces are equal and opposite to round-off.
    Coincident particles (r = 0) exert no force (no direction).
    """
    dc2 = d_c * d_c
    for w in prange(n_wall):
        i = n_fluid + w
        xi0 = x[i, 0]
        xi1 = x[i, 1]
        xi2 = x[i, 2]
        fx = 0.0
        fy = 0.0
        fz = 0.0
        for q in range(n_wall):
            if q == w:
                continue
            j = n_fluid + q
            dx = xi0 - x[j, 0]
            dy = xi1 - x[j, 1]
            dz = xi2 - x[j, 2]
            r2 = dx * dx + dy * dy + dz * dz
            if r2 >= dc2 or r2 == 0.0:
                continue
            if is_excluded(w, q, excl_start, excl_other):
                continue
            r = math.sqrt(r2)
            c = self_contact_force(r, d_c, k) / r
            fx += c * dx
            fy += c * dy
            fz += c * dz
        force_out[w, 0] = fx
        force_out[w, 1] = fy
        force_out[w, 2] = fz


@njit(cache=True, parallel=True)
def self_contact_energy_bruteforce(x, n_fluid, n_wall, d_c, k, excl_start, excl_other):
    """Total self-contact energy Σ_{pairs} U(r) (eq. SC1), each non-excluded pair once."""
    dc2 = d_c * d_c
    part = np.zeros(n_wall)
    for w in prange(n_wall):
        i = n_fluid + w
        e = 0.0
        for q in range(w + 1, n_wall):
            j = n_fluid + q
            dx = x[i, 0] - x[j, 0]
            dy = x[i, 1] - x[j, 1]
            dz = x[i, 2] - x[j, 2]
            r2 = dx * dx + dy * dy + dz * dz
            if r2 >= dc2:
                continue
            if is_excluded(w, q, excl_start, excl_other):
                continue
            e += self_contact_potential(math.sqrt(r2), d_c, k)
        part[w] = e
    total = 0.0
    for w in range(n_wall):
        total += part[w]
    return total
