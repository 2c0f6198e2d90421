"""Partial sweeps and safe run folders, through the real command line (cheap runs: 150 steps a state).

* Any run (and merge) writes metrics.csv with every finished state, in state order, lists the
  missing ones on stderr and in metrics.json; without the fresh state the table is not normalised
  (NaN) and a warning says why; plot draws what exists.
* A run or slurm into a folder made with another config exits 2 naming the differing keys and
  changes nothing; --force replaces the folder's config and says what it replaced.
"""

from __future__ import annotations

import json
import math
import shutil
import tomllib
from pathlib import Path

import pytest
import tomli_w

from cellshrink.io.results import read_metrics_csv
from clitools import cheap_config, cli, listing, one_line


@pytest.fixture(scope="module")
def cheap(tmp_path_factory) -> Path:
    return cheap_config(tmp_path_factory.mktemp("cfg"))


@pytest.fixture(scope="module")
def finished(cheap, tmp_path_factory) -> Path:
    """A run folder of the cheap config with both states finished."""
    out = tmp_path_factory.mktemp("finished") / "run"
    done = cli("run", cheap, "--out", out, "--jobs", "2")
    assert done.returncode == 1, done.stdout + done.stderr  # 150 steps: finished, not converged
    assert (out / "states" / "00_x1.00" / "result.json").exists()
    return out


def test_partial_sweep_is_a_table(cheap, tmp_path):
    out = tmp_path / "run"
    done = cli("run", cheap, "--out", out, "--states", "0.5")
    assert done.returncode == 1, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 2 and "Traceback" not in done.stderr, done.stderr
    assert lines[0].startswith("warning:") and "00_x1.00" in lines[0] and "NaN" in lines[0]
    assert lines[1] == f"missing from metrics.csv: not run: 00_x1.00 (listed in {out / 'metrics.json'})"
    assert f"wrote {out / 'metrics.csv'} (1 of 2 state(s))" in done.stdout
    text = (out / "metrics.csv").read_text().splitlines()
    header, row = text[0].split(","), dict(zip(text[0].split(","), text[1].split(",")))
    assert len(text) == 2 and row["state_index"] == "1" and row["converged"] == "false"
    assert row["x_over_x0"] == "nan" and all(row[c] == "nan" for c in header if c.endswith("_norm"))
    assert float(row["volume_m3"]) > 0
    summary = json.loads((out / "metrics.json").read_text())
    assert summary["merged"] == [{"state_index": 1, "state_nominal": 0.5, "folder": "01_x0.50"}]
    assert summary["missing"] == [{"state_index": 0, "state_nominal": 1.0, "folder": "00_x1.00", "reason": "not run"}]
    assert summary["normalised"] is False and len(summary["warnings"]) == 1

    # plot draws what exists: the state at its nominal X/X0, with a one-line warning
    done = cli("plot", out)
    assert done.returncode == 0, done.stderr
    assert "nominal X/X0" in one_line(done.stderr) and (out / "metrics.png").stat().st_size > 10_000

    # the fresh state completes the table: both rows, in state order, normalised
    done = cli("run", cheap, "--out", out, "--states", "1.0")
    assert done.returncode == 1 and done.stderr == "", done.stderr
    frame = read_metrics_csv(out / "metrics.csv")
    assert list(frame["state_index"]) == [0, 1] and frame["x_over_x0"].iloc[0] == 1.0
    assert 0 < frame["x_over_x0"].iloc[1] < 1 and frame["diameter_norm"].iloc[0] == 1.0
    assert json.loads((out / "metrics.json").read_text())["complete"] is True


def test_merge_names_why_states_are_missing(finished, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(finished, out)
    cfg = out / "config.resolved.toml"
    data = tomllib.loads(cfg.read_text())
    data["sweep"]["states"] = [1.0, 0.5, 0.3, 0.2, 0.1]  # the same physics, more states
    cfg.write_text(tomli_w.dumps(data))
    (out / "states" / "02_x0.30").mkdir()
    (out / "states" / "02_x0.30" / "failed.json").write_text("{}")
    (out / "states" / "03_x0.20").mkdir()
    (out / "states" / "03_x0.20" / "checkpoint.npz").write_bytes(b"")
    done = cli("merge", out)
    assert done.returncode == 1
    line = one_line(done.stderr)
    assert "failed (see 02_x0.30/failed.json): 02_x0.30" in line
    assert "unfinished, has a checkpoint.npz (rerun to resume): 03_x0.20" in line and "not run: 04_x0.10" in line
    reasons = {m["folder"]: m["reason"] for m in json.loads((out / "metrics.json").read_text())["missing"]}
    assert set(reasons) == {"02_x0.30", "03_x0.20", "04_x0.10"}
    assert list(read_metrics_csv(out / "metrics.csv")["state_index"]) == [0, 1]


def test_run_into_a_folder_of_another_config_changes_nothing(cheap, finished, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(finished, out)
    before = listing(out)
    damping = tomllib.loads((out / "config.resolved.toml").read_text())["wall"]["damping_n_s_m"]
    for command in (["run", cheap, "--out", out], ["slurm", cheap, "--out", out]):
        done = cli(*command, "--set", "cell.diameter_m=0.0001", "--set", "wall.damping_n_s_m=4.5e-6")
        assert done.returncode == 2, done.stderr
        line = one_line(done.stderr)
        assert line == (f"{out}: made with another config (cell.diameter_m 0.00015 -> 0.0001, "
                        f"wall.damping_n_s_m {damping} -> 4.5e-06); use --force to replace it or choose another --out")
        assert listing(out) == before
    # resources (threads, checkpoint interval) are not another config
    done = cli("run", cheap, "--out", out, "--set", "output.checkpoint_every_s=60")
    assert done.returncode == 1 and "skipped" in done.stdout and "made with another config" not in done.stderr
    # a folder that is not a run folder
    other = tmp_path / "papers"
    other.mkdir()
    (other / "notes.txt").write_text("mine\n")
    done = cli("run", cheap, "--out", other)
    assert done.returncode == 2 and "not a cellshrink run folder" in one_line(done.stderr)
    assert listing(other) == {"notes.txt": listing(other)["notes.txt"]}


def test_force_replaces_the_config_and_says_so(cheap, finished, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(finished, out)
    old_fresh = (out / "states" / "00_x1.00" / "result.json").read_bytes()
    done = cli("run", cheap, "--out", out, "--states", "0.5", "--force", "--set", "steady.max_steps=60")
    assert done.returncode == 1, done.stderr
    lines = done.stderr.strip().splitlines()
    assert lines[0] == (f"--force: replaced {out / 'config.resolved.toml'}, made with another config "
                        "(steady.max_steps 150 -> 60); results of that config are not used (their states are "
                        "rerun when run)")
    assert "max_steps = 60" in (out / "config.resolved.toml").read_text()
    assert json.loads((out / "states" / "01_x0.50" / "result.json").read_text())["stats"]["steps"] == 60
    # the fresh state's old result stays on disk but is not in the table of the new config
    assert (out / "states" / "00_x1.00" / "result.json").read_bytes() == old_fresh
    assert "result.json is from another config or particle numbering: 00_x1.00" in lines[-1]
    frame = read_metrics_csv(out / "metrics.csv")
    assert list(frame["state_index"]) == [1] and math.isnan(frame["x_over_x0"].iloc[0])


def test_slurm_into_an_existing_run_folder(cheap, finished, tmp_path):
    out = tmp_path / "run"
    shutil.copytree(finished, out)
    done = cli("slurm", cheap, "--out", out)
    assert done.returncode == 0, done.stderr
    assert "all 2 states are finished, nothing to submit" in done.stdout
    shutil.rmtree(out / "states" / "00_x1.00")
    done = cli("slurm", cheap, "--out", out)
    assert done.returncode == 0 and "1 array task(s) for 1 of 2 states" in done.stdout, done.stdout
    assert "#SBATCH --array=0" in (out / "cellshrink.sbatch").read_text().splitlines()
