#!/usr/bin/env python3
"""Follow the wall of a slow-route state (drying.below_rest = descent) through its first steps with
the fluid inside: the buckled-wall measures (cellshrink.metrics.dimples) of the wall as laid out and
after a list of steps, one line each -- how fast the fluid changes the descended wall's dimple, how
rough it makes the wall (τ, the outer-sphere fit's tolerance) and the load the fluid puts on it (the
turgor: the net outward contact and ambient load per area, docs/model.md §7).

  python scripts/slow_route_transient.py --food apple --nominal 0.1 [--kappa-factor 40] [--steps 8000]
         [--settle 3] [--set contact.descent_design=as]

--settle sets drying.descent_settle, the breathing periods the wall is held in place after the layout
while the fluid settles (0: released at once).
"""

from __future__ import annotations

import argparse
import sys
import time


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--food", default="apple", choices=("apple", "carrot", "grape"))
    ap.add_argument("--nominal", type=float, default=0.1)
    ap.add_argument("--level", type=int, default=4)
    ap.add_argument("--kappa-factor", type=float, default=1.0)
    ap.add_argument("--steps", type=int, default=8000)
    ap.add_argument("--settle", type=float, default=None, help="drying.descent_settle (T_b)")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="any other parameter, as `cellshrink run --set` takes it (repeatable)")
    args = ap.parse_args()

    from cellshrink.config import apply_overrides
    from cellshrink.engine import density_hooks, new_state, step
    from cellshrink.metrics.dimples import measure_dimples
    from cellshrink.params import ModelParams
    from cellshrink.verify.mirror import bending_factor_override

    sections: dict[str, dict] = {
        "wall": bending_factor_override(args.food, args.kappa_factor),
        "resolution": {"wall_subdivisions": args.level},
        "drying": {"below_rest": "descent", **({} if args.settle is None else {"descent_settle": args.settle})}}
    p = ModelParams.for_food(args.food, **apply_overrides(sections, args.set))
    t0 = time.perf_counter()
    s = new_state(p, args.nominal)
    n_wall = int(s.mesh.triangles.max()) + 1
    print(f"{args.food} {args.nominal:g} level {args.level}, κ × {args.kappa_factor:g}: laid out in "
          f"{time.perf_counter() - t0:.0f} s; the wall held for the first {s.wall_held_until / s.dt:.0f} steps "
          f"({s.wall_held_until * 1e6:.1f} µs)")
    print("| step | held | τ/R | dimples | deepest/R | inverted share | turgor (kPa) |")
    print("|---|---|---|---|---|---|---|")

    def report(k: int) -> None:
        b = measure_dimples(s.x[-n_wall:], s.mesh.triangles)
        held = "yes" if s.t < s.wall_held_until else "no"
        print(f"| {k} | {held} | {b.tolerance / b.radius:.4f} | {b.dimples} | {b.inversion_depth / b.radius:.3f} | "
              f"{b.inverted_share:.3f} | {s.turgor / 1e3:.2f} |", flush=True)

    report(0)
    hooks = density_hooks(s)
    marks = {50, 100, 200, 400, 800} | set(range(1000, args.steps + 1, 1000))
    for k in range(1, args.steps + 1):
        step(s, hooks)
        if k in marks:
            report(k)
    return 0


if __name__ == "__main__":
    sys.exit(main())
