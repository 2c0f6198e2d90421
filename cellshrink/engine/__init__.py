"""The cell engine: lay a dryness state out, step it to a steady state, measure it.

Modules, in the order a run uses them: :mod:`.targets` (a state resolved once: its targets,
start, options, time scales), :mod:`.timescales` (the transfer and window times it uses),
:mod:`.layout` (particles at the start), :mod:`.numerics` (the options resolved into numbers),
:mod:`.state` (all fields of a run, checkpoints, snapshots), :mod:`.rhs` (neighbour list, density
rate, forces), :mod:`.timestep` (Δt), :mod:`.integrator` (kick–drift–kick, transfer, set-up),
:mod:`.callbacks` (steady state, escape check, history, progress, dumps, checkpoints),
:mod:`.measure` (metrics) and :mod:`.loop` (:func:`run_state`).
"""

from .callbacks import Callback, Checkpoint, Dump, Progress, Run, Stop, Threads, density_hooks
from .integrator import new_state, restore_state, step
from .layout import fluid_particle_count
from .loop import StateResult, run_state
from .state import CellState, SimulationError, Snapshot
from .targets import ResolvedState, resolve_state

__all__ = ["Callback", "Checkpoint", "Dump", "Progress", "Run", "Stop", "Threads", "density_hooks", "new_state",
           "restore_state", "step",
           "fluid_particle_count", "StateResult", "run_state", "CellState", "SimulationError", "Snapshot",
           "ResolvedState", "resolve_state"]
