"""How numba compiles the kernels on this machine (docs/model.md D18).

The pair loops are vector loops (D17): each lane loads its neighbour's position, velocity and
volume from a different place in memory. LLVM may do those loads with the hardware gather
instruction or with ordinary loads put together in a register. On many Intel Xeons the hardware
gather is slow (the microcode fix for the "Gather Data Sampling" flaw, 2023, makes it several
times slower) and LLVM's cost model does not know it: measured on an Ice Lake server the three
pair passes took 3.4–3.9× as long as with ordinary loads (docs/model.md D18). So, on x86-64, the
kernels are compiled with LLVM's ``prefer-no-gather`` tuning. On CPUs where LLVM already avoids
gathers (AMD Zen 3) the code is the same.

This must run before numba compiles or loads any kernel; :mod:`cellshrink` calls it on import. It
sets numba's configuration in this process only, not the environment, so that a job submitted
from here (``sbatch`` exports the environment) still compiles for the node it runs on; processes
started by the sweep import :mod:`cellshrink` and set it again. Whoever sets ``NUMBA_CPU_NAME`` or
``NUMBA_CPU_FEATURES`` (for instance to share one cache across a cluster's node types) keeps
exactly what they set.
"""

from __future__ import annotations

import os
import platform
import warnings

NO_GATHER = "+prefer-no-gather"


def user_chose_target() -> bool:
    """True when ``NUMBA_CPU_NAME`` or ``NUMBA_CPU_FEATURES`` is set: numba's target is then the user's."""
    return bool(os.environ.get("NUMBA_CPU_NAME") or os.environ.get("NUMBA_CPU_FEATURES"))


def kernel_cpu_features() -> str | None:
    """The LLVM feature string the kernels are compiled with, or None to leave numba's own choice:
    the host's features plus :data:`NO_GATHER` on x86-64, unless the user chose the target."""
    if user_chose_target():
        return None
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return None
    import llvmlite.binding as llvm

    return llvm.get_host_cpu_features().flatten() + "," + NO_GATHER


def configure_numba() -> str | None:
    """Set numba's target features in this process to :func:`kernel_cpu_features`; returns the
    string set, or None if numba's own choice was left. If numba's compiler was already set up for
    another target (numba code ran before ``import cellshrink``), it cannot change: a RuntimeWarning
    says so."""
    features = kernel_cpu_features()
    if features is None:
        return None
    from numba.core import config

    if _compiler_features() not in (None, features):
        warnings.warn("cellshrink: numba compiled code before cellshrink was imported, so its kernels keep numba's "
                      "default target (with hardware gathers, slow on many Intel Xeons: docs/model.md D18); import "
                      "cellshrink first", RuntimeWarning, stacklevel=3)
        return None
    # numba re-reads its NUMBA_* environment before each compilation only when that environment
    # changed, so a value set here stays
    config.CPU_FEATURES = features
    return features


def _compiler_features() -> str | None:
    """The feature string of numba's CPU compiler if it has been set up in this process, else None
    (it is set up on the first compilation and then keeps its target)."""
    try:
        from numba.core.registry import cpu_target

        if "_toplevel_target_context" not in vars(cpu_target):
            return None
        return cpu_target.target_context.codegen()._tm_features
    except (ImportError, AttributeError):  # another numba layout: nothing to compare with
        return None
