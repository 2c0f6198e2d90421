"""A state's options resolved once into the numbers and flags its steps use (docs/model.md §4–§8).

The configuration names its choices by strings (``numerics.kernel = "wendland_c2"``,
``wall.dashpot = "implicit"``, ``numerics.negative_pressure = "clamp"`` …); :func:`resolve_numerics`
turns them into a frozen :class:`Numerics` when the state is made, so that no step compares a
string and every kernel receives plain numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..params import ModelParams
from ..physics.fluid import PressureLaw
from ..physics.kernel import KERNEL_IDS
from ..theory import sound_speed
from .targets import ResolvedState


@dataclass(frozen=True, slots=True)
class Numerics:
    """The resolved options of one state (fixed for the run)."""

    kernel: int  # kernel id of ``numerics.kernel`` (physics.kernel.KERNEL_IDS)
    corrected: bool  # ``numerics.continuity == "corrected"`` (eq. F2c)
    diffusion: float  # δ-SPH coefficient δ h c (eq. F7) with h of the layout; 0 = off
    pressure: PressureLaw  # the equation of state of the momentum equation: ambient, clamp, ε (F3, A1, F8)
    viscosity: float  # μ of the fluid (eq. F5)
    smoothing_eta: float  # η = h/Δ
    sound_speed: float  # c of the fluid (eq. F3), for the acoustic Δt limit
    wall_tension: float  # G·T0 of the wall's bond law (eq. W1)
    wall_damping: float  # γ per bond at this resolution (D11)
    gamma_explicit: float  # γ of the explicit dashpot in the bond forces (eq. W3); 0 unless explicit
    implicit_dashpot: bool  # the dashpot is applied implicitly in the kicks (D11), with γ > 0
    bending: bool  # the wall has a bending rigidity (eqs. B1–B6)
    turgor_mode: bool  # the transfer law is the turgor law T1 (else the moisture law T2)

    @property
    def background(self) -> float:
        """The ambient pressure p_a of the state (eq. A1); 0 = gauge."""
        return self.pressure.background


def resolve_numerics(params: ModelParams, targets: ResolvedState, h: float) -> Numerics:
    """The :class:`Numerics` of a state; ``h`` is the smoothing length of its layout."""
    n, f, c = params.numerics, params.fluid, params.cell
    diffusion = 0.0
    if n.density_correction == "delta":
        diffusion = n.delta_coefficient * h * sound_speed(f.modulus_pa, f.density_kg_m3)
    gamma = params.derived.wall_damping
    pressure = PressureLaw(
        rho0=f.density_kg_m3, modulus=f.modulus_pa, background=targets.ambient,
        clamp=n.negative_pressure == "clamp", floor=n.pressure_floor_pa,
        tensile_eps=n.tensile_eps if n.negative_pressure == "artificial" else 0.0)
    return Numerics(
        kernel=KERNEL_IDS[n.kernel], corrected=n.continuity == "corrected", diffusion=diffusion, pressure=pressure,
        viscosity=f.viscosity_pa_s, smoothing_eta=params.resolution.smoothing_eta,
        sound_speed=sound_speed(f.modulus_pa, f.density_kg_m3),
        wall_tension=c.wall_shear_modulus_pa * c.wall_thickness_m, wall_damping=gamma,
        gamma_explicit=gamma if params.wall.dashpot == "explicit" else 0.0,
        implicit_dashpot=params.wall.dashpot == "implicit" and gamma > 0.0,
        bending=params.derived.bending_rigidity > 0.0, turgor_mode=targets.mode == "turgor")
