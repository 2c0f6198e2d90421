"""The right-hand side of one cell: neighbour list, density rate and forces (docs/model.md §4–§7).

Each function reads and writes a :class:`~.state.CellState`; the physics itself is in the numba
kernels of :mod:`cellshrink.physics`, one module per law. A new force law is one kernel module,
one call in :func:`evaluate` and one test file.
"""

from __future__ import annotations

import math

import numpy as np

from .. import theory
from ..physics.ambient import ambient_pressure_forces
from ..physics.integrate import fluid_volume, total_acceleration, wall_normal_load
from ..physics.interactions import continuity_rates, pair_forces, pressure_terms
from ..physics.neighbours import build_neighbour_list, fluid_ends, max_displacement_sq
from ..physics.bending import bending_forces
from ..physics.wall import longest_bond, mesh_measures, wall_bond_forces
from ..params import CONTAINMENT_RATIO
from .state import CellState

# a rebuild is forced when the volume-based smoothing length drifts by more than this (§8)
H_DRIFT = 2e-3


def smoothing_length(s: CellState) -> float:
    """h = η (Σ m_i/ρ_i / N_f)^(1/3) of the current fluid (§4)."""
    return s.params.resolution.smoothing_eta * (fluid_volume(s.m, s.rho, s.n_fluid) / s.n_fluid) ** (1.0 / 3.0)


def rebuild(s: CellState) -> None:
    """Recompute h from the fluid volume, the contact law from the current spacing and wall area,
    and the neighbour list with a skin (§4, §6)."""
    s.h = smoothing_length(s)
    set_contact(s)
    s.x_ref = s.x.copy()
    build_list(s)


def set_contact(s: CellState) -> None:
    """r0, r_c, D_rep, D_att and the list skin from the current spacing h/η and wall area (eq. C3, D3).

    r0 = r0_factor·Δ, or, where that would break the containment rule of §6 (a dried wall no longer
    shrinking with the fluid), r0 = CONTAINMENT_RATIO × longest bond when ``contact.r0_follows_wall``.
    """
    p = s.params
    spacing = s.h / p.resolution.smoothing_eta
    _, area = mesh_measures(s.x, s.n_fluid, s.triangles, s.normals)
    c = p.contact
    s.r0 = c.r0_factor * spacing
    if c.r0_follows_wall:
        s.r0 = max(s.r0, CONTAINMENT_RATIO * longest_bond(s.x, s.n_fluid, s.bonds))
    s.rc = c.rc_factor * s.r0
    s.d_rep = theory.contact_repulsion_strength(s.targets.contact_design, area / s.n_wall, spacing, c.standoff,
                                                c.rc_factor, c.attraction_ratio, s.r0)
    s.d_att = c.attraction_ratio * s.d_rep
    s.skin = p.numerics.neighbour_skin * spacing


def build_list(s: CellState) -> None:
    """Neighbour list from the reference positions (so a restored run rebuilds the same list), with
    where each fluid particle's fluid entries end (the pair loops run over the two parts apart, D17)."""
    d_c = s.self_contact[0]
    s.nl_start, s.nl = build_neighbour_list(s.x_ref, s.is_wall, 2.0 * s.h + s.skin, s.rc + s.skin,
                                            d_c + s.skin if d_c > 0.0 else 0.0)[:2]
    s.nl_fluid_end = fluid_ends(s.nl_start, s.nl, s.n_fluid)
    s.fpair = np.zeros(s.nl.shape[0])
    s.qpair = np.zeros(s.nl.shape[0])
    s.rebuilds += 1


def needs_rebuild(s: CellState) -> bool:
    """True when a particle moved more than half the skin or h drifted by more than :data:`H_DRIFT`."""
    disp = math.sqrt(max_displacement_sq(s.x, s.x_ref))
    if 2.0 * disp > s.skin:
        return True
    return abs(smoothing_length(s) / s.h - 1.0) > H_DRIFT


def continuity(s: CellState) -> None:
    """dρ/dt at the current positions and velocities (eq. F2c or F2, + F7); fills the per-pair
    kernel factors and distances that :func:`evaluate` reuses."""
    continuity_rates(s.x, s.v, s.m, s.rho, s.n_fluid, s.nl_start, s.nl, s.nl_fluid_end, s.h, s.kernel, s.diffusion,
                     s.params.numerics.continuity == "corrected", s.drho, s.fpair, s.qpair)


def evaluate(s: CellState) -> None:
    """All forces at the current positions (F4, F5, F8, C1, SC1, W1, W3 explicit, B3, A1), then the
    turgor P̄ (§7): the net outward normal load on the wall per area, contact plus ambient."""
    p = s.params
    nf = s.n_fluid
    n = p.numerics
    tensile_eps = n.tensile_eps if n.negative_pressure == "artificial" else 0.0
    p_a = s.background
    pressure_terms(s.rho, nf, p.fluid.density_kg_m3, p.fluid.modulus_pa, p_a, n.negative_pressure == "clamp",
                   n.pressure_floor_pa, tensile_eps, s.p_over_rho2, s.inv_rho, s.tensile)
    pair_forces(s.x, s.v, s.m, nf, s.nl_start, s.nl, s.nl_fluid_end, s.fpair, s.qpair, s.h, s.kernel,
                p.fluid.viscosity_pa_s, s.p_over_rho2, s.inv_rho, s.tensile, s.h / p.resolution.smoothing_eta,
                (s.r0, s.rc, s.d_rep, s.d_att), s.self_contact, s.excl_start, s.excl_other, s.acc_sph, s.fcontact,
                s.kcontact, s.fself)
    gamma_explicit = s.wall_damping if p.wall.dashpot == "explicit" else 0.0
    wall_bond_forces(s.x, s.v, nf, s.bonds, s.l0, s.area0, s.inc_start, s.inc_bond, s.inc_other,
                     p.cell.wall_shear_modulus_pa * p.cell.wall_thickness_m, gamma_explicit, s.fbond, s.kt_wall)
    if s.bending:
        s.bending_energy = bending_forces(s.x, nf, s.hinges, s.theta0, s.k_hinge, s.hinge_start, s.hinge_index,
                                          s.hinge_slot, *s.hinge_work, s.fbond, s.kbend)
        s.kt_wall += s.kbend  # the wall-spring limit of Δt covers the bending stiffness (eq. B5)
    projected = ambient_pressure_forces(s.x, nf, s.triangles, p_a, s.fambient) if p_a > 0.0 else 0.0
    total_acceleration(s.m, nf, s.acc_sph, s.fcontact, s.fbond, s.fself, s.fambient, s.acc)
    s.volume, s.wall_area = mesh_measures(s.x, nf, s.triangles, s.normals)
    load, load_abs = wall_normal_load(s.fcontact, nf, s.normals)
    load -= p_a * projected
    s.turgor = load / s.wall_area
    s.turgor_abs = load_abs / s.wall_area
    s.pair_evaluations += int(s.nl_start[-1])
