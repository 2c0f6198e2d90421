"""The right-hand side of a cell (cellshrink.engine.rhs) with the ambient pressure of eq. A1 (docs/model.md D13)."""

from __future__ import annotations

import numpy as np
import pytest

from cellshrink.engine import new_state, rhs
from cellshrink.params import ModelParams

P_A = 30_000.0


def _evaluated(background: float, x_nominal: float = 0.1, design: str = "fresh"):
    # below rest: the quench layout, a compressed sphere (the slow route's descent is tested apart)
    p = ModelParams.for_food("apple", resolution={"wall_subdivisions": 3}, contact={"design_pressure": design},
                             drying={"below_rest": "quench"}, numerics={"background_pressure_pa": background, "background_pressure_ratio": 0.0})
    s = new_state(p, x_nominal)
    rhs.rebuild(s)
    rhs.continuity(s)
    rhs.evaluate(s)
    return s


def test_ambient_pressure_leaves_the_net_wall_load_and_shifts_only_the_fluid():
    """At the same particles: the contact forces are the same, the wall gets −p_a ∂V/∂x on top, the
    turgor (net normal load per area, contact plus ambient) drops by p_a × the projected area / area,
    and the fluid is pushed by its absolute pressure P + p_a."""
    gauge, ambient = _evaluated(0.0), _evaluated(P_A)
    assert ambient.numerics.background == P_A
    nf = gauge.n_fluid
    np.testing.assert_array_equal(ambient.fcontact, gauge.fcontact)
    np.testing.assert_array_equal(ambient.fbond, gauge.fbond)
    assert not gauge.fambient.any()
    f_amb = ambient.fambient
    np.testing.assert_allclose(ambient.acc[nf:] - gauge.acc[nf:], f_amb / ambient.m[nf:, None],
                               rtol=1e-9, atol=1e-12 * np.abs(ambient.acc[nf:]).max())
    inward = np.einsum("ij,ij->i", f_amb, ambient.normals)
    projected = -inward.sum() / P_A
    assert 0.98 * ambient.wall_area < projected < ambient.wall_area  # a level-3 sphere, seeded imperfection
    assert ambient.turgor == pytest.approx(gauge.turgor - P_A * projected / ambient.wall_area, rel=1e-12)
    # the wall is loaded by the ambient everywhere, inward
    assert np.all(inward < 0.0)
    # the fluid: the same gauge pressures, an extra push from a uniform p_a that sums to zero in the
    # bulk and pushes the outer layer (cut kernels) outward, onto the wall
    np.testing.assert_array_equal(ambient.pressures(), gauge.pressures())
    extra = (ambient.acc[:nf] - gauge.acc[:nf]) * ambient.m[:nf, None]
    centre = ambient.x[nf:].mean(axis=0)
    radial = np.einsum("ij,ij->i", extra, ambient.x[:nf] - centre) / np.linalg.norm(ambient.x[:nf] - centre, axis=1)
    assert np.abs(extra.sum(axis=0)).max() < 1e-9 * np.abs(extra).sum()  # pair forces: equal and opposite
    outer = np.linalg.norm(ambient.x[:nf] - centre, axis=1) > 0.8 * np.linalg.norm(ambient.x[nf:] - centre,
                                                                                    axis=1).mean()
    # the outer layer's outward push is of the order p_a × the wall area
    assert radial[outer].sum() == pytest.approx(P_A * ambient.wall_area, rel=0.5)


def test_ambient_pressure_only_below_the_walls_rest_size():
    """Above rest (X/X0 = 0.5: the wall in tension, the fluid in compression) the state runs without
    it, bit for bit; below rest (0.1, a compressed spherical estimate) with it."""
    above, above_gauge = _evaluated(P_A, 0.5), _evaluated(0.0, 0.5)
    assert above.numerics.background == 0.0 and above.turgor == above_gauge.turgor
    np.testing.assert_array_equal(above.acc, above_gauge.acc)
    assert _evaluated(P_A, 0.1).numerics.background == P_A


def test_the_default_ambient_pressure_is_four_buckling_pressures():
    """p_a = background_pressure_ratio × p_c (p_c = 4√(κY)/R_r², Y = 4 G T0), replaced by an absolute value."""
    apple = ModelParams.for_food("apple")
    assert apple.derived.buckling_pressure == pytest.approx(796.0, rel=2e-3)  # the spec's ≈ 0.8 kPa
    assert apple.derived.background_pressure == pytest.approx(4.0 * apple.derived.buckling_pressure, rel=1e-12)
    assert ModelParams.for_food("apple", numerics={"background_pressure_pa": 5e3}).derived.background_pressure == 5e3
    assert ModelParams.for_food("apple", numerics={"background_pressure_ratio": 0.0}).derived.background_pressure == 0.0
    assert ModelParams.for_food("apple", wall={"bending": False}).derived.background_pressure == 0.0  # no p_c


def test_the_contact_designed_for_the_ambient_only_below_rest():
    """contact.design_pressure = "ambient" (D14): D_rep, linear in the pressure eq. C3 designs it for,
    is p_a/P_T0 of the default below rest; above rest the state is the default's, bit for bit."""
    fresh, ambient = _evaluated(P_A, 0.5), _evaluated(P_A, 0.5, "ambient")
    assert ambient.contact.d_rep == fresh.contact.d_rep
    np.testing.assert_array_equal(ambient.x, fresh.x)
    np.testing.assert_array_equal(ambient.acc, fresh.acc)
    fresh, ambient = _evaluated(P_A, 0.1), _evaluated(P_A, 0.1, "ambient")
    turgor_fresh = fresh.params.cell.turgor_fresh_pa
    assert ambient.contact.d_rep == pytest.approx(fresh.contact.d_rep * P_A / turgor_fresh, rel=1e-9)
    assert ambient.contact.d_att == pytest.approx(ambient.params.contact.attraction_ratio * ambient.contact.d_rep,
                                                 rel=1e-12)
    # the softer contact stands the fluid closer to the wall: the layout's outer shell lies farther out
    def outer(s):
        centre = s.x[s.n_fluid:].mean(axis=0)
        return np.linalg.norm(s.x[:s.n_fluid] - centre, axis=1).max()

    assert outer(ambient) > outer(fresh)
