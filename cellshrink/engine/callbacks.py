"""Per-run concerns as callback objects that the run loop calls (docs/model.md §8).

The loop (:mod:`.loop`) knows nothing of checkpoints, dumps, progress or steady-state windows:
each is a :class:`Callback`. Callbacks run in the order of their ``order`` attribute (stable for
equal values); after each step the first one that returns a status ends the run with it.

Hooks (all optional):
  ``before_loop(run)``      once, before the first step;
  ``before_forces(state)``  mid-step, after the density and mass updates (Shepard, F6);
  ``after_step(run)``       after every step; return a status string to stop;
  ``after_loop(run)``       once the loop has ended (``run.status`` is set);
  ``on_final(snapshot)``    with the final particles, after the measurement;
  ``to_arrays()`` / ``load(data)``  what a checkpoint must hold to resume the callback exactly.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numba
import numpy as np

from ..physics.containment import outside_indices
from ..physics.fluid import shepard_density
from ..physics.intersection import wall_self_intersections
from ..physics.transfer import fluid_mass
from .measure import interior_indices
from .state import CellState, Snapshot


@dataclass
class Run:
    """What the callbacks of one run share: the state, the steady-state window and its last test."""

    state: CellState
    window: float  # length of the steady-state window [s]
    changes: dict[str, float] = field(default_factory=dict)  # last steady-state test (relative changes)
    status: str = "max_steps"
    checkpoint: Callable[[], dict] = dict  # all arrays a resume needs (state and callbacks)
    threads: list[tuple[int, int]] = field(default_factory=list)  # (step, numba threads from then on)

    def thread_mean(self, last_step: int) -> float:
        """The numba thread count averaged over the steps of this run (a resource figure: the
        results do not depend on it, §8)."""
        if not self.threads:
            return math.nan
        marks = [*self.threads, (last_step, 0)]
        steps = last_step - marks[0][0]
        if steps <= 0:
            return float(marks[0][1])
        return sum(n * (nxt - at) for (at, n), (nxt, _) in zip(marks, marks[1:])) / steps


class Callback:
    order = 50

    def before_loop(self, run: Run) -> None:
        pass

    def before_forces(self, s: CellState) -> None:
        pass

    def after_step(self, run: Run) -> str | None:
        return None

    def after_loop(self, run: Run) -> None:
        pass

    def on_final(self, snapshot: Snapshot) -> None:
        pass

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {}

    def load(self, data: dict) -> None:
        pass


def fluid_outside(s: CellState) -> np.ndarray:
    """Indices of fluid particles outside the wall surface (§10.8)."""
    nf = s.n_fluid
    wall = s.x[nf:]
    return outside_indices(s.x[:nf], wall, s.mesh.triangles, wall.mean(axis=0))


def check_contained(s: CellState, fluid: bool = True, wall: bool = True) -> None:
    """Raise the state's SimulationError if (``fluid``) any fluid particle is outside the wall
    (§10.8), or (``wall``) two wall triangles cross (§11.5)."""
    if fluid:
        out = fluid_outside(s)
        if out.size:
            raise s.error(f"{out.size} fluid particle(s) outside the wall (first id {int(out[0])})")
    if not wall:
        return
    crossing = wall_self_intersections(s.x[s.n_fluid:], s.mesh.triangles)
    if not crossing.ok:
        a, b = crossing.pair
        raise s.error(f"the wall crosses itself: {crossing.count} pair(s) of wall triangles intersect "
                      f"(first: triangles {a} and {b})")


class EscapeCheck(Callback):
    """Stop with an error when fields are non-finite (every step), fluid is outside the wall (every
    ``every`` steps) or the wall crosses itself (every ``wall_every`` steps)."""

    order = 0

    def __init__(self, every: int, wall_every: int):
        self.every = every
        self.wall_every = wall_every

    def after_step(self, run: Run) -> None:
        s = run.state
        if not s.finite:
            raise s.error("non-finite velocity or acceleration")
        fluid, wall = s.step_count % self.every == 0, s.step_count % self.wall_every == 0
        if fluid or wall:
            check_contained(s, fluid, wall)


class ShepardReinit(Callback):
    """Shepard re-normalisation of the density every ``every`` steps (eq. F6), before the forces."""

    def __init__(self, every: int):
        self.every = every

    def before_forces(self, s: CellState) -> None:
        if s.step_count % self.every == 0:
            nf = s.n_fluid
            nl = s.neighbours.list
            shepard_density(s.x, s.m, s.rho, nf, nl.start, nl.nbr, nl.fend, s.h, s.numerics.kernel, s.rho_tmp)
            s.rho[:nf] = s.rho_tmp


def shepard_applies(s: CellState) -> bool:
    """Whether the state re-normalises its density (eq. F6): always with ``"shepard"``; with
    ``"shepard_above_rest"`` only where its spherical estimate is not a compressed sphere (below the
    wall's rest size the fluid is under tension, and the re-normalised fluid opens cavities, §11.3):
    resolved with the state (:attr:`~.targets.ResolvedState.shepard`)."""
    return s.targets.shepard


def density_hooks(s: CellState) -> list:
    """The ``before_forces`` hooks of the state's density correction, for stepping it by hand
    (:func:`~.integrator.step`) the way :func:`~.loop.run_state` does."""
    return [ShepardReinit(s.params.numerics.shepard_every).before_forces] if shepard_applies(s) else []


class History(Callback):
    """Time series of a run sampled every ``every`` steps: time, turgor (wall load), interior SPH
    pressure, enclosed volume, fluid mass, v_rms, Δt and its limiter.

    The interior particles (≥ 2.5 h from the wall, §7) are found again every ``interior_every``
    steps (a brute-force distance pass); in between their current pressures are averaged.
    """

    order = 10
    KEYS = ("t", "turgor", "pressure_interior", "volume", "mass", "v_rms", "dt", "limiter")

    def __init__(self, every: int = 20, interior_every: int = 500):
        self.every = every
        self.interior_every = interior_every
        self.series: dict[str, list] = {k: [] for k in self.KEYS}
        self._interior: np.ndarray | None = None
        self._interior_step = -1

    def _interior_pressure(self, s: CellState) -> float:
        if self._interior is None or s.step_count - self._interior_step >= self.interior_every:
            self._interior = interior_indices(s)
            self._interior_step = s.step_count
        if self._interior.size == 0:
            return float("nan")
        return float(s.pressures()[self._interior].mean())

    def after_step(self, run: Run) -> None:
        s = run.state
        if s.step_count % self.every:
            return
        values = (s.t, s.turgor, self._interior_pressure(s), s.volume, fluid_mass(s.m, s.n_fluid), s.v_rms,
                  s.dt, s.limiter)
        for key, value in zip(self.KEYS, values):
            self.series[key].append(value)

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.series.items()}

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The samples so far, so that a resumed run's history covers the whole run."""
        out = {f"hist_{k}": np.asarray(v, dtype=float) for k, v in self.series.items() if k != "limiter"}
        out["hist_limiter"] = np.asarray(self.series["limiter"], dtype=str)
        return out

    def load(self, data: dict) -> None:
        if "hist_t" not in data:  # a checkpoint written before the history was checkpointed
            return
        for key in self.KEYS:
            values = np.asarray(data[f"hist_{key}"])
            self.series[key] = [str(v) for v in values] if key == "limiter" else [float(v) for v in values]


class Progress(Callback):
    """Calls ``report(state, run)`` every ``every`` steps."""

    order = 20

    def __init__(self, report: Callable[[CellState, Run], None], every: int = 200):
        self.report = report
        self.every = every

    def after_step(self, run: Run) -> None:
        if run.state.step_count % self.every == 0:
            self.report(run.state, run)


class Dump(Callback):
    """Passes a :class:`Snapshot` to ``write`` every ``every`` steps and with the final particles."""

    order = 30

    def __init__(self, write: Callable[[Snapshot], None], every: int):
        self.write = write
        self.every = every

    def after_step(self, run: Run) -> None:
        if self.every and run.state.step_count % self.every == 0:
            self.write(run.state.snapshot())

    def on_final(self, snapshot: Snapshot) -> None:
        self.write(snapshot)


class SteadyState(Callback):
    """The steady-state test of §8 over windows of simulated time.

    Accumulates time-weighted sums of fluid mass, enclosed volume, turgor and v_rms over parts of
    length window/k (k = ``steady.tests_per_window``). Each time a part closes, the mean over the
    trailing window (the last k parts) is recorded; once ``min_windows`` windows have passed, it is
    compared with the mean over the window before it (k parts earlier), and the test returns
    'converged' when every change is within its tolerance. k = 1 is the test at the ends of
    back-to-back windows; a larger k applies the same criterion (two consecutive windows of length
    ``window`` that agree) at a finer spacing in time, so a state stops within window/k of the
    moment its windows first agree rather than within a whole window.
    """

    order = 40

    def __init__(self, s: CellState, window: float):
        self.steady = s.params.steady
        self.tol = s.targets.tolerances
        self.turgor_target = s.targets.turgor
        self.turgor_mode = s.targets.mode == "turgor"
        self.p_ref = self.tol.pressure_scale
        self.window = window
        self.parts_per_window = int(self.steady.tests_per_window)
        self.part = window / self.parts_per_window
        self.start = 0.0
        self.sums = np.zeros(5)  # dt-weighted sums of the open part: mass, volume, turgor, v_rms; then total dt
        self.parts: list[np.ndarray] = []  # sums of the closed parts (the last 2k are kept)
        self.means: list[np.ndarray] = []  # trailing-window means, one per closed part from the k-th on

    def after_step(self, run: Run) -> str | None:
        s = run.state
        dt = s.last_dt
        self.sums += np.array([fluid_mass(s.m, s.n_fluid) * dt, s.volume * dt, s.turgor * dt, s.v_rms * dt, dt])
        if s.t - self.start < self.part:
            return None
        k = self.parts_per_window
        self.parts.append(self.sums.copy())
        del self.parts[:-2 * k]
        self.sums[:] = 0.0
        self.start = s.t
        if len(self.parts) < k:
            return None
        window = self.parts[-k].copy()
        for part in self.parts[len(self.parts) - k + 1:]:
            window += part
        self.means.append(window[:4] / window[4])
        converged, changes = self.test()
        if changes:
            run.changes = changes
        return "converged" if converged else None

    def test(self) -> tuple[bool, dict[str, float]]:
        """Compare the trailing window's means with those of the window before it."""
        st = self.steady
        k = self.parts_per_window
        if len(self.means) < k * (max(st.min_windows, 2) - 1) + 1:  # the first mean closes window 1
            return False, {}
        (m1, v1, p1, _), (m2, v2, p2, u2) = self.means[-1 - k], self.means[-1]
        changes = {
            "mass": abs(m2 - m1) / m2,
            "volume": abs(v2 - v1) / v2,
            "pressure": abs(p2 - p1) / self.p_ref,
            "target": abs(p2 - self.turgor_target) / self.p_ref if self.turgor_mode else 0.0,
            "v_rms": u2,
        }
        tol = self.tol
        ok = (changes["mass"] < tol.mass and changes["volume"] < tol.volume
              and changes["pressure"] < tol.pressure and changes["target"] < tol.target
              and changes["v_rms"] < tol.v_rms)
        return ok, changes

    def window_turgor(self) -> float:
        """The turgor averaged (time-weighted) over the last whole window; NaN before one."""
        return float(self.means[-1][2]) if self.means else math.nan

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {"win_start": np.array(self.start), "win_sums": self.sums.copy(),
                "win_parts": np.array(self.parts, dtype=float).reshape(-1, 5),
                "win_k": np.array(self.parts_per_window),
                "win_means": np.array(self.means, dtype=float).reshape(-1, 4)}

    def load(self, data: dict) -> None:
        """Restore the test; a checkpoint written with another part length (or before parts were
        stored) restarts the windows from the checkpoint's time: the resumed state then needs
        ``min_windows`` more windows, but never compares windows of different lengths."""
        same = "win_parts" in data and int(data["win_k"]) == self.parts_per_window
        old = "win_parts" not in data and self.parts_per_window == 1  # back-to-back windows, stored before parts
        if not (same or old):
            self.start = float(data["t"]) if "t" in data else float(data["win_start"])
            self.sums[:] = 0.0
            self.parts, self.means = [], []
            return
        self.start = float(data["win_start"])
        self.sums = np.array(data["win_sums"], dtype=float)
        self.parts = [row.copy() for row in np.asarray(data.get("win_parts", np.zeros((0, 5))), dtype=float)]
        self.means = [row.copy() for row in np.asarray(data["win_means"], dtype=float)]


class Stop(Callback):
    """Ends the run with status 'interrupted' when ``should_stop()`` turns true."""

    order = 60

    def __init__(self, should_stop: Callable[[], bool]):
        self.should_stop = should_stop

    def after_step(self, run: Run) -> str | None:
        return "interrupted" if self.should_stop() else None


class Threads(Callback):
    """Sets the numba threads of the run to ``wanted()`` (capped at numba's pool) before the first
    step and every ``every`` steps, and records each change in ``run.threads``. A pool gives a
    running state the threads of workers that have nothing left to run (docs/model.md §12); the
    results do not depend on the thread count (§8), only the speed."""

    order = 65

    def __init__(self, wanted: Callable[[], int], every: int = 100):
        self.wanted = wanted
        self.every = every

    def before_loop(self, run: Run) -> None:
        self._apply(run)

    def after_step(self, run: Run) -> None:
        if run.state.step_count % self.every == 0:
            self._apply(run)

    def _apply(self, run: Run) -> None:
        n = max(1, min(int(self.wanted()), numba.config.NUMBA_NUM_THREADS))
        if n != numba.get_num_threads():
            numba.set_num_threads(n)
            run.threads.append((run.state.step_count, n))


class Checkpoint(Callback):
    """Passes the run's checkpoint arrays to ``write`` every ``every_s`` seconds of wall time
    (0: never) and when the run is interrupted."""

    order = 70

    def __init__(self, write: Callable[[dict], None], every_s: float):
        self.write = write
        self.every_s = every_s
        self.last = 0.0

    def before_loop(self, run: Run) -> None:
        self.last = time.perf_counter()

    def after_step(self, run: Run) -> None:
        if self.every_s > 0.0 and time.perf_counter() - self.last >= self.every_s:
            self.write(run.checkpoint())
            self.last = time.perf_counter()

    def after_loop(self, run: Run) -> None:
        if run.status == "interrupted":
            self.write(run.checkpoint())
