#!/usr/bin/env python3
"""Benchmark the cell engine: particle-steps/s, pair evaluations/s, Δt and its limiter, and the
time to steady state of a fresh apple cell, at several resolutions and numba thread counts.

Each case runs in its own process (numba's thread count is fixed per process) and prints one
JSON line; the collected table is written to --output (default benchmark.json).

  python scripts/benchmark.py                       # 3 resolutions x 1 and 2 threads, 300 steps each
  python scripts/benchmark.py --steady              # also time the level-4 and level-5 states to steady state
  python scripts/benchmark.py --cases 4:1 --steps 500
  python scripts/benchmark.py --cases 4:1:0.1,4:2:0.1 --steady   # the buckled state X/X0 = 0.1

A case is SUBDIVISIONS:THREADS[:NOMINAL]; NOMINAL (default 1.0, the fresh state) is the state's
X/X0, started from its spherical estimate as a sweep does. Each case reports the fastest of
--repeat windows and their spread (slowest over fastest − 1).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

# SUBDIVISIONS:THREADS; the fluid spacing follows the wall up to level 4 (resolution.fluid_subdivisions)
DEFAULT_CASES = ["3:1", "3:2", "4:1", "4:2", "5:1", "5:2"]


def run_case(subdivisions: int, threads: int, steps: int, warmup: int, repeat: int, steady: bool,
             fluid_spacing_factor: float | None, nominal: float = 1.0) -> dict:
    """Time ``steps`` steps of a fresh apple cell after ``warmup`` steps, in this process. The first
    few hundred steps from the layout are a transient (the pressure builds up, the list is
    rebuilt often) and are not what a run to steady state spends most of its steps on."""
    import numba

    numba.set_num_threads(threads)
    from cellshrink.engine import density_hooks, new_state, run_state, step
    from cellshrink.params import ModelParams

    resolution = {"wall_subdivisions": subdivisions}
    if fluid_spacing_factor:
        resolution["fluid_spacing_factor"] = fluid_spacing_factor
    params = ModelParams.for_food("apple", resolution=resolution)
    sim = new_state(params, nominal)
    hooks = density_hooks(sim)
    for _ in range(warmup):  # JIT compile, warm caches, leave the start-up transient
        step(sim, hooks)
    n = sim.x.shape[0]
    # ``repeat`` consecutive windows of ``steps`` steps; the fastest one is reported (the machine
    # may be shared: a slower window measures the neighbours, not the code), all are recorded
    windows = []
    for _ in range(repeat):
        pairs0, rebuilds0 = sim.pair_evaluations, sim.rebuilds
        t0 = time.perf_counter()
        for _ in range(steps):
            step(sim, hooks)
        windows.append((time.perf_counter() - t0, sim.pair_evaluations - pairs0, sim.rebuilds - rebuilds0))
    wall, pairs, rebuilds = min(windows)
    out = {
        "wall_subdivisions": subdivisions,
        "threads": threads,
        "nominal": nominal,
        "n_fluid": sim.n_fluid,
        "n_wall": sim.n_wall,
        "n_particles": n,
        "steps": steps,
        "warmup_steps": warmup,
        "wall_time_s": wall,
        "time_per_step_s": wall / steps,
        "particle_steps_per_s": n * steps / wall,
        "particle_steps_per_s_per_thread": n * steps / wall / threads,
        "window_wall_times_s": [w[0] for w in windows],
        "window_spread": max(w[0] for w in windows) / wall - 1.0,
        "pair_evaluations_per_s": pairs / wall,
        "mean_neighbours": float(sim.neighbours.list.start[-1]) / n,
        "rebuilds_per_100_steps": 100.0 * rebuilds / steps,
        "dt_s": sim.dt,
        "dt_limiter": sim.limiter,
    }
    if steady:
        result = run_state(params, nominal)
        out.update(steady_converged=result.converged, steady_steps=result.stats["steps"],
                   steady_rebuilds=result.stats["rebuilds"],
                   steady_sim_time_s=result.stats["sim_time_s"], steady_wall_time_s=result.stats["wall_time_s"],
                   steady_particle_steps_per_s=result.stats["particle_steps_per_s"],
                   steady_turgor_pa=float(result.metrics["turgor_pa"]))
    return out


def machine() -> dict:
    """What the figures were measured on: CPU model and the target numba compiled the kernels for."""
    import llvmlite.binding as llvm
    import numba

    from cellshrink.compilation import NO_GATHER, kernel_cpu_features, user_chose_target

    model = ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            model = next((line.split(":", 1)[1].strip() for line in fh if line.startswith("model name")), "")
    except OSError:
        pass
    if user_chose_target():
        target = "NUMBA_CPU_NAME/NUMBA_CPU_FEATURES as set by the user"
    else:
        target = f"host features {NO_GATHER}" if kernel_cpu_features() else "host features"
    return {"cpus": os.cpu_count(), "cpu_model": model or platform.processor(), "llvm_cpu": llvm.get_host_cpu_name(),
            "kernel_target": target, "numba": numba.__version__, "platform": platform.platform(),
            "python": platform.python_version()}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", default=",".join(DEFAULT_CASES),
                    help="comma list of SUBDIVISIONS:THREADS[:NOMINAL] (default %(default)s)")
    ap.add_argument("--steps", type=int, default=300, help="timed steps per case")
    ap.add_argument("--warmup", type=int, default=500, help="untimed steps before the timed ones")
    ap.add_argument("--repeat", type=int, default=3, help="timed windows per case; the fastest is reported")
    ap.add_argument("--steady", action="store_true",
                    help="also run each case with subdivisions 4 or 5 to steady state")
    ap.add_argument("--output", type=Path, default=Path("benchmark.json"))
    ap.add_argument("--one", help=argparse.SUPPRESS)  # internal: run a single case in this process
    ap.add_argument("--fluid-spacing-factor", type=float, default=None)
    args = ap.parse_args()

    if args.one:
        sub, thr, steady, nominal = args.one.split(":")
        print(json.dumps(run_case(int(sub), int(thr), args.steps, args.warmup, args.repeat, steady == "1",
                                  args.fluid_spacing_factor, float(nominal))))
        return 0

    rows = []
    for case in args.cases.split(","):
        parts = case.split(":")
        sub, thr = int(parts[0]), int(parts[1])
        nominal = float(parts[2]) if len(parts) > 2 else 1.0
        steady = "1" if (args.steady and sub in (4, 5)) else "0"
        cmd = [sys.executable, __file__, "--one", f"{sub}:{thr}:{steady}:{nominal}", "--steps", str(args.steps),
               "--warmup", str(args.warmup), "--repeat", str(args.repeat)]
        if args.fluid_spacing_factor:
            cmd += ["--fluid-spacing-factor", str(args.fluid_spacing_factor)]
        env = dict(os.environ, NUMBA_NUM_THREADS=str(max(thr, 1)))
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
        if proc.returncode != 0:
            print(proc.stderr, file=sys.stderr)
            return proc.returncode
        row = json.loads(proc.stdout.strip().splitlines()[-1])
        rows.append(row)
        line = (f"n={row['wall_subdivisions']} X_n={row['nominal']:g} N={row['n_particles']:>6} "
                f"threads={row['threads']} "
                f"{row['particle_steps_per_s'] / 1e6:.3f} M particle-steps/s "
                f"({row['particle_steps_per_s_per_thread'] / 1e6:.3f} M/thread), "
                f"{row['pair_evaluations_per_s'] / 1e6:.1f} M pairs/s, {row['time_per_step_s'] * 1e3:.2f} ms/step, "
                f"neighbours {row['mean_neighbours']:.1f}, dt {row['dt_s']:.3g} s [{row['dt_limiter']}], "
                f"spread of {args.repeat} windows {100 * row['window_spread']:.1f} %")
        if "steady_wall_time_s" in row:
            line += (f"; steady state {'converged' if row['steady_converged'] else 'NOT converged'} in "
                     f"{row['steady_steps']} steps, {row['steady_wall_time_s']:.0f} s wall, "
                     f"{row['steady_particle_steps_per_s'] / 1e6:.3f} M particle-steps/s over the run, "
                     f"turgor {row['steady_turgor_pa'] / 1e3:.2f} kPa")
        print(line, flush=True)

    # cost per step against particle count (linear scaling check)
    by_threads: dict[int, list] = {}
    for r in rows:
        if r["nominal"] == 1.0:  # scaling of the fresh state only
            by_threads.setdefault(r["threads"], []).append(r)
    scaling = {}
    for thr, rs in by_threads.items():
        rs.sort(key=lambda r: r["n_particles"])
        for a, b in zip(rs, rs[1:]):
            ratio_t = b["time_per_step_s"] / a["time_per_step_s"]
            ratio_n = b["n_particles"] / a["n_particles"]
            scaling[f"{thr}t:{a['n_particles']}->{b['n_particles']}"] = {
                "time_ratio": ratio_t, "particle_ratio": ratio_n, "cost_per_particle_ratio": ratio_t / ratio_n}
            print(f"threads={thr}: N {a['n_particles']} -> {b['n_particles']} (x{ratio_n:.2f}): step time "
                  f"x{ratio_t:.2f}, cost per particle-step x{ratio_t / ratio_n:.2f}")
    report = {"machine": machine(), "cases": rows, "scaling": scaling}
    tmp = args.output.with_name("." + args.output.name + ".tmp")
    tmp.write_text(json.dumps(report, indent=2))
    os.replace(tmp, args.output)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
