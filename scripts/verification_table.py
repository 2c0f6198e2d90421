#!/usr/bin/env python3
"""Run the whole-cell verification states of docs/verification.md (fresh apple, dried nominal 0.5
from its spherical estimate and from the fresh layout) and print the measured table in
Markdown, with the targets of the checks; writes the raw numbers to --output (JSON).

  python scripts/verification_table.py [--threads 2] [--output verification.json]

The same checks are asserted by ``pytest -m physics`` (tests/test_physics_cell.py).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--output", type=Path, default=Path("verification.json"))
    args = ap.parse_args()

    import numba

    numba.set_num_threads(min(args.threads, numba.config.NUMBA_NUM_THREADS))
    from cellshrink import theory
    from cellshrink.engine import run_state
    from cellshrink.params import ModelParams

    params = ModelParams.for_food("apple", numerics={"escape_check_every": 1})
    runs = {}
    if args.output.exists():
        runs = json.loads(args.output.read_text())
    for name, nominal, start in (("fresh", 1.0, None), ("dried", 0.5, None), ("dried_from_fresh", 0.5, "fresh")):
        if name in runs:
            continue
        r = run_state(params, nominal, start=start)
        runs[name] = {"metrics": r.metrics, "stats": {k: v for k, v in r.stats.items()}, "converged": r.converged}
        print(f"{name}: {r.status} in {r.stats['steps']} steps, {r.stats['wall_time_s']:.0f} s", flush=True)
        args.output.write_text(json.dumps(runs, indent=1, default=float))

    c, d = params.cell, params.derived
    lam = theory.solve_stretch_at_pressure(0.5 * c.turgor_fresh_pa, c.wall_shear_modulus_pa, c.wall_thickness_m,
                                           d.rest_radius)
    estimate = (lam / d.stretch_fresh) ** 3
    f, h, hf = (runs[k]["metrics"] for k in ("fresh", "dried", "dried_from_fresh"))
    rows = []

    def row(check, measured, target, ok):
        rows.append(f"| {check} | {measured} | {target} | {'yes' if ok else 'NO'} |")

    def rel(a, b):
        return (a - b) / b

    row("fresh: turgor (wall load) vs 200 kPa", f"{f['turgor_pa'] / 1e3:.2f} kPa ({100 * rel(f['turgor_pa'], 200e3):+.2f} %)",
        "± 2 %", abs(rel(f["turgor_pa"], 200e3)) < 0.02)
    row("fresh: equivalent diameter vs 150 µm", f"{f['diameter_eq_m'] * 1e6:.2f} µm ({100 * rel(f['diameter_eq_m'], 150e-6):+.2f} %)",
        "± 2 %", abs(rel(f["diameter_eq_m"], 150e-6)) < 0.02)
    for name, m in (("fresh", f), ("dried 0.5", h)):
        row(f"{name}: wall load vs wall law P(λ), λ from the volume",
            f"{100 * rel(m['turgor_pa'], m['wall_law_pa']):+.2f} %", "± 1 %", abs(rel(m["turgor_pa"], m["wall_law_pa"])) < 0.01)
        row(f"{name}: interior SPH pressure vs wall load",
            f"{100 * rel(m['pressure_interior_pa'], m['turgor_pa']):+.2f} %", "± 5 %",
            abs(rel(m["pressure_interior_pa"], m["turgor_pa"])) < 0.05)
        row(f"{name}: interior pressure spread (rel. std; max−min)",
            f"{100 * m['pressure_interior_std']:.2f} %; {100 * m['pressure_interior_spread']:.1f} %", "< 5 % (std)",
            m["pressure_interior_std"] < 0.05)
        row(f"{name}: wall elastic load vs contact load (force balance)",
            f"{100 * rel(m['wall_elastic_load_pa'], m['turgor_pa']):+.2f} %", "± 3 %",
            abs(rel(m["wall_elastic_load_pa"], m["turgor_pa"])) < 0.03)
    ratio = h["fluid_mass_kg"] / f["fluid_mass_kg"]
    row("dried 0.5: measured X/X0 vs spherical estimate", f"{ratio:.4f} vs {estimate:.4f}", "± 0.02",
        abs(ratio - estimate) < 0.02)
    row("dried 0.5: turgor vs 100 kPa", f"{100 * rel(h['turgor_pa'], 100e3):+.2f} %", "± 2 %",
        abs(rel(h["turgor_pa"], 100e3)) < 0.02)
    worst = max(abs(rel(h[k], hf[k])) for k in ("fluid_mass_kg", "volume_m3", "section_area_m2", "diameter_eq_m"))
    row("dried 0.5 from the fresh layout vs from the estimate (mass, V, section area, D)",
        f"largest difference {100 * worst:.2f} %", "< 1 %", worst < 0.01)
    for name in ("fresh", "dried", "dried_from_fresh"):
        m = runs[name]["metrics"]
        err = abs(m["mass_delivered_kg"] - (m["fluid_mass_kg"] - m["mass_initial_kg"])) / m["fluid_mass_kg"]
        row(f"{name}: mass bookkeeping (delivered vs Σm change)", f"{err:.1e} relative", "exact (1e-9)", err < 1e-9)
    for name in ("fresh", "dried", "dried_from_fresh"):
        s = runs[name]["stats"]
        row(f"{name}: converged; no fluid outside the wall at any step",
            f"{s['status']} in {s['steps']} steps ({s['sim_time_s'] * 1e6:.0f} µs simulated)", "converged, 0 outside",
            runs[name]["converged"])
    print("| check | measured | target | pass |\n|---|---|---|---|")
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
