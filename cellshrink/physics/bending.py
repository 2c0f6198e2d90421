"""Wall bending (docs/model.md §5, §11.4): discrete-shell dihedral-angle energy on the wall mesh.

Formulation: the hinge energy of Grinspun, Hirani, Desbrun & Schröder, "Discrete Shells"
(Proc. ACM SIGGRAPH/Eurographics SCA 2003), W_B = Σ_e k_B (θ_e − θ̄_e)² · 3‖ē_e‖²/Ā_e with Ā_e the
summed rest area of the two triangles at edge e (the dihedral-spring model of Seung & Nelson,
Phys. Rev. A 38, 1005 (1988), with a per-edge rest-geometry weight). Labels:

* (B1) signed dihedral angle of hinge [e0, e1, a, b] (geometry.mesh_hinges), e = x_e1 − x_e0,
  N1 = e × (x_a − x_e0), N2 = (x_b − x_e0) × e (the two outward triangle normals):
  θ = atan2((N1 × N2)·ê, N1·N2) ∈ (−π, π]; θ > 0 where the surface is convex, θ = 0 flat.
* (B2) per-hinge stiffness from the REST mesh, k_e = κ ℓ̄_e² / (2 (Ā_1 + Ā_2)), i.e. Grinspun's
  k_B = κ/6. On an equilateral lattice k_e = κ/√3 for every hinge.
* (B3) E = Σ_e k_e (θ_e − θ̄_e)², θ̄_e = θ_e of the rest mesh (stress-free sphere of radius R_r).
* (B4) closed-form gradient of θ (derived from the rotation of each flat triangle about the edge):
  with t_a = (x_a − x_e0)·e/|e|², t_b likewise, G_a = −|e| N1/|N1|², G_b = −|e| N2/|N2|²:
  ∂θ/∂x_a = G_a, ∂θ/∂x_b = G_b, ∂θ/∂x_e0 = (t_a − 1) G_a + (t_b − 1) G_b,
  ∂θ/∂x_e1 = −t_a G_a − t_b G_b. The force on slot s is F_s = −2 k_e (θ − θ̄) ∂θ/∂x_s; the four
  forces sum to zero and carry no torque (θ is translation and rotation invariant).
* (B5) stiffness bound for the time step: per wall particle w, with g = ∇θ (B4) and
  S_e = Σ_s |g_{e,s}|,
  k_bend[w] = Σ_{hinges e ∋ w} 2 k_e S_e (|g_{e,w}| + |θ_e − θ̄_e| S_e).
  The first term is the block-Gershgorin row sum of the Gauss–Newton part 2 k_e g gᵀ of the
  Hessian (the exact bound at rest); the second covers the curvature part 2 k_e (θ − θ̄) ∇²θ,
  using Σ_s ‖∂²θ/∂x_w∂x_s‖ ≤ S_e² (measured over random hinges: ≤ 0.72 S_e² when the apexes lie
  over the edge, ≤ 1.08 S_e² for strongly folded, skewed hinges; not a proof).
  tests/physics/test_bending.py checks k_bend against a finite-difference Hessian. Add k_bend[w]
  to the bond stiffness in the wall-spring limit Δt ≤ 0.3 √(m_w / k).
* (B6) continuum limit on an equilateral lattice (derivation: docs/model.md, bending
  section): energy per area
  (κ/2) [(tr δC)² − (8/3) det δC], δC = C − C̄ the change of the curvature tensor, isotropic in
  the lattice orientation: a plate of bending rigidity κ with bending Poisson ratio −1/3. Rolled
  flat sheet: κ/(2R²) per area; flat-rest sphere: 8πκ/3 (Helfrich's 8πκ lacks the Gaussian part).

Both θ̄ and k_e are scale invariant (angles, and ℓ̄²/Ā), so a uniformly stretched sphere feels no
bending, and a uniform scaling of the rest lengths (wall contraction) leaves them unchanged.

Arrays: x (N,3) global positions (fluid first), hinges (H,4) wall-local; forces are wall-local.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit, prange

from .vec3 import cross, dot, scale, sub

# The hinges as :func:`bending_forces` takes them (a numba named tuple): the (H, 4) hinge array
# [e0, e1, a, b], rest angles θ̄ and stiffnesses k_e (eq. B2), and the CSR of (hinge, slot) per wall
# particle (geometry.hinge_incidence).
Hinges = namedtuple("Hinges", "hinges theta0 k_hinge inc_start inc_hinge inc_slot")
# Its per-hinge scratch (:func:`bending_workspace`): slot forces, slot stiffness bounds, energies.
BendingWork = namedtuple("BendingWork", "force stiff energy")


@njit(cache=True, inline="always")
def _signed_angle(e, le, n1, n2):
    """θ = atan2((N1 × N2)·ê, N1·N2) (eq. B1), |e| = ``le``."""
    return math.atan2(dot(cross(n1, n2), e) / le, dot(n1, n2))


@njit(cache=True, inline="always", error_model="numpy")
def hinge_angle_gradient(x, i0, i1, ia, ib, grad, h):
    """Signed dihedral angle θ of the hinge of particles (i0, i1 | ia, ib) (rows of ``x``) (eq. B1);
    writes ∂θ/∂(x_i0, x_i1, x_ia, x_ib) (eq. B4) into ``grad[h]`` (4,3) and returns θ. Indices, not
    row views: a view per hinge costs reference counting in the loop."""
    p0 = (x[i0, 0], x[i0, 1], x[i0, 2])
    e = sub((x[i1, 0], x[i1, 1], x[i1, 2]), p0)
    a = sub((x[ia, 0], x[ia, 1], x[ia, 2]), p0)
    b = sub((x[ib, 0], x[ib, 1], x[ib, 2]), p0)
    n1 = cross(e, a)  # the two outward triangle normals (eq. B1)
    n2 = cross(b, e)
    le2 = dot(e, e)
    le = math.sqrt(le2)
    theta = _signed_angle(e, le, n1, n2)
    ga = scale(-le / dot(n1, n1), n1)
    gb = scale(-le / dot(n2, n2), n2)
    ta = dot(a, e) / le2
    tb = dot(b, e) / le2
    for c in range(3):
        grad[h, 0, c] = (ta - 1.0) * ga[c] + (tb - 1.0) * gb[c]
        grad[h, 1, c] = -ta * ga[c] - tb * gb[c]
        grad[h, 2, c] = ga[c]
        grad[h, 3, c] = gb[c]
    return theta


@njit(cache=True, inline="always")
def hinge_angle(p0, p1, pa, pb):
    """Signed dihedral angle θ of hinge (p0, p1 | pa, pb), eq. B1 (no gradient)."""
    e = sub(p1, p0)
    return _signed_angle(e, math.sqrt(dot(e, e)), cross(e, sub(pa, p0)), cross(sub(pb, p0), e))


@njit(cache=True, inline="always")
def hinge_energy(theta: float, theta0: float, k: float) -> float:
    """E_e = k_e (θ − θ̄)² (eq. B3)."""
    d = theta - theta0
    return k * d * d


@njit(cache=True)
def hinge_angles(x, n_fluid, hinges, theta_out):
    """θ of every hinge (eq. B1) into ``theta_out`` (H,); x global, hinges wall-local."""
    for h in range(hinges.shape[0]):
        theta_out[h] = hinge_angle(x[n_fluid + hinges[h, 0]], x[n_fluid + hinges[h, 1]],
                                   x[n_fluid + hinges[h, 2]], x[n_fluid + hinges[h, 3]])


def hinge_rest_state(x_rest, hinges, kappa: float) -> tuple[np.ndarray, np.ndarray]:
    """Rest angles θ̄ (eq. B1 on the rest mesh) and stiffnesses k_e = κ ℓ̄²/(2(Ā_1 + Ā_2)) (eq. B2).

    ``x_rest`` (V,3) is the wall's rest mesh (the stress-free sphere of radius R_r, or a flat sheet),
    wall-local; computed once at layout. Returns ``(theta0 (H,), k_hinge (H,))`` float64.
    """
    xr = np.ascontiguousarray(x_rest, dtype=np.float64)
    h = np.ascontiguousarray(hinges, dtype=np.int64)
    if not (math.isfinite(kappa) and kappa >= 0.0):
        raise ValueError(f"kappa must be finite and >= 0, got {kappa!r}")
    theta0 = np.empty(h.shape[0], dtype=np.float64)
    hinge_angles(xr, 0, h, theta0)
    p0, p1, pa, pb = xr[h[:, 0]], xr[h[:, 1]], xr[h[:, 2]], xr[h[:, 3]]
    e = p1 - p0
    area1 = 0.5 * np.linalg.norm(np.cross(e, pa - p0), axis=1)
    area2 = 0.5 * np.linalg.norm(np.cross(pb - p0, e), axis=1)
    k_hinge = kappa * np.einsum("ij,ij->i", e, e) / (2.0 * (area1 + area2))
    return theta0, k_hinge


def bending_workspace(n_hinges: int) -> BendingWork:
    """Scratch arrays for ``bending_forces``: per-hinge slot forces (H,4,3), slot stiffness
    bounds (H,4) and hinge energies (H,). Allocate once per run."""
    n = int(n_hinges)
    return BendingWork(np.zeros((n, 4, 3)), np.zeros((n, 4)), np.zeros(n))


@njit(cache=True)
def bending_energy(x, n_fluid, hinges, theta0, k_hinge):
    """Total bending energy E = Σ_e k_e (θ_e − θ̄_e)² (eq. B3), summed in hinge order."""
    e = 0.0
    for h in range(hinges.shape[0]):
        theta = hinge_angle(x[n_fluid + hinges[h, 0]], x[n_fluid + hinges[h, 1]],
                            x[n_fluid + hinges[h, 2]], x[n_fluid + hinges[h, 3]])
        e += hinge_energy(theta, theta0[h], k_hinge[h])
    return e


@njit(cache=True, parallel=True, error_model="numpy")
def bending_forces(x, n_fluid, hinge_set, work, force_out, k_bend_out):
    """Add the bending forces −∇E (eqs. B3, B4) of the :class:`Hinges` ``hinge_set`` to
    ``force_out`` (n_wall,3, wall-local); write the per-particle stiffness bound k_bend (eq. B5)
    into ``k_bend_out`` (n_wall,); return E.

    Pass 1 (prange over hinges) writes each hinge's four slot forces, slot stiffness bounds and
    energy into the :class:`BendingWork` ``work`` (``force`` (H,4,3), ``stiff`` (H,4), ``energy``
    (H,); see ``bending_workspace``). Pass 2 (prange over wall particles) gathers each particle's
    own (hinge, slot) entries in the fixed CSR order of ``geometry.hinge_incidence``
    (``inc_start``, ``inc_hinge``, ``inc_slot``). E is summed serially in hinge order, so every
    output is independent of the thread count.
    """
    hinges, theta0, k_hinge = hinge_set.hinges, hinge_set.theta0, hinge_set.k_hinge
    inc_start, inc_hinge, inc_slot = hinge_set.inc_start, hinge_set.inc_hinge, hinge_set.inc_slot
    hinge_force, hinge_stiff, hinge_en = work.force, work.stiff, work.energy
    n_h = hinges.shape[0]
    g = hinge_force
    for h in prange(n_h):
        theta = hinge_angle_gradient(x, n_fluid + hinges[h, 0], n_fluid + hinges[h, 1], n_fluid + hinges[h, 2],
                                     n_fluid + hinges[h, 3], g, h)
        k = k_hinge[h]
        d = theta - theta0[h]
        hinge_en[h] = k * d * d
        gsum = 0.0
        for s in range(4):
            gs = math.sqrt(g[h, s, 0] * g[h, s, 0] + g[h, s, 1] * g[h, s, 1] + g[h, s, 2] * g[h, s, 2])
            hinge_stiff[h, s] = gs
            gsum += gs
        c = -2.0 * k * d
        kb = 2.0 * k * gsum
        kc = abs(d) * gsum
        for s in range(4):
            hinge_stiff[h, s] = kb * (hinge_stiff[h, s] + kc)
            g[h, s, 0] *= c
            g[h, s, 1] *= c
            g[h, s, 2] *= c
    n_wall = inc_start.shape[0] - 1
    for w in prange(n_wall):
        fx = 0.0
        fy = 0.0
        fz = 0.0
        kw = 0.0
        for q in range(inc_start[w], inc_start[w + 1]):
            h = inc_hinge[q]
            s = inc_slot[q]
            fx += hinge_force[h, s, 0]
            fy += hinge_force[h, s, 1]
            fz += hinge_force[h, s, 2]
            kw += hinge_stiff[h, s]
        force_out[w, 0] += fx
        force_out[w, 1] += fy
        force_out[w, 2] += fz
        k_bend_out[w] = kw
    e = 0.0
    for h in range(n_h):
        e += hinge_en[h]
    return e
