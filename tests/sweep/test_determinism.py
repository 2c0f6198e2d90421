"""The same config gives the same numbers: --jobs 1 vs --jobs 2, and run after run."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd

from cellshrink.io.results import read_metrics_csv
from run_compare import TIMING_STATS

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "configs" / "smoke.toml"
TIMING = TIMING_STATS  # resource figures, not results


def run(out: Path, jobs: int) -> Path:
    env = {k: v for k, v in os.environ.items() if k != "SLURM_ARRAY_TASK_ID"}
    env["NUMBA_NUM_THREADS"] = "1"
    done = subprocess.run([sys.executable, "-m", "cellshrink.cli", "run", str(SMOKE), "--out", str(out),
                           "--jobs", str(jobs)], capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    return out


def metrics(out: Path) -> pd.DataFrame:
    frame = read_metrics_csv(out / "metrics.csv")
    return frame.drop(columns=[c for c in frame.columns if c in TIMING or c.endswith("_per_s")])


def results(out: Path) -> list[dict]:
    """Per-state metrics and the non-timing stats of result.json."""
    rows = []
    for path in sorted((out / "states").glob("*/result.json")):
        data = json.loads(path.read_text())
        stats = {k: v for k, v in data["stats"].items() if k not in TIMING and not k.endswith("_per_s")}
        rows.append({"folder": path.parent.name, "metrics": data["metrics"], "stats": stats,
                     "config_hash": data["config_hash"]})
    return rows


def test_jobs_and_reruns_give_identical_metrics(tmp_path):
    serial = run(tmp_path / "jobs1", 1)
    pooled = run(tmp_path / "jobs2", 2)
    again = run(tmp_path / "jobs2_again", 2)
    reference = metrics(serial)
    assert len(reference) == 2 and reference["converged"].all()
    for other in (pooled, again):
        pd.testing.assert_frame_equal(metrics(other), reference, check_exact=True)
        assert results(other) == results(serial)
    # the dumps hold the same particles too
    for folder in ("00_x1.00", "01_x0.50"):
        names = sorted(p.name for p in (serial / "states" / folder).glob("snap_*.vtu"))
        assert names and names == sorted(p.name for p in (pooled / "states" / folder).glob("snap_*.vtu"))
        for name in names + ["final.vtu", "final.vtp"]:
            assert (serial / "states" / folder / name).read_bytes() == \
                (pooled / "states" / folder / name).read_bytes(), (folder, name)
