"""``cellshrink list`` and ``cellshrink validate``: what a config will run, before it runs."""

from __future__ import annotations

import json
from pathlib import Path
from typing import List, Optional

import typer

from .common import ConfigArg, SetOpt, app, error, load

JsonOpt = typer.Option(False, "--json", help="Print JSON (one object) instead of text.")
ResolvedOpt = typer.Option(False, "--resolved", help="Print the fully resolved config instead (every key: the "
                           "config.resolved.toml a run writes), once it is checked.")


@app.command("list")
def list_states(config: Path = ConfigArg, overrides: Optional[List[str]] = SetOpt, as_json: bool = JsonOpt) -> None:
    """List the sweep's states: index, nominal X/X0, target turgor, start mode, folder."""
    from ..sweep.cases import expand_states

    from ..io.results import to_jsonable

    run_config = load(config, overrides)
    cases = expand_states(run_config)
    if as_json:
        states = [{"index": c.index, "nominal": c.nominal, "turgor_target_pa": c.turgor_target_pa,
                   "start": c.start, "starts_from": c.after, "folder": f"states/{c.folder}"} for c in cases]
        typer.echo(json.dumps(to_jsonable({"config": str(config), "food": run_config.food, "states": states}),
                              indent=2))
        return
    typer.echo(f"{'index':>5}  {'nominal':>7}  {'turgor_Pa':>11}  {'start':<8}  folder")
    for case in cases:
        typer.echo(f"{case.index:>5}  {case.nominal:>7.3f}  {case.turgor_target_pa:>11.4g}  "
                   f"{case.start:<8}  states/{case.folder}")


@app.command()
def validate(config: Path = ConfigArg, overrides: Optional[List[str]] = SetOpt, as_json: bool = JsonOpt,
             resolved: bool = ResolvedOpt) -> None:
    """Check a config and print its particle counts, time step and estimated cost (or, with --resolved,
    every resolved value)."""
    from ..config import resolved_toml
    from ..io.results import to_jsonable
    from ..plan import PlanError, plan_config

    if resolved and as_json:
        raise error("--resolved and --json: choose one (--resolved prints TOML)")
    run_config = load(config, overrides)
    try:
        plan = plan_config(run_config)
    except PlanError as err:
        raise error(f"{config}: {err}") from None
    if resolved:
        typer.echo(resolved_toml(run_config), nl=False)
        return
    if as_json:
        typer.echo(json.dumps(to_jsonable({"config": str(config), "ok": True, **plan.to_dict()}), indent=2))
        return
    _print_plan(config, run_config, plan)


def _ambient_contact_note(p) -> str:
    """Where the wall-fluid contact is designed for the ambient pressure (D14, contact.descent_design)."""
    if p.contact.design_pressure == "ambient":
        return "; the wall-fluid contact is designed for it there (contact.design_pressure = ambient, D14)"
    if p.drying.below_rest == "descent" and p.contact.descent_design == "ambient":
        return ("; in the states reached by the slow route the wall-fluid contact is designed for it once the "
                "wall is released (contact.descent_design = ambient)")
    return ""


def _print_plan(config: Path, run_config, plan) -> None:
    from ..plan import ONE_THREAD_RATE

    p = run_config.params
    out = run_config.output
    echo = typer.echo
    echo(f"{config}: OK")
    echo(f"  food              {plan.food} (cell.food = {plan.cell_food})")
    echo(f"  particles         {plan.n_total} = {plan.n_fluid} fluid + {plan.n_wall} wall "
         f"(wall_subdivisions {plan.wall_subdivisions})")
    echo(f"  fluid spacing     {plan.spacing_m:.4g} m, h = {plan.h_m:.4g} m, r0 = {plan.r0_m:.4g} m")
    echo(f"  wall              lambda_fresh = {plan.stretch_fresh:.5f}, rest diameter = "
         f"{plan.rest_diameter_m:.5g} m (fresh D0 = {plan.diameter_m:.5g} m)")
    echo(f"  time step         dt = {plan.dt_s:.3e} s at the fresh state, limited by {plan.dt_limiter}")
    echo(f"  transfer time     tau_fresh = {plan.transfer_time_fresh_s:.4g} s, acceleration "
         f"{plan.transfer_acceleration:g}")
    if plan.mode == "moisture":
        echo("  drying mode       moisture: each state holds X/X0 times the fresh cell's water; the turgor is an output")
    else:
        echo("  drying mode       turgor (the seed study's mode): each state's wall load is driven to P_T0 * X/X0;")
        echo(f"                    it cannot reach below X/X0 = {plan.x_rest_mass:.3f}, where the wall is back at rest")
    echo(f"  wall at rest      X_rest = 1/lambda_fresh^3 = {plan.x_rest:.3f} (volume); as a mass ratio "
         f"{plan.x_rest_mass:.3f} (fluid density and fill at zero pressure)")
    echo(f"  states            {len(plan.states)}: " + ", ".join(f"{s.nominal:g}" for s in plan.states))
    if p.drying.start == "previous":
        echo("  drying path       drying.start = previous: each dried state starts from the steady particles of the "
             "state before it;")
        echo("                    the states run one at a time, in order (run, and the job chain of slurm --submit)")
    elif p.drying.start == "path_below_rest":
        path = [s.nominal for s in plan.states if s.start == "previous"]
        echo("  drying path       drying.start = path_below_rest: the states above the wall's rest size start from their "
             "estimates (side by side);")
        echo("                    " + (", ".join(f"{x:g}" for x in path) + " (buckled) each from the steady particles "
             "of the state before it, in order" if path else "no state buckles: every state starts from its estimate"))
    from ..sweep.cases import expand_states

    states = [case.state for case in expand_states(run_config)]
    slow = [s.nominal for s in states if s.start == "descent"]
    if slow:
        echo("  below rest        drying.below_rest = descent (the slow route, docs/model.md §13): X/X0 = "
             + ", ".join(f"{x:g}" for x in slow) + " each lower the wall alone from its rest shape, then fill it")
    elif any(s.compressed for s in states) and p.drying.below_rest == "quench":
        echo("  below rest        drying.below_rest = quench: the states below the wall's rest size are laid out as "
             "compressed spheres (the slow route: drying.below_rest = descent)")
    if p.numerics.density_correction == "shepard_above_rest":
        off = [s.nominal for s in states if not s.shepard]
        on = [s.nominal for s in states if s.shepard]
        echo("  density           shepard_above_rest: Shepard re-normalisation at X/X0 = "
             + (", ".join(f"{x:g}" for x in on) or "none of the states") + "; none in the buckled states"
             + (" " + ", ".join(f"{x:g}" for x in off) if off else " (there are none)"))
    p_a = p.derived.background_pressure
    if p_a > 0.0:
        below = [s.nominal for s in states if s.ambient > 0.0]
        source = ("numerics.background_pressure_pa" if p.numerics.background_pressure_pa else
                  f"{p.numerics.background_pressure_ratio:g} x the wall's buckling pressure {p.derived.buckling_pressure:.4g} Pa")
        echo(f"  ambient pressure  {p_a:.4g} Pa ({source}) in the fluid and on the outside of the wall below its rest size "
             "(docs/model.md D13): X/X0 = " + (", ".join(f"{x:g}" for x in below) or "none of the states")
             + _ambient_contact_note(p))
    echo("  per state         nominal  tau_eff [s]  window [s]  ~steps  lambda   regime")
    for s in plan.states:
        note = "; r0 follows the wall" if s.r0_follows_wall else ""
        if s.fluid_coarsening != 1.0:
            note += f"; fluid spacing x{s.fluid_coarsening:.3g} (resolution.buckled_spacing)"
        echo(f"                    {s.nominal:>6.2f}  {s.transfer_time_s:>11.3e}  {s.window_s:>10.3e}  "
             f"{s.estimated_steps:>7d}  {s.stretch_estimate:>6.3f}  {s.regime}{note}")
    shorter = [s.nominal for s in plan.states if s.short_window]
    if shorter:
        echo(f"  steady window     {p.steady.sphere_window:g} x the whole window (steady.sphere_window) for the states "
             "that settle in place, at their target mass from the layout and not buckling (docs/model.md D15): "
             "X/X0 = " + ", ".join(f"{x:g}" for x in shorter))
    echo(f"  estimated cost    ~{plan.total_steps} steps in total (about {p.steady.min_windows + 1} windows "
         f"per state, capped at steady.max_steps = {p.steady.max_steps}); ~{plan.cpu_seconds:.3g} s of CPU "
         f"assuming {ONE_THREAD_RATE:.2g} particle-steps/s (one thread)")
    echo(f"  output            dump_every {out.dump_every}, checkpoint every "
         f"{out.checkpoint_every_s:g} s, {out.threads_per_worker} thread(s)/worker")
    for warning in plan.warnings:
        echo(f"  warning           {warning}")
