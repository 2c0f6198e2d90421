"""Triangle–triangle intersection predicate for the wall self-intersection check
(docs/verification.md, check 11.5; the mesh search is in physics/intersection.py).

Predicate (non-degenerate case), for triangles P, Q with signed volumes
[a, b, c, d] = ((b − a) × (c − a))·(d − a):

1. plane rejection (Möller 1997): if the three vertices of Q lie strictly on one side of P's
   plane, or those of P on one side of Q's, there is no intersection;
2. otherwise, for non-coplanar triangles, T_P ∩ T_Q is a segment whose end points lie on the
   boundary of P or of Q, so the triangles intersect iff an edge of one meets the other. Edge
   [a, b] meets triangle uvw iff a, b are not strictly on one side of uvw's plane and the
   line ab passes through uvw: [a, b, u, v], [a, b, v, w], [a, b, w, u] of one sign;
3. coplanar triangles (all three vertices of Q within the tolerance of P's plane): 2-D test in
   the projection that drops the dominant normal axis (any two edges cross, or a vertex of one
   lies in the other).

Signs are taken with a tolerance of ``EPS``·L³ (L the larger bounding-box extent of the two
triangles; EPS·L² in 2-D), counting touching as intersecting: a contact to rounding is a
failure, never a silent pass.
"""

from __future__ import annotations

from numba import njit

from .vec3 import cross, dot, sub

__all__ = ["triangles_intersect"]

EPS = 1e-12  # relative sign tolerance (volumes / L³, areas / L²)


# --------------------------------------------------------------------------
# Predicate
# --------------------------------------------------------------------------
@njit(cache=True, inline="always")
def _orient(a, b, c, d):
    """Signed volume ((b − a) × (c − a))·(d − a) of points given as 3-tuples."""
    return dot(sub(b, a), cross(sub(c, a), sub(d, a)))


@njit(cache=True, inline="always")
def _one_side(d0, d1, d2, tol):
    return (d0 > tol and d1 > tol and d2 > tol) or (d0 < -tol and d1 < -tol and d2 < -tol)


@njit(cache=True, inline="always")
def _edge_meets(a, b, da, db, u, v, w, tol):
    """Edge [a, b] meets triangle uvw; da, db are [u, v, w, a] and [u, v, w, b]."""
    if (da > tol and db > tol) or (da < -tol and db < -tol):
        return False
    if abs(da) <= tol and abs(db) <= tol:
        return False  # edge in the plane: left to the other edges / the coplanar test
    s1 = _orient(a, b, u, v)
    s2 = _orient(a, b, v, w)
    s3 = _orient(a, b, w, u)
    return (s1 >= -tol and s2 >= -tol and s3 >= -tol) or (s1 <= tol and s2 <= tol and s3 <= tol)


@njit(cache=True, inline="always")
def _orient2(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


@njit(cache=True, inline="always")
def _seg_seg_2d(ax, ay, bx, by, cx, cy, dx, dy, tol):
    """Closed segments ab and cd intersect (2-D, touching included)."""
    o1 = _orient2(ax, ay, bx, by, cx, cy)
    o2 = _orient2(ax, ay, bx, by, dx, dy)
    o3 = _orient2(cx, cy, dx, dy, ax, ay)
    o4 = _orient2(cx, cy, dx, dy, bx, by)
    if (o1 > tol and o2 > tol) or (o1 < -tol and o2 < -tol):
        return False
    if (o3 > tol and o4 > tol) or (o3 < -tol and o4 < -tol):
        return False
    if abs(o1) <= tol and abs(o2) <= tol:  # collinear: overlap of the projections on the line
        if abs(bx - ax) >= abs(by - ay):
            return max(min(ax, bx), min(cx, dx)) <= min(max(ax, bx), max(cx, dx))
        return max(min(ay, by), min(cy, dy)) <= min(max(ay, by), max(cy, dy))
    return True


@njit(cache=True, inline="always")
def _in_tri_2d(px, py, ax, ay, bx, by, cx, cy, tol):
    s1 = _orient2(ax, ay, bx, by, px, py)
    s2 = _orient2(bx, by, cx, cy, px, py)
    s3 = _orient2(cx, cy, ax, ay, px, py)
    return (s1 >= -tol and s2 >= -tol and s3 >= -tol) or (s1 <= tol and s2 <= tol and s3 <= tol)


@njit(cache=True)
def _coplanar(p0, p1, p2, q0, q1, q2, tol2):
    """2-D overlap test of two coplanar triangles, dropping the dominant normal axis of P."""
    nx = (p1[1] - p0[1]) * (p2[2] - p0[2]) - (p1[2] - p0[2]) * (p2[1] - p0[1])
    ny = (p1[2] - p0[2]) * (p2[0] - p0[0]) - (p1[0] - p0[0]) * (p2[2] - p0[2])
    nz = (p1[0] - p0[0]) * (p2[1] - p0[1]) - (p1[1] - p0[1]) * (p2[0] - p0[0])
    ax_ = abs(nx)
    ay_ = abs(ny)
    az_ = abs(nz)
    if ax_ >= ay_ and ax_ >= az_:
        i, j = 1, 2
    elif ay_ >= az_:
        i, j = 2, 0
    else:
        i, j = 0, 1
    P = ((p0[i], p0[j]), (p1[i], p1[j]), (p2[i], p2[j]))
    Q = ((q0[i], q0[j]), (q1[i], q1[j]), (q2[i], q2[j]))
    for e in range(3):
        a = P[e]
        b = P[(e + 1) % 3]
        for g in range(3):
            c = Q[g]
            d = Q[(g + 1) % 3]
            if _seg_seg_2d(a[0], a[1], b[0], b[1], c[0], c[1], d[0], d[1], tol2):
                return True
    if _in_tri_2d(P[0][0], P[0][1], Q[0][0], Q[0][1], Q[1][0], Q[1][1], Q[2][0], Q[2][1], tol2):
        return True
    return _in_tri_2d(Q[0][0], Q[0][1], P[0][0], P[0][1], P[1][0], P[1][1], P[2][0], P[2][1], tol2)


@njit(cache=True)
def _tri_tri(p0, p1, p2, q0, q1, q2, scale):
    """Closed triangles P, Q intersect (touching included, tolerance EPS·scale³)."""
    tol = EPS * scale * scale * scale
    dq0 = _orient(p0, p1, p2, q0)
    dq1 = _orient(p0, p1, p2, q1)
    dq2 = _orient(p0, p1, p2, q2)
    if _one_side(dq0, dq1, dq2, tol):
        return False
    dp0 = _orient(q0, q1, q2, p0)
    dp1 = _orient(q0, q1, q2, p1)
    dp2 = _orient(q0, q1, q2, p2)
    if _one_side(dp0, dp1, dp2, tol):
        return False
    if abs(dq0) <= tol and abs(dq1) <= tol and abs(dq2) <= tol:
        return _coplanar(p0, p1, p2, q0, q1, q2, EPS * scale * scale)
    if (_edge_meets(p0, p1, dp0, dp1, q0, q1, q2, tol) or _edge_meets(p1, p2, dp1, dp2, q0, q1, q2, tol)
            or _edge_meets(p2, p0, dp2, dp0, q0, q1, q2, tol)):
        return True
    return (_edge_meets(q0, q1, dq0, dq1, p0, p1, p2, tol) or _edge_meets(q1, q2, dq1, dq2, p0, p1, p2, tol)
            or _edge_meets(q2, q0, dq2, dq0, p0, p1, p2, tol))


@njit(cache=True)
def triangles_intersect(p, q) -> bool:
    """Do the closed triangles p (3,3) and q (3,3) intersect (touching counts)? Standalone
    predicate, no shared-vertex skip."""
    scale = 0.0
    for d in range(3):
        scale = max(scale, p[:, d].max() - p[:, d].min(), q[:, d].max() - q[:, d].min())
    return _tri_tri((p[0, 0], p[0, 1], p[0, 2]), (p[1, 0], p[1, 1], p[1, 2]), (p[2, 0], p[2, 1], p[2, 2]),
                    (q[0, 0], q[0, 1], q[0, 2]), (q[1, 0], q[1, 1], q[1, 2]), (q[2, 0], q[2, 1], q[2, 2]),
                    scale)
