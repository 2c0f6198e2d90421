"""What a running state reports: step, simulated time, how far each steady-state criterion still
is, and an estimate of the time left.

The engine's steady-state test (docs/model.md §8) compares the means of the last two windows of
simulated time; ``run.changes`` holds its relative changes and ``params.steady`` the tolerances.
A criterion's *distance* is change / tolerance: at or below 1 it is met.

The estimate of the time left is the one ``cellshrink validate`` prints, turned into wall time:
a state is expected to need about ``min_windows + 1`` windows of simulated time
(:func:`estimated_sim_time`, which the step estimate of :mod:`cellshrink.plan` uses too); the wall
time per simulated second so far gives the rest. It is an estimate: a state that has not settled by then needs more windows (the ETA is then
unknown, shown as "?"), and ``steady.max_steps`` caps the run.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass


def estimated_sim_time(steady, window: float) -> float:
    """Simulated time a state is expected to need: ``min_windows + 1`` steady-state windows (the
    first windows fill the comparison, then one more to agree). Used for the step estimate of
    ``cellshrink validate`` and the ETA of the progress display."""
    return (steady.min_windows + 1) * window


#: steady-state criteria: key of run.changes -> (tolerance attribute of params.steady, short label)
CRITERIA = {
    "mass": ("tol_mass", "mass"),
    "volume": ("tol_volume", "vol"),
    "pressure": ("tol_pressure", "turg"),
    "target": ("tol_target", "tgt"),
    "v_rms": ("v_rms_tol_m_s", "v_rms"),
}


@dataclass
class StateProgress:
    """One progress report of a running state (sent from a worker to the display)."""

    index: int
    label: str
    step: int
    t: float  # simulated time [s]
    dt: float
    limiter: str
    turgor: float
    volume: float
    v_rms: float
    distances: dict[str, float] | None  # criterion -> change / tolerance; None before the second window
    windows: int  # window tests so far in this invocation
    eta_s: float | None  # estimated wall seconds left; None if unknown
    past_estimate: bool  # simulated time beyond the estimate (more windows needed)

    def to_dict(self) -> dict:
        return asdict(self)

    def plain(self) -> str:
        """The progress line of logs and non-terminal output (SLURM)."""
        if self.distances:
            crit = " ".join(f"{k} {format_distance(v)}" for k, v in self.distances.items())
            crit = f" | change/tol {crit}"
        else:
            crit = " | change/tol: after the 2nd window"
        return (f"{self.label} step {self.step} t {self.t:.4e} s dt {self.dt:.3e} s [{self.limiter}]{crit} "
                f"| ETA {format_eta(self.eta_s, self.past_estimate)} (estimate)")


def distances(changes: dict[str, float], steady) -> dict[str, float] | None:
    """change / tolerance for each criterion of the last steady-state test (None before one)."""
    if not changes:
        return None
    out = {}
    for key, (attr, _) in CRITERIA.items():
        tol = float(getattr(steady, attr))
        value = float(changes.get(key, math.nan))
        out[key] = value / tol if tol > 0 else math.inf
    return out


def format_distance(value: float) -> str:
    """Four characters or fewer: 0.31, 1.2, 12, 340, >999."""
    if not math.isfinite(value):
        return "inf" if value > 0 else "-"
    if value < 0.995:
        return f"{value:.2f}"
    if value < 9.95:
        return f"{value:.1f}"
    return f"{value:.0f}" if value < 999.5 else ">999"


def format_eta(seconds: float | None, past_estimate: bool = False) -> str:
    """``~45 s``, ``~3 min``, ``~1.2 h``; ``?`` when unknown."""
    if seconds is None or not math.isfinite(seconds):
        return "?" if past_estimate else "..."
    if seconds < 90:
        return f"~{seconds:.0f} s"
    if seconds < 5400:
        return f"~{seconds / 60:.0f} min"
    return f"~{seconds / 3600:.1f} h"


class ProgressTracker:
    """Builds :class:`StateProgress` reports for one state's run in this invocation."""

    def __init__(self, index: int, label: str, params):
        self.index, self.label = index, label
        self.steady = params.steady
        self.max_steps = params.steady.max_steps
        self.first: tuple[float, float, int] | None = None  # (wall, sim time, step) at the first report
        self.windows = 0
        self.last_changes: dict | None = None

    def report(self, s, run) -> StateProgress:
        now = time.monotonic()
        if self.first is None:
            self.first = (now, float(s.t), int(s.step_count))
        if run.changes and run.changes is not self.last_changes:
            self.windows += 1
            self.last_changes = run.changes
        t_est = estimated_sim_time(self.steady, run.window)
        eta, past = self._eta(now, float(s.t), int(s.step_count), t_est)
        return StateProgress(self.index, self.label, int(s.step_count), float(s.t), float(s.dt), str(s.limiter),
                             float(s.turgor), float(s.volume), float(s.v_rms),
                             distances(run.changes, self.steady), self.windows, eta, past)

    def _eta(self, now: float, t: float, step: int, t_est: float) -> tuple[float | None, bool]:
        wall0, t0, step0 = self.first
        elapsed = now - wall0
        if elapsed <= 0.0 or t <= t0 or step <= step0:
            return None, t >= t_est
        by_steps = (self.max_steps - step) * elapsed / (step - step0)  # the step budget: an upper bound
        if t >= t_est:
            return None, True
        by_time = (t_est - t) * elapsed / (t - t0)
        return min(by_time, by_steps), False
