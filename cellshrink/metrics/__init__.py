"""Shape metrics of a closed, outward-oriented triangle mesh (the cell wall).

Volume, surface area, volume centroid, equivalent diameter, sphericity, principal
axes of inertia and the three mid-plane sections through the centroid
(docs/model.md §9). A section of a folded (buckled) wall can consist of several
loops (islands and holes) and be concave; every section quantity describes the
whole section, i.e. the material region bounded by all its loops: area,
perimeter, equivalent diameter, Feret diameter, roundness 4πA/P² (ImageJ's
"circularity"), the equivalent ellipse from the second moments of area (ImageJ's
"Fit Ellipse": major and minor axis, aspect ratio, ImageJ's "roundness"),
compactness, solidity, and the loop and hole counts.

Modules: ``records`` (the SectionMetrics and ShapeMetrics records and their
flat forms ``measure_to_dict``, ``sections_to_dicts``), ``sections`` (the cut
of the mesh by a plane into closed loops), ``planar`` (convex hull and Feret
diameter, second moments of area, fitted ellipse) and ``shape``
(``measure_section``, ``measure_shape``, ``volume_centroid``); every public name is
re-exported here. The pictures of :mod:`cellshrink.render` draw the same cut (``plane_cut``)
through the same centroid.
"""

from __future__ import annotations

from . import records, sections, shape
from .records import SectionMetrics, ShapeMetrics, measure_to_dict, sections_to_dicts
from .sections import PlaneCut, plane_cut
from .shape import measure_section, measure_shape, volume_centroid

__all__ = [*records.__all__, *sections.__all__, *shape.__all__]
