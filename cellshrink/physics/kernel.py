"""SPH smoothing kernels in 3-D, support radius 2h (docs/model.md §4, eq. S1).

Each kernel gives W(r, h) and the gradient factor F(r, h) = (1/r) dW/dr, so that
∇_i W_ij = F(r_ij, h) · (x_i − x_j). ``kind`` selects the kernel inside the loops:
0 = Wendland C2, 1 = cubic B-spline.
"""

from __future__ import annotations

import math

from numba import njit

WENDLAND_C2 = 0
CUBIC_SPLINE = 1
KERNEL_IDS = {"wendland_c2": WENDLAND_C2, "cubic_spline": CUBIC_SPLINE}


@njit(cache=True, inline="always")
def kernel_w(r: float, h: float, kind: int) -> float:
    """W(r, h). Wendland C2: 21/(16π h³)(1 − q/2)⁴(2q + 1); cubic spline: 1/(π h³)·{…}; q = r/h < 2."""
    return kernel_w_q(r / h, kernel_w_factor(h, kind), kind)


@njit(cache=True, inline="always")
def kernel_w_q(q: float, factor: float, kind: int) -> float:
    """W at q = r/h given ``factor`` = W's prefactor (Wendland C2 21/(16π h³), cubic spline
    1/(π h³)), possibly pre-divided by a reference value; 0 for q ≥ 2. Branch-free for Wendland C2
    like :func:`kernel_f_q` (no division, no mispredicted branch inside the neighbour loops)."""
    if kind == WENDLAND_C2:
        t = max(1.0 - 0.5 * q, 0.0)
        return factor * t * t * t * t * (2.0 * q + 1.0)
    if q >= 2.0:
        return 0.0
    if q < 1.0:
        return factor * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
    t = 2.0 - q
    return factor * 0.25 * t * t * t


@njit(cache=True, inline="always")
def kernel_w_factor(h: float, kind: int) -> float:
    """Prefactor of W for smoothing length h (see :func:`kernel_w_q`)."""
    if kind == WENDLAND_C2:
        return 21.0 / (16.0 * math.pi * h * h * h)
    return 1.0 / (math.pi * h * h * h)


@njit(cache=True, inline="always")
def kernel_f_factor(h: float, kind: int) -> float:
    """Prefactor of F for smoothing length h: Wendland C2 −105/(16π h⁵), cubic spline 1/(π h⁵).
    Loops compute it once per call and pass it to :func:`kernel_f_q`."""
    if kind == WENDLAND_C2:
        return -105.0 / (16.0 * math.pi * h**5)
    return 1.0 / (math.pi * h**5)


@njit(cache=True, inline="always")
def kernel_f_q(q: float, factor: float, kind: int) -> float:
    """F at q = r/h given ``factor`` = :func:`kernel_f_factor` (h); 0 for q ≥ 2.
    Branch-free for Wendland C2 (the neighbour loops then run without mispredicted branches)."""
    if kind == WENDLAND_C2:
        t = max(1.0 - 0.5 * q, 0.0)
        return factor * t * t * t
    if q >= 2.0:
        return 0.0
    if q < 1.0:
        return factor * (-3.0 + 2.25 * q)
    t = 2.0 - q
    return -factor * 0.75 * t * t / q


@njit(cache=True, inline="always")
def kernel_f(r: float, h: float, kind: int) -> float:
    """F = (1/r) dW/dr, finite at r = 0. Wendland C2: −105/(16π h⁵)(1 − q/2)³."""
    return kernel_f_q(r / h, kernel_f_factor(h, kind), kind)
