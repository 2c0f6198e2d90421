"""Physics verification drivers: small, self-contained runs of the physics kernels that check the
model against closed-form results (no I/O; the mirror benchmark steps the engine's bare wall).

* :mod:`.buckling` -- the wall-only buckling benchmark of docs/verification.md, check 11.6: the wall
  (bond law W1, dashpot W3, bending B1–B6, self-contact SC1) deflated slowly under volume
  control; its critical pressure against the classical thin-shell value p_c = 4√(κY)/R_r².
* :mod:`.mirror` -- the mirror-buckling benchmark (specification §12.2): the engine's wall deflated
  under volume control to ΔV/V_r = 0.3, its dimples against the isometric law.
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
from .mirror import MirrorHold, MirrorResult, run_mirror_buckling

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
    "MirrorHold",
    "MirrorResult",
    "run_mirror_buckling",
]
