"""The wall mesh: icosphere, bonds (mesh edges), rest areas, bond incidence, bending hinges.

Pure numpy, no I/O.  The wall is an icosphere on the unit sphere (scaled by
the caller); bonds are the mesh edges; hinges are the interior edges with
their two triangles (for physics.bending).
"""

from __future__ import annotations

import functools
import math
import numbers

import numpy as np

from .lattice import spatial_order

__all__ = [
    "icosphere",
    "icosahedron_face_centre",
    "bump_factors",
    "renumber_vertices",
    "icosphere_along_curve",
    "mesh_edges",
    "triangle_areas",
    "bond_rest_areas",
    "bond_incidence",
    "icosphere_bond_length_stats",
    "mesh_hinges",
    "hinge_incidence",
]

MAX_SUBDIVISIONS = 7


# --------------------------------------------------------------------------
# Icosphere
# --------------------------------------------------------------------------
def _icosahedron() -> tuple[np.ndarray, np.ndarray]:
    """Regular icosahedron on the unit sphere, faces oriented outward."""
    t = (1.0 + math.sqrt(5.0)) / 2.0
    v = np.array(
        [
            [-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0],
            [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
            [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1],
        ],
        dtype=np.float64,
    )
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    f = np.array(
        [
            [0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
            [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
            [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
            [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1],
        ],
        dtype=np.int64,
    )
    # Enforce outward orientation regardless of the table above.
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    flip = np.einsum("ij,ij->i", np.cross(b - a, c - a), a + b + c) < 0
    f[flip] = f[flip][:, [0, 2, 1]]
    return v, f


def _check_subdivisions(subdivisions) -> int:
    if (
        isinstance(subdivisions, bool)
        or not isinstance(subdivisions, numbers.Integral)
        or not 0 <= int(subdivisions) <= MAX_SUBDIVISIONS
    ):
        raise ValueError(
            f"subdivisions must be an int in 0..{MAX_SUBDIVISIONS}, got {subdivisions!r}"
        )
    return int(subdivisions)


def icosphere(subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    """Subdivided icosahedron on the unit sphere.

    Each level splits every triangle into four via (shared) edge midpoints,
    which are projected onto the sphere.  Returns ``(vertices (V,3) float64,
    triangles (F,3) int64)`` with V = 10*4**n + 2, F = 20*4**n and outward
    normals ``(b-a) x (c-a)``.
    """
    n = _check_subdivisions(subdivisions)
    v, f = _icosahedron()
    for _ in range(n):
        nv = v.shape[0]
        # The three edges of each face: (a,b), (b,c), (c,a).
        e = np.stack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]], axis=1)  # (F,3,2)
        lo = e.min(axis=2)
        hi = e.max(axis=2)
        keys = (lo * nv + hi).ravel()
        ukeys, inv = np.unique(keys, return_inverse=True)
        mid_idx = (nv + inv.reshape(-1, 3)).astype(np.int64)  # ab, bc, ca
        ui, uj = ukeys // nv, ukeys % nv
        mids = v[ui] + v[uj]
        mids /= np.linalg.norm(mids, axis=1, keepdims=True)
        v = np.concatenate([v, mids], axis=0)
        a, b, c = f[:, 0], f[:, 1], f[:, 2]
        ab, bc, ca = mid_idx[:, 0], mid_idx[:, 1], mid_idx[:, 2]
        f = np.concatenate(
            [
                np.stack([a, ab, ca], axis=1),
                np.stack([b, bc, ab], axis=1),
                np.stack([c, ca, bc], axis=1),
                np.stack([ab, bc, ca], axis=1),
            ],
            axis=0,
        )
    v = v / np.linalg.norm(v, axis=1, keepdims=True)
    return np.ascontiguousarray(v, dtype=np.float64), np.ascontiguousarray(f, dtype=np.int64)


def icosahedron_face_centre(face: int = 0) -> np.ndarray:
    """Unit direction through the centre of one face of the icosphere's icosahedron: the point of
    the icosphere farthest from its twelve five-fold vertices (37.4° from each of the nearest three)."""
    v, f = _icosahedron()
    c = v[f[face]].sum(axis=0)
    return c / np.linalg.norm(c)


def bump_factors(unit, axis, depth: float, width: float) -> np.ndarray:
    """Radial factors 1 − depth·exp(−(θ/width)²) of the unit-sphere points ``unit`` (V,3), θ their
    angle from the unit vector ``axis`` (radians; ``width`` too): a smooth inward bump of relative
    ``depth`` (a dimple-shaped imperfection, docs/model.md §12)."""
    u = np.asarray(unit, dtype=np.float64)
    a = np.asarray(axis, dtype=np.float64)
    theta = np.arccos(np.clip(u @ (a / np.linalg.norm(a)), -1.0, 1.0))
    return 1.0 - depth * np.exp(-((theta / width) ** 2))


def renumber_vertices(vertices, triangles, order) -> tuple[np.ndarray, np.ndarray]:
    """The same mesh with vertex ``order[k]`` as vertex k: ``(vertices[order] (V,3),
    triangles (F,3) in the new numbers)``, triangle rows and their orientation unchanged.
    ``order`` must be a permutation of range(V)."""
    v = np.asarray(vertices, dtype=np.float64)
    t = _as_triangles(triangles)
    o = np.asarray(order, dtype=np.int64)
    if o.shape != (v.shape[0],) or not np.array_equal(np.sort(o), np.arange(v.shape[0])):
        raise ValueError("order must be a permutation of the vertex indices")
    new_of_old = np.empty_like(o)
    new_of_old[o] = np.arange(o.size, dtype=np.int64)
    return np.ascontiguousarray(v[o]), np.ascontiguousarray(new_of_old[t])


# Morton cell of the wall numbering, in units of the unit sphere's diameter: finer than the bond of the
# finest wall, and a power of two, so that the curve's halves and quarters split at the sphere's planes
# of symmetry (docs/model.md D16)
CURVE_CELL = 1.0 / 1024.0


def icosphere_along_curve(subdivisions: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`icosphere` with its vertices numbered along a Morton curve (docs/model.md D16), and the
    icosphere's own number of each vertex: ``(vertices (V,3), triangles (F,3), icosphere_index (V,))``.
    A contiguous range of the numbering is a compact patch of the sphere."""
    unit, tris = icosphere(subdivisions)
    # the cell a hair above 2/1024, so that the points at +1 still fall in the 1024th cell
    order = spatial_order(unit, 2.0 * CURVE_CELL * (1.0 + 1e-9))
    unit, tris = renumber_vertices(unit, tris, order)
    return unit, tris, order


# --------------------------------------------------------------------------
# Mesh / bond data
# --------------------------------------------------------------------------
def _as_triangles(triangles) -> np.ndarray:
    t = np.asarray(triangles)
    if t.ndim != 2 or t.shape[1] != 3 or not np.issubdtype(t.dtype, np.integer):
        raise ValueError("triangles must be an integer array of shape (F, 3)")
    return t.astype(np.int64, copy=False)


def _as_edges(edges) -> np.ndarray:
    e = np.asarray(edges)
    if e.ndim != 2 or e.shape[1] != 2 or not np.issubdtype(e.dtype, np.integer):
        raise ValueError("edges must be an integer array of shape (E, 2)")
    return e.astype(np.int64, copy=False)


def mesh_edges(triangles) -> np.ndarray:
    """Unique undirected edges (E,2) int64, rows with i<j, sorted lexicographically."""
    t = _as_triangles(triangles)
    e = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]], axis=0)
    e = np.sort(e, axis=1)
    return np.unique(e, axis=0).astype(np.int64, copy=False).reshape(-1, 2)


def triangle_areas(vertices, triangles) -> np.ndarray:
    """Area of each triangle, (F,)."""
    v = np.asarray(vertices, dtype=np.float64)
    t = _as_triangles(triangles)
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def _edge_index(edges: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """Index into ``edges`` of each undirected vertex pair in ``pairs`` (M,2)."""
    lo = np.minimum(pairs[:, 0], pairs[:, 1])
    hi = np.maximum(pairs[:, 0], pairs[:, 1])
    base = int(max(edges.max(initial=-1), pairs.max(initial=-1))) + 1
    ekeys = edges.min(axis=1) * base + edges.max(axis=1)
    order = np.argsort(ekeys, kind="stable")
    sk = ekeys[order]
    q = lo * base + hi
    pos = np.searchsorted(sk, q)
    pos_c = np.minimum(pos, max(sk.size - 1, 0))
    if sk.size == 0 or np.any(sk[pos_c] != q):
        raise ValueError("edges do not contain every edge of triangles")
    return order[pos_c]


def bond_rest_areas(vertices, triangles, edges) -> np.ndarray:
    """Rest area per bond: one third of each adjacent triangle's area, summed (E,)."""
    t = _as_triangles(triangles)
    e = _as_edges(edges)
    area = triangle_areas(vertices, t)
    pairs = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]], axis=0)
    idx = _edge_index(e, pairs)
    w = np.tile(area / 3.0, 3)
    return np.bincount(idx, weights=w, minlength=e.shape[0]).astype(np.float64)


def bond_incidence(n_vertices: int, edges) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CSR of bonds per vertex.

    Returns ``start (V+1,)``, ``bond (2E,)`` (bond indices of vertex v in
    ``bond[start[v]:start[v+1]]``, ascending) and ``other (2E,)`` (the other
    endpoint of that bond).  All int64.
    """
    e = _as_edges(edges)
    n = int(n_vertices)
    if n < 0 or (e.size and (e.min() < 0 or e.max() >= n)):
        raise ValueError("n_vertices must be >= 0 and exceed every edge index")
    ne = e.shape[0]
    ids = np.arange(ne, dtype=np.int64)
    vert = np.concatenate([e[:, 0], e[:, 1]])
    bond = np.concatenate([ids, ids])
    other = np.concatenate([e[:, 1], e[:, 0]])
    order = np.lexsort((bond, vert))
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(vert, minlength=n), out=start[1:])
    return start, bond[order].astype(np.int64), other[order].astype(np.int64)


@functools.lru_cache(maxsize=None)
def icosphere_bond_length_stats(subdivisions: int) -> tuple[float, float, float]:
    """(min, max, mean) bond (edge) length of the unit icosphere."""
    v, f = icosphere(subdivisions)
    e = mesh_edges(f)
    length = np.linalg.norm(v[e[:, 1]] - v[e[:, 0]], axis=1)
    return float(length.min()), float(length.max()), float(length.mean())


# --------------------------------------------------------------------------
# Bending hinges
# --------------------------------------------------------------------------
def mesh_hinges(triangles) -> np.ndarray:
    """Bending hinges (H,4) int64: one row ``[e0, e1, a, b]`` per interior edge.

    The edge (e0, e1) has e0 < e1 and is shared by exactly two triangles; ``a`` is the third vertex
    of the triangle that runs e0 → e1 in its cyclic order, i.e. the triangle (e0, e1, a), and ``b``
    the third vertex of the triangle (e1, e0, b). For a consistently oriented mesh these are the
    mesh's own two triangles with their own orientation, so their normals
    N1 = (x_e1 − x_e0) × (x_a − x_e0) and N2 = (x_b − x_e0) × (x_e1 − x_e0) both point to the same
    side (outward for the outward-oriented wall), and the signed dihedral angle of
    physics.bending (eq. B1) is positive where the surface is convex (a sphere) and negative where
    it folds inward. Rows are sorted by (e0, e1), so for a closed mesh hinge h is edge h of
    ``mesh_edges(triangles)``. Edges with one triangle (a sheet's boundary) give no hinge.

    Raises ValueError for a degenerate triangle, an edge in more than two triangles, or two
    triangles that run a shared edge in the same direction (inconsistent orientation).
    """
    t = _as_triangles(triangles)
    if t.shape[0] == 0:
        return np.zeros((0, 4), dtype=np.int64)
    if np.any(t[:, 0] == t[:, 1]) or np.any(t[:, 1] == t[:, 2]) or np.any(t[:, 2] == t[:, 0]):
        raise ValueError("triangles must have three distinct vertices")
    # Directed half-edges p -> q of each triangle (a, b, c): a->b, b->c, c->a; r is the third vertex.
    p = t.ravel()
    q = t[:, [1, 2, 0]].ravel()
    r = t[:, [2, 0, 1]].ravel()
    lo = np.minimum(p, q)
    hi = np.maximum(p, q)
    forward = p < q
    order = np.lexsort((~forward, hi, lo))  # by edge, the forward half-edge first
    lo, hi, r, forward = lo[order], hi[order], r[order], forward[order]
    new = np.ones(lo.size, dtype=bool)
    new[1:] = (lo[1:] != lo[:-1]) | (hi[1:] != hi[:-1])
    first = np.flatnonzero(new)
    count = np.diff(np.append(first, lo.size))
    if np.any(count > 2):
        raise ValueError("an edge is shared by more than two triangles (non-manifold mesh)")
    pair = first[count == 2]
    if np.any(~forward[pair] | forward[pair + 1]):
        raise ValueError("triangles are not consistently oriented (a shared edge runs the same way twice)")
    hinges = np.stack([lo[pair], hi[pair], r[pair], r[pair + 1]], axis=1).astype(np.int64)
    if np.any(hinges[:, 2] == hinges[:, 3]):
        raise ValueError("two triangles share all three vertices")
    return np.ascontiguousarray(hinges)


def hinge_incidence(n_vertices: int, hinges) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CSR of (hinge, slot) pairs per vertex, for the gather pass of physics.bending.

    Returns ``start (V+1,)``, ``hinge (4H,)`` and ``slot (4H,)``, all int64: vertex v is slot
    ``slot[k]`` (0..3 in the row ``[e0, e1, a, b]``) of hinge ``hinge[k]`` for k in
    ``start[v]:start[v+1]``, ordered by ascending hinge (a vertex occurs at most once per hinge).
    """
    h = np.asarray(hinges)
    if h.ndim != 2 or h.shape[1] != 4 or not np.issubdtype(h.dtype, np.integer):
        raise ValueError("hinges must be an integer array of shape (H, 4)")
    h = h.astype(np.int64, copy=False)
    n = int(n_vertices)
    if n < 0 or (h.size and (h.min() < 0 or h.max() >= n)):
        raise ValueError("n_vertices must be >= 0 and exceed every hinge vertex index")
    nh = h.shape[0]
    vert = h.ravel()
    hinge = np.repeat(np.arange(nh, dtype=np.int64), 4)
    slot = np.tile(np.arange(4, dtype=np.int64), nh)
    order = np.lexsort((slot, hinge, vert))
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(vert, minlength=n), out=start[1:])
    return start, hinge[order], slot[order]
