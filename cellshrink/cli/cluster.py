"""``cellshrink slurm`` (job-array scripts for a cluster) and ``cellshrink merge`` (metrics.csv)."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from ..io.run_folder import RunFolder
from .common import (EXIT_FAILED, EXIT_OK, QUIET, VERBOSE, ConfigArg, QuietOpt, SetOpt, VerboseOpt, app, error, load,
                     open_run_folder, say, verbosity, warn)


@app.command()
def merge(out_dir: Path = typer.Argument(..., help="A run folder (with config.resolved.toml).", show_default=False),
          quiet: bool = QuietOpt, verbose: bool = VerboseOpt) -> None:
    """Build DIR/metrics.csv from the finished states (and DIR/metrics.json).

    Uses the folder's own config.resolved.toml; DIR/metrics.json names the missing states and why. Exit status: 0 every state is in the table, 1 some are missing (the table of the others is written), 2 not a run folder.
    """
    from ..sweep.merge import MergeError, NotARunFolder, merge_results
    from .run import missing_line

    level = verbosity(quiet, verbose)
    try:
        report = merge_results(out_dir)
    except NotARunFolder as err:
        raise error(str(err)) from None
    except (MergeError, OSError) as err:
        raise error(f"{out_dir}: cannot write metrics.csv: {err}", EXIT_FAILED) from None
    for line in report.warnings:
        warn(line)
    say(f"wrote {report.path} ({len(report.merged)} state(s))", level)
    missing = {case.index: reason for case, reason in report.missing}
    for index in sorted(set(report.merged) | set(missing)):
        say(f"  state {index:02d}: {missing.get(index, 'in the table')}", level, VERBOSE)
    if report.missing and level > QUIET:
        warn(missing_line(report))
    raise typer.Exit(EXIT_FAILED if report.missing else EXIT_OK)


@app.command()
def slurm(
    config: Path = ConfigArg,
    out: Path = typer.Option(..., "--out", "-o", help="Output folder of the run (scripts and logs go there); "
                             "on storage the compute nodes share.", show_default=False),
    partition: Optional[str] = typer.Option(None, "--partition", "-p", help="SLURM partition.", show_default=False),
    account: Optional[str] = typer.Option(None, "--account", "-A", help="SLURM account to charge.",
                                          show_default=False),
    qos: Optional[str] = typer.Option(None, "--qos", help="SLURM quality of service.", show_default=False),
    time: Optional[str] = typer.Option(None, "--time", "-t", help="Time limit per state, HH:MM:SS or D-HH:MM:SS "
                                       "\\[default: the partition's].", show_default=False),
    cpus_per_task: Optional[int] = typer.Option(None, "--cpus-per-task", "-c", show_default=False,
                                                help="CPUs (numba threads) per state \\[default: "
                                                     "output.threads_per_worker]."),
    mem: Optional[str] = typer.Option(None, "--mem", help="Memory per state, e.g. 4G.", show_default=False),
    sbatch_args: Optional[List[str]] = typer.Option(None, "--sbatch-arg", show_default=False,
                                                    help="Another sbatch option for both scripts, e.g. "
                                                         "--sbatch-arg=--constraint=skylake. Repeatable."),
    overrides: Optional[List[str]] = SetOpt,
    submit: bool = typer.Option(False, "--submit", help="Submit the array and a dependent merge job (the drying "
                                "path: one job per state, each after the one before)."),
    force: bool = typer.Option(False, "--force", help="Replace an output folder made with another config."),
    quiet: bool = QuietOpt,
    verbose: bool = VerboseOpt,
) -> None:
    """Write a SLURM job array (one task per unfinished state) and a merge job.

    The tasks run on DIR/config.resolved.toml, written now: editing CONFIG later changes nothing they compute. Into an existing run folder of the same config, only the states without a result get array tasks. With drying.start = "previous" (the drying path) the array is throttled to one task at a time, and --submit submits one job per state, each after the one before (--dependency=afterany); a task whose predecessor has no result stops without writing.
    """
    from .. import slurm as slurm_mod
    from ..sweep.cases import is_drying_path
    from ..sweep.chain import dependencies

    level = verbosity(quiet, verbose)
    overrides = list(overrides or [])
    if cpus_per_task is not None:
        overrides.append(f"output.threads_per_worker={cpus_per_task}")
    run_config = load(config, overrides)
    options = slurm_mod.SlurmOptions(partition=partition, time=time, cpus_per_task=cpus_per_task, mem=mem,
                                     account=account, qos=qos, extra=tuple(sbatch_args or ()))
    try:
        slurm_mod.check_options(options)
    except ValueError as err:
        raise error(str(err)) from None
    chained = is_drying_path(run_config)
    open_run_folder(run_config, out, force)
    try:
        todo = unfinished_states(run_config, out)
        array_path, merge_path = slurm_mod.write_scripts(run_config, out, options, todo, chained=chained)
    except OSError as err:
        raise error(f"--out {out}: cannot write the run folder: {err.strerror or err}") from None
    n = len(run_config.states)
    if not todo:
        say(f"wrote {array_path} and {merge_path}; all {n} states are finished, nothing to submit "
            f"(the table: cellshrink merge {out})", level)
        return
    order = " (the drying path: one at a time, in state order)" if chained else ""
    say(f"wrote {array_path} ({len(todo)} array task(s) for {len(todo)} of {n} states{order}) and {merge_path}",
        level)
    if submit and chained:
        _submit_chain(slurm_mod, array_path, merge_path, todo, dependencies(run_config, todo), level)
    elif chained:
        folder = RunFolder(Path(out).resolve())
        say(f"submit with: cellshrink slurm {folder.resolved_config} --out {folder.root} --submit  (one job per "
            f"state, each after the one before; a plain sbatch {array_path} relies on SLURM starting the throttled "
            "tasks in order)", level)
    elif submit:
        try:
            array_id, merge_id = slurm_mod.submit(array_path, merge_path)
        except slurm_mod.SubmitError as err:
            raise error(str(err), EXIT_FAILED) from None
        say(f"submitted array job {array_id}; merge job {merge_id} runs after it", level)
    else:
        say(f"submit with: sbatch {array_path}  (then: sbatch --dependency=afterany:<id> {merge_path})", level)


def _submit_chain(slurm_mod, array_path: Path, merge_path: Path, todo: list[int], waits: dict[int, int],
                  level: int) -> None:
    try:
        jobs, merge_id = slurm_mod.submit_chain(array_path, merge_path, todo, waits)
    except slurm_mod.SubmitError as err:
        raise error(str(err), EXIT_FAILED) from None
    chain = " -> ".join(f"{job} (state {index:02d})" for index, job in jobs)
    say(f"submitted {len(jobs)} job(s), one per state, each after the job of the state it starts from: {chain}; "
        f"merge job {merge_id} runs after them", level)


def unfinished_states(run_config, out: Path) -> list[int]:
    """Indices of the states of ``out`` without a result of ``run_config`` that holds (on the drying
    path also those that started from another result of the state before)."""
    from ..sweep.chain import unfinished

    return unfinished(run_config, out)
