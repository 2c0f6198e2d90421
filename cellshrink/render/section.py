"""The mid-plane section of a state: the slab of particles around a plane and the exact cut of the
wall mesh by it, chained into closed loops: the cut the shape metrics measure
(:func:`cellshrink.metrics.plane_cut`), through the volume centroid they measure."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..metrics import plane_cut
from ..metrics.dimples import BuckledShape, measure_dimples
from .reading import _UM, StateDump

_AXES = ("x", "y", "z", "thin", "dimple")


@dataclass(frozen=True, eq=False)
class Section:
    """A planar section of one state (lengths in m).

    ``origin`` and the orthonormal ``u``, ``w``, ``normal`` (u x w = normal) define the
    plane; ``coords`` are the (N, 2) in-plane coordinates of every point
    (``(x - origin) . u`` and ``. w``, plus ``offset`` so axis-aligned planes keep lab
    coordinates); ``in_slab`` marks points with ``|distance| <= thickness / 2``.
    ``segments`` (M, 2, 2) are the plane-triangle intersections (in-plane coordinates),
    ``start_edge``/``end_edge`` (M,) the mesh edge (``lo * N + hi``) each segment starts /
    ends on -- for a closed mesh every edge key appears once in each; ``loops`` are the
    segments chained into closed polylines (first point not repeated). They are the
    :class:`cellshrink.metrics.PlaneCut` of the wall mesh by the plane.
    """

    origin: np.ndarray
    u: np.ndarray
    w: np.ndarray
    normal: np.ndarray
    offset: np.ndarray
    labels: tuple[str, str]
    description: str
    thickness: float
    coords: np.ndarray
    distance: np.ndarray
    in_slab: np.ndarray
    segments: np.ndarray
    start_edge: np.ndarray
    end_edge: np.ndarray
    loops: list[np.ndarray]

    @property
    def closed(self) -> bool:
        """True if the segments chain into closed loops that use every segment."""
        return bool(len(self.loops)) and sum(len(lp) for lp in self.loops) == len(self.segments)


def _plane_frame(state: StateDump, axis: str):
    """(u, w, normal, use lab offset, axis labels, description) for a section axis."""
    eye = np.eye(3)
    if axis == "z":
        return eye[0], eye[1], eye[2], True, ("x", "y"), "plane z = {c:.1f} µm"
    if axis == "x":
        return eye[1], eye[2], eye[0], True, ("y", "z"), "plane x = {c:.1f} µm"
    if axis == "y":
        return eye[0], eye[2], -eye[1], True, ("x", "z"), "plane y = {c:.1f} µm"
    if axis == "thin":
        v = state.points[np.unique(state.triangles)]
        cov = np.cov((v - v.mean(axis=0)).T)
        _, vec = np.linalg.eigh(cov)  # ascending variance
        n, u = vec[:, 0], vec[:, 2]
        for a in (n, u):  # deterministic signs
            if a[np.argmax(np.abs(a))] < 0:
                a *= -1.0
        w = np.cross(n, u)
        return u, w, n, False, ("u", "v"), "plane normal to the thinnest axis (u: longest)"
    if axis == "dimple":
        axis_d = dimple_axis(state)
        if axis_d is None:
            return (*_plane_frame(state, "z")[:5], "no dimple: plane z = {c:.1f} µm")
        w = axis_d
        u = np.cross(w, eye[np.argmin(np.abs(w))])
        u /= np.linalg.norm(u)
        return u, w, np.cross(u, w), False, ("u", "along the dimple axis"), \
            "plane through the dimple axis (up: out of it)"
    raise ValueError(f"section axis must be one of {', '.join(_AXES)}, got {axis!r}")


def _wall(state: StateDump) -> tuple[np.ndarray, np.ndarray]:
    """The wall's points and its triangles renumbered onto them."""
    wall = np.unique(state.triangles)
    return state.points[wall], np.searchsorted(wall, state.triangles)


@lru_cache(maxsize=16)
def _buckled_shape(state: StateDump) -> BuckledShape:
    """The buckled-wall measures of a dump's wall, once per dump (a dump is hashed by identity)."""
    return measure_dimples(*_wall(state))


def dimple_axis(state: StateDump) -> np.ndarray | None:
    """Unit axis of the state's largest dimple (metrics.dimples), pointing out of it; None without one."""
    b = _buckled_shape(state)
    return None if b.dimples == 0 else np.asarray(b.axis, dtype=np.float64)


def dimple_view(state: StateDump) -> tuple[float, float] | None:
    """Camera (elevation, azimuth) in degrees looking into the largest dimple along its axis."""
    a = dimple_axis(state)
    if a is None:
        return None
    return math.degrees(math.asin(max(-1.0, min(1.0, float(a[2]))))), math.degrees(math.atan2(a[1], a[0]))


def make_section(state: StateDump, axis: str = "z", thickness: float | None = None) -> Section:
    """The section of ``state`` by the plane through the wall centroid normal to ``axis``.

    ``axis``: "x", "y", "z", "thin" (the wall's smallest principal axis) or "dimple" (the plane
    through the largest dimple's axis and the centre of the sphere it is measured against, the axis
    drawn upwards; plane z where the wall has no dimple).
    ``thickness``: slab thickness in m for the particles drawn (default: one fluid spacing).
    """
    u, w, n, lab, labels, description = _plane_frame(state, axis)
    if thickness is None:
        thickness = state.spacing
    thickness = float(thickness)
    if not math.isfinite(thickness) or thickness <= 0.0:
        raise ValueError(f"slab thickness must be a positive length in m, got {thickness!r}")
    origin = state.centroid
    if axis == "dimple" and not description.startswith("no dimple"):
        origin = _buckled_shape(state).center
    offset = np.array([origin @ u, origin @ w]) if lab else np.zeros(2)
    rel = state.points - origin
    coords = np.stack([rel @ u, rel @ w], axis=1) + offset
    dist = rel @ n
    in_slab = np.abs(dist) <= 0.5 * thickness
    try:
        cut = plane_cut(state.triangles, np.column_stack([coords, dist]))
    except ValueError as err:
        raise ValueError(f"{state.path}: cannot cut the wall mesh by the section plane ({err})") from None
    c = round(float(origin @ n) * _UM, 1) + 0.0  # no "-0.0"
    return Section(origin, u, w, n, offset, labels, description.format(c=c), thickness,
                   coords, dist, in_slab, cut.segments, cut.start_edge, cut.end_edge, cut.loops())
