"""Model parameters: the config sections together, their validation, and derived layout sizes.

The sections (``[cell]``, ``[fluid]`` …) are declared in :mod:`cellshrink.sections`, each key once
with its default, unit, doc and allowed values; a ValueError names a parameter as ``section.key``.
Per-food values come from :mod:`cellshrink.foods`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import cached_property

from . import theory
from .declare import check_value
from .foods import food_names, food_numerics, food_preset
from .sections import (CellSpec, ContactSpec, DryingSpec, FluidSpec, NumericsSpec, ResolutionSpec, SteadySpec,
                       WallSpec)


# r0 ≥ 1.7 × (longest wall bond)/√3, or fluid squeezes through a wall triangle (§6)
CONTAINMENT_RATIO = 1.7 / math.sqrt(3.0)

# a state's wall counts as near rest within ±1 % of its rest radius (its turgor is then within
# ~6 % × 2 G T0/R_r of zero); below that its spherical estimate is a compressed sphere (it buckles)
NEAR_REST = 0.01


@dataclass(frozen=True)
class ModelParams:
    """All parameters of one cell model. Build with :meth:`for_food`, check with :meth:`validate`."""

    cell: CellSpec = field(default_factory=CellSpec)
    fluid: FluidSpec = field(default_factory=FluidSpec)
    wall: WallSpec = field(default_factory=WallSpec)
    contact: ContactSpec = field(default_factory=ContactSpec)
    resolution: ResolutionSpec = field(default_factory=ResolutionSpec)
    numerics: NumericsSpec = field(default_factory=NumericsSpec)
    drying: DryingSpec = field(default_factory=DryingSpec)
    steady: SteadySpec = field(default_factory=SteadySpec)

    SECTIONS = ("cell", "fluid", "wall", "contact", "resolution", "numerics", "drying", "steady")

    @classmethod
    def for_food(cls, food: str, **sections: dict) -> "ModelParams":
        """Preset of ``food`` with per-section overrides, e.g. ``for_food('apple', resolution={...})``."""
        cell = dict(food_preset(food), food=food)
        cell.update(sections.pop("cell", {}))
        p = cls(cell=CellSpec(**cell))
        merged = food_numerics(food)  # the food's solver settings, under the caller's overrides
        for name, values in sections.items():
            merged[name] = {**merged.get(name, {}), **values}
        return p.replace(**merged) if merged else p

    def replace(self, **sections: dict) -> "ModelParams":
        """A copy with keys of the named sections replaced (unknown keys raise ValueError)."""
        changes = {}
        for name, values in sections.items():
            if name not in self.SECTIONS:
                raise ValueError(f"unknown section {name!r}; allowed: {', '.join(self.SECTIONS)}")
            spec = getattr(self, name)
            known = {f.name for f in dataclasses.fields(spec)}
            for key in values:
                if key not in known:
                    raise ValueError(f"{name}.{key}: unknown key; allowed: {', '.join(sorted(known))}")
            changes[name] = dataclasses.replace(spec, **values)
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, dict]:
        return {name: dataclasses.asdict(getattr(self, name)) for name in self.SECTIONS}

    def validate(self) -> "ModelParams":
        """Raise ValueError naming ``section.key`` for any invalid value; return self."""
        for name in self.SECTIONS:
            spec = getattr(self, name)
            for f in dataclasses.fields(spec):
                check_value(name, f.name, getattr(spec, f.name), f)
        if self.cell.food != "custom" and self.cell.food not in food_names():
            raise ValueError(f"cell.food: unknown food {self.cell.food!r}")
        d = self.derived
        if d.wall_bond_mean >= d.spacing:
            raise ValueError(
                f"resolution: wall spacing {d.wall_bond_mean:.3g} m reaches the fluid spacing "
                f"{d.spacing:.3g} m; raise resolution.wall_subdivisions or the fluid spacing"
            )
        if d.r0 < CONTAINMENT_RATIO * d.wall_bond_max:
            raise ValueError(
                f"contact.r0_factor: r0 = {d.r0:.3g} m is below 1.7 x longest wall bond / sqrt(3) = "
                f"{CONTAINMENT_RATIO * d.wall_bond_max:.3g} m, fluid would squeeze through the wall"
            )
        return self

    @cached_property
    def derived(self) -> "Derived":
        return Derived.from_params(self)


@dataclass(frozen=True)
class Derived:
    """Sizes that follow from the parameters at the fresh layout (D0)."""

    radius: float  # D0/2
    stretch_fresh: float  # λ_fresh
    rest_radius: float  # R_r = (D0/2)/λ_fresh
    n_wall: int
    wall_bond_mean: float  # at D0
    wall_bond_max: float
    spacing: float  # fluid spacing Δ at D0
    h: float
    r0: float
    wall_mass_total: float
    transfer_time_fresh: float  # τ at the fresh state, unaccelerated
    wall_damping: float  # γ on each bond (D11)
    bending_rigidity: float  # κ of the wall (0 with wall.bending off)
    buckling_pressure: float  # p_c = 4√(κY)/R_r², Y = 4 G T0 (§11.6; 0 with bending off)
    background_pressure: float  # p_a of the states below rest (eq. A1, D13)

    @classmethod
    def from_params(cls, p: ModelParams) -> "Derived":
        from .geometry import icosphere_bond_length_stats

        c = p.cell
        radius = 0.5 * c.diameter_m
        lam = theory.solve_stretch_at_radius(c.turgor_fresh_pa, c.wall_shear_modulus_pa, c.wall_thickness_m, radius)
        rest = radius / lam
        n = p.resolution.wall_subdivisions
        n_wall = 10 * 4**n + 2
        _, bmax, bmean = icosphere_bond_length_stats(n)
        fluid_level = min(n, p.resolution.fluid_subdivisions)
        spacing = (p.resolution.fluid_spacing_m
                   or p.resolution.fluid_spacing_factor * icosphere_bond_length_stats(fluid_level)[2] * radius)
        wall_mass = p.wall.mass_fraction * p.fluid.density_kg_m3 * theory.sphere_volume(radius)
        tau = theory.transfer_time(radius, lam, c.wall_shear_modulus_pa, c.wall_thickness_m, rest,
                                   p.wall.permeability_m_pa_s)
        kappa = (0.0 if not p.wall.bending else p.wall.bending_rigidity_j
                 or theory.shell_bending_rigidity(c.wall_shear_modulus_pa, c.wall_thickness_m))
        if kappa > 0.0 and p.wall.bending_floor > 0.0:  # ℓ = R_r γ^(-1/4) at least bending_floor rest bonds
            young = 4.0 * c.wall_shear_modulus_pa * c.wall_thickness_m
            kappa = max(kappa, young * (p.wall.bending_floor * bmean * rest) ** 4 / rest**2)
        p_c = theory.classical_buckling_pressure(kappa, 4.0 * c.wall_shear_modulus_pa * c.wall_thickness_m, rest)
        return cls(
            radius=radius, stretch_fresh=lam, rest_radius=rest, n_wall=n_wall,
            wall_bond_mean=bmean * radius, wall_bond_max=bmax * radius,
            spacing=spacing, h=p.resolution.smoothing_eta * spacing, r0=p.contact.r0_factor * spacing,
            wall_mass_total=wall_mass,
            transfer_time_fresh=tau,
            wall_damping=p.wall.damping_n_s_m or theory.bond_damping(
                p.wall.damping_ratio, c.wall_shear_modulus_pa, c.wall_thickness_m, wall_mass / n_wall),
            bending_rigidity=kappa,
            buckling_pressure=p_c,
            background_pressure=p.numerics.background_pressure_pa or p.numerics.background_pressure_ratio * p_c,
        )

