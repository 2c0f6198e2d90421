"""Outputs of a real smoke sweep read back with the readers users have: VTK, OVITO, pandas.

tests/test_io_vtk.py round-trips synthetic frames through the writers; this module checks every file
a real `cellshrink run` leaves (all snapshots and collections of every state, and metrics.csv).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import vtk  # noqa: E402  (test extras: a hard requirement, never skipped)
from vtk.util.numpy_support import vtk_to_numpy  # noqa: E402

from readers import pvd_entries, read_vtk  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "configs" / "smoke.toml"
ARRAYS = {"type": 1, "id": 1, "mass": 1, "density": 1, "pressure": 1, "velocity": 3, "speed": 1}
DOCUMENTED = [
    "state_index", "state_nominal", "x_over_x0", "converged", "steps", "sim_time_s", "wall_time_s",
    "fluid_mass_kg", "turgor_pa", "pressure_interior_pa", "volume_m3", "surface_area_m2", "section_area_m2",
    "section_perimeter_m", "diameter_eq_m", "feret_m", "sphericity", "roundness", "area_surface_norm",
    "area_section_norm", "diameter_norm", "perimeter_norm", "n_fluid", "n_wall", "particle_steps_per_s",
]
INTS = ("state_index", "steps", "n_fluid", "n_wall", "section_loops", "section_holes", "dimples", "rim_folds")
TEXT = ("status", "dt_limiter")


@pytest.fixture(scope="module")
def sweep(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("readers") / "run"
    env = {k: v for k, v in os.environ.items() if k != "SLURM_ARRAY_TASK_ID"}
    env["NUMBA_NUM_THREADS"] = "1"
    done = subprocess.run([sys.executable, "-m", "cellshrink.cli", "run", str(SMOKE), "--out", str(out),
                           "--jobs", "2"], capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    return out


def state_dirs(out: Path) -> list[Path]:
    dirs = sorted((out / "states").iterdir())
    assert [d.name for d in dirs] == ["00_x1.00", "01_x0.50"]
    return dirs


def counts(sdir: Path) -> tuple[int, int]:
    stats = json.loads((sdir / "result.json").read_text())["stats"]
    return stats["n_fluid"], stats["n_wall"]


def pvd_files(path: Path) -> list[str]:
    return [name for _, name in pvd_entries(path)]


def test_every_vtu_and_pvd_with_vtk(sweep):
    for sdir in state_dirs(sweep):
        n_fluid, n_wall = counts(sdir)
        n = n_fluid + n_wall
        files = pvd_files(sdir / "particles_vtu.pvd")
        assert files[-1] == "final.vtu" and len(files) >= 3
        assert sorted(files) == sorted(p.name for p in sdir.glob("*.vtu"))
        for name in files:
            grid = read_vtk(sdir / name)
            assert grid.GetNumberOfPoints() == n, name
            pd_ = grid.GetPointData()
            for array, components in ARRAYS.items():
                data = pd_.GetArray(array)
                assert data is not None, (name, array)
                assert vtk_to_numpy(data).reshape(n, -1).shape == (n, components), (name, array)
            types = vtk_to_numpy(pd_.GetArray("type"))
            assert (types[:n_fluid] == 0).all() and (types[n_fluid:] == 1).all()
            assert np.array_equal(vtk_to_numpy(pd_.GetArray("id")), np.arange(n))
            assert np.isfinite(vtk_to_numpy(grid.GetPoints().GetData())).all()
            triangles = [i for i in range(grid.GetNumberOfCells()) if grid.GetCellType(i) == vtk.VTK_TRIANGLE]
            assert len(triangles) == 2 * n_wall - 4  # closed icosphere: F = 2V - 4
            ids = {grid.GetCell(i).GetPointId(k) for i in triangles for k in range(3)}
            assert ids == set(range(n_fluid, n))  # the wall particles, each on a triangle


def _vtp_points(path: Path) -> np.ndarray:
    return vtk_to_numpy(read_vtk(path).GetPoints().GetData())


def test_every_vtp_and_pvd_with_ovito(sweep):
    import ovito.io as ovito_io

    for sdir in state_dirs(sweep):
        n_fluid, n_wall = counts(sdir)
        n = n_fluid + n_wall
        files = pvd_files(sdir / "particles_vtp.pvd")
        assert files[-1] == "final.vtp"
        assert sorted(files) == sorted(p.name for p in sdir.glob("*.vtp"))
        assert [f.replace(".vtp", ".vtu") for f in files] == pvd_files(sdir / "particles_vtu.pvd")
        for name in files:
            p = ovito_io.import_file(str(sdir / name)).compute().particles
            assert p.count == n, name
            vtu = read_vtk(sdir / name.replace(".vtp", ".vtu"))
            vtu_points = vtk_to_numpy(vtu.GetPoints().GetData())
            assert np.array_equal(np.asarray(p.positions), vtu_points), name
            types = np.asarray(p["Particle Type"])
            assert (types[:n_fluid] == 0).all() and (types[n_fluid:] == 1).all()
            mass = vtk_to_numpy(vtu.GetPointData().GetArray("mass"))
            assert np.array_equal(np.asarray(p["Mass"]), mass), name
            pressure = vtk_to_numpy(vtu.GetPointData().GetArray("pressure"))
            assert np.array_equal(np.asarray(p["pressure"]), pressure), name
            assert (pressure[n_fluid:] == 0).all()
        pipeline = ovito_io.import_file(str(sdir / "particles_vtp.pvd"))
        assert pipeline.source.num_frames == len(files)
        last = pipeline.compute(len(files) - 1).particles
        assert last.count == n
        assert np.array_equal(np.asarray(last.positions), _vtp_points(sdir / "final.vtp"))
        first = pipeline.compute(0).particles
        assert np.array_equal(np.asarray(first.positions), _vtp_points(sdir / files[0]))


def test_metrics_csv_with_pandas(sweep):
    frame = pd.read_csv(sweep / "metrics.csv")
    assert set(DOCUMENTED) <= set(frame.columns), set(DOCUMENTED) - set(frame.columns)
    assert len(frame) == 2 and list(frame["state_index"]) == [0, 1]
    for column in frame.columns:
        dtype = frame[column].dtype
        if column in INTS:
            assert pd.api.types.is_integer_dtype(dtype), (column, dtype)
        elif column == "converged":
            assert pd.api.types.is_bool_dtype(dtype), (column, dtype)  # written as true/false
        elif column in TEXT:
            assert pd.api.types.is_string_dtype(dtype) or dtype == object, (column, dtype)
        else:
            assert pd.api.types.is_float_dtype(dtype), (column, dtype)
    results = [json.loads((d / "result.json").read_text()) for d in state_dirs(sweep)]
    for row, result in zip(frame.itertuples(), results):
        assert row.n_fluid == result["stats"]["n_fluid"] and row.n_wall == result["stats"]["n_wall"]
        assert row.steps == result["stats"]["steps"]
        assert row.volume_m3 == result["metrics"]["volume_m3"]  # full precision through the CSV
