"""What a config will run, before it runs: states, particle counts, Δt, time scales and cost.

``cellshrink list`` and ``cellshrink validate`` print these; every state's numbers are those of its
:class:`~cellshrink.engine.targets.ResolvedState`, the record the engine runs it from.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import math

from . import theory
from .config import RunConfig
from .engine.targets import COMPRESSED
from .params import CONTAINMENT_RATIO
from .sweep.progress import estimated_sim_time

# γΔt/m_w of the implicit dashpot measured stable (the symmetric sweep ran clean up to 7.9; D11)
DASHPOT_NUMBER_SAFE = 4.0

# the cost estimate's rate of one numba thread, particle-steps per second: a round, conservative
# figure for the default resolution, not a measurement (docs/performance.md has measured rates)
ONE_THREAD_RATE = 9e5


@dataclass
class StatePlan:
    index: int
    nominal: float
    turgor_target_pa: float
    start: str
    folder: str
    transfer_time_s: float
    window_s: float
    estimated_steps: int
    regime: str = ""  # wall in tension | near rest | compressed (buckles), from the spherical estimate
    stretch_estimate: float = math.nan  # λ = R/R_r of the spherical estimate
    spacing_m: float = math.nan  # fluid spacing Δ of the state's layout (the fresh one scaled with the cell, unless coarsened)
    r0_m: float = math.nan  # contact r0: Δ, or 1.7 × longest bond/√3 where that is larger (§6)
    r0_follows_wall: bool = False
    fluid_coarsening: float = 1.0  # Δ over the fresh lattice shrunk with the cell (resolution.buckled_spacing, §11.8)
    short_window: bool = False  # judged over steady.sphere_window × the whole window (D15), shorter than it

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class ConfigPlan:
    food: str
    cell_food: str
    n_fluid: int
    n_wall: int
    wall_subdivisions: int
    spacing_m: float
    h_m: float
    r0_m: float
    stretch_fresh: float
    rest_diameter_m: float
    diameter_m: float
    dt_s: float
    dt_limiter: str
    transfer_time_fresh_s: float
    transfer_acceleration: float
    mode: str
    x_rest: float  # 1/λ_fresh³: the volume ratio at which the wall is back at rest
    x_rest_mass: float  # the same as a mass ratio, corrected for the fluid's density and fill (§11.2)
    states: list[StatePlan]
    total_steps: int
    cpu_seconds: float
    warnings: list[str] = field(default_factory=list)

    @property
    def n_total(self) -> int:
        return self.n_fluid + self.n_wall

    def to_dict(self) -> dict:
        """Plain JSON types (``cellshrink validate --json``): every field, plus ``n_total``."""
        return {**asdict(self), "n_total": self.n_total}


class PlanError(RuntimeError):
    """The config passed validation but the engine cannot lay its fresh state out."""


def rest_moisture(params) -> tuple[float, float]:
    """X_rest = 1/λ_fresh³ (volume), and the mass ratio at which the wall is back at rest: the fluid
    at zero pressure is less dense (ρ0 against ρ(P_T0)) and fills less of the cell (its gap to the
    wall widens: N(0)/N(P_T0) of the layout lattice), so X_rest(mass) = X_rest ρ0 N(0)/(ρ(P_T0) N(P_T0))."""
    from .engine.layout import fluid_particle_count

    f, d = params.fluid, params.derived
    x_rest = d.stretch_fresh ** -3
    density = f.density_kg_m3 / theory.density_at_pressure(f.density_kg_m3, f.modulus_pa, params.cell.turgor_fresh_pa)
    fill = fluid_particle_count(params, 0.0) / fluid_particle_count(params)
    return x_rest, x_rest * density * fill


def state_plans(run_config: RunConfig, dt: float | None = None) -> list[StatePlan]:
    """The sweep's states with their time scales, regime, contact r0 and (given the fresh Δt) a step
    estimate."""
    from .sweep.cases import expand_states

    p = run_config.params
    d = p.derived
    out = []
    for case in expand_states(run_config):
        t = case.state
        steps = min(p.steady.max_steps, int(estimated_sim_time(p.steady, t.window) / dt)) if dt else 0
        # a buckled wall keeps its bonds at about their rest length: the longest bond never shrinks
        # with the cell below max(λ, 1) × the longest rest bond
        r0_wall = CONTAINMENT_RATIO * max(t.stretch, 1.0) * d.wall_bond_max / d.stretch_fresh * t.contraction
        r0 = p.contact.r0_factor * t.spacing
        follows = p.contact.r0_follows_wall and r0_wall > r0
        out.append(StatePlan(case.index, case.nominal, t.turgor, t.start, case.folder, t.tau_eff, t.window, steps,
                             t.regime, t.stretch, t.spacing, max(r0, r0_wall) if follows else r0, follows,
                             t.fluid_coarsening, t.short_window))
    return out


def plan_config(run_config: RunConfig) -> ConfigPlan:
    """Particle counts, the fresh state's Δt and its limiter, each state's time scales and the cost."""
    from .engine import new_state

    p = run_config.params
    d = p.derived
    from .sweep.cases import expand_states

    resolved = next((c.state for c in expand_states(run_config) if c.nominal == 1.0), None)
    try:
        fresh = new_state(p, 1.0, resolved=resolved)
    except Exception as err:
        raise PlanError(f"the fresh state cannot be set up: {err}") from None
    states = state_plans(run_config, fresh.dt)
    total = sum(s.estimated_steps for s in states)
    n_total = fresh.n_fluid + fresh.n_wall
    warnings = (_containment_warnings(p, states) + _drying_path_warnings(p, states)
                + _design_pressure_warnings(p, states))
    dashpot_number = d.wall_damping * fresh.dt / (d.wall_mass_total / d.n_wall)
    if p.wall.dashpot == "implicit" and dashpot_number > DASHPOT_NUMBER_SAFE:
        warnings.append(f"the bond dashpot's gamma*dt/m_w = {dashpot_number:.2g} at the fresh state exceeds "
                        f"{DASHPOT_NUMBER_SAFE:g}, beyond what was measured stable (docs/model.md D11); lower "
                        "wall.damping_ratio or wall.damping_n_s_m")
    return ConfigPlan(
        food=run_config.food, cell_food=p.cell.food, n_fluid=fresh.n_fluid, n_wall=fresh.n_wall,
        wall_subdivisions=p.resolution.wall_subdivisions, spacing_m=d.spacing, h_m=d.h, r0_m=d.r0,
        stretch_fresh=d.stretch_fresh, rest_diameter_m=2 * d.rest_radius, diameter_m=p.cell.diameter_m,
        dt_s=fresh.dt, dt_limiter=fresh.limiter, transfer_time_fresh_s=d.transfer_time_fresh,
        transfer_acceleration=p.drying.transfer_acceleration, mode=p.drying.mode,
        x_rest=rest_moisture(p)[0], x_rest_mass=rest_moisture(p)[1], states=states,
        total_steps=total, cpu_seconds=total * n_total / ONE_THREAD_RATE, warnings=warnings)


def _containment_warnings(params, states: list[StatePlan]) -> list[str]:
    """States that break the containment rule of §6 (r0 below 1.7 × longest bond/√3) because r0
    may not follow the wall (contact.r0_follows_wall off)."""
    if params.contact.r0_follows_wall:
        return []
    d = params.derived
    bad = [s for s in states if CONTAINMENT_RATIO * max(s.stretch_estimate, 1.0) * d.wall_bond_max / d.stretch_fresh
           > s.r0_m]
    if not bad:
        return []
    return ["contact.r0_follows_wall = false: at X/X0 = " + ", ".join(f"{s.nominal:g}" for s in bad)
            + " r0 falls below 1.7 x the longest wall bond / sqrt(3) and fluid may squeeze through the wall "
            "(docs/model.md §6)"]


def _drying_path_warnings(params, states: list[StatePlan]) -> list[str]:
    """The drying path into states that buckle, with the Shepard re-normalisation and no ambient
    pressure: measured, the apple fluid opens a cavity on the way to X/X0 = 0.1 (docs/validation.md,
    the route); with the ambient of D13 (the default) the same path converges with the fluid on the wall."""
    if params.numerics.density_correction != "shepard":  # "shepard_above_rest" leaves the buckled states out
        return []
    if params.derived.background_pressure > 0.0:  # the fluid below rest is not under tension
        return []
    buckled = [s for s in states if s.regime == COMPRESSED and s.start == "previous"]
    if not buckled:
        return []
    return [f"drying.start = {params.drying.start} with numerics.density_correction = shepard: at X/X0 = "
            + ", ".join(f"{s.nominal:g}" for s in buckled) + " the fluid is under tension and the "
            "re-normalised fluid opens a cavity on this route (measured on apple at 0.1; docs/validation.md); "
            "set numerics.density_correction = \"shepard_above_rest\" (or \"none\"), or keep the ambient pressure "
            "(numerics.background_pressure_ratio > 0)"]


def _design_pressure_warnings(params, states: list[StatePlan]) -> list[str]:
    """The contact designed for the ambient (D14) in states that buckle: measured, it let carrot
    0.1's fluid out while the wall snapped and took 1.5–1.7× the steps in apple and grape 0.1."""
    if params.contact.design_pressure != "ambient" or not params.derived.background_pressure > 0.0:
        return []
    buckled = [s for s in states if s.regime == COMPRESSED]
    if not buckled:
        return []
    return ["contact.design_pressure = ambient: at X/X0 = " + ", ".join(f"{s.nominal:g}" for s in buckled)
            + " the wall buckles, and there the contact designed for the ambient let fluid out (carrot 0.1) or "
            "took 1.5-1.7x the steps (apple, grape 0.1); it was verified on compressed spheres only (docs/model.md D14)"]
