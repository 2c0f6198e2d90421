"""Kick–drift–kick stepping with the water transfer (docs/model.md §7, §8), and setting a state up.

:func:`new_state` lays a state out and evaluates its first forces; :func:`restore_state` does the
same from a checkpoint; :func:`step` advances one Δt. ``before_forces`` hooks (the Shepard
re-initialisation) run after the density and mass updates of a step, before its forces.
"""

from __future__ import annotations

from typing import Callable, Iterable

from ..params import ModelParams
from ..physics.integrate import advance_density, drift, kick
from ..physics.transfer import fluid_mass, moisture_mass_rate, scale_fluid_mass, turgor_mass_rate
from ..physics.wall import implicit_dashpot
from . import rhs
from .descent import lay_out_descended, settle_time
from .layout import lay_out, lay_out_from
from .state import CellState
from .targets import ResolvedState, resolve_state
from .timestep import count_limiter, set_dt

Hook = Callable[[CellState], None]


def new_state(params: ModelParams, nominal: float, start: str | None = None, previous: dict | None = None,
              resolved: ResolvedState | None = None) -> CellState:
    """The state with nominal moisture ``nominal`` laid out (§3) and its first forces evaluated.

    ``resolved`` is the state as the sweep resolved it (:func:`~.targets.resolve_state`; resolved
    here from ``nominal`` and ``start`` when not given). With ``start = "previous"`` (the drying
    path, §11.7) the particles are those of ``previous`` (the steady particles of the state before,
    :meth:`CellState.particles`, as many as that state had); the transfer law then takes the fluid
    to this state's target, as drying would. A ``descent`` state (§12.1) lowers its wall and lays the
    fluid out inside it (:func:`~.descent.lay_out_descended`), or, given ``previous`` (a checkpoint
    of it), starts from those particles without descending again; its wall is held in place for the
    first ``drying.descent_settle`` T_b while the fluid settles (:func:`~.descent.settle_time`).
    """
    params.validate()
    targets = resolved if resolved is not None else resolve_state(params, nominal, start)
    if targets.nominal != nominal or (start is not None and targets.start != start):
        raise ValueError(f"state {nominal:g}: the resolved state is that of {targets.nominal:g}, start {targets.start}")
    if targets.start == "previous" or (targets.start == "descent" and previous is not None):
        if previous is None:
            raise ValueError(f"state {nominal:g}: drying.start = previous needs the particles of the state before it")
        layout = lay_out_from(params, targets.contraction, previous, bumped=targets.start == "descent")
        s = CellState(params, targets, layout)
        s.load_particles(previous)
    elif targets.start == "descent":
        s = CellState(params, targets, lay_out_descended(params, targets))
    else:
        s = CellState(params, targets, lay_out(params, targets.contraction, targets.layout_radius,
                                               targets.layout_pressure))
    if targets.start == "descent":
        s.wall_held_until = settle_time(params, s.mesh, targets.rest_radius)
    rhs.rebuild(s)
    rhs.continuity(s)
    rhs.evaluate(s)
    set_dt(s)
    return s


def restore_state(params: ModelParams, data: dict, resolved: ResolvedState | None = None) -> CellState:
    """A state from :meth:`CellState.checkpoint` output. The neighbour list is rebuilt from the
    stored reference positions, so stepping on gives the same numbers as the original run."""
    start = str(data["start"])
    # a drying-path state takes its layout (the particle count) from the checkpoint's own particles;
    # every array is then overwritten
    previous = {name: data[name] for name in CellState.PARTICLES} if start in ("previous", "descent") else None
    if resolved is not None and resolved.start != start:
        resolved = None  # a checkpoint of another start rule: its own start holds
    s = new_state(params, float(data["nominal"]), start=start, previous=previous, resolved=resolved)
    s.load(data)
    s.rebuilds -= 1  # build_list counts the rebuild below
    rhs.build_list(s)
    return s


def transfer(s: CellState, dt: float) -> None:
    """Mass transfer over dt (eq. T1 with the filtered turgor of D2, or T2), shared in proportion
    to particle mass."""
    p = s.params
    mass = fluid_mass(s.m, s.n_fluid)
    if s.numerics.turgor_mode:
        alpha = min(dt / (p.drying.turgor_filter * s.targets.tau_eff), 1.0)
        f = s.turgor_filtered
        f[0] += alpha * (s.turgor - f[0])
        f[1] += alpha * (f[0] - f[1])
        rate = turgor_mass_rate(p.fluid.density_kg_m3, p.wall.permeability_m_pa_s, s.wall_area, f[1],
                                s.targets.turgor, p.drying.transfer_acceleration)
    else:
        rate = moisture_mass_rate(mass, s.targets.mass, s.targets.tau_moisture)
    dm = rate * dt
    scale_fluid_mass(s.m, s.rho, s.n_fluid, 1.0 + dm / mass)
    s.mass_delivered += dm


def step(s: CellState, before_forces: Iterable[Hook] = ()) -> None:
    """One kick–drift–kick step (§8) with the transfer law applied after the drift."""
    nf = s.n_fluid
    dt = s.dt
    half = 0.5 * dt
    implicit = s.numerics.implicit_dashpot
    gamma, bonds, work = s.numerics.wall_damping, s.mesh.bonds, s.dashpot_work
    held = s.t < s.wall_held_until  # a descended wall held while the fluid settles (§12.1)
    kick(s.v, s.acc, half, nf)
    if implicit:
        implicit_dashpot(s.x, s.v, s.m, nf, bonds, gamma, half, work)
    if held:
        s.v[nf:] = 0.0
    drift(s.x, s.v, dt, nf)
    s.t += dt
    if held and (s.t >= s.wall_held_until or s.t > rhs.softening_from(s)):
        rhs.set_contact(s)  # softened or released: the contact of the released wall (contact.descent_design)
    s.last_dt = dt
    s.step_count += 1
    if rhs.needs_rebuild(s):
        rhs.rebuild(s)
    # density advanced with the half-step velocities, like a position (symplectic, D1)
    rhs.continuity(s)
    advance_density(s.rho, s.drho, nf, dt)
    transfer(s, dt)
    for hook in before_forces:
        hook(s)
    rhs.evaluate(s)
    kick(s.v, s.acc, half, nf)
    if implicit:
        implicit_dashpot(s.x, s.v, s.m, nf, bonds, gamma, half, work)
    if held:
        s.v[nf:] = 0.0
    set_dt(s)
    count_limiter(s)
