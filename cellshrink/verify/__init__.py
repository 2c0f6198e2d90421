"""Physics verification drivers: small, self-contained runs of the physics kernels that check the
model against closed-form results (no engine, no I/O).

* :mod:`.buckling` -- the wall-only buckling benchmark of docs/verification.md, check 11.6: the wall
  (bond law W1, dashpot W3, bending B1–B6, self-contact SC1) deflated slowly under volume
  control; its critical pressure against the classical thin-shell value p_c = 4√(κY)/R_r².
"""

from .buckling import (
    BucklingResult,
    benchmark_params,
    benchmark_rest_radius,
    buckling_wavelength,
    classical_buckling_pressure,
    count_dimples,
    network_moduli,
    pressure_nodal_forces,
    run_buckling,
    volume_gradient,
)

__all__ = [
    "BucklingResult",
    "benchmark_params",
    "benchmark_rest_radius",
    "buckling_wavelength",
    "classical_buckling_pressure",
    "count_dimples",
    "network_moduli",
    "pressure_nodal_forces",
    "run_buckling",
    "volume_gradient",
]
