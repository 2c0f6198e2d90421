"""Shared fixtures: a real one-node SLURM cluster for the tests marked ``slurm``.

The cluster is scripts/slurm_local.sh (munged + slurmctld + slurmd on 127.0.0.1, Debian packages
installed with apt-get when missing). It needs root. The fixture skips, with the reason, when:

* ``CELLSHRINK_SKIP_SLURM=1`` is set,
* the user is not root,
* the SLURM/munge binaries are missing and there is no apt-get to install them,
* the cluster does not come up (e.g. apt-get has no network).

With ``CELLSHRINK_REQUIRE_SLURM=1`` (set by .ci/run) those skips are failures instead, so CI
cannot pass by silently skipping the SLURM test.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SLURM_LOCAL = ROOT / "scripts" / "slurm_local.sh"
SLURM_BINARIES = ("munged", "slurmctld", "slurmd", "sbatch", "squeue", "scontrol")
SLURM_TIMINGS = pytest.StashKey[list]()


def pytest_configure(config):
    config.addinivalue_line(
        "markers",
        "slurm: submits real SLURM job arrays to a local one-node cluster (scripts/slurm_local.sh); "
        "needs root, skipped otherwise or with CELLSHRINK_SKIP_SLURM=1",
    )
    config.stash[SLURM_TIMINGS] = []


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    lines = config.stash.get(SLURM_TIMINGS, [])
    if lines:
        terminalreporter.section("SLURM timings")
        for line in lines:
            terminalreporter.write_line(line)


def _unavailable(reason: str):
    if os.environ.get("CELLSHRINK_REQUIRE_SLURM") == "1":
        pytest.fail(f"SLURM required (CELLSHRINK_REQUIRE_SLURM=1) but unavailable: {reason}", pytrace=False)
    pytest.skip(reason)


def _have(binary: str) -> bool:
    return shutil.which(binary) is not None or any(Path(d, binary).exists() for d in ("/usr/sbin", "/sbin"))


def _script(*args: str, timeout: float) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", str(SLURM_LOCAL), *args], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


def _parse_env(stdout: str) -> dict[str, str]:
    env = {}
    for line in stdout.splitlines():
        if line.startswith("export ") and "=" in line:
            key, value = line[len("export "):].split("=", 1)
            env[key.strip()] = value.strip()
    return env


@pytest.fixture(scope="session")
def slurm_cluster(request):
    """The env of a running local SLURM (``{"SLURM_CONF": ..., "SLURM_LOCAL_DIR": ...}``).

    Starts the cluster only if it is not already running, and at the end of the session stops it
    only if this fixture started it.
    """
    if os.environ.get("CELLSHRINK_SKIP_SLURM") == "1":
        pytest.skip("CELLSHRINK_SKIP_SLURM=1")
    if not SLURM_LOCAL.exists():
        _unavailable(f"{SLURM_LOCAL} not found")
    if not shutil.which("bash"):
        _unavailable("no bash")
    if os.geteuid() != 0:
        _unavailable("the local SLURM cluster (scripts/slurm_local.sh) needs root")
    missing = [b for b in SLURM_BINARIES if not _have(b)]
    if missing and not shutil.which("apt-get"):
        _unavailable(f"SLURM binaries missing ({', '.join(missing)}) and no apt-get to install them")

    status = _script("status", timeout=60)
    started = False
    if status.returncode == 0:  # already running and healthy (e.g. started by hand): reuse it
        done = _script("env", timeout=30)
    else:
        done = _script("start", timeout=900)  # may apt-get install the packages first
        started = done.returncode == 0
        if not started:
            logs = _script("logs", timeout=60)
            # a partly started cluster is ours to clean up
            _script("stop", timeout=120)
            _unavailable(f"scripts/slurm_local.sh start failed (exit {done.returncode}):\n"
                         f"{done.stderr[-3000:]}\n{logs.stderr[-3000:]}")
    env = _parse_env(done.stdout)
    if "SLURM_CONF" not in env:
        _unavailable(f"scripts/slurm_local.sh printed no SLURM_CONF: {done.stdout!r} {done.stderr[-2000:]}")
    try:
        yield env
    finally:
        if started:
            stop = _script("stop", timeout=180)
            if stop.returncode != 0:
                print(f"scripts/slurm_local.sh stop failed (exit {stop.returncode}): {stop.stderr[-2000:]}")


@pytest.fixture
def slurm_timings(request) -> list:
    """Lines appended here are printed in a "SLURM timings" section at the end of the session."""
    return request.config.stash[SLURM_TIMINGS]
