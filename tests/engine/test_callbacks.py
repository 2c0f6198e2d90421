"""The run loop's callbacks (docs/model.md §8): the steady-state test, the escape check, history,
and the order in which the loop asks them, on synthetic states and on a tiny cell."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from cellshrink import engine
from cellshrink.engine.callbacks import Callback, EscapeCheck, History, Run, SteadyState
from cellshrink.engine.state import SimulationError
from cellshrink.engine.targets import Tolerances
from cellshrink.params import ModelParams

PARAMS = ModelParams.for_food("apple")
W = 9.95e-6  # window length: 100 steps of 0.1 µs close it (their sum is a hair below 10 µs)


def _fake_state(turgor_target=200e3, mode="turgor"):
    st = PARAMS.steady
    tolerances = Tolerances(st.tol_mass, st.tol_volume, st.tol_pressure, st.tol_target, st.v_rms_tol_m_s,
                            max(abs(turgor_target), 10e3))
    targets = SimpleNamespace(turgor=turgor_target, mode=mode, tolerances=tolerances)
    s = SimpleNamespace(params=PARAMS, targets=targets,
                        m=np.ones(4), n_fluid=4, volume=1.0, turgor=turgor_target, v_rms=0.01, t=0.0, last_dt=0.0)
    return s


def _advance(steady, s, run, dt, steps, **fields):
    status = None
    for _ in range(steps):
        for k, v in fields.items():
            setattr(s, k, v(s.t) if callable(v) else v)
        s.t += dt
        s.last_dt = dt
        status = steady.after_step(run) or status
    return status


def test_steady_state_needs_two_windows_within_tolerance():
    s = _fake_state()
    steady = SteadyState(s, window=W)
    run = Run(s, W)
    # first window: no verdict yet (min_windows = 2)
    assert _advance(steady, s, run, 1e-7, 100) is None
    assert len(steady.means) == 1 and run.changes == {}
    # second window identical: converged, every change 0 but v_rms
    assert _advance(steady, s, run, 1e-7, 100) == "converged"
    assert run.changes["mass"] == run.changes["volume"] == run.changes["pressure"] == 0.0
    assert run.changes["target"] == pytest.approx(0.0, abs=1e-12)
    assert run.changes["v_rms"] == pytest.approx(0.01, rel=1e-12)


@pytest.mark.parametrize("field,value,key", [("volume", 1.001, "volume"), ("turgor", 202e3, "pressure"),
                                             ("v_rms", 0.06, "v_rms")])
def test_steady_state_rejects_each_criterion(field, value, key):
    s = _fake_state()
    steady = SteadyState(s, window=W)
    run = Run(s, W)
    _advance(steady, s, run, 1e-7, 100)
    assert _advance(steady, s, run, 1e-7, 100, **{field: value}) is None
    tol = {"volume": PARAMS.steady.tol_volume, "pressure": PARAMS.steady.tol_pressure,
           "v_rms": PARAMS.steady.v_rms_tol_m_s}[key]
    assert run.changes[key] >= tol


def test_steady_state_turgor_target_and_time_weighting():
    s = _fake_state(turgor_target=100e3)
    steady = SteadyState(s, window=W)
    run = Run(s, W)
    # the mean is time weighted: 1 µs at 110 kPa and 9 µs at 100 kPa average to 101 kPa
    _advance(steady, s, run, 1e-7, 10, turgor=110e3)
    _advance(steady, s, run, 1e-7, 90, turgor=100e3)
    assert steady.means[0][2] == pytest.approx(101e3, rel=1e-9)
    _advance(steady, s, run, 1e-7, 100, turgor=101e3)
    assert run.changes["target"] == pytest.approx(0.01, rel=1e-9)  # 1 kPa of 100 kPa
    assert run.changes["target"] > PARAMS.steady.tol_target
    # moisture mode: the turgor is an output, not a target
    m = _fake_state(turgor_target=100e3, mode="moisture")
    steady_m = SteadyState(m, window=W)
    run_m = Run(m, W)
    _advance(steady_m, m, run_m, 1e-7, 100, turgor=101e3)
    assert _advance(steady_m, m, run_m, 1e-7, 100, turgor=101e3) == "converged"


def test_steady_state_checkpoint_round_trip():
    s = _fake_state()
    steady = SteadyState(s, window=W)
    _advance(steady, s, Run(s, W), 1e-7, 150, volume=lambda t: 1.0 + t)
    other = SteadyState(s, window=W)
    other.load(steady.to_arrays())
    assert other.start == steady.start and np.array_equal(other.sums, steady.sums)
    assert [list(m) for m in other.means] == [list(m) for m in steady.means]
    assert [list(p) for p in other.parts] == [list(p) for p in steady.parts] and len(steady.parts) == 6


def _tested_every(k):
    s = _fake_state()
    s.params = PARAMS.replace(steady={"tests_per_window": k})
    return s, SteadyState(s, window=W)


@pytest.mark.parametrize("k,stop_step", [(1, 400), (4, 325)])
def test_steady_state_tested_on_trailing_windows(k, stop_step):
    # the volume settles 1.25 windows in: back-to-back windows (k = 1) first agree at 4 windows;
    # tested every quarter window, the two trailing windows agree once the earlier one starts
    # after the transient, at 3.25 windows
    s, steady = _tested_every(k)
    run = Run(s, W)
    volume = lambda t: 1.01 if t < 1.25 * W else 1.0  # noqa: E731
    status, step = None, 0
    while status is None and step < 1000:
        status = _advance(steady, s, run, 1e-7, 1, volume=volume)
        step += 1
    assert status == "converged" and step == stop_step
    assert len(steady.parts) == 2 * k  # only the two trailing windows' parts are kept


def test_steady_state_quarter_parts_give_the_window_means():
    # the trailing-window mean is the time-weighted mean over its k parts, so a test every quarter
    # window sees the same window means at the window ends as the test at k = 1
    ramp = lambda t: 1.0 + 1e3 * t  # noqa: E731
    s1, one = _tested_every(1)
    s4, four = _tested_every(4)
    for s, steady in ((s1, one), (s4, four)):
        _advance(steady, s, Run(s, W), 1e-7, 300, volume=ramp)
    assert len(one.means) == 3 and len(four.means) == 9
    for i in range(3):
        assert four.means[4 * i][1] == pytest.approx(one.means[i][1], rel=1e-12)


def test_steady_state_resumes_checkpoints_of_other_part_lengths():
    s, quarter = _tested_every(4)
    _advance(quarter, s, Run(s, W), 1e-7, 150, volume=1.0)
    data = {**quarter.to_arrays(), "t": np.array(s.t)}
    # the same k: exactly where it was
    s2, same = _tested_every(4)
    same.load(data)
    assert same.start == quarter.start and len(same.parts) == len(quarter.parts) == 6
    # another k: the windows restart at the checkpoint's time (never a comparison of unequal windows)
    s3, other = _tested_every(2)
    other.load(data)
    assert other.start == s.t and other.parts == [] and other.means == [] and not other.sums.any()
    # a checkpoint of the back-to-back test stored before parts (no win_parts) resumes at k = 1
    old = {"win_start": np.array(2 * W), "win_sums": np.ones(5), "win_means": np.ones((2, 4)), "t": np.array(s.t)}
    s4, back = _tested_every(1)
    back.load(old)
    assert back.start == 2 * W and len(back.means) == 2 and np.array_equal(back.sums, np.ones(5))


def test_escape_check_and_history_sampling():
    s = engine.new_state(ModelParams.for_food("apple", resolution={"wall_subdivisions": 3}), 1.0)
    run = Run(s, W)
    check = EscapeCheck(every=3, wall_every=1000)
    s.step_count = 3
    check.after_step(run)  # nothing outside at the layout
    s.x[0] = 10.0 * s.x[s.n_fluid]  # a fluid particle far outside the wall
    s.step_count = 4
    check.after_step(run)  # not a checking step
    s.step_count = 6
    with pytest.raises(SimulationError, match="1 fluid particle.*outside the wall.*step 6") as err:
        check.after_step(run)
    assert err.value.snapshot is not None and err.value.snapshot.positions.shape == s.x.shape
    s.finite = False
    with pytest.raises(SimulationError, match="non-finite"):
        check.after_step(run)
    # a wall particle pushed through to the far side of the cell: the wall crosses itself
    s.finite = True
    s.x[0] = 0.0
    wall = EscapeCheck(every=1000, wall_every=7)
    s.step_count = 7
    wall.after_step(run)
    s.x[s.n_fluid] = -1.05 * s.x[s.n_fluid]
    with pytest.raises(SimulationError, match="the wall crosses itself"):
        wall.after_step(run)
    history = History(every=2)
    s.x[0] = s.x[1]
    for k in range(1, 6):
        s.step_count, s.t = k, k * 1e-8
        history.after_step(run)
    h = history.arrays()
    assert list(h["t"]) == [2e-8, 4e-8] and set(h) == set(History.KEYS)
    assert list(h["limiter"]) == [s.limiter, s.limiter] and h["volume"][0] == s.volume
    back = History(every=2)
    back.load(history.to_arrays())
    assert back.series == history.series  # checkpointed: a resumed run's history covers the whole run
    # the interior pressure is the mean over the particles ≥ 2.5 h from the wall (measure.py)
    from cellshrink.engine.measure import interior_pressures
    assert h["pressure_interior"][0] == pytest.approx(float(interior_pressures(s).mean()), rel=1e-12)


class _Recorder(Callback):
    def __init__(self, order, log, stop_at=None):
        self.order, self.log, self.stop_at = order, log, stop_at

    def after_step(self, run):
        self.log.append((self.order, run.state.step_count))
        return "interrupted" if run.state.step_count == self.stop_at else None


def test_loop_orders_callbacks_and_stops_at_the_first_status():
    params = ModelParams.for_food("apple", resolution={"wall_subdivisions": 2})
    log: list = []
    result = engine.run_state(params, 1.0, callbacks=[_Recorder(65, log), _Recorder(25, log, stop_at=3)],
                              max_steps=50)
    assert result.status == "interrupted" and result.stats["steps"] == 3
    # order 25 before 65 every step; at step 3 the stop at order 25 ends the step before 65 runs
    assert log == [(25, 1), (65, 1), (25, 2), (65, 2), (25, 3)]
    plain = engine.run_state(params, 1.0, max_steps=7)
    assert plain.status == "max_steps" and not plain.converged and plain.stats["steps"] == 7


def test_threads_granted_part_way_change_speed_only():
    """A state whose driver grants it a second thread after step 40 (the pool's idle-worker
    threads) ends bit for bit where the one-thread run ends; the change is recorded and the
    closing figures report the step-weighted mean (1 × 40 + 2 × 80)/120."""
    import numba

    from cellshrink.engine import Threads
    from cellshrink.sweep.display import _threads

    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has a single thread")
    params = ModelParams.for_food("apple", resolution={"wall_subdivisions": 2})
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        plain = engine.run_state(params, 1.0, max_steps=120)
        asked: list[int] = []

        def grant():
            asked.append(numba.get_num_threads())
            return 2 if len(asked) > 2 else 1  # before the loop, at step 20: 1; from step 40 on: 2

        granted = engine.run_state(params, 1.0, max_steps=120, callbacks=[Threads(grant, every=20)])
        assert numba.get_num_threads() == 2
    finally:
        numba.set_num_threads(before)
    assert len(asked) == 1 + 120 // 20  # before the loop and every 20 steps
    assert np.array_equal(plain.final.positions, granted.final.positions)
    assert np.array_equal(plain.final.velocities, granted.final.velocities)
    assert plain.metrics == granted.metrics
    assert plain.stats["threads"] == 1.0
    assert granted.stats["threads"] == pytest.approx((1 * 40 + 2 * 80) / 120, rel=1e-12)
    assert _threads(plain.stats["threads"]) == " on 1 thread"
    assert _threads(granted.stats["threads"]) == " on 1.67 threads" and _threads(None) == ""


def test_run_thread_mean():
    run = Run(SimpleNamespace(), W)
    assert np.isnan(run.thread_mean(10))
    run.threads[:] = [(100, 1), (150, 2), (170, 4)]
    assert run.thread_mean(200) == pytest.approx((50 * 1 + 20 * 2 + 30 * 4) / 100, rel=1e-12)
    assert run.thread_mean(100) == 1.0


def test_the_window_turgor_is_the_time_weighted_mean_of_the_last_window():
    """turgor_window_pa of a real run (the smoke cell's 0.5 state, D15's shorter window) is the
    time-weighted mean over every step of the last window; samples on a fixed phase of the 20-step
    Shepard cycle are not (measured here: +0.55 % at phase 0, −0.48 % at phase 10), which is why
    the CLI's history test can only check it to 1 %."""
    from cellshrink.config import resolve_config
    from pathlib import Path

    params = resolve_config(Path(__file__).resolve().parents[2] / "configs" / "smoke.toml").params

    class Record(Callback):
        def __init__(self):
            self.rows = []

        def after_step(self, run):
            s = run.state
            self.rows.append((s.t, s.last_dt, s.turgor))

    record = Record()
    result = engine.run_state(params, 0.5, callbacks=[record])
    t, dt, turgor = np.array(record.rows).T
    window = result.stats["window_s"]
    assert window == pytest.approx(0.6 * params.derived.transfer_time_fresh / params.drying.transfer_acceleration)
    last = t > t[-1] - window
    mean = float((turgor[last] * dt[last]).sum() / dt[last].sum())
    # the engine's parts close on the first step past each quarter: its window is a step or so longer
    assert result.metrics["turgor_window_pa"] == pytest.approx(mean, rel=1e-4)
    assert abs(result.metrics["turgor_window_pa"] / turgor[-1] - 1.0) > 1e-4  # not the last step's value
