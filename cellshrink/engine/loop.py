"""Running one dryness state to its steady state (docs/model.md §3–§9).

:func:`run_state` reads like the method section: build the cell (§3) with its targets (§7),
step with kick–drift–kick and the adaptive Δt (§8) until a callback ends the run (the
steady-state test, a stop request, an error), check and measure the final state (§9), return a
:class:`StateResult`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Iterable

import numba
import numpy as np

from ..params import ModelParams
from .callbacks import (Callback, EscapeCheck, History, Run, ShepardReinit, SteadyState, check_contained,
                        shepard_applies)
from .integrator import new_state, restore_state, step
from .measure import measure
from .state import LIMITERS, CellState, Snapshot
from .targets import ResolvedState

HISTORY_EVERY = 20  # steps between samples of StateResult.history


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
    particles: dict = field(default_factory=dict, repr=False)  # what a drying-path successor starts from


def engine_callbacks(s: CellState, window: float) -> list[Callback]:
    """The callbacks every run has: escape check, Shepard re-initialisation, history, steady state."""
    n = s.params.numerics
    out: list[Callback] = [EscapeCheck(n.escape_check_every, n.intersection_check_every), History(HISTORY_EVERY),
                           SteadyState(s, window)]
    if shepard_applies(s):
        out.append(ShepardReinit(n.shepard_every))
    return out


def run_state(params: ModelParams, nominal: float, *, start: str | None = None, previous: dict | None = None,
              callbacks: Iterable[Callback] = (), resume: dict | None = None,
              max_steps: int | None = None, resolved: ResolvedState | None = None) -> StateResult:
    """Run one dryness state to its steady state.

    ``callbacks`` (progress, dumps, checkpoints, stop requests: see :mod:`.callbacks`) run beside
    the engine's own; ``resume`` continues from checkpoint arrays; ``previous`` holds the particles
    a drying-path state starts from (``start = "previous"``); ``max_steps`` overrides
    ``steady.max_steps``; ``resolved`` is the state as the sweep resolved it. Raises
    :class:`~.state.SimulationError` when the state fails.
    """
    params.validate()
    laid = time.perf_counter()
    s = (restore_state(params, resume, resolved) if resume is not None
         else new_state(params, nominal, start, previous, resolved))
    layout_time = time.perf_counter() - laid  # a slow-route state's descent is in it (§12.1)
    run = Run(s, s.targets.window)
    own = engine_callbacks(s, run.window)
    chain = sorted([*own, *callbacks], key=lambda cb: cb.order)
    if resume is not None:
        for cb in chain:
            cb.load(resume)
    run.checkpoint = lambda: {**s.checkpoint(), **{k: v for cb in chain for k, v in cb.to_arrays().items()}}
    hooks = [cb.before_forces for cb in chain if type(cb).before_forces is not Callback.before_forces]
    budget = max_steps if max_steps is not None else params.steady.max_steps
    wall0 = time.perf_counter()
    steps0, pairs0 = s.step_count, s.pair_evaluations
    run.threads.append((s.step_count, numba.get_num_threads()))
    for cb in chain:
        cb.before_loop(run)
    while s.step_count < budget:
        step(s, hooks)
        status = next((st for st in (cb.after_step(run) for cb in chain) if st is not None), None)
        if status is not None:
            run.status = status
            break
    for cb in chain:
        cb.after_loop(run)
    check_contained(s)
    wall_time = time.perf_counter() - wall0
    metrics = measure(s)
    metrics["turgor_window_pa"] = next(cb for cb in own if isinstance(cb, SteadyState)).window_turgor()
    stats = {**run_stats(s, run, wall_time, s.step_count - steps0, s.pair_evaluations - pairs0),
             "layout_time_s": layout_time}
    final = s.snapshot()
    for cb in chain:
        cb.on_final(final)
    history = next(cb for cb in own if isinstance(cb, History)).arrays()
    return StateResult(nominal=nominal, converged=run.status == "converged", status=run.status, metrics=metrics,
                       stats=stats, history=history, final=final, bonds=s.mesh.bonds + s.n_fluid,
                       particles=s.particles())


def run_stats(s: CellState, run: Run, wall_time: float, steps: int, pairs: int) -> dict:
    """Run statistics of the state (steps, Δt and its limiters, speed, sizes, last steady-state test)."""
    n = s.x.shape[0]
    return {
        "status": run.status,
        "steps": s.step_count,
        "sim_time_s": s.t,
        "wall_time_s": wall_time,
        "particle_steps_per_s": n * steps / wall_time if wall_time > 0 else math.nan,
        "pair_evaluations_per_s": pairs / wall_time if wall_time > 0 else math.nan,
        "threads": run.thread_mean(s.step_count),
        "mean_neighbours": float(s.neighbours.list.start[-1]) / n,
        "dt_s": s.dt,
        "dt_limiter": s.limiter,
        "dt_limiter_share": {name: float(c) / max(s.step_count, 1) for name, c in zip(LIMITERS, s.limiter_counts)},
        "dashpot_number": s.numerics.wall_damping * s.dt / s.m[s.n_fluid],  # γΔt/m_w of the implicit dashpot (D11)
        "rebuilds": s.rebuilds,
        "n_fluid": s.n_fluid,
        "n_wall": s.n_wall,
        "window_s": run.window,
        "transfer_time_s": s.targets.tau_eff,
        "h_m": s.h,
        "start": s.targets.start,
        **{f"change_{k}": v for k, v in run.changes.items()},
    }

