"""Laying a state out (docs/model.md §3): the wall mesh with its rest geometry, and the fluid lattice.

The particle arrays are global: fluid particles first, then the wall particles; wall particle w is
global particle ``n_fluid + w``. Both are numbered along a Morton curve (D16), so that particles close
in space are close in memory and a contiguous range of wall particles is a compact patch of the wall.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .. import theory
from ..geometry import (bond_incidence, bond_rest_areas, fluid_shell_count, fluid_shell_lattice, hinge_incidence,
                        bump_factors, icosahedron_face_centre, icosphere, icosphere_along_curve,
                        icosphere_bond_length_stats, mesh_edges, mesh_hinges, spatial_order)
from ..metrics.dimples import outer_sphere
from ..params import NEAR_REST, ModelParams
from ..physics.bending import hinge_rest_state
from ..physics.containment import points_inside_mesh, surface_offsets
from ..physics.integrate import nearest_wall_distance
from ..physics.neighbours import build_neighbour_list
from ..physics.self_contact import self_contact_strength, wall_exclusion_csr


@dataclass
class WallMesh:
    """Fixed topology and rest geometry of the wall (wall-local indices)."""

    triangles: np.ndarray  # (F, 3) int64, outward
    bonds: np.ndarray  # (E, 2) int64, the triangle edges
    inc_start: np.ndarray  # CSR of bonds per wall particle
    inc_bond: np.ndarray
    inc_other: np.ndarray
    l0: np.ndarray  # (E,) rest lengths
    area0: np.ndarray  # (E,) rest areas A_b
    hinges: np.ndarray  # (H, 4) [e0, e1, a, b] per interior edge (bending, eq. B1)
    theta0: np.ndarray  # (H,) rest dihedral angles
    k_hinge: np.ndarray  # (H,) hinge stiffnesses (eq. B2); zeros with bending off
    hinge_start: np.ndarray  # CSR of (hinge, slot) per wall particle
    hinge_index: np.ndarray
    hinge_slot: np.ndarray
    excl_start: np.ndarray  # CSR of the wall particles without self-contact (bonded, D12; §11.5)
    excl_other: np.ndarray
    self_contact: tuple[float, float]  # (d_c, k) of eq. SC1; (0, 0) when off
    icosphere_index: np.ndarray  # (V,) the icosphere's own number of each wall particle (D16)


@dataclass
class Layout:
    """Particles of a freshly laid-out state."""

    mesh: WallMesh
    x: np.ndarray  # (N, 3), fluid first
    m: np.ndarray  # (N,)
    rho: np.ndarray  # (N,), 0 for wall particles
    n_fluid: int
    n_wall: int
    spacing: float  # fluid spacing Δ of this layout


def rest_vertices(params: ModelParams, unit: np.ndarray, rest_radius: float, bumped: bool) -> np.ndarray:
    """The stress-free wall: the icosphere ``unit`` at ``rest_radius``; ``bumped``: with the physical
    imperfection of a wall that descends below its rest size (§12.1), a smooth inward bump
    ``wall.bump_depth`` × T0 deep and ``wall.bump_width`` × mean rest bond wide (1/e), centred on a
    face centre of the icosahedron (the point farthest from the five-fold vertices)."""
    w = params.wall
    if not bumped or w.bump_depth <= 0.0:
        return unit * rest_radius
    mean_bond = icosphere_bond_length_stats(params.resolution.wall_subdivisions)[2]  # of the unit sphere
    f = bump_factors(unit, icosahedron_face_centre(), w.bump_depth * params.cell.wall_thickness_m / rest_radius,
                     w.bump_width * mean_bond)
    return unit * (rest_radius * f)[:, None]


def wall_mesh(params: ModelParams, contraction: float, bumped: bool = False) -> tuple[WallMesh, np.ndarray]:
    """The wall mesh and its unit-sphere vertices. Rest geometry: the laid-out sphere shrunk by
    λ_fresh, then by the contraction s(X) (§3, §5); ``bumped``: with the imperfection of
    :func:`rest_vertices`."""
    unit, tris, icosphere_index = icosphere_along_curve(params.resolution.wall_subdivisions)
    edges = mesh_edges(tris)
    verts_rest = rest_vertices(params, unit, params.derived.rest_radius * contraction, bumped)
    l0 = np.linalg.norm(verts_rest[edges[:, 1]] - verts_rest[edges[:, 0]], axis=1)
    area0 = bond_rest_areas(verts_rest, tris, edges)
    inc_start, inc_bond, inc_other = bond_incidence(unit.shape[0], edges)
    hinges = mesh_hinges(tris)
    theta0, k_hinge = hinge_rest_state(verts_rest, hinges, params.derived.bending_rigidity)
    mesh = WallMesh(tris.astype(np.int64), edges.astype(np.int64), inc_start, inc_bond, inc_other, l0, area0,
                    hinges, theta0, k_hinge, *hinge_incidence(unit.shape[0], hinges),
                    *wall_exclusion_csr(unit.shape[0], edges, params.wall.self_contact_exclusion),
                    self_contact_law(params, l0, area0, unit.shape[0]), icosphere_index)
    return mesh, unit


@lru_cache(maxsize=8)
def unit_icosphere_volume(level: int) -> float:
    """Volume enclosed by the unit icosphere of ``level`` (the inscribed mesh: below 4π/3)."""
    v, t = icosphere(level)
    return float(np.einsum("ij,ij->i", v[t[:, 0]], np.cross(v[t[:, 1]], v[t[:, 2]])).sum()) / 6.0


def self_contact_law(params: ModelParams, l0: np.ndarray, area0: np.ndarray, n_wall: int) -> tuple[float, float]:
    """(d_c, k) of the wall self-contact (eqs. SC1, SC2): d_c = self_contact_range × mean rest bond,
    k such that sheets pressed by P_T0 stay self_contact_gap·d_c apart; (0, 0) when off."""
    w = params.wall
    if not w.self_contact:
        return 0.0, 0.0
    d_c = w.self_contact_range * float(l0.mean())
    area_per_particle = float(area0.sum()) / n_wall  # Σ A_b is the rest area of the wall
    return d_c, self_contact_strength(params.cell.turgor_fresh_pa, area_per_particle, d_c, w.self_contact_gap)


def below_rest(stretch: float) -> bool:
    """A spherical estimate below the wall's rest size (λ < 1): the wall law's turgor there is
    negative, the fluid would hold the wall in under tension (§11.3)."""
    return stretch < 1.0


def compressed(stretch: float) -> bool:
    """A spherical estimate below the wall's rest size by more than NEAR_REST: a compressed sphere,
    whose wall buckles (§11)."""
    return stretch < 1.0 - NEAR_REST


def contact_design_pressure(params: ModelParams, below: bool) -> float:
    """The pressure the contact's D_rep is designed for (eq. C3): P_T0, or with
    ``contact.design_pressure = "ambient"`` the ambient p_a in a state below the wall's rest size
    (where p_a acts, D13; ``below``), whose fluid then holds an absolute pressure of about p_a."""
    p_a = params.derived.background_pressure
    if params.contact.design_pressure == "ambient" and below and p_a > 0.0:
        return p_a
    return params.cell.turgor_fresh_pa


def _outer_shell_radius(params: ModelParams, pressure: float | None, coarsening: float = 1.0,
                        below: bool = False) -> float:
    """Radius of the outer fluid shell at the fresh size (D0, spacing c·Δ with c = ``coarsening``):
    ``layout_gap``·cΔ inside the wall at the fresh turgor, shifted by the change of the contact
    stand-off (eq. C3) when the state starts at another load on its contact: the gauge ``pressure``
    (plus the ambient, below the wall's rest size) against the contact's design pressure."""
    d = params.derived
    gap = params.resolution.layout_gap
    design = contact_design_pressure(params, below)
    load = pressure
    if pressure is not None and design != params.cell.turgor_fresh_pa:
        load = pressure + d.background_pressure
    if load is not None and load != design:
        c = params.contact
        shift = (theory.contact_standoff_ratio(load / design, c.standoff, c.rc_factor, c.attraction_ratio)
                 - c.standoff) * c.r0_factor
        gap += shift
    return d.radius - gap * d.spacing * coarsening


def fluid_lattice(params: ModelParams, pressure: float | None = None, coarsening: float = 1.0,
                  below: bool = False) -> np.ndarray:
    """Fluid shells at the fresh size for a state starting at ``pressure`` (default P_T0), at
    ``coarsening`` × the fresh spacing; ``below``: a state below the wall's rest size."""
    return fluid_shell_lattice(_outer_shell_radius(params, pressure, coarsening, below),
                               params.derived.spacing * coarsening, seed=params.numerics.seed)


def fluid_coarsening(params: ModelParams, radius: float, rest: float) -> float:
    """c ≥ 1, the factor by which a state laid out as a sphere of ``radius`` has its fluid lattice
    coarser than the fresh one shrunk with the cell (§11.8; measured in docs/verification.md,
    "Containment at every state"): 1, unless the sphere is a compressed one (below the wall's rest
    radius ``rest`` by more than NEAR_REST: its wall buckles) and ``resolution.buckled_spacing``
    asks for a spacing above the shrunk one: Δ = max(R/R0, buckled_spacing) Δ0."""
    floor = params.resolution.buckled_spacing
    if floor <= 0.0 or not compressed(radius / rest):
        return 1.0
    return max(1.0, floor * params.derived.radius / radius)


def wall_radii(params: ModelParams, mesh: WallMesh, radius: float, contraction: float) -> np.ndarray:
    """Radius of each wall particle of a wall laid out as a sphere of ``radius``: all equal, unless
    the sphere is smaller than the wall's rest size, where a seeded random radial imperfection
    (``wall.imperfection`` × mean rest bond, rms) makes the compressed sphere buckle from a known
    shape (§11.7). The numbers are drawn in the icosphere's own vertex order, so the imperfection at a
    point of the sphere does not depend on the wall numbering (D16)."""
    n_w = mesh.inc_start.shape[0] - 1
    radii = np.full(n_w, radius)
    if radius < params.derived.rest_radius * contraction and params.wall.imperfection > 0.0:
        rng = np.random.default_rng([params.numerics.seed, 1])  # a stream apart from the fluid lattice's
        noise = rng.standard_normal(n_w)[mesh.icosphere_index]
        radii += params.wall.imperfection * float(mesh.l0.mean()) * noise
    return radii


def fluid_particle_count(params: ModelParams, pressure: float | None = None, coarsening: float = 1.0,
                         below: bool = False) -> int:
    """Number of fluid particles of the fresh layout, or of a layout at another starting ``pressure``
    (whose gap to the wall differs, §3), ``coarsening`` × the fresh spacing, below the wall's rest size."""
    return fluid_shell_count(_outer_shell_radius(params, pressure, coarsening, below),
                             params.derived.spacing * coarsening)


def lay_out_from(params: ModelParams, contraction: float, particles: dict, bumped: bool = False) -> Layout:
    """The wall mesh of this state's rest geometry with the particles (x, m, rho: fluid first, then
    the wall) of another state: the drying path (§11.7). The fluid count is that state's, whichever
    layout it started from (the fresh one, or its own spherical estimate); Δ follows its fluid volume.
    ``bumped``: the rest geometry of a descended wall (:func:`rest_vertices`; its checkpoint)."""
    mesh, _ = wall_mesh(params, contraction, bumped)
    n_w = mesh.inc_start.shape[0] - 1
    x = np.array(particles["x"], dtype=np.float64)
    m = np.array(particles["m"], dtype=np.float64)
    rho = np.array(particles["rho"], dtype=np.float64)
    n_f = x.shape[0] - n_w
    # the wall particles carry no density: a state of another wall resolution shows here
    if n_f <= 0 or x.shape != (n_f + n_w, 3) or m.shape != rho.shape or m.shape[0] != x.shape[0] \
            or np.count_nonzero(rho[n_f:]) or not np.all(rho[:n_f] > 0.0):
        raise ValueError(f"previous state: {x.shape[0]} particles do not end in the {n_w} wall particles of "
                         "this resolution")
    return Layout(mesh, x, m, rho, n_f, n_w, particle_spacing(m, rho, n_f))


def particle_spacing(m: np.ndarray, rho: np.ndarray, n_fluid: int) -> float:
    """Δ = (mean fluid particle volume m/ρ)^(1/3): the spacing of a layout taken from its particles
    (the same number whether the state was laid out here or resumed from a checkpoint)."""
    return float(np.sum(m[:n_fluid] / rho[:n_fluid]) / n_fluid) ** (1.0 / 3.0)


def lay_out(params: ModelParams, contraction: float, radius: float, start_pressure: float) -> Layout:
    """Wall at ``radius``, fluid lattice scaled with it, masses ρ(P_start)Δ³ (§3).

    A state laid out at its own size keeps the fresh spacing/size ratio, so the same lattice is
    scaled; its starting pressure sets the density and the gap to the wall. A buckling state may
    have a coarser lattice (:func:`fluid_coarsening`).
    """
    d = params.derived
    mesh, unit = wall_mesh(params, contraction)
    scale = radius / d.radius
    coarsening = fluid_coarsening(params, radius, d.rest_radius * contraction)
    spacing = d.spacing * scale * coarsening
    below = below_rest(radius / (d.rest_radius * contraction))  # where the ambient acts (D13)
    fluid = fluid_lattice(params, start_pressure, coarsening, below) * scale
    fluid = fluid[spatial_order(fluid, 2.0 * params.resolution.smoothing_eta * spacing)]
    n_f, n_w = fluid.shape[0], unit.shape[0]
    x = np.empty((n_f + n_w, 3))
    x[:n_f] = fluid
    x[n_f:] = unit * wall_radii(params, mesh, radius, contraction)[:, None]
    f = params.fluid
    rho_start = theory.density_at_pressure(f.density_kg_m3, f.modulus_pa, start_pressure)
    m = np.empty(n_f + n_w)
    m[:n_f] = rho_start * spacing**3
    m[n_f:] = d.wall_mass_total / n_w
    rho = np.zeros(n_f + n_w)
    rho[:n_f] = rho_start
    return Layout(mesh, x, m, rho, n_f, n_w, spacing)


def fluid_inside_wall(params: ModelParams, wall_x: np.ndarray, triangles: np.ndarray, spacing: float) -> np.ndarray:
    """The fluid lattice at ``spacing`` Δ inside the wall ``wall_x`` of any shape (a buckled wall):
    the shells of the sphere through the outer wall (:func:`cellshrink.metrics.dimples.outer_sphere`),
    the outermost ``layout_gap``·Δ inside it as in a spherical layout (§3), kept where they are inside
    the wall mesh and at least ``layout_gap``·Δ from every wall particle. Where the lattice does not
    follow the wall (an inverted cap) such a point can still lie next to a triangle's plane, from where
    the fluid's first push sends it through the wall: a point closer to the wall's surface than half
    the gap is moved away from it along the line to its closest surface point, to that distance, and
    dropped if it is then still too close to the surface or to a wall particle. Last, the points with
    fewer than ``layout_min_neighbours`` others within 1.5 Δ are dropped until none is left: where the
    outer wall folds into an inverted cap it leaves a wedge a lattice point or two thick, whose points
    the closing rim squeezes through the wall (§12.1)."""
    centre, radius, _ = outer_sphere(wall_x)
    gap = params.resolution.layout_gap * spacing
    lattice = fluid_shell_lattice(radius - gap, spacing, seed=params.numerics.seed) + centre
    wall = np.ascontiguousarray(wall_x)
    pts = lattice[points_inside_mesh(lattice, wall, triangles)]
    pts = pts[_wall_particle_distance(pts, wall) >= gap]
    off = surface_offsets(pts, wall, triangles)
    d = np.sqrt((off**2).sum(axis=1))
    near = d < 0.5 * gap
    pts[near] += off[near] * ((0.5 * gap - d[near]) / np.maximum(d[near], 1e-30 * spacing))[:, None]
    moved = pts[near]  # only these can have come nearer the surface or a wall particle
    keep = np.ones(pts.shape[0], dtype=bool)
    keep[near] = ((np.linalg.norm(surface_offsets(moved, wall, triangles), axis=1) >= 0.499 * gap)
                  & (_wall_particle_distance(moved, wall) >= gap) & points_inside_mesh(moved, wall, triangles))
    return without_isolated_points(pts[keep], 1.5 * spacing, params.resolution.layout_min_neighbours)


def without_isolated_points(pts: np.ndarray, radius: float, least: int) -> np.ndarray:
    """``pts`` without the points that have fewer than ``least`` others within ``radius``, dropped
    pass by pass until every point left has that many (``least`` 0: all kept)."""
    while least > 0 and pts.shape[0]:
        start, _, _ = build_neighbour_list(pts, np.zeros(pts.shape[0], np.uint8), radius, radius)
        keep = np.diff(start) >= least
        if keep.all():
            break
        pts = pts[keep]
    return pts


def _wall_particle_distance(pts: np.ndarray, wall: np.ndarray) -> np.ndarray:
    """Distance from each point to the nearest wall particle."""
    dist = np.empty(pts.shape[0])
    nearest_wall_distance(np.concatenate([pts, wall]), pts.shape[0], dist)
    return dist


def lay_out_in_wall(params: ModelParams, mesh: WallMesh, wall_x: np.ndarray, target_mass: float,
                    spacing: float, start_pressure: float = 0.0) -> Layout:
    """A layout in the given wall (a wall descended by the slow route, §12.1): the fluid lattice inside
    it (:func:`fluid_inside_wall`) at the spacing Δ, found by secant steps from ``spacing``, at which
    N particles of mass ρ(P_start)Δ³ come closest to ``target_mass`` (a lattice that does not follow
    the wall leaves a gap of about half a spacing along it, so Δ is below the estimate's); the
    transfer law takes up the rest of the mass."""
    f = params.fluid
    rho = theory.density_at_pressure(f.density_kg_m3, f.modulus_pa, start_pressure)
    tried: list[tuple[float, float, np.ndarray]] = []  # (Δ, mass − target, lattice)

    def fill(trial: float) -> None:
        fluid = fluid_inside_wall(params, wall_x, mesh.triangles, trial)
        tried.append((trial, fluid.shape[0] * rho * trial**3 - target_mass, fluid))

    fill(spacing)
    fill(0.85 * spacing)
    for _ in range(3):  # secant steps on the mass, a smooth function of Δ but for the count's steps
        (d1, e1, _), (d2, e2, _) = tried[-2], tried[-1]
        if e1 == e2 or min(abs(e1), abs(e2)) < 1e-3 * target_mass:
            break
        fill(min(max(d2 - e2 * (d2 - d1) / (e2 - e1), 0.6 * spacing), 1.1 * spacing))
    best = min((t for t in tried if t[2].shape[0]), key=lambda t: abs(t[1]), default=None)
    if best is None:
        raise ValueError("no fluid particle fits inside the descended wall")
    spacing, _, fluid = best
    fluid = fluid[spatial_order(fluid, 2.0 * params.resolution.smoothing_eta * spacing)]
    n_f, n_w = fluid.shape[0], wall_x.shape[0]
    x = np.concatenate([fluid, wall_x])
    m = np.concatenate([np.full(n_f, rho * spacing**3), np.full(n_w, params.derived.wall_mass_total / n_w)])
    rho_all = np.concatenate([np.full(n_f, rho), np.zeros(n_w)])
    return Layout(mesh, x, m, rho_all, n_f, n_w, particle_spacing(m, rho_all, n_f))
