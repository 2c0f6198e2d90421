"""The kernels are compiled without hardware gathers on x86-64 (docs/model.md D18), and a user's own
choice of numba target is kept."""

from __future__ import annotations

import os
import platform
import subprocess
import sys

import pytest

from cellshrink import compilation

X86 = platform.machine().lower() in ("x86_64", "amd64")


def test_user_target_is_kept(monkeypatch):
    monkeypatch.setenv("NUMBA_CPU_NAME", "generic")
    assert compilation.kernel_cpu_features() is None
    monkeypatch.delenv("NUMBA_CPU_NAME")
    monkeypatch.setenv("NUMBA_CPU_FEATURES", "+avx2")
    assert compilation.kernel_cpu_features() is None


@pytest.mark.skipif(not X86, reason="the prefer-no-gather tuning exists on x86-64 only")
def test_features_are_the_host_ones_plus_no_gather(monkeypatch):
    import llvmlite.binding as llvm

    monkeypatch.delenv("NUMBA_CPU_NAME", raising=False)
    monkeypatch.delenv("NUMBA_CPU_FEATURES", raising=False)
    features = compilation.kernel_cpu_features()
    assert features == llvm.get_host_cpu_features().flatten() + ",+prefer-no-gather"


_ASM = """
import numpy as np
import numba.core.config as config
from cellshrink.physics.fluid import shepard_density
n = 64
x = np.random.default_rng(1).random((n, 3))
start = np.arange(0, 8 * n + 1, 8, dtype=np.int64)
nbr = np.arange(8 * n, dtype=np.int64) % n
out = np.empty(n)
shepard_density(x, np.ones(n), np.ones(n), n, start, nbr, start[1:].copy(), 0.3, 0, out)
asm = shepard_density.inspect_asm(shepard_density.signatures[0])
print(config.CPU_FEATURES.endswith("+prefer-no-gather"), "gather" in asm, "sqrtpd" in asm)
"""


@pytest.mark.skipif(not X86, reason="the prefer-no-gather tuning exists on x86-64 only")
def test_pair_loop_is_vectorised_without_hardware_gathers(tmp_path):
    """Compiled afresh (its own cache folder): the Shepard pass's vector loop (packed square roots,
    D17) loads its neighbours without the gather instruction."""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES")}
    env.update(NUMBA_CACHE_DIR=str(tmp_path), NUMBA_NUM_THREADS="1")
    done = subprocess.run([sys.executable, "-c", _ASM], capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["True", "False", "True"]


_PAIR_ASM = """
import numpy as np
import numba.core.config as config
from cellshrink.physics.coupling import ContactLaw
from cellshrink.physics.fluid import FluidLaw
from cellshrink.physics.interactions import PairForces, PressureTerms, continuity_rates, pair_forces
from cellshrink.physics.neighbours import neighbour_list
from cellshrink.physics.self_contact import SelfContactLaw
n_f, n_w = 64, 16
n = n_f + n_w
rng = np.random.default_rng(1)
x, v = rng.random((n, 3)), rng.random((n, 3))
start = np.arange(0, 8 * n + 1, 8, dtype=np.int64)
nbr = np.sort(((np.arange(8 * n, dtype=np.int64) * 7) % n).reshape(n, 8), axis=1).ravel()
nl = neighbour_list(start, nbr, n_f)
fluid = FluidLaw(0.3, 0, 1e-3, 0.3 / 1.3, 0.0, True)
continuity_rates(x, v, np.ones(n), np.full(n, 1000.0), n_f, nl, fluid, np.zeros(n))
pair_forces(x, v, np.ones(n), n_f, nl, fluid, PressureTerms(np.zeros(n_f), np.ones(n_f), np.zeros(n_f)),
            ContactLaw(0.01, 0.02, 1.0, 0.5), SelfContactLaw(0.0, 0.0, np.zeros(n_w + 1, np.int64), np.zeros(0, np.int64)),
            PairForces(np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n), np.zeros((n_w, 3))))
c = continuity_rates.inspect_asm(continuity_rates.signatures[0])
f = pair_forces.inspect_asm(pair_forces.signatures[0])
print(config.CPU_FEATURES.endswith("+prefer-no-gather"), "gather" in c + f, "sqrtpd" in c, "divpd" in f)
"""


@pytest.mark.skipif(not X86, reason="the prefer-no-gather tuning exists on x86-64 only")
def test_pair_passes_are_vectorised_with_grouped_arguments(tmp_path):
    """The continuity and force passes take their arrays in named tuples and still compile their
    fluid loops to vector code (D17) without hardware gathers: packed square roots of the distances
    in the continuity pass, packed divisions of the viscous term in the force pass."""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES")}
    env.update(NUMBA_CACHE_DIR=str(tmp_path), NUMBA_NUM_THREADS="1")
    done = subprocess.run([sys.executable, "-c", _PAIR_ASM], capture_output=True, text=True, env=env, timeout=600)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["True", "False", "True", "True"]


_LATE = """
import warnings
import numba
@numba.njit
def one(x):
    return x + 1
one(1)
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    import cellshrink
import numba.core.config as config
print(len([w for w in caught if "import cellshrink first" in str(w.message)]), config.CPU_FEATURES is None)
"""


@pytest.mark.skipif(not X86, reason="the prefer-no-gather tuning exists on x86-64 only")
def test_warns_when_numba_compiled_before_the_import():
    """numba's compiler keeps the target it was set up with: imported after other numba code ran,
    cellshrink says so instead of silently running with the gathers."""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES")}
    done = subprocess.run([sys.executable, "-c", _LATE], capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["1", "True"]


def test_benchmark_records_the_kernel_target(monkeypatch):
    """The benchmark's JSON says what the figures were measured on, the kernels' target included."""
    import importlib.util

    import llvmlite.binding as llvm

    from clitools import ROOT

    spec = importlib.util.spec_from_file_location("benchmark_script", ROOT / "scripts" / "benchmark.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    monkeypatch.delenv("NUMBA_CPU_NAME", raising=False)
    monkeypatch.delenv("NUMBA_CPU_FEATURES", raising=False)
    info = bench.machine()
    assert info["llvm_cpu"] == llvm.get_host_cpu_name()
    assert info["kernel_target"] == ("host features +prefer-no-gather" if X86 else "host features")
    monkeypatch.setenv("NUMBA_CPU_NAME", "generic")
    assert bench.machine()["kernel_target"] == "NUMBA_CPU_NAME/NUMBA_CPU_FEATURES as set by the user"
