"""``cellshrink run``: run the sweep's states into a run folder, then update its metrics.csv."""

from __future__ import annotations

import os
from pathlib import Path
from typing import List, Optional

import typer

from .common import (EXIT_FAILED, EXIT_OK, QUIET, ConfigArg, QuietOpt, SetOpt, VerboseOpt, app,
                     error, load, open_run_folder, parse_states, verbosity, warn)


@app.command()
def run(
    config: Path = ConfigArg,
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Output folder \\[default: runs/<config stem>].",
                                       show_default=False),
    jobs: Optional[int] = typer.Option(None, "--jobs", "-j", show_default=False,
                                       help="States at once \\[default: usable CPUs (SLURM_CPUS_PER_TASK in an "
                                            "allocation, else the CPU affinity) / output.threads_per_worker]."),
    states: Optional[str] = typer.Option(None, "--states", help="Only these nominal states, e.g. 1.0,0.5 "
                                         "\\[default: all].", show_default=False),
    index: Optional[int] = typer.Option(None, "--index", show_default=False,
                                        help="Only the K-th state (0-based) \\[default: $SLURM_ARRAY_TASK_ID if set]."),
    overrides: Optional[List[str]] = SetOpt,
    force: bool = typer.Option(False, "--force", help="Replace an output folder made with another config, and "
                               "rerun states that already have a matching result."),
    quiet: bool = QuietOpt,
    verbose: bool = VerboseOpt,
) -> None:
    """Run the sweep's states into a run folder and update its metrics.csv.

    Writes each state's result, dumps and history.csv. Every run updates DIR/metrics.csv with every finished state (a partial sweep too) and lists the missing ones on stderr and in DIR/metrics.json. With drying.start = "previous" (the drying path) the states run one after the other, each from the steady particles of the state before it; a state whose predecessor has no result is blocked (one line on stderr, nothing written for it). Exit status: 0 all states run here converged, 1 a state failed, did not converge or was blocked, 2 bad input (nothing written), 130/143 interrupted by SIGINT/SIGTERM (checkpoints written; rerun the same command to resume).
    """
    from ..sweep.cases import expand_states, select_indices
    from ..sweep.chain import parallel_width
    from ..sweep.display import ProgressDisplay
    from ..sweep.drivers import default_jobs

    level = verbosity(quiet, verbose)
    run_config = load(config, overrides)
    index = _task_index(index)
    if jobs is not None and jobs < 1:
        raise error(f"--jobs {jobs}: must be >= 1")
    try:
        indices = select_indices(run_config, index=index,
                                 nominals=parse_states(states) if states is not None else None)
    except ValueError as err:
        raise error(str(err)) from None
    if not indices:
        raise error("--index/--states: no states selected")
    out_dir = out if out is not None else Path("runs") / config.stem
    open_run_folder(run_config, out_dir, force)
    why = "--jobs"
    if jobs is None:
        jobs, why = default_jobs(run_config.output.threads_per_worker)
    serial = index is not None or jobs == 1 or len(indices) == 1
    at_once = 1 if serial else min(jobs, len(indices))
    width = parallel_width(run_config, indices)
    if width < at_once:
        at_once, why = width, (f"drying.start = '{run_config.params.drying.start}': a state that starts from "
                               "the one before waits for it")
    cases = [c for c in expand_states(run_config) if c.index in indices]
    display = ProgressDisplay(cases, verbosity=level)
    display.message(f"cellshrink: {len(indices)} state(s) of {config} into {out_dir}, {at_once} at a time ({why})")
    try:
        outcomes = _drive(run_config, indices, out_dir, jobs, serial, force, display)
    finally:
        display.close()
    _finish(run_config, out_dir, outcomes, display, level)


def _task_index(index: int | None) -> int | None:
    """``--index``, else ``$SLURM_ARRAY_TASK_ID`` (an array task), else None."""
    raw = os.environ.get("SLURM_ARRAY_TASK_ID", "").strip()
    if index is not None or not raw:
        return index
    try:
        return int(raw)
    except ValueError:
        raise error(f"SLURM_ARRAY_TASK_ID={raw!r}: expected an integer") from None


def _drive(run_config, indices, out_dir, jobs, serial, force, display):
    from ..sweep import drivers

    if serial:
        return drivers.run_serial(run_config, indices, out_dir, force=force, display=display)
    return drivers.run_pool(run_config, indices, out_dir, jobs=jobs, force=force, display=display)


def _finish(run_config, out_dir: Path, outcomes, display, level: int) -> None:
    """Report, merge (every run updates metrics.csv), exit with the status of the states run here."""
    from ..sweep import drivers

    stopped = drivers.stop_exit_code()
    if stopped is not None:
        merge_and_report(out_dir, run_config, QUIET, announce=False)  # the table of what has finished
        left = [o for o in outcomes if o.status == "interrupted"]
        names = ", ".join(o.state_dir.name for o in left) or "none"
        warn(f"interrupted by {_signal_name(stopped)}: {len(outcomes) - len(left)} of {len(outcomes)} state(s) "
             f"finished; left unfinished: {names} (checkpoints in {out_dir}/states); rerun the same command to "
             "resume")
        raise typer.Exit(stopped)
    n_skipped = sum(o.status == "skipped" for o in outcomes)
    blocked = [o for o in outcomes if o.status == "blocked"]
    failed = [o for o in outcomes if not o.ok and o.status != "blocked"]
    for outcome in blocked:  # the error of a blocked state: it wrote nothing
        warn(outcome.line)
    if len(blocked) == len(outcomes):  # nothing ran, nothing changed: no table to update
        raise typer.Exit(EXIT_FAILED)
    good = len(outcomes) - len(failed) - len(blocked)
    display.message(f"{len(outcomes)} state(s): {good} converged"
                    + (f" ({n_skipped} skipped, already done)" if n_skipped else "")
                    + (f", {len(failed)} failed or not converged" if failed else "")
                    + (f", {len(blocked)} blocked" if blocked else "") + f"; output in {out_dir}")
    merged = merge_and_report(out_dir, run_config, level)
    if merged is not None:
        display.message(merged)
    raise typer.Exit(EXIT_FAILED if failed or blocked else EXIT_OK)


def merge_and_report(out_dir: Path, run_config, level: int, announce: bool = True) -> str | None:
    """Update metrics.csv; print its warnings and missing states on stderr (unless not ``announce``);
    return the 'wrote' line."""
    from ..sweep.merge import MergeError, merge_results

    try:
        report = merge_results(out_dir, run_config)
    except (MergeError, OSError) as err:
        warn(f"merge: {err}")
        return None
    if not announce:
        return None
    for line in report.warnings:
        warn(line)
    if report.missing and level > QUIET:
        warn(missing_line(report))
    return f"wrote {report.path} ({len(report.merged)} of {len(report.merged) + len(report.missing)} state(s))"


def missing_line(report) -> str:
    """One line: the states metrics.csv lacks, grouped by reason."""
    groups: dict[str, list[str]] = {}
    for case, reason in report.missing:
        groups.setdefault(reason, []).append(case.folder)
    parts = "; ".join(f"{reason}: {', '.join(folders)}" for reason, folders in groups.items())
    return f"missing from {report.path.name}: {parts} (listed in {report.json_path})"


def _signal_name(exit_code: int) -> str:
    import signal

    try:
        return signal.Signals(exit_code - 128).name
    except ValueError:
        return f"signal {exit_code - 128}"


__all__ = ["run", "merge_and_report", "missing_line"]
