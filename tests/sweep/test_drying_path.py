"""The drying path (``drying.start = "previous"``) through the real command line.

The smoke cell with three states, 1.0 -> 0.7 -> 0.5, each dried state starting from the steady
particles of the state before it. With that config the two dried states reach steady.max_steps
(4000 steps) before the smoke tolerances are met: they are finished but not converged, so a run
exits 1, and each hands its particles on all the same (that is part of what is tested). Seconds
per run; one numba thread, so the engine is deterministic and the drivers must agree bit for bit.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from cellshrink.config import config_hash, resolve_config
from cellshrink.io import results as rio
from cellshrink.sweep.cases import state_digests
from clitools import SMOKE, cli, env_for, one_line
from run_compare import differences

# tested at the ends of back-to-back windows (steady.tests_per_window = 1): so both dried states
# reach the step budget unconverged (tested every quarter window the 0.5 state converges, at 3 689 steps)
CHAIN = ["--set", "drying.start=previous", "--set", "sweep.states=[1.0, 0.7, 0.5]", "--set", "steady.tests_per_window=1"]
FOLDERS = ["00_x1.00", "01_x0.70", "02_x0.50"]


def run_chain(out: Path, *args) -> subprocess.CompletedProcess:
    return cli("run", SMOKE, "--out", out, *CHAIN, *args)


def result(out: Path, folder: str) -> dict:
    return json.loads((out / "states" / folder / "result.json").read_text())


@pytest.fixture(scope="module")
def pool_chain(tmp_path_factory) -> Path:
    """The chain on the process pool (the reference of the other drivers)."""
    out = tmp_path_factory.mktemp("pool") / "run"
    done = run_chain(out, "--jobs", "2")
    assert done.returncode == 1, done.stdout + done.stderr  # two states at max_steps
    assert "1 at a time (drying.start = 'previous'" in done.stdout, done.stdout
    assert "Traceback" not in done.stderr and "BLOCKED" not in done.stdout + done.stderr
    return out


def test_pool_runs_a_chain_that_hands_on_its_particles(pool_chain):
    results = [result(pool_chain, f) for f in FOLDERS]
    assert [r["status"] for r in results] == ["converged", "max_steps", "max_steps"]
    assert [r["start_mode"] for r in results] == ["fresh", "previous", "previous"]
    for k in (1, 2):
        before, state = results[k - 1], results[k]
        sdir = pool_chain / "states" / FOLDERS[k - 1]
        # the file the successor started from, read back bit for bit, is the one the result names
        particles = rio.read_particles(sdir / "final_particles.npz")
        assert sorted(particles) == ["m", "rho", "v", "x"] and particles["x"].dtype == np.float64
        assert rio.particles_digest(particles) == before["final_particles"]["sha256"]
        assert state["started_from"] == {"state_index": k - 1, "state_nominal": before["state_nominal"],
                                         "folder": FOLDERS[k - 1], "config_hash": before["config_hash"],
                                         "status": before["status"], "converged": before["converged"],
                                         "particles_sha256": before["final_particles"]["sha256"]}
        # it really started there: its first history sample holds the predecessor's steady fluid mass
        # (within the transfer of 20 steps), not its own target 0.7 or 0.5 of it
        first = float((pool_chain / "states" / FOLDERS[k] / "history.csv").read_text().splitlines()[1].split(",")[4])
        assert first == pytest.approx(before["metrics"]["fluid_mass_kg"], rel=0.01)
        # in order: its first snapshot was written after the predecessor's result.json
        assert ((pool_chain / "states" / FOLDERS[k - 1] / "result.json").stat().st_mtime_ns
                <= (pool_chain / "states" / FOLDERS[k] / "snap_00000500.vtu").stat().st_mtime_ns)
    # the moisture law took the fluid to each state's target: X/X0 within the smoke tolerance
    fresh = results[0]["metrics"]["fluid_mass_kg"]
    for r in results[1:]:
        assert r["metrics"]["fluid_mass_kg"] / fresh == pytest.approx(r["state_nominal"], rel=0.02)
    # identities: the fresh state's is the plain config hash; each dried one chains the one before
    rc = resolve_config(SMOKE, CHAIN[1::2])
    assert [r["config_hash"] for r in results] == state_digests(rc)
    assert results[0]["config_hash"] == config_hash(rc, 1.0) != results[1]["config_hash"]


def test_serial_chain_equals_pool_chain(pool_chain, tmp_path):
    out = tmp_path / "serial"
    done = run_chain(out, "--jobs", "1")
    assert done.returncode == 1, done.stdout + done.stderr
    assert differences(pool_chain, out) == []  # metrics.csv and every result.json, timing and dates aside
    again = run_chain(out, "--jobs", "2")  # all finished: skipped, nothing rewritten
    assert again.returncode == 1 and again.stdout.count("skipped (result.json matches the config") == 3


def test_index_before_its_predecessor_is_blocked(pool_chain, tmp_path):
    out = tmp_path / "tasks"
    done = run_chain(out, "--index", "2")
    assert done.returncode == 1
    line = one_line(done.stderr)
    assert line.startswith("state 02 x=0.50 BLOCKED: starts from the steady particles of state 01 x=0.70")
    assert "no result of this config (not run)" in line and "--index 1" in line
    assert not (out / "states" / FOLDERS[2]).exists() and not (out / "metrics.csv").exists()
    for index in (0, 1, 2):  # the array tasks in order: the pool's numbers
        done = run_chain(out, "--index", str(index))
        assert done.returncode == (0 if index == 0 else 1), done.stdout + done.stderr
        assert "BLOCKED" not in done.stderr
    assert differences(pool_chain, out) == []


def test_a_first_state_that_is_not_fresh_is_bad_input(tmp_path):
    done = cli("run", SMOKE, "--out", tmp_path / "run", "--set", "drying.start=previous",
               "--set", "sweep.states=[0.7, 1.0]")
    assert done.returncode == 2
    assert "has no state before it to start from; put the fresh state 1.0 first" in one_line(done.stderr)
    assert not (tmp_path / "run").exists()


def test_digest_follows_the_states_before(tmp_path):
    a = resolve_config(SMOKE, ["drying.start=previous", "sweep.states=[1.0, 0.7, 0.5]"])
    b = resolve_config(SMOKE, ["drying.start=previous", "sweep.states=[1.0, 0.6, 0.5]"])
    da, db = state_digests(a), state_digests(b)
    assert da[0] == db[0] and da[2] != db[2]  # same physics and nominal, another predecessor
    estimate = resolve_config(SMOKE, ["sweep.states=[1.0, 0.7, 0.5]"])
    assert state_digests(estimate) == [config_hash(estimate, x) for x in (1.0, 0.7, 0.5)]  # unchanged


def test_a_rerun_predecessor_makes_its_successors_stale(pool_chain, tmp_path):
    """A predecessor rerun with another outcome: its successors are not reused silently."""
    import shutil

    out = tmp_path / "run"
    shutil.copytree(pool_chain, out)
    sdir = out / "states" / FOLDERS[0]
    particles = rio.read_particles(sdir / "final_particles.npz")
    particles["x"][0, 0] += 1e-12  # as if state 00 had been rerun (--force) by another version
    data = result(out, FOLDERS[0])
    data["final_particles"]["sha256"] = rio.write_particles(sdir / "final_particles.npz", particles)
    rio.write_json(sdir / "result.json", data)

    merged = cli("merge", out)
    assert merged.returncode == 1
    summary = json.loads((out / "metrics.json").read_text())
    assert [(m["folder"], m["reason"].split(":")[0]) for m in summary["missing"]] == [(FOLDERS[1], "stale"),
                                                                                      (FOLDERS[2], "stale")]
    assert "started from another result of 00_x1.00" in summary["missing"][0]["reason"]
    slurm = cli("slurm", SMOKE, "--out", out, *CHAIN)
    assert slurm.returncode == 0, slurm.stderr
    assert "2 array task(s) for 2 of 3 states" in slurm.stdout
    assert "#SBATCH --array=1-2%1" in (out / "cellshrink.sbatch").read_text()
    # a damaged hand-on file blocks the successor instead of starting it from something else
    (sdir / "final_particles.npz").write_bytes(b"not a zip")
    done = run_chain(out, "--index", "1")
    assert done.returncode == 1
    assert "has no final_particles.npz that matches its result.json" in one_line(done.stderr)
    assert result(out, FOLDERS[1])["started_from"]["particles_sha256"] != data["final_particles"]["sha256"]


# ----------------------------------------------------------------------------- SIGTERM, SIGKILL
def _start(out: Path) -> subprocess.Popen:
    """The chain on the pool in its own session, with a checkpoint every 0.1 s of wall time."""
    cmd = [sys.executable, "-m", "cellshrink.cli", "run", str(SMOKE), "--out", str(out), *CHAIN,
           "--set", "output.checkpoint_every_s=0.1", "--jobs", "2"]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env_for(),
                            start_new_session=True)


def _wait_for_checkpoint(out: Path, folder: str, proc: subprocess.Popen, timeout: float = 120) -> None:
    log = out / "states" / folder / "state.log"
    deadline = time.monotonic() + timeout
    while True:
        try:
            if "# checkpoint at step" in log.read_text():
                return
        except OSError:
            pass
        assert proc.poll() is None, f"the run ended before {folder} checkpointed: {proc.communicate()}"
        assert time.monotonic() < deadline, f"no checkpoint of {folder}"
        time.sleep(0.01)


def test_a_killed_chain_resumes_state_by_state(pool_chain, tmp_path):
    out = tmp_path / "run"
    proc = _start(out)
    _wait_for_checkpoint(out, FOLDERS[1], proc)
    proc.send_signal(signal.SIGTERM)  # the driver only: it stops its worker and does not start state 02
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 143, stdout + stderr
    message = [line for line in stderr.splitlines() if "interrupted by SIGTERM" in line]
    assert len(message) == 1 and "01_x0.70, 02_x0.50" in message[0], stderr
    assert (out / "states" / FOLDERS[1] / "checkpoint.npz").exists()
    assert not (out / "states" / FOLDERS[2]).exists()

    proc = _start(out)  # resumes state 01; SIGKILL (driver and worker) once state 02 has a checkpoint
    _wait_for_checkpoint(out, FOLDERS[2], proc)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    assert not (out / "states" / FOLDERS[2] / "result.json").exists()

    done = run_chain(out, "--jobs", "2")
    assert done.returncode == 1, done.stdout + done.stderr
    assert "state 00 x=1.00 skipped" in done.stdout and "state 01 x=0.70 skipped" in done.stdout
    for folder in FOLDERS[1:]:
        log = (out / "states" / folder / "state.log").read_text()
        assert "resuming from checkpoint at step" in log, folder
        assert result(out, folder)["resumed_from_step"] > 0
        assert not (out / "states" / folder / "checkpoint.npz").exists()
    assert [d for d in differences(pool_chain, out) if ":resumed_from_step:" not in d] == []
    for folder in FOLDERS:  # the histories too, text for text
        assert ((out / "states" / folder / "history.csv").read_text()
                == (pool_chain / "states" / folder / "history.csv").read_text()), folder


# Applied at import: each spawn worker imports this file as __mp_main__, so the patch reaches it.
DYING_WORKER = """\
import os, signal
from cellshrink.engine import rhs

_evaluate = rhs.evaluate


def _patched(s):
    _evaluate(s)
    if s.targets.nominal == 0.7 and s.step_count >= 300:
        os.kill(os.getpid(), signal.SIGKILL)  # the worker of state 01 dies outright


rhs.evaluate = _patched

if __name__ == "__main__":
    from cellshrink.cli import app
    app(prog_name="cellshrink")
"""


def test_a_failed_link_blocks_the_rest_of_the_chain(tmp_path):
    wrapper = tmp_path / "dying_cellshrink.py"
    wrapper.write_text(DYING_WORKER)
    out = tmp_path / "run"
    done = subprocess.run([sys.executable, str(wrapper), "run", str(SMOKE), "--out", str(out), *CHAIN, "--jobs", "2"],
                          capture_output=True, text=True, env=env_for(), timeout=180)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "state 01 x=0.70 FAILED: worker process" in done.stdout
    blocked = [line for line in done.stderr.splitlines() if "BLOCKED" in line]
    assert blocked == ["state 02 x=0.50 BLOCKED: starts from the steady particles of state 01 x=0.70 "
                       "(drying.start = 'previous'), which has no result of this config (failed (see "
                       "01_x0.70/failed.json)); run state 01 first (--index 1), or the whole sweep"], done.stderr
    assert "Traceback" not in done.stderr
    assert (out / "states" / FOLDERS[0] / "result.json").exists()
    assert (out / "states" / FOLDERS[1] / "failed.json").exists() and not (out / "states" / FOLDERS[2]).exists()
    assert "1 blocked" in done.stdout


HYBRID = ["--set", "drying.start=path_below_rest", "--set", "sweep.states=[1.0, 0.5, 0.2, 0.1]"]


def test_path_below_rest_chains_only_the_buckled_states(tmp_path):
    """drying.start = "path_below_rest" on the smoke cell (X_rest 0.124 by mass; 0.1 is the only state
    whose estimate is a compressed sphere): 1.0, 0.5 and 0.2 start on their own, side by side, with the
    numbers of the estimate start; 0.1 starts from the steady particles of 0.2, whose fluid count is
    that of 0.2's own estimate, not the fresh layout's."""
    rc = resolve_config(SMOKE, HYBRID[1::2])
    from cellshrink.sweep.cases import expand_states
    assert [(c.start, c.after) for c in expand_states(rc)] == [("fresh", None), ("estimate", None),
                                                                ("estimate", None), ("previous", 2)]
    from cellshrink.sweep.chain import dependencies, parallel_width
    assert dependencies(rc, [0, 1, 2, 3]) == {3: 2} and parallel_width(rc, [0, 1, 2, 3]) == 3  # the job chain
    out = tmp_path / "hybrid"
    done = cli("run", SMOKE, "--out", out, *HYBRID, "--jobs", "2")
    assert done.returncode in (0, 1), done.stdout + done.stderr
    assert "2 at a time" in done.stdout and "Traceback" not in done.stderr and "BLOCKED" not in done.stderr
    folders = ["00_x1.00", "01_x0.50", "02_x0.20", "03_x0.10"]
    results = [result(out, f) for f in folders]
    assert [r["start_mode"] for r in results] == ["fresh", "estimate", "estimate", "previous"]
    assert results[3]["started_from"]["state_index"] == 2
    assert results[3]["started_from"]["particles_sha256"] == results[2]["final_particles"]["sha256"]
    particles = rio.read_particles(out / "states" / folders[2] / "final_particles.npz")
    assert particles["x"].shape[0] == results[2]["stats"]["n_fluid"] + results[2]["stats"]["n_wall"]
    assert results[2]["stats"]["n_fluid"] != results[0]["stats"]["n_fluid"]
    assert results[3]["stats"]["n_fluid"] == results[2]["stats"]["n_fluid"]
    # the states above the rest size are those of the plain estimate start, bit for bit
    plain = tmp_path / "plain"
    done = cli("run", SMOKE, "--out", plain, "--set", "sweep.states=[1.0, 0.5, 0.2, 0.1]", "--states", "0.5,0.2")
    for f in folders[1:3]:
        assert result(plain, f)["metrics"] == result(out, f)["metrics"]
    # the same numbers state by state, as SLURM array tasks would run them
    tasks = tmp_path / "tasks"
    for index in range(4):
        done = cli("run", SMOKE, "--out", tasks, *HYBRID, "--index", str(index))
        assert "BLOCKED" not in done.stderr, done.stderr
    assert differences(out, tasks) == []
