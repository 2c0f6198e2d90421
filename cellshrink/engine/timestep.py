"""The adaptive time step (docs/model.md §8): Δt is the smallest of the stability limits."""

from __future__ import annotations

import math

import numpy as np

from ..physics.integrate import step_limits
from .state import LIMITERS, CellState


def next_dt(s: CellState) -> tuple[float, str]:
    """Δt = min of the limits of §8; returns (Δt, name of the limiting criterion).

    Also stores the step's reductions on the state (v_max, a_max, v_rms, kinetic energy, finite).
    """
    p = s.params
    vmax, amax, contact_ratio, spring_ratio, vrms, ke, finite = step_limits(
        s.v, s.acc, s.m, s.n_fluid, s.kcontact, s.kt_wall)
    s.v_max, s.a_max, s.v_rms, s.kinetic_energy, s.finite = vmax, amax, vrms, ke, finite
    if not finite:
        return math.nan, "non-finite"
    n = p.numerics
    c = s.numerics.sound_speed
    limits = [
        n.cfl_acoustic * s.h / (c + vmax),
        n.cfl_viscous * p.fluid.density_kg_m3 * s.h**2 / p.fluid.viscosity_pa_s,
        n.cfl_force * math.sqrt(s.h / amax) if amax > 0.0 else math.inf,
        n.cfl_spring * math.sqrt(spring_ratio),
        n.cfl_contact * math.sqrt(contact_ratio),
        s.m[s.n_fluid] / (4.0 * s.numerics.gamma_explicit) if s.numerics.gamma_explicit > 0.0 else math.inf,
    ]
    k = int(np.argmin(limits))
    return limits[k], LIMITERS[k]


def set_dt(s: CellState) -> None:
    """Set the next step's Δt and count its limiter."""
    s.dt, s.limiter = next_dt(s)


def count_limiter(s: CellState) -> None:
    s.limiter_counts[LIMITERS.index(s.limiter) if s.limiter in LIMITERS else 0] += 1
