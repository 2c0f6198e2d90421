"""Closed-form results of the model (docs/model.md §3, §5–§7) against independent evaluations."""

from __future__ import annotations

import math

import pytest

from cellshrink import theory

G, T0 = 18e6, 126e-9  # apple wall


def test_wall_pressure_and_slope():
    rest = 40.7e-6
    for lam in (1.0, 1.3, 1.842, 2.5):
        p = theory.wall_pressure(lam, G, T0, rest)
        assert p == pytest.approx(2 * G * T0 / rest * (lam - lam**-5), rel=1e-15)
        h = 1e-6
        slope = (theory.wall_pressure(lam + h, G, T0, rest) - theory.wall_pressure(lam - h, G, T0, rest)) / (2 * h)
        assert theory.wall_pressure_slope(lam, G, T0, rest) == pytest.approx(slope, rel=1e-7)
    assert theory.wall_pressure(1.0, G, T0, rest) == 0.0


def test_stretch_solvers_invert_the_wall_law():
    lam = theory.solve_stretch_at_radius(200e3, G, T0, 75e-6)
    assert lam == pytest.approx(1.8422, abs=1e-4)  # apple λ_fresh (docs/model.md §3)
    assert theory.wall_pressure(lam, G, T0, 75e-6 / lam) == pytest.approx(200e3, rel=1e-12)
    rest = 75e-6 / lam
    lam_half = theory.solve_stretch_at_pressure(100e3, G, T0, rest)
    assert theory.wall_pressure(lam_half, G, T0, rest) == pytest.approx(100e3, rel=1e-12)
    assert 1.0 < lam_half < lam
    assert theory.solve_stretch_at_pressure(-5e3, G, T0, rest) == 1.0  # no buckled branch here
    with pytest.raises(ValueError):
        theory.solve_stretch_at_radius(0.0, G, T0, 75e-6)


def test_transfer_time_fresh_apple():
    lam = theory.solve_stretch_at_radius(200e3, G, T0, 75e-6)
    tau = theory.transfer_time(75e-6, lam, G, T0, 75e-6 / lam, 2.5e-6)
    # τ = (R/3)/(L_p ε_w), ε_w = (λ/3) dP/dλ ≈ 77 kPa for fresh apple: τ ≈ 1.30e-4 s (model.md §7)
    eps = lam / 3.0 * theory.wall_pressure_slope(lam, G, T0, 75e-6 / lam)
    assert eps == pytest.approx(77e3, rel=0.02)
    assert tau == pytest.approx(1.30e-4, rel=0.01)


def test_contact_strength_puts_the_particle_at_the_standoff():
    """F_n(d*) of eq. C3 with the returned D_rep equals P Δ²."""
    p, a_w, spacing, s, rc, ratio = 200e3, 2.4e-11, 6.5e-6, 0.7, 1.5, 0.1
    d_rep = theory.contact_repulsion_strength(p, a_w, spacing, s, rc, ratio)
    d = s * spacing
    load = math.pi * d / (2 * a_w) * (d_rep * ((spacing / d) ** 2 - 1) ** 2 - ratio * d_rep * (1 - 1 / rc**2) ** 2)
    assert load == pytest.approx(p * spacing**2, rel=1e-12)
    # the stand-off at the design pressure is the design stand-off; a higher pressure pushes closer
    assert theory.contact_standoff_ratio(1.0, s, rc, ratio) == pytest.approx(s, abs=1e-12)
    assert theory.contact_standoff_ratio(2.0, s, rc, ratio) < s
    with pytest.raises(ValueError):
        theory.contact_repulsion_strength(p, a_w, spacing, 0.999, rc, 0.2 / (1 - 1 / rc**2) ** 2 * 1e3)


def test_fluid_relations():
    assert theory.sound_speed(20e6, 1000.0) == pytest.approx(141.42, rel=1e-4)
    rho = theory.density_at_pressure(1000.0, 20e6, 200e3)
    assert rho == 1010.0
    assert 20e6 * (rho / 1000.0 - 1.0) == pytest.approx(200e3, rel=1e-12)  # inverse of eq. F3
    assert theory.sphere_volume(2.0) == pytest.approx(32.0 * math.pi / 3.0)


def test_contact_tension_capacity_against_the_smeared_wall_integral():
    """The largest attraction of eq. C1 integrated over a smeared wall, relative to the design load."""
    import numpy as np

    def load(d, s=0.7, rc=1.5, ratio=0.1):  # F_n(d) a_w / (D_rep r0) with r0 = 1
        r = np.linspace(max(d, 1e-9), rc, 100001)
        strength = np.where(r < 1.0, 1.0, ratio)
        return 2 * np.pi * d * np.trapezoid(strength * (r**-4 - r**-2) / r, r)

    design = load(0.7)
    tension = -min(load(d) for d in np.linspace(1.0, 1.5, 501))
    assert theory.contact_tension_capacity(200e3, 0.7, 1.5, 0.1) == pytest.approx(200e3 * tension / design, rel=1e-4)
    assert theory.contact_tension_capacity(200e3, 0.7, 1.5, 0.1) == pytest.approx(8.55e3, rel=0.01)
    assert theory.contact_tension_capacity(200e3, 0.7, 1.5, 0.0) == 0.0


def test_mirror_buckling_law_against_the_cap_volume():
    """ΔV/V_r of a reflected cap: twice π d²(3R − d)/3 over 4πR³/3, and the spec's figures (§12)."""
    for d in (0.05, 0.3, 0.55, 0.9):
        cap = math.pi * d**2 * (3.0 - d) / 3.0
        assert theory.mirror_buckling_volume(d) == pytest.approx(2.0 * cap / (4.0 * math.pi / 3.0), rel=1e-12)
        assert theory.mirror_buckling_depth(theory.mirror_buckling_volume(d)) == pytest.approx(d, rel=1e-9)
    assert theory.mirror_buckling_depth(0.375) == pytest.approx(0.55, abs=0.01)  # apple at X/X0 = 0.1
    assert theory.mirror_buckling_depth(0.59) == pytest.approx(0.72, abs=0.01)  # carrot
    assert theory.mirror_buckling_depth(0.0) == pytest.approx(0.0, abs=1e-15)
    assert math.isnan(theory.mirror_buckling_depth(-0.01)) and math.isnan(theory.mirror_buckling_depth(1.2))
