"""The case function and helpers of cellshrink.sweep, in process, on a tiny cell."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from cellshrink import engine, sweep
from cellshrink.config import config_hash, resolve_data
from cellshrink.io import results as rio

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


def test_expand_states_names_and_targets(tiny):
    cases = sweep.expand_states(tiny)
    assert [c.folder for c in cases] == ["00_x1.00", "01_x0.50"]
    assert cases[0].start == "fresh" and cases[1].start == "estimate"
    assert cases[1].turgor_target_pa == pytest.approx(0.5 * tiny.params.cell.turgor_fresh_pa)


def test_select_indices(tiny):
    assert sweep.select_indices(tiny) == [0, 1]
    assert sweep.select_indices(tiny, index=1) == [1]
    assert sweep.select_indices(tiny, nominals=[0.5]) == [1]
    with pytest.raises(ValueError, match="out of range"):
        sweep.select_indices(tiny, index=2)
    with pytest.raises(ValueError, match="not in the sweep"):
        sweep.select_indices(tiny, nominals=[0.3])


def test_closing_line_format(tiny):
    case = sweep.expand_states(tiny)[1]
    stats = {"steps": 41234, "sim_time_s": 6.1e-4, "dt_s": 1.48e-8, "dt_limiter": "contact",
             "particle_steps_per_s": 1.02e6, "wall_time_s": 95.3}
    assert sweep.closing_line(case, "converged", stats) == (
        "state 01 x=0.50 converged in 41234 steps (sim 6.1e-04 s), dt 1.48e-08 s [contact], "
        "1.02e6 particle-steps/s, 95.3 s wall")
    assert "NOT converged" in sweep.closing_line(case, "max_steps", stats)
    assert sweep.closing_line(case, "failed", message="boom") == "state 01 x=0.50 FAILED: boom"


def _result(index, nominal, mass, area, section, diameter, perimeter):
    return {"state_index": index, "state_nominal": nominal, "converged": True, "status": "converged",
            "metrics": {"fluid_mass_kg": mass, "surface_area_m2": area, "section_area_m2": section,
                        "diameter_eq_m": diameter, "section_perimeter_m": perimeter, "pressure_interior_pa": None},
            "stats": {"steps": 10, "n_fluid": 5, "n_wall": 12}}


def test_metrics_rows_normalise_by_fresh_state():
    rows = rio.metrics_rows([_result(1, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0), _result(0, 1.0, 2.0, 4.0, 6.0, 8.0, 10.0)])
    assert [r["state_index"] for r in rows] == [0, 1]
    assert rows[0]["x_over_x0"] == 1.0 and rows[1]["x_over_x0"] == 0.5
    for column in rio.NORMALISED:
        assert rows[0][column] == 1.0 and rows[1][column] == 0.5
    assert math.isnan(rows[0]["pressure_interior_pa"])
    with pytest.raises(ValueError, match="fresh"):
        rio.metrics_rows([_result(1, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0)])


def test_metrics_csv_full_precision(tmp_path):
    value = 0.1 + 0.2
    rows = rio.metrics_rows([_result(0, 1.0, value, 1.0, 1.0, 1.0, 1.0)])
    rio.write_metrics_csv(tmp_path / "m.csv", rows)
    frame = rio.read_metrics_csv(tmp_path / "m.csv")
    assert frame["fluid_mass_kg"][0] == value and bool(frame["converged"][0]) is True


def test_run_case_writes_outputs_then_skips(tiny, tmp_path):
    outcome = sweep.run_case(tiny, 1, tmp_path)
    sdir = tmp_path / "states" / "01_x0.50"
    assert outcome.status in ("converged", "max_steps")
    result = rio.read_result(sdir)
    assert result["config_hash"] == config_hash(tiny, 0.5) and result["state_index"] == 1
    assert (sdir / "final.vtu").exists() and (sdir / "final.vtp").exists()
    assert sorted(p.name for p in sdir.glob("snap_*.vtu")) == ["snap_00000100.vtu", "snap_00000200.vtu",
                                                               "snap_00000300.vtu"]
    assert not (sdir / "checkpoint.npz").exists()
    assert "steps" in (sdir / "state.log").read_text().splitlines()[-1]
    before = (sdir / "result.json").read_bytes()
    again = sweep.run_case(tiny, 1, tmp_path)
    assert again.status == "skipped" and (sdir / "result.json").read_bytes() == before
    changed = resolve_data({**TINY, "fluid": {"viscosity_pa_s": 0.2}}, "tiny.toml")
    assert sweep.run_case(changed, 1, tmp_path).status != "skipped"  # other physics → rerun


def test_interrupt_checkpoints_and_resume_matches(tiny, tmp_path):
    reference = sweep.run_case(tiny, 0, tmp_path / "ref")
    calls = []

    def stop_after_150():
        calls.append(1)
        return len(calls) >= 150

    stopped = sweep.run_case(tiny, 0, tmp_path / "cut", should_stop=stop_after_150)
    sdir = tmp_path / "cut" / "states" / "00_x1.00"
    assert stopped.status == "interrupted"
    assert (sdir / "checkpoint.npz").exists() and not (sdir / "result.json").exists()
    resumed = sweep.run_case(tiny, 0, tmp_path / "cut")
    assert resumed.status == reference.status
    a = rio.read_result(tmp_path / "ref" / "states" / "00_x1.00")
    b = rio.read_result(sdir)
    assert 100 < b["resumed_from_step"] < 200  # run_case itself asks once before starting
    assert a["metrics"] == b["metrics"]
    entries = rio.read_pvd(sdir / "particles_vtu.pvd")
    assert [f for _, f in entries] == ["snap_00000100.vtu", "snap_00000200.vtu", "snap_00000300.vtu"]


def test_simulation_error_writes_failed_json(tiny, tmp_path, monkeypatch):
    snap = engine.CellSimulation.from_params(tiny.params, 1.0).snapshot()

    def explode(*args, **kwargs):
        raise engine.SimulationError("3 fluid particle(s) outside the wall", snap)

    monkeypatch.setattr(engine, "run_state", explode)
    outcome = sweep.run_case(tiny, 0, tmp_path)
    sdir = tmp_path / "states" / "00_x1.00"
    assert outcome.status == "failed" and not outcome.ok
    assert "outside the wall" in json.loads((sdir / "failed.json").read_text())["message"]
    assert (sdir / "failure.vtu").exists() and (sdir / "failure.vtp").exists()
    assert not (sdir / "result.json").exists()
    assert "FAILED" in (sdir / "state.log").read_text()


def test_merge_requires_fresh_state(tiny, tmp_path):
    sweep.prepare_output(tiny, tmp_path)
    sweep.run_case(tiny, 1, tmp_path)
    with pytest.raises(sweep.MergeError, match="fresh state 00_x1.00"):
        sweep.merge_results(tmp_path)
    sweep.run_case(tiny, 0, tmp_path)
    report = sweep.merge_results(tmp_path)
    assert report.merged == [0, 1] and report.missing == []


def test_checkpoint_of_other_config_is_ignored(tiny, tmp_path):
    rio.write_checkpoint(tmp_path / "c.npz", {"x": np.zeros(3)}, "abc")
    assert rio.read_checkpoint(tmp_path / "c.npz", "abc")["x"].shape == (3,)
    assert rio.read_checkpoint(tmp_path / "c.npz", "other") is None
    assert rio.read_checkpoint(tmp_path / "missing.npz", "abc") is None
