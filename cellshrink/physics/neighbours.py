"""Cell-linked-list neighbour search for the SPH fluid / DEM wall particles.

A pair (i, j), i != j, is a neighbour pair when both particles are fluid and
``d2 < cutoff_ff**2``, or exactly one is wall and ``d2 < cutoff_fw**2``, or both
are wall and ``d2 < cutoff_ww**2`` (``cutoff_ww`` = 0: never), with
``d2 = dx*dx + dy*dy + dz*dz``.  Bonded wall neighbours interact through the
bond array; the wall-wall pairs of the list are for the self-contact of a
folded wall (docs/verification.md, check 11.5).  Lists are returned in CSR form
(``start``, ``nbr``): the neighbours of ``i`` are ``nbr[start[i]:start[i+1]]``,
sorted ascending; the list is symmetric and has no length cap.

Build: points are binned into cubic cells of side ``max(cutoff) / SUB`` by a
counting sort, positions are copied into cell order (structure of arrays),
a first pass counts each particle's candidates (the stencil cells' occupancy,
no distance test) as its capacity, and one distance-testing pass fills the CSR
arrays.  Cells are numbered x-fastest, so each stencil row (fixed y, z) is one
contiguous range of the sorted array; rows farther than the cutoff are
skipped and each row's x range is trimmed to the cutoff sphere
(conservatively, so no pair is ever missed).  Slices are sorted for free by a
CSR transpose, which for a symmetric list yields the same list sorted.
"""

import math
from collections import namedtuple

import numpy as np
from numba import njit, prange

# Cells per cutoff length (cell side = max(cutoff) / SUB; measured fastest).
SUB = 2
# Grid size cap: at most min(MAX_CELLS, max(MIN_CELL_CAP, CELLS_PER_PARTICLE*N)).
MAX_CELLS = 2_000_000
MIN_CELL_CAP = 4096
CELLS_PER_PARTICLE = 16
# Relative + absolute (cell units) margin on the stencil radius, so rounding in
# the cell coordinates can never exclude a pair closer than the cutoff.
_REL_MARGIN = 1e-6
_ABS_MARGIN = 1e-6


# --------------------------------------------------------------------------
# njit kernels
# --------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _cell_coord(v, lo, inv_h, n):
    """Cell-unit coordinate ``u`` and its clamped cell index."""
    u = (v - lo) * inv_h
    return u, min(max(int(u), 0), n - 1)


@njit(cache=True)
def _bounding_box(x):
    """Per-axis minimum and maximum of ``x (N>=1, 3)``."""
    lo = x[0].copy()
    hi = x[0].copy()
    for i in range(1, x.shape[0]):
        for d in range(3):
            v = x[i, d]
            if v < lo[d]:
                lo[d] = v
            if v > hi[d]:
                hi[d] = v
    return lo, hi


@njit(cache=True)
def _cell_sort(x, is_wall, lo, inv_h, nx, ny, nz):
    """Stable counting sort of the particles into cells.

    Returns ``cell_start (ncell+1,)``, ``order`` (sorted slot -> particle) and
    the positions ``xs (3, N)`` / wall flags ``ws`` in sorted order.
    """
    n = x.shape[0]
    ncell = nx * ny * nz
    cell = np.empty(n, np.int64)
    cell_start = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        cx = _cell_coord(x[i, 0], lo[0], inv_h, nx)[1]
        cy = _cell_coord(x[i, 1], lo[1], inv_h, ny)[1]
        cz = _cell_coord(x[i, 2], lo[2], inv_h, nz)[1]
        c = (cz * ny + cy) * nx + cx
        cell[i] = c
        cell_start[c + 1] += 1
    for c in range(ncell):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:ncell].copy()
    order = np.empty(n, np.int64)
    xs = np.empty((3, n), np.float64)
    ws = np.empty(n, np.uint8)
    for i in range(n):
        c = cell[i]
        p = fill[c]
        fill[c] = p + 1
        order[p] = i
        xs[0, p] = x[i, 0]
        xs[1, p] = x[i, 1]
        xs[2, p] = x[i, 2]
        ws[p] = is_wall[i]
    return cell_start, order, xs, ws


@njit(cache=True, inline="always")
def _gap(u, c):
    """Distance (cell units) from coordinate ``u`` to cell interval [c, c+1]."""
    return max(0.0, c - u, u - (c + 1.0))


@njit(cache=True, inline="always")
def _scan(p, xs, ws, cell_start, order, lo, inv_h, nx, ny, nz,
          cff2, cfw2, cww2, rc_f, rc_w, out, off, candidates_only):
    """Visit the cells around sorted slot ``p``. With ``candidates_only``, return
    the number of candidates in its stencil rows (no distance test); otherwise
    store its neighbours at ``out[off:off+count]`` and return ``count`` (stores
    land below ``off`` + the number of candidates)."""
    xi = xs[0, p]
    yi = xs[1, p]
    zi = xs[2, p]
    ux, cx = _cell_coord(xi, lo[0], inv_h, nx)
    uy, cy = _cell_coord(yi, lo[1], inv_h, ny)
    uz, cz = _cell_coord(zi, lo[2], inv_h, nz)
    # Squared cutoff against a fluid / a wall candidate (-1: never); stencil
    # radius in cell units.
    if ws[p] != 0:
        c2f = cfw2
        c2w = cww2
        rc = rc_w
    else:
        c2f = cff2
        c2w = cfw2
        rc = rc_f
    rc2 = rc * rc
    k = 0
    for z in range(max(int(uz - rc), 0), min(int(uz + rc), nz - 1) + 1):
        gz = _gap(uz, z)
        for y in range(max(int(uy - rc), 0), min(int(uy + rc), ny - 1) + 1):
            gy = _gap(uy, y)
            r2 = rc2 - gy * gy - gz * gz
            if r2 < 0.0:
                continue
            rx = math.sqrt(r2)
            base = (z * ny + y) * nx
            x0 = max(int(ux - rx), 0)
            x1 = min(int(ux + rx), nx - 1)
            if candidates_only:
                k += cell_start[base + x1 + 1] - cell_start[base + x0]
                continue
            # slots as unsigned integers (no negative-index wrap-around); p is an int64 slot
            for q0 in range(cell_start[base + x0], cell_start[base + x1 + 1]):
                q = np.uint64(q0)
                c2 = c2w if ws[q] != 0 else c2f
                dx = xs[0, q] - xi
                dy = xs[1, q] - yi
                dz = xs[2, q] - zi
                hit = (dx * dx + dy * dy + dz * dz < c2) & (q0 != p)
                # Branch-free: always store, advance only on a hit.
                out[np.uint64(off + k)] = order[q]
                k += hit
    return k


@njit(cache=True, parallel=True)
def _candidate_pass(xs, ws, cell_start, order, lo, inv_h, nx, ny, nz, cff2, cfw2, cww2, rc_f, rc_w):
    """Pass 1: number of candidates each particle's scan will visit (original indexing) -- an
    upper bound on its neighbour count, used as its capacity in :func:`_fill_pass`."""
    n = xs.shape[1]
    cap = np.empty(n, np.int64)
    dummy = np.empty(1, np.int32)
    for p in prange(n):
        cap[order[p]] = _scan(np.int64(p), xs, ws, cell_start, order, lo, inv_h, nx, ny, nz,
                              cff2, cfw2, cww2, rc_f, rc_w, dummy, 0, True)
    return cap


@njit(cache=True, parallel=True)
def _fill_pass(xs, ws, cell_start, order, lo, inv_h, nx, ny, nz,
               cff2, cfw2, cww2, rc_f, rc_w, cap_start):
    """Pass 2: neighbours of particle i in traversal order, stored at
    ``tmp[cap_start[i] : cap_start[i] + cnt[i]]`` (capacity from :func:`_candidate_pass`);
    returns ``tmp`` and the neighbour counts ``cnt``."""
    n = xs.shape[1]
    tmp = np.empty(cap_start[n], np.int32)
    cnt = np.empty(n, np.int64)
    for p in prange(n):
        i = order[p]
        cnt[i] = _scan(np.int64(p), xs, ws, cell_start, order, lo, inv_h, nx, ny, nz,
                       cff2, cfw2, cww2, rc_f, rc_w, tmp, cap_start[i], False)
    return tmp, cnt


@njit(cache=True)
def _transpose(tmp, cap_start, start):
    """CSR transpose of the per-particle runs of ``tmp``. As the list is symmetric, this yields the
    same list with every slice sorted ascending (sources are visited in increasing index)."""
    n = start.shape[0] - 1
    pos = start[:n].copy()
    nbr = np.empty(start[n], np.int32)
    for j in range(n):
        first = cap_start[j]
        for e in range(first, first + start[j + 1] - start[j]):
            i = tmp[e]
            nbr[pos[i]] = j
            pos[i] += 1
    return nbr


@njit(cache=True, parallel=True)
def fluid_ends(start, nbr, n_fluid):
    """End of each fluid particle's fluid entries, (n_fluid,) int64, in a list whose fluid particles
    are numbered 0 … n_fluid − 1 before the wall ones: slices are sorted ascending, so fluid particle
    i's fluid neighbours are ``nbr[start[i]:end[i]]`` and its few wall ones ``nbr[end[i]:start[i+1]]``
    (found by a short backward scan). Built with the list; the pair loops run over the two parts
    separately (docs/model.md D17)."""
    end = np.empty(n_fluid, np.int64)
    for i in prange(n_fluid):
        e = start[i + 1]
        while e > start[i] and nbr[np.uint64(e - 1)] >= n_fluid:
            e -= 1
        end[i] = e
    return end


# A list as the pair kernels take it (a numba named tuple): the CSR (start, nbr), where each fluid
# particle's fluid entries end (:func:`fluid_ends`), and the per-entry kernel factor F_ij and
# q_ij = r_ij/h that the continuity pass stores for the force pass.
NeighbourList = namedtuple("NeighbourList", "start nbr fend fpair qpair")


def neighbour_list(start, nbr, n_fluid):
    """The :class:`NeighbourList` of a CSR list with fluid particles 0 … n_fluid − 1 first."""
    return NeighbourList(start, nbr, fluid_ends(start, nbr, n_fluid), np.zeros(nbr.shape[0]), np.zeros(nbr.shape[0]))


@njit(cache=True)
def _exclusive_sum(cnt):
    """``start[0] = 0``, ``start[i+1] = start[i] + cnt[i]``."""
    n = cnt.shape[0]
    start = np.empty(n + 1, np.int64)
    start[0] = 0
    for i in range(n):
        start[i + 1] = start[i] + cnt[i]
    return start


@njit(cache=True, parallel=True)
def max_displacement_sq(x, x_ref):
    """Largest squared displacement ``max_i |x_i - x_ref_i|**2`` (0.0 if N=0).

    Rebuild a list built with a skin when ``2*sqrt(result) > skin``.
    """
    n = x.shape[0]
    m = 0.0
    for i in prange(n):
        dx = x[i, 0] - x_ref[i, 0]
        dy = x[i, 1] - x_ref[i, 1]
        dz = x[i, 2] - x_ref[i, 2]
        m = max(m, dx * dx + dy * dy + dz * dz)
    return m


# --------------------------------------------------------------------------
# Python wrappers
# --------------------------------------------------------------------------
def _check_cutoff(value, name):
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return v


def _check_inputs(x, is_wall, cutoff_ff, cutoff_fw):
    cff = _check_cutoff(cutoff_ff, "cutoff_ff")
    cfw = _check_cutoff(cutoff_fw, "cutoff_fw")
    x = np.ascontiguousarray(x, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"x must have shape (N, 3), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("x contains non-finite positions")
    w = np.ascontiguousarray(is_wall)
    if w.shape != (x.shape[0],):
        raise ValueError(f"is_wall must have shape ({x.shape[0]},), got {w.shape}")
    if w.size and (np.any(w < 0) or np.any(w > 1)):
        raise ValueError("is_wall must contain only 0 (fluid) or 1 (wall)")
    return x, w.astype(np.uint8, copy=False), cff, cfw


def _grid(x, cut):
    """Bounding-box origin, cell side and grid dimensions (capped)."""
    n = x.shape[0]
    lo, hi = _bounding_box(x)
    ext = hi - lo
    if not np.all(np.isfinite(ext)):
        raise ValueError("x: coordinate spread overflows float64")
    cap = min(MAX_CELLS, max(MIN_CELL_CAP, CELLS_PER_PARTICLE * n))
    h = cut / SUB
    while True:
        dims = [int(min(e / h, 4.0 * MAX_CELLS)) + 1 for e in ext]
        if dims[0] * dims[1] * dims[2] <= cap:
            break
        h *= 1.25
    return lo, h, dims


def build_neighbour_list(x, is_wall, cutoff_ff, cutoff_fw, cutoff_ww=0.0):
    """Symmetric CSR neighbour list of fluid/wall particles.

    Parameters: ``x (N,3)`` positions, ``is_wall (N,)`` 0/1 flags, positive
    cutoffs for fluid-fluid and fluid-wall pairs, and a non-negative one for
    wall-wall pairs (0: none).
    Returns ``(start (N+1,) int64, nbr (start[N],) int32, n_cells)``; slices
    are sorted ascending.  Raises ValueError for non-finite positions, bad
    shapes or non-positive cutoffs.
    """
    x, w, cff, cfw = _check_inputs(x, is_wall, cutoff_ff, cutoff_fw)
    cww = float(cutoff_ww)
    if not (math.isfinite(cww) and cww >= 0.0):
        raise ValueError(f"cutoff_ww must be a finite number >= 0, got {cutoff_ww!r}")
    n = x.shape[0]
    if n == 0:
        return np.zeros(1, np.int64), np.zeros(0, np.int32), 0
    lo, h, (nx, ny, nz) = _grid(x, max(cff, cfw, cww))
    inv_h = 1.0 / h
    # Stencil radii (cell units) of a fluid and of a wall particle.
    rc_f = max(cff, cfw) * inv_h * (1.0 + _REL_MARGIN) + _ABS_MARGIN
    rc_w = max(cfw, cww) * inv_h * (1.0 + _REL_MARGIN) + _ABS_MARGIN
    cell_start, order, xs, ws = _cell_sort(x, w, lo, inv_h, nx, ny, nz)
    args = (xs, ws, cell_start, order, lo, inv_h, nx, ny, nz,
            cff * cff, cfw * cfw, cww * cww if cww > 0.0 else -1.0, rc_f, rc_w)
    cap_start = _exclusive_sum(_candidate_pass(*args))
    tmp, cnt = _fill_pass(*args, cap_start)
    start = _exclusive_sum(cnt)
    nbr = _transpose(tmp, cap_start, start)
    return start, nbr, nx * ny * nz


def neighbour_stats(start, is_wall):
    """``(mean_fluid, max_fluid, mean_wall, max_wall)`` neighbour counts per
    fluid / wall particle (0.0 and 0 for a kind with no particle)."""
    cnt = np.diff(np.asarray(start, dtype=np.int64))
    wall = np.asarray(is_wall) != 0
    out = []
    for sel in (~wall, wall):
        c = cnt[sel]
        out += [float(c.mean()), int(c.max())] if c.size else [0.0, 0]
    return tuple(out)


def pairs_from_csr(start, nbr):
    """Directed (i, j) pairs of a CSR list as a lexicographically sorted (M,2)
    int64 array (slices sorted ascending, as produced by the builder)."""
    start = np.asarray(start, dtype=np.int64)
    i = np.repeat(np.arange(start.size - 1, dtype=np.int64), np.diff(start))
    return np.stack([i, np.asarray(nbr, dtype=np.int64)], axis=1)


def brute_force_pairs(x, is_wall, cutoff_ff, cutoff_fw, cutoff_ww=0.0):
    """O(N^2) numpy reference: sorted (M,2) int64 array of all directed
    neighbour pairs (i, j), i != j (both (i, j) and (j, i) appear)."""
    x = np.asarray(x, dtype=np.float64).reshape(-1, 3)
    w = np.asarray(is_wall) != 0
    cff, cfw = float(cutoff_ff), float(cutoff_fw)
    dx = x[:, None, 0] - x[None, :, 0]
    dy = x[:, None, 1] - x[None, :, 1]
    dz = x[:, None, 2] - x[None, :, 2]
    d2 = dx * dx + dy * dy + dz * dz
    n_wall = w[:, None].astype(np.int8) + w[None, :].astype(np.int8)
    cww = float(cutoff_ww)
    c2 = np.where(n_wall == 0, cff * cff, np.where(n_wall == 1, cfw * cfw, cww * cww))
    ok = (d2 < c2) & ((n_wall < 2) | (cww > 0.0))
    np.fill_diagonal(ok, False)
    i, j = np.nonzero(ok)
    return np.stack([i, j], axis=1).astype(np.int64)
