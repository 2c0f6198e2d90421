"""Mirror-buckling benchmark (cellshrink.verify.mirror; docs/verification.md, "Mirror buckling";
specification §12.2).

Fast (the default suite, ~1 min on one core): the apple wall at icosphere level 3 with
``wall.bending_floor = 1`` (κ raised so that ℓ = R_r γ^(−1/4) spans one rest bond: γ = 1.9·10³),
held ten breathing periods at ΔV/V_r = 0.05, 0.1 and 0.2: one dimple on the isometric law within
15 % (measured 8–12 % on this 642-vertex mesh), a suction below p_c that falls as the dimple grows.
The published κ on the same mesh (ℓ = 0.2 bond) crumples: the test fails without the floor.

Physics checks (``-m physics``; ~4 and ~3 min on one core):

* The apple wall with its bending rigidity ×40, so that ℓ = R_r γ^(−1/4) spans one level-4 bond:
  one dimple whose depth follows the isometric law ΔV/V_r = (3/2)(d/R_r)² − (1/2)(d/R_r)³ within
  10 % at ΔV/V_r = 0.02, 0.2 and 0.3, at most two dimples and 12 % at 0.05 and 0.1 (the measured
  table), a suction below p_c that falls as the dimple grows, no crossing triangles.
* The published apple wall at level 4 (ℓ = 0.4 bond) does not yet form one dimple: the criterion of
  §12.2, asserted as a strict expected failure so that the day it passes is seen.
"""

from __future__ import annotations

import numba
import pytest

from cellshrink import theory
from cellshrink.params import ModelParams
from cellshrink.verify import run_mirror_buckling

HOLDS = (0.02, 0.05, 0.1, 0.2, 0.3)


def _apple(kappa_factor=1.0):
    c = ModelParams.for_food("apple").cell
    wall = {"bending_rigidity_j": kappa_factor * theory.shell_bending_rigidity(c.wall_shear_modulus_pa,
                                                                              c.wall_thickness_m)}
    return ModelParams.for_food("apple", resolution={"wall_subdivisions": 4}, wall=wall)


@pytest.fixture(scope="module")
def coarse():
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        p = ModelParams.for_food("apple", resolution={"wall_subdivisions": 3}, wall={"bending_floor": 1.0})
        return run_mirror_buckling(p, holds=(0.05, 0.1, 0.2), hold_periods=10.0)
    finally:
        numba.set_num_threads(before)


def test_coarse_wall_one_dimple_on_the_law(coarse):
    assert coarse.ell / coarse.mean_bond == pytest.approx(1.0, rel=1e-6)
    for h in coarse.holds:
        assert h.dimples == 1 and h.crossings == 0, (h.volume_loss, h.dimples)
        assert abs(h.depth_over_law - 1.0) < 0.15, (h.volume_loss, h.depth_over_law)
        assert h.inverted_share == pytest.approx(0.5 * h.cap_height_law, rel=0.2)


def test_coarse_wall_suction_below_p_c_and_falling(coarse):
    p = [h.pressure / coarse.p_c for h in coarse.holds]
    assert all(-1.0 <= q < 0.0 for q in p) and abs(p[2]) < abs(p[1]) < abs(p[0]), p


@pytest.fixture(scope="module")
def resolved_rim():
    return run_mirror_buckling(_apple(40.0), holds=HOLDS, hold_periods=10.0)


@pytest.mark.physics
def test_one_dimple_on_the_isometric_law(resolved_rim):
    r = resolved_rim
    assert r.ell / r.mean_bond == pytest.approx(1.0, abs=0.02)
    for h in r.holds:
        assert h.crossings == 0
        assert abs(h.volume_loss - HOLDS[r.holds.index(h)]) < 2e-3
        if h.volume_loss < 0.04 or h.volume_loss > 0.15:
            assert h.dimples == 1 and abs(h.depth_over_law - 1.0) < 0.10, (h.volume_loss, h.dimples, h.depth_over_law)
        else:
            assert h.dimples <= 2 and abs(h.depth_over_law - 1.0) < 0.12, (h.volume_loss, h.dimples, h.depth_over_law)


@pytest.mark.physics
def test_suction_below_p_c_and_falling(resolved_rim):
    r = resolved_rim
    p = [h.pressure / r.p_c for h in r.holds]
    assert all(-1.0 <= q < 0.0 for q in p), p
    assert abs(p[3]) < 0.7 * abs(p[0]), p  # 0.2 against 0.02


@pytest.mark.physics
@pytest.mark.xfail(strict=True, reason="the published apple wall at level 4 (ℓ = 0.4 bond) crumples into many "
                   "dimples: docs/verification.md, Mirror buckling")
def test_published_wall_one_dimple():
    r = run_mirror_buckling(_apple(), holds=(0.05, 0.1, 0.2), hold_periods=10.0)
    for h in r.holds:
        assert h.dimples == 1 and abs(h.depth_over_law - 1.0) < 0.10 and -r.p_c <= h.pressure < 0.0
