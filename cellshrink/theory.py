"""Closed-form results of the model used to lay out states, set contact strengths and check runs.

Equation numbers refer to docs/model.md.
"""

from __future__ import annotations

import math


def wall_pressure(stretch: float, shear_modulus: float, thickness: float, rest_radius: float) -> float:
    """Pressure held by the inflated bond network, P(λ) = (2 G T0 / R_r)(λ − λ⁻⁵) (eq. W2)."""
    return 2.0 * shear_modulus * thickness / rest_radius * (stretch - stretch**-5)


def wall_pressure_slope(stretch: float, shear_modulus: float, thickness: float, rest_radius: float) -> float:
    """dP/dλ of :func:`wall_pressure`."""
    return 2.0 * shear_modulus * thickness / rest_radius * (1.0 + 5.0 * stretch**-6)


def solve_stretch_at_radius(pressure: float, shear_modulus: float, thickness: float, radius: float) -> float:
    """λ such that a wall laid out at ``radius`` with rest radius radius/λ holds ``pressure``.

    Solves P = (2 G T0 λ / R)(λ − λ⁻⁵), i.e. the pre-stretch λ_fresh of §3 when R = D0/2.
    The left side is increasing in λ > 1, so bisection on [1, 100] is safe.
    """
    if pressure <= 0.0:
        raise ValueError("turgor must be > 0 to pre-stretch the wall")
    c = 2.0 * shear_modulus * thickness / radius

    def g(lam: float) -> float:
        return c * lam * (lam - lam**-5) - pressure

    lo, hi = 1.0, 100.0
    if g(hi) < 0.0:
        raise ValueError("the wall cannot hold this turgor at any stretch below 100")
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if g(mid) > 0.0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def solve_stretch_at_pressure(pressure: float, shear_modulus: float, thickness: float, rest_radius: float) -> float:
    """λ ≥ 1 with P(λ) = pressure for a wall of rest radius R_r (spherical estimate, §7).

    A non-positive pressure gives λ = 1 (the wall at rest; the model has no buckled branch).
    """
    if pressure <= 0.0:
        return 1.0
    lo, hi = 1.0, 100.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if wall_pressure(mid, shear_modulus, thickness, rest_radius) > pressure:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def transfer_time(radius: float, stretch: float, shear_modulus: float, thickness: float,
                  rest_radius: float, permeability: float) -> float:
    """Relaxation time of the transfer law, τ = (R/3)/(L_p ε_w) with ε_w = V dP/dV (§7)."""
    elastic_modulus = stretch / 3.0 * wall_pressure_slope(stretch, shear_modulus, thickness, rest_radius)
    return radius / 3.0 / (permeability * elastic_modulus)


def contact_repulsion_strength(pressure: float, wall_area_per_particle: float, spacing: float,
                               standoff: float, rc_factor: float, attraction_ratio: float,
                               r0: float | None = None) -> float:
    """D_rep that puts a fluid particle at stand-off d* = standoff·r0 under ``pressure`` (eq. C3).

    With the wall smeared at area a_w per particle the normal load at distance d < r0 is
    F_n(d) = (π d / 2a_w){D_rep[(r0/d)² − 1]² − D_att[1 − (r0/r_c)²]²}; setting
    F_n(d*) = P Δ² with D_att = ratio·D_rep gives D_rep. ``r0`` defaults to the spacing Δ.
    """
    rep = (1.0 / standoff**2 - 1.0) ** 2
    att = attraction_ratio * (1.0 - 1.0 / rc_factor**2) ** 2
    if rep <= att:
        raise ValueError("contact: attraction cancels repulsion at the chosen stand-off")
    d_star = standoff * (spacing if r0 is None else r0)
    return pressure * spacing**2 * 2.0 * wall_area_per_particle / (math.pi * d_star) / (rep - att)


def contact_standoff_ratio(pressure_ratio: float, standoff: float, rc_factor: float,
                           attraction_ratio: float) -> float:
    """Stand-off d/r0 at which the smeared-wall load of eq. C3 equals P Δ², for a pressure
    ``pressure_ratio`` times the design pressure that puts it at ``standoff`` (r0 = Δ).

    Used to lay the fluid out at the gap a state's turgor implies. Bisection on (0.3, 1).
    """
    att = attraction_ratio * (1.0 - 1.0 / rc_factor**2) ** 2

    def load(s: float) -> float:  # F_n(d)/(P_design Δ²) up to the common factor
        return s * ((1.0 / s**2 - 1.0) ** 2 - att)

    target = pressure_ratio * load(standoff)
    lo, hi = 0.3, 1.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if load(mid) > target:  # load falls with distance
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def contact_tension_capacity(pressure: float, standoff: float, rc_factor: float, attraction_ratio: float) -> float:
    """Largest tension (Pa, as a positive number) the wall–fluid attraction of eq. C1 can pass from
    the fluid to the wall, for a contact law designed for ``pressure`` at the stand-off (eq. C3).

    With the wall smeared over its area, a fluid particle at distance d ∈ [r0, r_c) feels the
    attraction F_n(d) = (2π d D_att/a_w) [r0²/(2r²) − r0⁴/(4r⁴)]_d^{r_c}; against the design load
    F_n(d*) = P Δ² this is a fixed fraction of P, maximal near d = 1.04 r0 (4.3 % of P for the
    defaults). Beyond it a fluid under tension comes off the wall instead of pulling it in.
    """
    rep = (1.0 / standoff**2 - 1.0) ** 2
    att = attraction_ratio * (1.0 - 1.0 / rc_factor**2) ** 2
    design = 0.5 * math.pi * standoff * (rep - att)  # F_n(d*) a_w / (D_rep r0)
    best = 0.0
    for k in range(2001):
        d = 1.0 + (rc_factor - 1.0) * k / 2000.0  # d / r0
        bracket = (0.5 / rc_factor**2 - 0.25 / rc_factor**4) - (0.5 / d**2 - 0.25 / d**4)
        best = max(best, -2.0 * math.pi * d * attraction_ratio * bracket)
    return pressure * best / design


def sphere_volume(radius: float) -> float:
    return 4.0 / 3.0 * math.pi * radius**3


def bond_damping(damping_ratio: float, shear_modulus: float, thickness: float, wall_particle_mass: float) -> float:
    """Dashpot γ of a bond for a damping ratio ζ of its small-strain oscillator (§5, D11):
    γ = ζ · 2√(k μ) with k = 2√3 G T0 (an equilateral bond) and μ = m_w/2, i.e.
    γ = ζ √(4√3 G T0 m_w). ζ = 4.80 gives the published 5·10⁻⁶ N s m⁻¹ of the apple wall at n = 4."""
    return damping_ratio * math.sqrt(4.0 * math.sqrt(3.0) * shear_modulus * thickness * wall_particle_mass)


def shell_bending_rigidity(shear_modulus: float, thickness: float) -> float:
    """κ = E T0³ / (12 (1 − ν²)) of a thin shell with E = 3G, ν = 1/2, i.e. κ = G T0³/3 (§5)."""
    return shear_modulus * thickness**3 / 3.0


def classical_buckling_pressure(kappa: float, young_2d: float, radius: float) -> float:
    """p_c = 4√(κY)/R² of a thin spherical shell (§11.6); the W1 network's Y is 4 G T0."""
    return 4.0 * math.sqrt(kappa * young_2d) / radius**2


def sound_speed(modulus: float, rho0: float) -> float:
    """Speed of sound of the weakly compressible fluid, c = √(K/ρ0) (eq. F3)."""
    return math.sqrt(modulus / rho0)


def density_at_pressure(rho0: float, modulus: float, pressure: float) -> float:
    """Density at which the equation of state gives ``pressure``: ρ = ρ0 (1 + P/K) (inverse of eq. F3)."""
    return rho0 * (1.0 + pressure / modulus)


def mirror_buckling_volume(depth_ratio: float) -> float:
    """ΔV/V_r = (3/2) δ² − (1/2) δ³ of a sphere whose cap of height d = δ R_r is reflected through
    its base plane (the isometric dimple of §12): twice the cap's volume π d²(3R_r − d)/3."""
    return 1.5 * depth_ratio**2 - 0.5 * depth_ratio**3


def mirror_buckling_depth(volume_loss: float) -> float:
    """The cap height d/R_r of the isometric dimple that removes ``volume_loss`` = ΔV/V_r (§12):
    the root in [0, 2] of (3/2) δ² − (1/2) δ³ = ΔV/V_r (monotone there); NaN outside [0, 1] (a
    wall above its rest volume has no dimple; the cap cannot remove more than the sphere)."""
    if not 0.0 <= volume_loss <= 1.0:
        return math.nan
    lo, hi = 0.0, 2.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if mirror_buckling_volume(mid) < volume_loss:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
