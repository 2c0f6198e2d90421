"""Measurements of a (steady) state (docs/model.md §9): wall shape, turgor, fluid pressure and mass."""

from __future__ import annotations

import math

import numpy as np

from .. import theory
from ..metrics import measure_shape, measure_to_dict
from ..metrics.dimples import measure_dimples
from ..physics.integrate import nearest_fluid_distance, nearest_wall_distance
from ..physics.transfer import fluid_mass
from ..physics.wall import bond_stretch_stats
from .layout import unit_icosphere_volume
from .state import CellState

# fluid particles at least this many smoothing lengths from the wall count as interior (§7)
INTERIOR_DEPTH_H = 2.5


def interior_indices(s: CellState) -> np.ndarray:
    """Indices of the fluid particles farther than 2.5 h from the nearest wall particle."""
    nf = s.n_fluid
    dist = np.empty(nf)
    nearest_wall_distance(s.x, nf, dist)
    return np.flatnonzero(dist >= INTERIOR_DEPTH_H * s.h)


def interior_pressures(s: CellState) -> np.ndarray:
    """SPH pressures of the interior fluid particles (the interior pressure of §7)."""
    return s.pressures()[interior_indices(s)]


def self_contact_pairs(s: CellState) -> int:
    """Wall particles that feel a self-contact force (a fold pressed on another part of the wall)."""
    return int(np.count_nonzero(np.abs(s.fself).sum(axis=1)))


def wall_off_fluid(s: CellState) -> float:
    """Share of the wall particles that feel no contact force: no fluid particle within r_c. A
    buckled wall has a few per cent (the outer sheet of a fold pressed onto itself); far more means
    the fluid has come off the wall (§11.3)."""
    return float(np.mean(~np.any(s.fcontact[s.n_fluid:] != 0.0, axis=1)))


# a fluid particle closer than this many spacings Δ to another counts as paired (§11.3)
PAIRED_BELOW = 0.5


def fluid_pairing(s: CellState) -> tuple[float, float]:
    """(smallest fluid pair distance / Δ, share of the fluid particles whose nearest fluid
    neighbour is closer than 0.5 Δ): the pairing figure of §11.3, measured in every state. Δ = h/η."""
    nf = s.n_fluid
    dist = np.empty(nf)
    nl = s.neighbours.list
    nearest_fluid_distance(s.x, nf, nl.start, nl.nbr, dist)
    dist /= s.h / s.numerics.smoothing_eta
    return float(dist.min()), float(np.mean(dist < PAIRED_BELOW))


def buckled_wall(s: CellState, volume: float) -> dict[str, float | int]:
    """The buckled-wall measures of §12.4 (:mod:`cellshrink.metrics.dimples`) and the dimple's cap
    height against the isometric law at this state's ΔV/V_r = 1 − V/V_r, V_r the volume of the wall
    mesh at its rest size (NaN above rest or without a dimple)."""
    b = measure_dimples(s.x[s.n_fluid:], s.mesh.triangles)
    rest = s.params.derived.rest_radius * s.targets.contraction
    v_rest = unit_icosphere_volume(s.params.resolution.wall_subdivisions) * rest**3
    law = theory.mirror_buckling_depth(1.0 - volume / v_rest)
    return dict(inversion_depth_m=b.inversion_depth, inverted_share=b.inverted_share, dimples=b.dimples,
                rim_folds=b.rim_folds, rim_radius_m=b.rim_radius, outer_radius_m=b.radius,
                volume_loss=1.0 - volume / v_rest,
                dimple_depth_over_law=b.cap_height / (law * rest) if b.dimples and law > 0.0 else math.nan)


def measure(s: CellState) -> dict[str, float]:
    """Shape metrics of the wall mesh plus fluid and pressure measures of the current state."""
    p = s.params
    nf = s.n_fluid
    shape = measure_shape(s.x[nf:], s.mesh.triangles)
    out = measure_to_dict(shape)
    out.update(buckled_wall(s, shape.volume))
    pressure = s.pressures()
    pin = interior_pressures(s)
    mean_in = float(pin.mean()) if pin.size else math.nan
    pairing = fluid_pairing(s)
    lam_mean = bond_stretch_stats(s.x, nf, s.mesh.bonds, s.mesh.l0)[1]
    rest = p.derived.rest_radius * s.targets.contraction
    radius_eq = 0.5 * shape.diameter_eq
    c = p.cell
    elastic_load = -float(np.einsum("ij,ij->", s.fbond + s.fself, s.normals)) / s.wall_area
    out.update(
        fluid_mass_kg=fluid_mass(s.m, nf),
        wall_elastic_load_pa=elastic_load,
        turgor_pa=s.turgor,
        turgor_target_pa=s.targets.turgor,
        turgor_estimate_pa=s.targets.pressure_estimate,
        wall_load_abs_pa=s.turgor_abs,
        pressure_interior_pa=mean_in,
        pressure_interior_spread=float((pin.max() - pin.min()) / abs(mean_in)) if pin.size else math.nan,
        pressure_interior_std=float(pin.std() / abs(mean_in)) if pin.size else math.nan,
        n_interior=int(pin.size),
        pressure_mean_all_pa=float(pressure.mean()),
        stretch_volume=radius_eq / rest,
        stretch_bond_mean=lam_mean,
        wall_law_pa=theory.wall_pressure(radius_eq / rest, c.wall_shear_modulus_pa, c.wall_thickness_m, rest),
        # the wall law at the mean bond stretch: on the discrete wall a uniform scaling λ stretches
        # every bond by λ, while the enclosed volume of the inscribed mesh (and of a rough wall) lags
        wall_law_bonds_pa=theory.wall_pressure(lam_mean, c.wall_shear_modulus_pa, c.wall_thickness_m, rest),
        wall_area_m2=s.wall_area,
        v_rms_m_s=s.v_rms,
        v_max_m_s=s.v_max,
        mass_delivered_kg=s.mass_delivered,
        mass_initial_kg=s.mass_initial,
        bending_energy_j=s.bending_energy,
        self_contact_pairs=self_contact_pairs(s),
        wall_off_fluid=wall_off_fluid(s),
        fluid_pair_min=pairing[0],
        fluid_paired=pairing[1],
        r0_m=s.contact.r0,
        r0_follows_wall=bool(s.contact.r0 > s.params.contact.r0_factor * s.h / s.numerics.smoothing_eta),
    )
    return out
