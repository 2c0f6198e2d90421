"""Follow the fluid of a slow-route state (drying.below_rest = descent) step by step and count what
leaves the wall: at a list of steps, the fluid particles outside the wall mesh and the smallest
distances of the fluid to the wall's surface (its triangles). With --follow, the first particle to
leave is followed back over the last 600 steps (every 5: its distance to the surface, to its three
nearest wall particles and to its three nearest fluid particles) and located on the wall (its radius
against the sphere through the outer wall, its angle from the dimple's axis) and its count of fluid
neighbours within 1.5 Δ at the layout (the histogram of those counts is printed first).

  python scripts/slow_route_containment.py --food carrot --nominal 0.1 [--steps 14000] [--follow]
         [--set drying.descent_settle_contact=1] [--set resolution.layout_min_neighbours=0]

docs/verification.md ("With the fluid", the deep cups) quotes its output.
"""

from __future__ import annotations

import argparse
import sys
from collections import deque

import numpy as np

MARKS = (20, 50, 100, 200, 500, 1000, 2000, 3000, 5000, 8000, 12000, 16000, 20000)


def surface_distances(s, n_wall):
    from cellshrink.physics.containment import surface_offsets

    wall = np.ascontiguousarray(s.x[-n_wall:])
    return np.linalg.norm(surface_offsets(np.ascontiguousarray(s.x[:-n_wall]), wall, s.mesh.triangles), axis=1)


def report(k, s, n_wall):
    from cellshrink.engine.callbacks import fluid_outside

    d = np.sort(surface_distances(s, n_wall))
    out = fluid_outside(s)
    print(f"step {k}: {out.size} outside; nearest to the surface (µm) {np.round(d[:5] * 1e6, 3)}; "
          f"{int((d < 0.5e-6).sum())} within 0.5 µm; turgor {s.turgor / 1e3:.2f} kPa; "
          f"held {'yes' if s.t < s.wall_held_until else 'no'}", flush=True)
    return out


def layout_neighbours(s, n_wall):
    """Per fluid particle as laid out, the other fluid particles within 1.5 Δ (Δ = (m/ρ)^(1/3), the
    layout's spacing); prints how many have few and how many resolution.layout_min_neighbours = 5
    would drop."""
    from cellshrink.engine.layout import without_isolated_points
    from cellshrink.physics.neighbours import build_neighbour_list

    fluid = np.ascontiguousarray(s.x[:-n_wall])
    radius = 1.5 * float(np.cbrt(s.m[0] / s.rho[0]))
    start, _, _ = build_neighbour_list(fluid, np.zeros(fluid.shape[0], np.uint8), radius, radius)
    counts = np.diff(start)
    dropped = fluid.shape[0] - without_isolated_points(fluid, radius, 5).shape[0]
    print(f"layout: {fluid.shape[0]} fluid points, others within 1.5 Δ {np.bincount(counts)[:16].tolist()} "
          f"(count 0, 1, ...); layout_min_neighbours = 5 would drop {dropped}", flush=True)
    return counts


def locate(frames, i, n_wall, triangles):
    """The escaping particle i over the kept frames, then where it is on the wall."""
    from cellshrink.metrics.dimples import outer_sphere
    from cellshrink.physics.containment import surface_offsets

    for k, x in frames:
        w = np.ascontiguousarray(x[-n_wall:])
        d = np.linalg.norm(surface_offsets(x[i:i + 1].copy(), w, triangles)[0])
        dw = np.sort(np.linalg.norm(w - x[i], axis=1))[:3]
        df = np.sort(np.linalg.norm(x[:-n_wall] - x[i], axis=1))[1:4]
        print(f"  step {k}: surface {d * 1e6:.3f} µm, wall particles {np.round(dw * 1e6, 2)} µm, "
              f"fluid {np.round(df * 1e6, 2)} µm")
    x = frames[-1][1]
    w = np.ascontiguousarray(x[-n_wall:])
    c, radius, _ = outer_sphere(w)
    r = np.linalg.norm(w - c, axis=1) / radius
    axis = -(w[r > 0.97] - c).mean(axis=0)  # the dimple's pole: away from what is left of the sphere
    axis /= np.linalg.norm(axis)
    v = x[i] - c
    near = np.argsort(np.linalg.norm(w - x[i], axis=1))[:12]
    print(f"  at {np.linalg.norm(v) / radius:.3f} R from the centre, "
          f"{np.degrees(np.arccos(v @ axis / np.linalg.norm(v))):.1f}° from the dimple's axis; its 12 nearest "
          f"wall particles at {r[near].min():.3f}–{r[near].max():.3f} R")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--food", default="carrot", choices=("apple", "carrot", "grape"))
    ap.add_argument("--nominal", type=float, default=0.1)
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--follow", action="store_true", help="follow the first particle to leave")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    args = ap.parse_args()

    from cellshrink.config import apply_overrides
    from cellshrink.engine import density_hooks, new_state, step
    from cellshrink.engine.callbacks import fluid_outside
    from cellshrink.params import ModelParams

    p = ModelParams.for_food(args.food, **apply_overrides({"drying": {"below_rest": "descent"}}, args.set))
    s = new_state(p, args.nominal)
    n_wall = s.n_wall
    print(f"{args.food} {args.nominal:g}: {s.n_fluid} fluid particles, the wall held to "
          f"t = {s.wall_held_until * 1e6:.2f} µs", flush=True)
    report(0, s, n_wall)
    counts = layout_neighbours(s, n_wall)
    hooks = density_hooks(s)
    frames: deque = deque(maxlen=120)
    for k in range(1, args.steps + 1):
        step(s, hooks)
        if args.follow and k % 5 == 0:
            frames.append((k, s.x.copy()))
        if k in MARKS or (args.follow and k % 100 == 0):
            out = report(k, s, n_wall) if k in MARKS else fluid_outside(s)
            if args.follow and out.size:
                print(f"particle {int(out[0])} outside by step {k} (at the layout {int(counts[out[0]])} other fluid "
                      f"points within 1.5 Δ); the last {len(frames) * 5} steps:")
                locate(list(frames), int(out[0]), n_wall, s.mesh.triangles)
                return 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
