"""Point-in-closed-mesh tests (numba): generalized winding number + safe-ball culling.

All kernels take ``vertices (V,3) float64`` and ``triangles (F,3) int64`` of a
closed, outward-oriented triangle mesh.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

__all__ = [
    "winding_number",
    "points_inside_mesh",
    "point_triangle_distance",
    "safe_radius",
    "surface_offsets",
    "outside_indices",
    "count_outside",
]

_INV_2PI = 1.0 / (2.0 * np.pi)


@njit(cache=True, fastmath=False)
def _winding_work(px, py, pz, vertices, triangles, rel):
    """Winding number of (px,py,pz); ``rel`` (V,4) is scratch space."""
    nv = vertices.shape[0]
    for i in range(nv):
        x = vertices[i, 0] - px
        y = vertices[i, 1] - py
        z = vertices[i, 2] - pz
        rel[i, 0] = x
        rel[i, 1] = y
        rel[i, 2] = z
        rel[i, 3] = np.sqrt(x * x + y * y + z * z)
    total = 0.0
    for f in range(triangles.shape[0]):
        ia = triangles[f, 0]
        ib = triangles[f, 1]
        ic = triangles[f, 2]
        ax, ay, az, la = rel[ia, 0], rel[ia, 1], rel[ia, 2], rel[ia, 3]
        bx, by, bz, lb = rel[ib, 0], rel[ib, 1], rel[ib, 2], rel[ib, 3]
        cx, cy, cz, lc = rel[ic, 0], rel[ic, 1], rel[ic, 2], rel[ic, 3]
        # Van Oosterom-Strackee: tan(Omega/2) = a.(b x c) / den
        num = ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx)
        den = (
            la * lb * lc
            + (ax * bx + ay * by + az * bz) * lc
            + (bx * cx + by * cy + bz * cz) * la
            + (cx * ax + cy * ay + cz * az) * lb
        )
        total += np.arctan2(num, den)
    return total * _INV_2PI  # sum(2 atan2) / (4 pi)


@njit(cache=True)
def winding_number(point, vertices, triangles):
    """Generalized winding number of one point (1 inside, 0 outside a closed mesh)."""
    rel = np.empty((vertices.shape[0], 4))
    return _winding_work(point[0], point[1], point[2], vertices, triangles, rel)


_CHUNK = 64  # points per work item; one scratch buffer per item


@njit(parallel=True, cache=True)
def points_inside_mesh(points, vertices, triangles):
    """Inside flags (|winding number| > 0.5) for points (N,3)."""
    n = points.shape[0]
    out = np.zeros(n, dtype=np.bool_)
    nv = vertices.shape[0]
    for ch in prange((n + _CHUNK - 1) // _CHUNK):
        rel = np.empty((nv, 4))
        for i in range(ch * _CHUNK, min(n, (ch + 1) * _CHUNK)):
            w = _winding_work(points[i, 0], points[i, 1], points[i, 2], vertices, triangles, rel)
            out[i] = abs(w) > 0.5
    return out


@njit(cache=True, inline="always")
def _pt_tri_offset(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """p minus its closest point on triangle abc (Ericson, Real-Time Collision Detection)."""
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:  # vertex a
        return apx, apy, apz
    bpx, bpy, bpz = px - bx, py - by, pz - bz
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:  # vertex b
        return bpx, bpy, bpz
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:  # edge ab
        t = d1 / (d1 - d3)
        qx, qy, qz = apx - t * abx, apy - t * aby, apz - t * abz
        return qx, qy, qz
    cpx, cpy, cpz = px - cx, py - cy, pz - cz
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:  # vertex c
        return cpx, cpy, cpz
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:  # edge ac
        t = d2 / (d2 - d6)
        qx, qy, qz = apx - t * acx, apy - t * acy, apz - t * acz
        return qx, qy, qz
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:  # edge bc
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        qx = bpx - t * (cx - bx)
        qy = bpy - t * (cy - by)
        qz = bpz - t * (cz - bz)
        return qx, qy, qz
    inv = 1.0 / (va + vb + vc)  # interior
    v = vb * inv
    w = vc * inv
    qx = apx - abx * v - acx * w
    qy = apy - aby * v - acy * w
    qz = apz - abz * v - acz * w
    return qx, qy, qz


@njit(cache=True)
def _pt_tri_dist2(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Squared exact distance from p to triangle abc."""
    qx, qy, qz = _pt_tri_offset(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz)
    return qx * qx + qy * qy + qz * qz


@njit(cache=True)
def point_triangle_distance(p, a, b, c):
    """Exact Euclidean distance from point p to triangle abc."""
    return np.sqrt(
        _pt_tri_dist2(p[0], p[1], p[2], a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2])
    )


@njit(cache=True)
def safe_radius(vertices, triangles, centroid):
    """Distance from ``centroid`` to the surface if it is inside the mesh, else -1."""
    if abs(winding_number(centroid, vertices, triangles)) <= 0.5:
        return -1.0
    px, py, pz = centroid[0], centroid[1], centroid[2]
    best = np.inf
    for f in range(triangles.shape[0]):
        a = triangles[f, 0]
        b = triangles[f, 1]
        c = triangles[f, 2]
        d2 = _pt_tri_dist2(
            px, py, pz,
            vertices[a, 0], vertices[a, 1], vertices[a, 2],
            vertices[b, 0], vertices[b, 1], vertices[b, 2],
            vertices[c, 0], vertices[c, 1], vertices[c, 2],
        )
        if d2 < best:
            best = d2
    return np.sqrt(best)


@njit(parallel=True, cache=True)
def surface_offsets(points, vertices, triangles):
    """Each point (N,3) minus its closest point on the mesh (N,3), by brute force over the triangles
    (layouts and measurements only); its length is the point's distance to the surface."""
    n = points.shape[0]
    out = np.empty((n, 3))
    for i in prange(n):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        best = np.inf
        for f in range(triangles.shape[0]):
            a = triangles[f, 0]
            b = triangles[f, 1]
            c = triangles[f, 2]
            qx, qy, qz = _pt_tri_offset(
                px, py, pz,
                vertices[a, 0], vertices[a, 1], vertices[a, 2],
                vertices[b, 0], vertices[b, 1], vertices[b, 2],
                vertices[c, 0], vertices[c, 1], vertices[c, 2],
            )
            d2 = qx * qx + qy * qy + qz * qz
            if d2 < best:
                best = d2
                out[i, 0], out[i, 1], out[i, 2] = qx, qy, qz
    return out


@njit(parallel=True, cache=True)
def _outside_flags(points, vertices, triangles, centroid):
    n = points.shape[0]
    nv = vertices.shape[0]
    flags = np.zeros(n, dtype=np.bool_)
    r_safe = safe_radius(vertices, triangles, centroid)
    r2 = r_safe * r_safe if r_safe > 0.0 else -1.0
    lo = np.empty(3)
    hi = np.empty(3)
    for k in range(3):
        lo[k] = vertices[:, k].min()
        hi[k] = vertices[:, k].max()
    cx, cy, cz = centroid[0], centroid[1], centroid[2]
    r_out2 = 0.0  # the closed mesh lies inside the ball of its farthest vertex
    for k in range(nv):
        dx, dy, dz = vertices[k, 0] - cx, vertices[k, 1] - cy, vertices[k, 2] - cz
        r_out2 = max(r_out2, dx * dx + dy * dy + dz * dz)
    for ch in prange((n + _CHUNK - 1) // _CHUNK):
        rel = np.empty((0, 4))
        for i in range(ch * _CHUNK, min(n, (ch + 1) * _CHUNK)):
            x, y, z = points[i, 0], points[i, 1], points[i, 2]
            dx, dy, dz = x - cx, y - cy, z - cz
            d2 = dx * dx + dy * dy + dz * dz
            if d2 < r2:
                continue  # inside the empty ball around an interior centroid
            if (d2 > r_out2 or x < lo[0] or x > hi[0] or y < lo[1] or y > hi[1]
                    or z < lo[2] or z > hi[2]):
                flags[i] = True  # outside the bounding ball / box of a closed mesh
                continue
            if rel.shape[0] != nv:
                rel = np.empty((nv, 4))
            w = _winding_work(x, y, z, vertices, triangles, rel)
            flags[i] = abs(w) <= 0.5
    return flags


@njit(cache=True)
def outside_indices(points, vertices, triangles, centroid):
    """Indices (int64) of points outside the closed mesh.

    Points closer to ``centroid`` than ``r_safe`` (its exact distance to the
    surface, used only if the centroid is inside) are inside without a test;
    points outside the bounding box or beyond the farthest vertex from
    ``centroid`` are outside; the rest get the winding-number test.
    """
    flags = _outside_flags(points, vertices, triangles, centroid)
    return np.nonzero(flags)[0].astype(np.int64)


@njit(cache=True)
def count_outside(points, vertices, triangles, centroid):
    """Number of points outside the closed mesh (same logic as outside_indices)."""
    flags = _outside_flags(points, vertices, triangles, centroid)
    return int(flags.sum())
