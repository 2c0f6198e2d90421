"""The ``cellshrink`` command line (typer). Logic lives in config, sweep and slurm."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import List, Optional

import typer

from .config import ConfigError, RunConfig, resolve_config

app = typer.Typer(
    help="Simulate a plant cell (apple, carrot, grape) shrinking as it dries: 3-D SPH fluid + DEM wall.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2

ConfigArg = typer.Argument(..., help="Config TOML (see configs/).", show_default=False)
SetOpt = typer.Option(None, "--set", help="Override a config value: section.key=value (TOML value). Repeatable.")


def _error(message: str, code: int = EXIT_BAD_INPUT) -> typer.Exit:
    typer.echo(message, err=True)
    return typer.Exit(code)


def _load(config: Path, overrides: list[str] | None) -> RunConfig:
    try:
        return resolve_config(config, overrides or [])
    except ConfigError as err:
        raise _error(str(err)) from None


def _parse_states(text: str) -> list[float]:
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise _error(f"--states {text!r}: expected comma-separated numbers, e.g. 1.0,0.5") from None
    if not values:
        raise _error(f"--states {text!r}: no states given; expected comma-separated numbers, e.g. 1.0,0.5")
    return values


@app.command()
def run(
    config: Path = ConfigArg,
    out: Optional[Path] = typer.Option(None, "--out", help="Output folder [default: runs/<config stem>]."),
    jobs: Optional[int] = typer.Option(None, "--jobs", "-j", help="Parallel states [default: CPU count]."),
    states: Optional[str] = typer.Option(None, "--states", help="Only these nominal states, e.g. 1.0,0.5."),
    index: Optional[int] = typer.Option(None, "--index", help="Only the K-th state (0-based); "
                                        "default $SLURM_ARRAY_TASK_ID if set."),
    overrides: Optional[List[str]] = SetOpt,
    force: bool = typer.Option(False, "--force", help="Rerun states that already have a matching result."),
) -> None:
    """Run the sweep's states and write results, dumps and metrics.csv.

    Exit status: 0 all converged, 1 a state failed or did not converge, 2 bad input,
    130/143 interrupted by SIGINT/SIGTERM (checkpoints written; rerun to resume).
    """
    from . import sweep

    run_config = _load(config, overrides)
    if index is None and os.environ.get("SLURM_ARRAY_TASK_ID", "").strip():
        raw = os.environ["SLURM_ARRAY_TASK_ID"].strip()
        try:
            index = int(raw)
        except ValueError:
            raise _error(f"SLURM_ARRAY_TASK_ID={raw!r}: expected an integer") from None
    if jobs is not None and jobs < 1:
        raise _error(f"--jobs {jobs}: must be >= 1")
    try:
        indices = sweep.select_indices(run_config, index=index,
                                       nominals=_parse_states(states) if states is not None else None)
    except ValueError as err:
        raise _error(str(err)) from None
    if not indices:
        raise _error("--index/--states: no states selected")
    out_dir = out if out is not None else Path("runs") / config.stem
    try:
        sweep.prepare_output(run_config, out_dir)
    except OSError as err:
        raise _error(f"--out {out_dir}: cannot create the output folder: {err.strerror or err}") from None

    cases = [c for c in sweep.expand_states(run_config) if c.index in indices]
    display = sweep.ProgressDisplay(cases)
    jobs = jobs or os.cpu_count() or 1
    if index is not None or jobs == 1 or len(indices) == 1:
        outcomes = sweep.run_serial(run_config, indices, out_dir, force=force, display=display)
    else:
        outcomes = sweep.run_pool(run_config, indices, out_dir, jobs=jobs, force=force, display=display)

    stopped = sweep.stop_exit_code()
    if stopped is not None:
        left = [o for o in outcomes if o.status == "interrupted"]
        done = len(outcomes) - len(left)
        names = ", ".join(o.state_dir.name for o in left) or "none"
        typer.echo(f"interrupted by {_signal_name(stopped)}: {done} of {len(outcomes)} state(s) finished; "
                   f"left unfinished: {names} (checkpoints in {out_dir}/states); rerun the same command to resume",
                   err=True)
        raise typer.Exit(stopped)
    n_skipped = sum(o.status == "skipped" for o in outcomes)
    failed = [o for o in outcomes if not o.ok]
    display.message(f"{len(outcomes)} state(s): {len(outcomes) - len(failed)} converged"
                    + (f" ({n_skipped} skipped, already done)" if n_skipped else "")
                    + (f", {len(failed)} failed or not converged" if failed else "") + f"; output in {out_dir}")
    if len(indices) == len(run_config.states):  # the run covered the whole sweep
        try:
            report = sweep.merge_results(out_dir, run_config)
            display.message(f"wrote {report.path} ({len(report.merged)} state(s))")
        except sweep.MergeError as err:
            typer.echo(f"merge: {err}", err=True)
    raise typer.Exit(EXIT_FAILED if failed else EXIT_OK)


def _signal_name(exit_code: int) -> str:
    import signal

    try:
        return signal.Signals(exit_code - 128).name
    except ValueError:
        return f"signal {exit_code - 128}"


@app.command("list")
def list_states(config: Path = ConfigArg, overrides: Optional[List[str]] = SetOpt) -> None:
    """List the sweep's states: index, nominal X/X0, target turgor, start mode, folder."""
    from .sweep import expand_states

    run_config = _load(config, overrides)
    typer.echo(f"{'index':>5}  {'nominal':>7}  {'turgor_Pa':>11}  {'start':<8}  folder")
    for case in expand_states(run_config):
        typer.echo(f"{case.index:>5}  {case.nominal:>7.3f}  {case.turgor_target_pa:>11.4g}  "
                   f"{case.start:<8}  states/{case.folder}")


@app.command()
def validate(config: Path = ConfigArg, overrides: Optional[List[str]] = SetOpt) -> None:
    """Check a config and print its particle counts, time step and estimated cost."""
    from .engine import CellSimulation, fluid_particle_count, state_targets
    from .params import REFERENCE_WALL_PARTICLES

    run_config = _load(config, overrides)
    p = run_config.params
    d = p.derived
    try:
        n_fluid = fluid_particle_count(p)
        n_total = n_fluid + d.n_wall
        sim = CellSimulation.from_params(p, 1.0)
    except Exception as err:  # the config passed validation but the engine cannot lay it out
        raise _error(f"{config}: the fresh state cannot be set up: {err}") from None
    dt, limiter = sim.dt, sim.limiter
    rate = 9e5  # particle-steps/s of one thread at the default resolution (README, Performance)
    total_steps = 0
    rows = []
    for x in run_config.states:
        probe = CellSimulation(p, state_targets(p, x))  # time scales only; no particles laid out
        window = probe.window_length()
        steps = min(p.steady.max_steps, int((p.steady.min_windows + 1) * window / dt))
        total_steps += steps
        rows.append((x, probe.transfer_time(), window, steps))
    typer.echo(f"{config}: OK")
    typer.echo(f"  food              {run_config.food} (cell.food = {p.cell.food})")
    typer.echo(f"  particles         {n_total} = {n_fluid} fluid + {d.n_wall} wall "
               f"(wall_subdivisions {p.resolution.wall_subdivisions})")
    typer.echo(f"  fluid spacing     {d.spacing:.4g} m, h = {d.h:.4g} m, r0 = {d.r0:.4g} m")
    typer.echo(f"  wall              lambda_fresh = {d.stretch_fresh:.5f}, rest diameter = "
               f"{2 * d.rest_radius:.5g} m (fresh D0 = {p.cell.diameter_m:.5g} m)")
    typer.echo(f"  time step         dt = {dt:.3e} s at the fresh state, limited by {limiter}")
    typer.echo(f"  transfer time     tau_fresh = {d.transfer_time_fresh:.4g} s, acceleration "
               f"{p.drying.transfer_acceleration:g} (drying.mode {p.drying.mode})")
    typer.echo(f"  states            {len(run_config.states)}: "
               + ", ".join(f"{x:g}" for x in run_config.states))
    typer.echo("  per state         nominal  tau_eff [s]  window [s]  ~steps")
    for x, tau, window, steps in rows:
        typer.echo(f"                    {x:>6.2f}  {tau:>11.3e}  {window:>10.3e}  {steps:>7d}")
    seconds = total_steps * n_total / rate
    typer.echo(f"  estimated cost    ~{total_steps} steps in total (about {p.steady.min_windows + 1} windows "
               f"per state, capped at steady.max_steps = {p.steady.max_steps}); ~{seconds:.3g} s of CPU "
               f"assuming {rate:.2g} particle-steps/s (one thread)")
    typer.echo(f"  output            dump_every {run_config.output.dump_every}, checkpoint every "
               f"{run_config.output.checkpoint_every_s:g} s, {run_config.output.threads_per_worker} thread(s)/worker")
    if d.n_wall > REFERENCE_WALL_PARTICLES and p.wall.damping_scaling == "per_bond":
        typer.echo(f"  warning           {d.n_wall} wall particles with wall.damping_scaling = "
                   "per_bond overdamps the wall's start-up and has let fluid through it (docs/model.md D9); "
                   "set wall.damping_scaling = per_area")


@app.command()
def merge(out_dir: Path = typer.Argument(..., help="A run folder (with config.resolved.toml).",
                                         show_default=False)) -> None:
    """Build DIR/metrics.csv from the finished states (exit 1 if any state is missing)."""
    from .sweep import MergeError, NotARunFolder, merge_results

    try:
        report = merge_results(out_dir)
    except (ConfigError, NotARunFolder) as err:
        raise _error(str(err)) from None
    except MergeError as err:
        raise _error(str(err), EXIT_FAILED) from None
    typer.echo(f"wrote {report.path} ({len(report.merged)} state(s))")
    for case, reason in report.missing:
        typer.echo(f"missing: {case.label} ({case.folder}): {reason}", err=True)
    raise typer.Exit(EXIT_FAILED if report.missing else EXIT_OK)


@app.command()
def slurm(
    config: Path = ConfigArg,
    out: Path = typer.Option(..., "--out", help="Output folder of the run (scripts and logs go there)."),
    partition: Optional[str] = typer.Option(None, "--partition", help="SLURM partition."),
    time: Optional[str] = typer.Option(None, "--time", help="Time limit per state, HH:MM:SS."),
    cpus_per_task: Optional[int] = typer.Option(None, "--cpus-per-task",
                                                help="CPUs per state [default: output.threads_per_worker]."),
    mem: Optional[str] = typer.Option(None, "--mem", help="Memory per state, e.g. 4G."),
    overrides: Optional[List[str]] = SetOpt,
    submit: bool = typer.Option(False, "--submit", help="Submit the array and a dependent merge job."),
) -> None:
    """Write a SLURM array script (one task per state) and a dependent merge script."""
    from . import slurm as slurm_mod
    from .sweep import prepare_output

    overrides = list(overrides or [])
    run_config = _load(config, overrides)
    if cpus_per_task is not None and cpus_per_task != run_config.output.threads_per_worker:
        overrides.append(f"output.threads_per_worker={cpus_per_task}")
        run_config = _load(config, overrides)
    options = slurm_mod.SlurmOptions(partition=partition, time=time, cpus_per_task=cpus_per_task, mem=mem)
    try:
        slurm_mod.check_options(options)
    except ValueError as err:
        raise _error(str(err)) from None
    prepare_output(run_config, out)
    array_path, merge_path = slurm_mod.write_scripts(run_config, config, out, options)
    typer.echo(f"wrote {array_path} ({len(run_config.states)} array tasks) and {merge_path}")
    if submit:
        try:
            array_id, merge_id = slurm_mod.submit(array_path, merge_path)
        except slurm_mod.SubmitError as err:
            raise _error(str(err), EXIT_FAILED) from None
        typer.echo(f"submitted array job {array_id}; merge job {merge_id} runs after it")
    else:
        typer.echo(f"submit with: sbatch {array_path}  (then: sbatch --dependency=afterany:<id> {merge_path})")


@app.command()
def plot(
    dirs: List[Path] = typer.Argument(..., help="Run folders with metrics.csv.", show_default=False),
    experiment: Optional[List[Path]] = typer.Option(None, "--experiment", help="Measured data CSV. Repeatable."),
    output: Optional[Path] = typer.Option(None, "--output", "-o", help="Figure file .png or .pdf "
                                          "[default: DIR[0]/metrics.png]."),
) -> None:
    """Plot shrinkage curves of one or more sweeps, optionally against experiments."""
    try:
        from .plot import plot_sweeps
    except ImportError as err:
        raise _error(f"plotting is not available: {err}", EXIT_FAILED) from None
    for d in dirs:
        if not (d / "metrics.csv").exists():
            raise _error(f"{d}: no metrics.csv (run `cellshrink merge {d}` first)")
    for f in experiment or []:
        if not f.is_file():
            raise _error(f"{f}: experiment file not found")
    target = output if output is not None else dirs[0] / "metrics.png"
    if target.suffix.lower() not in (".png", ".pdf"):
        raise _error(f"--output {target}: expected a .png or .pdf file")
    plot_sweeps(list(dirs), list(experiment or []), target)
    typer.echo(f"wrote {target}")


def main() -> None:
    app()


if __name__ == "__main__":
    main()
