"""Water transfer across the wall (docs/model.md §7).

Turgor mode: dM/dt = −a ρ0 L_p A_wall (P̄ − P_n) (eq. T1, with the acceleration factor a of
docs/model.md). Moisture mode: dM/dt = −(M − M_target)/τ_m. The mass change is shared over the
fluid particles in proportion to their mass, densities scaled alike (particle volumes kept).
"""

from __future__ import annotations

from numba import njit, prange


@njit(cache=True, inline="always")
def turgor_mass_rate(rho0: float, permeability: float, wall_area: float, turgor: float,
                     target: float, acceleration: float) -> float:
    """dM/dt of eq. T1 (kg/s)."""
    return -acceleration * rho0 * permeability * wall_area * (turgor - target)


@njit(cache=True, inline="always")
def moisture_mass_rate(mass: float, target_mass: float, time_constant: float) -> float:
    """dM/dt relaxing M to the moisture target (eq. T2)."""
    return -(mass - target_mass) / time_constant


@njit(cache=True, parallel=True)
def scale_fluid_mass(m, rho, n_fluid, factor):
    """m_i ← factor·m_i and ρ_i ← factor·ρ_i for every fluid particle."""
    for i in prange(n_fluid):
        m[i] *= factor
        rho[i] *= factor


@njit(cache=True)
def fluid_mass(m, n_fluid):
    """Σ m_i over fluid particles, summed in index order (deterministic)."""
    s = 0.0
    for i in range(n_fluid):
        s += m[i]
    return s
