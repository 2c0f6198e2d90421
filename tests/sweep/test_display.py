"""What a running sweep shows: the live table fits 80 columns, plain lines otherwise, the ETA."""

from __future__ import annotations

import io
import math
from types import SimpleNamespace

import pytest

from cellshrink.config import resolve_data
from cellshrink.sweep.cases import expand_states
from cellshrink.sweep.display import ProgressDisplay
from cellshrink.sweep.progress import ProgressTracker, StateProgress, distances, format_distance, format_eta

CONFIG = resolve_data({"food": "apple", "resolution": {"wall_subdivisions": 2},
                       "sweep": {"states": [1.0, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1]}}, "t.toml")


def progress(index: int, step: int = 123456, eta: float | None = 4000.0) -> dict:
    return StateProgress(index, f"state {index:02d}", step, 6.152e-4, 3.1e-8, "contact", 1.0e5, 5e-13, 0.2,
                         {"mass": 0.31, "volume": 12.3, "pressure": 1234.0, "target": 0.999, "v_rms": math.inf},
                         4, eta, False).to_dict()


def test_live_table_fits_80_columns():
    from rich.console import Console

    stream = io.StringIO()
    display = ProgressDisplay(expand_states(CONFIG), stream=stream, tty=False)
    for i in range(10):
        display.running[i] = StateProgress(**progress(i, step=10**6 - i, eta=None if i % 2 else 7200.0))
    console = Console(file=io.StringIO(), width=80, record=True, color_system=None)
    console.print(display._table())
    lines = console.export_text().splitlines()
    assert len(lines) == 10 + 3  # title, header, 10 rows, legend: nothing wrapped
    assert all(len(line) <= 80 for line in lines), max(lines, key=len)
    assert lines[0].startswith("10 running, 0 done, 0 waiting")
    assert lines[2].split()[:3] == ["00", "x1.00", "1000000"] and ">999" in lines[2] and "~2.0 h" in lines[2]


def test_plain_lines_every_interval():
    stream = io.StringIO()
    display = ProgressDisplay(expand_states(CONFIG)[:2], stream=stream, tty=False, plain_every_s=3600.0)
    display.update("start", 0, "state 00 x=1.00 started (fresh start)")
    display.update("progress", 0, progress(0))  # within the interval after the start line: not printed
    display.update("done", 0, "state 00 x=1.00 converged in ...")
    assert len(stream.getvalue().splitlines()) == 2
    stream = io.StringIO()
    display = ProgressDisplay(expand_states(CONFIG)[:2], stream=stream, tty=False, plain_every_s=0.0)
    display.update("start", 0, "state 00 x=1.00 started (fresh start)")
    display.update("progress", 0, progress(0))
    display.update("done", 0, "state 00 x=1.00 converged in ...")
    lines = stream.getvalue().splitlines()
    assert lines[0].endswith("started (fresh start)") and lines[-1].endswith("converged in ...")
    assert len(lines) == 3 and "\x1b" not in stream.getvalue()
    assert "change/tol mass 0.31 volume 12 pressure >999 target 1.0 v_rms inf" in lines[1]
    assert lines[1].endswith("| ETA ~67 min (estimate)")


def test_quiet_display_prints_nothing():
    stream = io.StringIO()
    display = ProgressDisplay(expand_states(CONFIG)[:1], stream=stream, tty=True, verbosity=-1)
    display.update("start", 0, "x")
    display.update("progress", 0, progress(0))
    display.message("summary")
    display.close()
    assert stream.getvalue() == ""


@pytest.mark.parametrize("value, text", [(0.3149, "0.31"), (0.996, "1.0"), (9.99, "10"), (12.3, "12"),
                                         (999.4, "999"), (1000.0, ">999"), (math.inf, "inf")])
def test_format_distance(value, text):
    assert format_distance(value) == text


def test_format_eta():
    assert format_eta(None) == "..." and format_eta(None, True) == "?"
    assert format_eta(45) == "~45 s" and format_eta(600) == "~10 min" and format_eta(9000) == "~2.5 h"


def test_distances_are_change_over_tolerance():
    steady = CONFIG.params.steady
    d = distances({"mass": steady.tol_mass / 2, "volume": 3 * steady.tol_volume, "pressure": 0.0,
                   "target": steady.tol_target, "v_rms": steady.v_rms_tol_m_s * 10}, steady)
    assert d == pytest.approx({"mass": 0.5, "volume": 3.0, "pressure": 0.0, "target": 1.0, "v_rms": 10.0})
    assert distances({}, steady) is None


def test_eta_from_simulated_time_against_the_estimate(monkeypatch):
    """ETA = (estimated simulated time - t) / (simulated time per wall second so far), capped by the
    step budget; unknown ('?') once past the estimate."""
    from cellshrink.sweep.progress import estimated_sim_time
    from cellshrink.sweep import progress as mod

    tracker = ProgressTracker(0, "state 00", CONFIG.params)
    window = 1e-5
    t_est = estimated_sim_time(CONFIG.params.steady, window)
    clock = iter([100.0, 110.0, 200.0])
    monkeypatch.setattr(mod.time, "monotonic", lambda: next(clock))
    run = SimpleNamespace(changes={}, window=window)
    state = lambda t, step: SimpleNamespace(t=t, step_count=step, dt=1e-8, limiter="contact", turgor=1.0,  # noqa: E731
                                            volume=1.0, v_rms=1.0)
    first = tracker.report(state(0.1 * t_est, 100), run)
    assert first.eta_s is None and not first.past_estimate
    second = tracker.report(state(0.2 * t_est, 200), run)  # 0.1 t_est per 10 s: 0.8 t_est left
    assert second.eta_s == pytest.approx(80.0)
    third = tracker.report(state(1.1 * t_est, 300), run)
    assert third.eta_s is None and third.past_estimate and format_eta(third.eta_s, third.past_estimate) == "?"
