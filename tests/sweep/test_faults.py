"""Faults of real runs: SIGTERM (preemption), SIGKILL at random moments, bitwise checkpoints, crashing workers.

Each test drives ``cellshrink run`` as a subprocess (its own session, so a SIGKILL can take the
driver and its pool workers down together, as a batch system does) on a tiny derived config whose
states run a few seconds each: tight steady-state tolerances keep them from converging early, and
frequent dumps and checkpoints keep file writes going most of the time.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cellshrink import engine
from cellshrink.config import config_hash, resolve_config
from cellshrink.engine.callbacks import Run, SteadyState
from cellshrink.io import results as rio
from cellshrink.sweep.cases import slowest_first

import vtk  # noqa: E402  (a hard requirement: the fault tests read every dump back)

from readers import pvd_entries, read_vtk  # noqa: E402
import run_compare  # noqa: E402
from run_compare import TIMING_STATS  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "configs" / "smoke.toml"
TIMING_COLUMNS = sorted(run_compare.TIMING_COLUMNS)

# converges in ~5000-10000 steps per state (a few seconds), writes a dump every 100 steps and a
# checkpoint every 0.1 s of wall time
LONG = """\
food = "apple"

[resolution]
wall_subdivisions = 2

[steady]
window_tau = 1.0
min_window_s = 0.0
tol_mass = 0.0002
tol_volume = 0.0002
tol_pressure = 0.01
tol_target = 0.1
v_rms_tol_m_s = 0.01
max_steps = 30000

[sweep]
states = [1.0, 0.85, 0.7, 0.55, 0.4]

[output]
dump_every = 100
checkpoint_every_s = 0.1
threads_per_worker = 1
"""
FOLDERS = ["00_x1.00", "01_x0.85", "02_x0.70", "03_x0.55", "04_x0.40"]


def _env() -> dict:
    env = {k: v for k, v in os.environ.items() if k != "SLURM_ARRAY_TASK_ID"}
    env["NUMBA_NUM_THREADS"] = "1"
    return env


def cli(*args, timeout: float = 240) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cellshrink.cli", *map(str, args)], capture_output=True,
                          text=True, env=_env(), cwd=ROOT, timeout=timeout)


def start(*args, argv0: list[str] | None = None) -> subprocess.Popen:
    """``cellshrink ARGS`` in a new session (process group = driver + workers)."""
    cmd = (argv0 or [sys.executable, "-m", "cellshrink.cli"]) + [*map(str, args)]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(),
                            cwd=ROOT, start_new_session=True)


def metrics_without_timing(out: Path) -> pd.DataFrame:
    frame = rio.read_metrics_csv(out / "metrics.csv")
    drop = [c for c in frame.columns if c in TIMING_COLUMNS or c.endswith("_per_s")]
    return frame.drop(columns=drop)


def running(sdir: Path) -> bool:
    """The state has logged engine progress (so it is stepping, past the setup)."""
    try:
        return any(line.startswith("step ") for line in (sdir / "state.log").read_text().splitlines())
    except OSError:
        return False


def wait_for(predicate, timeout: float, what: str, proc: subprocess.Popen | None = None) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"process ended (rc {proc.returncode}) before: {what}\n{proc.stderr.read()}")
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for: {what}")
        time.sleep(0.02)


@pytest.fixture(scope="module")
def long_config(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("cfg") / "long.toml"
    path.write_text(LONG)
    return path


@pytest.fixture(scope="module")
def reference(long_config, tmp_path_factory) -> pd.DataFrame:
    """metrics.csv of an uninterrupted run of the long config."""
    out = tmp_path_factory.mktemp("reference") / "run"
    done = cli("run", long_config, "--out", out, "--jobs", "2")
    assert done.returncode == 0, done.stdout + done.stderr
    frame = metrics_without_timing(out)
    assert list(frame["state_index"]) == list(range(len(FOLDERS))) and frame["converged"].all()
    assert (frame["steps"] > 3000).all()  # long enough to be interrupted
    frame.attrs["out"] = out  # its run folder: the histories to compare with
    return frame


def assert_same_histories(out: Path, reference: pd.DataFrame) -> None:
    """Every state's history.csv is the uninterrupted run's, text for text: a resumed state's history
    continues the part written at its checkpoint, without a gap or a doubled row."""
    for folder in FOLDERS:
        got = (out / "states" / folder / "history.csv").read_text()
        assert got == (reference.attrs["out"] / "states" / folder / "history.csv").read_text(), folder


# ----------------------------------------------------------------------------- SIGTERM
def test_sigterm_checkpoints_then_resumes(long_config, reference, tmp_path):
    out = tmp_path / "run"
    # state 04 finished beforehand: the sweep must skip it, both times
    first = cli("run", long_config, "--out", out, "--index", "4")
    assert first.returncode == 0, first.stderr
    done_result = (out / "states" / FOLDERS[4] / "result.json").read_bytes()

    proc = start("run", long_config, "--out", out, "--jobs", "2")
    # the two states the pool starts first (driest first, 04 skipped); the other two wait
    first_two = [i for i in slowest_first(resolve_config(long_config), list(range(len(FOLDERS)))) if i != 4][:2]
    assert first_two == [3, 2]
    sdirs = [out / "states" / FOLDERS[i] for i in first_two]
    wait_for(lambda: all(running(s) for s in sdirs), 60, "the first two states stepping", proc)
    proc.send_signal(signal.SIGTERM)  # to the driver only: it must forward the stop to its workers
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 143, stdout + stderr
    assert "Traceback" not in stderr
    message = [line for line in stderr.splitlines() if "interrupted" in line]
    assert len(message) == 1, stderr
    assert "SIGTERM" in message[0] and all(f in message[0] for f in FOLDERS[:4]), message  # 00, 01 not started
    assert FOLDERS[4] not in message[0]  # finished before: not left over
    assert "rerun" in message[0]

    checkpoint_steps = {}
    for sdir in sdirs:
        assert not (sdir / "result.json").exists()
        data = rio.read_checkpoint(sdir / "checkpoint.npz", config_hash(resolve_config(long_config),
                                                                         float(sdir.name[4:])))
        assert data is not None, f"{sdir.name}: no checkpoint of this config"
        checkpoint_steps[sdir.name] = int(data["step_count"])
        assert checkpoint_steps[sdir.name] > 0
        assert "interrupted: checkpoint saved at step" in (sdir / "state.log").read_text().splitlines()[-1]
    assert (out / "states" / FOLDERS[4] / "result.json").read_bytes() == done_result

    again = cli("run", long_config, "--out", out, "--jobs", "2")
    assert again.returncode == 0, again.stdout + again.stderr
    assert "state 04 x=0.40 skipped" in again.stdout
    assert (out / "states" / FOLDERS[4] / "result.json").read_bytes() == done_result
    for sdir in sdirs:
        step = checkpoint_steps[sdir.name]
        assert f"resuming from checkpoint at step {step}" in (sdir / "state.log").read_text()
        result = json.loads((sdir / "result.json").read_text())
        assert result["resumed_from_step"] == step
        assert not (sdir / "checkpoint.npz").exists()
    pd.testing.assert_frame_equal(metrics_without_timing(out), reference, check_exact=True)
    assert_same_histories(out, reference)


# ----------------------------------------------------------------------------- SIGKILL
def _temp_files(out: Path) -> set[str]:
    """Temp files of atomic writes (``.*.tmp``) in the state folders."""
    found = set()
    try:
        for entry in os.scandir(out / "states"):
            if entry.is_dir():
                found.update(f"{entry.name}/{n}" for n in os.listdir(entry.path)
                             if n.startswith(".") and n.endswith(".tmp"))
    except OSError:
        pass
    return found


def _checkpoint_lines(out: Path) -> int:
    """Checkpoints written so far, over all states (their state.log lines)."""
    total = 0
    for log in (out / "states").glob("*/state.log"):
        try:
            total += log.read_text().count("# checkpoint at step")
        except OSError:
            pass
    return total


def _kill_during_write(out: Path, proc: subprocess.Popen, timeout: float) -> bool:
    """SIGKILL the run the moment a new atomic write is in flight; True if one was seen."""
    old = _temp_files(out)  # left by earlier kills; the run removes them when it starts a state
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if _temp_files(out) - old:
            os.killpg(proc.pid, signal.SIGKILL)
            return True
    return False


def _kill_group(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.communicate(timeout=60)


def test_sigkill_at_random_moments(long_config, reference, tmp_path):
    out = tmp_path / "run"
    rng = random.Random(20240611)
    kills = []
    cut_writes = 0
    # moments: random delays after launch (startup, stepping, between states), kills the moment an
    # atomic write is in flight, and random moments after a checkpoint, in turn; once 6 kills have
    # landed, one right after the driver announces the end of the states (at the merge)
    for attempt in range(16):
        mode = ("random", "write", "checkpointed")[attempt % 3]
        if sum(hit for _, hit in kills) >= 6:
            mode = "merge"
        proc = start("run", long_config, "--out", out, "--jobs", "2")
        if mode == "random":
            delay = rng.uniform(0.5, 4.0)
            try:
                proc.wait(timeout=delay)
            except subprocess.TimeoutExpired:
                pass
            hit = proc.poll() is None
        elif mode == "checkpointed":
            # a random moment after a new checkpoint: on a loaded machine the launch delays above can
            # all fall in the start-up, and then no kill would leave a checkpoint to resume from
            before = _checkpoint_lines(out)
            deadline = time.monotonic() + 120
            while _checkpoint_lines(out) <= before and proc.poll() is None and time.monotonic() < deadline:
                time.sleep(0.02)
            time.sleep(rng.uniform(0.0, 0.5))
            hit = proc.poll() is None
        elif mode == "write":
            before = _temp_files(out)
            hit = _kill_during_write(out, proc, 30)
            proc.wait(timeout=60)
            cut_writes += bool(_temp_files(out) - before)  # the write was cut: its temp file is left
        else:
            seen = threading.Event()

            def watch():
                for line in proc.stdout:
                    if "state(s):" in line:
                        seen.set()
                        return

            threading.Thread(target=watch, daemon=True).start()
            hit = seen.wait(120) and proc.poll() is None
        _kill_group(proc)
        kills.append((mode, hit))
        if mode == "merge":
            break
    assert sum(hit for mode, hit in kills if mode != "merge") >= 5, kills
    assert any(hit for mode, hit in kills if mode == "write"), kills
    assert cut_writes >= 1, f"no kill landed inside a write: {kills}"  # a temp file outlived its writer
    for _ in range(10):  # rerun until complete
        done = cli("run", long_config, "--out", out, "--jobs", "2")
        if done.returncode == 0:
            break
        assert done.returncode != 2 and "Traceback" not in done.stderr, done.stderr
    assert done.returncode == 0, done.stdout + done.stderr

    # metrics.csv: complete, no duplicated or half-written row, same numbers as without kills
    text = (out / "metrics.csv").read_text()
    assert text.endswith("\n") and len(text.splitlines()) == 1 + len(FOLDERS)
    widths = {len(line.split(",")) for line in text.splitlines()}
    assert len(widths) == 1, widths
    frame = rio.read_metrics_csv(out / "metrics.csv")
    assert len(frame) == len(FOLDERS) and frame["state_index"].is_unique
    pd.testing.assert_frame_equal(metrics_without_timing(out), reference, check_exact=True)
    assert_same_histories(out, reference)

    logs = "".join((out / "states" / f / "state.log").read_text() for f in FOLDERS)
    assert "resuming from checkpoint at step" in logs  # the kills did cut states short
    leftovers = [p for p in out.rglob(".*.tmp")]
    assert not leftovers, leftovers
    for folder in FOLDERS:
        sdir = out / "states" / folder
        result = json.loads((sdir / "result.json").read_text())
        assert not (sdir / "checkpoint.npz").exists() and not (sdir / "failed.json").exists()
        n = result["stats"]["n_fluid"] + result["stats"]["n_wall"]
        dumps = sorted(sdir.glob("*.vtu")) + sorted(sdir.glob("*.vtp"))
        assert (sdir / "final.vtu") in dumps and (sdir / "final.vtp") in dumps
        for path in dumps:
            data = read_vtk(path)
            assert data.GetNumberOfPoints() == n, path
            assert data.GetPointData().GetArray("pressure").GetNumberOfTuples() == n, path
        for pvd, ext in (("particles_vtu.pvd", "vtu"), ("particles_vtp.pvd", "vtp")):
            entries = pvd_entries(sdir / pvd)
            files = [f for _, f in entries]
            times = [t for t, _ in entries]
            assert times == sorted(times) and len(set(files)) == len(files), (folder, pvd)
            assert files[-1] == f"final.{ext}"
            # the collection lists exactly the dumps on disk, each readable
            assert sorted(files) == sorted(p.name for p in sdir.glob(f"*.{ext}")), (folder, pvd)


# ----------------------------------------------------------------------------- checkpoint restore
def test_checkpoint_restore_bitwise_through_npz(tmp_path):
    params = resolve_config(SMOKE).params
    nominal = 0.5  # estimate start; the turgor filter and the steady windows are all in play
    digest = "test-digest"
    path = tmp_path / "ckpt.npz"

    def advance(s, steady, steps):  # the stepping of run_state: a step, then the steady-window bookkeeping
        run = Run(s, steady.window)
        hooks = engine.density_hooks(s)
        for _ in range(steps):
            engine.step(s, hooks)
            steady.after_step(run)

    sim = engine.new_state(params, nominal)
    window = sim.targets.window
    steady = SteadyState(sim, window)
    advance(sim, steady, 1200)  # past the first steady window (820 steps of the moisture-mode smoke state)
    assert len(steady.means) >= 1 and steady.sums[4] > 0 and sim.rebuilds > 1
    rio.write_checkpoint(path, {**sim.checkpoint(), **steady.to_arrays()}, digest)
    data = rio.read_checkpoint(path, digest)
    restored = engine.restore_state(params, data)
    steady_restored = SteadyState(restored, window)
    steady_restored.load(data)
    advance(sim, steady, 400)
    advance(restored, steady_restored, 400)
    ours, theirs = sim.checkpoint(), restored.checkpoint()
    for name in ("x", "v", "rho", "m", "l0", "area0", "acc", "turgor_filtered", "x_ref", "limiter_counts"):
        assert np.array_equal(ours[name], theirs[name]), name
    for name in ("t", "dt", "h", "step_count", "turgor", "volume", "mass_delivered", "rebuilds", "limiter"):
        assert getattr(sim, name) == getattr(restored, name), name
    assert steady.start == steady_restored.start
    assert np.array_equal(steady.sums, steady_restored.sums)
    assert len(steady.means) == len(steady_restored.means)
    assert all(np.array_equal(a, b) for a, b in zip(steady.means, steady_restored.means))

    # the whole state through run_state: stop after 500 steps, checkpoint via the writer, resume
    reference = engine.run_state(params, nominal)
    calls = []
    stopped = engine.run_state(params, nominal, callbacks=[
        engine.Stop(lambda: len(calls) >= 500 or calls.append(1)),
        engine.Checkpoint(lambda arrays: rio.write_checkpoint(path, arrays, digest), 0.0)])
    assert stopped.status == "interrupted"
    data = rio.read_checkpoint(path, digest)
    assert int(data["step_count"]) == 501
    resumed = engine.run_state(params, nominal, resume=data)
    assert resumed.status == reference.status and resumed.converged == reference.converged
    assert resumed.metrics == reference.metrics
    for name in ("positions", "velocities", "masses", "densities", "pressures"):
        assert np.array_equal(getattr(resumed.final, name), getattr(reference.final, name)), name
    assert resumed.final.time == reference.final.time and resumed.final.step == reference.final.step
    timing = TIMING_STATS
    assert {k: v for k, v in resumed.stats.items() if k not in timing} == \
        {k: v for k, v in reference.stats.items() if k not in timing}


# ----------------------------------------------------------------------------- crashing workers
# Applied at import: with the spawn pool each worker imports this file as __mp_main__, so the patch
# reaches the worker that runs the state.
WRAPPER = """\
import os, signal
import numpy as np
from cellshrink.engine import rhs

MODE = {mode!r}
_evaluate = rhs.evaluate


def _patched(s):
    _evaluate(s)
    if s.targets.nominal == 0.5 and s.step_count >= 300:
        if MODE == "nan":
            s.acc[3, 0] = np.nan  # non-finite force on one fluid particle
        else:
            os.kill(os.getpid(), signal.SIGKILL)  # the worker dies outright (OOM killer, segfault)


rhs.evaluate = _patched

if __name__ == "__main__":
    from cellshrink.cli import app
    app(prog_name="cellshrink")
"""


@pytest.mark.parametrize("mode", ["nan", "kill"])
def test_crashing_worker_fails_its_state_only(tmp_path, mode):
    wrapper = tmp_path / "crashing_cellshrink.py"
    wrapper.write_text(textwrap.dedent(WRAPPER.format(mode=mode)))
    out = tmp_path / "run"
    proc = start("run", SMOKE, "--out", out, "--jobs", "2", argv0=[sys.executable, str(wrapper)])
    try:
        stdout, stderr = proc.communicate(timeout=180)
    except subprocess.TimeoutExpired:
        _kill_group(proc)
        raise AssertionError("the sweep hung after a worker crashed")
    assert proc.returncode == 1, stdout + stderr
    assert "Traceback" not in stderr
    good, bad = out / "states" / "00_x1.00", out / "states" / "01_x0.50"
    assert json.loads((good / "result.json").read_text())["converged"] is True
    assert not (bad / "result.json").exists()
    failed = json.loads((bad / "failed.json").read_text())
    assert failed["state_index"] == 1 and failed["state_nominal"] == 0.5
    assert "state 01 x=0.50 FAILED" in stdout
    assert "FAILED" in (bad / "state.log").read_text().splitlines()[-1]
    if mode == "nan":
        assert "non-finite" in failed["message"] and "at step 300" in failed["message"], failed
        n = json.loads((good / "result.json").read_text())["stats"]["n_wall"]
        for name in ("failure.vtu", "failure.vtp"):
            data = read_vtk(bad / name)
            assert data.GetNumberOfPoints() > n
            assert data.GetPointData().GetArray("velocity").GetNumberOfComponents() == 3
    else:
        assert "died" in failed["message"], failed
    # metrics.csv still gets the finished state; the failed one is reported missing
    frame = rio.read_metrics_csv(out / "metrics.csv")
    assert list(frame["state_index"]) == [0]
