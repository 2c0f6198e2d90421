#!/usr/bin/env python3
"""Convergence of the steady metrics (docs/verification.md, check 10.7): the default resolution against the
next finer one (wall subdivisions n -> n+1, fluid spacing following), and against Δt halved
(every CFL factor halved). Runs the fresh state and one dried state of apple for each case and
writes a JSON table plus relative differences; the figures go into docs/model.md.

  python scripts/convergence.py                          # cases: default, dt/2, finer
  python scripts/convergence.py --cases default,finer_wall --states 0.1   # a level-5 wall, level-4 fluid
  python scripts/convergence.py --cases default,dt_half --states 1.0
  python scripts/convergence.py --threads 2 --output convergence.json

The finer case (10 242 wall particles, ~48 000 fluid particles) costs about 16x the default
per state; run it on a free machine.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

KEYS = ("turgor_pa", "pressure_interior_pa", "fluid_mass_kg", "volume_m3", "surface_area_m2",
        "diameter_eq_m", "section_area_m2", "section_perimeter_m", "feret_m", "roundness", "sphericity")


def case_params(name: str, food: str):
    from cellshrink.params import ModelParams

    base = ModelParams.for_food(food)
    if name == "default":
        return base
    if name == "dt_half":
        n = base.numerics
        return base.replace(numerics={"cfl_acoustic": n.cfl_acoustic / 2, "cfl_viscous": n.cfl_viscous / 2,
                                      "cfl_force": n.cfl_force / 2, "cfl_spring": n.cfl_spring / 2,
                                      "cfl_contact": n.cfl_contact / 2},
                            steady={"max_steps": 2 * base.steady.max_steps})
    if name == "finer":
        # wall and fluid both one level finer (§10.7: "with the fluid spacing to match"); the bond
        # dashpot keeps its damping ratio, so γ follows the finer wall's particle mass by itself
        r = base.resolution
        return base.replace(resolution={"wall_subdivisions": r.wall_subdivisions + 1,
                                        "fluid_subdivisions": r.wall_subdivisions + 1},
                            steady={"max_steps": 4 * base.steady.max_steps})
    if name == "finer_wall":
        # the wall alone one level finer, the fluid at its default level (docs/model.md §3)
        return base.replace(resolution={"wall_subdivisions": base.resolution.wall_subdivisions + 1},
                            steady={"max_steps": 2 * base.steady.max_steps})
    if name == "slower_transfer":
        # the transfer-rate factor must not change the steady state (§7)
        return base.replace(drying={"transfer_acceleration": base.drying.transfer_acceleration / 2})
    raise ValueError(f"unknown case {name!r}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", default="default,dt_half,finer")
    ap.add_argument("--states", default="1.0,0.5")
    ap.add_argument("--food", default="apple")
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--output", type=Path, default=Path("convergence.json"))
    args = ap.parse_args()

    import numba

    numba.set_num_threads(min(args.threads, numba.config.NUMBA_NUM_THREADS))
    from cellshrink.engine import Progress, run_state

    report: dict = {"food": args.food, "cases": {}}
    if args.output.exists():
        report = json.loads(args.output.read_text())  # resume: keep finished cases
    for case in args.cases.split(","):
        for state in (float(s) for s in args.states.split(",")):
            key = f"{case}@{state:g}"
            if key in report["cases"]:
                continue
            t0 = time.perf_counter()
            def progress(sim, run, key=key):
                print(f"  {key}: step {sim.step_count} t {sim.t:.3e} s turgor {sim.turgor:.4e} Pa "
                      f"volume {sim.volume:.4e} m3", flush=True)

            result = run_state(case_params(case, args.food), state, callbacks=[Progress(progress, 2000)])
            row = {k: result.metrics[k] for k in KEYS}
            row.update(converged=result.converged, steps=result.stats["steps"], n_fluid=result.stats["n_fluid"],
                       n_wall=result.stats["n_wall"], dt_s=result.stats["dt_s"], wall_time_s=time.perf_counter() - t0)
            report["cases"][key] = row
            print(f"{key}: converged={row['converged']} steps={row['steps']} N={row['n_fluid'] + row['n_wall']} "
                  f"D={row['diameter_eq_m'] * 1e6:.3f} um turgor={row['turgor_pa']:.1f} Pa "
                  f"({row['wall_time_s']:.0f} s)", flush=True)
            tmp = args.output.with_name("." + args.output.name + ".tmp")
            tmp.write_text(json.dumps(report, indent=2))
            os.replace(tmp, args.output)

    # relative differences against the default case
    diffs = {}
    for key, row in report["cases"].items():
        case, state = key.split("@")
        ref = report["cases"].get(f"default@{state}")
        if case == "default" or ref is None:
            continue
        diffs[key] = {k: (row[k] - ref[k]) / ref[k] for k in KEYS if ref[k]}
        worst = max(diffs[key].items(), key=lambda kv: abs(kv[1]))
        print(f"{key} vs default: largest change {worst[0]} {100 * worst[1]:+.3f} %")
    report["relative_to_default"] = diffs
    tmp = args.output.with_name("." + args.output.name + ".tmp")
    tmp.write_text(json.dumps(report, indent=2))
    os.replace(tmp, args.output)
    return 0


if __name__ == "__main__":
    sys.exit(main())
