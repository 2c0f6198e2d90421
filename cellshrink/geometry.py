"""Geometry for the cell model: wall mesh, bond data and the fluid lattice.

Pure numpy, no I/O.  The wall is an icosphere on the unit sphere (scaled by
the caller); bonds are the mesh edges.  The fluid fills a ball with points on
concentric spherical shells.
"""

from __future__ import annotations

import functools
import math
import numbers

import numpy as np

__all__ = [
    "icosphere",
    "mesh_edges",
    "triangle_areas",
    "bond_rest_areas",
    "bond_incidence",
    "fluid_shell_lattice",
    "spatial_order",
    "icosphere_bond_length_stats",
]

MAX_SUBDIVISIONS = 7
_GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))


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
# Fluid lattice
# --------------------------------------------------------------------------
def _check_positive(name: str, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite positive number, got {value!r}") from None
    if not math.isfinite(x) or x <= 0.0:
        raise ValueError(f"{name} must be a finite positive number, got {value!r}")
    return x


def _fibonacci_sphere(n: int) -> np.ndarray:
    """n points spread evenly on the unit sphere (golden-angle spiral)."""
    i = np.arange(n, dtype=np.float64)
    z = 1.0 - (2.0 * i + 1.0) / n
    rho = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    phi = i * _GOLDEN_ANGLE
    return np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=1)


def _relax_sphere(p: np.ndarray, iters: int = 200) -> np.ndarray:
    """Spread a few points on the unit sphere by deterministic 1/r^2 repulsion."""
    n = p.shape[0]
    if n < 2:
        return p
    p = p.copy()
    step = 0.1 / math.sqrt(n)
    for _ in range(iters):
        d = p[:, None, :] - p[None, :, :]
        r2 = np.einsum("ijk,ijk->ij", d, d)
        np.fill_diagonal(r2, np.inf)
        force = (d / r2[..., None] ** 1.5).sum(axis=1)
        force -= np.einsum("ij,ij->i", force, p)[:, None] * p  # tangential part
        fmax = np.linalg.norm(force, axis=1).max()
        if fmax == 0.0:
            break
        p += step * force / fmax
        p /= np.linalg.norm(p, axis=1, keepdims=True)
    return p


def _sphere_points(n: int) -> np.ndarray:
    """n well-spread unit vectors: spiral, relaxed when n is small."""
    if n == 1:
        return np.array([[0.0, 0.0, 1.0]])
    p = _fibonacci_sphere(n)
    if n <= 64:  # the spiral is poor for few points
        p = _relax_sphere(p)
    return p


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    """Uniformly random rotation matrix (from a random unit quaternion)."""
    q = rng.standard_normal(4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def fluid_shell_lattice(outer_radius: float, spacing: float, seed: int = 0) -> np.ndarray:
    """Fluid particle positions on concentric shells filling a ball (N,3).

    Shell k sits at r_k = outer_radius - k*spacing and represents the band
    [r_k - spacing/2, r_k + spacing/2]; it gets round(band volume / spacing**3)
    points.  Shells are added while r_k >= spacing, so the core ball left
    inside the innermost band has radius r_core in [spacing/2, 3*spacing/2).
    Core handling: with n_c = round(4/3*pi*r_core**3 / spacing**3) points,
    n_c <= 1 puts one point at the origin; otherwise one point goes at the
    origin and n_c - 1 on a sphere of radius r_core - spacing/2 (i.e. one more
    shell with its inner band replaced by the central point) when that radius
    is >= 0.8*spacing, else all n_c on a sphere of radius
    max(r_core/2, 0.45*spacing).  Points on each shell follow a golden-angle
    spiral (repulsion-relaxed for <= 64 points) rotated by a random rotation
    from ``np.random.default_rng(seed)``.  The total N*spacing**3 matches the
    ball volume 4/3*pi*(outer_radius + spacing/2)**3.
    """
    R = _check_positive("outer_radius", outer_radius)
    d = _check_positive("spacing", spacing)
    if d > R:
        raise ValueError(f"spacing ({spacing!r}) must not exceed outer_radius ({outer_radius!r})")
    rng = np.random.default_rng(seed)
    d3 = d**3
    chunks: list[np.ndarray] = []

    def shell(radius: float, count: int) -> None:
        if count <= 0:
            return
        u = _sphere_points(count) @ _random_rotation(rng).T
        chunks.append(radius * u)

    k = 0
    r = R
    while r >= d * (1.0 - 1e-12):
        vol = 4.0 * math.pi / 3.0 * ((r + 0.5 * d) ** 3 - (r - 0.5 * d) ** 3)
        shell(r, int(round(vol / d3)))
        k += 1
        r = R - k * d
    r_last = R - (k - 1) * d
    r_core = max(r_last - 0.5 * d, 0.0)
    n_core = int(round(4.0 * math.pi / 3.0 * r_core**3 / d3))
    if n_core <= 1:
        chunks.append(np.zeros((1, 3)))
    else:
        rho_shell = r_core - 0.5 * d
        if rho_shell >= 0.8 * d:
            chunks.append(np.zeros((1, 3)))
            shell(rho_shell, n_core - 1)
        else:
            shell(max(0.5 * r_core, 0.45 * d), n_core)
    return np.ascontiguousarray(np.concatenate(chunks, axis=0), dtype=np.float64)


# --------------------------------------------------------------------------
# Spatial ordering
# --------------------------------------------------------------------------
def _spread_bits(x: np.ndarray) -> np.ndarray:
    """Insert two zero bits between each of the low 21 bits of x (uint64)."""
    x = x.astype(np.uint64) & np.uint64(0x1FFFFF)
    x = (x | (x << np.uint64(32))) & np.uint64(0x1F00000000FFFF)
    x = (x | (x << np.uint64(16))) & np.uint64(0x1F0000FF0000FF)
    x = (x | (x << np.uint64(8))) & np.uint64(0x100F00F00F00F00F)
    x = (x | (x << np.uint64(4))) & np.uint64(0x10C30C30C30C30C3)
    x = (x | (x << np.uint64(2))) & np.uint64(0x1249249249249249)
    return x


def spatial_order(points: np.ndarray, cell_size: float) -> np.ndarray:
    """Permutation (N,) int64 ordering points along a Morton curve of cubic cells.

    Cells of side ``cell_size`` are counted from the points' bounding-box
    minimum; the sort is stable, so points in the same cell keep input order.
    """
    h = _check_positive("cell_size", cell_size)
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError("points must have shape (N, 3)")
    if p.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    if not np.all(np.isfinite(p)):
        raise ValueError("points must be finite")
    cell = np.floor((p - p.min(axis=0)) / h)
    if cell.max() >= 2**21:
        raise ValueError("cell_size too small: more than 2**21 cells per axis")
    c = cell.astype(np.uint64)
    code = (
        _spread_bits(c[:, 0])
        | (_spread_bits(c[:, 1]) << np.uint64(1))
        | (_spread_bits(c[:, 2]) << np.uint64(2))
    )
    return np.argsort(code, kind="stable").astype(np.int64)
