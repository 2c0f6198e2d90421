"""What a sweep prints: each state's closing line and the progress of the running states.

On a terminal the progress is a live table (rich): one row per running state with its step,
simulated time, each steady-state criterion's change over its tolerance and an estimated time
left; it fits an 80-column terminal. Anywhere else (a pipe, a SLURM log) it is plain lines: the
start and closing line of each state, and a progress line per running state every
``plain_every_s`` seconds (30 s; ``$CELLSHRINK_PROGRESS_S`` sets it, ``--verbose`` makes it 5 s).
``--quiet`` prints neither progress nor closing lines.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
import sys
import time
from typing import Any

from .cases import StateCase
from .progress import CRITERIA, StateProgress, format_distance, format_eta

QUIET, NORMAL, VERBOSE = -1, 0, 1
PLAIN_EVERY_S = 30.0
VERBOSE_EVERY_S = 5.0
REFRESH_S = 0.25  # the live table is redrawn at most this often


def _rate(value: float) -> str:
    """1.02e6 style (no '+' or leading zero in the exponent)."""
    try:
        mantissa, exponent = f"{float(value):.2e}".split("e")
        return f"{mantissa}e{int(exponent)}"
    except (TypeError, ValueError):
        return "nan"


def now_iso() -> str:
    """The local time with its offset, to the second (result and failure files)."""
    return _dt.datetime.now(_dt.timezone.utc).astimezone().isoformat(timespec="seconds")


def closing_line(case: StateCase, status: str, stats: dict[str, Any] | None = None, message: str = "") -> str:
    """The one-line summary of a state printed on the terminal and at the end of state.log."""
    head = case.label
    if status == "failed":
        return f"{head} FAILED: {message}"
    if status == "interrupted":
        return f"{head} interrupted{': ' + message if message else ''}"
    if status == "skipped":
        return f"{head} skipped ({message})"
    if status == "blocked":
        return f"{head} BLOCKED: {message}"
    s = stats or {}
    verdict = "converged" if status == "converged" else "NOT converged"
    return (f"{head} {verdict} in {s.get('steps', 0)} steps (sim {s.get('sim_time_s', 0.0):.1e} s), "
            f"dt {s.get('dt_s', 0.0):.2e} s [{s.get('dt_limiter', '?')}], "
            f"{_rate(s.get('particle_steps_per_s', float('nan')))} particle-steps/s"
            f"{_threads(s.get('threads'))}, {s.get('wall_time_s', 0.0):.1f} s wall{_layout(s.get('layout_time_s'))}")


def _layout(seconds: Any) -> str:
    """' + 208 s layout' where laying the state out took a second or more (a slow-route descent), else ''."""
    if not isinstance(seconds, (int, float)) or not math.isfinite(seconds) or seconds < 1.0:
        return ""
    return f" + {seconds:.0f} s layout"


def _threads(mean: Any) -> str:
    """' on 1 thread', ' on 1.37 threads' (a state granted more threads part-way), '' if unknown."""
    if not isinstance(mean, (int, float)) or not math.isfinite(mean) or mean <= 0:
        return ""
    if float(mean).is_integer():
        return f" on {int(mean)} thread{'s' if mean != 1 else ''}"
    return f" on {mean:.2f} threads"


def plain_interval(verbosity: int) -> float:
    """Seconds between plain progress lines of one state."""
    raw = os.environ.get("CELLSHRINK_PROGRESS_S", "").strip()
    if raw:
        try:
            return max(0.0, float(raw))
        except ValueError:
            pass
    return VERBOSE_EVERY_S if verbosity > NORMAL else PLAIN_EVERY_S


def _sim_time(t: float) -> str:
    return f"{t * 1e6:.2f} µs" if t < 1e-3 else f"{t * 1e3:.3f} ms"


class ProgressDisplay:
    """The live table on a terminal, plain lines otherwise (see the module docstring)."""

    def __init__(self, cases: list[StateCase], stream=None, tty: bool | None = None, verbosity: int = NORMAL,
                 plain_every_s: float | None = None):
        self.stream = stream or sys.stdout
        self.verbosity = verbosity
        self.cases = {c.index: c for c in cases}
        self.running: dict[int, StateProgress | None] = {}
        self.finished: set[int] = set()
        self.plain_every = plain_interval(verbosity) if plain_every_s is None else plain_every_s
        self.last_plain: dict[int, float] = {}
        self.live = None
        self.last_refresh = 0.0
        if tty is None:
            tty = self.stream.isatty() and os.environ.get("TERM", "") != "dumb"
        self.tty = tty and verbosity > QUIET
        if self.tty:
            self._start_live()

    def _start_live(self) -> None:
        from rich.console import Console
        from rich.live import Live

        self.console = Console(file=self.stream, force_terminal=True, highlight=False)
        self.live = Live(self._table(), console=self.console, auto_refresh=False, transient=True,
                         redirect_stdout=False, redirect_stderr=False)
        self.live.start()

    def update(self, kind: str, index: int, payload) -> None:
        """A report of a state: kind start (text), progress (StateProgress dict), done (text) or
        blocked (text; not shown: the command prints it as its error)."""
        if kind == "start":
            self.running[index] = None
        elif kind in ("done", "blocked"):
            self.running.pop(index, None)
            self.finished.add(index)
        elif kind == "progress":
            self.running[index] = StateProgress(**payload) if isinstance(payload, dict) else payload
        if self.verbosity <= QUIET or kind == "blocked":
            return
        if self.live is not None:
            if kind != "progress" and kind != "start":
                self.live.console.print(str(payload), markup=False)
            self._refresh(force=kind != "progress")
            return
        self._plain(kind, index, payload)

    def _plain(self, kind: str, index: int, payload) -> None:
        now = time.monotonic()
        if kind == "progress":
            if now - self.last_plain.get(index, now - self.plain_every - 1) < self.plain_every:
                return
            text = self.running[index].plain()
        else:
            text = str(payload)
        self.last_plain[index] = now
        print(text, file=self.stream, flush=True)

    def _refresh(self, force: bool = False) -> None:
        now = time.monotonic()
        if force or now - self.last_refresh >= REFRESH_S:
            self.last_refresh = now
            self.live.update(self._table(), refresh=True)

    def _table(self):
        """The live display: a title line, one row per running state, a one-line legend.

        Cells are rich Text objects (not markup strings): a line printed above the live area with
        markup off must not change how the table renders."""
        from rich.console import Group
        from rich.table import Table
        from rich.text import Text

        waiting = len(self.cases) - len(self.finished) - len(self.running)
        table = Table(box=None, padding=(0, 1), pad_edge=False, show_edge=False)
        table.add_column("state", no_wrap=True)
        table.add_column("step", justify="right", no_wrap=True)
        table.add_column("sim time", justify="right", no_wrap=True)
        for _, label in CRITERIA.values():
            table.add_column(label, justify="right", no_wrap=True)
        table.add_column("ETA", justify="right", no_wrap=True)
        for index in sorted(self.running):
            case, p = self.cases.get(index), self.running[index]
            name = f"{index:02d} x{case.nominal:.2f}" if case is not None else f"{index:02d}"
            if p is None:
                table.add_row(Text(name), Text("starting"), *[Text("")] * (len(CRITERIA) + 2))
                continue
            cells = []
            for key in CRITERIA:
                value = p.distances.get(key) if p.distances else None
                cells.append(Text("-") if value is None else
                             Text(format_distance(value), style="green" if value <= 1.0 else "yellow"))
            table.add_row(Text(name), Text(str(p.step)), Text(_sim_time(p.t)), *cells,
                          Text(format_eta(p.eta_s, p.past_estimate)))
        head = Text(f"{len(self.running)} running, {len(self.finished)} done, {waiting} waiting", no_wrap=True,
                    overflow="ellipsis")
        foot = Text("mass..v_rms: change/tolerance of the last window (<= 1: met); ETA: an estimate",
                    style="dim", no_wrap=True, overflow="ellipsis")
        return Group(head, table, foot)

    def message(self, text: str) -> None:
        """A summary line (stdout); not shown with --quiet."""
        if self.verbosity <= QUIET:
            return
        if self.live is not None:
            self.live.console.print(text, markup=False)
        else:
            print(text, file=self.stream, flush=True)

    def close(self) -> None:
        if self.live is not None:
            self.live.stop()
            self.live = None
