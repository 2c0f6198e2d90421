"""Geometry for the cell model: wall mesh, bond data and the fluid lattice.

Pure numpy, no I/O.  The wall is an icosphere on the unit sphere (scaled by
the caller); bonds are the mesh edges.  The fluid fills a ball with points on
concentric spherical shells.

Modules: ``mesh`` (icosphere, mesh edges, triangle and bond rest areas, bond
incidence, bond length statistics, bending hinges and hinge incidence, renumbering along a Morton curve) and
``lattice`` (fluid shell lattice, Morton spatial order); every name is
re-exported here (``MAX_SUBDIVISIONS`` too, outside ``__all__``).
"""

from __future__ import annotations

from . import lattice, mesh
from .lattice import fluid_shell_count, fluid_shell_lattice, spatial_order
from .mesh import (
    MAX_SUBDIVISIONS,
    bond_incidence,
    bond_rest_areas,
    bump_factors,
    hinge_incidence,
    icosahedron_face_centre,
    icosphere,
    icosphere_along_curve,
    icosphere_bond_length_stats,
    mesh_edges,
    mesh_hinges,
    renumber_vertices,
    triangle_areas,
)

__all__ = [*mesh.__all__, *lattice.__all__]
