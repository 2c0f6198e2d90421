"""The mid-plane section of a state: the slab of particles around a plane and the exact cut of the
wall mesh by it, chained into closed loops."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .reading import _UM, StateDump

_AXES = ("x", "y", "z", "thin")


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
    segments chained into closed polylines (first point not repeated).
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
    raise ValueError(f"section axis must be one of {', '.join(_AXES)}, got {axis!r}")


def make_section(state: StateDump, axis: str = "z", thickness: float | None = None) -> Section:
    """The section of ``state`` by the plane through the wall centroid normal to ``axis``.

    ``axis``: "x", "y", "z" or "thin" (the wall's smallest principal axis).
    ``thickness``: slab thickness in m for the particles drawn (default: one fluid spacing).
    """
    u, w, n, lab, labels, description = _plane_frame(state, axis)
    if thickness is None:
        thickness = state.spacing
    thickness = float(thickness)
    if not math.isfinite(thickness) or thickness <= 0.0:
        raise ValueError(f"slab thickness must be a positive length in m, got {thickness!r}")
    origin = state.centroid
    offset = np.array([origin @ u, origin @ w]) if lab else np.zeros(2)
    rel = state.points - origin
    coords = np.stack([rel @ u, rel @ w], axis=1) + offset
    dist = rel @ n
    in_slab = np.abs(dist) <= 0.5 * thickness
    segments, start_edge, end_edge = _plane_cut(state.triangles, coords, dist, state.points.shape[0])
    loops = _chain_loops(segments, start_edge, end_edge)
    c = round(float(origin @ n) * _UM, 1) + 0.0  # no "-0.0"
    return Section(origin, u, w, n, offset, labels, description.format(c=c), thickness,
                   coords, dist, in_slab, segments, start_edge, end_edge, loops)


def _plane_cut(triangles: np.ndarray, coords: np.ndarray, dist: np.ndarray, n_points: int):
    """Segments where the plane (signed distance ``dist``) cuts the triangles.

    A vertex with distance exactly 0 counts as on the positive side, so every cut
    triangle has exactly one edge going + -> - (the segment's start) and one going
    - -> + (its end).  Each crossing point is interpolated along its edge from the
    lower to the higher vertex index, so the two triangles sharing the edge agree bit
    for bit.
    """
    pos = dist[triangles] >= 0.0
    nxt = pos[:, [1, 2, 0]]
    cut = np.any(pos != nxt, axis=1)
    t = triangles[cut]
    si, sj = pos[cut], nxt[cut]
    rows = np.arange(t.shape[0])

    def crossing(k):
        a, b = t[rows, k], t[rows, (k + 1) % 3]
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        s = (dist[lo] / (dist[lo] - dist[hi]))[:, None]
        return coords[lo] + s * (coords[hi] - coords[lo]), lo * n_points + hi

    p, k_start = crossing(np.argmax(si & ~sj, axis=1))
    q, k_end = crossing(np.argmax(~si & sj, axis=1))
    return np.stack([p, q], axis=1), k_start, k_end


def _chain_loops(segments: np.ndarray, start_edge: np.ndarray, end_edge: np.ndarray) -> list[np.ndarray]:
    """Chain segments into closed polylines via the edge each one ends on.

    Segments whose chain does not close (open or non-manifold mesh) are left out.
    """
    m = segments.shape[0]
    if m == 0:
        return []
    order = np.argsort(start_edge, kind="stable")
    ks = start_edge[order]
    pos = np.minimum(np.searchsorted(ks, end_edge), m - 1)
    nxt = np.where(ks[pos] == end_edge, order[pos], -1)  # next segment, -1 if none
    seen = np.zeros(m, dtype=bool)
    loops = []
    for first in range(m):
        if seen[first]:
            continue
        chain = []
        i = first
        while i >= 0 and not seen[i]:
            seen[i] = True
            chain.append(i)
            i = int(nxt[i])
        if i == first and len(chain) >= 3:
            loops.append(segments[chain, 0, :])
    return loops
