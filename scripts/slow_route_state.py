#!/usr/bin/env python3
"""Run one dried state by the slow route (drying.below_rest = descent, docs/model.md §13) and print
its buckled-wall measures beside the isometric law; writes the metrics, run statistics and final
particles to --output (.json and .npz), and the final wall as scripts/mirror_sections.py reads it
(.wall.npz).

  python scripts/slow_route_state.py --food apple --nominal 0.1 [--level 4] [--fluid-level 4] [--kappa-factor 40 |
         --bending-floor 1] [--descent-layer 0.36] [--set contact.design_pressure=ambient]
         [--output slow_apple_0.1]

--kappa-factor multiplies κ = G T0³/3; --bending-floor sets wall.bending_floor (ℓ in rest bonds).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--food", default="apple", choices=("apple", "carrot", "grape"))
    ap.add_argument("--nominal", type=float, default=0.1)
    ap.add_argument("--level", type=int, default=4)
    ap.add_argument("--fluid-level", type=int, default=None, help="resolution.fluid_subdivisions (default 4)")
    ap.add_argument("--kappa-factor", type=float, default=1.0)
    ap.add_argument("--bending-floor", type=float, default=0.0)
    ap.add_argument("--descent-layer", type=float, default=None, help="drying.descent_layer (× Δ; 0: the estimate's volume)")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="any other parameter, as `cellshrink run --set` takes it (repeatable)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--output", type=Path, default=None)
    args = ap.parse_args()

    import numba
    import numpy as np

    numba.set_num_threads(min(args.threads, numba.config.NUMBA_NUM_THREADS))
    from cellshrink import theory
    from cellshrink.engine import run_state
    from cellshrink.config import apply_overrides
    from cellshrink.params import ModelParams
    from cellshrink.verify.mirror import bending_factor_override

    sections: dict[str, dict] = {
        "wall": {"bending_floor": args.bending_floor, **bending_factor_override(args.food, args.kappa_factor)},
        "resolution": {"wall_subdivisions": args.level,
                       **({} if args.fluid_level is None else {"fluid_subdivisions": args.fluid_level})},
        "drying": {"below_rest": "descent", **({} if args.descent_layer is None else
                                               {"descent_layer": args.descent_layer})}}
    p = ModelParams.for_food(args.food, **apply_overrides(sections, args.set))
    r = run_state(p, args.nominal)
    m = r.metrics
    law = theory.mirror_buckling_depth(m["volume_loss"])
    print(f"{args.food} {args.nominal:g} level {args.level}: {r.status} in {r.stats['steps']} steps "
          f"({r.stats['wall_time_s']:.0f} s), {r.stats['n_fluid']} fluid particles")
    print(f"  ΔV/V_r {m['volume_loss']:.3f}; dimples {m['dimples']}; inversion depth "
          f"{m['inversion_depth_m'] / m['outer_radius_m']:.3f} R (law 2d = {2 * law:.3f} R_r; ratio "
          f"{m['dimple_depth_over_law']:.3f}); inverted share {m['inverted_share']:.3f} (law {0.5 * law:.3f}); "
          f"rim folds {m['rim_folds']}")
    print(f"  turgor {m['turgor_window_pa']:.0f} Pa (window; p_c {p.derived.buckling_pressure:.0f} Pa); "
          f"section area {m['section_area_m2'] * 1e12:.0f} µm²; sphericity {m['sphericity']:.3f}")
    if args.output is not None:
        Path(f"{args.output}.json").write_text(json.dumps({"metrics": m, "stats": r.stats}, indent=1,
                                                               default=float))
        np.savez(f"{args.output}.npz", **r.particles)
        from cellshrink.engine.layout import wall_mesh
        from cellshrink.engine.targets import resolve_state

        t = resolve_state(p, args.nominal)
        mesh, _ = wall_mesh(p, t.contraction, bumped=True)
        n_wall = int(mesh.triangles.max()) + 1
        np.savez(f"{args.output}.wall.npz", triangles=mesh.triangles, hold_0=r.particles["x"][-n_wall:],
                 volume_loss=np.array([m["volume_loss"]]), rest_radius=t.rest_radius)
    return 0 if r.converged else 1


if __name__ == "__main__":
    sys.exit(main())
