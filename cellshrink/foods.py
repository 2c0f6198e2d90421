"""Food presets: the published cell parameters of apple, carrot and grape (docs/model.md §2).

Values per food are those of the source study's parameter table; the solved unstressed wall
stretch ``lambda_fresh`` is not stored here but computed from the wall law
(``ModelParams.derived.stretch_fresh``), so a changed modulus or turgor stays consistent.
"""

from __future__ import annotations

FOODS: dict[str, dict[str, float]] = {
    "apple": {
        "diameter_m": 150e-6,
        "wall_thickness_m": 126e-9,
        "wall_shear_modulus_pa": 18e6,
        "turgor_fresh_pa": 200e3,
    },
    "carrot": {
        "diameter_m": 100e-6,
        "wall_thickness_m": 126e-9,
        "wall_shear_modulus_pa": 33e6,
        "turgor_fresh_pa": 400e3,
    },
    "grape": {
        "diameter_m": 150e-6,
        "wall_thickness_m": 62e-9,
        "wall_shear_modulus_pa": 33e6,
        "turgor_fresh_pa": 200e3,
    },
}


# Solver settings that differ from the engine defaults for one food, {section: {key: value}}.
# Carrot: Shepard re-normalisation every 100 steps, not 20. Its wall needs about 2.5 kPa of
# tension to buckle, more than a fluid re-normalised every 20 steps holds before it opens
# cavities (~1.4 kPa); its state X/X0 = 0.1 then never settled (docs/validation.md, carrot).
# Carrot also drops the isolated fluid points of its slow-route layout (fewer than 5 others within
# 1.5 Δ): its deep cups leave a wedge a lattice point or two thick where the outer wall folds into
# the inverted sheet, and at X/X0 = 0.1 (ΔV/V_r 0.53) one point of it was squeezed through the wall
# about 7 700 steps after the release (docs/verification.md, "With the fluid").
FOOD_NUMERICS: dict[str, dict[str, dict[str, float | str]]] = {
    "carrot": {"numerics": {"shepard_every": 100}, "resolution": {"layout_min_neighbours": 5}},
}


def food_names() -> list[str]:
    """The preset names, in a fixed order."""
    return list(FOODS)


def food_preset(name: str) -> dict[str, float]:
    """A copy of the preset values of food ``name``; ValueError lists the known foods."""
    try:
        return dict(FOODS[name])
    except KeyError:
        raise ValueError(
            f"food: unknown food {name!r}; allowed: {', '.join(FOODS)}"
        ) from None


def food_numerics(name: str) -> dict[str, dict[str, float]]:
    """A copy of the solver settings that food ``name`` changes from the engine defaults."""
    return {section: dict(values) for section, values in FOOD_NUMERICS.get(name, {}).items()}
