"""A dryness state resolved once (docs/model.md §3, §7, §8): what it is driven to, where it starts,
which options act on it, its time scales and its steady-state tolerances.

:func:`resolve_state` is the one place where the rules that make a state are applied; the engine,
the sweep, ``cellshrink list``/``validate`` and ``merge`` read the frozen :class:`ResolvedState`
it returns instead of working any of it out again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .. import theory
from ..params import NEAR_REST, ModelParams
from .layout import below_rest, compressed, contact_design_pressure, fluid_coarsening, fluid_particle_count
from .timescales import moisture_time, transfer_time, window_length

# fresh: the fresh layout; estimate: the state's own spherical estimate; previous: the steady
# particles of the state before it in the sweep (the drying path, §11.7); descent: the wall lowered
# from its rest shape to the state's volume, then filled (the slow route below rest, §12.1)
START_MODES = ("fresh", "estimate", "previous", "descent")

COMPRESSED = "compressed (buckles)"  # the regime of a state whose wall is below its rest size


def regime(stretch: float) -> str:
    """Where a state's wall is, from λ = R/R_r of its spherical estimate (§11)."""
    if stretch > 1.0 + NEAR_REST:
        return "wall in tension"
    return COMPRESSED if compressed(stretch) else "near rest"


@dataclass(frozen=True)
class Tolerances:
    """What the steady-state test of §8 compares a state's two trailing windows against."""

    mass: float  # relative change of the fluid mass
    volume: float  # relative change of the enclosed volume
    pressure: float  # change of the turgor over pressure_scale
    target: float  # distance of the turgor from its target over pressure_scale (turgor mode)
    v_rms: float  # m/s, the window's root-mean-square speed
    pressure_scale: float  # Pa: |P_n| in turgor mode, else the estimate where positive; at least 0.05 P_T0


@dataclass(frozen=True)
class ResolvedState:
    """One dryness state, resolved from the parameters and its nominal moisture X_n."""

    nominal: float  # X_n
    mode: str  # drying.mode: "moisture" or "turgor"
    start: str  # where its particles come from: "fresh", "estimate", "previous" or "descent" (START_MODES)
    turgor: float  # P_n (turgor mode; P_T0 for the fresh state); NaN for a dried state in moisture mode
    mass: float  # moisture-mode target fluid mass (NaN in turgor mode)
    contraction: float  # the rest-length factor s(X) of the wall (§5)
    rest_radius: float  # R_r · s(X)
    estimate_radius: float  # radius of the spherical estimate (§7)
    stretch: float  # λ = estimate_radius / rest_radius
    regime: str  # wall in tension | near rest | compressed (buckles)
    below_rest: bool  # λ < 1: the ambient pressure acts (D13)
    compressed: bool  # λ < 1 − NEAR_REST: the wall buckles
    pressure_estimate: float  # the wall law's turgor at the estimate (§7, §11.2)
    fluid_coarsening: float  # the fluid lattice at the estimate, over the fresh one shrunk with the cell (§11.8)
    spacing: float  # the fluid spacing Δ of a layout at the estimate
    layout_radius: float  # the wall's radius when laid out: D0/2 (fresh), the estimate; NaN (previous, descent)
    layout_pressure: float  # the fluid pressure it is laid out at (§3); NaN (previous); 0 (descent)
    ambient: float  # p_a in the fluid and outside the wall (eq. A1, D13); 0 above rest
    contact_design: float  # the pressure the contact's D_rep is designed for (eq. C3, D14)
    released_contact_design: float  # the same once a descended wall is released (§12.1); else contact_design
    shepard: bool  # the Shepard re-normalisation (eq. F6) runs in this state
    tau_eff: float  # the transfer time: τ/a (turgor mode) or τ_m (moisture mode)
    tau_moisture: float  # τ_m of eq. T2
    settles_in_place: bool  # at its target mass from its layout and not buckling (D15)
    window: float  # the steady-state test's window (§8, D15)
    full_window: float  # the window without the D15 shortening
    tolerances: Tolerances

    @property
    def pressure_scale(self) -> float:
        return self.tolerances.pressure_scale

    @property
    def short_window(self) -> bool:
        """Judged over steady.sphere_window × the whole window (D15), shorter than it."""
        return self.window < self.full_window


def turgor_target(p: ModelParams, nominal: float) -> float:
    """P_n of the state with nominal moisture X_n in turgor mode (§7): the linear law P_n = P_T0 · X_n.
    NaN in moisture mode, where the turgor is an output (§11.1), except for the fresh state (P_T0)."""
    if p.drying.mode == "moisture" and nominal != 1.0:
        return math.nan
    return p.cell.turgor_fresh_pa * nominal


def contraction_factor(p: ModelParams, nominal: float) -> float:
    """Rest-length factor s(X) of the wall contraction option (§5): 1, or 1 − c(1 − X_n)."""
    if p.wall.contraction == "linear":
        return 1.0 - p.wall.contraction_coefficient * (1.0 - nominal)
    return 1.0


def fresh_layout_mass(params: ModelParams) -> float:
    """Fluid mass of the fresh layout, ρ0(1 + P_T0/K)Δ³·N_f (moisture-mode reference, §7)."""
    f = params.fluid
    rho = theory.density_at_pressure(f.density_kg_m3, f.modulus_pa, params.cell.turgor_fresh_pa)
    return rho * params.derived.spacing**3 * fluid_particle_count(params)


def resolve_state(params: ModelParams, nominal: float, start: str | None = None) -> ResolvedState:
    """The state with nominal moisture ``nominal``, resolved; ``start`` overrides the start rule."""
    if not (0.0 < nominal <= 1.0) or not math.isfinite(nominal):
        raise ValueError(f"state: nominal moisture must be in (0, 1], got {nominal!r}")
    if start is not None and start not in START_MODES:
        raise ValueError(f"drying.start: {start!r} is not one of {', '.join(START_MODES)}")
    p, c, d = params, params.cell, params.derived
    mode = p.drying.mode
    mass = nominal * fresh_layout_mass(p) if mode == "moisture" else math.nan
    turgor = turgor_target(p, nominal)
    contraction = contraction_factor(p, nominal)
    rest = d.rest_radius * contraction
    radius = _estimate_radius(p, mode, nominal, turgor, rest)
    stretch = radius / rest
    estimate = theory.wall_pressure(stretch, c.wall_shear_modulus_pa, c.wall_thickness_m, rest)
    start = start or _start_rule(p, nominal, stretch)
    below = below_rest(stretch)
    ambient = d.background_pressure if below else 0.0
    design = contact_design_pressure(p, ambient > 0.0)
    coarsening = fluid_coarsening(p, radius, rest)
    tau = transfer_time(p, mode, radius, rest)
    in_place = _settles_in_place(mode, start, nominal, stretch)
    # below the wall's rest size the unbuckled estimate (a compressed sphere) says nothing of the
    # turgor of the buckled cell, whose scale is the buckling pressure: the floor applies
    scale = max(abs(turgor) if mode == "turgor" else max(estimate, 0.0), 0.05 * c.turgor_fresh_pa)
    s = p.steady
    correction = p.numerics.density_correction
    return ResolvedState(
        nominal=nominal, mode=mode, start=start, turgor=turgor, mass=mass, contraction=contraction,
        rest_radius=rest, estimate_radius=radius, stretch=stretch, regime=regime(stretch), below_rest=below,
        compressed=compressed(stretch), pressure_estimate=estimate, fluid_coarsening=coarsening,
        spacing=d.spacing * radius / d.radius * coarsening,
        layout_radius={"fresh": d.radius, "estimate": radius}.get(start, math.nan),
        layout_pressure=_layout_pressure(p, start, mode, turgor, estimate),
        ambient=ambient, contact_design=design * (p.drying.descent_settle_contact if start == "descent" else 1.0),
        released_contact_design=ambient if start == "descent" and p.contact.descent_design == "ambient"
        and ambient > 0.0 else design,
        shepard=correction == "shepard" or (correction == "shepard_above_rest" and not compressed(stretch)),
        tau_eff=tau, tau_moisture=moisture_time(p), settles_in_place=in_place,
        window=window_length(p, tau, in_place), full_window=window_length(p, tau, False),
        tolerances=Tolerances(s.tol_mass, s.tol_volume, s.tol_pressure, s.tol_target, s.v_rms_tol_m_s, scale),
    )


def _estimate_radius(p: ModelParams, mode: str, nominal: float, turgor: float, rest: float) -> float:
    """Radius of the state's spherical estimate (§7): where the wall law holds the turgor target
    (turgor mode), or, in moisture mode, where the laid-out fluid holds exactly the target mass."""
    if mode == "moisture":
        return moisture_estimate_radius(p, nominal, rest)
    c = p.cell
    return theory.solve_stretch_at_pressure(turgor, c.wall_shear_modulus_pa, c.wall_thickness_m, rest) * rest


def moisture_estimate_radius(params: ModelParams, nominal: float, rest: float, iterations: int = 4) -> float:
    """The radius R at which the state's layout holds X_n × the fresh layout mass (§7, §11.1).

    The layout at R is the fresh lattice scaled by s = R/R0, at the pressure P(R) the wall law gives
    (not below 0), with N(P) particles (the gap to the wall follows the contact stand-off at P) at
    c × the scaled spacing (c = 1 but in a buckling state with ``resolution.buckled_spacing``,
    :func:`~.layout.fluid_coarsening`): its mass N(P, c) ρ(P) (c s Δ0)³ equals X_n N_fresh ρ(P_T0) Δ0³
    when s³ = X_n (N_fresh/(N(P, c) c³)) ρ(P_T0)/ρ(P). A fixed point in R, reached in a few iterations.
    """
    c, f, d = params.cell, params.fluid, params.derived
    rho_fresh = theory.density_at_pressure(f.density_kg_m3, f.modulus_pa, c.turgor_fresh_pa)
    n_fresh = fluid_particle_count(params)
    radius = d.radius * nominal ** (1.0 / 3.0)
    for _ in range(iterations if nominal != 1.0 else 0):
        pressure = max(theory.wall_pressure(radius / rest, c.wall_shear_modulus_pa, c.wall_thickness_m, rest), 0.0)
        rho = theory.density_at_pressure(f.density_kg_m3, f.modulus_pa, pressure)
        coarse = fluid_coarsening(params, radius, rest)
        count = fluid_particle_count(params, pressure, coarse, below_rest(radius / rest))
        ratio = n_fresh / (count * coarse**3)
        radius = d.radius * (nominal * ratio * rho_fresh / rho) ** (1.0 / 3.0)
    return radius


def _layout_pressure(p: ModelParams, start: str, mode: str, turgor: float, estimate: float) -> float:
    """The fluid pressure a state is laid out at (§3): P_T0 for the fresh layout; the turgor target
    in turgor mode; the wall law's pressure at the estimate in moisture mode, but not below zero
    (a compressed wall's tension is left to develop from a fluid at rest). NaN on the drying path."""
    if start == "fresh":
        return p.cell.turgor_fresh_pa
    if start == "previous":
        return math.nan
    if start == "descent":
        return 0.0
    return turgor if mode == "turgor" else max(estimate, 0.0)


def _settles_in_place(mode: str, start: str, nominal: float, stretch: float) -> bool:
    """A moisture-mode state laid out holding its target mass (the fresh state, or a dried one at its
    spherical estimate) whose estimate is not a compressed sphere: no water moves and the wall does
    not buckle, so what the steady-state test waits for is the settling of a sphere (§8, D15)."""
    laid_out_at_target = start == "estimate" or (start == "fresh" and nominal == 1.0)
    return mode == "moisture" and laid_out_at_target and not compressed(stretch)


def _start_rule(p: ModelParams, nominal: float, stretch: float) -> str:
    """Where a state starts (§3, §7, §11.7), given the stretch of its spherical estimate: the fresh
    state from the fresh layout, a dried one as ``drying.start`` says (``estimate``: its spherical
    equilibrium estimate; ``previous``: the state before it; ``path_below_rest``: ``previous`` where
    the estimate is a compressed sphere, else ``estimate``); a compressed state that would start
    from its estimate descends instead (``descent``, §12.1) unless ``drying.below_rest = quench``."""
    if nominal == 1.0:
        return "fresh"
    if p.drying.start == "path_below_rest":
        return "previous" if compressed(stretch) else "estimate"
    if p.drying.start == "estimate" and compressed(stretch) and p.drying.below_rest == "descent":
        return "descent"
    return p.drying.start
