#!/usr/bin/env python3
"""Print the numbers of finished sweeps as Markdown tables, one per run folder (docs/validation.md).

  python scripts/sweep_table.py runs/apple runs/carrot runs/grape [--json table.json]

Per state: nominal and measured X/X0, the turgor (wall load) and the wall law at the mean bond
stretch, the interior pressure and its spread, sphericity, the normalised section area,
surface area and diameter, circularity (4πA/P²), solidity, section loops, wall particles in
self-contact, whether r0 followed the wall, steps and wall time. Read from each state's
result.json (the run folder's own files; nothing is recomputed).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cellshrink.io.results import read_result  # noqa: E402
from cellshrink.io.run_folder import RESULT_JSON, STATES_DIR  # noqa: E402

HEADER = ("X_n", "X/X0", "turgor kPa", "wall law kPa", "interior kPa", "spread", "sphericity",
          "A_sec/A0", "A_surf/A0", "D/D0", "circularity", "solidity", "loops", "self-contact",
          "r0 follows", "steps", "wall s", "status")


def _states(run: Path) -> list[dict]:
    out = []
    for path in sorted((run / STATES_DIR).glob(f"*/{RESULT_JSON}")):
        data = read_result(path)
        if data is not None:
            out.append(data)
    return out


def _row(r: dict, fresh: dict | None) -> dict:
    m, st = r["metrics"], r["stats"]
    f = fresh["metrics"] if fresh else {}

    def norm(key, power=1.0):
        return m[key] / f[key] if f.get(key) else math.nan

    return {
        "X_n": r["state_nominal"], "X/X0": norm("fluid_mass_kg"), "turgor kPa": m["turgor_pa"] / 1e3,
        "wall law kPa": m.get("wall_law_bonds_pa", math.nan) / 1e3,
        "interior kPa": m["pressure_interior_pa"] / 1e3, "spread": m.get("pressure_interior_std", math.nan),
        "sphericity": m["sphericity"], "A_sec/A0": norm("section_area_m2"), "A_surf/A0": norm("surface_area_m2"),
        "D/D0": norm("diameter_eq_m"), "circularity": m["roundness"], "solidity": m.get("section_solidity", math.nan),
        "loops": m.get("section_loops", math.nan), "self-contact": m.get("self_contact_pairs", math.nan),
        "r0 follows": m.get("r0_follows_wall", ""), "steps": st["steps"], "wall s": st["wall_time_s"],
        "status": r["status"],
    }


def _cell(v) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "–"
        return f"{v:.4g}" if abs(v) < 1e4 else f"{v:.0f}"
    return str(v)


def table(run: Path) -> tuple[str, list[dict]]:
    states = _states(run)
    fresh = next((r for r in states if r["state_nominal"] == 1.0), None)
    rows = [_row(r, fresh) for r in states]
    lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    lines += ["| " + " | ".join(f"{row[h]:.5f}" if h == "X/X0" else _cell(row[h]) for h in HEADER) + " |"
              for row in rows]
    total = sum(row["wall s"] for row in rows)
    lines.append(f"\n{len(rows)} states, {total:.0f} s of state wall time in all.")
    return "\n".join(lines), rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--json", type=Path, default=None, help="also write the rows as JSON")
    args = ap.parse_args()
    everything = {}
    for run in args.runs:
        text, rows = table(run)
        print(f"### {run.name}\n\n{text}\n")
        everything[str(run)] = rows
    if args.json:
        args.json.write_text(json.dumps(everything, indent=1, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
