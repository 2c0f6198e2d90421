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
from ..physics.bending import Hinges, bending_workspace
from ..physics.coupling import ContactLaw
from ..physics.fluid import eos_pressure
from ..physics.interactions import PairForces, PressureTerms
from ..physics.neighbours import NeighbourList
from ..physics.self_contact import SelfContactLaw
from ..physics.transfer import fluid_mass
from ..physics.wall import WallBonds, dashpot_workspace
from .layout import Layout
from .numerics import resolve_numerics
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


@dataclass(slots=True)
class Neighbours:
    """The neighbour list and what decides its rebuild (§4, §8): the list as the kernels take it
    (with the pair scratch F_ij, q_ij that the continuity pass fills for the force pass), the
    positions it was built from and its skin."""

    list: NeighbourList  # CSR start, nbr, fluid ends, fpair, qpair
    x_ref: np.ndarray  # (N, 3) positions at the last rebuild
    skin: float = 0.0  # the list's margin over the interaction ranges


class CellState:
    """All data of one cell run, allocated from a :class:`~.layout.Layout`.

    Every field is declared here (``__slots__``), in groups: ``mesh`` (the wall's topology and rest
    geometry, fixed: :class:`~.layout.WallMesh`; its bonds and hinges as the wall kernels take them,
    ``wall_bonds`` and ``hinges``), ``neighbours`` (:class:`Neighbours`), ``contact``
    (the wall–fluid contact law's current numbers, :class:`~cellshrink.physics.coupling.ContactLaw`,
    set at each rebuild), ``self_contact`` (the wall self-contact law,
    :class:`~cellshrink.physics.self_contact.SelfContactLaw`), ``numerics`` (the options resolved
    into numbers, :class:`~.numerics.Numerics`), the particle fields, the force fields (the outputs
    of the laws) with their kernel groups ``pair_out`` and ``fluid_terms``, and the
    scalars measured per step.
    """

    __slots__ = (
        "params", "targets", "numerics",
        # the wall mesh, and its parts as the wall kernels take them; the laws between particles
        "mesh", "wall_bonds", "hinges", "self_contact", "contact", "neighbours",
        # particles
        "n_fluid", "n_wall", "x", "v", "m", "rho", "is_wall", "drho", "rho_tmp",
        # forces: the laws' outputs, and the groups the pair kernels take
        "acc", "acc_sph", "fcontact", "kcontact", "fbond", "kt_wall", "fself", "fambient", "kbend", "normals",
        "forces", "wall_forces", "fluid_terms", "pair_out", "hinge_work", "dashpot_work", "bending_energy",
        # time, step and the transfer law
        "t", "step_count", "dt", "last_dt", "limiter", "limiter_counts", "h", "rebuilds", "pair_evaluations",
        "mass_delivered", "mass_initial", "turgor_filtered", "wall_held_until",
        # measured per step
        "turgor", "turgor_abs", "volume", "wall_area", "v_max", "a_max", "v_rms", "kinetic_energy", "finite",
    )

    # what a checkpoint holds (its keys), each the field of that name or, for those in HOMES, the
    # field of that name in the group named there
    ARRAYS = ("x", "v", "m", "rho", "acc", "drho", "fcontact", "kcontact", "fbond", "fself", "kt_wall", "normals",
              "l0", "area0", "x_ref", "limiter_counts", "turgor_filtered")
    SCALARS = ("t", "step_count", "dt", "h", "r0", "rc", "d_rep", "d_att", "skin", "turgor", "turgor_abs",
               "volume", "wall_area", "mass_delivered", "mass_initial", "rebuilds", "pair_evaluations",
               "v_max", "a_max", "v_rms", "kinetic_energy", "bending_energy")
    HOMES = {"l0": "mesh", "area0": "mesh", "x_ref": "neighbours", "skin": "neighbours",
             "r0": "contact", "rc": "contact", "d_rep": "contact", "d_att": "contact"}

    def __init__(self, params: ModelParams, targets: ResolvedState, layout: Layout):
        self.params = params
        self.targets = targets
        self.mesh = mesh = layout.mesh
        n_f, n_w = layout.n_fluid, layout.n_wall
        n = n_f + n_w
        self.n_fluid, self.n_wall = n_f, n_w
        self.h = params.resolution.smoothing_eta * layout.spacing
        self.numerics = resolve_numerics(params, targets, self.h)
        self.wall_bonds = WallBonds(mesh.bonds, mesh.l0, mesh.area0, mesh.inc_start, mesh.inc_bond, mesh.inc_other)
        self.hinges = Hinges(mesh.hinges, mesh.theta0, mesh.k_hinge, mesh.hinge_start, mesh.hinge_index,
                             mesh.hinge_slot)
        self.self_contact = SelfContactLaw(*mesh.self_contact, mesh.excl_start, mesh.excl_other)
        self.contact = ContactLaw(0.0, 0.0, 0.0, 0.0)  # set from the spacing and wall area at each rebuild
        self._particles(layout)
        self._forces(n_f, n_w)
        self.neighbours = Neighbours(NeighbourList(np.zeros(n + 1, np.int64), np.zeros(0, np.int64),
                                                   np.zeros(n_f, np.int64), np.zeros(0), np.zeros(0)),
                                     np.zeros((n, 3)))
        self.t = 0.0
        self.step_count = 0
        self.dt = 0.0
        self.last_dt = 0.0  # Δt of the step just taken
        self.limiter = ""
        self.limiter_counts = np.zeros(len(LIMITERS), dtype=np.int64)
        self.rebuilds = 0
        self.pair_evaluations = 0
        self.mass_delivered = 0.0
        self.wall_held_until = 0.0  # simulated time up to which the wall is held in place (§12.1 settle)
        self.mass_initial = fluid_mass(self.m, n_f)
        # two-stage low-pass filter of the turgor seen by the transfer law (docs/model.md D2)
        turgor_mode = self.numerics.turgor_mode
        self.turgor_filtered = np.array([targets.turgor, targets.turgor]) if turgor_mode else np.zeros(2)
        self.turgor = 0.0
        self.turgor_abs = 0.0
        self.volume = self.wall_area = 0.0
        self.v_max = self.a_max = self.v_rms = self.kinetic_energy = 0.0
        self.finite = True

    def _particles(self, layout: Layout) -> None:
        n_f = layout.n_fluid
        n = n_f + layout.n_wall
        self.x, self.m, self.rho = layout.x, layout.m, layout.rho
        self.v = np.zeros((n, 3))
        self.is_wall = np.zeros(n, dtype=np.uint8)
        self.is_wall[n_f:] = 1
        self.drho = np.zeros(n)
        self.rho_tmp = np.zeros(n_f)

    def _forces(self, n_f: int, n_w: int) -> None:
        n = n_f + n_w
        self.acc = np.zeros((n, 3))
        self.acc_sph = np.zeros((n, 3))
        self.fcontact = np.zeros((n, 3))
        self.kcontact = np.zeros(n)
        self.fbond = np.zeros((n_w, 3))  # bond, explicit dashpot and bending forces
        self.kt_wall = np.zeros(n_w)
        self.fself = np.zeros((n_w, 3))
        self.fambient = np.zeros((n_w, 3))  # the outside pressure's load (eq. A1), zero when p_a = 0
        self.kbend = np.zeros(n_w)
        self.normals = np.zeros((n_w, 3))
        # the force fields summed into the accelerations (physics.integrate.total_acceleration), in
        # this order: (N, 3) on every particle, then the wall-local (N_w, 3) ones
        self.forces = (self.fcontact,)
        self.wall_forces = (self.fbond, self.fself, self.fambient)
        self.fluid_terms = PressureTerms(np.zeros(n_f), np.zeros(n_f), np.zeros(n_f))  # P/ρ², 1/ρ, R (eq. F8)
        self.pair_out = PairForces(self.acc_sph, self.fcontact, self.kcontact, self.fself)
        self.hinge_work = bending_workspace(self.mesh.hinges.shape[0] if self.numerics.bending else 0)
        self.bending_energy = 0.0
        # the implicit dashpot's sweep order and scratch (D11), when it is on
        self.dashpot_work = dashpot_workspace(self.mesh.bonds, n_w) if self.numerics.implicit_dashpot else None

    # ------------------------------------------------------------------ views
    def pressures(self) -> np.ndarray:
        """SPH pressure of every fluid particle by the equation of state (eq. F3)."""
        law = self.numerics.pressure
        return eos_pressure(self.rho[:self.n_fluid], law.rho0, law.modulus)

    def snapshot(self) -> Snapshot:
        nf = self.n_fluid
        pressure = np.zeros(self.x.shape[0])
        pressure[:nf] = self.pressures()
        return Snapshot(
            time=self.t, step=self.step_count, positions=self.x.copy(), velocities=self.v.copy(),
            masses=self.m.copy(), densities=self.rho.copy(), pressures=pressure,
            types=self.is_wall.astype(np.int32), ids=np.arange(self.x.shape[0], dtype=np.int64),
            triangles=self.mesh.triangles + nf)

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
    def _home(self, name: str):
        """The object that holds the checkpoint quantity ``name`` (see :data:`HOMES`)."""
        return getattr(self, self.HOMES[name]) if name in self.HOMES else self

    def checkpoint(self) -> dict[str, np.ndarray]:
        """Every mutable quantity at full precision (arrays copied), for np.savez."""
        out = {name: np.array(getattr(self._home(name), name), copy=True) for name in self.ARRAYS}
        for name in self.SCALARS:
            out[name] = np.array(getattr(self._home(name), name))
        out["limiter"] = np.array(self.limiter)
        out["nominal"] = np.array(self.targets.nominal)
        out["start"] = np.array(self.targets.start)
        return out

    def load(self, data: dict) -> None:
        """Overwrite the mutable quantities with those of :meth:`checkpoint` (same layout)."""
        for name in self.ARRAYS:
            getattr(self._home(name), name)[...] = data[name]
        contact = {}
        for name in self.SCALARS:
            home = self._home(name)
            value = type(getattr(home, name))(data[name][()])
            if home is self.contact:
                contact[name] = value
            else:
                setattr(home, name, value)
        self.contact = self.contact._replace(**contact)
        self.limiter = str(data["limiter"])
        self.finite = True
