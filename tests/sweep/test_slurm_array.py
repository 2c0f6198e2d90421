"""The smoke sweep as a real SLURM job array on a local one-node cluster (tests/conftest.py).

The same two states are run on the process pool (``cellshrink run --jobs 2``) and as array tasks
(``cellshrink slurm`` + ``sbatch``); with one numba thread the engine is deterministic, so the
merged metrics.csv files must agree exactly, except the timing columns. The drying path
(``drying.start = "previous"``) runs as a chain of jobs, one per state, each after the one before,
and must give the pool's numbers too.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from run_compare import differences

ROOT = Path(__file__).resolve().parents[2]
SLURM_LOCAL = ROOT / "scripts" / "slurm_local.sh"
SMOKE = ROOT / "configs" / "smoke.toml"
WAIT_S = 600

pytestmark = pytest.mark.slurm


def _cellshrink() -> str:
    """The cellshrink entry point of this Python's environment (else the one on PATH)."""
    here = Path(sys.executable).parent / "cellshrink"
    found = str(here) if here.exists() else shutil.which("cellshrink")
    if found is None:
        pytest.skip("the cellshrink entry point is not installed (pip install -e .)")
    return found


def _base_env() -> dict[str, str]:
    """This environment without inherited SLURM client settings, one numba thread."""
    env = {k: v for k, v in os.environ.items()
           if not re.match(r"^(SLURM_|SBATCH_|SALLOC_|SRUN_|SQUEUE_)", k)}
    env["NUMBA_NUM_THREADS"] = "1"
    env["PATH"] = os.pathsep.join([str(Path(_cellshrink()).parent), str(Path(sys.executable).parent),
                                   env.get("PATH", ""), "/usr/sbin", "/sbin"])
    return env


def _run(args: list, env: dict, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, env=env, cwd=ROOT,
                          timeout=timeout)


def _wait(job_id: str, env: dict, timeout_s: int = WAIT_S) -> subprocess.CompletedProcess:
    return _run(["bash", SLURM_LOCAL, "wait", job_id, timeout_s], env, timeout=timeout_s + 60)


def _logs(folder: Path) -> str:
    text = []
    for path in sorted((folder / "logs").glob("*.out")):
        text.append(f"--- {path.name}\n{path.read_text(errors='replace')[-2000:]}")
    return "\n".join(text)


def _is_timing(column: str) -> bool:
    """Columns that measure the machine, not the simulation (sim_time_s is simulated time)."""
    return ("wall_time" in column or column.endswith("per_s") or "elapsed" in column
            or column in ("wall_time_s", "particle_steps_per_s", "cpu_time_s"))


def _assert_same_metrics(reference: Path, other: Path) -> None:
    ref, got = pd.read_csv(reference), pd.read_csv(other)
    assert list(got.columns) == list(ref.columns)
    assert len(got) == len(ref) == 2
    assert list(got["state_index"]) == list(ref["state_index"]) == [0, 1]
    timing = [c for c in ref.columns if _is_timing(c)]
    assert {"wall_time_s", "particle_steps_per_s"} <= set(timing)
    assert "sim_time_s" not in timing
    for column in timing:
        assert (got[column] > 0).all(), column
    compared = [c for c in ref.columns if c not in timing]
    pd.testing.assert_frame_equal(got[compared], ref[compared], check_exact=True)


@pytest.fixture(scope="module")
def pool_metrics(tmp_path_factory) -> Path:
    """Reference: the smoke sweep on the local process pool."""
    out = tmp_path_factory.mktemp("pool") / "POOL"
    done = _run([_cellshrink(), "run", SMOKE, "--out", out, "--jobs", "2"], _base_env())
    assert done.returncode == 0, done.stdout + done.stderr
    assert (out / "metrics.csv").exists()
    return out / "metrics.csv"


@pytest.fixture
def slurm_env(slurm_cluster) -> dict[str, str]:
    env = _base_env()
    env.update(slurm_cluster)
    return env


def test_array_job_matches_pool(slurm_env, pool_metrics, tmp_path, request, slurm_timings):
    arr = tmp_path / "ARR"
    done = _run([_cellshrink(), "slurm", SMOKE, "--out", arr], slurm_env)
    assert done.returncode == 0, done.stderr
    script = (arr / "cellshrink.sbatch").read_text()
    lines = script.splitlines()
    assert lines[0] == "#!/bin/bash"
    assert "#SBATCH --array=0-1" in lines
    assert f"#SBATCH --output={arr.resolve()}/logs/%A_%a.out" in lines
    assert (arr / "logs").is_dir()  # SLURM does not create the --output folder
    run_line = next(line for line in lines if line.startswith("cellshrink run"))
    # the tasks run the folder's own resolved config, written by `cellshrink slurm`
    assert run_line == (f"cellshrink run {arr.resolve()}/config.resolved.toml --out {arr.resolve()} "
                        "--index $SLURM_ARRAY_TASK_ID")
    assert "export NUMBA_NUM_THREADS=1" in script
    assert f"cellshrink merge {arr.resolve()}" in (arr / "merge.sbatch").read_text()

    start = time.perf_counter()
    sub = _run(["sbatch", "--parsable", arr / "cellshrink.sbatch"], slurm_env, timeout=60)
    assert sub.returncode == 0, sub.stderr
    array_id = sub.stdout.strip().split(";")[0]
    sub = _run(["sbatch", "--parsable", f"--dependency=afterok:{array_id}", arr / "merge.sbatch"],
               slurm_env, timeout=60)
    assert sub.returncode == 0, sub.stderr
    merge_id = sub.stdout.strip().split(";")[0]

    waited = _wait(array_id, slurm_env)
    assert waited.returncode == 0, f"array job {array_id}:\n{waited.stdout}{waited.stderr}\n{_logs(arr)}"
    tasks = [line.split() for line in waited.stdout.splitlines() if line.strip()]
    assert sorted(t[1] for t in tasks) == ["0", "1"] and all(t[2:] == ["COMPLETED", "0:0"] for t in tasks)
    waited = _wait(merge_id, slurm_env, 120)
    assert waited.returncode == 0, f"merge job {merge_id}:\n{waited.stdout}{waited.stderr}\n{_logs(arr)}"
    seconds = time.perf_counter() - start

    for folder in ("00_x1.00", "01_x0.50"):
        assert (arr / "states" / folder / "result.json").exists(), _logs(arr)
    assert f"wrote {arr.resolve()}/metrics.csv (2 state(s))" in (arr / "logs" / f"{merge_id}_merge.out").read_text()
    _assert_same_metrics(pool_metrics, arr / "metrics.csv")

    message = f"sbatch array ({array_id}) + merge ({merge_id}): submit -> merged metrics.csv in {seconds:.1f} s"
    print(message)
    slurm_timings.append(message)
    request.node.user_properties.append(("slurm_submit_to_merged_s", round(seconds, 2)))


def test_slurm_submit_end_to_end(slurm_env, pool_metrics, tmp_path, request, slurm_timings):
    arr = tmp_path / "SUB"
    start = time.perf_counter()
    done = _run([_cellshrink(), "slurm", SMOKE, "--out", arr, "--submit"], slurm_env)
    assert done.returncode == 0, done.stdout + done.stderr
    match = re.search(r"submitted array job (\d+); merge job (\d+) runs after it", done.stdout)
    assert match, done.stdout
    array_id, merge_id = match.groups()
    for job_id, timeout_s in ((array_id, WAIT_S), (merge_id, 120)):
        waited = _wait(job_id, slurm_env, timeout_s)
        assert waited.returncode == 0, f"job {job_id}:\n{waited.stdout}{waited.stderr}\n{_logs(arr)}"
    seconds = time.perf_counter() - start
    _assert_same_metrics(pool_metrics, arr / "metrics.csv")

    message = f"cellshrink slurm --submit ({array_id}, merge {merge_id}): submit -> merged in {seconds:.1f} s"
    print(message)
    slurm_timings.append(message)
    request.node.user_properties.append(("slurm_submit_to_merged_s", round(seconds, 2)))


# ----------------------------------------------------------------------------- the drying path
# back-to-back windows, as in test_drying_path.py: both dried states stop at the step budget
CHAIN = ["--set", "drying.start=previous", "--set", "sweep.states=[1.0, 0.7, 0.5]", "--set", "steady.tests_per_window=1"]
CHAIN_FOLDERS = ["00_x1.00", "01_x0.70", "02_x0.50"]


@pytest.fixture(scope="module")
def pool_chain(tmp_path_factory) -> Path:
    """Reference: the drying-path smoke sweep (1.0 -> 0.7 -> 0.5) on the local process pool."""
    out = tmp_path_factory.mktemp("pool_chain") / "POOL"
    done = _run([_cellshrink(), "run", SMOKE, "--out", out, *CHAIN, "--jobs", "2"], _base_env())
    assert done.returncode == 1, done.stdout + done.stderr  # the dried states stop at max_steps
    assert [json.loads((out / "states" / f / "result.json").read_text())["status"] for f in CHAIN_FOLDERS] \
        == ["converged", "max_steps", "max_steps"]
    return out


def _tasks(waited: subprocess.CompletedProcess) -> list[list[str]]:
    """``JOBID TASKID STATE EXITCODE`` lines of slurm_local.sh wait."""
    return [line.split() for line in waited.stdout.splitlines() if line.strip()]


def test_drying_path_job_chain_matches_pool(slurm_env, pool_chain, tmp_path, request, slurm_timings):
    out = tmp_path / "CHAIN"
    done = _run([_cellshrink(), "slurm", SMOKE, "--out", out, *CHAIN], slurm_env)
    assert done.returncode == 0, done.stderr
    script = out / "cellshrink.sbatch"
    assert "#SBATCH --array=0-2%1" in script.read_text().splitlines()  # by hand: one task at a time
    assert "--submit" in done.stdout

    # the task's own guard: state 02 submitted before its predecessor stops, writing nothing for it
    sub = _run(["sbatch", "--parsable", "--array=2", script], slurm_env, timeout=60)
    assert sub.returncode == 0, sub.stderr
    early = sub.stdout.strip().split(";")[0]
    waited = _wait(early, slurm_env, 120)
    assert _tasks(waited) == [[early, "2", "FAILED", "1:0"]], waited.stdout + waited.stderr
    log = (out / "logs" / f"{early}_2.out").read_text()
    assert "state 02 x=0.50 BLOCKED: starts from the steady particles of state 01 x=0.70" in log, log
    assert "Traceback" not in log and not (out / "states" / CHAIN_FOLDERS[2]).exists()

    start = time.perf_counter()
    done = _run([_cellshrink(), "slurm", SMOKE, "--out", out, *CHAIN, "--submit"], slurm_env)
    assert done.returncode == 0, done.stdout + done.stderr
    match = re.search(r"submitted 3 job\(s\), one per state, each after the job of the state it starts from: "
                      r"(\d+) \(state 00\) -> (\d+) \(state 01\) -> (\d+) \(state 02\); merge job (\d+) runs after them",
                      done.stdout)
    assert match, done.stdout
    *jobs, merge_id = match.groups()
    # the last state's job waits for the one before (it cannot have started: state 00 runs for seconds)
    shown = _run(["scontrol", "-o", "show", "job", jobs[2]], slurm_env, timeout=60).stdout
    assert f"Dependency=afterany:{jobs[1]}" in shown, shown
    for index, job in enumerate(jobs):
        waited = _wait(job, slurm_env, WAIT_S)
        # state 00 converges (exit 0); the dried ones stop at max_steps (exit 1) and still hand on
        expected = ["COMPLETED", "0:0"] if index == 0 else ["FAILED", "1:0"]
        assert _tasks(waited) == [[job, str(index), *expected]], f"{waited.stdout}{waited.stderr}\n{_logs(out)}"
    waited = _wait(merge_id, slurm_env, 120)
    assert waited.returncode == 0, f"merge job {merge_id}:\n{waited.stdout}{waited.stderr}\n{_logs(out)}"
    seconds = time.perf_counter() - start

    for k in (1, 2):  # in order: each state's first snapshot after the result of the state before
        before = out / "states" / CHAIN_FOLDERS[k - 1] / "result.json"
        assert before.stat().st_mtime_ns <= (out / "states" / CHAIN_FOLDERS[k] / "snap_00000500.vtu").stat().st_mtime_ns
    assert differences(pool_chain, out) == []  # metrics.csv and every result.json, timing and dates aside

    message = f"drying-path chain {' -> '.join(jobs)} + merge {merge_id}: submit -> merged in {seconds:.1f} s"
    print(message)
    slurm_timings.append(message)
    request.node.user_properties.append(("slurm_chain_submit_to_merged_s", round(seconds, 2)))
