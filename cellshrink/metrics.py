"""Shape metrics of a closed, outward-oriented triangle mesh (the cell wall).

Volume, surface area, volume centroid, equivalent diameter, sphericity,
principal axes of inertia and the three mid-plane sections (area, perimeter,
equivalent diameter, Feret diameter, roundness) through the centroid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = [
    "SectionMetrics",
    "ShapeMetrics",
    "measure_shape",
    "measure_section",
    "measure_to_dict",
]


@dataclass(frozen=True, eq=False)
class SectionMetrics:
    """One planar section of the mesh (plane through the centroid, normal ``axis``)."""

    axis: np.ndarray
    area: float
    perimeter: float
    diameter_eq: float
    feret: float
    roundness: float
    n_loops: int = 1


@dataclass(frozen=True, eq=False)
class ShapeMetrics:
    """Global shape descriptors; section fields are means over the three sections."""

    volume: float
    surface_area: float
    centroid: np.ndarray
    diameter_eq: float
    sphericity: float
    axes: np.ndarray
    section_area: float
    section_perimeter: float
    section_diameter_eq: float
    feret: float
    roundness: float
    sections: tuple[SectionMetrics, SectionMetrics, SectionMetrics]


# --------------------------------------------------------------------------- #
# numba helpers (small loops)
# --------------------------------------------------------------------------- #
@njit(cache=True)
def _count_cycles(nxt):
    """Number of cycles of the permutation ``nxt``."""
    n = nxt.shape[0]
    seen = np.zeros(n, dtype=np.bool_)
    loops = 0
    for s in range(n):
        if seen[s]:
            continue
        loops += 1
        k = s
        while not seen[k]:
            seen[k] = True
            k = nxt[k]
    return loops


@njit(cache=True)
def _hull_feret(xy):
    """Maximum caliper of 2-D points ``xy`` (lexicographically sorted) via monotone chain."""
    n = xy.shape[0]
    if n == 1:
        return 0.0
    hull = np.empty((2 * n, 2))
    k = 0
    for i in range(n):  # lower hull
        while k >= 2 and (
            (hull[k - 1, 0] - hull[k - 2, 0]) * (xy[i, 1] - hull[k - 2, 1])
            - (hull[k - 1, 1] - hull[k - 2, 1]) * (xy[i, 0] - hull[k - 2, 0])
        ) <= 0.0:
            k -= 1
        hull[k, 0] = xy[i, 0]
        hull[k, 1] = xy[i, 1]
        k += 1
    lower = k + 1
    for i in range(n - 2, -1, -1):  # upper hull
        while k >= lower and (
            (hull[k - 1, 0] - hull[k - 2, 0]) * (xy[i, 1] - hull[k - 2, 1])
            - (hull[k - 1, 1] - hull[k - 2, 1]) * (xy[i, 0] - hull[k - 2, 0])
        ) <= 0.0:
            k -= 1
        hull[k, 0] = xy[i, 0]
        hull[k, 1] = xy[i, 1]
        k += 1
    h = k - 1 if k > 1 else 1  # last point repeats the first
    best = 0.0
    for i in range(h):
        for j in range(i + 1, h):
            dx = hull[i, 0] - hull[j, 0]
            dy = hull[i, 1] - hull[j, 1]
            d2 = dx * dx + dy * dy
            if d2 > best:
                best = d2
    return np.sqrt(best)


# --------------------------------------------------------------------------- #
# helpers
# --------------------------------------------------------------------------- #
def _check_mesh(vertices, triangles):
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    t = np.ascontiguousarray(triangles, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or t.ndim != 2 or t.shape[1] != 3 or t.shape[0] == 0:
        raise ValueError("expected vertices (V,3) and triangles (F,3) with F > 0")
    if t.min() < 0 or t.max() >= v.shape[0]:
        raise ValueError("triangle index out of range")
    return v, t


def _plane_basis(normal):
    """Orthonormal (u, v) with u x v = normal."""
    n = normal / np.linalg.norm(normal)
    e = np.zeros(3)
    e[np.argmin(np.abs(n))] = 1.0
    u = np.cross(n, e)
    u /= np.linalg.norm(u)
    return u, np.cross(n, u), n


def measure_section(vertices, triangles, origin, normal) -> SectionMetrics:
    """Section of the mesh by the plane through ``origin`` with normal ``normal``.

    Vertices with signed distance exactly 0 count as lying on the positive side.
    Segments are oriented counter-clockwise about ``normal`` (outward mesh) and
    chained through the mesh edge each endpoint lies on.
    Raises ValueError if the plane misses the mesh or the section is not closed.
    """
    v, t = _check_mesh(vertices, triangles)
    origin = np.asarray(origin, dtype=np.float64)
    u, w, n = _plane_basis(np.asarray(normal, dtype=np.float64))
    rel = (v - origin) @ np.stack([u, w, n], axis=1)  # (V,3): 2-D coords + distance
    d = rel[:, 2]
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
    nv = v.shape[0]
    key_start = lo * nv + hi
    lo_e, hi_e = edge(k_end)
    key_end = lo_e * nv + hi_e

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

    # crossing point on edge (lo, hi), computed in the same order for both triangles
    dlo, dhi = d[lo], d[hi]
    tt = (dlo / (dlo - dhi))[:, None]
    p = rel[lo, :2] + tt * (rel[hi, :2] - rel[lo, :2])  # start point of each segment
    q = p[nxt]  # end point
    area = 0.5 * float(np.sum(p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]))
    perimeter = float(np.sum(np.hypot(q[:, 0] - p[:, 0], q[:, 1] - p[:, 1])))
    xy = np.ascontiguousarray(p[np.lexsort((p[:, 1], p[:, 0]))])
    feret = float(_hull_feret(xy))
    n_loops = int(_count_cycles(nxt))
    deq = float(np.sqrt(4.0 * max(area, 0.0) / np.pi))
    roundness = 4.0 * np.pi * area / perimeter**2 if perimeter > 0 else 0.0
    return SectionMetrics(n.copy(), area, perimeter, deq, feret, float(roundness), n_loops)


def measure_shape(vertices, triangles) -> ShapeMetrics:
    """All shape metrics of a closed, outward-oriented triangle mesh.

    Raises ValueError if the volume is not positive or a mid-plane section
    misses the mesh or is not closed.
    """
    v, t = _check_mesh(vertices, triangles)
    ref = v.mean(axis=0)  # shift for round-off; results are translation-invariant
    x = v - ref
    a, b, c = x[t[:, 0]], x[t[:, 1]], x[t[:, 2]]
    cr = np.cross(b - a, c - a)
    surface_area = 0.5 * float(np.sum(np.sqrt(np.einsum("ij,ij->i", cr, cr))))
    vol6 = np.einsum("ij,ij->i", a, np.cross(b, c))  # 6 * signed tet volume
    volume = float(vol6.sum()) / 6.0
    if not np.isfinite(volume) or volume <= 0.0:
        raise ValueError("mesh volume is not positive (open or inward-oriented mesh)")
    ssum = a + b + c
    cen_rel = (vol6 @ ssum) / (24.0 * volume)  # sum(V_i (a+b+c)/4) / V
    # second moment  int x x^T dV  = sum V_i/20 (aa^T + bb^T + cc^T + ss^T)
    w = vol6 / 120.0
    m2 = (
        np.einsum("f,fi,fj->ij", w, a, a)
        + np.einsum("f,fi,fj->ij", w, b, b)
        + np.einsum("f,fi,fj->ij", w, c, c)
        + np.einsum("f,fi,fj->ij", w, ssum, ssum)
    )
    m2 -= volume * np.outer(cen_rel, cen_rel)
    inertia = np.trace(m2) * np.eye(3) - m2
    _, evec = np.linalg.eigh(0.5 * (inertia + inertia.T))  # ascending eigenvalues
    axes = evec.T.copy()
    for i in range(2):  # deterministic signs, right-handed frame
        j = np.argmax(np.abs(axes[i]))
        if axes[i, j] < 0:
            axes[i] = -axes[i]
    axes[2] = np.cross(axes[0], axes[1])
    centroid = cen_rel + ref

    sections = tuple(measure_section(v, t, centroid, axes[i]) for i in range(3))
    d_eq = (6.0 * volume / np.pi) ** (1.0 / 3.0)
    sphericity = np.pi ** (1.0 / 3.0) * (6.0 * volume) ** (2.0 / 3.0) / surface_area
    mean = lambda name: float(np.mean([getattr(s, name) for s in sections]))  # noqa: E731
    return ShapeMetrics(
        volume=volume,
        surface_area=surface_area,
        centroid=centroid,
        diameter_eq=float(d_eq),
        sphericity=float(sphericity),
        axes=axes,
        section_area=mean("area"),
        section_perimeter=mean("perimeter"),
        section_diameter_eq=mean("diameter_eq"),
        feret=mean("feret"),
        roundness=mean("roundness"),
        sections=sections,  # type: ignore[arg-type]
    )


def measure_to_dict(m: ShapeMetrics) -> dict[str, float]:
    """Flatten the scalar metrics (SI units in the key names) for CSV output."""
    return {
        "volume_m3": float(m.volume),
        "surface_area_m2": float(m.surface_area),
        "diameter_eq_m": float(m.diameter_eq),
        "sphericity": float(m.sphericity),
        "section_area_m2": float(m.section_area),
        "section_perimeter_m": float(m.section_perimeter),
        "section_diameter_eq_m": float(m.section_diameter_eq),
        "feret_m": float(m.feret),
        "roundness": float(m.roundness),
    }
