"""The ambient pressure on the outside of the wall (docs/model.md eq. A1, D13).

The fluid's equation of state gives a gauge pressure P = K(ρ/ρ0 − 1) (eq. F3): turgor is the
pressure inside the cell minus the pressure outside. With ``numerics.background_pressure_pa``
= p_a > 0 the fluid is run at its absolute pressure P + p_a, and the same p_a acts on the
outside of the closed wall mesh, so the wall's net load is unchanged while the fluid stays in
compression wherever P > −p_a (no tensile instability, no cavity: a dried cell's fluid pushes
the wall with P + p_a, the ambient pushes back with p_a).

The ambient load is the gradient of p_a·V, V the enclosed volume of the wall mesh by the
divergence theorem, V = Σ_t x_a · (x_b × x_c) / 6. On a closed, consistently oriented mesh

    ∂V/∂x_w = Σ_{t ∋ w} N_t / 6,        N_t = (x_b − x_a) × (x_c − x_a)  (twice the area, outward),

(the terms x_w × (edge) of the triple products cancel around the closed ring of w), so

    f_w = −p_a Σ_{t ∋ w} N_t / 6                                          (eq. A1)

is conservative (energy p_a V), its sum over the wall is zero and so is its torque. The
vector a_w = Σ_{t ∋ w} N_t / 6 is the wall particle's area vector; its direction is the
area-weighted vertex normal of :func:`cellshrink.physics.wall.mesh_measures`, so the ambient
part of the wall's normal load Σ_w f_w · n̂_w is −p_a Σ_w |a_w|.
"""

from __future__ import annotations

import math

from numba import njit

from .wall import scatter_triangle_normals


@njit(cache=True)
def volume_gradient(x, n_fluid, triangles, grad_out):
    """Enclosed volume V of the closed wall mesh and ∂V/∂x_w = Σ_{t∋w} N_t/6 (module docstring) into
    ``grad_out`` (wall-local). Serial scatter over the triangles."""
    return scatter_triangle_normals(x, n_fluid, triangles, 6.0, grad_out)[0]


@njit(cache=True)
def ambient_pressure_forces(x, n_fluid, triangles, p_ambient, force):
    """Write f_w = −p_a ∂V/∂x_w (eq. A1) into ``force[w]`` (wall-local) and return Σ_w |a_w|,
    a_w = ∂V/∂x_w, so that the ambient normal load on the wall is −p_a times the returned area."""
    volume_gradient(x, n_fluid, triangles, force)
    projected = 0.0
    for w in range(force.shape[0]):
        projected += math.sqrt(force[w, 0] ** 2 + force[w, 1] ** 2 + force[w, 2] ** 2)
        for k in range(3):
            force[w, k] *= -p_ambient
    return projected
