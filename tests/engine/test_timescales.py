"""A state resolved once (docs/model.md §3, §7, §8): its targets, start, time scales and window, pure
functions of the parameters."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cellshrink import theory
from cellshrink.engine.layout import below_rest, compressed
from cellshrink.engine.targets import fresh_layout_mass, resolve_state
from cellshrink.engine.timescales import moisture_time
from cellshrink.engine import new_state
from cellshrink.params import ModelParams
from cellshrink.physics.transfer import fluid_mass

APPLE = ModelParams.for_food("apple", drying={"mode": "turgor"})  # the seed's mode: a turgor target per state


def test_transfer_time_of_the_fresh_state_is_tau_over_a():
    t = resolve_state(APPLE, 1.0)
    d, c = APPLE.derived, APPLE.cell
    radius = t.estimate_radius
    assert radius == pytest.approx(d.radius, rel=1e-9)  # the wall law holds P_T0 at D0/2
    tau = theory.transfer_time(d.radius, d.stretch_fresh, c.wall_shear_modulus_pa, c.wall_thickness_m,
                               d.rest_radius, APPLE.wall.permeability_m_pa_s)
    assert t.tau_eff == pytest.approx(tau / 4.0, rel=1e-9)  # a = 4 (D5): 32 µs
    assert t.tau_eff == pytest.approx(32.5e-6, rel=0.02)


def test_dried_state_time_scales():
    t = resolve_state(APPLE, 0.5)
    assert t.turgor == 100e3 and t.start == "estimate" and math.isnan(t.mass)
    assert t.tau_eff < resolve_state(APPLE, 1.0).tau_eff  # softer, smaller cell
    assert t.window == max(t.tau_eff, APPLE.steady.min_window_s)
    long = APPLE.replace(steady={"min_window_s": 1.0})
    assert resolve_state(long, 0.5).window == 1.0


def test_moisture_targets_and_time():
    p = APPLE.replace(drying={"mode": "moisture"})
    assert ModelParams.for_food("apple").drying.mode == "moisture"  # the default
    t = resolve_state(p, 0.3)
    assert t.mass == pytest.approx(0.3 * fresh_layout_mass(p), rel=1e-15)
    assert math.isnan(t.turgor)  # the turgor is an output
    assert t.tau_eff == moisture_time(p) == pytest.approx(p.derived.transfer_time_fresh / 4.0, rel=1e-12)
    assert moisture_time(p.replace(drying={"moisture_time_s": 2e-5})) == 2e-5
    # the spherical estimate: the radius at which the laid-out fluid holds the target mass, a
    # little above R0·X^(1/3) (the gap to the wall widens as the pressure falls)
    radius = t.estimate_radius
    assert 1.0 < radius / (p.derived.radius * 0.3 ** (1 / 3)) < 1.03
    s = new_state(p, 0.3)
    assert fluid_mass(s.m, s.n_fluid) == pytest.approx(t.mass, rel=1e-6)
    assert t.pressure_estimate == pytest.approx(theory.wall_pressure(
        radius / p.derived.rest_radius, p.cell.wall_shear_modulus_pa, p.cell.wall_thickness_m, p.derived.rest_radius))
    below_rest = resolve_state(p, 0.1)
    assert below_rest.pressure_estimate < 0 and below_rest.pressure_scale == 0.05 * p.cell.turgor_fresh_pa


def test_start_rule_and_bad_states():
    assert resolve_state(APPLE, 1.0).start == "fresh"
    assert resolve_state(APPLE, 0.5, start="fresh").start == "fresh"
    assert resolve_state(APPLE.replace(drying={"start": "fresh"}), 0.5).start == "fresh"
    for bad in (0.0, 1.5, float("nan")):
        with pytest.raises(ValueError, match="nominal moisture"):
            resolve_state(APPLE, bad)
    assert resolve_state(APPLE, 0.5, start="previous").start == "previous"  # the drying path
    with pytest.raises(ValueError, match="drying.start"):
        resolve_state(APPLE, 0.5, start="later")


@pytest.mark.parametrize("food", ["apple", "carrot", "grape"])
def test_below_rest_is_where_the_wall_law_turgor_is_negative(food):
    """One predicate says which states are below the wall's rest size (the ambient pressure of D13):
    λ < 1 of the spherical estimate, the same states where the wall law's turgor is negative; the
    compressed (buckling) ones are a subset, and the stretch is R/R_r of the estimate."""
    p = ModelParams.for_food(food)
    rest = p.derived.rest_radius
    seen = set()
    for x in [1.0, 0.5, 0.3, 0.25, 0.22, 0.2, 0.16, 0.15, 0.14, 0.13, 0.1, 0.05]:
        t = resolve_state(p, x)
        assert t.stretch == pytest.approx(t.estimate_radius / rest, rel=1e-14)
        assert below_rest(t.stretch) == (t.pressure_estimate < 0.0)
        assert not compressed(t.stretch) or below_rest(t.stretch)
        seen.add(below_rest(t.stretch))
    assert seen == {True, False}


def test_buckled_spacing_coarsens_only_the_buckling_states():
    """resolution.buckled_spacing (§11.8): a state whose estimate is a compressed sphere is laid out
    at Δ = max(R/R0, buckled_spacing) Δ0 and still holds its target mass; the states above rest,
    and every state with the option off, keep the fresh lattice shrunk with the cell, bit for bit
    (the quench layout, drying.below_rest = quench: the compressed sphere)."""
    base = ModelParams.for_food("apple", resolution={"wall_subdivisions": 3}, drying={"below_rest": "quench"})
    coarse = base.replace(resolution={"buckled_spacing": 0.6})
    d = base.derived
    for x in (1.0, 0.5):
        a, b = new_state(base, x), new_state(coarse, x)
        assert np.array_equal(a.x, b.x) and np.array_equal(a.m, b.m)
    fine, wide = new_state(base, 0.1), new_state(coarse, 0.1)
    t = resolve_state(coarse, 0.1)
    radius = t.estimate_radius
    spacing = float(np.cbrt(wide.m[0] / wide.rho[0]))
    assert spacing == pytest.approx(0.6 * d.spacing, rel=1e-12)  # the floor, above R/R0 = 0.47
    assert radius / d.radius < 0.5
    assert fluid_mass(wide.m, wide.n_fluid) == pytest.approx(t.mass, rel=0.01)
    assert fluid_mass(fine.m, fine.n_fluid) == pytest.approx(t.mass, rel=0.01)
    # about (0.6/0.47)³ = 2 times fewer fluid particles, the wall unchanged
    assert 1.7 < fine.n_fluid / wide.n_fluid < 2.4 and wide.n_wall == fine.n_wall
    # the outer fluid shell keeps the gap to the wall that the fine layout has, in its own spacing
    def gap(s, spacing):
        return (np.linalg.norm(s.x[s.n_fluid:], axis=1).mean() - np.linalg.norm(s.x[:s.n_fluid], axis=1).max()) / spacing

    assert gap(wide, spacing) == pytest.approx(gap(fine, float(np.cbrt(fine.m[0] / fine.rho[0]))), abs=0.05)


def test_a_state_that_settles_in_place_has_the_shorter_window():
    """D15: in moisture mode the fresh state and the dried states laid out at their spherical
    estimate hold their target mass from the start; those whose wall does not buckle get
    sphere_window × the window, every other state (the buckling ones, the drying path, the turgor
    mode, a dried state started from the fresh layout) the whole one; min_window_s still floors it."""
    p = ModelParams.for_food("apple")
    tau_m = moisture_time(p)
    assert p.steady.sphere_window == 0.6 and p.steady.window_tau == 1.0
    for x in (1.0, 0.5, 0.2):  # X_rest = 0.160: spheres
        assert resolve_state(p, x).window == pytest.approx(0.6 * tau_m, rel=1e-15)
    assert 0.6 * tau_m > 17e-6  # above the slowest shape-mode period of the fresh apple cell (§7)
    assert resolve_state(p, 0.1).window == pytest.approx(tau_m, rel=1e-15)  # it buckles
    for start in ("previous", "fresh"):  # water is moved to the target over τ_m: the whole window
        assert resolve_state(p, 0.5, start=start).window == pytest.approx(tau_m, rel=1e-15)
    assert resolve_state(p, 1.0, start="fresh").window == pytest.approx(0.6 * tau_m, rel=1e-15)
    one = p.replace(steady={"sphere_window": 1.0})
    assert resolve_state(one, 0.5).window == pytest.approx(tau_m, rel=1e-15)
    floor = p.replace(steady={"min_window_s": 25e-6})
    assert resolve_state(floor, 0.5).window == 25e-6
    t = resolve_state(APPLE, 0.5)  # turgor mode: the transfer law moves water over τ_eff
    assert t.window == max(t.tau_eff, APPLE.steady.min_window_s)
    for bad in (0.0, 1.5, -0.1):
        with pytest.raises(ValueError, match="steady.sphere_window"):
            p.replace(steady={"sphere_window": bad}).validate()


@pytest.mark.parametrize("nominal", [1.0, 0.5, 0.1])
def test_the_engine_runs_the_state_it_was_given(nominal):
    """The record is what the engine lays out and runs: its start, layout radius, ambient pressure,
    contact design, transfer time and window are those of the running state, and a state given its
    record resolves nothing again (below rest, the quench layout; the slow route's record:
    tests/engine/test_descent.py)."""
    p = ModelParams.for_food("apple", resolution={"wall_subdivisions": 3}, drying={"below_rest": "quench"})
    t = resolve_state(p, nominal)
    s = new_state(p, nominal, resolved=t)
    assert s.targets is t
    wall_radius = np.linalg.norm(s.x[s.n_fluid:], axis=1)
    # all at the radius, but for the compressed sphere's imperfection (0.05 rest bonds rms, §11.7)
    assert float(np.median(wall_radius)) == pytest.approx(t.layout_radius, rel=1e-3 if t.compressed else 1e-12)
    assert s.numerics.background == t.ambient and (t.ambient > 0.0) == t.below_rest
    assert t.contact_design == p.cell.turgor_fresh_pa  # the default design (D14 off)
    assert t.start == ("fresh" if nominal == 1.0 else "estimate")
    assert t.compressed == (nominal == 0.1) and t.regime == ("compressed (buckles)" if nominal == 0.1 else "wall in tension")
    assert t.short_window == (nominal != 0.1) and t.full_window == max(t.tau_eff, p.steady.min_window_s)
    with pytest.raises(ValueError, match="resolved state"):
        new_state(p, 0.3, resolved=t)


def test_a_resolved_state_is_frozen_and_its_tolerances_are_the_config_s():
    import dataclasses

    p = ModelParams.for_food("apple", steady={"tol_mass": 2e-3})
    t = resolve_state(p, 0.5)
    with pytest.raises(dataclasses.FrozenInstanceError):
        t.start = "fresh"
    assert t.tolerances.mass == 2e-3 and t.tolerances.v_rms == p.steady.v_rms_tol_m_s
    assert t.pressure_scale == max(t.pressure_estimate, 0.05 * p.cell.turgor_fresh_pa)
    ambient = p.replace(contact={"design_pressure": "ambient"})
    p_a = p.derived.background_pressure
    assert resolve_state(ambient.replace(drying={"below_rest": "quench"}), 0.1).contact_design == p_a
    slow = resolve_state(ambient, 0.1)  # the slow route's held wall: drying.descent_settle_contact × p_a
    assert (slow.contact_design, slow.released_contact_design) == (5.0 * p_a, p_a)
