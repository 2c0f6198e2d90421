"""Wall–fluid contact (docs/model.md §6): one Lennard-Jones-type pair force.

f(r) = D [(r0/r)⁴ − (r0/r)²] / r for r < r_c, with D = D_rep for r < r0 (repulsion) and
D = D_att for r0 ≤ r < r_c (attraction); positive f pushes the pair apart (eq. C1).
"""

from __future__ import annotations

from collections import namedtuple

from numba import njit

# The law's current numbers as the pair kernels take them (a numba named tuple).
ContactLaw = namedtuple("ContactLaw", "r0 rc d_rep d_att")


@njit(cache=True, inline="always")
def contact_force(r: float, r0: float, rc: float, d_rep: float, d_att: float) -> float:
    """Magnitude f(r) of eq. C1 (positive = repulsive); 0 at and beyond r_c."""
    if r >= rc:
        return 0.0
    s2 = (r0 / r) ** 2
    d = d_rep if r < r0 else d_att
    return d * (s2 * s2 - s2) / r


@njit(cache=True, inline="always")
def contact_stiffness(r: float, r0: float, rc: float, d_rep: float, d_att: float) -> float:
    """|df/dr| of eq. C1, for the contact time-step limit (§8)."""
    if r >= rc:
        return 0.0
    d = d_rep if r < r0 else d_att
    s2 = (r0 / r) ** 2
    return abs(d * (-5.0 * s2 * s2 + 3.0 * s2) / (r * r))


@njit(cache=True, inline="always")
def contact_potential(r: float, r0: float, rc: float, d_rep: float, d_att: float) -> float:
    """U(r) with f = −dU/dr, continuous at r0 (U(r0) = 0); jumps to 0 at r_c like the force (tests)."""
    if r >= rc:
        return 0.0
    d = d_rep if r < r0 else d_att
    s2 = (r0 / r) ** 2
    return d * (0.25 * s2 * s2 - 0.5 * s2 + 0.25)
