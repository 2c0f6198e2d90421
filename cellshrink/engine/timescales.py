"""Time scales of a state (docs/model.md §7, §8): pure functions of the parameters and the state's
spherical estimate. :func:`~.targets.resolve_state` calls them once per state.
"""

from __future__ import annotations

from .. import theory
from ..params import ModelParams


def moisture_time(params: ModelParams) -> float:
    """τ_m of the moisture mode (eq. T2): ``drying.moisture_time_s``, or by default the fresh
    transfer time with the configured acceleration."""
    p = params
    if p.drying.moisture_time_s > 0.0:
        return p.drying.moisture_time_s
    return p.derived.transfer_time_fresh / p.drying.transfer_acceleration


def transfer_time(params: ModelParams, mode: str, radius: float, rest: float) -> float:
    """τ_eff of a state whose spherical estimate has ``radius`` and whose wall rests at ``rest``:
    τ/a (turgor mode, §7) or τ_m (moisture mode)."""
    if mode == "moisture":
        return moisture_time(params)
    c = params.cell
    tau = theory.transfer_time(radius, radius / rest, c.wall_shear_modulus_pa, c.wall_thickness_m, rest,
                               params.wall.permeability_m_pa_s)
    return tau / params.drying.transfer_acceleration


def window_length(params: ModelParams, tau_eff: float, in_place: bool) -> float:
    """Length of the steady-state test's averaging window: max(window_tau·τ_eff, min_window_s) (§8),
    with window_tau × ``sphere_window`` for a state that settles in place (``in_place``: no water to
    move, no buckling; D15)."""
    s = params.steady
    tau = s.window_tau * (s.sphere_window if in_place else 1.0)
    return max(tau * tau_eff, s.min_window_s)
