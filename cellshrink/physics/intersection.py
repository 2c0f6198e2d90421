"""Wall self-intersection check (docs/verification.md, check 11.5): pairs of wall triangles that cross.

A pair of triangles is tested only if the triangles share no vertex. Triangles sharing an edge or
a vertex touch by construction (the shared vertex is a common point), so an exact test would
report every such pair; they are skipped. The check therefore does not see a triangle folding
over within its own vertex fan (a local inversion); it sees every crossing of one part of the
wall through another, which is what self-contact (physics/self_contact.py, 2-ring exclusion)
must prevent.

The triangle–triangle predicate (plane rejection, edge–triangle tests, coplanar 2-D test, sign
tolerance ``EPS``) is in physics/tri_tri.py; this module finds the candidate pairs and reports.

Candidates come from a uniform grid over triangle bounding boxes (cell side ≈ the mean triangle
extent; each triangle listed in every cell its box overlaps, counting sort). Each unordered pair
with overlapping boxes is tested once, in the cell that holds the lower corner of the boxes'
intersection, so the work is ~O(F) and each triangle's scan is independent (parallel, gather
style: a triangle records its intersections with higher-numbered triangles only).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from .tri_tri import _tri_tri, triangles_intersect  # triangles_intersect: re-exported

__all__ = [
    "triangles_intersect",
    "count_triangle_intersections",
    "triangle_intersection_pairs",
    "triangle_intersection_pairs_bruteforce",
    "SelfIntersections",
    "wall_self_intersections",
]

BOX_PAD = 1e-9  # bounding boxes are padded by BOX_PAD · (largest triangle extent)
MAX_CELLS = 4_000_000
CELLS_PER_TRIANGLE = 8


# --------------------------------------------------------------------------
# Mesh pairs
# --------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _vertex(vertices, k):
    return (vertices[k, 0], vertices[k, 1], vertices[k, 2])


@njit(cache=True, inline="always")
def _share_vertex(triangles, s, t):
    for a in range(3):
        va = triangles[s, a]
        if va == triangles[t, 0] or va == triangles[t, 1] or va == triangles[t, 2]:
            return True
    return False


@njit(cache=True)
def _pair_test(vertices, triangles, ext, s, t):
    """Triangles s and t share no vertex and intersect."""
    if _share_vertex(triangles, s, t):
        return False
    return _tri_tri(_vertex(vertices, triangles[s, 0]), _vertex(vertices, triangles[s, 1]),
                    _vertex(vertices, triangles[s, 2]), _vertex(vertices, triangles[t, 0]),
                    _vertex(vertices, triangles[t, 1]), _vertex(vertices, triangles[t, 2]),
                    max(ext[s], ext[t]))


# --------------------------------------------------------------------------
# Boxes and grid
# --------------------------------------------------------------------------
@njit(cache=True)
def _boxes(vertices, triangles):
    """Padded bounding boxes lo, hi (F,3) and extents ext (F,) of the triangles."""
    nf = triangles.shape[0]
    lo = np.empty((nf, 3))
    hi = np.empty((nf, 3))
    ext = np.empty(nf)
    emax = 0.0
    for t in range(nf):
        e = 0.0
        for d in range(3):
            a = vertices[triangles[t, 0], d]
            b = vertices[triangles[t, 1], d]
            c = vertices[triangles[t, 2], d]
            lo[t, d] = min(a, b, c)
            hi[t, d] = max(a, b, c)
            e = max(e, hi[t, d] - lo[t, d])
        ext[t] = e
        emax = max(emax, e)
    pad = BOX_PAD * emax
    for t in range(nf):
        for d in range(3):
            lo[t, d] -= pad
            hi[t, d] += pad
    return lo, hi, ext


@njit(cache=True, inline="always")
def _boxes_overlap(lo, hi, s, t):
    return (lo[s, 0] <= hi[t, 0] and lo[t, 0] <= hi[s, 0] and lo[s, 1] <= hi[t, 1] and lo[t, 1] <= hi[s, 1]
            and lo[s, 2] <= hi[t, 2] and lo[t, 2] <= hi[s, 2])


@njit(cache=True, inline="always")
def _cell_of(v, g0, inv_h, n):
    return min(max(int((v - g0) * inv_h), 0), n - 1)


@njit(cache=True)
def _grid(lo, hi, ext):
    """Uniform grid over the boxes: origin g0 (3,), 1/h, dims (3,), cell CSR (cell_start, cell_tri)
    and each triangle's cell range c0, c1 (F,3) (inclusive)."""
    nf = lo.shape[0]
    g0 = np.empty(3)
    g1 = np.empty(3)
    for d in range(3):
        g0[d] = lo[:, d].min()
        g1[d] = hi[:, d].max()
    h = max(ext.mean(), 1e-300)
    cap = max(4096, min(MAX_CELLS, CELLS_PER_TRIANGLE * nf))
    dims = np.empty(3, np.int64)
    while True:
        for d in range(3):
            dims[d] = int(min((g1[d] - g0[d]) / h, 4.0 * MAX_CELLS)) + 1
        if dims[0] * dims[1] * dims[2] <= cap:
            break
        h *= 1.25
    inv_h = 1.0 / h
    c0 = np.empty((nf, 3), np.int64)
    c1 = np.empty((nf, 3), np.int64)
    ncell = dims[0] * dims[1] * dims[2]
    cell_start = np.zeros(ncell + 1, np.int64)
    for t in range(nf):
        for d in range(3):
            c0[t, d] = _cell_of(lo[t, d], g0[d], inv_h, dims[d])
            c1[t, d] = _cell_of(hi[t, d], g0[d], inv_h, dims[d])
        for z in range(c0[t, 2], c1[t, 2] + 1):
            for y in range(c0[t, 1], c1[t, 1] + 1):
                for x in range(c0[t, 0], c1[t, 0] + 1):
                    cell_start[(z * dims[1] + y) * dims[0] + x + 1] += 1
    for c in range(ncell):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:ncell].copy()
    cell_tri = np.empty(cell_start[ncell], np.int64)
    for t in range(nf):  # ascending t: every cell's list is sorted
        for z in range(c0[t, 2], c1[t, 2] + 1):
            for y in range(c0[t, 1], c1[t, 1] + 1):
                for x in range(c0[t, 0], c1[t, 0] + 1):
                    c = (z * dims[1] + y) * dims[0] + x
                    cell_tri[fill[c]] = t
                    fill[c] += 1
    return g0, inv_h, dims, cell_start, cell_tri, c0, c1


@njit(cache=True)
def _scan(s, vertices, triangles, lo, hi, ext, g0, inv_h, dims, cell_start, cell_tri, c0, c1, out, off, store):
    """Triangles t > s that intersect s (each box-overlapping pair tested once, in the cell of the
    lower corner of the boxes' intersection). Returns (count, smallest t or -1); with ``store``
    writes them to out[off:off+count] in scan order."""
    cnt = 0
    first = -1
    for z in range(c0[s, 2], c1[s, 2] + 1):
        for y in range(c0[s, 1], c1[s, 1] + 1):
            for x in range(c0[s, 0], c1[s, 0] + 1):
                c = (z * dims[1] + y) * dims[0] + x
                for e in range(cell_start[c], cell_start[c + 1]):
                    t = cell_tri[e]
                    if t <= s or not _boxes_overlap(lo, hi, s, t):
                        continue
                    if (_cell_of(max(lo[s, 0], lo[t, 0]), g0[0], inv_h, dims[0]) != x
                            or _cell_of(max(lo[s, 1], lo[t, 1]), g0[1], inv_h, dims[1]) != y
                            or _cell_of(max(lo[s, 2], lo[t, 2]), g0[2], inv_h, dims[2]) != z):
                        continue
                    if _pair_test(vertices, triangles, ext, s, t):
                        if store:
                            out[off + cnt] = t
                        cnt += 1
                        if first < 0 or t < first:
                            first = t
    return cnt, first


@njit(cache=True, parallel=True)
def _count_pass(vertices, triangles, lo, hi, ext, g0, inv_h, dims, cell_start, cell_tri, c0, c1):
    nf = triangles.shape[0]
    cnt = np.zeros(nf, np.int64)
    first = np.empty(nf, np.int64)
    dummy = np.empty(1, np.int64)
    for s in prange(nf):
        cnt[s], first[s] = _scan(s, vertices, triangles, lo, hi, ext, g0, inv_h, dims, cell_start, cell_tri,
                                 c0, c1, dummy, 0, False)
    return cnt, first


@njit(cache=True, parallel=True)
def _fill_pass(vertices, triangles, lo, hi, ext, g0, inv_h, dims, cell_start, cell_tri, c0, c1, start):
    nf = triangles.shape[0]
    out = np.empty(start[nf], np.int64)
    for s in prange(nf):
        _scan(s, vertices, triangles, lo, hi, ext, g0, inv_h, dims, cell_start, cell_tri, c0, c1, out,
              start[s], True)
    return out


@njit(cache=True)
def count_triangle_intersections(vertices, triangles):
    """Number of intersecting triangle pairs that share no vertex, and the lexicographically first
    such pair (s < t) as an int64 array (2,) ([-1, -1] if none).

    ``vertices (V,3) float64``, ``triangles (F,3) int64`` (e.g. the wall's current positions
    ``x[n_fluid:]`` and its triangles). Grid-accelerated, ~O(F); see the module docstring.
    """
    first_pair = np.full(2, -1, np.int64)
    if triangles.shape[0] < 2:
        return 0, first_pair
    lo, hi, ext = _boxes(vertices, triangles)
    g0, inv_h, dims, cell_start, cell_tri, c0, c1 = _grid(lo, hi, ext)
    cnt, first = _count_pass(vertices, triangles, lo, hi, ext, g0, inv_h, dims, cell_start, cell_tri, c0, c1)
    total = 0
    for s in range(triangles.shape[0]):
        if cnt[s] > 0:
            if total == 0:
                first_pair[0] = s
                first_pair[1] = first[s]
            total += cnt[s]
    return total, first_pair


@njit(cache=True)
def _pairs_grid(vertices, triangles):
    nf = triangles.shape[0]
    if nf < 2:
        return np.empty((0, 2), np.int64)
    lo, hi, ext = _boxes(vertices, triangles)
    g0, inv_h, dims, cell_start, cell_tri, c0, c1 = _grid(lo, hi, ext)
    cnt, _ = _count_pass(vertices, triangles, lo, hi, ext, g0, inv_h, dims, cell_start, cell_tri, c0, c1)
    start = np.zeros(nf + 1, np.int64)
    for s in range(nf):
        start[s + 1] = start[s] + cnt[s]
    other = _fill_pass(vertices, triangles, lo, hi, ext, g0, inv_h, dims, cell_start, cell_tri, c0, c1, start)
    pairs = np.empty((start[nf], 2), np.int64)
    for s in range(nf):
        seg = np.sort(other[start[s]:start[s + 1]])
        for e in range(seg.shape[0]):
            pairs[start[s] + e, 0] = s
            pairs[start[s] + e, 1] = seg[e]
    return pairs


@njit(cache=True, parallel=True)
def _pairs_bruteforce(vertices, triangles):
    nf = triangles.shape[0]
    lo, hi, ext = _boxes(vertices, triangles)
    hit = np.zeros((nf, nf), np.bool_)
    for s in prange(nf):
        for t in range(s + 1, nf):
            if _boxes_overlap(lo, hi, s, t) and _pair_test(vertices, triangles, ext, s, t):
                hit[s, t] = True
    return np.argwhere(hit).astype(np.int64)


def _check_mesh(vertices, triangles):
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] != 3:
        raise ValueError(f"vertices must have shape (V, 3), got {v.shape}")
    t = np.asarray(triangles)
    if t.size == 0:
        t = t.reshape(0, 3)
    if t.ndim != 2 or t.shape[1] != 3 or not np.issubdtype(t.dtype, np.integer):
        raise ValueError("triangles must be an integer array of shape (F, 3)")
    if t.size and (t.min() < 0 or t.max() >= v.shape[0]):
        raise ValueError("triangle vertex index out of range")
    if not np.all(np.isfinite(v)):
        raise ValueError("vertices contain non-finite values")
    return v, np.ascontiguousarray(t, dtype=np.int64)


def triangle_intersection_pairs(vertices, triangles) -> np.ndarray:
    """All intersecting pairs (s < t) that share no vertex, (M,2) int64, sorted (grid search)."""
    return _pairs_grid(*_check_mesh(vertices, triangles))


def triangle_intersection_pairs_bruteforce(vertices, triangles) -> np.ndarray:
    """O(F²) reference of :func:`triangle_intersection_pairs` (same predicate and box padding)."""
    v, t = _check_mesh(vertices, triangles)
    if t.shape[0] < 2:
        return np.empty((0, 2), np.int64)
    return _pairs_bruteforce(v, t)


# --------------------------------------------------------------------------
# Report for error messages
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class SelfIntersections:
    """Result of :func:`wall_self_intersections`: ``count`` intersecting triangle pairs; ``pair``
    the first (s, t) or None; ``pair_vertex_ids`` (2,3) and ``pair_vertices`` (2,3,3) of that pair."""

    count: int
    pair: tuple[int, int] | None
    pair_vertex_ids: np.ndarray | None
    pair_vertices: np.ndarray | None

    @property
    def ok(self) -> bool:
        return self.count == 0

    def message(self) -> str:
        if self.count == 0:
            return "wall: no self-intersection"
        s, t = self.pair
        with np.printoptions(precision=6, suppress=False):
            return (f"wall self-intersection: {self.count} crossing triangle pair(s); first: triangles {s} "
                    f"(vertices {self.pair_vertex_ids[0].tolist()}) and {t} "
                    f"(vertices {self.pair_vertex_ids[1].tolist()}) at\n{self.pair_vertices[0]}\nand\n"
                    f"{self.pair_vertices[1]}")

    def __str__(self) -> str:
        return self.message()


def wall_self_intersections(vertices, triangles) -> SelfIntersections:
    """Check a wall mesh for crossing triangles (pairs sharing no vertex), for the final-state check."""
    v, t = _check_mesh(vertices, triangles)
    count, first = count_triangle_intersections(v, t)
    if count == 0:
        return SelfIntersections(0, None, None, None)
    s, u = int(first[0]), int(first[1])
    ids = t[[s, u]].copy()
    return SelfIntersections(int(count), (s, u), ids, v[ids].copy())
