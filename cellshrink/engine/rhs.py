"""The right-hand side of one cell: neighbour list, density rate and forces (docs/model.md §4–§7).

Each function reads and writes a :class:`~.state.CellState`; the physics itself is in the numba
kernels of :mod:`cellshrink.physics`, one module per law, each taking its inputs as a few named
tuples (the list, the law's numbers, its outputs). A new force law is

* one kernel module ``cellshrink/physics/<law>.py`` (pure numba): from the positions (velocities …)
  and its numbers (a named tuple declared there) it writes its force into an (N, 3) array, or a
  wall-local (N_w, 3) one, and, if it limits Δt, adds its stiffness to ``kcontact`` or ``kt_wall``;
* one state field in :class:`~.state.CellState` (``__slots__`` and the constructor): that array,
  listed in ``forces`` or ``wall_forces``, which :func:`~cellshrink.physics.integrate.total_acceleration`
  sums into the accelerations (the law's numbers, if the parameters give them once, a second field
  set beside it; its parameters themselves are declared in :mod:`cellshrink.sections`);
* one call in :func:`evaluate`, before ``total_acceleration``;
* one test file ``tests/physics/test_<law>.py``.

The checkpoint needs nothing: it holds the accelerations, and the next :func:`evaluate` recomputes
every force.
"""

from __future__ import annotations

import math

from .. import theory
from ..physics.ambient import ambient_pressure_forces
from ..physics.integrate import fluid_volume, total_acceleration, wall_normal_load
from ..physics.interactions import continuity_rates, pair_forces, pressure_terms
from ..physics.coupling import ContactLaw
from ..physics.fluid import FluidLaw
from ..physics.neighbours import build_neighbour_list, max_displacement_sq, neighbour_list
from ..physics.bending import bending_forces
from ..physics.wall import longest_bond, mesh_measures, wall_bond_forces
from ..params import CONTAINMENT_RATIO
from .state import CellState

# a rebuild is forced when the volume-based smoothing length drifts by more than this (§8)
H_DRIFT = 2e-3


def smoothing_length(s: CellState) -> float:
    """h = η (Σ m_i/ρ_i / N_f)^(1/3) of the current fluid (§4)."""
    return s.numerics.smoothing_eta * (fluid_volume(s.m, s.rho, s.n_fluid) / s.n_fluid) ** (1.0 / 3.0)


def rebuild(s: CellState) -> None:
    """Recompute h from the fluid volume, the contact law from the current spacing and wall area,
    and the neighbour list with a skin (§4, §6)."""
    s.h = smoothing_length(s)
    set_contact(s)
    s.neighbours.x_ref[...] = s.x
    build_list(s)


def set_contact(s: CellState) -> None:
    """r0, r_c, D_rep, D_att and the list skin from the current spacing h/η and wall area (eq. C3, D3);
    D_rep designed for the state's released design pressure once a descended wall is released (§12.1).

    r0 = r0_factor·Δ, or, where that would break the containment rule of §6 (a dried wall no longer
    shrinking with the fluid), r0 = CONTAINMENT_RATIO × longest bond when ``contact.r0_follows_wall``.
    """
    p = s.params
    spacing = s.h / s.numerics.smoothing_eta
    _, area = mesh_measures(s.x, s.n_fluid, s.mesh.triangles, s.normals)
    c = p.contact
    r0 = c.r0_factor * spacing
    if c.r0_follows_wall:
        r0 = max(r0, CONTAINMENT_RATIO * longest_bond(s.x, s.n_fluid, s.mesh.bonds))
    design = contact_design_now(s)
    d_rep = theory.contact_repulsion_strength(design, area / s.n_wall, spacing, c.standoff,
                                              c.rc_factor, c.attraction_ratio, r0)
    s.contact = ContactLaw(r0, c.rc_factor * r0, d_rep, c.attraction_ratio * d_rep)
    s.neighbours.skin = p.numerics.neighbour_skin * spacing


def softening_from(s: CellState) -> float:
    """When the held wall's contact design starts to fall to the released one: the last
    ``drying.descent_soften`` T_b of the hold (the hold itself lasts ``drying.descent_settle`` T_b from t = 0)."""
    dr = s.params.drying
    share = min(dr.descent_soften / dr.descent_settle, 1.0) if dr.descent_settle > 0.0 else 0.0
    return (1.0 - share) * s.wall_held_until


def contact_design_now(s: CellState) -> float:
    """The pressure the contact is designed for at time s.t: the held design while a descended wall is
    held, lowered geometrically to the released design from :func:`softening_from` to the release,
    then the released design (§12.1; the released design is the only one of a state not descended)."""
    held, released = s.targets.contact_design, s.targets.released_contact_design
    if s.t >= s.wall_held_until:
        return released
    start = softening_from(s)
    if s.t <= start:
        return held
    return held * (released / held) ** ((s.t - start) / (s.wall_held_until - start))


def build_list(s: CellState) -> None:
    """Neighbour list from the reference positions (so a restored run rebuilds the same list), with
    where each fluid particle's fluid entries end (the pair loops run over the two parts apart, D17)."""
    d_c = s.self_contact.d_c
    nb = s.neighbours
    skin = nb.skin
    start, nbr = build_neighbour_list(nb.x_ref, s.is_wall, 2.0 * s.h + skin, s.contact.rc + skin,
                                      d_c + skin if d_c > 0.0 else 0.0)[:2]
    nb.list = neighbour_list(start, nbr, s.n_fluid)
    s.rebuilds += 1


def needs_rebuild(s: CellState) -> bool:
    """True when a particle moved more than half the skin or h drifted by more than :data:`H_DRIFT`."""
    disp = math.sqrt(max_displacement_sq(s.x, s.neighbours.x_ref))
    if 2.0 * disp > s.neighbours.skin:
        return True
    return abs(smoothing_length(s) / s.h - 1.0) > H_DRIFT


def fluid_law(s: CellState) -> FluidLaw:
    """The fluid law of the pair kernels at the current smoothing length."""
    n = s.numerics
    return FluidLaw(s.h, n.kernel, n.viscosity, s.h / n.smoothing_eta, n.diffusion, n.corrected)


def continuity(s: CellState) -> None:
    """dρ/dt at the current positions and velocities (eq. F2c or F2, + F7); fills the per-pair
    kernel factors and distances that :func:`evaluate` reuses."""
    continuity_rates(s.x, s.v, s.m, s.rho, s.n_fluid, s.neighbours.list, fluid_law(s), s.drho)


def evaluate(s: CellState) -> None:
    """All forces at the current positions (F4, F5, F8, C1, SC1, W1, W3 explicit, B3, A1), then the
    turgor P̄ (§7): the net outward normal load on the wall per area, contact plus ambient."""
    n = s.numerics
    nf = s.n_fluid
    mesh = s.mesh
    p_a = n.background
    pressure_terms(s.rho, nf, n.pressure, s.fluid_terms)
    pair_forces(s.x, s.v, s.m, nf, s.neighbours.list, fluid_law(s), s.fluid_terms, s.contact, s.self_contact,
                s.pair_out)
    wall_bond_forces(s.x, s.v, nf, s.wall_bonds, n.wall_tension, n.gamma_explicit, s.fbond, s.kt_wall)
    if n.bending:
        s.bending_energy = bending_forces(s.x, nf, s.hinges, s.hinge_work, s.fbond, s.kbend)
        s.kt_wall += s.kbend  # the wall-spring limit of Δt covers the bending stiffness (eq. B5)
    projected = ambient_pressure_forces(s.x, nf, mesh.triangles, p_a, s.fambient) if p_a > 0.0 else 0.0
    total_acceleration(s.m, nf, s.acc_sph, s.forces, s.wall_forces, s.acc)
    s.volume, s.wall_area = mesh_measures(s.x, nf, mesh.triangles, s.normals)
    load, load_abs = wall_normal_load(s.fcontact, nf, s.normals)
    load -= p_a * projected
    s.turgor = load / s.wall_area
    s.turgor_abs = load_abs / s.wall_area
    s.pair_evaluations += int(s.neighbours.list.start[-1])
