"""The figures: one state (wall surface and section) and a montage of several states on one
length and pressure scale; built on a bare Agg canvas and saved atomically."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

import numpy as np

from .draw import (_DPI, _VIEW, _add_3d_axes, _check_view, _colourbar, _cube_limits, _default_title,
                   _draw_section, _draw_surface, _pressure_norm, _section_legend,
                   _square_limits)
from ..plot.common import output_format, save_atomic
from .reading import _KPA, _UM, StateDump, read_state
from .section import dimple_view, make_section


def make_state_figure(
    state: StateDump,
    *,
    title: str | None = None,
    axis: str = "z",
    thickness: float | None = None,
    pressure_range_kpa: tuple[float, float] | None = None,
    view: tuple[float, float] = _VIEW,
) -> Figure:
    """Build (not save) the two-panel figure of :func:`render_state` for a read state."""
    if axis == "dimple" and view == _VIEW:  # look into the dimple along its axis
        view = dimple_view(state) or view
    view = _check_view(view)
    sec = make_section(state, axis, thickness)
    norm, cmap, extend = _pressure_norm([state], pressure_range_kpa)

    fig = Figure(figsize=(11.0, 5.4))
    FigureCanvasAgg(fig)
    ax3 = _add_3d_axes(fig, (0.0, 0.0, 0.48, 0.84))
    ax2 = fig.add_axes((0.565, 0.13, 0.32, 0.65))
    cax = fig.add_axes((0.905, 0.13, 0.016, 0.65))

    _draw_surface(ax3, state, _cube_limits([state]), view)
    fcoll = _draw_section(ax2, state, sec, norm, cmap, _square_limits([sec], [state]))
    _colourbar(fig, fcoll, cax, extend, "small")
    _section_legend(ax2)

    fig.text(0.02, 0.80, f"(a) wall surface: {state.n_wall} particles, {len(state.triangles)} triangles",
             fontsize="medium", va="baseline")
    ax2.set_title(f"(b) section: {sec.description}, slab {sec.thickness * _UM:.1f} µm",
                  loc="left", fontsize="medium", pad=8)
    p = state.pressure[state.fluid] * _KPA
    head = title if title is not None else _default_title(state.path)
    info = (f"t = {state.time * 1e6:.1f} µs   ·   {state.n_fluid} fluid + {state.n_wall} wall particles"
            f"   ·   fluid pressure: median {np.median(p):.0f} kPa, range {p.min():.0f} to {p.max():.0f} kPa")
    fig.text(0.02, 0.95, head, fontsize="x-large", fontweight="bold", va="center")
    fig.text(0.02, 0.895, info, fontsize="small", color="0.3", va="center")
    return fig


def render_state(
    vtu_path: str | os.PathLike,
    output_path: str | os.PathLike,
    *,
    title: str | None = None,
    axis: str = "z",
    thickness: float | None = None,
    pressure_range_kpa: tuple[float, float] | None = None,
    view: tuple[float, float] = _VIEW,
    dpi: float = _DPI,
) -> Path:
    """Draw one state's dump ``vtu_path`` (a cellshrink ``.vtu``) into ``output_path``.

    Panel (a): the wall surface in 3-D (orthographic, equal axis scale, µm), flat-shaded
    by a light from the viewer's upper left.  Panel (b): the section by the plane
    through the wall's volume centroid normal to ``axis`` ("z" default, "x", "y", or
    "thin" = smallest principal axis of the wall): fluid particles coloured by pressure
    (kPa; diverging map centred on 0 if any fluid pressure is negative) and wall
    particles (green) within a slab of ``thickness`` m (default one fluid spacing),
    drawn as discs of 0.85 spacing / 0.85 mean bond length, and the exact section of the
    wall mesh (black).  ``title`` defaults to the state's X/X0 label (from the folder
    name ``NN_x0.50``) or the file name.  ``pressure_range_kpa`` fixes the colour range;
    ``view`` is the camera (elevation, azimuth) in degrees.  ``output_path``: ``.png``
    (11 × 5.4 in at ``dpi``, 1650 × 810 px by default) or ``.pdf``.

    Returns the output path.  Raises ValueError (one line) for a bad suffix, a missing
    or unreadable input, or an output that cannot be written.
    """
    output = Path(output_path)
    fmt = output_format(output)
    state = read_state(vtu_path)
    fig = make_state_figure(state, title=title, axis=axis, thickness=thickness,
                            pressure_range_kpa=pressure_range_kpa, view=view)
    save_atomic(fig, output, fmt, dpi)
    return output


def make_montage_figure(
    states: Sequence[tuple[str, StateDump]],
    *,
    columns: int = 4,
    title: str | None = None,
    axis: str = "z",
    pressure_range_kpa: tuple[float, float] | None = None,
    view: tuple[float, float] = _VIEW,
) -> Figure:
    """Build (not save) the figure of :func:`render_montage` for read states."""
    if not states:
        raise ValueError("render_montage: no states given")
    if isinstance(columns, bool) or not isinstance(columns, int) or columns < 1:
        raise ValueError(f"columns must be a positive int, got {columns!r}")
    view = _check_view(view)
    labels = [str(lab) for lab, _ in states]
    cells = [st for _, st in states]
    sections = [make_section(st, axis) for st in cells]
    norm, cmap, extend = _pressure_norm(cells, pressure_range_kpa)
    lim3 = _cube_limits(cells)
    lim2 = _square_limits(sections, cells)

    n = len(cells)
    ncol = min(columns, n)
    nrow = math.ceil(n / ncol)
    # Layout in inches, from the top: title, then per row of states a label, the 3-D
    # surface and the section; the colourbar beside the first row's sections; a footnote.
    panel_w, label_h, surf_h, sec_h, gap = 3.3, 0.34, 2.95, 2.9, 0.15
    head_h = 0.5 if title else 0.1
    cbar_w, foot_h = 1.0, 0.35
    block_h = label_h + surf_h + sec_h + gap
    fig_w = ncol * panel_w + cbar_w
    fig_h = head_h + nrow * block_h + foot_h
    fig = Figure(figsize=(fig_w, fig_h))
    FigureCanvasAgg(fig)

    def box(x0, y_top, w, h):  # inches from the top-left corner -> figure fraction
        return (x0 / fig_w, 1.0 - (y_top + h) / fig_h, w / fig_w, h / fig_h)

    sec_left, sec_right, sec_top, sec_bottom = 0.62, 0.2, 0.12, 0.42  # room for tick labels
    fcoll = None
    for i, (label, st, sec) in enumerate(zip(labels, cells, sections)):
        r, c = divmod(i, ncol)
        x0 = c * panel_w
        y0 = head_h + r * block_h
        fig.text((x0 + 0.5 * panel_w) / fig_w, 1.0 - (y0 + 0.5 * label_h) / fig_h, label,
                 ha="center", va="center", fontsize="large", fontweight="bold")
        ax3 = _add_3d_axes(fig, box(x0, y0 + label_h, panel_w, surf_h))
        own = (dimple_view(st) or view) if axis == "dimple" and view == _VIEW else view
        _draw_surface(ax3, st, lim3, own, small=True)
        ax2 = fig.add_axes(box(x0 + sec_left, y0 + label_h + surf_h + sec_top,
                               panel_w - sec_left - sec_right, sec_h - sec_top - sec_bottom))
        fcoll = _draw_section(ax2, st, sec, norm, cmap, lim2, small=True)
        if c > 0:
            ax2.set_ylabel("")
    cax = fig.add_axes(box(ncol * panel_w + 0.05, head_h + label_h + surf_h + sec_top, 0.14,
                           sec_h - sec_top - sec_bottom))
    _colourbar(fig, fcoll, cax, extend, "x-small")
    if title:
        fig.text(0.5 * ncol * panel_w / fig_w, 1.0 - 0.5 * head_h / fig_h, title, ha="center", va="center",
                 fontsize="x-large", fontweight="bold")
    through = "the largest dimple's axis (the view above looks along it)" if axis == "dimple" else \
        f"the wall centroid ({_plane_name(axis)})"
    foot = (f"Top: wall surface. Bottom: section through {through}, "
            "slab one fluid spacing thick; fluid coloured by pressure, wall particles green, "
            "wall mesh section black. Same axis limits in every panel.")
    fig.text(0.1 / fig_w, 0.5 * foot_h / fig_h, foot, fontsize="x-small", color="0.3", va="center", wrap=True)
    return fig


def _plane_name(axis: str) -> str:
    return "normal = smallest principal axis" if axis == "thin" else f"normal = {axis}"


def render_montage(
    state_vtus: Sequence[tuple[str, str | os.PathLike]],
    output_path: str | os.PathLike,
    *,
    columns: int = 4,
    title: str | None = None,
    axis: str = "z",
    pressure_range_kpa: tuple[float, float] | None = None,
    view: tuple[float, float] = _VIEW,
    dpi: float = _DPI,
) -> Path:
    """Draw several states on one common length scale into ``output_path``.

    ``state_vtus``: ``(label, vtu_path)`` pairs, e.g. of a run folder's states, drawn in
    order, ``columns`` states per row; each state is a block of its wall surface (3-D,
    top) and its section (bottom), as in :func:`render_state`, labelled ``label``.  All
    3-D panels share the same axis limits (a cube around every wall), all sections the
    same in-plane limits, and all share one pressure colour scale (default: the
    0.5..99.5 percentile range over all states; diverging about 0 if any pressure is
    negative).  ``.png`` is 3.3 in per column + 1.0 in wide and 6.34 in per row + 0.45 in
    (0.85 in with a ``title``) high at ``dpi``; ``.pdf`` also works.

    Returns the output path.  Raises ValueError (one line) for an empty list, a bad
    suffix, a missing or unreadable input, or an output that cannot be written.
    """
    output = Path(output_path)
    fmt = output_format(output)
    entries = list(state_vtus)
    if not entries:
        raise ValueError("render_montage: no states given")
    states = []
    for i, entry in enumerate(entries):
        try:
            if isinstance(entry, (str, bytes, os.PathLike)):
                raise TypeError
            label, path = entry
        except (TypeError, ValueError):
            raise ValueError(f"state_vtus[{i}] must be a (label, vtu_path) pair, got {entry!r}") from None
        states.append((str(label), read_state(path)))
    fig = make_montage_figure(states, columns=columns, title=title, axis=axis,
                              pressure_range_kpa=pressure_range_kpa, view=view)
    save_atomic(fig, output, fmt, dpi)
    return output
