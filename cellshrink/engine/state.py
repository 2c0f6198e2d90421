"""The state of one running cell: every array and scalar a step reads or writes.

:class:`CellState` is data with no physics of its own: :mod:`.rhs` evaluates the forces,
:mod:`.integrator` advances it, :mod:`.measure` measures it. :meth:`CellState.checkpoint` and
:meth:`CellState.load` save and restore all of it at full precision, so a restored run continues
bitwise identically; :meth:`CellState.snapshot` copies what a particle dump needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..params import ModelParams
from ..theory import sound_speed
from ..physics.fluid import eos_pressure
from ..physics.bending import bending_workspace
from ..physics.kernel import KERNEL_IDS
from ..physics.transfer import fluid_mass
from .layout import Layout
from .targets import ResolvedState

LIMITERS = ("acoustic", "viscous", "force", "spring", "contact", "dashpot")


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


class SimulationError(RuntimeError):
    """A run that cannot continue (non-finite fields, fluid outside the wall).

    ``snapshot`` holds the particle state at the failure for a diagnostic dump.
    """

    def __init__(self, message: str, snapshot: Snapshot | None = None):
        super().__init__(message)
        self.snapshot = snapshot


class CellState:
    """All mutable data of one cell run, allocated from a :class:`~.layout.Layout`."""

    # what a checkpoint holds (names of attributes)
    ARRAYS = ("x", "v", "m", "rho", "acc", "drho", "fcontact", "kcontact", "fbond", "fself", "kt_wall", "normals",
              "l0", "area0", "x_ref", "limiter_counts", "turgor_filtered")
    SCALARS = ("t", "step_count", "dt", "h", "r0", "rc", "d_rep", "d_att", "skin", "turgor", "turgor_abs",
               "volume", "wall_area", "mass_delivered", "mass_initial", "rebuilds", "pair_evaluations",
               "v_max", "a_max", "v_rms", "kinetic_energy", "bending_energy")

    def __init__(self, params: ModelParams, targets: ResolvedState, layout: Layout):
        self.params = params
        self.targets = targets
        self.wall_damping = params.derived.wall_damping  # γ per bond at this resolution (D9)
        mesh = layout.mesh
        self.triangles, self.bonds = mesh.triangles, mesh.bonds
        self.inc_start, self.inc_bond, self.inc_other = mesh.inc_start, mesh.inc_bond, mesh.inc_other
        self.l0, self.area0 = mesh.l0, mesh.area0
        self.hinges, self.theta0, self.k_hinge = mesh.hinges, mesh.theta0, mesh.k_hinge
        self.hinge_start, self.hinge_index, self.hinge_slot = mesh.hinge_start, mesh.hinge_index, mesh.hinge_slot
        self.bending = params.derived.bending_rigidity > 0.0
        self.excl_start, self.excl_other = mesh.excl_start, mesh.excl_other
        self.self_contact = mesh.self_contact  # (d_c, k) of eq. SC1
        n_f, n_w = layout.n_fluid, layout.n_wall
        n = n_f + n_w
        self.n_fluid, self.n_wall = n_f, n_w
        self.x, self.m, self.rho = layout.x, layout.m, layout.rho
        self.v = np.zeros((n, 3))
        self.is_wall = np.zeros(n, dtype=np.uint8)
        self.is_wall[n_f:] = 1
        self.acc = np.zeros((n, 3))
        self.acc_sph = np.zeros((n, 3))
        self.drho = np.zeros(n)
        self.fcontact = np.zeros((n, 3))
        self.kcontact = np.zeros(n)
        self.fbond = np.zeros((n_w, 3))
        self.kt_wall = np.zeros(n_w)
        self.fself = np.zeros((n_w, 3))
        self.fambient = np.zeros((n_w, 3))  # the outside pressure's load (eq. A1), zero when p_a = 0
        # the ambient pressure p_a (eq. A1, D13): the configured one where the state's spherical estimate
        # is below the wall's rest size (the fluid would be under tension there), 0 above it
        self.background = targets.ambient
        self.kbend = np.zeros(n_w)
        self.hinge_work = bending_workspace(self.hinges.shape[0] if self.bending else 0)
        self.bending_energy = 0.0
        self.normals = np.zeros((n_w, 3))
        self.rho_tmp = np.zeros(n_f)
        self.p_over_rho2 = np.zeros(n_f)
        self.inv_rho = np.zeros(n_f)
        self.tensile = np.zeros(n_f)  # R_i of the artificial pressure (eq. F8)
        self.t = 0.0
        self.step_count = 0
        self.dt = 0.0
        self.last_dt = 0.0  # Δt of the step just taken
        self.limiter = ""
        self.mass_delivered = 0.0
        self.mass_initial = fluid_mass(self.m, n_f)
        self.h = params.resolution.smoothing_eta * layout.spacing
        self.rebuilds = 0
        self.pair_evaluations = 0
        self.limiter_counts = np.zeros(len(LIMITERS), dtype=np.int64)
        self.turgor = 0.0
        self.turgor_abs = 0.0
        self.volume = self.wall_area = 0.0
        self.v_max = self.a_max = self.v_rms = self.kinetic_energy = 0.0
        self.finite = True
        # two-stage low-pass filter of the turgor seen by the transfer law (docs/model.md D2)
        self.turgor_filtered = np.array([targets.turgor, targets.turgor]) if targets.mode == "turgor" else np.zeros(2)
        self.kernel = KERNEL_IDS[params.numerics.kernel]
        # δ-SPH coefficient δ h c (eq. F7), with h of the layout
        self.diffusion = 0.0
        if params.numerics.density_correction == "delta":
            f = params.fluid
            self.diffusion = params.numerics.delta_coefficient * self.h * sound_speed(f.modulus_pa, f.density_kg_m3)

    # ------------------------------------------------------------------ views
    def pressures(self) -> np.ndarray:
        """SPH pressure of every fluid particle by the equation of state (eq. F3)."""
        f = self.params.fluid
        return eos_pressure(self.rho[:self.n_fluid], f.density_kg_m3, f.modulus_pa)

    def snapshot(self) -> Snapshot:
        nf = self.n_fluid
        pressure = np.zeros(self.x.shape[0])
        pressure[:nf] = self.pressures()
        return Snapshot(
            time=self.t, step=self.step_count, positions=self.x.copy(), velocities=self.v.copy(),
            masses=self.m.copy(), densities=self.rho.copy(), pressures=pressure,
            types=self.is_wall.astype(np.int32), ids=np.arange(self.x.shape[0], dtype=np.int64),
            triangles=self.triangles + nf)

    def error(self, message: str) -> SimulationError:
        """A :class:`SimulationError` naming the state, step and time, with a snapshot for the dump."""
        return SimulationError(f"state {self.targets.nominal:g}: {message} at step {self.step_count}, "
                               f"t = {self.t:.4g} s", self.snapshot())

    # ------------------------------------------------------------------ the drying path
    PARTICLES = ("x", "v", "m", "rho")

    def particles(self) -> dict[str, np.ndarray]:
        """Positions, velocities, masses and densities: what the next state of a drying path starts from."""
        return {name: getattr(self, name).copy() for name in self.PARTICLES}

    def load_particles(self, data: dict) -> None:
        """Take the particles of :meth:`particles` of another state of the same layout."""
        for name in self.PARTICLES:
            value = np.asarray(data[name])
            if value.shape != getattr(self, name).shape:
                raise ValueError(f"previous state: {name} has shape {value.shape}, this state {getattr(self, name).shape} "
                                 "(not the same resolution)")
            getattr(self, name)[...] = value
        self.mass_initial = fluid_mass(self.m, self.n_fluid)

    # ------------------------------------------------------------------ checkpoints
    def checkpoint(self) -> dict[str, np.ndarray]:
        """Every mutable quantity at full precision (arrays copied), for np.savez."""
        out = {name: np.array(getattr(self, name), copy=True) for name in self.ARRAYS}
        for name in self.SCALARS:
            out[name] = np.array(getattr(self, name))
        out["limiter"] = np.array(self.limiter)
        out["nominal"] = np.array(self.targets.nominal)
        out["start"] = np.array(self.targets.start)
        return out

    def load(self, data: dict) -> None:
        """Overwrite the mutable quantities with those of :meth:`checkpoint` (same layout)."""
        for name in self.ARRAYS:
            getattr(self, name)[...] = data[name]
        for name in self.SCALARS:
            setattr(self, name, type(getattr(self, name))(data[name][()]))
        self.limiter = str(data["limiter"])
        self.finite = True
