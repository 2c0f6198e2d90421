"""The slow route to a state below the wall's rest size (§12.1; docs/model.md §13): the wall descends
from its rest shape under volume control to the volume of the state's water, then the fluid is laid
out inside it (:func:`~.layout.lay_out_in_wall`) and the state runs on as any other.

Why the wall alone: water leaves a drying cell over minutes while its wall relaxes in microseconds,
so the contents are at rest at every instant of the descent. A fluid at rest has one uniform
pressure, an incompressible one a fixed volume: the wall of a slowly dried cell is a shell under
the uniform pressure that holds its volume at the water left (:mod:`.bare_wall`). The descent is
quasi-static when halving ``drying.descent_rate`` (V_r per breathing period T_b = 2π/ω_b,
ω_b² = 12 G T0/(ρ_s R_r²)) changes no shape measure beyond the seed spread; that is still to be
measured (docs/verification.md, "Mirror buckling").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import theory
from ..params import ModelParams
from ..physics.ambient import volume_gradient
from ..physics.integrate import drift
from .bare_wall import BareState, BareWall, half_kick, wall_forces, wall_time_step
from .layout import Layout, WallMesh, lay_out_in_wall, rest_vertices, unit_icosphere_volume, wall_mesh

CONTROL_STIFFNESS = 10.0  # K_c over the wall's own V dP/dV at rest, 4 G T0/R_r
CFL = 0.3  # of the bare wall's Δt = cfl √(m_w/k_max)
SNAP_DROP = 0.75  # the snap: the pressure has fallen below this share of its largest value
RELEASE_STAGES = 20  # geometric steps in which a raised κ is lowered to the wall's own


@dataclass(frozen=True)
class Descent:
    """What the descent did: its end (wall positions, volume over V_r, pressure) and its cost."""

    positions: np.ndarray
    volume_ratio: float
    pressure: float  # the volume control's pressure on the outside at the end (Pa; > 0: the contents in suction)
    steps: int
    sim_time: float
    period: float  # T_b


def bare_wall(params: ModelParams, mesh: WallMesh, rest: np.ndarray, rest_radius: float) -> tuple[BareWall, BareState]:
    """The state's wall (its mesh, rest geometry, material) as a bare wall starting at ``rest``."""
    d, c = params.derived, params.cell
    n = rest.shape[0]
    x = np.ascontiguousarray(rest, dtype=np.float64)
    v_rest = volume_gradient(x, 0, mesh.triangles, np.empty_like(x))
    w = BareWall(mesh.triangles, mesh.bonds, (mesh.inc_start, mesh.inc_bond, mesh.inc_other), mesh.l0, mesh.area0,
                 mesh.hinges, (mesh.theta0, mesh.k_hinge, mesh.hinge_start, mesh.hinge_index, mesh.hinge_slot),
                 (mesh.excl_start, mesh.excl_other), mesh.self_contact, d.wall_mass_total / n,
                 c.wall_shear_modulus_pa * c.wall_thickness_m, d.wall_damping, d.bending_rigidity, rest_radius,
                 v_rest, float(mesh.area0.sum()))
    return w, BareState(x.copy(), w.mass, mesh.hinges.shape[0])


def breathing_frequency(g_t: float, area: float, mass: float, rest_radius: float) -> float:
    """ω_b of a wall of membrane modulus ``g_t`` = G T0, area ``area``, mass ``mass`` and rest radius
    R_r: ω_b² = 12 G T0/(σ R_r²), σ = mass/area (§12.1); its breathing period T_b = 2π/ω_b."""
    return math.sqrt(12.0 * g_t * area / (mass * rest_radius**2))


def settle_time(params: ModelParams, mesh: WallMesh, rest_radius: float) -> float:
    """How long a descended state's wall is held in place while the fluid laid out inside it settles:
    ``drying.descent_settle`` T_b (:class:`~.state.CellState` ``wall_held_until``)."""
    c = params.cell
    omega = breathing_frequency(c.wall_shear_modulus_pa * c.wall_thickness_m, float(mesh.area0.sum()),
                                params.derived.wall_mass_total, rest_radius)
    return params.drying.descent_settle * 2.0 * math.pi / omega


class VolumeControl:
    """The bare wall ``w``, ``s`` stepped under volume control (:mod:`.bare_wall`): the target volume V*
    lowered at ``rate`` V_r per breathing period T_b, or held; mass-proportional damping 2ζω_b.

    Onset: from the first step at which the pressure exceeds ``onset_pressure`` (Pa) until the snap
    (the pressure falls below ``SNAP_DROP`` of its largest value), V* falls at ``onset_rate``
    instead, so that the first dimple forms, and takes the volume, before a second can start."""

    def __init__(self, w: BareWall, s: BareState, rate: float, damping_ratio: float,
                 control_stiffness: float = CONTROL_STIFFNESS, cfl: float = CFL,
                 onset_rate: float | None = None, onset_pressure: float = math.inf):
        self.w, self.s, self.rate, self.cfl = w, s, rate, cfl
        self.onset_rate, self.onset_pressure = (onset_rate if onset_rate is not None else rate), onset_pressure
        self.p_max, self.snapped = -math.inf, False
        omega = breathing_frequency(w.g_t, w.area_rest, w.mass * s.x.shape[0], w.rest_radius)
        self.period, self.damping = 2.0 * math.pi / omega, 2.0 * damping_ratio * omega
        self.k_control = control_stiffness * 4.0 * w.g_t / w.rest_radius
        self.v_target, self.t, self.steps = w.v_rest, 0.0, 0
        self.volume, self.pressure = wall_forces(w, s, self.v_target, self.k_control)
        self.dt = wall_time_step(w, s, cfl)

    def _step(self, lower_to: float | None) -> None:
        w, s, dt = self.w, self.s, self.dt
        half_kick(w, s, dt, self.damping)
        drift(s.x, s.v, dt, 0)
        if lower_to is not None:
            rate = self.onset_rate if self.p_max > self.onset_pressure and not self.snapped else self.rate
            self.v_target = max(self.v_target - rate * w.v_rest * dt / self.period, lower_to)
        self.volume, self.pressure = wall_forces(w, s, self.v_target, self.k_control)
        half_kick(w, s, dt, self.damping)
        self.t, self.steps = self.t + dt, self.steps + 1
        self.dt = wall_time_step(w, s, self.cfl)
        if not math.isfinite(self.pressure):
            raise FloatingPointError(f"the wall under volume control diverged at step {self.steps}")
        self.p_max = max(self.p_max, self.pressure)
        if self.p_max > self.onset_pressure and self.pressure < SNAP_DROP * self.p_max:
            self.snapped = True

    def set_wall(self, w: BareWall) -> None:
        """Go on with the wall ``w`` (the same mesh, other material) from the present state."""
        self.w = w
        self.volume, self.pressure = wall_forces(w, self.s, self.v_target, self.k_control)
        self.dt = wall_time_step(w, self.s, self.cfl)

    def release_bending(self, own: BareWall, factor: float, periods: float, stages: int = RELEASE_STAGES) -> None:
        """Lower the bending rigidity from ``factor`` × that of ``own`` to its own in ``stages`` geometric
        steps over ``periods`` T_b, V* held; ends on ``own``."""
        for k in range(1, stages + 1):
            self.set_wall(own.with_bending(factor ** (1.0 - k / stages)) if k < stages else own)
            self.hold(periods / stages)

    def lower_to(self, volume: float) -> None:
        """Lower V* to ``volume`` (m³) at the rate."""
        while self.v_target > volume:
            self._step(volume)

    def hold(self, periods: float, record_after: float = 0.5) -> list[float]:
        """Hold V* for ``periods`` T_b; the pressures of the steps after ``record_after`` of it."""
        end, start, out = self.t + periods * self.period, self.t + record_after * periods * self.period, []
        while self.t < end:
            self._step(None)
            if self.t > start:
                out.append(self.pressure)
        return out


def buckling_pressure(params: ModelParams, rest_radius: float, kappa: float | None = None) -> float:
    """The classical buckling pressure 4√(κY)/R_r² of the wall (Y = 4 G T0, §11.6), of its own κ or of
    ``kappa``; inf without bending."""
    c = params.cell
    kappa = params.derived.bending_rigidity if kappa is None else kappa
    if kappa <= 0.0:
        return math.inf
    return theory.classical_buckling_pressure(kappa, 4.0 * c.wall_shear_modulus_pa * c.wall_thickness_m, rest_radius)


def descent_bending_factor(params: ModelParams, rest_radius: float) -> float:
    """How much the descent raises κ: γ/γ_d where the wall's γ = Y R_r²/κ exceeds
    ``drying.descent_gamma`` = γ_d, else 1 (also without bending or with γ_d = 0)."""
    c, kappa, gamma_d = params.cell, params.derived.bending_rigidity, params.drying.descent_gamma
    if kappa <= 0.0 or gamma_d <= 0.0:
        return 1.0
    gamma = 4.0 * c.wall_shear_modulus_pa * c.wall_thickness_m * rest_radius**2 / kappa
    return max(1.0, gamma / gamma_d)


def descend(params: ModelParams, mesh: WallMesh, rest: np.ndarray, rest_radius: float,
            target_volume: float) -> Descent:
    """Lower the wall's volume from its rest shape ``rest`` to ``target_volume`` at
    ``drying.descent_rate`` V_r per T_b (``drying.descent_onset_rate`` from ``drying.descent_onset_from``
    × p_c to the snap), with κ raised by :func:`descent_bending_factor` (γ at most
    ``drying.descent_gamma``), lower a raised κ to the wall's own over ``drying.descent_release`` T_b,
    then hold the wall for ``drying.descent_hold`` T_b; damping ζ = ``drying.descent_damping`` of ω_b on
    top of the bond dashpot."""
    dr = params.drying
    own, s = bare_wall(params, mesh, rest, rest_radius)
    factor = descent_bending_factor(params, rest_radius)
    onset = dr.descent_onset_from * buckling_pressure(params, rest_radius, factor * own.kappa)
    vc = VolumeControl(own.with_bending(factor) if factor > 1.0 else own, s, dr.descent_rate, dr.descent_damping,
                       onset_rate=dr.descent_onset_rate, onset_pressure=onset)
    vc.lower_to(target_volume)
    if factor > 1.0:
        vc.release_bending(own, factor, dr.descent_release)
    vc.hold(dr.descent_hold)
    return Descent(vc.s.x.copy(), vc.volume / vc.w.v_rest, vc.pressure, vc.steps, vc.t, vc.period)


def lay_out_descended(params: ModelParams, targets) -> Layout:
    """The layout of a state reached by the slow route: its wall descended from the rest shape
    (:func:`~.layout.rest_vertices` with the bump, at the state's rest radius) to the volume the
    fluid will hold it at -- its water's own volume (target mass / ρ0) plus ``drying.descent_layer``
    × Δ over the wall's rest area, the layer next to the wall the fluid leaves empty (with
    ``descent_layer`` 0: the volume of its spherical estimate,
    :func:`~.targets.moisture_estimate_radius`) -- and the fluid inside it at the estimate's spacing,
    adjusted to hold the target mass."""
    mesh, unit = wall_mesh(params, targets.contraction, bumped=True)
    rest = rest_vertices(params, unit, targets.rest_radius, bumped=True)
    if params.drying.descent_layer > 0.0:
        layer = params.drying.descent_layer * targets.spacing * float(mesh.area0.sum())
        target_volume = targets.mass / params.fluid.density_kg_m3 + layer
    else:
        target_volume = unit_icosphere_volume(params.resolution.wall_subdivisions) * targets.estimate_radius**3
    went = descend(params, mesh, rest, targets.rest_radius, target_volume)
    return lay_out_in_wall(params, mesh, went.positions, targets.mass, targets.spacing, targets.layout_pressure)
