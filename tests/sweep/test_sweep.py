"""The sweep: states, the case function, merging, in process, on a tiny cell."""

from __future__ import annotations

import json

import pytest

from cellshrink import engine
from cellshrink.config import config_hash, resolve_data
from cellshrink.io import results as rio
from cellshrink.sweep import case as sweep_case
from cellshrink.sweep.cases import expand_states, select_indices, slowest_first
from cellshrink.sweep.display import closing_line
from cellshrink.sweep.merge import merge_results
from cellshrink.sweep.output import prepare_output

TINY = {
    "food": "apple",
    "resolution": {"wall_subdivisions": 2},
    "steady": {"max_steps": 300},
    "sweep": {"states": [1.0, 0.5]},
    "output": {"dump_every": 100, "checkpoint_every_s": 0.0},
}


@pytest.fixture()
def tiny():
    return resolve_data(TINY, "tiny.toml")


def test_a_command_resolves_each_state_of_the_sweep_once(monkeypatch):
    """Listing, validating, ordering, identifying and merging a sweep work from one resolution of each
    state (its spherical estimate is the costly part), which the engine then runs as given."""
    from cellshrink.engine import targets
    from cellshrink.plan import plan_config
    from cellshrink.sweep.cases import state_digests

    resolved = []
    real = targets._estimate_radius
    monkeypatch.setattr(targets, "_estimate_radius", lambda p, mode, x, *rest: resolved.append(x) or real(p, mode, x, *rest))
    # states of their own: no other test's config shares their cache
    rc = resolve_data({**TINY, "sweep": {"states": [1.0, 0.55, 0.15]}}, "once.toml")
    plan_config(rc)
    for _ in range(3):
        expand_states(rc), state_digests(rc), slowest_first(rc, [0, 1, 2])
    assert resolved == [1.0, 0.55, 0.15]
    case = expand_states(rc)[1]
    assert engine.new_state(rc.params, case.nominal, resolved=case.state).targets is case.state
    assert resolved == [1.0, 0.55, 0.15]


def test_the_pool_takes_the_buckled_states_first_then_the_driest():
    """The states below the wall's rest size (apple: 0.1, 0.05) take the most steps: a pool starts them
    first, in state order; then the spheres from the driest (smallest Δt) to the fresh one."""
    sweep = resolve_data({**TINY, "sweep": {"states": [1.0, 0.5, 0.3, 0.1, 0.05]}}, "tiny.toml")
    assert slowest_first(sweep, [0, 1, 2, 3, 4]) == [3, 4, 2, 1, 0]
    assert slowest_first(sweep, [1, 4, 2]) == [4, 2, 1]
    assert slowest_first(resolve_data(TINY, "tiny.toml"), [0, 1]) == [1, 0]
    unordered = resolve_data({**TINY, "sweep": {"states": [0.3, 1.0, 0.1, 0.6]}}, "tiny.toml")
    assert slowest_first(unordered, [0, 1, 2, 3]) == [2, 0, 3, 1]


def test_expand_states_names_and_targets(tiny):
    cases = expand_states(tiny)
    assert [c.folder for c in cases] == ["00_x1.00", "01_x0.50"]
    assert cases[0].start == "fresh" and cases[1].start == "estimate"
    turgor_mode = resolve_data({**TINY, "drying": {"mode": "turgor"}}, "tiny.toml")
    assert expand_states(turgor_mode)[1].turgor_target_pa == pytest.approx(0.5 * tiny.params.cell.turgor_fresh_pa)


def test_select_indices(tiny):
    assert select_indices(tiny) == [0, 1]
    assert select_indices(tiny, index=1) == [1]
    assert select_indices(tiny, nominals=[0.5]) == [1]
    with pytest.raises(ValueError, match="out of range"):
        select_indices(tiny, index=2)
    with pytest.raises(ValueError, match="not in the sweep"):
        select_indices(tiny, nominals=[0.3])


def test_closing_line_format(tiny):
    case = expand_states(tiny)[1]
    stats = {"steps": 41234, "sim_time_s": 6.1e-4, "dt_s": 1.48e-8, "dt_limiter": "contact",
             "particle_steps_per_s": 1.02e6, "wall_time_s": 95.3}
    assert closing_line(case, "converged", stats) == (
        "state 01 x=0.50 converged in 41234 steps (sim 6.1e-04 s), dt 1.48e-08 s [contact], "
        "1.02e6 particle-steps/s, 95.3 s wall")
    slow = {**stats, "layout_time_s": 207.6}  # a slow-route state's layout holds its descent
    assert closing_line(case, "converged", slow).endswith("95.3 s wall + 208 s layout")
    assert closing_line(case, "converged", {**stats, "layout_time_s": 0.4}).endswith("95.3 s wall")
    assert "NOT converged" in closing_line(case, "max_steps", stats)
    assert closing_line(case, "failed", message="boom") == "state 01 x=0.50 FAILED: boom"


def test_run_case_writes_outputs_then_skips(tiny, tmp_path):
    outcome = sweep_case.run_case(tiny, 1, tmp_path)
    sdir = tmp_path / "states" / "01_x0.50"
    assert outcome.status in ("converged", "max_steps")
    result = rio.read_result(sdir / "result.json")
    assert 0.0 < result["stats"]["layout_time_s"] < result["stats"]["wall_time_s"] + 60.0
    assert result["config_hash"] == config_hash(tiny, 0.5) and result["state_index"] == 1
    assert (sdir / "final.vtu").exists() and (sdir / "final.vtp").exists()
    assert sorted(p.name for p in sdir.glob("snap_*.vtu")) == ["snap_00000100.vtu", "snap_00000200.vtu",
                                                               "snap_00000300.vtu"]
    assert not (sdir / "checkpoint.npz").exists()
    assert "steps" in (sdir / "state.log").read_text().splitlines()[-1]
    before = (sdir / "result.json").read_bytes()
    again = sweep_case.run_case(tiny, 1, tmp_path)
    assert again.status == "skipped" and (sdir / "result.json").read_bytes() == before
    changed = resolve_data({**TINY, "fluid": {"viscosity_pa_s": 0.2}}, "tiny.toml")
    assert sweep_case.run_case(changed, 1, tmp_path).status != "skipped"  # other physics → rerun


def test_interrupt_checkpoints_and_resume_matches(tiny, tmp_path):
    reference = sweep_case.run_case(tiny, 0, tmp_path / "ref")
    calls = []

    def stop_after_150():
        calls.append(1)
        return len(calls) >= 150

    stopped = sweep_case.run_case(tiny, 0, tmp_path / "cut", should_stop=stop_after_150)
    sdir = tmp_path / "cut" / "states" / "00_x1.00"
    assert stopped.status == "interrupted"
    assert (sdir / "checkpoint.npz").exists() and not (sdir / "result.json").exists()
    resumed = sweep_case.run_case(tiny, 0, tmp_path / "cut")
    assert resumed.status == reference.status
    a = rio.read_result(tmp_path / "ref" / "states" / "00_x1.00" / "result.json")
    b = rio.read_result(sdir / "result.json")
    assert 100 < b["resumed_from_step"] < 200  # run_case itself asks once before starting
    assert a["metrics"] == b["metrics"]
    entries = rio.read_pvd(sdir / "particles_vtu.pvd")
    assert [f for _, f in entries] == ["snap_00000100.vtu", "snap_00000200.vtu", "snap_00000300.vtu"]
    # history.csv of the resumed state: the part before the checkpoint, then the resumed run's samples,
    # the same text as the uninterrupted run's
    ref_history = (tmp_path / "ref" / "states" / "00_x1.00" / "history.csv").read_text()
    assert (sdir / "history.csv").read_text() == ref_history
    assert len(ref_history.splitlines()) == 1 + a["stats"]["steps"] // 20


def test_history_csv_columns_and_values(tiny, tmp_path):
    from cellshrink.io.history import HISTORY_COLUMNS, read_history

    sweep_case.run_case(tiny, 1, tmp_path)
    sdir = tmp_path / "states" / "01_x0.50"
    lines = (sdir / "history.csv").read_text().splitlines()
    assert lines[0] == ("time_s,turgor_pa,pressure_interior_pa,volume_m3,fluid_mass_kg,v_rms_m_s,dt_s,"
                        "dt_limiter")
    assert list(HISTORY_COLUMNS.values()) == lines[0].split(",")
    frame = read_history(sdir / "history.csv")
    result = rio.read_result(sdir / "result.json")
    assert len(frame) == result["stats"]["steps"] // 20
    assert (frame["time_s"].diff().dropna() > 0).all()
    assert frame["time_s"].iloc[-1] <= result["stats"]["sim_time_s"]
    from cellshrink.engine.state import LIMITERS

    assert frame["dt_limiter"].isin(LIMITERS).all()
    assert 0.0 < frame["volume_m3"].iloc[-1] < 2 * result["metrics"]["volume_m3"]

def test_simulation_error_writes_failed_json(tiny, tmp_path, monkeypatch):
    snap = engine.new_state(tiny.params, 1.0).snapshot()

    def explode(*args, **kwargs):
        raise engine.SimulationError("3 fluid particle(s) outside the wall", snap)

    monkeypatch.setattr(engine, "run_state", explode)  # run_case imports it from the package
    outcome = sweep_case.run_case(tiny, 0, tmp_path)
    sdir = tmp_path / "states" / "00_x1.00"
    assert outcome.status == "failed" and not outcome.ok
    assert "outside the wall" in json.loads((sdir / "failed.json").read_text())["message"]
    assert (sdir / "failure.vtu").exists() and (sdir / "failure.vtp").exists()
    assert not (sdir / "result.json").exists()
    assert "FAILED" in (sdir / "state.log").read_text()


def test_merge_of_a_partial_sweep(tiny, tmp_path):
    prepare_output(tiny, tmp_path)
    sweep_case.run_case(tiny, 1, tmp_path)
    report = merge_results(tmp_path)
    assert report.merged == [1] and [(c.folder, why) for c, why in report.missing] == [("00_x1.00", "not run")]
    assert len(report.warnings) == 1 and "00_x1.00" in report.warnings[0] and "NaN" in report.warnings[0]
    frame = rio.read_metrics_csv(tmp_path / "metrics.csv")
    assert list(frame["state_index"]) == [1] and frame["x_over_x0"].isna().all()
    summary = json.loads((tmp_path / "metrics.json").read_text())
    assert summary["complete"] is False and summary["normalised"] is False
    assert summary["missing"] == [{"state_index": 0, "state_nominal": 1.0, "folder": "00_x1.00", "reason": "not run"}]
    sweep_case.run_case(tiny, 0, tmp_path)
    report = merge_results(tmp_path)
    assert report.merged == [0, 1] and report.missing == [] and report.warnings == []
    assert json.loads((tmp_path / "metrics.json").read_text())["complete"] is True


def test_pool_grants_idle_threads_only_when_nothing_waits():
    """The pool's share: each worker's own threads while a state waits for a worker (queued,
    submitted but not yet started, or a drying-path state waiting for its predecessor); then the
    pool's jobs × threads split evenly over the running states; never more than that; back to the
    workers' own after a stop."""
    from types import SimpleNamespace

    from cellshrink.sweep.drivers import _Pool

    def share(size, per_worker, pending, running, waiting=(), stopped=False):
        pool = SimpleNamespace(size=size, threads_per_worker=per_worker, pending=dict.fromkeys(pending),
                               running_pid={i: 100 + i for i in running}, waiting=dict.fromkeys(waiting, 0),
                               stop_event=SimpleNamespace(is_set=lambda: stopped), granted=SimpleNamespace(value=-1))
        _Pool.share_threads(pool)
        return pool.granted.value

    assert share(2, 1, pending=[3, 4, 5], running=[3, 4]) == 1  # state 5 waits for a worker
    assert share(2, 1, pending=[3, 4], running=[3]) == 1  # 4 submitted, its start not yet reported
    assert share(2, 1, pending=[4], running=[3, 4]) == 2  # 3 has finished: 4 runs alone
    assert share(2, 1, pending=[4], running=[4], waiting=[5]) == 1  # the drying path's next state
    assert share(2, 1, pending=[3, 4], running=[3, 4]) == 1
    assert share(4, 2, pending=[7, 8, 9], running=[7, 8, 9]) == 2  # 8 threads over 3: 2 each
    assert share(4, 2, pending=[9], running=[9]) == 8
    assert share(2, 1, pending=[4], running=[4], stopped=True) == 1
    assert share(2, 1, pending=[], running=[]) == 1
