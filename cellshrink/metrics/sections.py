"""Plane sections of a closed, outward-oriented triangle mesh: the cut into loops.

The plane's orthonormal basis, the mesh edges each crossed triangle's segment
starts and ends on, the chaining of the segments into closed loops (islands and
holes) with their crossing points in the plane's 2-D coordinates, and the loop
label of every segment. :func:`plane_cut` is the cut the metrics measure and the
pictures of :mod:`cellshrink.render` draw. The measures of a section are in
:mod:`.shape`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = ["PlaneCut", "plane_cut"]


@njit(cache=True)
def _cycle_labels(nxt):
    """Cycle index of every element of the permutation ``nxt``, and the number of cycles."""
    n = nxt.shape[0]
    label = np.full(n, -1, dtype=np.int64)
    loops = 0
    for s in range(n):
        if label[s] >= 0:
            continue
        k = s
        while label[k] < 0:
            label[k] = loops
            k = nxt[k]
        loops += 1
    return label, loops


def _plane_basis(normal):
    """Orthonormal (u, v) with u x v = normal."""
    n = normal / np.linalg.norm(normal)
    e = np.zeros(3)
    e[np.argmin(np.abs(n))] = 1.0
    u = np.cross(n, e)
    u /= np.linalg.norm(u)
    return u, np.cross(n, u), n


def _crossed_edges(t, d):
    """The mesh edges on which each crossed triangle's segment starts and ends.

    ``d`` (V,) is the signed distance of the vertices from the plane. Returns
    ``lo, hi`` (M,) (the start edge of each segment, lo < hi) and the integer
    keys ``key_start, key_end`` (M,) of the start and end edges.
    """
    pos = d >= 0.0
    s = pos[t]
    s_next = s[:, [1, 2, 0]]
    hit = np.any(s != s_next, axis=1)
    if not hit.any():
        raise ValueError("section plane does not intersect the mesh")
    tc = t[hit]
    si, sj = s[hit], s_next[hit]
    rows = np.arange(tc.shape[0])
    k_start = np.argmax(si & ~sj, axis=1)  # edge going + -> -
    k_end = np.argmax(~si & sj, axis=1)  # edge going - -> +

    def edge(k):
        a = tc[rows, k]
        b = tc[rows, (k + 1) % 3]
        return np.minimum(a, b), np.maximum(a, b)

    lo, hi = edge(k_start)
    nv = d.shape[0]
    key_start = lo * nv + hi
    lo_e, hi_e = edge(k_end)
    key_end = lo_e * nv + hi_e
    return lo, hi, key_start, key_end


def _chain_segments(key_start, key_end):
    """Successor ``nxt`` (M,) of each segment: the segment starting on the edge where it ends."""
    order = np.argsort(key_start, kind="stable")
    ks = key_start[order]
    m = ks.shape[0]
    if m > 1 and np.any(ks[1:] == ks[:-1]):
        raise ValueError("section is not a set of simple closed loops (non-manifold mesh)")
    idx = np.searchsorted(ks, key_end)
    idx[idx >= m] = 0
    if not np.array_equal(ks[idx], key_end):
        raise ValueError("section is not closed (open mesh?)")
    nxt = order[idx]
    if np.unique(nxt).shape[0] != m:
        raise ValueError("section is not a set of simple closed loops (non-manifold mesh)")
    return nxt


@dataclass(frozen=True, eq=False)
class PlaneCut:
    """The cut of a closed mesh by a plane: M segments, one per crossed triangle, chained into
    closed loops.

    ``start`` (M, 2): the point where each segment starts, in the plane's coordinates; a segment
    ends where the segment ``nxt[i]`` starts. ``start_edge``, ``end_edge`` (M,): the mesh edge
    (``lo * V + hi``, lo < hi) each segment starts and ends on; every edge key of a closed mesh
    appears once in each. The mesh's inside is on the left of every segment.
    """

    start: np.ndarray
    nxt: np.ndarray
    start_edge: np.ndarray
    end_edge: np.ndarray

    @property
    def segments(self) -> np.ndarray:
        """(M, 2, 2): the start and end point of every segment."""
        return np.stack([self.start, self.start[self.nxt]], axis=1)

    def loops(self) -> list[np.ndarray]:
        """Every closed loop as its points in chain order (the first not repeated), in the order of
        their first segment; islands counter-clockwise about the plane's normal, holes clockwise."""
        label, n_loops = _cycle_labels(self.nxt)
        firsts = np.unique(label, return_index=True)[1]
        out = []
        for first in firsts[:n_loops]:
            chain = [int(first)]
            k = int(self.nxt[first])
            while k != first:
                chain.append(k)
                k = int(self.nxt[k])
            out.append(self.start[chain])
        return out


def plane_cut(t, rel) -> PlaneCut:
    """The cut of the mesh with triangles ``t`` (F, 3) by the plane in which the vertices have
    in-plane coordinates ``rel[:, :2]`` and signed distance ``rel[:, 2]``.

    A vertex with distance exactly 0 counts as on the positive side. Each crossing point is
    interpolated along its edge from the lower to the higher vertex index, so the two triangles
    sharing an edge agree bit for bit. ValueError if the plane misses the mesh or the segments
    do not chain into simple closed loops (an open or non-manifold mesh)."""
    d = rel[:, 2]
    lo, hi, key_start, key_end = _crossed_edges(t, d)
    nxt = _chain_segments(key_start, key_end)
    # crossing point on edge (lo, hi), computed in the same order for both triangles
    dlo, dhi = d[lo], d[hi]
    tt = (dlo / (dlo - dhi))[:, None]
    p = rel[lo, :2] + tt * (rel[hi, :2] - rel[lo, :2])  # start point of each segment
    return PlaneCut(p, nxt, key_start, key_end)


def _section_segments(t, rel):
    """Segments of the section: start points ``p`` (M,2) in the plane and successors ``nxt`` (M,).

    ``rel`` (V,3) holds the vertices' in-plane coordinates and signed distance.
    """
    cut = plane_cut(t, rel)
    return cut.start, cut.nxt
