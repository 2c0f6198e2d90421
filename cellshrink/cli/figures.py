"""``cellshrink plot`` (sweep figures, and with --history how states settled) and ``cellshrink render``
(pictures of the cell)."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from ..io.run_folder import FINAL_VTP, FINAL_VTU, HISTORY_CSV, RunFolder, RunFolderError, StateEntry, StateFolder
from .common import QuietOpt, VerboseOpt, app, error, parse_states, say, verbosity, warn

FIGURE_4 = (1.0, 0.5, 0.2, 0.1)  # the states of the seed study's Figure 4: render's default montage
AXES = ("x", "y", "z", "thin", "dimple")


@app.command()
def plot(
    dirs: List[Path] = typer.Argument(..., help="Run folders with metrics.csv; with --history: state folders "
                                      "(DIR/states/NN_x...) or run folders.", show_default=False),
    experiment: Optional[List[Path]] = typer.Option(None, "--experiment", "-e", show_default=False,
                                                    help="Measured data CSV (data/experiments/template.csv). "
                                                         "Repeatable."),
    metrics: Optional[str] = typer.Option(None, "--metrics", "-m", show_default=False,
                                          help="Panels: metrics.csv columns, comma-separated, '+' joins two on "
                                               "one panel \\[default: area_section_norm+area_surface_norm,"
                                               "diameter_norm,perimeter_norm,turgor_pa, plus a panel per other "
                                               "experimental metric]."),
    history: bool = typer.Option(False, "--history", help="Draw how states settled (their history.csv: "
                                 "turgor, pressure, volume, mass, v_rms, dt against time)."),
    states: Optional[str] = typer.Option(None, "--states", show_default=False,
                                         help="With --history and a run folder: these nominal states, e.g. 1.0,0.5 "
                                              "\\[default: all with a history.csv]."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", show_default=False,
                                       help="Figure file, .png or .pdf \\[default: DIR/metrics.png; with --history "
                                            "DIR/history.png]."),
    output: Optional[Path] = typer.Option(None, "--output", hidden=True, help="The old name of --out."),
    quiet: bool = QuietOpt,
    verbose: bool = VerboseOpt,
) -> None:
    """Plot sweeps against X/X0 (and experiments), or with --history how states settled.

    A partial sweep draws the states it has. --metrics chooses the panels from every metric column of metrics.csv.
    """
    level = verbosity(quiet, verbose)
    out = out if out is not None else output
    if history:
        if experiment or metrics:
            raise error("--experiment/--metrics: not with --history (the history figure has fixed panels)")
        target = _history(dirs, states, out)
    else:
        if states is not None:
            raise error("--states: only with --history (the sweep figure draws every state of metrics.csv)")
        target = _sweeps(dirs, list(experiment or []), metrics, out)
    say(f"wrote {target}", level)


def _check_suffix(target: Path) -> None:
    if target.suffix.lower() not in (".png", ".pdf"):
        raise error(f"--out {target}: expected a .png or .pdf file")


def _sweeps(dirs: list[Path], experiments: list[Path], metrics: str | None, out: Path | None) -> Path:
    from ..plot import parse_panels, plot_sweeps

    target = out if out is not None else RunFolder(dirs[0]).metrics_png
    _check_suffix(target)
    for d in dirs:
        folder = RunFolder(d)
        if folder.resolved_config.exists() and not folder.metrics_csv.exists():
            raise error(f"{d}: no {folder.metrics_csv.name} (run `cellshrink merge {d}` first)")
    try:
        panels = parse_panels(metrics) if metrics is not None else None
        warnings = plot_sweeps(dirs, experiments, target, panels)
    except ValueError as err:
        raise error(str(err)) from None
    for line in warnings:
        warn(line)
    return target


def _history(dirs: list[Path], states: str | None, out: Path | None) -> Path:
    from ..plot import plot_history

    nominals = parse_states(states) if states is not None else None
    series = []
    for d in dirs:
        if StateFolder(d).history.is_file():
            if nominals is not None:
                raise error(f"--states: {d} is a state folder; --states picks states of a run folder")
            series.append(_series(RunFolder(d.parent.parent), StateFolder(d)))
        else:
            series += [_series(RunFolder(d), s.folder) for s in _select(d, nominals, HISTORY_CSV)]
    target = out if out is not None else RunFolder(dirs[0]).history_png
    _check_suffix(target)
    try:
        plot_history(series, target)
    except ValueError as err:
        raise error(str(err)) from None
    return target


def _series(run: RunFolder, state: StateFolder):
    """A state's history with its target turgor and the v_rms tolerance (when the run folder says)."""
    import math

    from ..io.results import read_result
    from ..plot.history import finite_or_nan, read_series

    result = read_result(state.result) or {}
    target = finite_or_nan(result.get("metrics", {}).get("turgor_target_pa"))
    tol = math.nan
    if run.is_run_folder():
        tol = finite_or_nan(_config(run).get("steady", {}).get("v_rms_tol_m_s"))
    try:
        return read_series(state.history, state.label, target, tol)
    except ValueError as err:
        raise error(str(err)) from None


def _config(run: RunFolder) -> dict:
    """The run folder's config.resolved.toml as plain TOML (food, sweep, steady, ...), not resolved:
    pictures and histories need only the states and a few labels (:mod:`cellshrink.io.run_folder`)."""
    try:
        run.nominals()
        return run.config()
    except RunFolderError as err:
        raise error(str(err)) from None


def _select(run_dir: Path, nominals: list[float] | None, need: str,
            defaults: tuple[float, ...] | None = None) -> list[StateEntry]:
    """The states of ``run_dir`` that have the file ``need`` (:meth:`RunFolder.select`), a one-line
    error naming ``--states`` when a chosen state is not in the sweep or lacks the file."""
    run = RunFolder(run_dir)
    _config(run)
    try:
        return run.select(nominals, need, defaults)
    except RunFolderError as err:
        raise error(f"--states: {err}" if nominals is not None else str(err)) from None


@app.command()
def render(
    run_dir: Path = typer.Argument(..., help="A run folder.", show_default=False),
    states: Optional[str] = typer.Option(None, "--states", show_default=False,
                                         help="These nominal states, e.g. 1.0,0.5 \\[default: 1.0, 0.5, 0.2, 0.1 "
                                              "where finished (the seed study's Figure 4), else all finished]."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", show_default=False,
                                       help="Montage file, .png or .pdf; the state pictures go beside it as "
                                            "STEM_NN_xX.XX.png \\[default: DIR/montage.png, and each state's "
                                            "DIR/states/NN_xX.XX/final.png]."),
    axis: str = typer.Option("z", "--axis", help="Normal of the section plane: x, y, z, thin (the wall's "
                             "smallest principal axis), or dimple (a plane through the largest dimple's "
                             "axis; the 3-D view looks along it)."),
    columns: int = typer.Option(4, "--columns", help="States per row of the montage."),
    ovito: bool = typer.Option(False, "--ovito", help="Render each state's final.vtp with OVITO instead "
                               "(STATE/final_ovito.png; needs OVITO and a Vulkan driver; no montage)."),
    quiet: bool = QuietOpt,
    verbose: bool = VerboseOpt,
) -> None:
    """Draw pictures of the cell: each state and a montage of them (matplotlib).

    Each picture shows the state's final particles: the wall surface, and a mid-plane section with fluid (coloured by pressure) and wall. The montage puts the states on one length scale.
    """
    level = verbosity(quiet, verbose)
    if axis not in AXES:
        raise error(f"--axis {axis!r}: allowed: {', '.join(AXES)}")
    if columns < 1:
        raise error(f"--columns {columns}: must be >= 1")
    if out is not None:
        _check_suffix(out)
    nominals = parse_states(states) if states is not None else None
    picked = _select(run_dir, nominals, FINAL_VTP if ovito else FINAL_VTU, None if nominals else FIGURE_4)
    if ovito:
        written = _render_ovito(picked, out)
    else:
        montage = out if out is not None else RunFolder(run_dir).montage_png
        pictures = [(out.with_name(f"{out.stem}_{s.folder.name}{out.suffix}") if out is not None
                     else s.folder.picture) for s in picked]
        written = _render_matplotlib(RunFolder(run_dir), picked, pictures, montage if len(picked) > 1 else None,
                                     axis, columns)
    for path in written:
        say(f"wrote {path}", level)


def _render_matplotlib(run: RunFolder, picked: list[StateEntry], pictures: list[Path], montage: Path | None,
                       axis: str, columns: int) -> list[Path]:
    """Read every state first (bad input writes nothing), then draw and save."""
    from ..plot.common import output_format, save_atomic
    from ..render import make_montage_figure, make_state_figure, read_state

    measured = _measured_moisture(run)
    try:
        dumps = [(s.label, read_state(s.folder.final_vtu)) for s in picked]
        for (label, dump), s, path in zip(dumps, picked, pictures):
            x = measured.get(s.index)
            title = f"{label} (nominal; measured X/X0 = {x:.3f})" if x is not None else label
            save_atomic(make_state_figure(dump, title=title, axis=axis), path, output_format(path))
        if montage is None:
            return pictures
        title = f"{_config(run).get('food', 'the')} cell"
        save_atomic(make_montage_figure(dumps, columns=columns, title=title, axis=axis), montage,
                    output_format(montage))
    except ValueError as err:
        raise error(str(err)) from None
    return pictures + [montage]


def _measured_moisture(run: RunFolder) -> dict[int, float]:
    """state index -> measured X/X0 of metrics.csv (empty if there is none or it is not normalised)."""
    import math

    from ..io.results import read_metrics_csv

    try:
        frame = read_metrics_csv(run.metrics_csv)
        return {int(i): float(x) for i, x in zip(frame["state_index"], frame["x_over_x0"]) if math.isfinite(x)}
    except (OSError, KeyError, ValueError):
        return {}


def _render_ovito(picked: list[StateEntry], out: Path | None) -> list[Path]:
    from ..render.ovito import OvitoUnavailable, render_ovito

    pairs = [(s.folder.final_vtp, out.with_name(f"{out.stem}_{s.folder.name}{out.suffix}") if out is not None
              else s.folder.ovito_picture) for s in picked]
    try:
        return render_ovito(pairs)
    except OvitoUnavailable as err:
        raise error(str(err)) from None
