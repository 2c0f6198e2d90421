"""Drawing helpers of the pictures: look, camera and shading of the wall surface, the section
panel, common axis limits, the pressure colour scale, and the atomic save."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.collections import EllipseCollection
from matplotlib.colors import Normalize, TwoSlopeNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from ..io.run_folder import state_label
from .reading import _KPA, _UM, StateDump
from .section import Section

_DPI = 150

# Look: a pale green wall lit from the upper left of the viewer; in the section the wall
# particles are green too (a hue absent from both pressure maps), the exact wall outline black.
_WALL_RGB = np.array([0.56, 0.74, 0.45])
_AMBIENT = 0.34
_WALL_PARTICLE_COLOUR = "#2ca02c"
_WALL_PARTICLE_EDGE = "#155a15"
_OUTLINE_COLOUR = "0.05"
_SEQUENTIAL_CMAP = "plasma"
_DIVERGING_CMAP = "RdBu_r"
_VIEW = (22.0, -58.0)  # camera (elevation, azimuth) in degrees
_FLUID_DISC = 0.85  # fluid disc diameter / fluid spacing
_WALL_DISC = 0.85  # wall disc diameter / mean wall bond length


def _camera(elev_deg: float, azim_deg: float):
    """(eye, right, up) unit vectors of an orthographic camera at (elevation, azimuth)."""
    e, a = math.radians(elev_deg), math.radians(azim_deg)
    eye = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    right = np.array([-math.sin(a), math.cos(a), 0.0])
    up = np.cross(eye, right)
    return eye, right, up


def _shaded_triangles(state: StateDump, view):
    """Front-facing wall triangles (µm) and their flat-shaded RGB colours.

    The light comes from the viewer's upper left (fixed relative to the camera).
    Back faces of the closed outward mesh are dropped: they are always hidden, and
    dropping them halves the work and avoids painter's-algorithm artefacts.
    """
    p = state.points * _UM
    tri = p[state.triangles]
    nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(nrm, axis=1)
    nrm /= np.where(length > 0, length, 1.0)[:, None]
    eye, right, up = _camera(*view)
    light = eye + 0.75 * up - 0.6 * right
    light /= np.linalg.norm(light)
    front = nrm @ eye > 0.0
    lam = np.clip(nrm[front] @ light, 0.0, 1.0)
    # a faint highlight (Blinn) helps the eye read curvature
    half = light + eye
    half /= np.linalg.norm(half)
    spec = np.clip(nrm[front] @ half, 0.0, 1.0) ** 24
    rgb = _WALL_RGB[None, :] * (_AMBIENT + (1.0 - _AMBIENT) * lam[:, None]) + 0.18 * spec[:, None]
    return tri[front], np.clip(rgb, 0.0, 1.0)


def _add_3d_axes(fig: Figure, rect):
    """An orthographic 3-D axes; light grid lines (3-D axes read the grid style at creation)."""
    with matplotlib.rc_context({"grid.color": "0.85", "grid.linewidth": 0.5}):
        return fig.add_axes(rect, projection="3d", proj_type="ortho")


def _draw_surface(ax, state: StateDump, limits: np.ndarray, view, *, small: bool = False) -> None:
    verts, rgb = _shaded_triangles(state, view)
    coll = Poly3DCollection(verts, facecolors=rgb, edgecolors=rgb, linewidths=0.25)
    ax.add_collection3d(coll)
    ax.set_xlim(*limits[0])
    ax.set_ylim(*limits[1])
    ax.set_zlim(*limits[2])
    ax.set_box_aspect((1.0, 1.0, 1.0), zoom=0.94 if small else 1.0)
    ax.view_init(elev=view[0], azim=view[1])
    fs = "x-small" if small else "small"
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(4 if small else 5, steps=[1, 2, 2.5, 5, 10]))
        axis.pane.set_facecolor((0.96, 0.96, 0.96, 1.0))
        axis.pane.set_edgecolor("0.8")
    ax.tick_params(labelsize=fs, pad=0)
    lp = -2 if small else 0
    ax.set_xlabel("x (µm)", fontsize=fs, labelpad=lp)
    ax.set_ylabel("y (µm)", fontsize=fs, labelpad=lp)
    ax.set_zlabel("z (µm)", fontsize=fs, labelpad=lp)


def _pressure_norm(states: Sequence[StateDump], pressure_range_kpa):
    """(norm, cmap name, colourbar extend) for the fluid pressure in kPa.

    Default range: 0.5th..99.5th percentile of the fluid pressures of all ``states``;
    if any fluid pressure is negative the lower end is the most negative value and the
    map is diverging, centred on 0.
    """
    p = np.concatenate([s.pressure[s.fluid] for s in states]) * _KPA
    p = p[np.isfinite(p)]
    if p.size == 0:
        p = np.zeros(1)
    pmin, pmax = float(p.min()), float(p.max())
    if pressure_range_kpa is not None:
        try:
            lo, hi = (float(v) for v in pressure_range_kpa)
        except (TypeError, ValueError):
            raise ValueError(f"pressure_range_kpa must be a (low, high) pair, got {pressure_range_kpa!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"pressure_range_kpa must have finite low < high, got {pressure_range_kpa!r}")
    else:
        lo, hi = (float(v) for v in np.percentile(p, [0.5, 99.5]))
        if pmin < 0.0:
            lo = pmin
    if hi - lo < 1e-6 * max(abs(lo), abs(hi), 1.0):
        lo, hi = lo - 1.0, hi + 1.0
    over, under = pmax > hi, pmin < lo
    extend = {(True, True): "both", (True, False): "max", (False, True): "min"}.get((over, under), "neither")
    if lo < 0.0 < hi:
        return TwoSlopeNorm(vcenter=0.0, vmin=lo, vmax=hi), _DIVERGING_CMAP, extend
    return Normalize(vmin=lo, vmax=hi), _SEQUENTIAL_CMAP, extend


def _draw_section(ax, state: StateDump, sec: Section, norm, cmap: str, limits2d: np.ndarray,
                  *, small: bool = False):
    """Fluid discs coloured by pressure, wall discs, the wall outline; returns the fluid collection."""
    fluid = sec.in_slab & state.fluid
    wall = sec.in_slab & state.wall
    d_fluid = _FLUID_DISC * state.spacing * _UM
    d_wall = _WALL_DISC * state.bond_length * _UM
    xy_f = sec.coords[fluid] * _UM
    xy_w = sec.coords[wall] * _UM
    fcoll = EllipseCollection(
        np.full(len(xy_f), d_fluid), np.full(len(xy_f), d_fluid), np.zeros(len(xy_f)), units="xy",
        offsets=xy_f, offset_transform=ax.transData, cmap=cmap, norm=norm,
        edgecolors="0.3", linewidths=0.2, zorder=2,
    )
    fcoll.set_array(state.pressure[fluid] * _KPA)
    ax.add_collection(fcoll)
    wcoll = EllipseCollection(
        np.full(len(xy_w), d_wall), np.full(len(xy_w), d_wall), np.zeros(len(xy_w)), units="xy",
        offsets=xy_w, offset_transform=ax.transData, facecolors=_WALL_PARTICLE_COLOUR,
        edgecolors=_WALL_PARTICLE_EDGE, linewidths=0.3, zorder=3,
    )
    ax.add_collection(wcoll)
    lw = 0.8 if small else 1.0
    for loop in sec.loops:
        closed = np.vstack([loop, loop[:1]]) * _UM
        ax.plot(closed[:, 0], closed[:, 1], color=_OUTLINE_COLOUR, linewidth=lw, zorder=4,
                solid_joinstyle="round")
    ax.set_xlim(*limits2d[0])
    ax.set_ylim(*limits2d[1])
    ax.set_aspect("equal", adjustable="box")
    fs = "x-small" if small else "small"
    ax.tick_params(labelsize=fs)
    ax.set_xlabel(f"{sec.labels[0]} (µm)", fontsize=fs)
    ax.set_ylabel(f"{sec.labels[1]} (µm)", fontsize=fs, labelpad=1 if small else 4)
    for loc in (ax.xaxis, ax.yaxis):
        loc.set_major_locator(MaxNLocator(4 if small else 6, steps=[1, 2, 2.5, 5, 10]))
    ax.grid(True, color="0.92", linewidth=0.5, zorder=0)
    ax.set_axisbelow(True)
    return fcoll


def _cube_limits(states: Sequence[StateDump], margin: float = 0.04) -> np.ndarray:
    """(3, 2) equal-length axis limits in µm enclosing the walls of all ``states``."""
    lo = np.min([s.points[s.wall].min(axis=0) for s in states], axis=0) * _UM
    hi = np.max([s.points[s.wall].max(axis=0) for s in states], axis=0) * _UM
    centre = 0.5 * (lo + hi)
    half = 0.5 * float(np.max(hi - lo)) * (1.0 + margin)
    return np.stack([centre - half, centre + half], axis=1)


def _square_limits(sections: Sequence[Section], states: Sequence[StateDump], margin: float = 0.06) -> np.ndarray:
    """(2, 2) equal-length in-plane limits in µm enclosing the wall outlines and slab particles."""
    pts = []
    for sec in sections:
        pts.append(sec.coords[sec.in_slab])
        if len(sec.segments):
            pts.append(sec.segments.reshape(-1, 2))
    xy = np.concatenate(pts) * _UM
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    pad = max(s.bond_length for s in states) * _UM
    centre = 0.5 * (lo + hi)
    half = 0.5 * float(np.max(hi - lo)) * (1.0 + margin) + 0.5 * pad
    return np.stack([centre - half, centre + half], axis=1)


def _check_view(view) -> tuple[float, float]:
    try:
        elev, azim = (float(v) for v in view)
    except (TypeError, ValueError):
        raise ValueError(f"view must be an (elevation, azimuth) pair in degrees, got {view!r}") from None
    if not (math.isfinite(elev) and math.isfinite(azim)):
        raise ValueError(f"view must be finite, got {view!r}")
    return elev, azim


def _default_title(path: Path) -> str:
    parent = path.parent.name
    label = state_label(parent)  # the state folder's "X/X0 = 0.50", else the file's name
    return label if label != parent else path.name


def _colourbar(fig: Figure, mappable, cax, extend: str, fontsize: str):
    """Pressure colourbar; a diverging (two-slope) scale gets ticks on both sides of 0."""
    cb = fig.colorbar(mappable, cax=cax, extend=extend)
    norm = mappable.norm
    if isinstance(norm, TwoSlopeNorm):
        lower = MaxNLocator(3).tick_values(norm.vmin, 0.0)
        upper = MaxNLocator(5).tick_values(0.0, norm.vmax)
        ticks = sorted({float(t) for t in np.concatenate([lower, upper]) if norm.vmin <= t <= norm.vmax})
        cb.set_ticks(ticks)
    cb.set_label("fluid pressure (kPa)", fontsize=fontsize)
    cb.ax.tick_params(labelsize=fontsize)
    return cb


def _section_legend(ax) -> None:
    handles = [
        Line2D([], [], linestyle="none", marker="o", markersize=6, markerfacecolor=_WALL_PARTICLE_COLOUR,
               markeredgecolor=_WALL_PARTICLE_EDGE, markeredgewidth=0.5, label="wall particles"),
        Line2D([], [], color=_OUTLINE_COLOUR, linewidth=1.0, label="wall mesh section"),
    ]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(-0.02, -0.13), ncol=2, frameon=False,
              fontsize="small", borderaxespad=0.0, handletextpad=0.4, columnspacing=1.5)
