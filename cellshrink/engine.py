"""The cell engine: lay out a dryness state, step it to a steady state, measure it.

:func:`run_state` reads like the method section of docs/model.md: build the cell (§3), set the
state's targets (§7), step with kick–drift–kick and the adaptive Δt (§8) until the steady-state
test passes, measure (§9), return a :class:`StateResult`. :class:`CellSimulation` holds every
mutable array of a run; :meth:`CellSimulation.checkpoint` / :meth:`CellSimulation.restore` save
and restore all of it at full precision, so a restored run continues bitwise identically.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from . import theory
from .geometry import bond_incidence, bond_rest_areas, fluid_shell_lattice, icosphere, mesh_edges, spatial_order
from .metrics import measure_shape, measure_to_dict
from .params import ModelParams, contraction_factor, turgor_target
from .physics.containment import outside_indices
from .physics.fluid import shepard_density
from .physics.integrate import (advance_density, drift, fluid_volume, kick, nearest_wall_distance, step_limits,
                                total_acceleration, wall_normal_load)
from .physics.interactions import continuity_rates, pair_forces, pressure_terms
from .physics.kernel import KERNEL_IDS
from .physics.neighbours import build_neighbour_list, max_displacement_sq
from .physics.transfer import fluid_mass, moisture_mass_rate, scale_fluid_mass, turgor_mass_rate
from .physics.wall import bond_stretch_stats, implicit_dashpot, mesh_measures, wall_bond_forces

LIMITERS = ("acoustic", "viscous", "force", "spring", "contact", "dashpot")


class SimulationError(RuntimeError):
    """A run that cannot continue (non-finite fields, fluid outside the wall).

    ``snapshot`` holds the particle state at the failure for a diagnostic dump.
    """

    def __init__(self, message: str, snapshot: "Snapshot | None" = None):
        super().__init__(message)
        self.snapshot = snapshot


@dataclass
class Snapshot:
    """Particle data of one moment, for dumps (global indices; fluid first, then wall)."""

    time: float
    step: int
    positions: np.ndarray
    velocities: np.ndarray
    masses: np.ndarray
    densities: np.ndarray
    pressures: np.ndarray
    types: np.ndarray  # 0 fluid, 1 wall
    ids: np.ndarray
    triangles: np.ndarray  # wall triangles, global particle indices


@dataclass
class StateResult:
    """Outcome of one dryness state: steady metrics, convergence, run statistics, final particles."""

    nominal: float
    converged: bool
    status: str
    metrics: dict[str, float]
    stats: dict[str, float | int | str]
    history: dict[str, np.ndarray]
    final: Snapshot
    bonds: np.ndarray = field(repr=False)


@dataclass
class StateTargets:
    """What a state is driven to (§7)."""

    nominal: float
    mode: str
    turgor: float  # P_n (turgor mode)
    mass: float  # moisture-mode target (NaN in turgor mode)
    contraction: float  # s(X)
    start: str


def fresh_layout_mass(params: ModelParams) -> float:
    """Fluid mass of the fresh layout, ρ0(1 + P_T0/K)Δ³·N_f (moisture-mode reference, §7)."""
    d = params.derived
    n_fluid = fluid_particle_count(params)
    return params.fluid.density_kg_m3 * (1.0 + params.cell.turgor_fresh_pa / params.fluid.modulus_pa) \
        * d.spacing**3 * n_fluid


def fluid_particle_count(params: ModelParams) -> int:
    """Number of fluid particles of every state of these parameters (§3)."""
    return int(_fluid_lattice(params).shape[0])


def _fluid_lattice(params: ModelParams, pressure: float | None = None) -> np.ndarray:
    """Fluid shells at the fresh size (D0, spacing Δ). The outer shell stands ``layout_gap``·Δ
    inside the wall at the fresh turgor, shifted by the change of the contact stand-off (eq. C3)
    when the state starts at another pressure."""
    d = params.derived
    gap = params.resolution.layout_gap
    if pressure is not None and pressure != params.cell.turgor_fresh_pa:
        c = params.contact
        shift = (theory.contact_standoff_ratio(pressure / params.cell.turgor_fresh_pa, c.standoff,
                                               c.rc_factor, c.attraction_ratio) - c.standoff) * c.r0_factor
        gap += shift
    outer = d.radius - gap * d.spacing
    return fluid_shell_lattice(outer, d.spacing, seed=params.numerics.seed)


def state_targets(params: ModelParams, nominal: float) -> StateTargets:
    if not (0.0 < nominal <= 1.0) or not math.isfinite(nominal):
        raise ValueError(f"state: nominal moisture must be in (0, 1], got {nominal!r}")
    mode = params.drying.mode
    mass = nominal * fresh_layout_mass(params) if mode == "moisture" else math.nan
    start = "fresh" if nominal == 1.0 else params.drying.start
    return StateTargets(nominal, mode, turgor_target(params, nominal), mass,
                        contraction_factor(params, nominal), start)


def spherical_estimate_radius(params: ModelParams, targets: StateTargets) -> float:
    """Radius at which the wall law holds the state's turgor (spherical estimate, §7)."""
    c = params.cell
    d = params.derived
    rest = d.rest_radius * targets.contraction
    if targets.mode == "moisture":
        # volume scales with the mass target
        return d.radius * targets.nominal ** (1.0 / 3.0)
    lam = theory.solve_stretch_at_pressure(targets.turgor, c.wall_shear_modulus_pa, c.wall_thickness_m, rest)
    return lam * rest


class CellSimulation:
    """All state of one running cell. Build with :meth:`from_params`; advance with :meth:`step`."""

    def __init__(self, params: ModelParams, targets: StateTargets):
        self.params = params
        self.targets = targets
        self.wall_damping = params.derived.wall_damping  # γ per bond at this resolution (D9)

    # ------------------------------------------------------------------ setup (§3)
    @classmethod
    def from_params(cls, params: ModelParams, nominal: float, start: str | None = None) -> "CellSimulation":
        params.validate()
        targets = state_targets(params, nominal)
        if start is not None:
            if start not in ("fresh", "estimate"):
                raise ValueError(f"drying.start: {start!r} is not one of fresh, estimate")
            targets.start = start
        sim = cls(params, targets)
        sim._lay_out()
        sim._rebuild()
        sim._continuity()
        sim._evaluate()
        sim.dt, sim.limiter = sim._next_dt()
        return sim

    def _lay_out(self) -> None:
        p, d, tg = self.params, self.params.derived, self.targets
        unit, tris = icosphere(p.resolution.wall_subdivisions)
        edges = mesh_edges(tris)
        # rest geometry: the laid-out sphere shrunk by λ_fresh, then by the contraction s(X)
        rest_scale = d.rest_radius * tg.contraction
        verts_rest = unit * rest_scale
        self.l0 = np.linalg.norm(verts_rest[edges[:, 1]] - verts_rest[edges[:, 0]], axis=1)
        self.area0 = bond_rest_areas(verts_rest, tris, edges)
        self.bonds = edges.astype(np.int64)
        self.triangles = tris.astype(np.int64)
        self.inc_start, self.inc_bond, self.inc_other = bond_incidence(unit.shape[0], edges)

        radius = d.radius if tg.start == "fresh" else spherical_estimate_radius(p, tg)
        scale = radius / d.radius
        spacing = d.spacing * scale
        start_pressure = p.cell.turgor_fresh_pa if tg.start == "fresh" else tg.turgor
        # a state laid out at its own size keeps the fresh spacing/size ratio, so the same lattice scaled
        fluid = _fluid_lattice(p, start_pressure) * scale
        fluid = fluid[spatial_order(fluid, 2.0 * p.resolution.smoothing_eta * spacing)]
        n_f, n_w = fluid.shape[0], unit.shape[0]
        self.n_fluid, self.n_wall = n_f, n_w
        n = n_f + n_w
        self.x = np.empty((n, 3))
        self.x[:n_f] = fluid
        self.x[n_f:] = unit * radius
        self.v = np.zeros((n, 3))
        self.m = np.empty(n)
        rho_start = p.fluid.density_kg_m3 * (1.0 + start_pressure / p.fluid.modulus_pa)
        self.m[:n_f] = rho_start * spacing**3
        self.m[n_f:] = d.wall_mass_total / n_w
        self.rho = np.zeros(n)
        self.rho[:n_f] = rho_start
        self.is_wall = np.zeros(n, dtype=np.uint8)
        self.is_wall[n_f:] = 1
        self.acc = np.zeros((n, 3))
        self.acc_sph = np.zeros((n, 3))
        self.drho = np.zeros(n)
        self.fcontact = np.zeros((n, 3))
        self.kcontact = np.zeros(n)
        self.fbond = np.zeros((n_w, 3))
        self.kt_wall = np.zeros(n_w)
        self.normals = np.zeros((n_w, 3))
        self.rho_tmp = np.zeros(n_f)
        self.p_over_rho2 = np.zeros(n_f)
        self.inv_rho = np.zeros(n_f)
        self.t = 0.0
        self.step_count = 0
        self.mass_delivered = 0.0
        self.mass_initial = fluid_mass(self.m, n_f)
        self.h = p.resolution.smoothing_eta * spacing
        self.rebuilds = 0
        self.pair_evaluations = 0
        self.limiter_counts = np.zeros(len(LIMITERS), dtype=np.int64)
        self.turgor = 0.0
        # two-stage low-pass filter of the turgor seen by the transfer law (docs/model.md §7)
        self.turgor_filtered = np.array([tg.turgor, tg.turgor])
        self._window = _SteadyWindow.new()
        self._kernel = KERNEL_IDS[p.numerics.kernel]
        self._diffusion = 0.0
        if p.numerics.density_correction == "delta":
            c = math.sqrt(p.fluid.modulus_pa / p.fluid.density_kg_m3)
            self._diffusion = p.numerics.delta_coefficient * self.h * c

    # ------------------------------------------------------------------ neighbours
    def _rebuild(self) -> None:
        """Recompute h from the fluid volume, the contact law from the current spacing and wall
        area, and the neighbour list with a skin (§4, §6)."""
        p = self.params
        eta = p.resolution.smoothing_eta
        self.h = eta * (fluid_volume(self.m, self.rho, self.n_fluid) / self.n_fluid) ** (1.0 / 3.0)
        self._set_contact()
        self.x_ref = self.x.copy()
        self._build_list()

    def _set_contact(self) -> None:
        p = self.params
        spacing = self.h / p.resolution.smoothing_eta
        _, area = mesh_measures(self.x, self.n_fluid, self.triangles, self.normals)
        self.r0 = p.contact.r0_factor * spacing
        self.rc = p.contact.rc_factor * self.r0
        self.d_rep = theory.contact_repulsion_strength(
            p.cell.turgor_fresh_pa, area / self.n_wall, spacing, p.contact.standoff,
            p.contact.rc_factor, p.contact.attraction_ratio)
        self.d_att = p.contact.attraction_ratio * self.d_rep
        self.skin = p.numerics.neighbour_skin * spacing

    def _build_list(self) -> None:
        """Neighbour list from the reference positions (so a restored run rebuilds the same list)."""
        self.nl_start, self.nl = build_neighbour_list(
            self.x_ref, self.is_wall, 2.0 * self.h + self.skin, self.rc + self.skin)[:2]
        self.fpair = np.zeros(self.nl.shape[0])
        self.rebuilds += 1

    def _continuity(self) -> None:
        """dρ/dt at the current positions and velocities; fills the per-pair kernel factors."""
        continuity_rates(self.x, self.v, self.m, self.rho, self.n_fluid, self.nl_start, self.nl, self.h,
                         self._kernel, self._diffusion, self.params.numerics.continuity == "corrected",
                         self.drho, self.fpair)

    def _needs_rebuild(self) -> bool:
        disp = math.sqrt(max_displacement_sq(self.x, self.x_ref))
        if 2.0 * disp > self.skin:
            return True
        h_now = self.params.resolution.smoothing_eta * (
            fluid_volume(self.m, self.rho, self.n_fluid) / self.n_fluid) ** (1.0 / 3.0)
        return abs(h_now / self.h - 1.0) > 2e-3

    # ------------------------------------------------------------------ forces
    def _evaluate(self) -> None:
        """All forces at the current positions, then the turgor P̄ (§7)."""
        p = self.params
        nf = self.n_fluid
        pressure_terms(self.rho, nf, p.fluid.density_kg_m3, p.fluid.modulus_pa,
                       p.numerics.negative_pressure == "clamp", p.numerics.pressure_floor_pa,
                       self.p_over_rho2, self.inv_rho)
        pair_forces(self.x, self.v, self.m, nf, self.nl_start, self.nl, self.fpair, self.h,
                    p.fluid.viscosity_pa_s, self.p_over_rho2, self.inv_rho,
                    self.r0, self.rc, self.d_rep, self.d_att, self.acc_sph, self.fcontact, self.kcontact)
        gamma_explicit = self.wall_damping if p.wall.dashpot == "explicit" else 0.0
        wall_bond_forces(self.x, self.v, nf, self.bonds, self.l0, self.area0, self.inc_start, self.inc_bond,
                         self.inc_other, p.cell.wall_shear_modulus_pa * p.cell.wall_thickness_m,
                         gamma_explicit, self.fbond, self.kt_wall)
        total_acceleration(self.m, nf, self.acc_sph, self.fcontact, self.fbond, self.acc)
        self.volume, self.wall_area = mesh_measures(self.x, nf, self.triangles, self.normals)
        load, load_abs = wall_normal_load(self.fcontact, nf, self.normals)
        self.turgor = load / self.wall_area
        self.turgor_abs = load_abs / self.wall_area
        self.pair_evaluations += int(self.nl_start[-1])

    def _next_dt(self) -> tuple[float, str]:
        """Δt = min of the limits of §8; returns (Δt, name of the limiting criterion)."""
        p = self.params
        vmax, amax, contact_ratio, spring_ratio, vrms, ke, finite = step_limits(
            self.v, self.acc, self.m, self.n_fluid, self.kcontact, self.kt_wall)
        self.v_max, self.a_max, self.v_rms, self.kinetic_energy, self.finite = vmax, amax, vrms, ke, finite
        if not finite:
            return math.nan, "non-finite"
        n = p.numerics
        c = math.sqrt(p.fluid.modulus_pa / p.fluid.density_kg_m3)
        limits = [
            n.cfl_acoustic * self.h / (c + vmax),
            n.cfl_viscous * p.fluid.density_kg_m3 * self.h**2 / p.fluid.viscosity_pa_s,
            n.cfl_force * math.sqrt(self.h / amax) if amax > 0.0 else math.inf,
            n.cfl_spring * math.sqrt(spring_ratio),
            n.cfl_contact * math.sqrt(contact_ratio),
            (self.m[self.n_fluid] / (4.0 * self.wall_damping)
             if p.wall.dashpot == "explicit" and self.wall_damping > 0.0 else math.inf),
        ]
        k = int(np.argmin(limits))
        return limits[k], LIMITERS[k]

    # ------------------------------------------------------------------ one step (§8)
    def step(self) -> None:
        """One kick–drift–kick step with the transfer law applied after the drift."""
        p = self.params
        nf = self.n_fluid
        dt = self.dt
        half = 0.5 * dt
        implicit = p.wall.dashpot == "implicit" and self.wall_damping > 0.0
        kick(self.v, self.acc, half)
        if implicit:
            implicit_dashpot(self.x, self.v, self.m, nf, self.bonds, self.wall_damping, half)
        drift(self.x, self.v, nf, dt)
        self.t += dt
        self.step_count += 1
        if self._needs_rebuild():
            self._rebuild()
        # density advanced with the half-step velocities, like a position (symplectic, §8)
        self._continuity()
        advance_density(self.rho, self.drho, nf, dt)
        self._transfer(dt)
        if p.numerics.density_correction == "shepard" and self.step_count % p.numerics.shepard_every == 0:
            shepard_density(self.x, self.m, self.rho, nf, self.nl_start, self.nl, self.h, self._kernel, self.rho_tmp)
            self.rho[:nf] = self.rho_tmp
        self._evaluate()
        kick(self.v, self.acc, half)
        if implicit:
            implicit_dashpot(self.x, self.v, self.m, nf, self.bonds, self.wall_damping, half)
        self.dt, self.limiter = self._next_dt()
        self.limiter_counts[LIMITERS.index(self.limiter) if self.limiter in LIMITERS else 0] += 1

    def _transfer(self, dt: float) -> None:
        """Mass transfer over dt (§7, eq. T1/T2), shared in proportion to particle mass."""
        p = self.params
        mass = fluid_mass(self.m, self.n_fluid)
        if self.targets.mode == "turgor":
            alpha = min(dt / (p.drying.turgor_filter * self.transfer_time()), 1.0)
            f = self.turgor_filtered
            f[0] += alpha * (self.turgor - f[0])
            f[1] += alpha * (f[0] - f[1])
            rate = turgor_mass_rate(p.fluid.density_kg_m3, p.wall.permeability_m_pa_s, self.wall_area,
                                    f[1], self.targets.turgor, p.drying.transfer_acceleration)
        else:
            rate = moisture_mass_rate(mass, self.targets.mass, self.moisture_time())
        dm = rate * dt
        scale_fluid_mass(self.m, self.rho, self.n_fluid, 1.0 + dm / mass)
        self.mass_delivered += dm

    # ------------------------------------------------------------------ time scales
    def transfer_time(self) -> float:
        """τ_eff of the state at its spherical estimate: τ/a (turgor mode) or τ_m (moisture mode)."""
        cached = getattr(self, "_transfer_time", None)
        if cached is None:
            cached = self._transfer_time = self._compute_transfer_time()
        return cached

    def _compute_transfer_time(self) -> float:
        if self.targets.mode == "moisture":
            return self.moisture_time()
        p = self.params
        c = p.cell
        rest = p.derived.rest_radius * self.targets.contraction
        radius = spherical_estimate_radius(p, self.targets)
        tau = theory.transfer_time(radius, radius / rest, c.wall_shear_modulus_pa, c.wall_thickness_m, rest,
                                   p.wall.permeability_m_pa_s)
        return tau / p.drying.transfer_acceleration

    def moisture_time(self) -> float:
        p = self.params
        if p.drying.moisture_time_s > 0.0:
            return p.drying.moisture_time_s
        # default: the fresh transfer time with the configured acceleration
        return p.derived.transfer_time_fresh / p.drying.transfer_acceleration

    def window_length(self) -> float:
        s = self.params.steady
        return max(s.window_tau * self.transfer_time(), s.min_window_s)

    # ------------------------------------------------------------------ checks
    def fluid_outside(self) -> np.ndarray:
        """Indices of fluid particles outside the wall surface (§10.8)."""
        nf = self.n_fluid
        wall = self.x[nf:]
        centroid = wall.mean(axis=0)
        return outside_indices(self.x[:nf], wall, self.triangles, centroid)

    def snapshot(self) -> Snapshot:
        nf = self.n_fluid
        p = self.params
        pressure = np.zeros(self.x.shape[0])
        pressure[:nf] = p.fluid.modulus_pa * (self.rho[:nf] / p.fluid.density_kg_m3 - 1.0)
        return Snapshot(
            time=self.t, step=self.step_count, positions=self.x.copy(), velocities=self.v.copy(),
            masses=self.m.copy(), densities=self.rho.copy(), pressures=pressure,
            types=self.is_wall.astype(np.int32), ids=np.arange(self.x.shape[0], dtype=np.int64),
            triangles=self.triangles + nf)

    # ------------------------------------------------------------------ measurements (§9)
    def measure(self) -> dict[str, float]:
        """Shape metrics of the wall mesh plus fluid and pressure measures of the current state."""
        p = self.params
        nf = self.n_fluid
        shape = measure_shape(self.x[nf:], self.triangles)
        out = measure_to_dict(shape)
        dist = np.empty(nf)
        nearest_wall_distance(self.x, nf, dist)
        interior = dist >= 2.5 * self.h
        pressure = p.fluid.modulus_pa * (self.rho[:nf] / p.fluid.density_kg_m3 - 1.0)
        pin = pressure[interior]
        mean_in = float(pin.mean()) if pin.size else math.nan
        lam_mean = bond_stretch_stats(self.x, nf, self.bonds, self.l0)[1]
        rest = p.derived.rest_radius * self.targets.contraction
        radius_eq = 0.5 * shape.diameter_eq
        c = p.cell
        elastic_load = -float(np.einsum("ij,ij->", self.fbond, self.normals)) / self.wall_area
        out.update(
            fluid_mass_kg=fluid_mass(self.m, nf),
            wall_elastic_load_pa=elastic_load,
            turgor_pa=self.turgor,
            turgor_target_pa=self.targets.turgor,
            wall_load_abs_pa=self.turgor_abs,
            pressure_interior_pa=mean_in,
            pressure_interior_spread=float((pin.max() - pin.min()) / abs(mean_in)) if pin.size else math.nan,
            pressure_interior_std=float(pin.std() / abs(mean_in)) if pin.size else math.nan,
            n_interior=int(pin.size),
            pressure_mean_all_pa=float(pressure.mean()),
            stretch_volume=radius_eq / rest,
            stretch_bond_mean=lam_mean,
            wall_law_pa=theory.wall_pressure(radius_eq / rest, c.wall_shear_modulus_pa, c.wall_thickness_m, rest),
            wall_area_m2=self.wall_area,
            v_rms_m_s=self.v_rms,
            v_max_m_s=self.v_max,
            mass_delivered_kg=self.mass_delivered,
            mass_initial_kg=self.mass_initial,
        )
        return out

    # ------------------------------------------------------------------ checkpoints
    _ARRAYS = ("x", "v", "m", "rho", "acc", "drho", "fcontact", "kcontact", "fbond", "kt_wall", "normals",
               "l0", "area0", "x_ref", "limiter_counts", "turgor_filtered")
    _SCALARS = ("t", "step_count", "dt", "h", "r0", "rc", "d_rep", "d_att", "skin", "turgor", "turgor_abs",
                "volume", "wall_area", "mass_delivered", "mass_initial", "rebuilds", "pair_evaluations",
                "v_max", "a_max", "v_rms", "kinetic_energy")

    def checkpoint(self) -> dict[str, np.ndarray]:
        """Every mutable quantity at full precision (arrays copied), for np.savez."""
        out = {name: np.array(getattr(self, name), copy=True) for name in self._ARRAYS}
        for name in self._SCALARS:
            out[name] = np.array(getattr(self, name))
        out["limiter"] = np.array(self.limiter)
        out["nominal"] = np.array(self.targets.nominal)
        out["start"] = np.array(self.targets.start)
        out.update(self._window.to_arrays())
        return out

    @classmethod
    def restore(cls, params: ModelParams, data: dict) -> "CellSimulation":
        """Rebuild a simulation from :meth:`checkpoint` output; the neighbour list is rebuilt from the
        stored reference positions, so stepping on gives the same numbers as the original run."""
        sim = cls.from_params(params, float(data["nominal"]), start=str(data["start"]))
        for name in cls._ARRAYS:
            getattr(sim, name)[...] = data[name]
        for name in cls._SCALARS:
            value = data[name][()]
            setattr(sim, name, type(getattr(sim, name))(value))
        sim.limiter = str(data["limiter"])
        sim.finite = True
        sim._window = _SteadyWindow.from_arrays(data)
        sim.rebuilds -= 1  # _build_list counts the rebuild below
        sim._build_list()
        return sim


@dataclass
class _SteadyWindow:
    """Time-weighted window means of mass, volume, turgor and v_rms for the steady-state test (§8)."""

    start: float
    sums: np.ndarray  # dt-weighted sums: mass, volume, turgor, v_rms; then total dt
    means: list  # completed windows' means

    @classmethod
    def new(cls) -> "_SteadyWindow":
        return cls(0.0, np.zeros(5), [])

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {"win_start": np.array(self.start), "win_sums": self.sums.copy(),
                "win_means": np.array(self.means, dtype=float).reshape(-1, 4)}

    @classmethod
    def from_arrays(cls, data) -> "_SteadyWindow":
        return cls(float(data["win_start"]), np.array(data["win_sums"], dtype=float),
                   [row.copy() for row in np.asarray(data["win_means"], dtype=float)])


def _steady(sim: CellSimulation) -> tuple[bool, dict[str, float]]:
    """Compare the last two window means against the tolerances of params.steady."""
    s = sim.params.steady
    w = sim._window
    if len(w.means) < s.min_windows:
        return False, {}
    (m1, v1, p1, _), (m2, v2, p2, u2) = w.means[-2], w.means[-1]
    p_ref = max(abs(sim.targets.turgor), 0.05 * sim.params.cell.turgor_fresh_pa)
    changes = {
        "mass": abs(m2 - m1) / m2,
        "volume": abs(v2 - v1) / v2,
        "pressure": abs(p2 - p1) / p_ref,
        "target": abs(p2 - sim.targets.turgor) / p_ref if sim.targets.mode == "turgor" else 0.0,
        "v_rms": u2,
    }
    ok = (changes["mass"] < s.tol_mass and changes["volume"] < s.tol_volume
          and changes["pressure"] < s.tol_pressure and changes["target"] < s.tol_target
          and changes["v_rms"] < s.v_rms_tol_m_s)
    return ok, changes


def _accumulate(sim: CellSimulation, window: float, dt: float) -> bool:
    """Add the step to the current window; return True when a window has just closed."""
    w = sim._window
    w.sums += np.array([fluid_mass(sim.m, sim.n_fluid) * dt, sim.volume * dt, sim.turgor * dt,
                        sim.v_rms * dt, dt])
    if sim.t - w.start >= window:
        w.means.append(w.sums[:4] / w.sums[4])
        w.sums[:] = 0.0
        w.start = sim.t
        return True
    return False


ProgressFn = Callable[[CellSimulation, dict], None]
SnapshotFn = Callable[[Snapshot], None]


def run_state(params: ModelParams, nominal: float, *, start: str | None = None,
              progress: ProgressFn | None = None, progress_every: int = 200,
              on_snapshot: SnapshotFn | None = None, snapshot_every: int = 0,
              resume: dict | None = None, on_checkpoint: Callable[[dict], None] | None = None,
              checkpoint_every_s: float = 0.0, should_stop: Callable[[], bool] | None = None,
              max_steps: int | None = None) -> StateResult:
    """Run one dryness state to its steady state (docs/model.md §3–§9).

    progress(sim, info) is called every ``progress_every`` steps; on_snapshot(Snapshot) every
    ``snapshot_every`` steps (0: never) and at the end; on_checkpoint(arrays) every
    ``checkpoint_every_s`` seconds of wall time and when ``should_stop()`` turns true (the run then
    returns with status 'interrupted'). ``resume`` continues from a checkpoint.
    """
    params.validate()
    sim = CellSimulation.restore(params, resume) if resume is not None else \
        CellSimulation.from_params(params, nominal, start=start)
    budget = max_steps if max_steps is not None else params.steady.max_steps
    window = sim.window_length()
    check_every = params.numerics.escape_check_every
    wall0 = time.perf_counter()
    steps0, pairs0 = sim.step_count, sim.pair_evaluations
    last_ckpt = wall0
    status = "max_steps"
    converged = False
    changes: dict[str, float] = {}
    hist: dict[str, list] = {k: [] for k in ("t", "mass", "volume", "turgor", "v_rms", "dt")}

    def fail(message: str) -> None:
        raise SimulationError(f"state {nominal:g}: {message} at step {sim.step_count}, t = {sim.t:.4g} s",
                              sim.snapshot())

    while sim.step_count < budget:
        dt = sim.dt
        sim.step()
        if not sim.finite:
            fail("non-finite velocity or acceleration")
        closed = _accumulate(sim, window, dt)
        if sim.step_count % check_every == 0:
            out = sim.fluid_outside()
            if out.size:
                fail(f"{out.size} fluid particle(s) outside the wall (first id {int(out[0])})")
        if sim.step_count % 20 == 0:
            hist["t"].append(sim.t)
            hist["mass"].append(fluid_mass(sim.m, sim.n_fluid))
            hist["volume"].append(sim.volume)
            hist["turgor"].append(sim.turgor)
            hist["v_rms"].append(sim.v_rms)
            hist["dt"].append(sim.dt)
        if progress is not None and sim.step_count % progress_every == 0:
            progress(sim, {"window": window, "changes": changes})
        if on_snapshot is not None and snapshot_every and sim.step_count % snapshot_every == 0:
            on_snapshot(sim.snapshot())
        if closed:
            converged, changes = _steady(sim)
            if converged:
                status = "converged"
                break
        if should_stop is not None and should_stop():
            status = "interrupted"
            break
        if on_checkpoint is not None and checkpoint_every_s > 0.0 and \
                time.perf_counter() - last_ckpt >= checkpoint_every_s:
            on_checkpoint(sim.checkpoint())
            last_ckpt = time.perf_counter()

    if status == "interrupted" and on_checkpoint is not None:
        on_checkpoint(sim.checkpoint())
    out = sim.fluid_outside()
    if out.size:
        fail(f"{out.size} fluid particle(s) outside the wall (first id {int(out[0])})")
    wall_time = time.perf_counter() - wall0
    steps = sim.step_count - steps0
    n = sim.x.shape[0]
    metrics = sim.measure()
    stats = {
        "status": status,
        "steps": sim.step_count,
        "sim_time_s": sim.t,
        "wall_time_s": wall_time,
        "particle_steps_per_s": n * steps / wall_time if wall_time > 0 else math.nan,
        "pair_evaluations_per_s": (sim.pair_evaluations - pairs0) / wall_time if wall_time > 0 else math.nan,
        "mean_neighbours": float(sim.nl_start[-1]) / n,
        "dt_s": sim.dt,
        "dt_limiter": sim.limiter,
        "dt_limiter_share": {name: float(c) / max(sim.step_count, 1) for name, c in zip(LIMITERS, sim.limiter_counts)},
        "rebuilds": sim.rebuilds,
        "n_fluid": sim.n_fluid,
        "n_wall": sim.n_wall,
        "window_s": window,
        "transfer_time_s": sim.transfer_time(),
        "h_m": sim.h,
        "start": sim.targets.start,
        **{f"change_{k}": v for k, v in changes.items()},
    }
    final = sim.snapshot()
    if on_snapshot is not None:
        on_snapshot(final)
    return StateResult(nominal=nominal, converged=bool(converged), status=status, metrics=metrics, stats=stats,
                       history={k: np.asarray(v) for k, v in hist.items()}, final=final, bonds=sim.bonds + sim.n_fluid)
