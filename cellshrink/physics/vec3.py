"""Three-vector arithmetic on tuples for the numba kernels: one spelling of the differences,
dot and cross products that the force laws, the mesh measures and the intersection predicate
share.

Every helper takes and returns plain 3-tuples of floats (never array rows: a row view or an
array argument costs reference counting inside a particle loop), is inlined into its caller,
and evaluates its components in a fixed order, left to right, so a kernel written with them
gives the same numbers as the same arithmetic written out.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def sub(a, b):
    """a − b."""
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(cache=True, inline="always")
def dot(a, b):
    """a · b, summed in component order."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, inline="always")
def cross(a, b):
    """a × b."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True, inline="always")
def scale(s, a):
    """s a."""
    return (s * a[0], s * a[1], s * a[2])


@njit(cache=True, inline="always")
def triangle_terms(pa, pb, pc):
    """Of the triangle (pa, pb, pc): its normal N = (pb − pa) × (pc − pa) (length twice the area,
    outward for a counter-clockwise triangle seen from outside) and the triple product
    pa · (pb × pc) (six times the signed volume of the tetrahedron with the origin)."""
    return cross(sub(pb, pa), sub(pc, pa)), dot(pa, cross(pb, pc))
