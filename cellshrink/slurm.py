"""SLURM job scripts for a sweep: one array task per state, then a dependent merge job.

Both scripts run on the run folder's own ``config.resolved.toml`` (written by ``cellshrink slurm``
before the scripts): editing the source config after submitting changes nothing the tasks compute.

The drying path (``drying.start = "previous"``): each dried state starts from the steady particles
of the state before it, so the states must run in order. An array throttled to one task at a time
(``--array=0-9%1``, the script's own directive) runs them in index order in practice, but SLURM
does not promise that order. :func:`submit_chain` (``cellshrink slurm --submit``) is robust: it
submits the same script once per state as a one-task array (``--array=K``), each job with
``--dependency=afterany`` on the job of the state before. ``afterany``, not ``afterok``: a state that
reaches ``steady.max_steps`` exits 1 but hands on its particles, and the task itself decides
(``cellshrink run --index K`` stops, exit 1 and nothing written, when its predecessor has no result),
so a chain never waits forever on a dependency that can no longer be met.
"""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from .config import RunConfig
from .io.atomic import atomic_write_text
from .io.run_folder import ARRAY_SCRIPT, MERGE_SCRIPT, RunFolder

_TIME = re.compile(r"^(\d+-)?\d{1,3}(:\d{2}){0,2}$")
_NAME = re.compile(r"^[A-Za-z0-9_.+@-]+$")  # account, QOS and partition names
# options cellshrink sets itself; an --sbatch-arg may not override them
_OWN_OPTIONS = ("--array", "-a", "--output", "-o", "--chdir", "-D", "--dependency", "-d", "--job-name", "-J",
                "--parsable", "--kill-on-invalid-dep")


@dataclass(frozen=True)
class SlurmOptions:
    partition: str | None = None
    time: str | None = None  # HH:MM:SS (or D-HH:MM:SS)
    cpus_per_task: int | None = None  # default: output.threads_per_worker
    mem: str | None = None  # e.g. 4G
    account: str | None = None
    qos: str | None = None
    extra: tuple[str, ...] = ()  # further sbatch options, e.g. --constraint=skylake (both scripts)


def check_options(options: SlurmOptions) -> None:
    """ValueError (one line) for options sbatch would reject."""
    if options.time is not None and not _TIME.match(options.time):
        raise ValueError(f"--time {options.time!r}: expected HH:MM:SS or D-HH:MM:SS")
    if options.cpus_per_task is not None and options.cpus_per_task < 1:
        raise ValueError(f"--cpus-per-task {options.cpus_per_task}: must be >= 1")
    if options.mem is not None and not re.match(r"^\d+[KMGT]?B?$", options.mem, re.I):
        raise ValueError(f"--mem {options.mem!r}: expected a size such as 4G or 4000M")
    for flag, value in (("--partition", options.partition), ("--account", options.account),
                        ("--qos", options.qos)):
        if value is not None and not _NAME.match(value):
            raise ValueError(f"{flag} {value!r}: expected a SLURM name (letters, digits, _ . + @ -)")
    for arg in options.extra:
        check_sbatch_arg(arg)


def check_sbatch_arg(arg: str) -> None:
    """ValueError for an --sbatch-arg that is not one sbatch option or overrides one cellshrink sets."""
    if not arg.startswith("-") or any(c in arg for c in "\n\r\0"):
        raise ValueError(f"--sbatch-arg {arg!r}: expected one sbatch option such as --constraint=skylake")
    flag = arg.split("=", 1)[0].split(" ", 1)[0]
    if flag in _OWN_OPTIONS:
        raise ValueError(f"--sbatch-arg {arg!r}: {flag} is set by cellshrink itself; allowed: any other sbatch "
                         "option, e.g. --constraint=skylake, --mail-type=END, --exclusive")


def _header(job_name: str, log_dir: Path, options: SlurmOptions, cpus: int) -> list[str]:
    # --chdir: the job must not depend on the submitter's working folder, which may not exist
    # on the compute node (the output folder has to be on shared storage anyway).
    lines = ["#!/bin/bash", f"#SBATCH --job-name={job_name}", f"#SBATCH --output={log_dir}/%A_%a.out",
             f"#SBATCH --chdir={log_dir.parent}", f"#SBATCH --cpus-per-task={cpus}", "#SBATCH --ntasks=1"]
    for flag, value in (("partition", options.partition), ("account", options.account), ("qos", options.qos),
                        ("time", options.time), ("mem", options.mem)):
        if value:
            lines.append(f"#SBATCH --{flag}={value}")
    lines += [f"#SBATCH {arg}" for arg in options.extra]
    return lines


def _entry_point_dirs() -> list[Path]:
    """Folders to put first on the job's PATH: this Python's bin folder (a venv, conda or pyenv
    environment), then the folder of the ``cellshrink`` script on PATH if it is elsewhere
    (e.g. ``pip install --user`` puts it in ~/.local/bin)."""
    dirs = [Path(sys.executable).parent]
    found = shutil.which("cellshrink")
    if found and not (dirs[0] / "cellshrink").exists():
        dirs.append(Path(found).resolve().parent)
    return list(dict.fromkeys(dirs))


def _environment(threads: int) -> list[str]:
    """Shell lines that make the job independent of the submitter's environment.

    Batch jobs start with whatever environment the site gives them (``--export=NONE`` or a login
    shell with another Python on PATH), so the script sets PATH itself, and if ``cellshrink`` is
    still not found it falls back to running this interpreter on the package.
    """
    path = ":".join(shlex.quote(str(d)) for d in _entry_point_dirs())
    python = shlex.quote(sys.executable)
    return [
        "set -euo pipefail",
        f"export PATH={path}:$PATH  # the environment cellshrink was installed in",
        f"export NUMBA_NUM_THREADS={threads} OMP_NUM_THREADS=1",
        f'command -v cellshrink >/dev/null || cellshrink() {{ {python} -m cellshrink.cli "$@"; }}',
    ]


def array_spec(indices: list[int]) -> str:
    """``--array`` ranges: [0, 1, 2, 5, 7, 8] → ``0-2,5,7-8``."""
    parts, start = [], None
    for i, value in enumerate(indices):
        if start is None:
            start = value
        if i + 1 == len(indices) or indices[i + 1] != value + 1:
            parts.append(f"{start}" if start == value else f"{start}-{value}")
            start = None
    return ",".join(parts)


def write_scripts(run_config: RunConfig, out_dir: Path, options: SlurmOptions,
                  indices: list[int] | None = None, chained: bool = False) -> tuple[Path, Path]:
    """Write ``cellshrink.sbatch`` (one array task per state of ``indices``, default all; with
    ``chained``, the drying path, throttled to one task at a time) and ``merge.sbatch`` into ``out_dir``.

    Both run on ``out_dir/config.resolved.toml``, which must exist (see
    :func:`cellshrink.sweep.output.prepare_output`)."""
    out_dir = Path(out_dir).resolve()
    folder = RunFolder(out_dir)
    log_dir = folder.slurm_logs
    log_dir.mkdir(parents=True, exist_ok=True)
    threads = run_config.output.threads_per_worker
    cpus = options.cpus_per_task or threads
    stem = run_config.source.stem if run_config.source is not None else out_dir.name
    n = len(run_config.states)

    run = ["cellshrink", "run", str(folder.resolved_config), "--out", str(out_dir)]
    run_line = " ".join(shlex.quote(a) for a in run) + " --index $SLURM_ARRAY_TASK_ID"

    array = _header(f"cellshrink-{stem}", log_dir, options, cpus)
    todo = list(range(n)) if not indices else sorted(indices)
    array.insert(2, f"#SBATCH --array={array_spec(todo)}" + ("%1" if chained else ""))
    chain_note = [
        f"# drying path (drying.start = '{run_config.params.drying.start}'): a state that starts from the steady",
        "# particles of the state before it must run after it, so this array runs one task at a time, in order.",
        "# `cellshrink slurm --submit` submits this script once per state (--array=K), each such job after the",
        "# one it starts from (--dependency=afterany); a task whose predecessor has no result stops without",
        "# writing (exit 1)."] if chained else []
    array += [""] + _environment(threads) + chain_note + [
        f"# the run folder's own config (not the source {run_config.source}): edits there change nothing here",
        f"# state $SLURM_ARRAY_TASK_ID of {n}: " + ", ".join(f"{i}={x:g}" for i, x in enumerate(run_config.states)),
        run_line, ""]
    merge_options = SlurmOptions(partition=options.partition, time="00:10:00", account=options.account,
                                 qos=options.qos, extra=options.extra)
    merge = _header(f"cellshrink-{stem}-merge", log_dir, merge_options, 1)
    merge = [line.replace("%A_%a.out", "%j_merge.out") for line in merge]
    merge += [""] + _environment(1) + [" ".join(shlex.quote(a) for a in ["cellshrink", "merge", str(out_dir)]), ""]

    array_path, merge_path = out_dir / ARRAY_SCRIPT, out_dir / MERGE_SCRIPT
    atomic_write_text(array_path, "\n".join(array))
    atomic_write_text(merge_path, "\n".join(merge))
    return array_path, merge_path


class SubmitError(RuntimeError):
    """sbatch is missing or refused a script."""


def _sbatch(args: list[str]) -> str:
    try:
        done = subprocess.run(["sbatch", "--parsable", *args], capture_output=True, text=True, check=False)
    except FileNotFoundError:
        raise SubmitError("sbatch not found; is this a SLURM login node?") from None
    if done.returncode != 0:
        raise SubmitError(f"sbatch {' '.join(args)} failed: {done.stderr.strip() or done.stdout.strip()}")
    return done.stdout.strip().split(";")[0]  # "<jobid>[;cluster]"


def submit(array_path: Path, merge_path: Path) -> tuple[str, str]:
    """Submit the array, then the merge with ``afterany`` on it; return both job ids."""
    array_id = _sbatch([str(array_path)])
    merge_id = _sbatch([f"--dependency=afterany:{array_id}", str(merge_path)])
    return array_id, merge_id


def submit_chain(array_path: Path, merge_path: Path, indices: list[int],
                 waits: dict[int, int]) -> tuple[list[tuple[int, str]], str]:
    """The drying path: the array script once per state of ``indices`` (``--array=K``), in state
    order, each after the job of the state it waits for (``waits``: index -> index, among
    ``indices``); then the merge after all of them. Returns ([(state index, job id)], merge job id).

    A refused submission raises SubmitError naming the jobs already submitted."""
    ids: dict[int, str] = {}
    try:
        for index in sorted(indices):
            args = [f"--array={index}"]
            if index in waits:
                args.append(f"--dependency=afterany:{ids[waits[index]]}")
            ids[index] = _sbatch([*args, str(array_path)])
        merge_id = _sbatch([f"--dependency=afterany:{':'.join(ids.values())}", str(merge_path)])
    except SubmitError as err:
        if not ids:
            raise
        done = ", ".join(f"{job} (state {i:02d})" for i, job in ids.items())
        raise SubmitError(f"{err}; already submitted: {done} (scancel them, or let them run and submit again)") \
            from None
    return list(ids.items()), merge_id
