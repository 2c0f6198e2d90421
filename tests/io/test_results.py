"""Result files: metrics rows normalised by the fresh state, metrics.csv at full precision, JSON,
checkpoints and .pvd collections read back."""

from __future__ import annotations

import math

import numpy as np

from cellshrink.io import results as rio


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


def test_metrics_rows_without_the_fresh_state_are_not_normalised():
    rows = rio.metrics_rows([_result(1, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0)])
    assert len(rows) == 1 and rows[0]["section_area_m2"] == 3.0
    assert math.isnan(rows[0]["x_over_x0"]) and all(math.isnan(rows[0][c]) for c in rio.NORMALISED)
    assert not rio.has_fresh([_result(1, 0.5, 1.0, 2.0, 3.0, 4.0, 5.0)])


def test_pandas_writes_floats_as_repr(tmp_path):
    """metrics.csv is written by pandas; its float text is repr's (shortest round trip), so the file
    reads back bit for bit and matches the text of the reference files written with repr."""
    rng = np.random.default_rng(7)
    values = rng.random(2000) * 10.0 ** rng.integers(-300, 300, 2000)
    values[:4] = [0.1 + 0.2, 5e-324, 1.0, 199846.80362403867]
    results = [_result(i, 1.0 if i == 0 else 0.5 - i * 1e-4, v, 1.0, 1.0, 1.0, 1.0) for i, v in enumerate(values)]
    text = rio.metrics_text(rio.metrics_rows(results))
    lines = text.splitlines()
    column = lines[0].split(",").index("fluid_mass_kg")
    assert [line.split(",")[column] for line in lines[1:]] == [repr(float(v)) for v in values]
    header = lines[0].split(",")
    row = dict(zip(header, lines[1].split(",")))
    assert row["converged"] == "true" and row["steps"] == "10" and row["pressure_interior_pa"] == "nan"
    assert row["n_wall"] == "12" and row["section_loops"] == "nan"  # an int column without a value
    rio.write_metrics_csv(tmp_path / "m.csv", rio.metrics_rows(results))
    frame = rio.read_metrics_csv(tmp_path / "m.csv")
    assert frame["fluid_mass_kg"].tolist() == [float(v) for v in values]


def test_metrics_text_of_the_reference_results_is_the_reference_table():
    """Rebuilt from the smoke reference's result.json files, metrics.csv has the reference's text in
    every column the reference holds (the columns added since are new)."""
    import csv
    import io
    import json
    from pathlib import Path

    ref = Path(__file__).resolve().parents[1] / "data" / "smoke_reference"
    results = [json.loads(p.read_text()) for p in sorted((ref / "states").glob("*/result.json"))]
    ours = list(csv.DictReader(io.StringIO(rio.metrics_text(rio.metrics_rows(results)))))
    theirs = list(csv.DictReader(io.StringIO((ref / "metrics.csv").read_text())))
    assert len(ours) == len(theirs) == 2
    for a, b in zip(theirs, ours):
        assert {k: v for k, v in a.items()} == {k: b[k] for k in a}


def test_metrics_csv_full_precision(tmp_path):
    value = 0.1 + 0.2
    rows = rio.metrics_rows([_result(0, 1.0, value, 1.0, 1.0, 1.0, 1.0)])
    rio.write_metrics_csv(tmp_path / "m.csv", rows)
    frame = rio.read_metrics_csv(tmp_path / "m.csv")
    assert frame["fluid_mass_kg"][0] == value and bool(frame["converged"][0]) is True


def test_checkpoint_of_other_config_is_ignored(tmp_path):
    rio.write_checkpoint(tmp_path / "c.npz", {"x": np.zeros(3)}, "abc")
    assert rio.read_checkpoint(tmp_path / "c.npz", "abc")["x"].shape == (3,)
    assert rio.read_checkpoint(tmp_path / "c.npz", "other") is None
    assert rio.read_checkpoint(tmp_path / "missing.npz", "abc") is None


def test_json_nonfinite_as_null_and_numpy_types(tmp_path):
    path = tmp_path / "r.json"
    rio.write_json(path, {"a": float("nan"), "b": np.float64(1.5), "c": np.arange(3), "d": {"e": float("inf")},
                          "f": np.int64(7)})
    assert path.read_text().count("null") == 2
    assert rio.read_json(path) == {"a": None, "b": 1.5, "c": [0, 1, 2], "d": {"e": None}, "f": 7}
    assert rio.read_result(tmp_path / "missing.json") is None
    (tmp_path / "half.json").write_text('{"state_index": 1, "metr')
    assert rio.read_result(tmp_path / "half.json") is None  # a half-written file counts as unfinished


def test_pvd_round_trip(tmp_path):
    entries = [(0.0, "snap_00000000.vtu"), (1.5e-6, "snap_00000100.vtu"), (3.25e-6, "final.vtu")]
    rio.write_pvd(tmp_path / "p.pvd", entries)
    assert rio.read_pvd(tmp_path / "p.pvd") == entries
    assert rio.read_pvd(tmp_path / "missing.pvd") == []
    (tmp_path / "bad.pvd").write_text("<VTKFile><Collection><DataSet")
    assert rio.read_pvd(tmp_path / "bad.pvd") == []


def test_checkpoint_arrays_round_trip_exactly(tmp_path):
    rng = np.random.default_rng(3)
    arrays = {"x": rng.normal(size=(10, 3)), "step_count": np.array(17), "limiter": np.array("acoustic"),
              "win_means": np.zeros((0, 4))}
    rio.write_checkpoint(tmp_path / "c.npz", arrays, "hash")
    back = rio.read_checkpoint(tmp_path / "c.npz", "hash")
    assert set(back) == set(arrays)
    for key, value in arrays.items():
        assert np.array_equal(back[key], value) and back[key].dtype == value.dtype, key
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    assert rio.read_checkpoint(tmp_path / "junk.npz", "hash") is None
