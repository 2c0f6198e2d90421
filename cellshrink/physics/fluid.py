"""SPH fluid laws (docs/model.md §4): equation of state, the pair terms of continuity,
pressure and Morris viscosity, and the Shepard density re-normalisation.

Pair functions take scalars and return contributions for particle i from neighbour j;
the neighbour loops (:mod:`cellshrink.physics.interactions`) sum them.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit, prange

from .kernel import WENDLAND_C2, kernel_w, kernel_w_factor, kernel_w_q
from .vec3 import dot, sub

# The neighbour loops' floating-point mode (docs/model.md D17): fused multiply-add contraction and
# reassociation of each particle's own sums, so that the compiler runs a particle's fluid list
# entries four at a time in vector registers. A particle's sums are still formed by one thread in
# an order fixed by its list and the compiled code alone, so results stay independent of the thread
# count, bit for bit; NaN/inf semantics are kept for the non-finite checks.
SUMS = {"contract", "reassoc"}

# The fluid law of the pair passes, as the kernels take it (numba named tuples): smoothing length h,
# kernel id (:data:`~.kernel.KERNEL_IDS`), viscosity μ, fluid spacing Δ (the artificial pressure's
# W(Δ), eq. F8), δ-SPH coefficient δ h c (eq. F7, 0 = off) and the corrected continuity flag (eq. F2c).
FluidLaw = namedtuple("FluidLaw", "h kind mu spacing diffusion corrected")
# The equation of state as the momentum equation takes it (eq. F3, A1, F8): ρ0, K, the ambient
# pressure, the clamp flag and its floor (§4), and ε of the artificial pressure (0 = off).
PressureLaw = namedtuple("PressureLaw", "rho0 modulus background clamp floor tensile_eps")


@njit(cache=True, inline="always")
def eos_pressure(rho: float, rho0: float, modulus: float) -> float:
    """P = K (ρ/ρ0 − 1) (eq. F3)."""
    return modulus * (rho / rho0 - 1.0)


@njit(cache=True, inline="always")
def continuity_rate(m_j: float, f: float, vdotr: float) -> float:
    """dρ_i/dt term m_j (v_i − v_j)·∇_i W_ij = m_j F (v_ij · x_ij) (eq. F2)."""
    return m_j * f * vdotr


@njit(cache=True, inline="always")
def density_diffusion(m_j: float, rho_i: float, rho_j: float, f: float, coeff: float) -> float:
    """δ-SPH density diffusion term (Molteni & Colagrossi 2009), coeff = δ h c:
    dρ_i/dt += δ h c · 2(ρ_j − ρ_i)(x_j − x_i)·∇_i W_ij / r² · m_j/ρ_j = −2 coeff (ρ_j − ρ_i) F m_j/ρ_j (eq. F7)."""
    return -2.0 * coeff * (rho_j - rho_i) * f * m_j / rho_j


@njit(cache=True, inline="always")
def pressure_coefficient(m_j: float, p_over_rho2_i: float, p_over_rho2_j: float, f: float) -> float:
    """Scalar c with dv_i/dt += c · x_ij for −m_j (P_i/ρ_i² + P_j/ρ_j²) ∇_i W_ij (eq. F4)."""
    return -m_j * (p_over_rho2_i + p_over_rho2_j) * f


@njit(cache=True, inline="always")
def tensile_factor(p: float, rho: float, eps: float) -> float:
    """R_i = ε |P_i| / ρ_i² where P_i < 0, else 0: the artificial pressure of Monaghan (2000,
    J. Comput. Phys. 159, 290) applied to negative pressures only (eq. F8)."""
    return eps * (-p) / (rho * rho) if p < 0.0 else 0.0


@njit(cache=True, inline="always")
def tensile_coefficient(m_j: float, r_ij: float, w_ratio: float, f: float) -> float:
    """Scalar c with dv_i/dt += c · x_ij for the artificial pressure term −m_j R_ij (W_ij/W(Δ))⁴ ∇_i W_ij
    (eq. F8), R_ij = R_i + R_j, ``w_ratio`` = W_ij/W(Δ); it repels particles that a negative
    pressure would otherwise pull into pairs (the tensile instability)."""
    w2 = w_ratio * w_ratio
    return -m_j * r_ij * w2 * w2 * f


@njit(cache=True, inline="always")
def viscous_coefficient(m_j: float, mu: float, inv_rho_i: float, inv_rho_j: float, f: float, r2: float,
                        eps2: float) -> float:
    """Scalar c with dv_i/dt += c · v_ij for Morris et al. (1997) viscosity (eq. F5):
    m_j (μ_i + μ_j)(x_ij·∇_i W_ij) / (ρ_i ρ_j (r² + 0.01 h²)), μ_i = μ_j = μ, eps2 = 0.01 h²."""
    return m_j * 2.0 * mu * f * r2 * inv_rho_i * inv_rho_j / (r2 + eps2)


@njit(cache=True, inline="always", fastmath=SUMS)
def _shepard_of(i, x, m, vol, start, nbr, fend, inv_h, w_factor, kind, out):
    w0 = kernel_w_q(0.0, w_factor, kind)
    num = m[i] * w0
    den = vol[i] * w0
    xi = (x[i, 0], x[i, 1], x[i, 2])
    for k in range(start[i], fend[i]):  # the fluid entries (W = 0 beyond 2h: exact zeros)
        j = np.uint64(nbr[np.uint64(k)])  # unsigned slots and indices: no negative-index wrap-around
        d = sub(xi, (x[j, 0], x[j, 1], x[j, 2]))
        w = kernel_w_q(np.sqrt(dot(d, d)) * inv_h, w_factor, kind)
        num += m[j] * w
        den += vol[j] * w
    out[i] = num / den


@njit(cache=True, parallel=True, fastmath=SUMS)
def shepard_density(x, m, rho, n_fluid, start, nbr, fend, h, kind, out):
    """Shepard re-normalisation ρ_i = Σ_j m_j W_ij / Σ_j (m_j/ρ_j) W_ij over fluid j (self included) (eq. F6).

    ``fend`` (:func:`~.neighbours.fluid_ends`): where each fluid particle's fluid entries end.
    Writes into ``out`` (length ≥ n_fluid) so that every particle sees the old densities. Each
    particle's sums are reassociated like those of the pair passes (D17).
    """
    inv_h = 1.0 / h
    w_factor = kernel_w_factor(h, kind)
    vol = np.empty(n_fluid)
    for i in prange(n_fluid):
        vol[i] = m[i] / rho[i]
    if kind == WENDLAND_C2:  # the default kernel as a constant of the loop
        for i in prange(n_fluid):
            _shepard_of(i, x, m, vol, start, nbr, fend, inv_h, w_factor, 0, out)
    else:
        for i in prange(n_fluid):
            _shepard_of(i, x, m, vol, start, nbr, fend, inv_h, w_factor, kind, out)


@njit(cache=True, parallel=True)
def summation_density(x, m, n_fluid, start, nbr, h, kind, out):
    """ρ_i = Σ_j m_j W_ij over fluid j including i (diagnostics and tests)."""
    support2 = 4.0 * h * h
    for i in prange(n_fluid):
        s = m[i] * kernel_w(0.0, h, kind)
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            if j >= n_fluid:
                continue
            dx = x[i, 0] - x[j, 0]
            dy = x[i, 1] - x[j, 1]
            dz = x[i, 2] - x[j, 2]
            r2 = dx * dx + dy * dy + dz * dz
            if r2 < support2:
                s += m[j] * kernel_w(np.sqrt(r2), h, kind)
        out[i] = s
