"""Fingerprint what the code computes, to check that a restructuring moves nothing.

Records, for a fixed set of short runs and configs, the exact bits of what the engine and the
planner produce, so that the same command after a change says "identical" or lists what moved:

- the apple fresh state (1.0), the buckled apple state (0.1, ambient pressure, self-contact,
  imperfection), an apple state in turgor mode (0.5) and the buckled carrot state (0.1), each run
  ``--steps`` steps (default 400) from its layout: the sha256 of the final positions, velocities,
  masses and densities, and every metric and run statistic but the timings, as exact hex floats;
- ``cellshrink validate --json`` and ``cellshrink list --json`` of every shipped config (and of apple
  in turgor mode and on the drying path), as sha256 of their text.

    python scripts/fingerprint.py --out before.json          # record
    python scripts/fingerprint.py --compare before.json      # exit 1 and list what moved

Results are bitwise only on the same CPU type and thread count (the kernels are compiled for the
host); the file records the CPU it was made on and ``--compare`` refuses another one.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this checkout's package, not an installed one

RUNS = (  # (name, food, nominal, config sections)
    ("apple_1.0", "apple", 1.0, {}),
    ("apple_0.1", "apple", 0.1, {}),
    ("apple_0.5_turgor", "apple", 0.5, {"drying": {"mode": "turgor"}}),
    ("carrot_0.1", "carrot", 0.1, {}),
)
TIMING = {"wall_time_s", "particle_steps_per_s", "pair_evaluations_per_s", "threads"}
COMMANDS = tuple((cmd, config, ()) for config in ("apple", "carrot", "grape", "smoke") for cmd in ("validate", "list")) + (
    ("validate", "apple", ("drying.mode=turgor",)),
    ("validate", "apple", ("drying.start=path_below_rest",)),
    ("list", "apple", ("drying.start=path_below_rest",)),
)


def exact(value):
    """A JSON value that keeps every bit of a float (hex), recursively."""
    if isinstance(value, float):
        return value.hex()
    if isinstance(value, dict):
        return {k: exact(v) for k, v in sorted(value.items())}
    if isinstance(value, (list, tuple)):
        return [exact(v) for v in value]
    if hasattr(value, "item"):
        return exact(value.item())
    return value


def digest(array) -> str:
    import numpy as np

    a = np.ascontiguousarray(array)
    return hashlib.sha256(a.dtype.str.encode() + str(a.shape).encode() + a.tobytes()).hexdigest()


def run_fingerprints(steps: int) -> dict:
    import numba

    from cellshrink.engine import run_state
    from cellshrink.params import ModelParams

    numba.set_num_threads(1)
    out = {}
    for name, food, nominal, sections in RUNS:
        params = ModelParams.for_food(food, **sections)
        result = run_state(params, nominal, max_steps=steps)
        f = result.final
        out[name] = {
            "arrays": {k: digest(getattr(f, k)) for k in ("positions", "velocities", "masses", "densities", "pressures")},
            "metrics": exact(result.metrics),
            "stats": exact({k: v for k, v in result.stats.items() if k not in TIMING}),
        }
        print(f"{name}: {result.stats['steps']} steps", file=sys.stderr)
    return out


def command_fingerprints() -> dict:
    out = {}
    for cmd, config, sets in COMMANDS:
        args = [sys.executable, "-m", "cellshrink.cli", cmd, f"configs/{config}.toml", "--json"]
        for s in sets:
            args += ["--set", s]
        done = subprocess.run(args, cwd=ROOT, capture_output=True, text=True)
        key = " ".join([cmd, config, *sets])
        out[key] = {"exit": done.returncode, "sha256": hashlib.sha256(done.stdout.encode()).hexdigest(),
                    "text": done.stdout}
    return out


def host_cpu() -> str:
    import llvmlite.binding as llvm

    return llvm.get_host_cpu_name()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = ap.add_mutually_exclusive_group(required=True)
    group.add_argument("--out", type=Path, help="write the fingerprint here")
    group.add_argument("--compare", type=Path, help="compare with a recorded fingerprint")
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--commands-only", action="store_true", help="only the validate/list outputs (seconds)")
    args = ap.parse_args()
    data = {"cpu": host_cpu(), "steps": args.steps, "commands": command_fingerprints()}
    if not args.commands_only:
        data["runs"] = run_fingerprints(args.steps)
    if args.out:
        args.out.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
        print(f"wrote {args.out}")
        return 0
    ref = json.loads(args.compare.read_text())
    if ref["cpu"] != data["cpu"] or ref["steps"] != data["steps"]:
        print(f"{args.compare}: made on {ref['cpu']} with {ref['steps']} steps; this is {data['cpu']}, "
              f"{data['steps']} steps: not comparable bit for bit", file=sys.stderr)
        return 2
    moved = []
    for key, value in ref["commands"].items():
        if data["commands"].get(key, {}).get("sha256") != value["sha256"]:
            moved.append(f"command {key}: output differs")
    for name, value in ref.get("runs", {}).items() if not args.commands_only else ():
        mine = data["runs"].get(name, {})
        for part in ("arrays", "metrics", "stats"):
            for k, v in value[part].items():
                if mine.get(part, {}).get(k) != v:
                    moved.append(f"run {name} {part}.{k}: {mine.get(part, {}).get(k)!r} != {v!r}")
    for line in moved:
        print(line)
    print("identical" if not moved else f"{len(moved)} differences")
    return 1 if moved else 0


if __name__ == "__main__":
    sys.exit(main())
