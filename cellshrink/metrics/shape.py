"""Measures of a closed, outward-oriented triangle mesh: its plane sections and the whole shape.

``measure_section`` (one plane section: area, perimeter, Feret diameter,
equivalent ellipse, solidity, loop and hole counts; the cut is in
:mod:`.sections`, the 2-D measures in :mod:`.planar`) and ``measure_shape``
(volume, surface area, centroid, equivalent diameter, sphericity, principal
axes and the three mid-plane sections through the centroid).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .planar import _area_moments, _fit_ellipse, _hull_feret_area
from .records import SectionMetrics, ShapeMetrics
from .sections import _cycle_labels, _plane_basis, _section_segments

__all__ = ["measure_section", "measure_shape", "volume_centroid"]


def _check_mesh(vertices, triangles):
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    t = np.ascontiguousarray(triangles, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or t.ndim != 2 or t.shape[1] != 3 or t.shape[0] == 0:
        raise ValueError("expected vertices (V,3) and triangles (F,3) with F > 0")
    if t.min() < 0 or t.max() >= v.shape[0]:
        raise ValueError("triangle index out of range")
    return v, t


def measure_section(vertices, triangles, origin, normal) -> SectionMetrics:
    """Section of the mesh by the plane through ``origin`` with normal ``normal``.

    Vertices with signed distance exactly 0 count as lying on the positive side.
    Segments are oriented counter-clockwise about ``normal`` (outward mesh) and
    chained through the mesh edge each endpoint lies on. Every segment has the
    mesh's inside on its left, so for a closed, outward, non-self-intersecting
    mesh the islands of the section are counter-clockwise and its holes
    clockwise: the signed (shoelace) sums over all loops are the area and the
    moments of the material region, the perimeter is the length of all loops,
    and a loop with negative signed area is counted as a hole. Feret diameter,
    convex hull and solidity use the points of all loops.
    Raises ValueError if the plane misses the mesh or the section is not closed.
    """
    v, t = _check_mesh(vertices, triangles)
    origin = np.asarray(origin, dtype=np.float64)
    u, w, n = _plane_basis(np.asarray(normal, dtype=np.float64))
    rel = (v - origin) @ np.stack([u, w, n], axis=1)  # (V,3): 2-D coords + distance
    p, nxt = _section_segments(t, rel)
    return _section_metrics(n, p, nxt)


def _section_metrics(n, p, nxt) -> SectionMetrics:
    """Measures of the section with segments p[i] -> p[nxt[i]] and plane normal ``n``."""
    q = p[nxt]  # end point
    cross = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
    area = 0.5 * float(np.sum(cross))
    perimeter = float(np.sum(np.hypot(q[:, 0] - p[:, 0], q[:, 1] - p[:, 1])))
    xy = np.ascontiguousarray(p[np.lexsort((p[:, 1], p[:, 0]))])
    feret_, hull_area_ = _hull_feret_area(xy)
    feret, hull_area = float(feret_), float(hull_area_)
    label, n_loops = _cycle_labels(nxt)
    loop_areas = 0.5 * np.bincount(label, weights=cross, minlength=n_loops)
    loop_areas = loop_areas[np.argsort(-np.abs(loop_areas), kind="stable")]
    n_holes = int(np.count_nonzero(loop_areas < 0.0))
    deq = float(np.sqrt(4.0 * max(area, 0.0) / np.pi))
    roundness = 4.0 * np.pi * area / perimeter**2 if perimeter > 0 else 0.0

    _, cxx, cyy, cxy = _area_moments(np.ascontiguousarray(p), np.ascontiguousarray(q))
    major, minor, aspect = _fit_ellipse(area, cxx, cyy, cxy)
    positive = area > 0.0
    return SectionMetrics(
        axis=n.copy(),
        area=area,
        perimeter=perimeter,
        diameter_eq=deq,
        feret=feret,
        roundness=float(roundness),
        n_loops=int(n_loops),
        n_holes=n_holes,
        circularity=float(roundness),
        roundness_imagej=4.0 * area / (math.pi * major**2) if positive else math.nan,
        aspect_ratio=aspect,
        major=major,
        minor=minor,
        compactness=deq / feret if positive and feret > 0.0 else math.nan,
        solidity=area / hull_area if positive and hull_area > 0.0 else math.nan,
        convex_area=hull_area,
        loop_areas=tuple(float(a) for a in loop_areas),
    )


class _Tetrahedra(NamedTuple):
    """The mesh as tetrahedra from its mean vertex ``ref``: corners ``a, b, c`` (F, 3) relative to
    ``ref``, their sum, 6 × their signed volumes, the volume and the centroid relative to ``ref``."""

    ref: np.ndarray
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    ssum: np.ndarray
    vol6: np.ndarray
    volume: float
    centroid_rel: np.ndarray


def _tetrahedra(v, t) -> _Tetrahedra:
    ref = v.mean(axis=0)  # shift for round-off; results are translation-invariant
    x = v - ref
    a, b, c = x[t[:, 0]], x[t[:, 1]], x[t[:, 2]]
    vol6 = np.einsum("ij,ij->i", a, np.cross(b, c))  # 6 * signed tet volume
    volume = float(vol6.sum()) / 6.0
    if not np.isfinite(volume) or volume <= 0.0:
        raise ValueError("mesh volume is not positive (open or inward-oriented mesh)")
    ssum = a + b + c
    cen_rel = (vol6 @ ssum) / (24.0 * volume)  # sum(V_i (a+b+c)/4) / V
    return _Tetrahedra(ref, a, b, c, ssum, vol6, volume, cen_rel)


def volume_centroid(vertices, triangles) -> np.ndarray:
    """The volume centroid of a closed, outward-oriented triangle mesh: the point the sections of
    :func:`measure_shape` pass through. ValueError if the volume is not positive."""
    v, t = _check_mesh(vertices, triangles)
    tets = _tetrahedra(v, t)
    return tets.centroid_rel + tets.ref


def measure_shape(vertices, triangles) -> ShapeMetrics:
    """All shape metrics of a closed, outward-oriented triangle mesh.

    Raises ValueError if the volume is not positive or a mid-plane section
    misses the mesh or is not closed.
    """
    v, t = _check_mesh(vertices, triangles)
    ref, a, b, c, ssum, vol6, volume, cen_rel = _tetrahedra(v, t)
    cr = np.cross(b - a, c - a)
    surface_area = 0.5 * float(np.sum(np.sqrt(np.einsum("ij,ij->i", cr, cr))))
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
        section_circularity=mean("circularity"),
        section_roundness_imagej=mean("roundness_imagej"),
        section_aspect_ratio=mean("aspect_ratio"),
        section_major=mean("major"),
        section_minor=mean("minor"),
        section_compactness=mean("compactness"),
        section_solidity=mean("solidity"),
        section_loops=max(s.n_loops for s in sections),
        section_holes=max(s.n_holes for s in sections),
    )
